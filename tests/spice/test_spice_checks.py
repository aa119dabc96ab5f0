"""ngspice .pz and transient checks against closed forms and the Python poles (real ngspice, no mocks).

spice.checks gives raw evidence (poles, waveforms, growth fits); stability.assess judges it.
"""

import math
import os

import numpy as np
import pytest
from _helpers import CN, CP, TABLE1, ngspice_transient

from shuntcircuit.circuits import C, L, R, eq38
from shuntcircuit.circuits.nic import NIC
from shuntcircuit.spice import checks as sc
from shuntcircuit.spice import reader, runner
from shuntcircuit.spice.writer import IDEAL_GAIN, format_value
from shuntcircuit.stability import assess as sa
from shuntcircuit.stability import loop as st

pytestmark = pytest.mark.ngspice
F = np.geomspace(10.0, 1e5, 40)


def pz_poles(shunt, Cp):
    """ngspice ``.pz`` poles of ``shunt`` on ``Cp``: the tests' ngspice route (the written subcircuit, then
    ``pz_poles_subckt``)."""
    sub, _ = sc.shunt_subckt(shunt, "DUT")
    return sc.pz_poles_subckt(sub, "DUT", Cp)


def test_ngspice_present():
    assert os.access(runner.ngspice_executable(), os.X_OK)


def test_pz_series_rlc_closed_form():
    r, l, c = 100.0, 0.1, 100e-9
    cs = CP * c / (CP + c)
    wd = math.sqrt(1 / (l * cs) - (r / (2 * l)) ** 2)
    res = pz_poles(R(r) + L(l) + C(c), CP)
    p = res["poles"]
    p = np.sort_complex(p[np.abs(p) > 1.0])
    np.testing.assert_allclose(p, [-r / (2 * l) - 1j * wd, -r / (2 * l) + 1j * wd], rtol=1e-9)


@pytest.mark.parametrize("ratio", [0.98, 1.02])
def test_parallel_nc_pz_and_transient(ratio):
    rr = 10e3
    cn = -ratio * CP
    pole = -1.0 / (rr * (CP + cn))
    res = pz_poles(C(cn) | R(rr), CP)
    np.testing.assert_allclose(res["poles"], [pole], rtol=1e-9)
    tr = ngspice_transient(C(cn) | R(rr), CP, tstop=12 / abs(pole), tstep=0.02 / abs(pole))
    assert tr["ran"]
    assert "status" not in tr and "status" not in res  # raw evidence: the verdicts are stability.assess's
    assert tr["verdict"] == ("growing" if pole > 0 else "decaying")
    # also when the growing case runs away (ratio 1.02: e^12 in the window): the rate is fitted before
    assert tr["growth_rate"] == pytest.approx(pole, rel=0.05)


def test_transient_detects_growth_of_slow_oscillation():
    # series RLC with R < 0: growth -R/(2L), no runaway within the window
    r, l, c = -20.0, 0.1, 100e-9
    growth = -r / (2 * l)
    tr = ngspice_transient(R(r) + L(l) + C(c), CP, tstop=5 / growth, tstep=2e-6)
    assert tr["verdict"] == "growing" and not tr["runaway"]
    assert tr["growth_rate"] == pytest.approx(growth, rel=0.05)


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(TABLE1))
def test_table1_unstable_by_pz_and_transient(name):
    ro, lo1, co, lo2 = TABLE1[name]
    sh = eq38(ro, lo1, co, lo2, CN)
    v = sa.assess(sh, CP, spice=True)
    assert v.status == "unstable"
    pz = v.evidence["ngspice_pz"]
    assert pz["ran"] and pz["comparison"]["agree"]
    assert pz["status"] == "unstable"
    tr = v.evidence["ngspice_transient"]
    assert tr["ran"] and tr["verdict"] == "growing"
    assert tr["status"] == "unstable"
    # the unstable pole seen by ngspice .pz matches the closed-form estimate Ro / (2 |Lo2|)
    p = pz["poles"]
    assert p.real.max() == pytest.approx(ro / (2 * abs(lo2)), rel=0.01)


def test_table1_transient_growth_rate_before_runaway():
    ro, lo1, co, lo2 = TABLE1["P1"]
    growth = ro / (2 * abs(lo2))
    tr = ngspice_transient(eq38(ro, lo1, co, lo2, CN), CP, tstop=1e-3, tstep=1e-6)
    assert tr["verdict"] == "growing"
    assert tr["growth_rate"] == pytest.approx(growth, rel=0.05)


