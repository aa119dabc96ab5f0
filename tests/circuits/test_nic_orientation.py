"""NIC port orientation (Linvill): the open-circuit-stable "ocs" NIC next to the paper's "scs" one.

Independent sources: a hand nodal analysis solved with sympy (no lcapy), the closed forms of
docs/circuits.md section 2, the fast-pole asymptote derived in docs/stability.md section 4, the ideal
series/parallel NC loop poles, and ngspice (AC and transient) on the written netlists.
"""

import dataclasses
import math

import numpy as np
import pytest
import sympy

from shuntcircuit.circuits import NIC, C, L, R, eq38, nic_impedance, nic_impedance_symbolic, realise
from shuntcircuit.circuits.nic import nic_generic
from shuntcircuit.circuits.realise import asymptotic_ratio, linvill_orientation
from shuntcircuit.spice.writer import PAPER_TABLE1, netlist_text, structure, write_netlist
from shuntcircuit.stability import assess as sa
from shuntcircuit.stability import loop as st

F = np.geomspace(10.0, 1e6, 61)
A0, GBW = 1e5, 1e6
WT = 2 * math.pi * GBW  # unity-gain angular frequency, 1/s
# the toolkit's recommended series NC + R design on the benchmark: R, Cn on Cp; used only as
# a concrete circuit (docs/stability.md table), every expected number below comes from a closed form
R_SER, CN_SER, CP = 105.69, -142.5e-9, 124.6e-9


def hand_ocs():
    """Nodal analysis of the ocs NIC: - input at p, + input at the divider tap m."""
    V, Vo, Vm, I, A, Zn, R1, R2 = sympy.symbols("V Vo Vm I A Zn R1 R2")
    eqs = [
        sympy.Eq(Vo, A * (Vm - V)),  # + input at m, - input at p
        sympy.Eq((Vo - Vm) / R2, Vm / R1),  # no current into the + input
        sympy.Eq(I, (V - Vo) / Zn),
    ]  # no current into the - input: I flows through Zn
    sol = sympy.solve(eqs, [Vo, Vm, I], dict=True)[0]
    return sympy.simplify(V / sol[I]), (A, Zn, R1, R2)


def _by_name(expr, mapping):
    return expr.xreplace({s: mapping[s.name] for s in expr.free_symbols if s.name in mapping})


@pytest.mark.slow
def test_ocs_lcapy_equals_hand_nodal_and_closed_form():
    z_hand, (A, Zn, R1, R2) = hand_ocs()
    z_lcapy, syms = nic_generic("ocs")
    z_l = _by_name(z_lcapy, {"A": A, "Zn": Zn, "R1": R1, "R2": R2})
    assert sympy.simplify(z_l - z_hand) == 0
    assert sympy.simplify(z_hand - Zn * (R1 + R2 - A * R1) / (R1 + R2 + A * R2)) == 0
    # ideal: the same -Zn R1/R2 as the scs NIC
    assert sympy.simplify(sympy.limit(z_hand, A, sympy.oo) + Zn * R1 / R2) == 0
    ideal = nic_impedance_symbolic("Zn", "R1", "R2", orientation="ocs")
    n = {s.name: s for s in ideal.free_symbols}
    assert sympy.simplify(ideal + n["Zn"] * n["R1"] / n["R2"]) == 0
    # and it differs from scs at finite gain (A -> -A)
    z_scs = _by_name(nic_generic("scs")[0], {"A": A, "Zn": Zn, "R1": R1, "R2": R2})
    assert sympy.simplify(z_scs.subs(A, -A) - z_hand) == 0
    assert sympy.simplify(z_scs - z_hand) != 0


