"""One-port algebra: numeric vs closed forms, polynomials vs sympy, properties, bad input."""

import math

import numpy as np
import pytest
import sympy
from _helpers import CN, TABLE1, eq38_closed_form, rel
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from shuntcircuit.circuits import C, Element, L, OnePort, Parallel, R, Series, eq38, normalise_rational

F = np.geomspace(10.0, 10e3, 201)


# --- Eq. (38) -----------------------------------------------------------------------------------------
@pytest.mark.parametrize("patch", sorted(TABLE1))
def test_eq38_matches_hand_closed_form(patch):
    Ro, Lo1, Co, Lo2 = TABLE1[patch]
    z = eq38(Ro=Ro, Lo1=Lo1, Co=Co, Lo2=Lo2, Cn=CN)
    assert rel(z.impedance(F), eq38_closed_form(F, Ro, Lo1, Co, Lo2, CN)) < 1e-12


@pytest.mark.parametrize("patch", sorted(TABLE1))
def test_eq38_polynomials_match_closed_form(patch):
    Ro, Lo1, Co, Lo2 = TABLE1[patch]
    num, den = eq38(Ro=Ro, Lo1=Lo1, Co=Co, Lo2=Lo2, Cn=CN).polynomials()
    s = 2j * np.pi * F
    assert rel(np.polyval(num, s) / np.polyval(den, s), eq38_closed_form(F, Ro, Lo1, Co, Lo2, CN)) < 1e-10


def test_eq38_polynomials_coefficients_by_hand():
    # Clearing fractions in Eq. (38) by hand (numerator and denominator times s Co (Lo1 s + Ro)):
    # num = Co Lo1 Lo2 s^3 + Co Ro (Lo1 + Lo2) s^2 + Lo1 s + Ro
    # den = s [Cn Co Lo1 Lo2 s^3 + Cn Co Ro (Lo1 + Lo2) s^2 + (Cn + Co) Lo1 s + (Cn + Co) Ro]
    Ro, Lo1, Co, Lo2 = TABLE1["P1"]
    Cn = CN
    num_h = np.array([Co * Lo1 * Lo2, Co * Ro * (Lo1 + Lo2), Lo1, Ro])
    den_h = np.array([Cn * Co * Lo1 * Lo2, Cn * Co * Ro * (Lo1 + Lo2), (Cn + Co) * Lo1, (Cn + Co) * Ro, 0.0])
    num_h, den_h = num_h / den_h[0], den_h / den_h[0]
    num, den = eq38(Ro=Ro, Lo1=Lo1, Co=Co, Lo2=Lo2, Cn=Cn).polynomials()
    np.testing.assert_allclose(num, num_h, rtol=1e-12)
    np.testing.assert_allclose(den, den_h, rtol=1e-12, atol=0)
    yn, yd = eq38(Ro=Ro, Lo1=Lo1, Co=Co, Lo2=Lo2, Cn=Cn).admittance_polynomials()
    assert yn is not None and np.array_equal(yn, den) and np.array_equal(yd, num)


@pytest.mark.slow
def test_eq38_symbolic_matches_numeric_and_sympy_polynomials():
    Ro, Lo1, Co, Lo2 = TABLE1["P2"]
    z = eq38(Ro=Ro, Lo1=Lo1, Co=Co, Lo2=Lo2, Cn=CN)
    zs = z.expr_symbolic
    names = {sym.name for sym in zs.free_symbols}
    assert names == {"s", "Ro", "Lo1", "Co", "Lo2", "Cn"}
    # symbolic form, values substituted by name (lcapy symbols carry assumptions)
    vals = {"Ro": Ro, "Lo1": Lo1, "Co": Co, "Lo2": Lo2, "Cn": CN}
    sub = {sym: vals[sym.name] for sym in zs.free_symbols if sym.name in vals}
    s = z.s
    fz = sympy.lambdify(s, zs.subs(sub), "numpy")
    assert rel(fz(2j * np.pi * F), eq38_closed_form(F, Ro, Lo1, Co, Lo2, CN)) < 1e-10
    # numeric expr: rational function num/den with leading den coefficient 1
    e = z.expr
    num, den = sympy.fraction(e)
    pn, pd = sympy.Poly(num, s), sympy.Poly(den, s)
    assert float(pd.LC()) == pytest.approx(1.0, rel=1e-15)
    cn = np.array([float(c) for c in pn.all_coeffs()])
    cd = np.array([float(c) for c in pd.all_coeffs()])
    n2, d2 = z.polynomials()
    np.testing.assert_allclose(cn, n2, rtol=1e-12)
    np.testing.assert_allclose(cd, d2, rtol=1e-12, atol=1e-300)


