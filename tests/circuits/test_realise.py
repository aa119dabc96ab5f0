"""Realisation of negative elements with NICs (Fig. 13, Eqs. 42-43)."""

import numpy as np
import pytest
import sympy
from _helpers import CN, TABLE1, eq38_closed_form, rel
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from shuntcircuit.circuits import NIC, C, Element, L, Parallel, R, Series, eq38, floating_nics, realise

F = np.geomspace(10.0, 10e3, 201)


@pytest.mark.parametrize("patch", sorted(TABLE1))
def test_eq38_realisation_structure_matches_fig13(patch):
    Ro, Lo1, Co, Lo2 = TABLE1[patch]
    t = realise(eq38(Ro=Ro, Lo1=Lo1, Co=Co, Lo2=Lo2, Cn=CN))
    assert not t.has_negative
    assert sorted(n.name for n in t.nics()) == ["U1", "U2"]
    u = {n.name: n for n in t.nics()}
    # U1: the negative series group Co + Lo2, magnitudes, names kept
    assert u["U1"].Zn == C(-Co, "Co") + L(-Lo2, "Lo2")
    # U2: the negative Cn
    assert u["U2"].Zn == C(-CN, "Cn")
    assert (u["U1"].R1, u["U1"].R2) == (10e3, 10e3)
    # NICs last in every series chain: no floating op-amp output
    assert floating_nics(t) == []
    assert isinstance(t, Parallel)
    series = next(p for p in t.parts if isinstance(p, Series))
    assert series.parts[-1] is u["U1"]
    # impedance preserved exactly with ideal op-amps: against the hand closed form of Eq. (38)
    assert rel(t.impedance(F), eq38_closed_form(F, Ro, Lo1, Co, Lo2, CN)) < 1e-12


def test_eq42_eq43_nic_impedances():
    Ro, Lo1, Co, Lo2 = TABLE1["P1"]
    t = realise(eq38(Ro=Ro, Lo1=Lo1, Co=Co, Lo2=Lo2, Cn=CN))
    u = {n.name: n for n in t.nics()}
    jw = 2j * np.pi * F
    C2, L1, C1 = -Co, -Lo2, -CN  # the paper's Fig. 13 names
    np.testing.assert_allclose(u["U1"].impedance(F), -(1 / (jw * C2) + jw * L1), rtol=1e-14)  # Eq. (42)
    np.testing.assert_allclose(u["U2"].impedance(F), -1 / (jw * C1), rtol=1e-14)  # Eq. (43)


def test_unequal_gain_resistors_scale_zn():
    Ro, Lo1, Co, Lo2 = TABLE1["P3"]
    z = eq38(Ro=Ro, Lo1=Lo1, Co=Co, Lo2=Lo2, Cn=CN)
    t = realise(z, R1=2e3, R2=8e3)  # k = 4: Zn = 4 |Z|
    u = {n.name: n for n in t.nics()}
    assert u["U1"].Zn == C(-Co / 4, "Co") + L(-Lo2 * 4, "Lo2")
    assert rel(t.impedance(F), z.impedance(F)) < 1e-12


def test_finite_gain_realisation_is_close_and_marked():
    Ro, Lo1, Co, Lo2 = TABLE1["P1"]
    z = eq38(Ro=Ro, Lo1=Lo1, Co=Co, Lo2=Lo2, Cn=CN)
    t = realise(z, A0=1e6, GBW=1e9)
    assert all(n.A0 == 1e6 and n.GBW == 1e9 for n in t.nics())
    d = rel(t.impedance(F), z.impedance(F))
    assert 0 < d < 1e-3


def test_general_rules():
    # lone negative element
    t = realise(R(-50.0, "Rn"))
    assert isinstance(t, NIC) and t.Zn == R(50.0, "Rn")
    # negative parallel group inside a mixed series: one NIC with the parallel of magnitudes, placed last
    z = (C(-1e-6, "Ca") | L(-1e-3, "La")) + R(10.0, "Rp")
    t = realise(z)
    assert isinstance(t, Series) and t.parts[0] == R(10.0, "Rp")
    assert t.parts[-1].Zn == (C(1e-6, "Ca") | L(1e-3, "La"))
    # two negative siblings in a parallel group -> one NIC of their parallel
    z = R(10.0, "Rp") | C(-1e-6, "Ca") | R(-30.0, "Rb")
    t = realise(z)
    assert [n.Zn for n in t.nics()] == [C(1e-6, "Ca") | R(30.0, "Rb")]
    # a passive one-port is returned unchanged (named)
    p = R(1.0) + C(1e-6)
    assert realise(p) == p.named()
    f = np.geomspace(1, 1e5, 31)
    for zz in [(C(-1e-6) | L(-1e-3)) + R(10.0), R(10.0) | C(-1e-6) | R(-30.0)]:
        assert rel(realise(zz).impedance(f), zz.impedance(f)) < 1e-12