@pytest.mark.slow
@pytest.mark.parametrize("a0,gbw", [(None, None), (2e5, None), (A0, GBW), (50.0, 3e3)])
def test_ocs_numeric_symbolic_polynomials_agree(a0, gbw):
    zn = R(1e3, "Ra") + C(1e-7, "Ca")
    r1, r2 = 4.7e3, 10e3
    sv = 2j * np.pi * F
    if a0 is None:
        expect = -zn.impedance(F) * r1 / r2
    else:  # closed form with the single-pole (or flat) gain, written out here
        A = a0 if gbw is None else a0 / (1 + sv * a0 / (2 * np.pi * gbw))
        expect = zn.impedance(F) * (r1 + r2 - A * r1) / (r1 + r2 + A * r2)
    z = nic_impedance_symbolic(zn, r1, r2, A0=a0, GBW=gbw, orientation="ocs")
    s = [x for x in z.free_symbols if x.name == "s"]
    got_sym = sympy.lambdify(s, z, "numpy")(sv) if s else complex(z) * np.ones_like(sv)
    np.testing.assert_allclose(got_sym, expect, rtol=1e-11)
    np.testing.assert_allclose(nic_impedance(zn, r1, r2, A0=a0, GBW=gbw, f=F, orientation="ocs"), expect, rtol=1e-11)
    u = NIC(zn, r1, r2, "U3", A0=a0, GBW=gbw, orientation="ocs")
    np.testing.assert_allclose(u.impedance(F), expect, rtol=1e-11)
    num, den = u.polynomials()
    np.testing.assert_allclose(np.polyval(num, sv) / np.polyval(den, sv), expect, rtol=1e-9)
    # the symbolic OnePort form (lcapy) too
    zs = u.expr
    fz = sympy.lambdify([x for x in zs.free_symbols if x.name == "s"], zs, "numpy")
    np.testing.assert_allclose(fz(sv), expect, rtol=1e-9)


def test_linvill_port_types_from_the_single_pole_closed_form():
    # Z_in / Zn = [(R1+R2) s + wp (R1+R2 -/+ A0 R1)] / [(R1+R2) s + wp (R1+R2 +/- A0 R2)]
    r1 = r2 = 10e3
    wp = WT / A0
    for orient, zero, pole in (
        ("scs", -wp * (r1 + r2 + A0 * r1) / (r1 + r2), wp * (A0 * r2 - r1 - r2) / (r1 + r2)),
        ("ocs", wp * (A0 * r1 - r1 - r2) / (r1 + r2), -wp * (r1 + r2 + A0 * r2) / (r1 + r2)),
    ):
        num, den = NIC(R(1e3), r1, r2, A0=A0, GBW=GBW, orientation=orient).polynomials()
        assert np.roots(num)[0].real == pytest.approx(zero, rel=1e-12)
        assert np.roots(den)[0].real == pytest.approx(pole, rel=1e-12)
    # scs: RHP pole (open port unstable), LHP zero (shorted port stable); ocs the other way round
    assert NIC(R(1e3), r1, r2, A0=A0, GBW=GBW).polynomials()[1][-1] < 0


def _ok(v):
    """Stable, or stable but for the pole at s = 0 of a conserved charge (a series NC without DC path: these
    tests are about the op-amp's fast pole, not about DC; the DC path is tested in test_stability.py)."""
    zero = any(e.get("neutral_zero_poles", 0) for e in v.evidence.values() if isinstance(e, dict))
    return v.stable or (v.status == "marginal" and v.max_real < 0 and zero)


def _both(sh, cp):
    p = st.loop_poles(sh, cp)
    m = st.loop_poles(sh, cp, method="mna")
    pn = p[np.abs(p) > 1e-6 * np.abs(p).max()]
    mn = m[np.abs(m) > 1e-6 * np.abs(m).max()]
    np.testing.assert_allclose(np.sort_complex(pn), np.sort_complex(mn), rtol=1e-7)
    return pn


