"""NIC (Fig. 12, Eqs. 39-41): lcapy controlled-source solution vs hand node equations, limits, numbers."""

import math

import numpy as np
import pytest
import sympy

from shuntcircuit.circuits import NIC, C, L, R, nic_impedance, nic_impedance_symbolic
from shuntcircuit.circuits.nic import nic_generic

F = np.geomspace(10.0, 10e3, 101)


def node_equation_solution():
    """Independent derivation: nodal analysis of Fig. 12 by hand, solved with sympy (no lcapy).

    Unknowns: output voltage Vo, inverting-input voltage Vm, port current I (into p) for port voltage V.
    """
    V, Vo, Vm, I, A, Zn, R1, R2 = sympy.symbols("V Vo Vm I A Zn R1 R2")
    eqs = [
        sympy.Eq(Vo, A * (V - Vm)),  # op-amp: + input at p, - input at m
        sympy.Eq((Vo - Vm) / R2, Vm / R1),  # no current into the - input
        sympy.Eq(I, (V - Vo) / Zn),  # no current into the + input: all of I flows through Zn
    ]
    sol = sympy.solve(eqs, [Vo, Vm, I], dict=True)[0]
    return sympy.simplify(V / sol[I]), dict(A=A, Zn=Zn, R1=R1, R2=R2, V=V, Vo=Vo, sol=sol)


def _by_name(expr, mapping):
    return expr.xreplace({s: mapping[s.name] for s in expr.free_symbols if s.name in mapping})


@pytest.mark.slow
def test_lcapy_controlled_source_matches_hand_nodal_analysis():
    z_lcapy, syms = nic_generic()
    assert set(syms) == {"Zn", "R1", "R2", "A"}
    z_hand, hs = node_equation_solution()
    common = {k: hs[k] for k in ("A", "Zn", "R1", "R2")}
    assert sympy.simplify(_by_name(z_lcapy, common) - z_hand) == 0


@pytest.mark.slow
def test_eq39_eq40_ideal_op_amp():
    _, hs = node_equation_solution()
    A, V, R1, R2, Zn = hs["A"], hs["V"], hs["R1"], hs["R2"], hs["Zn"]
    vo = sympy.limit(hs["sol"][hs["Vo"]], A, sympy.oo)
    assert sympy.simplify(vo - V * (1 + R2 / R1)) == 0  # Eq. (39)
    minus_i = -sympy.limit(hs["sol"][sympy.Symbol("I")], A, sympy.oo)
    assert sympy.simplify(minus_i - V * (R2 / R1) / Zn) == 0  # Eq. (40)
    # Eq. (41) with the sign that follows from (40): Z_in = V / I = -Zn R1 / R2 (the paper writes V/(-I))
    assert sympy.simplify(V / -minus_i + Zn * R1 / R2) == 0


@pytest.mark.slow
def test_symbolic_limit_gives_minus_zn_r1_over_r2():
    z = nic_impedance_symbolic("Zn", "R1", "R2", A0="A")
    A = next(s for s in z.free_symbols if s.name == "A")
    lim = sympy.limit(z, A, sympy.oo)
    names = {s.name: s for s in lim.free_symbols}
    assert sympy.simplify(lim + names["Zn"] * names["R1"] / names["R2"]) == 0
    ideal = nic_impedance_symbolic("Zn", "R1", "R2")
    assert sympy.simplify(ideal - lim) == 0


@pytest.mark.slow
@pytest.mark.parametrize("A0,GBW", [(2e5, None), (2e5, 1e6), (50.0, 3e3)])
def test_symbolic_finite_gain_equals_numeric(A0, GBW):
    zn = R(1e3, "Ra") + C(1e-7, "Ca")
    R1, R2 = 4.7e3, 10e3
    z = nic_impedance_symbolic(zn, R1, R2, A0=A0, GBW=GBW)
    s = next(iter(x for x in z.free_symbols if x.name == "s"))
    fz = sympy.lambdify(s, z, "numpy")
    expect = fz(2j * np.pi * F)
    got = nic_impedance(zn, R1, R2, A0=A0, GBW=GBW, f=F)
    np.testing.assert_allclose(got, expect, rtol=1e-11)
    # the OnePort NIC gives the same numbers, its polynomials too
    u = NIC(zn, R1, R2, "U7", A0=A0, GBW=GBW)
    np.testing.assert_allclose(u.impedance(F), expect, rtol=1e-11)
    num, den = u.polynomials()
    sv = 2j * np.pi * F
    np.testing.assert_allclose(np.polyval(num, sv) / np.polyval(den, sv), expect, rtol=1e-9)


@pytest.mark.slow
def test_nic_expr_through_lcapy_tree_matches_numeric():
    u = NIC(C(1e-7, "Cx") + L(0.2, "Lx"), 10e3, 22e3, "U1", A0=1e5, GBW=1e6)
    tree = R(1e3, "Ro") + u
    e = tree.expr
    fz = sympy.lambdify(tree.s, e, "numpy")
    np.testing.assert_allclose(fz(2j * np.pi * F), tree.impedance(F), rtol=1e-10)
    names = {s.name for s in tree.expr_symbolic.free_symbols}
    assert names == {"s", "Ro", "Cx", "Lx", "R1_U1", "R2_U1", "A0_U1", "GBW_U1"}
    assert tree.parameters()["GBW_U1"] == 1e6


