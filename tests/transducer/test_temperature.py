"""Temperature model of the patch (shuntcircuit.transducer.temperature) against datasheet values and closed forms.

Expected values: the PI Ceramic material table's TK eps33 (PIC255 4e-3/K, PIC153 5e-3/K, over -20..+125 degC,
docs/drift.md) with the IEC 60050 definition of a temperature coefficient; the patch formulas of docs/piezo.md
written out by hand (planar-clamped permittivity, e31, membrane and bending terms); the identity that nothing
drifts at the reference temperature.
"""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from shuntcircuit.config import benchmark_config
from shuntcircuit.transducer import temperature as tm
from shuntcircuit.transducer.piezo import MATERIALS


@pytest.fixture(scope="module")
def bench():
    cfg = benchmark_config()
    return cfg.piezo_patches()[0], cfg.plate


def test_benchmark_material_is_the_library_pzt5a():
    # the 12.5 K window below is for PZT-5A (PIC255's 4e-3/K); it must be re-derived if the benchmark changes
    assert benchmark_config().material == MATERIALS["PZT5A"]


@pytest.mark.parametrize(("key", "tk"), [("PZT5A", 4e-3), ("PZT5H", 5e-3)])
def test_free_permittivity_follows_the_datasheet_coefficient(key, tk):
    # TK eps33 = (eps(T) - eps(Tref)) / (eps(Tref) (T - Tref)) over -20..+125 degC (PI Ceramic table)
    model = tm.temperature_model_by_name(key)
    d = tm.material_drift(MATERIALS[key], model, [-20.0, 125.0])
    np.testing.assert_allclose(d.eps33T, [tk * -45.0, tk * 100.0], rtol=1e-12)


@pytest.mark.parametrize("key", sorted(MATERIALS))
def test_nothing_drifts_at_the_reference_temperature(key, bench):
    patch, plate = bench
    model = tm.temperature_model_by_name(key)
    p = type(patch)(geometry=patch.geometry, thickness=patch.thickness, material=MATERIALS[key])
    c = tm.capacitance_drift(p, plate, model, model.T_ref)
    m = tm.material_drift(MATERIALS[key], model, model.T_ref)
    for x in (c.drift_blocked, c.drift_lowfreq, c.drift_gamma, m.eps33T, m.eps_planar, m.d31, m.e31, m.k31):
        assert float(x) == 0.0