def test_series_nc_needs_ocs_parallel_nc_needs_scs():
    r1 = r2 = 10e3
    ideal_slow = -(1 / CP + 1 / CN_SER) / R_SER  # series R, Cp, Cn loop
    assert ideal_slow < 0 and _ok(sa.assess(R(R_SER) + C(CN_SER), CP))
    for orient in ("scs", "ocs"):
        sh = R(R_SER) + NIC(C(-CN_SER), r1, r2, A0=A0, GBW=GBW, orientation=orient)
        p = _both(sh, CP)
        fast = p[np.argmax(np.abs(p))]
        # fast-pole asymptote (docs/stability.md 4): rho = oo -> s ~ +/- wT R2/(R1+R2)
        sign = 1 if orient == "scs" else -1
        assert fast.real == pytest.approx(sign * WT * r2 / (r1 + r2), rel=0.05)
        assert _ok(sa.assess(sh, CP)) is (orient == "ocs")
    # ocs keeps the ideal slow pole as GBW grows
    p = _both(R(R_SER) + NIC(C(-CN_SER), r1, r2, A0=1e7, GBW=1e9, orientation="ocs"), CP)
    assert p[np.argmin(np.abs(p))].real == pytest.approx(ideal_slow, rel=1e-3)

    cn = -0.9 * CP
    for orient in ("scs", "ocs"):
        sh = NIC(C(-cn), r1, r2, A0=A0, GBW=GBW, orientation=orient) | R(1e3)
        p = _both(sh, CP)
        assert sa.assess(sh, CP).stable is (orient == "scs")
    # rho = |Cn|/Cp = 0.9 < 1: the ocs fast pole is ~ +wT R1 (1 - rho)/((R1+R2)(1 + rho R1/R2)) - wp (the
    # leading-order asymptote; R large so that Cp alone is Z_ext at that speed: 1 - rho = 0.1 is sensitive)
    p = _both(NIC(C(-cn), r1, r2, A0=A0, GBW=GBW, orientation="ocs") | R(1e6), CP)
    est = WT * r1 * 0.1 / ((r1 + r2) * 1.9) - WT / A0
    assert p.real.max() == pytest.approx(est, rel=1e-3)
    p = _both(NIC(C(-cn), r1, r2, A0=1e7, GBW=1e9) | R(1e3), CP)
    assert p[np.argmin(np.abs(p))].real == pytest.approx(-1 / (1e3 * (CP + cn)), rel=1e-3)


def test_realise_auto_fixes_the_recommended_series_design():
    sh = R(R_SER, "R") + C(CN_SER, "Cn")
    old = realise(sh, A0=A0, GBW=GBW, orientation="scs")
    assert sa.assess(old, CP).status == "unstable"
    new = realise(sh, A0=A0, GBW=GBW)  # auto is the default
    assert [n.orientation for n in new.nics()] == ["ocs"]
    v = sa.assess(new, CP)
    assert _ok(v), v.summary
    # with ideal op-amps the orientation changes nothing: same impedance as the design
    np.testing.assert_allclose(realise(sh).impedance(F), sh.impedance(F), rtol=1e-12)
    ch = sa.choose_nic_orientation(sh, CP, A0=A0, GBW=GBW)
    assert dict(ch.best) == {"U1": "ocs"} and ch.rule_is_best and _ok(ch.verdict)
    # +/- 5 % Cp drift stays stable with the auto orientation
    for cp in (0.95 * CP, 1.05 * CP):
        assert _ok(sa.assess(new, cp))


@pytest.mark.parametrize(
    "sh, cp",
    [
        (C(-0.9 * CP) | R(1e3), CP),
        (R(-50.0) + C(200e-9) + R(100.0), CP),
        (C(-0.5 * CP) | (R(100.0) + L(0.01)), CP),
        (R(1e3) + C(-2 * CP), CP),
    ],
)
def test_rule_matches_pole_search(sh, cp):
    ch = sa.choose_nic_orientation(sh, cp, A0=A0, GBW=GBW)
    assert _ok(ch.verdict), ch.table
    assert ch.rule_is_best, (dict(ch.rule), ch.table)
    # exactly one orientation works in each of these cases (a test that could fail either way)
    assert [st_ == "stable" or (st_ == "marginal" and m < 0) for _, st_, m in ch.table].count(True) == 1


@pytest.mark.parametrize("r1, r2", [(4.7e3, 10e3), (10e3, 2.2e3)])
def test_rule_with_unequal_gain_resistors(r1, r2):
    for sh in (R(R_SER) + C(CN_SER), C(-0.9 * CP) | R(1e3)):
        ch = sa.choose_nic_orientation(sh, CP, A0=A0, GBW=GBW, R1=r1, R2=r2)
        assert ch.rule_is_best and _ok(ch.verdict), ch.table


