"""The fail-safe of a scheduled shunt (spice.writer.FailSafe) and the op-amp input clamp (spice.writer.InputClamp)
in ngspice: a growth is caught and the shunt ends latched in a passive state; a steady level below the threshold
does not trip it; the safe state is passive (its impedance against a closed form, Re Z >= 0); the clamp keeps the
op-amp pins within the supply plus 0.3 V at a 30-100 V hot plug. The shunt is a scheduled design the job built
before the plate's loss floor ruled schedules out on the benchmark
(tests/spice/data/former_compensated/P1_scheduled_build.cir), with its R2 at a trim state's values."""

import math
import re

import numpy as np
import pytest

from shuntcircuit.circuits import C, L, R
from shuntcircuit.circuits.gic import GIC
from shuntcircuit.circuits.nic import NIC
from shuntcircuit.spice import checks as sc
from shuntcircuit.spice.reader import parse_netlist
from shuntcircuit.spice.writer import FS_LATCH, FS_TRIP, FailSafe, InputClamp, Supervisor, netlist_text
from shuntcircuit.stability.assess import assess_netlist

pytestmark = pytest.mark.ngspice
CP = 124.632e-9  # the benchmark patch's blocked capacitance, F
SUB = "SHUNT_S"
# R2 of (U1, U2) per trim state, from tests/spice/data/former_compensated/P1_schedule.csv
STATE = {4: (5001.59, 4866.07)}


def _tree(r2u1, r2u2):
    u1 = NIC(C(56e-9, "Co"), 10e3, r2u1, name="U1", orientation="ocs")
    u2 = NIC(C(240e-9, "Cn") | R(165e3, "Rn"), 10e3, r2u2, name="U2")
    return ((R(5.36e3, "Ro") | L(5.6, "Lo1")) + L(33e-6, "Lo2") + u1) | u2


def _text(state=4, fs=None, supervisor=True, clamp=True):
    return netlist_text(
        _tree(*STATE[state]),
        "S",
        form="tree",
        opamp="catalogue",
        part="TL072",
        supervisor=Supervisor(12.5) if supervisor else None,
        failsafe=fs,
        input_clamp=InputClamp(15.0) if clamp else None,
    )


def test_the_writer_places_the_safe_state_switches_and_the_reader_drops_them():
    txt = _text(fs=FailSafe(7.9))
    # scs U2: its + pin (behind the clamp resistor) to b; ocs U1: R1 (tap to b) and Zn (output to port n2) shorted
    assert re.search(r"^XU2 U2_ip U2_m U2_o b ", txt, re.M) and re.search(r"^RIN_U2 a U2_ip 22k$", txt, re.M)
    assert re.search(r"^BSV_FSU2 U2_ip SV_FSU2 I = V\(U2_ip,SV_FSU2\)\*pow\(V\(SV_FSq,b\),4\)/35$", txt, re.M)
    assert re.search(r"^RSV_FSU1m SV_FSU1m b 1$", txt, re.M) and re.search(r"^RSV_FSU1z SV_FSU1z n2 1$", txt, re.M)
    assert re.search(r"^BSV_FSU1m U1_m ", txt, re.M) and re.search(r"^BSV_FSU1z U1_o ", txt, re.M)
    assert re.search(r"^RSV_FSa SV_FSa b 10k$", txt, re.M)
    # the latch: RC node to the trigger's output through 3 x the timer resistor
    fs = FailSafe(7.9)
    assert fs.r_latch == pytest.approx(FS_LATCH * fs.r_timer) and re.search(r"^RSV_FSl SV_FSq SV_FSf ", txt, re.M)
    # the small-signal circuit is the unprotected one plus the clamp resistors (which carry no current)
    prot, bare = parse_netlist(txt)[SUB], parse_netlist(_text(supervisor=False))[SUB]
    assert [(c.kind, c.nodes) for c in prot.cards] == [(c.kind, c.nodes) for c in bare.cards]
    assert len(prot.supervisor) == 10 + 15
    with pytest.raises(ValueError, match="input_clamp"):
        _text(fs=FailSafe(7.9), clamp=False)
    with pytest.raises(ValueError, match="catalogue"):
        netlist_text(_tree(*STATE[4]), "S", form="tree", failsafe=FailSafe(7.9))
    with pytest.raises(ValueError, match="GIC"):
        netlist_text(
            NIC(C(1e-7, "Cn"), 1e4, 1e4, name="U1") | GIC(1.0, name="G1"),
            "S",
            form="tree",
            opamp="catalogue",
            part="TL072",
            failsafe=FailSafe(7.9),
            input_clamp=InputClamp(15.0),
        )
    with pytest.raises(ValueError, match="v_threshold"):
        FailSafe(2.0)


