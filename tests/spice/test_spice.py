"""ngspice runners against closed forms (real ngspice: shared library and ``ngspice -b``, no mocks)."""

import math
import struct

import numpy as np
import pytest

from shuntcircuit.circuits import GIC, C, L, R
from shuntcircuit.circuits.nic import NIC
from shuntcircuit.cli import main
from shuntcircuit.spice.runner import SpiceError, ac_impedance, log_grid, read_raw, run_batch, sweep_plan
from shuntcircuit.spice.writer import IDEAL_GAIN, opamp_subckt, write_netlist

pytestmark = pytest.mark.ngspice
RUNNERS = ("pyspice", "batch")
F = log_grid(10.0, 10e3, 20)  # 10 Hz .. 10 kHz, one ac dec sweep


def w(f):
    return 2j * np.pi * np.asarray(f, dtype=float)


@pytest.fixture(scope="module")
def rc_netlist(tmp_path_factory):
    d = tmp_path_factory.mktemp("rc")
    return write_netlist(R(1e3, "Ra") | C(1e-6, "Ca"), d / "rc.cir", "RC", form="passive")


# --- rawfile reader -----------------------------------------------------------------------------------------
def test_read_raw_hand_built(tmp_path):
    """A binary rawfile written here byte by byte (format: ngspice manual, 'rawfile')."""
    hdr = (
        b"Title: t\nDate: x\nPlotname: AC Analysis\nFlags: complex\nNo. Variables: 2\nNo. Points: 2\n"
        b"Variables:\n\t0\tfrequency\tfrequency grid=3\n\t1\tv(a)\tvoltage\nBinary:\n"
    )
    vals = [(10.0, 0.0, 1.5, -2.5), (20.0, 0.0, 1 / 3, math.pi)]
    data = b"".join(struct.pack("<4d", *row) for row in vals)
    hdr2 = hdr.replace(b"complex", b"real").replace(b"AC Analysis", b"Transient Analysis")
    data2 = b"".join(struct.pack("<2d", *row) for row in [(0.0, 1.0), (1e-3, -1.0)])
    path = tmp_path / "x.raw"
    path.write_bytes(hdr + data + hdr2 + data2)
    p1, p2 = read_raw(path)
    assert p1.plotname == "AC Analysis" and p1.is_complex and not p2.is_complex
    assert p1.vectors["frequency"].tolist() == [10.0, 20.0]
    assert p1.vectors["v(a)"].tolist() == [1.5 - 2.5j, 1 / 3 + math.pi * 1j]
    assert p2.vectors["v(a)"].tolist() == [1.0, -1.0]
    path.write_bytes(hdr + data[:-8])
    with pytest.raises(SpiceError, match="truncated"):
        read_raw(path)


# --- sweep planning ------------------------------------------------------------------------------------------
def test_sweep_plan():
    assert sweep_plan(np.linspace(10, 1e4, 2000))[0][0].startswith("ac lin 2000 ")
    assert sweep_plan(log_grid(10, 1e4, 667))[0][0].startswith("ac dec 667 ")
    assert len(sweep_plan(np.geomspace(37.0, 81.0, 50))) == 1  # < 1 decade: always a dec sweep
    geo = sweep_plan(np.geomspace(10, 1e4, 2000))  # 666.3 per decade: cut into runs under a decade
    assert len(geo) == 3 and all(c.startswith("ac dec 667 ") for c, _ in geo)
    # 'ac lin 2' gives ngspice one point (its delta is 0 for two steps): two points are a short 'ac dec'
    assert [c.split()[:2] for c, _ in sweep_plan(np.array([10.0, 11.0, 50.0, 51.5]))] == [["ac", "dec"]] * 2
    assert [c for c, _ in sweep_plan(np.array([1.0, 1e2, 1e4]))] == [f"ac lin 1 {x} {x}" for x in (1.0, 100.0, 1e4)]
    # two points a decade apart: 'ac dec 1' could make ngspice loop forever (floor(N * D) = 0 steps)
    assert not any(c.startswith("ac dec 1 ") for c, _ in sweep_plan(np.array([37.3, 373.0])))
    assert sweep_plan(np.array([37.3, 373.0]), strict=True) == sweep_plan(np.array([37.3, 373.0]))
    rng = np.random.default_rng(7)
    for f in (
        np.sort(rng.uniform(10, 1e4, 101)),
        np.geomspace(10, 1e4, 2000),
        np.r_[np.linspace(10, 100, 10), np.geomspace(200, 5e3, 30)],
    ):
        plan = sweep_plan(f)
        assert np.array_equal(np.concatenate([e for _, e in plan]), f)  # every point, once, in order