def test_asymptotic_ratio_and_rule():
    one = (np.array([1.0]), np.array([1.0]))
    cap = (np.array([1.0]), np.array([1e-7, 0.0]))
    assert asymptotic_ratio(one, cap) == math.inf and linvill_orientation(math.inf) == "ocs"
    assert asymptotic_ratio(cap, one) == 0.0 and linvill_orientation(0.0) == "scs"
    assert asymptotic_ratio(cap, (np.array([1.0]), np.array([2e-7, 0.0]))) == pytest.approx(2.0)
    assert linvill_orientation(2.0) == "ocs" and linvill_orientation(0.5) == "scs"
    # negative rho: (1 - rho)/(1 + rho/k) at rho = -3 is 4/(-2) < 0 for k = 1 (ocs), 4/0.7 > 0 for k = 10
    assert linvill_orientation(-3.0, k=1.0) == "ocs"
    assert linvill_orientation(-3.0, k=10.0) == "scs"
    assert linvill_orientation(math.nan) == "scs"


@pytest.mark.parametrize("patch", sorted(PAPER_TABLE1))
def test_table1_auto_keeps_fig13(patch):
    op = eq38(**PAPER_TABLE1[patch])
    tree = realise(op, A0=A0, GBW=GBW)
    assert structure(tree) == "((Ro | Lo1) + NIC_U1[Co + Lo2]) | NIC_U2[Cn]"  # Fig. 13, docs/circuits.md 3
    assert [(n.name, n.orientation) for n in tree.nics()] == [("U1", "scs"), ("U2", "scs")]


def test_table1_u1_must_stay_scs():
    # U1 (Co + Lo2, inductive at high frequency) faces ~Ro: rho = 0 -> scs. Flipping it adds a fast
    # runaway at ~wT R2/(R1+R2) on top of the (ideal-loop) instability of the paper's design
    op = eq38(**PAPER_TABLE1["P1"])
    ch = sa.choose_nic_orientation(op, 90.86e-9, A0=A0, GBW=GBW)
    rows = {(a["U1"], a["U2"]): m for a, _, m in ch.table}
    assert rows[("ocs", "scs")] == pytest.approx(WT / 2, rel=0.05)
    assert all(m < 1e5 for key, m in rows.items() if key != ("ocs", "scs"))
    assert all(status == "unstable" for _, status, _ in ch.table)  # no orientation saves it


def test_validation():
    with pytest.raises(ValueError, match="orientation"):
        NIC(C(1e-7), 1e3, 1e3, orientation="inverting")
    with pytest.raises(ValueError, match="orientation"):
        realise(C(-1e-7), orientation="sideways")
    with pytest.raises(ValueError, match="orientation"):
        realise(C(-1e-7), orientation={"U1": "x"})
    with pytest.raises(ValueError, match="orientation"):
        nic_impedance(np.ones(3), 1e3, 1e3, orientation="?")
    assert realise(C(-1e-7), orientation={"U1": "ocs"}).orientation == "ocs"
    with pytest.raises(ValueError, match="U9"):
        realise(C(-1e-7), orientation={"U9": "ocs"})
    assert "orientation='ocs'" in repr(NIC(C(1e-7), 1e3, 1e3, orientation="ocs"))
    assert "orientation" not in repr(NIC(C(1e-7), 1e3, 1e3))


# --- ngspice ---------------------------------------------------------------------------------------
def _series_tree(orient):
    return realise(R(R_SER, "R") + C(CN_SER, "Cn"), A0=A0, GBW=GBW, orientation=orient)


def test_netlist_ocs_pins_and_header():
    txt = netlist_text(_series_tree("ocs"), "S", opamp="single-pole")
    assert "XU1 U1_m n1 U1_o b SHUNT_S_OA1" in txt
    assert "orientation ocs" in txt and "* NIC orientation:" in txt
    txt_scs = netlist_text(_series_tree("scs"), "S", opamp="single-pole")
    assert "XU1 n1 U1_m U1_o b SHUNT_S_OA1" in txt_scs and "orientation" not in txt_scs


@pytest.mark.ngspice
def test_ngspice_ac_of_ocs_matches_model(tmp_path):
    from shuntcircuit.spice.runner import ac_impedance

    for tree in (_series_tree("ocs"), NIC(R(2.2e3, "Rz") + C(47e-9, "Cz"), 4.7e3, 10e3, "U1", A0, GBW, "ocs")):
        path = write_netlist(tree, tmp_path / "ocs.cir", "OCS", form="nic", opamp="single-pole")
        z = ac_impedance(path, "SHUNT_OCS", F)
        np.testing.assert_allclose(z, tree.impedance(F), rtol=1e-6)
        # the scs model of the same parts is far off near GBW: the comparison can tell them apart
        scs = dataclasses.replace(tree.nics()[0], orientation="scs") if isinstance(tree, NIC) else _series_tree("scs")
        assert np.max(np.abs(z / scs.impedance(F) - 1)) > 1e-2