def test_eq38_signature_keywords_and_names():
    z = eq38(Ro=1e3, Lo1=1.0, Co=-1e-7, Lo2=-0.1, Cn=-1e-7)
    assert z.values() == {"Cn": -1e-7, "Ro": 1e3, "Lo1": 1.0, "Co": -1e-7, "Lo2": -0.1}
    assert z.has_negative
    with pytest.raises(ValueError, match="Lo1"):
        eq38(Ro=1e3, Lo1=math.nan, Co=-1e-7, Lo2=-0.1, Cn=-1e-7)


# --- polynomials ------------------------------------------------------------------------------------
def test_polynomials_elements():
    assert [a.tolist() for a in R(5.0).polynomials()] == [[5.0], [1.0]]
    assert [a.tolist() for a in L(2.0).polynomials()] == [[2.0, 0.0], [1.0]]
    num, den = C(4.0).polynomials()
    assert num.tolist() == [0.25] and den.tolist() == [1.0, 0.0]


def test_polynomials_reduce_common_power_of_s():
    # 1/(C1 s) + 1/(C2 s) = (C1 + C2) / (C1 C2 s): the raw product carries a common s
    z = C(2.0) + C(3.0)
    num, den = z.polynomials()
    np.testing.assert_allclose(num, [5.0 / 6.0])
    np.testing.assert_allclose(den, [1.0, 0.0])
    num_r, den_r = z.polynomials(reduce=False)
    assert num_r.size == 2 and den_r.size == 3 and num_r[-1] == 0 and den_r[-1] == 0 and den_r[0] == 1.0
    # L1 | L2 = L1 L2 s / (L1 + L2)
    num, den = (L(2.0) | L(3.0)).polynomials()
    np.testing.assert_allclose(num, [1.2, 0.0])
    np.testing.assert_allclose(den, [1.0])


def test_polynomials_exact_cancellation_and_degenerate():
    num, den = (L(1.0) + L(-1.0)).polynomials()  # identically zero impedance
    assert num.tolist() == [0.0] and den.tolist() == [1.0]
    with pytest.raises(ValueError, match="short circuit"):
        (L(1.0) + L(-1.0)).admittance_polynomials()
    with pytest.raises(ValueError, match="open circuit"):
        (C(1e-6) | C(-1e-6)).polynomials()
    # R + L - L: leading zero dropped -> constant R
    num, den = (R(3.0) + L(1.0) + L(-1.0)).polynomials()
    assert num.tolist() == [3.0] and den.tolist() == [1.0]
    with pytest.raises(ValueError, match="identically zero"):
        normalise_rational([1.0], [0.0, 0.0])


def test_polynomials_keep_hidden_common_factor_of_z_parallel_z():
    # (R + L) | (R + L) = (R + L)/2, but the structural form keeps the factor (L s + R) twice (documented)
    z = R(2.0) + L(1.0)
    num, den = (z | z).polynomials()
    assert num.size == 3 and den.size == 2
    np.testing.assert_allclose(num, np.convolve([1.0, 2.0], [1.0, 2.0]) / 2.0)
    np.testing.assert_allclose(den, [1.0, 2.0])


# --- hypothesis: random trees -----------------------------------------------------------------------
def _value():
    # magnitudes 1e-2..1e2 with sign: well conditioned around s ~ j
    return st.tuples(st.floats(-2, 2), st.booleans()).map(lambda t: (10 ** t[0]) * (-1 if t[1] else 1))


def _leaf(allow_negative=True):
    kinds = st.sampled_from(["R", "L", "C"])
    val = _value() if allow_negative else _value().map(abs)
    return st.builds(lambda k, x: Element(k, x), kinds, val)


def _tree(allow_negative=False):
    return st.recursive(
        _leaf(allow_negative),
        lambda ch: st.one_of(
            st.tuples(ch, ch).map(lambda t: t[0] + t[1]), st.tuples(ch, ch).map(lambda t: t[0] | t[1])
        ),
        max_leaves=6,
    )