# --- impedance against closed forms ------------------------------------------------------------------------
@pytest.mark.parametrize("runner", RUNNERS)
def test_rc_closed_form_any_shape_order(rc_netlist, runner):
    f = np.array([[1e3, 10.0, 1e3], [37.5, 12345.6, 10.0]])  # unsorted, duplicates, 2-D: short runs
    z = ac_impedance(rc_netlist, "SHUNT_RC", f, runner=runner)
    assert z.shape == f.shape
    np.testing.assert_allclose(z, 1 / (1 / 1e3 + w(f) * 1e-6), rtol=1e-12)
    for ff in (F, np.geomspace(10, 1e4, 700), np.sort(np.random.default_rng(3).uniform(10, 1e4, 30))):
        z = ac_impedance(rc_netlist, "SHUNT_RC", ff, runner=runner)  # one dec sweep, three, many short runs
        np.testing.assert_allclose(z, 1 / (1 / 1e3 + w(ff) * 1e-6), rtol=1e-12)
    z = ac_impedance(rc_netlist, "shunt_rc", 50.0, runner=runner)  # scalar in, 0-d out; case-insensitive
    assert z.shape == () and abs(z / (1 / (1 / 1e3 + w(50.0) * 1e-6)) - 1) < 1e-12


def test_whole_decade_grids_hit_exactly(rc_netlist):
    # ngspice rounds floor(N * D) of these the other way (D = log10(373/37.3) is not exactly 1): the runner
    # notices the mismatch and retries without the edge case; two points must not hang ngspice (batch: timeout)
    for f in (log_grid(37.3, 373.0, 10), log_grid(37.3, 373.0, 667), np.array([37.3, 373.0])):
        z = ac_impedance(rc_netlist, "SHUNT_RC", f, runner="batch", timeout=20)
        np.testing.assert_allclose(z, 1 / (1 / 1e3 + w(f) * 1e-6), rtol=1e-12)


@pytest.mark.parametrize("runner", RUNNERS)
def test_leak_removed_exactly(rc_netlist, runner):
    # a leak as small as the circuit itself changes V(a) by ~50 %; removing it must give Z back exactly
    z = ac_impedance(rc_netlist, "SHUNT_RC", F, runner=runner, r_leak=1e3)
    np.testing.assert_allclose(z, 1 / (1 / 1e3 + w(F) * 1e-6), rtol=1e-12)


@pytest.mark.parametrize("runner", RUNNERS)
def test_capacitor_only_nodes(tmp_path, runner):
    # node between two capacitors has no DC path at all: the deck skips the operating point (noopac)
    path = write_netlist(C(1e-6, "C1") + C(2e-6, "C2") + L(0.1, "L1"), tmp_path / "cc.cir", "CC", form="passive")
    z = ac_impedance(path, "SHUNT_CC", F, runner=runner)
    np.testing.assert_allclose(z, 1 / (w(F) * 1e-6) + 1 / (w(F) * 2e-6) + w(F) * 0.1, rtol=1e-12)


@pytest.mark.parametrize("runner", RUNNERS)
def test_negative_elements_passive(tmp_path, runner):
    path = write_netlist(C(-1e-7, "Cn") | (R(2e3, "Ro") + L(-0.2, "Ln")), tmp_path / "n.cir", "N", form="passive")
    z = ac_impedance(path, "SHUNT_N", F, runner=runner)
    np.testing.assert_allclose(z, 1 / (w(F) * -1e-7 + 1 / (2e3 + w(F) * -0.2)), rtol=1e-11)


def _nic_finite(zn, r1, r2, a):
    # by hand: V+ = Vp, V- = Vo R1/(R1+R2), Vo = A (V+ - V-)  ->  Vo = Vp A (R1+R2)/(R1+R2+A R1);
    # I into p = (Vp - Vo)/Zn  ->  Z_in = Zn (R1+R2+A R1) / (R1+R2 - A R2)
    return zn * (r1 + r2 + a * r1) / (r1 + r2 - a * r2)