def test_ideal_numeric_forms():
    zn = (R(100.0) | L(1e-2)) + C(1e-6)
    zv = zn.impedance(F)
    np.testing.assert_allclose(nic_impedance(zv, 1e3, 2e3), -zv / 2, rtol=1e-15)
    np.testing.assert_allclose(nic_impedance(zn, 1e3, 2e3, f=F), -zv / 2, rtol=1e-15)
    num, den = NIC(zn, 1e3, 2e3).polynomials()
    n0, d0 = zn.polynomials()
    np.testing.assert_allclose(num, -n0 / 2)
    np.testing.assert_allclose(den, d0)


def test_finite_gain_first_order_deviation():
    # Z_in = -Zn R1/R2 (1 + (R1+R2)/(A R1)) / (1 - (R1+R2)/(A R2))
    #      = -Zn R1/R2 [1 + (R1+R2)^2/(A R1 R2) + O(1/A^2)]
    R1, R2, A0 = 3e3, 7e3, 1e6
    zv = np.array([100.0 + 50j, -3j, 1e4])
    got = nic_impedance(zv, R1, R2, A0=A0)
    ideal = -zv * R1 / R2
    dev = got / ideal - 1
    np.testing.assert_allclose(dev, (R1 + R2) ** 2 / (A0 * R1 * R2), rtol=1e-5)
    # the large-gain limit is the ideal value
    np.testing.assert_allclose(nic_impedance(zv, R1, R2, A0=1e13), ideal, rtol=1e-11)


def test_single_pole_dc_limit_and_high_frequency():
    zv = np.full(3, 1e3 + 0j)
    f = np.array([1e-3, 1e-2, 1e-1])
    # far below the open-loop pole GBW/A0 = 10 Hz the gain is A0
    np.testing.assert_allclose(
        nic_impedance(zv, 1e3, 1e3, A0=1e5, GBW=1e6, f=f), nic_impedance(zv, 1e3, 1e3, A0=1e5), rtol=1e-6
    )
    # far above GBW the op-amp gain vanishes: Z_in -> Zn (the op-amp output does nothing)
    np.testing.assert_allclose(nic_impedance(zv, 1e3, 1e3, A0=1e5, GBW=1e6, f=1e12), zv, rtol=1e-5)


# --- bad input ---------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "kw,match",
    [
        (dict(R1=0.0), "R1"),
        (dict(R1=-1.0), "R1"),
        (dict(R2=math.nan), "R2"),
        (dict(R2=math.inf), "R2"),
        (dict(A0=0.0), "A0"),
        (dict(A0=-5.0), "A0"),
        (dict(GBW=1e6), "GBW needs A0"),
        (dict(A0=1e5, GBW=-1.0), "GBW"),
    ],
)
def test_bad_parameters(kw, match):
    args = dict(R1=1e3, R2=1e3) | kw
    with pytest.raises((ValueError, TypeError), match=match):
        nic_impedance(np.ones(3), f=F[:3], **args)
    with pytest.raises((ValueError, TypeError), match=match):
        NIC(R(1.0), **args)


def test_bad_zn_and_f():
    with pytest.raises(ValueError, match="Zn must be finite"):
        nic_impedance([1.0, math.nan], 1e3, 1e3)
    with pytest.raises(ValueError, match="Zn must contain"):
        nic_impedance([], 1e3, 1e3)
    with pytest.raises(TypeError, match="Zn must be"):
        nic_impedance(["a"], 1e3, 1e3)
    with pytest.raises(ValueError, match="f .*required"):
        nic_impedance(R(1.0), 1e3, 1e3)
    with pytest.raises(ValueError, match="f .*required"):
        nic_impedance([1.0], 1e3, 1e3, A0=1e5, GBW=1e6)
    with pytest.raises(ValueError, match="f must be > 0"):
        nic_impedance(R(1.0), 1e3, 1e3, f=[-1.0])
    with pytest.raises(TypeError, match="Zn must be a OnePort"):
        NIC(1.0, 1e3, 1e3)
    with pytest.raises(ValueError, match="NIC name"):
        NIC(R(1.0), 1e3, 1e3, name="U1\n.control")
    with pytest.raises(ValueError, match="names must be unique"):
        (NIC(R(1.0), 1e3, 1e3, "U1") + NIC(C(1e-6), 1e3, 1e3, "U1")).named()


def test_single_pole_nic_is_open_circuit_unstable_short_circuit_stable():
    # docs/circuits.md (Linvill): RHP pole at s = wp (A0 R2 - R1 - R2)/(R1 + R2), LHP zero
    R1, R2, A0, GBW = 1e3, 2e3, 1e5, 1e6
    num, den = NIC(R(500.0), R1, R2, A0=A0, GBW=GBW).polynomials()
    wp = 2 * np.pi * GBW / A0
    np.testing.assert_allclose(np.roots(den), [wp * (A0 * R2 - R1 - R2) / (R1 + R2)], rtol=1e-12)
    np.testing.assert_allclose(np.roots(num), [-wp * (R1 + R2 + A0 * R1) / (R1 + R2)], rtol=1e-12)