def test_the_safe_state_is_passive():
    # latched: the ocs U1 a short, the scs U2 its Zn (Cn || Rn) to ground beside the clamp resistor, r_safe across
    f = np.array([1.0, 10.0, 100.0, 1e3, 3e3, 1e4, 3e4, 1e5, 3e5, 1e6])
    Z = sc.failsafe_impedance(_text(fs=FailSafe(7.9)), SUB, f)
    assert np.all(Z.real > 0)
    s = 2j * np.pi * f
    branch = (5.36e3 * 5.6 * s) / (5.36e3 + 5.6 * s) + 33e-6 * s
    Zc = 1 / (1 / 10e3 + 1 / (22e3 + 36.0) + 1 / 165e3 + 240e-9 * s + 1 / branch)
    lo = f <= 1e4  # above, the op-amps' closed-loop output impedance in series with Cn takes over
    np.testing.assert_allclose(Z[lo], Zc[lo], rtol=0.01)


@pytest.mark.slow  # about 1 s (1.5k steps of 4 us), more on a loaded machine
def test_a_fast_growth_is_caught_and_ends_passive():
    # the trim state of gain 0.995 on the patch at -5.1 % (4 states too high): the blocked loop grows at high
    # frequency; the project's MNA poles of the same netlist (the reader's linearised macro-models) say how fast
    cp = CP * (1 - 0.051)
    pole = max(assess_netlist(_text(), cp, spice=False).poles, key=lambda p: p.real)
    assert 3e3 < pole.real < 1e4 and 14e3 < abs(pole.imag) / (2 * math.pi) < 17e3
    fs = FailSafe(7.9, t_hold=1e-3)  # the design's 0.1 s scaled down: the RC's closed forms set it
    r = sc.failsafe_transient(_text(fs=fs), SUB, cp, 6e-3, v0=1e-6, max_step=4e-6)
    assert r.growth_rate == pytest.approx(pole.real, rel=0.3)
    assert r.growth_frequency == pytest.approx(abs(pole.imag) / (2 * math.pi), rel=0.05)
    # the limit cycle stays below the rails (the latch supervisor does not see it), the fail-safe trips
    assert fs.v_threshold < r.peak_output < 12.5
    assert r.tripped and r.latched and r.safe
    assert r.t_cross < 1e-3 and fs.t_hold < r.time_to_safe < 5e-3
    assert r.final_output < 0.05 and r.final_patch < 0.05  # the passive state: offsets only


def test_the_flag_on_throughout_trips_after_t_hold():
    # a 20 V hot plug latches the circuit without its latch supervisor: the outputs sit on the rails, the flag is on
    # from the plug; the RC (tau = 3/4 r_timer c_timer towards 3/4) passes FS_TRIP after t_hold, then the safe state
    fs = FailSafe(7.9, t_hold=5e-3)
    k = FS_LATCH / (1 + FS_LATCH)
    assert fs.t_hold == pytest.approx(0.75 * fs.r_timer * fs.c_timer * math.log(k / (k - FS_TRIP)))
    r = sc.failsafe_transient(_text(fs=fs, supervisor=False), SUB, CP, 0.03, v0=20.0, max_step=2e-5)
    assert r.t_cross < 1e-4 and r.time_to_safe == pytest.approx(fs.t_hold, rel=0.05)
    assert r.safe and r.final_output < 0.05