@pytest.mark.parametrize("runner", RUNNERS)
def test_ideal_opamp_nic(tmp_path, runner):
    r1, r2 = 4.7e3, 10e3
    path = write_netlist(NIC(C(1e-7, "Cx"), r1, r2, "U1"), tmp_path / "nic.cir", "NIC1")
    z = ac_impedance(path, "SHUNT_NIC1", F, runner=runner)
    zn = 1 / (w(F) * 1e-7)
    np.testing.assert_allclose(z, _nic_finite(zn, r1, r2, IDEAL_GAIN), rtol=1e-11)  # the VCVS exactly
    dev = np.abs(z / (-zn * r1 / r2) - 1)  # Eq. (41), ideal: off by (R1 + R2)^2 / (R1 R2 G) to first order
    np.testing.assert_allclose(dev, (r1 + r2) ** 2 / (r1 * r2 * IDEAL_GAIN), rtol=1e-3)


@pytest.mark.parametrize("runner", RUNNERS)
def test_single_pole_nic_vs_model(tmp_path, runner):
    a0, gbw, r1, r2 = 1e5, 1e6, 10e3, 10e3
    nic = NIC(C(98.02e-9, "Co") + L(0.1645, "Lo2"), r1, r2, "U1", A0=a0, GBW=gbw)
    path = write_netlist(nic, tmp_path / "sp.cir", "SP", opamp="single-pole")
    z = ac_impedance(path, "SHUNT_SP", F, runner=runner)
    zn = 1 / (w(F) * 98.02e-9) + w(F) * 0.1645
    gain = a0 / (1 + w(F) * a0 / (2 * np.pi * gbw))
    z_model = _nic_finite(zn, r1, r2, gain)
    np.testing.assert_allclose(z, z_model, rtol=1e-10)
    np.testing.assert_allclose(z, nic.impedance(F), rtol=1e-10)  # the package's numeric NIC model
    # the deviation from ideal is real (up to ~4 % at 10 kHz) and is the one the model predicts
    ideal = -zn * r1 / r2
    dev_sp, dev_model = z / ideal - 1, z_model / ideal - 1
    assert np.abs(dev_sp).max() > 1e-2
    np.testing.assert_allclose(dev_sp, dev_model, rtol=1e-6)


@pytest.mark.parametrize("runner", RUNNERS)
def test_rails_model_small_signal_is_single_pole(tmp_path, runner):
    # inside the rails the clip is the identity: AC (linearised at the zero operating point) = plain model
    nic = NIC(C(92.68e-9, "Cn"), 10e3, 10e3, "U1", A0=1e5, GBW=1e6)
    path = write_netlist(nic, tmp_path / "r.cir", "R", opamp="single-pole", rails=(-15.0, 15.0))
    np.testing.assert_allclose(ac_impedance(path, "SHUNT_R", F, runner=runner), nic.impedance(F), rtol=1e-10)


@pytest.mark.parametrize("runner", RUNNERS)
def test_gic_against_ideal_inductor(tmp_path, runner):
    """Synthetic inductor (issue 5): Antoniou GIC with ideal op-amps vs a plain inductor, both in ngspice."""
    lval = 3.215  # Table 1 Lo1 (P1)
    gic = write_netlist(GIC(lval, 10e3, "G1"), tmp_path / "gic.cir", "GIC")
    ind = write_netlist(L(lval, "Lx"), tmp_path / "l.cir", "IND", form="passive")
    zg = ac_impedance(gic, "SHUNT_GIC", F, runner=runner)
    zl = ac_impedance(ind, "SHUNT_IND", F, runner=runner)
    np.testing.assert_allclose(zl, w(F) * lval, rtol=1e-12)
    np.testing.assert_allclose(zg, zl, rtol=1e-6)  # ideal op-amps of gain 1e9: DC term 2R/G ~ 2e-5 ohm
    # finite GBW: ngspice agrees with the package's finite-gain GIC model
    g2 = GIC(lval, 10e3, "G2", A0=1e5, GBW=10e6)
    p2 = write_netlist(g2, tmp_path / "gic2.cir", "GIC2", opamp="single-pole")
    np.testing.assert_allclose(ac_impedance(p2, "SHUNT_GIC2", F, runner=runner), g2.impedance(F), rtol=1e-9)


