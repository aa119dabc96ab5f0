"""Hot plug of a charged patch onto the netlist for building (TL072 macro-model) in ngspice: recovery, the
latched state (against its hand analysis), the latch threshold by bisection, and the latch supervisor that the
netlist for building carries (spice.writer.Supervisor): it resets the latch, stays open in normal operation and
at small signal, and the reader drops it only in its isolated form."""

import math
import re
from pathlib import Path

import numpy as np
import pytest

from shuntcircuit.circuits import C, L, R
from shuntcircuit.circuits.nic import NIC
from shuntcircuit.spice import checks as sc
from shuntcircuit.spice.reader import NetlistError, parse_netlist, parse_value
from shuntcircuit.spice.writer import SV_RELEASE, SV_TRIP, Supervisor, netlist_text

pytestmark = pytest.mark.ngspice
# the benchmark's former netlist for building (Eq. (38), two NICs, the latch supervisor): the job recommended it before
# the plate's loss floor below the band was checked (docs/results.md sections 2a and 3); its BOM beside it
NETLIST = Path(__file__).resolve().parent / "data" / "former_P1_build.cir"
CP = 124.632e-9  # the blocked capacitance of the benchmark's patch P1 on its plate, F
SUB = "SHUNT_P1_build"
_SV_LINE = re.compile(r"^(?:[BRC]SV_\w+ |\* latch supervisor)", re.I)


def _protected():
    text = NETLIST.read_text()
    assert "BSV_st" in text, "the netlist for building carries the latch supervisor"
    return text


def _unprotected():
    """The committed netlist for building without its supervisor's lines: the circuit as it latches."""
    return "\n".join(ln for ln in _protected().splitlines() if not _SV_LINE.match(ln)) + "\n"


def _value(text, card):
    return parse_value(re.search(rf"^{card} \S+ \S+ (\S+)$", text, re.M).group(1))


@pytest.mark.parametrize("leak", [None, 1e6])
def test_a_small_charge_recovers(leak):
    r = sc.hot_plug_transient(_unprotected(), SUB, CP, 1.0, leak=leak)
    assert r.state == "recovered" and r.t_end == pytest.approx(2.0, rel=1e-3) and r.reset_time is None
    assert 1e-3 < r.time_on_rail < 0.05 and r.last_on_rail < 0.05  # it hits the rail, then leaves it
    # back to the DC offsets (mV: vos x NIC gain, bias currents)
    assert max(abs(x) for x in r.v_final.values()) < 0.05


@pytest.mark.parametrize("leak", [None, 1e6])
def test_a_large_charge_latches_where_the_saturated_nics_hold_the_patch(leak):
    # hand analysis (docs/hardware.md): U2 (port at its + input) saturated is a source V_sat behind Rn, U1
    # saturated at the other rail carries no DC current (Co in series); so V(a) = V_sat Rleak / (Rleak + Rn),
    # which stays above U2's own release level V_sat R1 / (R1 + R2)
    text = _unprotected()
    r = sc.hot_plug_transient(text, SUB, CP, 20.0, leak=leak)
    assert r.state == "latched" and r.time_on_rail > 1.99
    u2, u1, va = r.v_final["u2_o"], r.v_final["u1_o"], r.v_final["a"]
    assert 13.0 < u2 < 13.5 and -13.5 < u1 < -13.0
    rn = _value(text, "Rn")
    k = 1.0 if leak is None else leak / (leak + rn)
    assert va == pytest.approx(u2 * k, abs=2e-3)
    r1, r2 = _value(text, "R1_U2"), _value(text, "R2_U2")
    assert va > u2 * r1 / (r1 + r2)
    # the mirror image for a negative charge
    m = sc.hot_plug_transient(text, SUB, CP, -20.0, leak=leak)
    assert m.state == "latched" and m.v_final["u2_o"] < -13.0 and m.v_final["u1_o"] > 13.0


@pytest.mark.slow
def test_latch_threshold_by_bisection():
    res = sc.latch_threshold(_unprotected(), SUB, CP, v_lo=1.0, v_hi=5.0, tol=0.25)
    lo, hi = res["bracket"]
    assert hi - lo <= 0.25 and res["threshold"] == hi
    states = {r.v0: r.state for r in res["runs"]}
    assert states[lo] == "recovered" and states[hi] == "latched"
    assert 3.0 < res["threshold"] <= 5.0  # 3 V recovers, 5 V latches (measured independently)


