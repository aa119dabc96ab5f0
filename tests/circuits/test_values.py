"""Preferred values: the IEC 60063 tables, rounding in log distance, decades, signs, arrays, errors.

Expected values are typed from the published IEC 60063 tables or follow from a closed form (the rounded
geometric series ``10**(i/n)`` with the standard's known exceptions, the geometric-mean boundary).
"""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from shuntcircuit.circuits.values import (
    DEFAULT_TOLERANCE,
    E_SERIES,
    ceil_to_series,
    default_tolerance,
    floor_to_series,
    round_to_series,
    series_values,
)

# typed from IEC 60063
E12 = [1.0, 1.2, 1.5, 1.8, 2.2, 2.7, 3.3, 3.9, 4.7, 5.6, 6.8, 8.2]
E24 = [
    1.0,
    1.1,
    1.2,
    1.3,
    1.5,
    1.6,
    1.8,
    2.0,
    2.2,
    2.4,
    2.7,
    3.0,
    3.3,
    3.6,
    3.9,
    4.3,
    4.7,
    5.1,
    5.6,
    6.2,
    6.8,
    7.5,
    8.2,
    9.1,
]
E96_SPOTS = [1.00, 1.02, 1.05, 1.07, 1.10, 1.13, 1.15, 1.18, 3.16, 3.24, 3.32, 4.99, 9.09, 9.31, 9.53, 9.76]
E192_SPOTS = [1.00, 1.01, 1.02, 1.04, 7.06, 9.20, 9.88]
# where E24 departs from round(10**(i/24), 1): index -> published value
E24_EXCEPTIONS = {10: 2.7, 11: 3.0, 12: 3.3, 13: 3.6, 14: 3.9, 15: 4.3, 16: 4.7, 22: 8.2}


def test_tables_typed_by_hand():
    assert list(E_SERIES["E12"]) == E12
    assert list(E_SERIES["E24"]) == E24
    assert list(E_SERIES["E6"]) == [1.0, 1.5, 2.2, 3.3, 4.7, 6.8]
    assert list(E_SERIES["E3"]) == [1.0, 2.2, 4.7]
    assert {k: len(t) for k, t in E_SERIES.items()} == {
        "E3": 3,
        "E6": 6,
        "E12": 12,
        "E24": 24,
        "E48": 48,
        "E96": 96,
        "E192": 192,
    }
    assert set(E96_SPOTS) <= set(E_SERIES["E96"]) and set(E192_SPOTS) <= set(E_SERIES["E192"])
    assert E_SERIES["E96"][0] == 1.00 and E_SERIES["E96"][-1] == 9.76
    assert 3.0 in E_SERIES["E24"] and 3.3 in E_SERIES["E24"] and 2.9 not in E_SERIES["E24"]


def test_tables_against_the_geometric_series_with_the_published_exceptions():
    for name, digits in (("E48", 2), ("E96", 2)):
        n = int(name[1:])
        assert list(E_SERIES[name]) == [round(10 ** (i / n), digits) for i in range(n)]
    e192 = [round(10 ** (i / 192), 2) for i in range(192)]
    e192[185] = 9.20  # the one published deviation (formula: 9.19)
    assert list(E_SERIES["E192"]) == e192
    e24 = [E24_EXCEPTIONS.get(i, round(10 ** (i / 24), 1)) for i in range(24)]
    assert list(E_SERIES["E24"]) == e24
    # each series is every other value of the next finer one
    for coarse, fine in (("E3", "E6"), ("E6", "E12"), ("E12", "E24"), ("E48", "E96"), ("E96", "E192")):
        assert E_SERIES[coarse] == E_SERIES[fine][::2]


def test_round_known_values():
    assert round_to_series(3.2690759e3, "E96") == 3.24e3
    assert round_to_series(3.2690759e3) == 3.24e3  # E96 is the default
    assert round_to_series(113.46649911208914e-9, "E24") == 110e-9
    assert round_to_series(29.46232738418947e-9, "E24") == 30e-9
    assert round_to_series(4.71e-9, "E24") == 4.7e-9  # equal to the literal, not 4.7 * 1e-9
    assert round_to_series(2.2e-12 * 1.01, "E12") == 2.2e-12
    assert round_to_series(850.0, "1-2-5") == 1000.0


def test_round_log_midpoint_rule():
    # between a and b the boundary is sqrt(a b)
    for series, a, b in (("E12", 1.0, 1.2), ("E24", 3.0, 3.3), ("E96", 3.24, 3.32), ("E12", 8.2, 10.0)):
        mid = math.sqrt(a * b)
        assert round_to_series(mid * (1 - 1e-9), series) == a
        assert round_to_series(mid * (1 + 1e-9), series) == b
    # the arithmetic midpoint of 8.2 and 10 (9.1) is below the log midpoint (9.055...): it rounds up
    assert round_to_series(9.1, "E12") == 10.0