# --- transient saturation of the op-amp model (issue 5) --------------------------------------------------------
def _sat_deck(rails, ilim, follower):
    oa = "\n".join(opamp_subckt("OA", ("single-pole", 1e5, 1e6, rails, ilim, 1.0)))
    if follower:  # unity follower into 10 ohm: 1 V peak asks for 100 mA
        body = "Vin in 0 SIN(0 1 1k)\nXU in out out 0 OA\nRload out 0 10"
    else:  # non-inverting gain 2: 5 V peak in asks for 10 V out
        body = "Vin in 0 SIN(0 5 1k)\nXU in m out 0 OA\nR2 out m 10k\nR1 m 0 10k"
    return f"saturation test\n{oa}\n{body}\n.end\n"


@pytest.mark.parametrize(
    "rails, ilim, follower, peak",
    [
        (None, None, False, 10.0),
        ((-5.0, 4.0), None, False, None),
        (None, None, True, 1.0),
        (None, 0.02, True, 0.2),
    ],
)
def test_opamp_saturation_transient(rails, ilim, follower, peak):
    p = run_batch(_sat_deck(rails, ilim, follower), ["tran 2u 3m"], ["time", "v(out)"])[0]
    v = p.vectors["v(out)"]
    if rails is not None:
        assert v.max() == pytest.approx(4.0, abs=1e-9) and v.min() == pytest.approx(-5.0, abs=1e-9)
    else:
        assert v.max() == pytest.approx(peak, rel=2e-3) and v.min() == pytest.approx(-peak, rel=2e-3)


# --- errors -----------------------------------------------------------------------------------------------
@pytest.mark.parametrize("runner", RUNNERS)
def test_ngspice_error_message_surfaces(tmp_path, runner):
    path = tmp_path / "bad.cir"
    path.write_text(".subckt BAD a b\nR1 a b 1k\nQ1 a b x nosuchmodel\n.ends BAD\n")
    with pytest.raises(SpiceError) as exc:
        ac_impedance(path, "BAD", F, runner=runner)
    msg = str(exc.value).lower()
    assert "nosuchmodel" in msg and "could not find a valid modelname" in msg  # ngspice's own words


@pytest.mark.parametrize("runner", RUNNERS)
def test_control_block_refused_before_running(tmp_path, runner):
    marker = tmp_path / "pwned"
    path = tmp_path / "evil.cir"
    path.write_text(f".subckt EVIL a b\nR1 a b 1k\n.ends EVIL\n.control\nshell touch {marker}\n.endc\n")
    with pytest.raises(ValueError, match="control"):
        ac_impedance(path, "EVIL", F, runner=runner)
    assert not marker.exists()


def test_bad_arguments(rc_netlist, tmp_path):
    with pytest.raises(ValueError, match="runner"):
        ac_impedance(rc_netlist, "SHUNT_RC", F, runner="subprocess")
    with pytest.raises(ValueError, match="f must"):
        ac_impedance(rc_netlist, "SHUNT_RC", [10.0, -1.0])
    with pytest.raises(ValueError, match="at least one"):
        ac_impedance(rc_netlist, "SHUNT_RC", [])
    with pytest.raises(ValueError, match="no subcircuit"):
        ac_impedance(rc_netlist, "SHUNT_XX", F)
    with pytest.raises(FileNotFoundError):
        ac_impedance(tmp_path / "missing.cir", "SHUNT_RC", F)


def test_ngspice_missing(rc_netlist, monkeypatch):
    monkeypatch.setenv("PATH", "/nonexistent")
    with pytest.raises(SpiceError, match="not found"):
        ac_impedance(rc_netlist, "SHUNT_RC", F, runner="batch")


# --- CLI ---------------------------------------------------------------------------------------------------
def test_cli_ac(rc_netlist, tmp_path, capsys):
    assert main(["ac", str(rc_netlist), "--fmin", "10", "--fmax", "10k", "--points", "7", "--runner", "batch"]) == 0
    rows = capsys.readouterr().out.strip().splitlines()
    assert rows[0] == "f_Hz,re_ohm,im_ohm" and len(rows) == 8
    f, re_, im = np.array([[float(x) for x in r.split(",")] for r in rows[1:]]).T
    np.testing.assert_allclose(f, np.geomspace(10, 1e4, 7), rtol=1e-15)
    np.testing.assert_allclose(re_ + 1j * im, 1 / (1e-3 + w(f) * 1e-6), rtol=1e-12)
    out = tmp_path / "z.csv"
    assert (
        main(["ac", str(rc_netlist), "--subckt", "SHUNT_RC", "--points", "5", "--spacing", "lin", "--csv", str(out)])
        == 0
    )
    assert out.read_text().count("\n") == 6
    assert main(["ac", str(rc_netlist), "--fmin", "1k", "--fmax", "10"]) == 2
    assert "fmin" in capsys.readouterr().err