@pytest.mark.slow
@pytest.mark.ngspice
def test_ngspice_transient_series_nc_ocs_decays_scs_grows():
    from shuntcircuit.spice import checks as spice_checks
    from shuntcircuit.spice.runner import ngspice_executable

    assert ngspice_executable()  # a hard requirement (conftest), never a silent skip
    for orient, expect in (("scs", "unstable"), ("ocs", "stable")):
        tree = _series_tree(orient)
        sub = netlist_text(tree, "DUT", opamp="single-pole")
        poles = st.loop_poles(tree, CP)
        tstop, tstep = (1e-5, 2e-9) if orient == "scs" else (1.5e-3, 2e-7)
        res = sa.confirm_subckt(sub, "DUT", CP, python_poles=poles, pz=False, tstop=tstop, tstep=tstep)
        tr = res["ngspice_transient"]
        assert tr["ran"] and tr["transient_status"] == expect, tr
        # the fitted growth (decay) rate is the dominant Python pole: +3.0e6 (scs), -9.15e3 (ocs)
        assert tr["growth_rate"] == pytest.approx(
            poles.real.max() if orient == "scs" else poles[np.argsort(np.abs(poles))[1]].real, rel=0.02
        )
    # the deck of assess(spice=True) for finite-gain trees (the writer's tree form, each op-amp's own model)
    # is the circuit of the nic form written above (same cards up to the instance names), and agrees
    tree = _series_tree("ocs")
    sub, used = spice_checks.shunt_subckt(tree)
    assert used == "shuntcircuit.spice.writer.netlist_text(form='tree', opamp='own')"

    def cards(text):
        return [ln.split()[1:] for ln in text.splitlines() if ln.strip() and not ln.startswith("*")]

    assert cards(sub) == cards(netlist_text(tree, "DUT", form="nic", opamp="single-pole"))
    res = sa.confirm(tree, CP, python_poles=st.loop_poles(tree, CP), pz=False, tstop=1.5e-3, tstep=2e-7)
    assert res["ngspice_transient"]["transient_status"] == "stable"
    assert res["ngspice_transient"]["writer"] == used


@pytest.mark.slow
def test_rule_matches_pole_search_random():
    # seeded random series NC (+ R, + L) and parallel NC designs that are stable with ideal op-amps
    rng = np.random.default_rng(20261212)
    checked = 0
    for i in range(45):
        r1, r2, rr = 10 ** rng.uniform(3, 5), 10 ** rng.uniform(3, 5), 10 ** rng.uniform(1, 5)
        if i % 3 == 0:
            sh = R(rr) + C(-rng.uniform(1.02, 3) * CP)
        elif i % 3 == 1:
            sh = C(-rng.uniform(0.3, 0.98) * CP) | R(rr)
        else:
            sh = R(rr) + L(1e-3 * rng.uniform(1, 10)) + C(-rng.uniform(1.02, 3) * CP)
        if not _ok(sa.assess(sh, CP)):
            continue
        ch = sa.choose_nic_orientation(sh, CP, A0=A0, GBW=GBW, R1=r1, R2=r2)
        assert ch.rule_is_best, (sh, r1, r2, ch.table)
        assert dict(ch.rule) == {"U1": "scs" if i % 3 == 1 else "ocs"}
        checked += 1
    assert checked >= 40


def test_netlist_of_negative_design_uses_ocs_for_series_nc():
    # the design pipeline's path: netlist_text(form="nic") realises the negative design itself
    txt = netlist_text(R(R_SER, "R") + C(CN_SER, "Cn"), "S", opamp="single-pole", A0=A0, GBW=GBW)
    assert "XU1 U1_m n1 U1_o b SHUNT_S_OA1" in txt
    txt = netlist_text(C(-0.9 * CP, "Cn") | R(1e3, "R"), "P", opamp="single-pole", A0=A0, GBW=GBW)
    assert "XU1 a U1_m U1_o b SHUNT_P_OA1" in txt