S_TEST = 2j * np.pi * np.array([0.013, 0.17, 1.3, 11.0])
F_TEST = np.array([0.013, 0.17, 1.3, 11.0])


def close(a, b, tol=1e-9):
    a, b = np.asarray(a), np.asarray(b)
    return np.all(np.abs(a - b) <= tol * (np.abs(a) + np.abs(b)) + 1e-300)


@pytest.mark.slow
@settings(max_examples=60, deadline=None)
@given(_tree(), _tree(), _tree())
def test_series_parallel_commutative_associative(a, b, c):
    zab = (a + b).impedance(F_TEST)
    assert close(zab, (b + a).impedance(F_TEST))
    assert close(zab, a.impedance(F_TEST) + b.impedance(F_TEST))
    assert close((a | b).impedance(F_TEST), (b | a).impedance(F_TEST))
    assert close(((a + b) + c).impedance(F_TEST), (a + (b + c)).impedance(F_TEST))
    assert close(((a | b) | c).impedance(F_TEST), (a | (b | c)).impedance(F_TEST))
    # admittances add in parallel
    ya = 1 / a.impedance(F_TEST) + 1 / b.impedance(F_TEST) + 1 / c.impedance(F_TEST)
    assert close((a | b | c).admittance(F_TEST), ya)


@settings(max_examples=40, deadline=None)
@given(_tree(), st.integers(2, 5))
def test_parallel_with_itself_and_series_of_n(z, n):
    zf = z.impedance(F_TEST)
    assert close((z | z).impedance(F_TEST), zf / 2)
    chain = z
    bank = z
    for _ in range(n - 1):
        chain = chain + z
        bank = bank | z
    assert close(chain.impedance(F_TEST), n * zf)
    assert close(bank.impedance(F_TEST), zf / n)


@pytest.mark.slow
@settings(max_examples=80, deadline=None)
@given(_tree(allow_negative=True))
def test_polynomials_agree_with_impedance(z):
    with np.errstate(divide="ignore", invalid="ignore"):
        zs = z.impedance_s(S_TEST)
    # a pole or zero on a test point (possible with negative values): assume() lets hypothesis count the
    # discarded draws and fail the health check if nearly all are discarded (a silent return would not)
    assume(np.all(np.isfinite(zs)) and not np.any(np.abs(zs) < 1e-9))
    try:
        num, den = z.polynomials()
    except ValueError:
        assume(False)  # identically open circuit
    assert den[0] == 1.0
    zp = np.polyval(num, S_TEST) / np.polyval(den, S_TEST)
    assert close(zp, zs, 1e-7)


@pytest.mark.slow
def test_polynomials_vs_sympy_random_trees():
    """Coefficients against sympy's exact rational arithmetic on the same trees (few, sympy is slow)."""
    rng = np.random.default_rng(7)
    s = sympy.Symbol("s")

    def rand_tree(depth):
        if depth == 0 or rng.random() < 0.3:
            k = ["R", "L", "C"][rng.integers(3)]
            return Element(k, float(rng.integers(1, 9)) * (-1) ** int(rng.integers(2)))
        a, b = rand_tree(depth - 1), rand_tree(depth - 1)
        return a + b if rng.random() < 0.5 else a | b

    def to_sym(node):
        if isinstance(node, Element):
            x = sympy.Rational(node.value)
            return {"R": x, "L": x * s, "C": 1 / (x * s)}[node.kind]
        parts = [to_sym(p) for p in node.parts]
        if isinstance(node, Series):
            return sympy.Add(*parts)
        return 1 / sympy.Add(*[1 / p for p in parts])

    checked = 0
    for _ in range(12):
        z = rand_tree(3)
        zs = sympy.cancel(sympy.together(to_sym(z)))
        if zs == 0 or zs.has(sympy.zoo):
            continue
        try:
            num, den = z.polynomials()
        except ValueError:
            continue
        # compare as rational functions: num * den_sym == den * num_sym exactly up to rounding
        n_sym, d_sym = sympy.fraction(zs)
        lhs = sympy.Poly(sum(sympy.Float(c, 17) * s**i for i, c in enumerate(num[::-1])) * d_sym, s)
        rhs = sympy.Poly(sum(sympy.Float(c, 17) * s**i for i, c in enumerate(den[::-1])) * n_sym, s)
        diff = np.array([float(c) for c in (lhs - rhs).all_coeffs()])
        scale = max(float(c) for c in [abs(x) for x in lhs.all_coeffs()] + [1.0])
        assert np.max(np.abs(diff)) <= 1e-10 * scale
        checked += 1
    assert checked >= 6