def test_stable_design_confirmed_by_all_checks():
    v = sa.assess(C(-0.8 * CP) | R(10e3), CP, spice=True)
    assert v.stable, v.summary
    assert v.evidence["ngspice_transient"]["verdict"] == "decaying"


def test_pz_disagreement_is_unconfirmed_not_stable():
    # finite-GBW NIC: ngspice pz returns wrong (all-real) poles on this deck; the transient agrees with
    # the Python poles, so the verdict must not be "stable", and the pz entry must say "unconfirmed"
    sh = NIC(C(0.8 * CP), 1e3, 1e3, A0=1e5, GBW=1e6) | R(1e4)
    v = sa.assess(sh, CP, spice=True)
    pz = v.evidence["ngspice_pz"]
    if pz["ran"] and not pz["comparison"]["agree"]:
        assert pz["status"] == "unconfirmed"
        assert not v.stable and v.status == "unconfirmed"
    else:  # ngspice 39 gets it right: all checks must agree on stable
        assert v.stable
    assert v.evidence["ngspice_transient"]["verdict"] == "decaying"


def test_pz_disagreement_with_the_python_poles_is_unconfirmed():
    # the branch above no longer runs with ngspice 39; exercise the disagreement rule deterministically:
    # real ngspice .pz on a stable deck against reference poles that are wrong by 50 %
    sh = C(-0.8 * CP) | R(10e3)
    true = st.loop_poles(sh, CP)
    ok = sa.confirm(sh, CP, python_poles=true, tran=False)["ngspice_pz"]
    assert ok["ran"] and ok["comparison"]["agree"] and ok["status"] == "stable"
    bad = sa.confirm(sh, CP, python_poles=1.5 * true, tran=False)["ngspice_pz"]
    assert bad["ran"] and not bad["comparison"]["agree"]
    assert bad["status"] == "unconfirmed"


def test_nic_gbw_transient_matches_python_growth():
    sh = NIC(C(-CN), 1e3, 1e3, A0=1e5, GBW=1e6) | (R(2.755e3) | L(3.215))
    p = st.loop_poles(sh, CP)
    growth = p.real.max()
    assert growth > 0
    tr = ngspice_transient(sh, CP, tstop=1e-3, tstep=2e-6)
    assert tr["verdict"] == "growing"
    assert tr["growth_rate"] == pytest.approx(growth, rel=0.05)


def test_growth_from_waveform_synthetic():
    t = np.linspace(0, 1e-2, 5001)
    up = sc.growth_from_waveform(t, np.exp(300 * t) * np.sin(2 * np.pi * 2e3 * t))
    assert up["verdict"] == "growing" and up["growth_rate"] == pytest.approx(300, rel=0.05)
    down = sc.growth_from_waveform(t, 0.3 + np.exp(-800 * t) * np.cos(2 * np.pi * 2e3 * t))
    assert down["verdict"] == "decaying"
    flat = sc.growth_from_waveform(t, np.sin(2 * np.pi * 2e3 * t))
    assert flat["verdict"] == "flat"
    boom = sc.growth_from_waveform(t, np.where(t > 5e-3, np.inf, 1.0))
    assert boom["runaway"] and boom["verdict"] == "growing"


def test_deck_rejects_bad_name():
    with pytest.raises(ValueError, match="netlist name"):
        sc.shunt_subckt(R(1.0), "bad name\n.control")