@pytest.mark.parametrize("leak", [None, 1e6])
@pytest.mark.parametrize("v0", [5.0, 10.0, 13.4, 20.0, -20.0])
def test_the_supervisor_resets_the_latch(v0, leak):
    text = _protected()
    sup = Supervisor(v_detect=_value_detect(text))
    r = sc.hot_plug_transient(text, SUB, CP, v0, leak=leak)
    assert r.state == "recovered"
    # on the rails until the trigger trips (t_detect = tau ln(1/(1 - trip))), switches on for t_reset =
    # tau ln(trip/release): the RC's closed forms, the detection flag a step at the plug
    assert r.last_on_rail == pytest.approx(sup.t_detect, rel=0.1)
    assert r.reset_time == pytest.approx(sup.tau * math.log(SV_TRIP / SV_RELEASE), rel=0.05)
    assert r.released < 0.06 and r.settled < r.released  # the release does not kick it out again
    # the same DC point as the unprotected circuit after a small charge
    ref = sc.hot_plug_transient(_unprotected(), SUB, CP, 1.0, leak=leak)
    for k, x in ref.v_final.items():
        assert r.v_final[k] == pytest.approx(x, abs=3e-3)  # the slowest pole (-6.6 1/s) still rings at 2 s


def _value_detect(text):
    return float(re.search(r"max\(abs\(V\(U1_o,b\)\),abs\(V\(U2_o,b\)\)\)-([0-9.]+)\)", text).group(1))


@pytest.mark.parametrize("leak", [None, 1e6])
def test_the_supervisor_does_not_trip_on_a_short_saturation(leak):
    # a 1 V hot plug leaves the rails by itself within 5-8 ms, before t_detect: no reset, the same waveform
    r = sc.hot_plug_transient(_protected(), SUB, CP, 1.0, leak=leak)
    ref = sc.hot_plug_transient(_unprotected(), SUB, CP, 1.0, leak=leak)
    assert r.reset_time == 0.0 and r.released == 0.0
    assert r.time_on_rail == pytest.approx(ref.time_on_rail, rel=0.02)
    assert r.last_on_rail < Supervisor(12.5).t_detect / 2


def test_the_supervisor_is_open_at_small_signal(tmp_path):
    from shuntcircuit.spice.runner import ac_impedance

    prot, bare = parse_netlist(_protected()), parse_netlist(_unprotected())
    assert len(prot[SUB.upper()].supervisor) == 10 and not bare[SUB.upper()].supervisor
    assert [(c.kind, c.nodes, c.value) for c in prot[SUB.upper()].cards] == [
        (c.kind, c.nodes, c.value) for c in bare[SUB.upper()].cards
    ]
    # ngspice itself (not the reader) sees the same impedance with the supervisor's switches at rest
    f = np.array([5.0, 200.0, 1e3, 3e3, 1e5])
    zp = ac_impedance(NETLIST, SUB, f, runner="batch")
    p = tmp_path / "P1_build_unprotected.cir"
    p.write_text(_unprotected())
    zb = ac_impedance(p, SUB, f, runner="batch")
    np.testing.assert_allclose(zp, zb, rtol=1e-9)


def _p1_tree():
    u1 = NIC(C(82e-9, "Co"), 10e3, 5.15e3, name="U1", orientation="ocs")
    u2 = NIC(C(220e-9, "Cn") | R(165e3, "Rn"), 10e3, 4.95e3, name="U2")
    return ((R(2.8e3, "Ro") | L(2.7, "Lo1")) + L(120e-3, "Lo2") + u1) | u2


def test_the_writer_places_the_switches_by_nic_orientation():
    txt = netlist_text(_p1_tree(), "T", form="tree", opamp="catalogue", part="TL072", supervisor=Supervisor(12.5))
    # ocs U1 (port n2 at the - input): its reference capacitor shorted; scs U2 (port a at +): a tied to b
    assert re.search(r"^BSV_U1 U1_o SV_U1 I = V\(U1_o,SV_U1\)\*pow\(V\(SV_q,b\),4\)/35$", txt, re.M)
    assert re.search(r"^RSV_U1 SV_U1 n2 1k$", txt, re.M)
    assert re.search(r"^BSV_U2 a SV_U2 I = V\(a,SV_U2\)\*pow\(V\(SV_q,b\),4\)/35$", txt, re.M)
    assert re.search(r"^RSV_U2 SV_U2 b 3.3k$", txt, re.M)
    with pytest.raises(ValueError, match="catalogue"):
        netlist_text(_p1_tree(), "T", form="tree", opamp="ideal", supervisor=Supervisor(12.5))
    with pytest.raises(ValueError, match="v_detect"):
        Supervisor(-1.0)
    with pytest.raises(ValueError, match="no NIC"):
        netlist_text(R(1e3, "R"), "T", form="tree", opamp="catalogue", part="TL072", supervisor=Supervisor(12.5))