@pytest.mark.slow
def test_polynomials_match_lcapy_expr_for_nested_tree():
    z = (R(10.0, "Ra") | C(1e-3, "Ca")) + (L(0.5, "La") | (R(3.0, "Rb") + C(2e-3, "Cb")))
    num, den = z.polynomials()
    e = z.expr
    s = z.s
    pn, pd = (sympy.Poly(x, s) for x in sympy.fraction(e))
    np.testing.assert_allclose([float(c) for c in pn.all_coeffs()], num, rtol=1e-12)
    np.testing.assert_allclose([float(c) for c in pd.all_coeffs()], den, rtol=1e-12)


# --- structure and names ------------------------------------------------------------------------------
def test_flattening_and_repr():
    a, b, c = R(1.0), L(2.0), C(3.0)
    z = a + b + c
    assert isinstance(z, Series) and len(z.parts) == 3
    p = a | b | c
    assert isinstance(p, Parallel) and len(p.parts) == 3
    assert repr(R(1.0, "Rx")) == "R(1.0, name='Rx')"


def test_named_is_deterministic_and_checks_duplicates():
    z = R(1.0) + R(2.0, "R1") + C(1e-6)
    assert z.values() == {"R2": 1.0, "R1": 2.0, "C1": 1e-6}
    with pytest.raises(ValueError, match="Rx"):
        (R(1.0, "Rx") + R(2.0, "Rx")).named()
    # same name and value is the same element: fine
    assert (R(1.0, "Rx") | R(1.0, "Rx")).values() == {"Rx": 1.0}


def test_vectorised_shape():
    f = np.array([[10.0, 20.0], [30.0, 40.0]])
    z = (R(1.0) + L(1e-3)).impedance(f)
    assert z.shape == (2, 2) and z.dtype == complex
    np.testing.assert_allclose(z, 1.0 + 2j * np.pi * f * 1e-3)
    assert np.ndim(C(1e-6).impedance(100.0)) == 0


# --- bad input ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, 0.0, "1k", None, True])
@pytest.mark.parametrize("make", [R, L, C])
def test_bad_element_values(make, bad):
    with pytest.raises((ValueError, TypeError), match="value"):
        make(bad)


@pytest.mark.parametrize("name", ["", "1R", "R 1", "R;1", "R\n.control", ".shell", "a" * 40, "R-1", 5])
def test_bad_element_names(name):
    with pytest.raises(ValueError, match="element name"):
        R(1.0, name)


def test_bad_kind():
    with pytest.raises(ValueError, match="kind"):
        Element("X", 1.0)


@pytest.mark.parametrize("other", [1.0, 3, "R", None, np.float64(2.0)])
def test_non_oneport_operands(other):
    with pytest.raises(TypeError, match="operand of '\\+' must be a OnePort"):
        R(1.0) + other
    with pytest.raises(TypeError, match="operand of '\\|' must be a OnePort"):
        R(1.0) | other
    if not isinstance(other, np.float64):  # numpy scalars broadcast their own operator first
        with pytest.raises(TypeError, match="left operand"):
            other + R(1.0)
        with pytest.raises(TypeError, match="left operand"):
            other | R(1.0)


def test_bad_composites():
    with pytest.raises(ValueError, match="two or more"):
        Series((R(1.0),))
    with pytest.raises(TypeError, match="part 1"):
        Parallel((R(1.0), 5.0))


@pytest.mark.parametrize("f", [[], np.array([]), [10.0, -1.0], 0.0, [math.nan], [10.0, math.inf], "abc"])
def test_bad_frequencies(f):
    with pytest.raises((ValueError, TypeError), match="f "):
        (R(1.0) + C(1e-6)).impedance(f)


def test_oneport_base_is_abstract():
    with pytest.raises(NotImplementedError):
        OnePort().impedance_s(1j)