@pytest.mark.parametrize("factor, trips", [(1 / 1.6, False), (1.15, True)])
def test_a_steady_level_trips_only_above_the_threshold(factor, trips):
    # the correct state on its patch (stable), a sinusoidal charge at 500 Hz: output peak = factor x threshold;
    # 1/1.6 is the stated level's peak under the design's rule (threshold 1.6 x that peak): no false alarm
    fs = FailSafe(7.9, t_hold=2e-3)
    text = _text(fs=fs)
    probe = sc.failsafe_transient(text, SUB, CP, 6e-3, drive=(1e-4, 500.0), max_step=2e-5)
    gain = probe.final_output / 1e-4  # steady and linear below the threshold: V per A
    r = sc.failsafe_transient(text, SUB, CP, 0.02, drive=(factor * fs.v_threshold / gain, 500.0), max_step=2e-5)
    assert r.peak_output == pytest.approx(factor * fs.v_threshold, rel=0.05)  # the start-up overshoot
    assert r.tripped is trips
    if trips:  # the sinusoid's duty above the threshold exceeds min_duty from 1.022 x the threshold
        assert fs.min_amplitude < r.peak_output and r.latched and r.final_output < 0.05


@pytest.mark.parametrize("v0", [30.0, 100.0, -100.0])
def test_the_input_clamp_holds_the_pins_within_the_supply_at_a_hot_plug(v0):
    # the benchmark's fixed design (P1_build.cir's tree); the scheduled one's 33 uH Lo2 does not let ngspice
    # start a 100 V plug from the discharged state (initial timepoint), with or without the clamp
    u1 = NIC(C(82e-9, "Co"), 10e3, 5.15e3, name="U1", orientation="ocs")
    u2 = NIC(C(220e-9, "Cn") | R(165e3, "Rn"), 10e3, 4.95e3, name="U2")
    tree = ((R(2.8e3, "Ro") | L(2.7, "Lo1")) + L(120e-3, "Lo2") + u1) | u2
    kw = {"form": "tree", "opamp": "catalogue", "part": "TL072", "supervisor": Supervisor(12.5)}
    protected = sc.hot_plug_transient(
        netlist_text(tree, "S", input_clamp=InputClamp(15.0), **kw), SUB, CP, v0, tstop=0.2
    )
    assert protected.state == "recovered" and protected.input_peak < 15.0 + 0.3
    bare = sc.hot_plug_transient(netlist_text(tree, "S", **kw), SUB, CP, v0, tstop=0.2)
    assert bare.state == "recovered" and bare.input_peak > abs(v0)  # without it the pins see the patch


def test_the_committed_scheduled_build_carries_the_failsafe_and_its_parts():
    import csv
    from pathlib import Path

    from shuntcircuit.design.hardware import FAILSAFE_MARGIN

    data = Path(__file__).resolve().parents[2] / "netlists" / "compensated" / "benchmark"  # the job's own
    text = (data / "P1_scheduled_build.cir").read_text()
    v_th = sc.failsafe_threshold(text)
    # the design's rule: 1.6 x the stated level's largest op-amp peak, which the header's headroom gives
    # (swing / headroom = the peak); within the rounding of the header's two decimals
    headroom = float(re.search(r"headroom ([0-9.]+) at", text).group(1))
    assert v_th == pytest.approx(FAILSAFE_MARGIN * 13.5 / headroom, rel=3e-3)
    sub = parse_netlist(text)["SHUNT_P1_SCHEDULED_BUILD"]
    assert "BSV_FSst" in sub.supervisor and "RSV_FSa" in sub.supervisor
    with (data / "P1_scheduled_bom.csv").open() as fh:
        bom = {r["designator"]: r for r in csv.DictReader(fh)}
    fs = FailSafe(v_th)
    assert float(bom["RSV_FSt"]["value"]) == pytest.approx(fs.r_timer)
    assert float(bom["RSV_FSl"]["value"]) == pytest.approx(fs.r_latch)
    assert {"FS_WIN", "FS_TRIG", "FS_SW", "RSV_FSa", "RIN_U1", "DIN_U1", "RIN_U2", "DIN_U2"} <= set(bom)
    fixed = (Path(__file__).resolve().parents[2] / "netlists" / "benchmark" / "P1_build.cir").read_text()
    assert "BSV_FSdet" not in fixed and "RIN_U2 " in fixed and "BIN_U2 " in fixed  # the fixed build: clamps only