def test_decks_come_from_the_netlist_writer():
    # ideal model: the passive form (negative elements written directly); it reads back as the same impedance
    sh = eq38(*TABLE1["P2"], CN)
    sub, used = sc.shunt_subckt(sh)
    assert used == "shuntcircuit.spice.writer.netlist_text(form='passive', opamp='ideal')"
    assert "generated by shuntcircuit" in sub and "* form: passive" in sub
    np.testing.assert_allclose(reader.read_oneport(sub).impedance(F), sh.impedance(F), rtol=1e-12)
    res = sa.confirm(sh, CP, python_poles=st.loop_poles(sh, CP))
    assert res["ngspice_pz"]["writer"] == used and res["ngspice_transient"]["writer"] == used
    assert res["ngspice_pz"]["comparison"]["agree"]
    assert res["ngspice_transient"]["verdict"] == "growing"
    # a finite-gain NIC: the tree form with the NIC's own single-pole model (A0 = 1e5 ohm, C = 1/(2 pi GBW))
    # and an ideal NIC with it (own model: the ideal VCVS); names that clash as SPICE instances are no obstacle
    z = R(2e3, "Rz")
    sh = (NIC(C(0.8 * CP), 1e3, 1e3, A0=1e5, GBW=1e6) | z | z) + NIC(R(5.0), 1e3, 2e3)
    sub, used = sc.shunt_subckt(sh)
    assert used == "shuntcircuit.spice.writer.netlist_text(form='tree', opamp='own')"
    assert "R1 x ref 100k" in sub and f"C1 x ref {format_value(1 / (2 * math.pi * 1e6))}" in sub
    assert f"E1 out ref inp inn {format_value(IDEAL_GAIN)}" in sub  # the ideal NIC: VCVS of gain IDEAL_GAIN
    assert sum(ln.startswith("XU") for ln in sub.splitlines()) == 2


def test_run_deck_ignores_the_callers_spiceinit(tmp_path, monkeypatch):
    # the one runner: -n and a private HOME/working directory, so no .spiceinit of the caller is read
    (tmp_path / ".spiceinit").write_text("echo SPICEINIT_WAS_READ\n")
    monkeypatch.setenv("HOME", str(tmp_path))
    monkeypatch.chdir(tmp_path)
    out, files = runner.run_deck("* t\nR1 a 0 1k\nI1 0 a DC 1m\n.control\nop\nwrdata v.txt v(a)\n.endc\n.end\n")
    assert "SPICEINIT_WAS_READ" not in out
    assert float(files["v.txt"].split()[1]) == pytest.approx(1.0, rel=1e-9)
    with pytest.raises(ValueError, match="ASCII"):
        runner.run_deck("* t \u00e9\n.end\n")


def test_gic_single_pole_confirmed_stable():
    from shuntcircuit.circuits.gic import GIC

    sh = R(2.7e3) + GIC(3.0, 10e3, A0=1e5, GBW=1e6)
    v = sa.assess(sh, CP, spice=True)
    assert v.evidence["ngspice_transient"]["verdict"] == "decaying"
    pz = v.evidence["ngspice_pz"]
    assert pz["ran"] and pz["comparison"]["agree"], pz
    assert v.stable, v.summary


def test_missing_ngspice_gives_unconfirmed_not_stable(monkeypatch, tmp_path):
    monkeypatch.setenv("PATH", str(tmp_path))  # no ngspice on PATH
    v = sa.assess(C(-0.8 * CP) | R(10e3), CP, spice=True)
    assert v.status == "unconfirmed" and not v.stable
    assert v.evidence["ngspice_pz"]["ran"] is False
    assert "not found" in v.evidence["ngspice_pz"]["reason"]
    assert "did not run" in v.summary


@pytest.mark.ngspice
def test_pz_returning_part_of_the_poles_confirms_them_unless_a_missing_one_is_unstable():
    # a passive R || (L + C) shunt on Cp: ngspice's pz finds the true poles; a pole that only the Python side
    # lists (appended here) is "missed" by pz. Missed and stable: pz still confirms what it found. Missed and
    # in the right half-plane: the check cannot vouch for it, so it is unconfirmed.
    sh = R(1e3) | (L(0.1) + C(1e-7))
    poles = st.loop_poles(sh, CP)
    assert np.all(poles.real < 0)
    sub, _ = sc.shunt_subckt(sh)
    stable_extra = np.append(poles, -5e3 + 2e4j)
    res = sa.confirm_subckt(sub, "DUT", CP, python_poles=stable_extra, tran=False, python_status="stable")
    assert res["ngspice_pz"]["status"] == "stable" and "missed" in res["ngspice_pz"]["note"]
    unstable_extra = np.append(poles, 5e3 + 2e4j)
    res = sa.confirm_subckt(sub, "DUT", CP, python_poles=unstable_extra, tran=False, python_status="stable")
    assert res["ngspice_pz"]["status"] == "unconfirmed"
    exact = sa.confirm_subckt(sub, "DUT", CP, python_poles=poles, tran=False)
    assert exact["ngspice_pz"]["status"] == "stable" and "note" not in exact["ngspice_pz"]