def test_numbering_inner_first_and_floating_detection():
    # Series(mixed parallel, negative L): the parallel's NIC cannot sit at b as well -> floating, reported
    z = (R(10.0, "Ra") | C(-1e-6, "Ca")) + L(-1e-3, "La")
    t = realise(z)
    names = {n.name: n.Zn for n in t.nics()}
    assert names == {"U1": C(1e-6, "Ca"), "U2": L(1e-3, "La")}
    assert floating_nics(t) == ["U1"]


@pytest.mark.slow
def test_symbolic_expr_of_realised_tree_equals_original():
    z = eq38(Ro=2755.0, Lo1=3.215, Co=-98.02e-9, Lo2=-0.1645, Cn=CN)
    t = realise(z, R1=5e3, R2=15e3)
    s = t.s
    et = sympy.lambdify(s, t.expr, "numpy")(2j * np.pi * F)
    assert rel(et, eq38_closed_form(F, 2755.0, 3.215, -98.02e-9, -0.1645, CN)) < 1e-10
    nt, dt = t.polynomials()
    nz, dz = z.polynomials()
    np.testing.assert_allclose(nt, nz, rtol=1e-12)
    np.testing.assert_allclose(dt, dz, rtol=1e-12, atol=1e-300)


def _signed_tree():
    leaf = st.builds(
        lambda k, e, neg: Element(k, 10.0**e * (-1 if neg else 1)),
        st.sampled_from("RLC"),
        st.floats(-2, 2),
        st.booleans(),
    )
    return st.recursive(
        leaf,
        lambda ch: st.one_of(
            st.tuples(ch, ch).map(lambda t: t[0] + t[1]), st.tuples(ch, ch).map(lambda t: t[0] | t[1])
        ),
        max_leaves=7,
    )


@pytest.mark.slow
@settings(max_examples=60, deadline=None)
@given(_signed_tree(), st.floats(2.0, 5.0), st.floats(2.0, 5.0))
def test_realise_preserves_impedance_random(z, e1, e2):
    f = np.array([0.013, 0.17, 1.3, 11.0])
    with np.errstate(divide="ignore", invalid="ignore"):
        zz = z.impedance(f)
    # a pole or zero on a test point; assume() (not return) so that hypothesis reports over-filtering
    assume(np.all(np.isfinite(zz)) and not np.any(np.abs(zz) < 1e-9) and not np.any(np.abs(zz) > 1e12))
    t = realise(z, R1=10**e1, R2=10**e2)
    assert not t.has_negative
    assert all(not n.Zn.has_negative for n in t.nics())
    names = [n.name for n in t.nics()]
    assert sorted(names) == sorted(f"U{i + 1}" for i in range(len(names)))
    np.testing.assert_allclose(t.impedance(f), zz, rtol=1e-8, atol=1e-12 * np.max(np.abs(zz)))
    # polynomials of trees holding (finite-gain) NICs agree with their numeric impedance
    tf = realise(z, R1=10**e1, R2=10**e2, A0=1e3, GBW=1e4)
    s = 2j * np.pi * f
    with np.errstate(divide="ignore", invalid="ignore"):
        ztf = tf.impedance_s(s)
    if np.all(np.isfinite(ztf)) and np.all(np.abs(ztf) > 1e-9):
        num, den = tf.polynomials()
        np.testing.assert_allclose(
            np.polyval(num, s) / np.polyval(den, s), ztf, rtol=1e-6, atol=1e-9 * np.max(np.abs(ztf))
        )


def test_bad_input():
    with pytest.raises(TypeError, match="oneport must be a OnePort"):
        realise(3.0)
    with pytest.raises(ValueError, match="R1"):
        realise(R(-1.0), R1=0.0)
    with pytest.raises(ValueError, match="GBW needs A0"):
        realise(R(-1.0), GBW=1e6)
    with pytest.raises(ValueError, match="prefix"):
        realise(R(-1.0), prefix="U;x")
    with pytest.raises(ValueError, match="negative elements in Zn"):
        realise(NIC(C(-1e-6), 1e3, 1e3) + R(1.0))


@pytest.mark.slow
def test_gic_and_long_names_pass_through():
    from shuntcircuit.circuits import GIC

    g = GIC(0.5, 1e4, "G1")
    z = R(100.0, "Ra") + g + C(-1e-6, "Cm")
    t = realise(z)
    assert t.gics() == [g] and [n.Zn for n in t.nics()] == [C(1e-6, "Cm")]
    f = np.geomspace(10, 1e4, 9)
    assert rel(t.impedance(f), z.impedance(f)) < 1e-12
    assert floating_nics(t) == ["G1"]  # GIC and NIC cannot both sit at b in one series chain
    assert floating_nics(R(1.0) + g) == []
    long = "U" + "x" * 31
    u = NIC(C(1e-6, "Cz"), 1e3, 1e3, long)
    e = (R(1.0, "Rz") + u).expr_symbolic
    assert f"R1_{long}" in {s.name for s in e.free_symbols}