# --- random circuits: writer + runner against the numeric model --------------------------------------------
def _trees(allow_negative):
    from hypothesis import strategies as st

    mags = {"R": (1e1, 1e5), "L": (1e-3, 10.0), "C": (1e-9, 1e-5)}

    @st.composite
    def leaf(draw):
        kind = draw(st.sampled_from("RLC"))
        lo, hi = mags[kind]
        val = 10 ** draw(st.floats(np.log10(lo), np.log10(hi)))
        if allow_negative and draw(st.booleans()):
            val = -val
        return {"R": R, "L": L, "C": C}[kind](val)

    return st.recursive(
        leaf(),
        lambda kids: st.lists(kids, min_size=2, max_size=3).map(
            lambda ps: ps[0] + ps[1] if len(ps) == 2 else ps[0] | ps[1] | ps[2]
        ),
        max_leaves=7,
    )


def _hypothesis_ngspice(allow_negative, form, rtol):
    from hypothesis import HealthCheck, assume, given, settings

    @settings(max_examples=25, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
    @given(_trees(allow_negative))
    def run(tree):
        import tempfile
        from pathlib import Path

        z_num = tree.impedance(F)
        # an exact short or a pole on the grid: nothing to compare (assume, so over-filtering is reported)
        assume(np.all(np.isfinite(z_num)) and np.min(np.abs(z_num)) >= 1e-6)
        with tempfile.TemporaryDirectory() as d:
            path = write_netlist(tree, Path(d) / "t.cir", "T", form=form)
            z = ac_impedance(path, "SHUNT_T", F)
        # near a resonance |Z| is far below its elements' impedances, which costs digits: tolerances are
        # set from 60 examples (passive worst 1e-10, nic worst 4e-7 with the 1e9-gain op-amps)
        np.testing.assert_allclose(z, z_num, rtol=rtol)

    run()


@pytest.mark.slow
def test_random_passive_trees_in_ngspice():
    _hypothesis_ngspice(False, "passive", 1e-8)


@pytest.mark.slow
def test_random_negative_trees_nic_form_in_ngspice():
    _hypothesis_ngspice(True, "nic", 1e-5)
    _hypothesis_ngspice(True, "passive", 1e-8)


def test_table1_p1_transient_rails_instead_of_runaway(tmp_path):
    """The paper's P1 shunt on its patch (Cp = |Cn|/1.02) is unstable (docs/stability.md): with single-pole op-amps
    an impulse grows without bound in ngspice; with +/-15 V rails the op-amps saturate and stay there."""
    from shuntcircuit.circuits import eq38
    from shuntcircuit.spice.writer import PAPER_TABLE1

    peaks = {}
    for rails in (None, (-15.0, 15.0)):
        kw = {"rails": rails} if rails else {}
        path = write_netlist(
            eq38(**PAPER_TABLE1["P1"]), tmp_path / "p1.cir", "P1", opamp="single-pole", A0=1e5, GBW=1e6, **kw
        )
        deck = f'kick\n.include "{path}"\nX1 a 0 SHUNT_P1\nCp a 0 90.86n\nI1 0 a PULSE(0 1m 0 1u 1u 10u)\n.end\n'
        p = run_batch(deck, ["tran 1u 5m"], ["time", "v(a)", "v(x1.u1_o)", "v(x1.u2_o)"])[0]
        peaks[rails] = {k: float(np.abs(x).max()) for k, x in p.vectors.items() if k != "time"}
    assert min(peaks[None].values()) > 1e6  # runaway (ngspice itself reports nothing)
    sat = peaks[(-15.0, 15.0)]
    assert 14.9 < sat["v(x1.u1_o)"] <= 15.0 + 1e-9 and 14.9 < sat["v(x1.u2_o)"] <= 15.0 + 1e-9
    assert sat["v(a)"] < 15.0
