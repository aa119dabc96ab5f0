"""Antoniou GIC synthetic inductor: lcapy solution vs hand nodal analysis, finite gain, stability claim."""

import math

import numpy as np
import pytest
import sympy

from shuntcircuit.circuits import R
from shuntcircuit.circuits.gic import GIC, gic_generic, gic_impedance_symbolic

F = np.geomspace(10.0, 10e3, 61)


def hand_nodal():
    """Nodal analysis of the documented topology, solved by sympy (independent of lcapy).

    Chain 1-Z1-2-Z2-3-Z3-4-Z4-5-Z5-0; OA1 output 2 (+5, -3), OA2 output 4 (+1, -3); op-amp inputs draw no
    current, outputs are ideal voltage sources.
    """
    V1, V2, V3, V4, V5, I = sympy.symbols("V1 V2 V3 V4 V5 I")
    Z1, Z2, Z3, Z4, Z5, A1, A2 = sympy.symbols("Z1 Z2 Z3 Z4 Z5 A1 A2")
    eqs = [
        sympy.Eq(I, (V1 - V2) / Z1),  # port current flows into Z1 (OA2 + input draws none)
        sympy.Eq((V2 - V3) / Z2, (V3 - V4) / Z3),  # KCL at node 3 (two - inputs draw none)
        sympy.Eq((V4 - V5) / Z4, V5 / Z5),  # KCL at node 5 (OA1 + input draws none)
        sympy.Eq(V2, A1 * (V5 - V3)),
        sympy.Eq(V4, A2 * (V1 - V3)),
    ]
    sol = sympy.solve(eqs, [V2, V3, V4, V5, I], dict=True)[0]
    return sympy.simplify(V1 / sol[I])


@pytest.mark.slow
def test_lcapy_matches_hand_nodal_analysis_and_closed_form():
    z, S = gic_generic()
    zh = hand_nodal()
    zl = z.xreplace({sym: sympy.Symbol(name) for name, sym in S.items()})
    assert sympy.simplify(zl - zh) == 0
    Z1, Z2, Z3, Z4, Z5, A1, A2 = sympy.symbols("Z1 Z2 Z3 Z4 Z5 A1 A2")
    # the closed form in gic.py's docstring
    q = A1 * Z3 * (Z4 + Z5) + A2 * Z2 * (Z4 + Z5) + (Z2 + Z3) * (Z4 + Z5)
    doc = Z1 * (A1 * A2 * Z3 * Z5 + q) / (A1 * A2 * Z2 * Z4 + q)
    assert sympy.simplify(zh - doc) == 0
    # ideal op-amps: Z1 Z3 Z5 / (Z2 Z4)
    lim = sympy.limit(sympy.limit(zh, A1, sympy.oo), A2, sympy.oo)
    assert sympy.simplify(lim - Z1 * Z3 * Z5 / (Z2 * Z4)) == 0


@pytest.mark.slow
def test_ideal_is_inductor_s_c_r_squared():
    g = GIC(0.5, 2e3)
    assert g.C == pytest.approx(0.5 / 4e6, rel=1e-15)
    np.testing.assert_allclose(g.impedance(F), 2j * np.pi * F * g.C * 2e3**2, rtol=1e-14)
    z = gic_impedance_symbolic()
    names = {s.name: s for s in z.free_symbols}
    assert sympy.simplify(z - names["L"] * names["s"]) == 0
    zA = gic_impedance_symbolic(A0="A")
    names = {s.name: s for s in zA.free_symbols}
    assert sympy.simplify(sympy.limit(zA, names["A"], sympy.oo) - names["L"] * names["s"]) == 0


@pytest.mark.slow
@pytest.mark.parametrize("A0,GBW", [(1e5, None), (1e5, 1e6), (300.0, 1e5)])
def test_finite_gain_numeric_equals_symbolic_and_polynomials(A0, GBW):
    g = GIC(1.5, 4.7e3, "G3", A0=A0, GBW=GBW)
    zs = gic_impedance_symbolic(1.5, 4.7e3, A0=A0, GBW=GBW)
    s = next(x for x in zs.free_symbols if x.name == "s")
    sv = 2j * np.pi * F
    expect = sympy.lambdify(s, zs, "numpy")(sv)
    np.testing.assert_allclose(g.impedance(F), expect, rtol=1e-11)
    num, den = g.polynomials()
    np.testing.assert_allclose(np.polyval(num, sv) / np.polyval(den, sv), expect, rtol=1e-9)
    # through a tree: expr uses the GIC symbols and parameters()
    tree = R(100.0, "Rs") + g
    assert {"L_G3", "R_G3", "A0_G3"} <= set(tree.parameters())
    fz = sympy.lambdify(tree.s, tree.expr, "numpy")
    np.testing.assert_allclose(fz(sv), 100.0 + expect, rtol=1e-9)


def test_dc_series_resistance_with_finite_gain():
    # s -> 0: Z_in -> 2 R (A + 1) / (A^2 + 2 (A + 1)) ~ 2 R / A (hand limit of the closed form)
    A0, r = 1e4, 1e4
    g = GIC(1.0, r, A0=A0)
    z0 = g.impedance(1e-9)
    assert z0.real == pytest.approx(2 * r * (A0 + 1) / (A0**2 + 2 * (A0 + 1)), rel=1e-6)


def test_stable_open_short_and_loaded_with_single_pole_op_amps():
    g = GIC(1.0, 1e4, A0=1e5, GBW=1e6)
    num, den = g.polynomials()
    assert np.all(np.roots(den).real < 0)  # open port: poles of Z_in
    assert np.all(np.roots(num).real < 0)  # shorted port: zeros of Z_in
    # loaded by 100 ohm + 100 nF: Z_in + Z_load = 0 -> num (C s) + den (R C s + 1) = 0
    char = np.polyadd(np.convolve(num, [1e-7, 0.0]), np.convolve(den, [1e-5, 1.0]))
    assert np.all(np.roots(char).real < 0)


@pytest.mark.parametrize(
    "kw,match",
    [
        (dict(L=0.0), "L"),
        (dict(L=-1.0), "L"),
        (dict(L=math.nan), "L"),
        (dict(R=0.0), "R"),
        (dict(R=math.inf), "R"),
        (dict(name="G 1"), "GIC name"),
        (dict(GBW=1e6), "GBW needs A0"),
        (dict(A0=-1.0), "A0"),
    ],
)
def test_bad_input(kw, match):
    args = dict(L=1.0) | kw
    with pytest.raises((ValueError, TypeError), match=match):
        GIC(**args)