@pytest.mark.parametrize("r_ref, state", [(1.5e3, "recovered"), (2.2e3, "held")])
def test_the_reset_needs_negative_feedback_on_the_ocs_nic(r_ref, state):
    # while tripped, U1's port n2 (its - input) sits on the divider U1_o -(r_ref)- n2 -(DC path)- a -(r_dis)- b,
    # its + input on R1/(R1 + R2): negative feedback iff (r_dis + r_on)/(r_dis + r_ref + 2 r_on) > R1/(R1 + R2)
    sup = Supervisor(12.5, r_reference=r_ref)
    k = (sup.r_discharge + sup.r_on) / (sup.r_discharge + r_ref + 2 * sup.r_on)
    assert (k > 10e3 / 15.15e3) == (state == "recovered")
    txt = netlist_text(_p1_tree(), "T", form="tree", opamp="catalogue", part="TL072", supervisor=sup)
    assert sc.hot_plug_transient(txt, "SHUNT_T", CP, 20.0).state == state


@pytest.mark.parametrize(
    "old, new, match",
    [
        ("*pow(V(SV_q,b),4)/35", "*pow(V(a,b),4)/35", "controlled from sv_"),  # driven by a signal node
        ("RSV_U2 SV_U2 b 3.3k", "RSV_U2 SV_U2 n1 1k\nRSV_x SV_U2 b 1k", "would remove a path"),
        ("*pow(V(SV_q,b),4)/35", "*V(SV_q,b)/35", "not accepted"),  # only the writer's form
        ("-12.5)/0.2))", "-0.5)/0.2))", "level/width"),  # a flag that is on at rest
        ("CSV_q SV_q b 10n", "LSV_q SV_q b 10n", "only its B sources, R and C"),
    ],
)
def test_the_reader_drops_only_an_isolated_supervisor(old, new, match):
    text = _protected()
    assert old in text
    with pytest.raises(NetlistError, match=match):
        parse_netlist(text.replace(old, new, 1))


def test_hot_plug_refuses_bad_input():
    text = _unprotected()
    with pytest.raises(ValueError, match="Cp"):
        sc.hot_plug_transient(text, SUB, -1e-9, 1.0)
    with pytest.raises(ValueError, match="no subcircuit"):
        sc.hot_plug_transient(text, "SHUNT_NOPE", CP, 1.0)
    with pytest.raises(ValueError, match="no op-amp"):
        sc.hot_plug_transient(".subckt SHUNT_R a b\nR1 a b 1k\n.ends\n", "SHUNT_R", CP, 1.0)
    with pytest.raises(ValueError, match="v_lo must be < v_hi"):
        sc.latch_threshold(text, SUB, CP, v_lo=5.0, v_hi=1.0)


def test_the_supervisor_parts_are_the_netlists():
    from shuntcircuit.design.bom import supervisor_bom_lines

    sup = Supervisor(12.5)
    txt = netlist_text(_p1_tree(), "T", form="tree", opamp="catalogue", part="TL072", supervisor=sup)
    lines = {ln.designator: ln for ln in supervisor_bom_lines(sup, "T", [("U1", "ocs"), ("U2", "scs")])}
    for d in ("RSV_t", "CSV_t", "RSV_U1", "RSV_U2"):
        assert lines[d].value == pytest.approx(_value(txt, d), rel=1e-12)
    assert lines["RSV_U1"].rounded == 1e3 and lines["RSV_U2"].rounded == 3.3e3  # E24 values themselves
    assert abs(lines["RSV_t"].rounded / lines["RSV_t"].value - 1) < 0.013  # E96: within half a step
    assert {lines["SV_WIN"].kind, lines["SV_SW"].kind} == {"comparator", "analog-switch"}


def test_the_committed_bom_lists_the_supervisor_of_the_committed_netlist():
    from shuntcircuit.design.bom import read_bom_csv

    text = _protected()
    bom = {ln.designator: ln for ln in read_bom_csv(NETLIST.parent / "former_P1_bom.csv")}
    for d in ("RSV_t", "CSV_t", "RSV_U1", "RSV_U2"):
        assert bom[d].value == pytest.approx(_value(text, d), rel=1e-12) and bom[d].circuit == "P1_build"
    assert bom["SV_SW"].kind == "analog-switch" and "DG412" in bom["SV_SW"].note
