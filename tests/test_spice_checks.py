"""ngspice .pz and transient checks against closed forms and the Python poles (real ngspice, no mocks)."""

import math

import numpy as np
import pytest
from _helpers import CN, CP, TABLE1

from shuntcircuit.spice import checks as sc
from shuntcircuit.stability import loop as st
from shuntcircuit.circuits import C, L, R, eq38
from shuntcircuit.circuits.nic import NIC

pytestmark = pytest.mark.ngspice


def test_ngspice_present():
    assert sc.ngspice_path() is not None


def test_pz_series_rlc_closed_form():
    r, l, c = 100.0, 0.1, 100e-9
    cs = CP * c / (CP + c)
    wd = math.sqrt(1 / (l * cs) - (r / (2 * l)) ** 2)
    res = sc.pz_poles(R(r) + L(l) + C(c), CP, writer="own")
    p = res["poles"]
    p = np.sort_complex(p[np.abs(p) > 1.0])
    np.testing.assert_allclose(p, [-r / (2 * l) - 1j * wd, -r / (2 * l) + 1j * wd], rtol=1e-9)


@pytest.mark.parametrize("ratio", [0.98, 1.02])
def test_parallel_nc_pz_and_transient(ratio):
    rr = 10e3
    cn = -ratio * CP
    pole = -1.0 / (rr * (CP + cn))
    res = sc.pz_poles(C(cn) | R(rr), CP, writer="own")
    np.testing.assert_allclose(res["poles"], [pole], rtol=1e-9)
    tr = sc.transient(C(cn) | R(rr), CP, tstop=12 / abs(pole), tstep=0.02 / abs(pole), writer="own")
    assert tr["ran"]
    assert tr["verdict"] == ("growing" if pole > 0 else "decaying")
    # also when the growing case runs away (ratio 1.02: e^12 in the window): the rate is fitted before
    assert tr["growth_rate"] == pytest.approx(pole, rel=0.05)


def test_transient_detects_growth_of_slow_oscillation():
    # series RLC with R < 0: growth -R/(2L), no runaway within the window
    r, l, c = -20.0, 0.1, 100e-9
    growth = -r / (2 * l)
    tr = sc.transient(R(r) + L(l) + C(c), CP, tstop=5 / growth, tstep=2e-6, writer="own")
    assert tr["verdict"] == "growing" and not tr["runaway"]
    assert tr["growth_rate"] == pytest.approx(growth, rel=0.05)


@pytest.mark.parametrize("name", sorted(TABLE1))
def test_table1_unstable_by_pz_and_transient(name):
    ro, lo1, co, lo2 = TABLE1[name]
    sh = eq38(ro, lo1, co, lo2, CN)
    v = st.assess(sh, CP, spice=True, spice_kwargs={"writer": "own"})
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
    tr = sc.transient(eq38(ro, lo1, co, lo2, CN), CP, tstop=1e-3, tstep=1e-6, writer="own")
    assert tr["verdict"] == "growing"
    assert tr["growth_rate"] == pytest.approx(growth, rel=0.05)


def test_stable_design_confirmed_by_all_checks():
    v = st.assess(C(-0.8 * CP) | R(10e3), CP, spice=True, spice_kwargs={"writer": "own"})
    assert v.stable, v.summary
    assert v.evidence["ngspice_transient"]["verdict"] == "decaying"


def test_pz_disagreement_is_unconfirmed_not_stable():
    # finite-GBW NIC: ngspice pz returns wrong (all-real) poles on this deck; the transient agrees with
    # the Python poles, so the verdict must not be "stable", and the pz entry must say "unconfirmed"
    sh = NIC(C(0.8 * CP), 1e3, 1e3, A0=1e5, GBW=1e6) | R(1e4)
    v = st.assess(sh, CP, spice=True, spice_kwargs={"writer": "own"})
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
    ok = sc.confirm(sh, CP, python_poles=true, tran=False, writer="own")["ngspice_pz"]
    assert ok["ran"] and ok["comparison"]["agree"] and ok["status"] == "stable"
    bad = sc.confirm(sh, CP, python_poles=1.5 * true, tran=False, writer="own")["ngspice_pz"]
    assert bad["ran"] and not bad["comparison"]["agree"]
    assert bad["status"] == "unconfirmed"


def test_nic_gbw_transient_matches_python_growth():
    sh = NIC(C(-CN), 1e3, 1e3, A0=1e5, GBW=1e6) | (R(2.755e3) | L(3.215))
    p = st.loop_poles(sh, CP)
    growth = p.real.max()
    assert growth > 0
    tr = sc.transient(sh, CP, tstop=1e-3, tstep=2e-6, writer="own")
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


def test_subckt_text_rejects_bad_name():
    with pytest.raises(ValueError, match="subcircuit name"):
        sc.subckt_text(R(1.0), "bad name\n.control")


def test_auto_writer_is_the_project_netlist_writer():
    sh = eq38(*TABLE1["P2"], CN)
    res = sc.confirm(sh, CP, python_poles=st.loop_poles(sh, CP))
    assert res["ngspice_pz"]["writer"].startswith("shuntcircuit.netlist")
    assert res["ngspice_pz"]["comparison"]["agree"]
    assert res["ngspice_transient"]["verdict"] == "growing"


def test_gic_single_pole_confirmed_stable():
    from shuntcircuit.circuits.gic import GIC

    sh = R(2.7e3) + GIC(3.0, 10e3, A0=1e5, GBW=1e6)
    v = st.assess(sh, CP, spice=True, spice_kwargs={"writer": "own"})
    assert v.evidence["ngspice_transient"]["verdict"] == "decaying"
    pz = v.evidence["ngspice_pz"]
    assert pz["ran"] and pz["comparison"]["agree"], pz
    assert v.stable, v.summary


def test_missing_ngspice_gives_unconfirmed_not_stable(monkeypatch):
    monkeypatch.setattr(sc, "ngspice_path", lambda: None)
    v = st.assess(C(-0.8 * CP) | R(10e3), CP, spice=True, spice_kwargs={"writer": "own"})
    assert v.status == "unconfirmed" and not v.stable
    assert v.evidence["ngspice_pz"]["ran"] is False
    assert "did not run" in v.summary