def test_round_decade_boundaries():
    assert round_to_series(9.9, "E12") == 10.0
    assert round_to_series(0.95, "E12") == 1.0
    assert round_to_series(95.0, "E12") == 100.0
    assert round_to_series(1.0, "E12") == 1.0
    assert round_to_series(10.0, "E12") == 10.0
    assert round_to_series(1e-7, "E6") == 1e-7
    assert round_to_series(0.0999, "E96") == 0.1
    assert round_to_series(9.8e5, "E96") == 9.76e5


def test_round_sign_and_arrays():
    assert round_to_series(-3.2690759e3, "E96") == -3.24e3
    x = np.array([[9.9, -1.096], [0.95, 4.71e-9]])
    out = round_to_series(x, "E12")
    assert isinstance(out, np.ndarray) and out.shape == (2, 2)
    assert out.tolist() == [[10.0, -1.2], [1.0, 4.7e-9]]
    assert isinstance(round_to_series(2.0, "E12"), float)
    assert round_to_series(np.array([]), "E12").shape == (0,)


@given(st.floats(min_value=1e-13, max_value=1e13), st.sampled_from(sorted(E_SERIES)))
def test_round_is_the_nearest_value_in_log_distance(x, series):
    # brute force over the neighbouring decades
    e = math.floor(math.log10(x))
    cands = [m * 10.0**k for k in (e - 1, e, e + 1) for m in E_SERIES[series]]
    best = min(abs(math.log(c / x)) for c in cands)
    got = round_to_series(x, series)
    assert abs(abs(math.log(got / x)) - best) <= 1e-9
    mant = got / 10.0 ** math.floor(math.log10(got) + 1e-12)
    assert any(math.isclose(mant, m, rel_tol=1e-9) for m in E_SERIES[series]) or math.isclose(mant, 10.0)


def test_series_values_and_bounds():
    assert series_values("E12", 1e3, 1e4).tolist() == [m * 1e3 for m in E12] + [1e4]
    assert series_values("E6", 0.9e-9, 2.3e-9).tolist() == [1e-9, 1.5e-9, 2.2e-9]
    assert series_values("1-2-5", 100.0, 10e3).tolist() == [100.0, 200.0, 500.0, 1e3, 2e3, 5e3, 10e3]
    assert series_values("E24", 3.05, 3.25).size == 0
    assert floor_to_series(9.53e3, "E96") == 9.53e3
    assert floor_to_series(9.5299e3, "E96") == 9.31e3
    assert floor_to_series(0.99, "E12") == 0.82
    assert ceil_to_series(850.0, "1-2-5") == 1000.0
    assert ceil_to_series(1001.0, "1-2-5") == 2000.0
    assert ceil_to_series(9.9, "E12") == 10.0
    assert ceil_to_series(1e3, "E96") == 1e3


def test_default_tolerances():
    assert default_tolerance("E96") == 0.01
    assert default_tolerance("E24") == 0.05
    assert default_tolerance("E12") == 0.10
    assert default_tolerance("E48") == 0.02
    assert default_tolerance("E192") == 0.005
    assert set(DEFAULT_TOLERANCE) == set(E_SERIES)


@pytest.mark.parametrize(
    "call, exc, words",
    [
        (lambda: round_to_series(1.0, "E97"), ValueError, ["series", "'E97'", "'E96'"]),
        (lambda: round_to_series(0.0), ValueError, ["x", "non-zero"]),
        (lambda: round_to_series(float("nan")), ValueError, ["x", "finite"]),
        (lambda: round_to_series([1.0, float("inf")]), ValueError, ["x", "inf"]),
        (lambda: round_to_series("ten"), TypeError, ["x"]),
        (lambda: series_values("E12", 10.0, 1.0), ValueError, ["lo", "hi"]),
        (lambda: series_values("E12", 0.0, 1.0), ValueError, ["lo", "> 0"]),
        (lambda: series_values("E5", 1.0, 10.0), ValueError, ["series", "'E5'", "'E192'"]),
        (lambda: ceil_to_series(-1.0, "E12"), ValueError, ["x", "-1.0"]),
        (lambda: floor_to_series(True, "E12"), TypeError, ["x"]),
        (lambda: default_tolerance("1-2-5"), ValueError, ["series", "'1-2-5'", "'E24'"]),
    ],
)
def test_bad_inputs_name_the_parameter(call, exc, words):
    with pytest.raises(exc) as info:
        call()
    for w in words:
        assert w in str(info.value)