def test_constant_coupling_scales_every_capacitance_with_the_permittivity(bench):
    # k31, kp constant and s11E constant: eps_planar, e31^2 (hence the membrane term and gamma^2) all scale
    # like eps33T, K is unchanged, so C_b and C_lf drift by exactly tc dT and gamma by sqrt(1 + tc dT) - 1
    patch, plate = bench
    model = tm.temperature_model_by_name("PZT5A")
    T = np.array([-20.0, 0.0, 40.0, 125.0])
    dT = T - 25.0
    c = tm.capacitance_drift(patch, plate, model, T)
    np.testing.assert_allclose(c.drift_blocked, 4e-3 * dT, rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(c.drift_lowfreq, 4e-3 * dT, rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(c.drift_gamma, np.sqrt(1 + 4e-3 * dT) - 1, rtol=1e-10, atol=1e-14)
    m = tm.material_drift(patch.material, model, T)
    np.testing.assert_allclose(m.k31, 0.0, atol=1e-14)


def _by_hand(mat, patch, plate, a, b, c, dT):
    """C_b, C_lf and gamma of docs/piezo.md sections 3-5 with eps33T, |d31|, s11E/s12E scaled by hand."""
    eps = mat.eps33T * (1 + a * dT)
    d31 = abs(mat.d31) * (1 + b * dT)
    ssum = (mat.s11E + mat.s12E) * (1 + c * dT)
    A, t, h = patch.area, patch.thickness, plate.h
    eps_p = eps - 2 * d31**2 / ssum
    e31 = d31 / ssum
    Cm = A * (1 - plate.nu**2) / (plate.E * h)
    k = t / (2 * A * ssum)
    z = h / 2
    sc = 1 + k * Cm
    Cb = eps_p * A / t + e31**2 * Cm / sc
    gamma, K = e31 * z / sc, k * z**2 / sc
    D = plate.E * h**3 / (12 * (1 - plate.nu**2))
    G = A / D
    return Cb, Cb + gamma**2 * G / (1 + K * G), gamma, eps_p, e31, d31 / math.sqrt(mat.s11E * (1 + c * dT) * eps)


def test_linear_model_with_d31_and_compliance_coefficients_matches_the_closed_form(bench):
    patch, plate = bench
    a, b, c = 4e-3, 2.5e-3, 6e-4
    model = tm.TemperatureModel(tc_eps33T=a, tc_d31=b, tc_s11E=c)
    T = np.array([-10.0, 60.0])
    got = tm.capacitance_drift(patch, plate, model, T, arm="surface")  # the by-hand arm: h / 2
    mat = tm.material_drift(patch.material, model, T)
    ref = _by_hand(patch.material, patch, plate, a, b, c, 0.0)
    for i, t in enumerate(T):
        h = _by_hand(patch.material, patch, plate, a, b, c, t - 25.0)
        assert got.drift_blocked[i] == pytest.approx(h[0] / ref[0] - 1, rel=1e-9)
        assert got.drift_lowfreq[i] == pytest.approx(h[1] / ref[1] - 1, rel=1e-9)
        assert got.drift_gamma[i] == pytest.approx(h[2] / ref[2] - 1, rel=1e-9)
        assert mat.eps_planar[i] == pytest.approx(h[3] / ref[3] - 1, rel=1e-9)
        assert mat.e31[i] == pytest.approx(h[4] / ref[4] - 1, rel=1e-9)
        assert mat.k31[i] == pytest.approx(h[5] / ref[5] - 1, rel=1e-9)
    # the coupling grows (b > (a + c) / 2), so the clamped permittivity drifts less than the free one
    assert np.all(np.abs(mat.eps_planar) < np.abs(mat.eps33T))


def test_benchmark_window_for_five_percent_is_twelve_and_a_half_kelvin(bench):
    # linear, constant coupling: |tc dT| = 0.05  =>  dT = 0.05 / 4e-3 = 12.5 K about 25 degC
    patch, plate = bench
    w = tm.drift_temperature_window(patch, plate, tm.temperature_model_by_name("PZT5A"), 0.05)
    assert (w.T_low, w.T_high) == (pytest.approx(12.5, abs=1e-6), pytest.approx(37.5, abs=1e-6))
    assert not (w.limited_low or w.limited_high)


def test_window_of_a_nonlinear_model_matches_a_root_of_the_closed_form(bench):
    patch, plate = bench
    a, b, c = 4e-3, 2.5e-3, 6e-4
    model = tm.TemperatureModel(tc_eps33T=a, tc_d31=b, tc_s11E=c)
    ref = _by_hand(patch.material, patch, plate, a, b, c, 0.0)[1]

    def f(dT, sign):
        return _by_hand(patch.material, patch, plate, a, b, c, dT)[1] / ref - 1 - sign * 0.05

    w = tm.drift_temperature_window(patch, plate, model, 0.05, which="lowfreq", arm="surface")
    assert w.T_high == pytest.approx(25 + brentq(f, 0, 100, args=(1,), xtol=1e-12), abs=1e-6)
    assert w.T_low == pytest.approx(25 + brentq(f, -45, 0, args=(-1,), xtol=1e-12), abs=1e-6)


def test_window_stops_at_the_validity_range(bench):
    patch, plate = bench
    w = tm.drift_temperature_window(patch, plate, tm.TemperatureModel(tc_eps33T=1e-4), 0.05)
    assert (w.T_low, w.T_high, w.limited_low, w.limited_high) == (-20.0, 125.0, True, True)


def test_tabulated_model_returns_its_points_and_interpolates_linearly():
    table = ((-20.0, 0.85, 0.9, 0.99), (25.0, 1.0, 1.0, 1.0), (125.0, 1.5, 1.3, 1.02))
    model = tm.TemperatureModel(table=table)
    eps, d, s = model.ratios(np.array([-20.0, 25.0, 125.0, 75.0]))
    np.testing.assert_allclose(eps, [0.85, 1.0, 1.5, 1.25])
    np.testing.assert_allclose(d, [0.9, 1.0, 1.3, 1.15])
    np.testing.assert_allclose(s, [0.99, 1.0, 1.02, 1.01])


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({}, "exactly one"),
        ({"tc_eps33T": 1e-3, "table": ((-20, 1, 1, 1), (125, 1, 1, 1))}, "exactly one"),
        ({"tc_eps33T": 1e-3, "T_range": (30.0, 40.0)}, "T_range"),
        ({"tc_eps33T": 0.05}, "non-positive"),
        ({"table": ((-20, 0.9, 1, 1), (125, 1.1, 1, 1))}, "1 at T_ref"),
        ({"table": ((0, 1, 1, 1), (125, 1, 1, 1))}, "span"),
    ],
)
def test_invalid_models_are_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        tm.TemperatureModel(**kwargs)


def test_temperature_outside_the_figures_is_refused(bench):
    patch, plate = bench
    with pytest.raises(ValueError, match="T_range"):
        tm.capacitance_drift(patch, plate, tm.temperature_model_by_name("PZT5A"), [150.0])
    with pytest.raises(ValueError, match="valid names"):
        tm.temperature_model_by_name("PZT8")
