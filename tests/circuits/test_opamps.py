"""The op-amp catalogue and its ngspice macro-model, measured in ngspice against each part's own figures.

Every catalogue part is put through one ngspice run (:func:`_measure`: an operating point, an AC sweep and a
transient of a few small test circuits side by side in one deck) and each measured figure must lie within 5 %
of the record's datasheet number (or, for the unity-gain frequency, of the closed form that ``A0``, ``GBW`` and
``f_p2`` imply). Vendor macro-model libraries: the screen refuses what ngspice would execute, and a NIC on a
small synthetic vendor model (with a diode ``.model``) simulates.
"""

import functools
import math

import numpy as np
import pytest

from shuntcircuit.circuits import NIC, R
from shuntcircuit.circuits.opamps import (
    CATALOGUE,
    OpAmp,
    opamp_by_name,
    second_pole_for_phase_margin,
    two_pole_unity_gain_frequency,
)
from shuntcircuit.spice.reader import NetlistError, check_netlist_text, read_opamp_library
from shuntcircuit.spice.runner import ac_impedance, run_batch
from shuntcircuit.spice.writer import macromodel_subckt, netlist_text, vendor_wrapper_subckt

PARTS = sorted(CATALOGUE)
TOL = 0.05  # every measured figure within 5 % of the part's own
# the measurements of one part are one cached ngspice run: keep its tests on one xdist worker
MEASURED = pytest.mark.xdist_group("opamp-macromodel")


# --- the records ---------------------------------------------------------------------------------------------
def test_catalogue_has_the_three_kinds_of_part():
    assert {"TL072", "OPA2134", "OPA547"} <= set(CATALOGUE)
    with pytest.raises(TypeError):
        CATALOGUE["X"] = CATALOGUE["TL072"]  # read-only mapping
    for p in CATALOGUE.values():
        assert "typical" in p.datasheet and any(doc in p.datasheet for doc in ("SLOS080", "SBOS058", "SBOS056"))
        assert p.f_p2 > p.GBW / 10  # a second pole near the crossover, not a stray one below f_p1
    assert CATALOGUE["TL072"].A0 == 200e3 and CATALOGUE["TL072"].GBW == 5.25e6  # SLOS080V table 6.8
    assert CATALOGUE["TL072"].slew == 20e6 and CATALOGUE["TL072"].phase_margin == 56.0  # table 6.9


def test_opamp_by_name_and_errors():
    assert opamp_by_name("tl072") is CATALOGUE["TL072"]
    with pytest.raises(ValueError, match="TL072.*OPA2134|catalogue holds"):
        opamp_by_name("LM741")


def _kw(**over):
    base = dict(
        name="X1",
        A0=1e5,
        GBW=1e6,
        f_p2=3e6,
        slew=1e6,
        supply=15.0,
        supply_range=(5.0, 18.0),
        swing=13.0,
        i_limit=0.02,
        r_out=50.0,
        ib=1e-9,
        ios=1e-10,
        vos=1e-3,
        datasheet="test record",
    )
    base.update(over)
    return base


@pytest.mark.parametrize(
    "over, match",
    [
        ({"A0": 0.5}, "A0 must be > 1"),
        ({"GBW": -1.0}, "GBW must be > 0"),
        ({"f_p2": 5.0}, "f_p2 must be above the dominant pole"),
        ({"swing": 16.0}, r"swing must lie in \(0, supply\)"),
        ({"supply_range": (16.0, 18.0)}, "min <= supply <= max"),
        ({"i_limit": 0.0}, "i_limit must be > 0"),
        ({"vos": 2.0}, r"\|vos\| < 1"),
        ({"datasheet": "10 \u00b5A"}, "printable ASCII"),
        ({"name": "bad name"}, "part number"),
        ({"phase_margin": 95.0}, r"phase_margin must lie in the open interval \(0.0, 90.0\)"),
    ],
)
def test_opamp_validation_names_the_parameter(over, match):
    with pytest.raises(ValueError, match=match):
        OpAmp(**_kw(**over))


def test_swing_at_keeps_the_headroom():
    p = OpAmp(**_kw())
    assert p.swing_at() == 13.0 and p.swing_at(10.0) == pytest.approx(8.0)
    with pytest.raises(ValueError, match=r"recommended range \[5.0, 18.0\]"):
        p.swing_at(20.0)


def test_second_pole_and_unity_gain_closed_forms():
    # independent check by brute force on a dense grid: |A| = 1 and the phase margin there
    A0, gbw, pm = 2e5, 5.25e6, 56.0
    fp2 = second_pole_for_phase_margin(A0, gbw, pm)
    f = np.geomspace(1e5, 1e8, 400001)
    a = A0 / ((1 + 1j * f / (gbw / A0)) * (1 + 1j * f / fp2))
    k = int(np.argmin(np.abs(np.abs(a) - 1)))
    assert f[k] == pytest.approx(two_pole_unity_gain_frequency(A0, gbw / A0, fp2), rel=1e-4)
    assert 180 + np.degrees(np.angle(a[k])) == pytest.approx(pm, abs=1e-2)
    assert fp2 == pytest.approx(f[k] / math.tan(math.radians(90 - pm)), rel=1e-3)  # A0 >> 1 approximation


# --- the macro-model measured in ngspice ---------------------------------------------------------------------
def _second_supply(p: OpAmp) -> float:
    return round(0.5 * (p.supply_range[0] + p.supply), 1)


def _deck(p: OpAmp) -> tuple[str, str, dict]:
    """One deck with the test circuits of every figure; returns (deck, tran command, step settings)."""
    step = 50.0 if p.supply >= 30 else 10.0  # the datasheets' slew conditions (OPA547: 50 Vpp)
    ramp = step / p.slew
    td, pw = 0.2 * ramp, 3 * ramp
    oa = "\n".join(macromodel_subckt("OA", p))
    ob = "\n".join(macromodel_subckt("OB", p, supply=_second_supply(p)))
    h = step / 2
    body = f"""macro-model test deck for {p.name}
{oa}
{ob}
* A: open loop, offset nulled at the + input (AC: gain and phase)
Va pa 0 DC {-p.vos!r} AC 1
XA pa 0 oa 0 OA
* B: follower with grounded input: offset at the output, bias currents in the 0 V sources
Vb1 pb 0 DC 0
XB pb nb ob 0 OA
Vb2 ob nb DC 0
* C: follower, large step (slew rate)
Vc pc 0 PULSE({-h!r} {h!r} {td!r} 1e-9 1e-9 {pw!r} {10 * pw!r})
XC pc oc oc 0 OA
* D: driven into the rails (open loop): unloaded, into the datasheet load, and at a second supply
Vd1 pd1 0 DC 1
Vd2 pd2 0 DC -1
XD1 pd1 0 od1 0 OA
XD2 pd2 0 od2 0 OA
XD3 pd1 0 od3 0 OA
RD3 od3 0 {p.swing_load!r}
XD4 pd1 0 od4 0 OB
* E: followers asked for 1 V into 1 ohm (current limit)
XE1 pd1 oe1 oe1 0 OA
RE1 oe1 0 1
XE2 pd2 oe2 oe2 0 OA
RE2 oe2 0 1
.end
"""
    tran = f"tran {ramp / 400!r} {td + 2 * pw + ramp!r} 0 {ramp / 400!r}"
    return body, tran, {"h": h, "td": td, "pw": pw}


def _crossing(t, y, level, rising, after):
    m = t > after
    t, y = t[m], y[m]
    s = (y - level) if rising else (level - y)
    k = int(np.argmax(s >= 0))
    assert s[k] >= 0 and k > 0, "no crossing"
    return t[k - 1] + (t[k] - t[k - 1]) * (-s[k - 1]) / (s[k] - s[k - 1])


@functools.cache
def _measure(name: str) -> dict:
    p = CATALOGUE[name]
    deck, tran, st = _deck(p)
    vecs = ["v(oa)", "v(ob)", "i(vb1)", "i(vb2)", "v(oc)", "v(od1)", "v(od2)", "v(od3)", "v(od4)", "v(oe1)", "v(oe2)"]
    op, ac, tr = run_batch(deck, ["op", "ac dec 100 1m 1g", tran], vecs)
    m = {k: float(op.vectors[k][0]) for k in vecs}
    f = np.real(ac.vectors["frequency"])
    a = ac.vectors["v(oa)"]
    mag = np.abs(a)
    k = int(np.argmax(mag < 1))  # first point below unity: interpolate log|A| in log f
    x0, x1, y0, y1 = np.log(f[k - 1]), np.log(f[k]), np.log(mag[k - 1]), np.log(mag[k])
    fc = float(np.exp(x0 + (x1 - x0) * (-y0) / (y1 - y0)))
    phase = np.unwrap(np.angle(a))
    ph_c = float(np.interp(np.log(fc), np.log(f), phase))
    t, y = tr.vectors["time"], tr.vectors["v(oc)"]
    h = st["h"]
    lo, hi = -h + 0.2 * 2 * h, -h + 0.8 * 2 * h
    rise = 0.6 * 2 * h / (_crossing(t, y, hi, True, st["td"]) - _crossing(t, y, lo, True, st["td"]))
    t_fall = st["td"] + st["pw"]
    fall = 0.6 * 2 * h / (_crossing(t, y, lo, False, t_fall) - _crossing(t, y, hi, False, t_fall))
    return {
        "dc_gain": float(mag[0]),
        "f_unity": fc,
        "phase_margin": 180.0 + np.degrees(ph_c),
        "slew_rise": float(rise),
        "slew_fall": float(fall),
        "vos": m["v(ob)"],
        "ib_plus": -m["i(vb1)"],
        "ib_minus": m["i(vb2)"],
        "swing_pos": m["v(od1)"],
        "swing_neg": m["v(od2)"],
        "swing_loaded": m["v(od3)"],
        "swing_second_supply": m["v(od4)"],
        "i_limit_pos": m["v(oe1)"],
        "i_limit_neg": m["v(oe2)"],
        "peak": float(np.max(np.abs(y))),
    }


def _close(measured, figure, what):
    assert measured == pytest.approx(figure, rel=TOL), f"{what}: measured {measured!r}, figure {figure!r}"


@pytest.mark.slow
@pytest.mark.ngspice
@MEASURED
@pytest.mark.parametrize("name", PARTS)
def test_macromodel_small_signal(name):
    p, m = CATALOGUE[name], _measure(name)
    _close(m["dc_gain"], p.A0, "open-loop DC gain (datasheet AOL)")
    # the unity-gain frequency the two poles imply, solved in closed form
    fp1, fp2 = p.GBW / p.A0, p.f_p2
    x = -(1 / fp1**2 + 1 / fp2**2) + math.sqrt((1 / fp1**2 + 1 / fp2**2) ** 2 + 4 * (p.A0**2 - 1) / (fp1 * fp2) ** 2)
    _close(m["f_unity"], math.sqrt(x / 2 * (fp1 * fp2) ** 2), "unity-gain frequency")
    _close(m["f_unity"], p.unity_gain_frequency(), "unity-gain frequency (package closed form)")
    _close(m["phase_margin"], p.phase_margin, "unity-gain phase margin (datasheet, or the stated assumption)")


@pytest.mark.slow
@pytest.mark.ngspice
@MEASURED
@pytest.mark.parametrize("name", PARTS)
def test_macromodel_slew_rate(name):
    p, m = CATALOGUE[name], _measure(name)
    _close(m["slew_rise"], p.slew, "rising slew rate (datasheet SR)")
    _close(m["slew_fall"], p.slew, "falling slew rate (datasheet SR)")
    assert m["peak"] < 1.05 * (5.0 if p.supply < 30 else 25.0)  # a unity follower settles, no runaway


@pytest.mark.slow
@pytest.mark.ngspice
@MEASURED
@pytest.mark.parametrize("name", PARTS)
def test_macromodel_rails_and_current_limit(name):
    p, m = CATALOGUE[name], _measure(name)
    _close(m["swing_pos"], p.swing, "positive swing, unloaded (datasheet swing)")
    _close(-m["swing_neg"], p.swing, "negative swing, unloaded")
    _close(m["swing_loaded"], p.swing, f"swing into the datasheet load {p.swing_load} ohm")
    assert abs(m["swing_pos"] - p.swing) < 2e-3 * p.swing  # the soft clamp sits at the rail
    _close(m["swing_second_supply"], p.swing_at(_second_supply(p)), "swing at the second supply (same headroom)")
    _close(m["i_limit_pos"], p.i_limit, "sourcing current limit (datasheet short-circuit current)")
    _close(-m["i_limit_neg"], p.i_limit, "sinking current limit")


@pytest.mark.slow
@pytest.mark.ngspice
@MEASURED
@pytest.mark.parametrize("name", PARTS)
def test_macromodel_offset_and_bias(name):
    p, m = CATALOGUE[name], _measure(name)
    _close(m["vos"], p.vos, "input offset voltage (follower output)")
    _close(0.5 * (m["ib_plus"] + m["ib_minus"]), p.ib, "input bias current")
    _close(m["ib_plus"] - m["ib_minus"], p.ios, "input offset current")


def test_macromodel_text_has_no_model_cards_and_passes_the_screen():
    for name in PARTS:
        text = "\n".join(macromodel_subckt("OA", name)) + "\n"
        assert ".model" not in text.lower() and ".func" not in text.lower()
        assert check_netlist_text(text) == {"oa": ["inp", "inn", "out", "ref"]}
    without = "\n".join(macromodel_subckt("OA", "TL072", dc_errors=False))
    assert "Vos" not in without and "Ibp" not in without
    with pytest.raises(ValueError, match="recommended range"):
        macromodel_subckt("OA", "TL072", supply=25.0)


# --- plumbing into the netlist writer ------------------------------------------------------------------------
def _nic():
    return NIC(R(1e3, "Rn"), 10e3, 10e3, name="U1")


def test_netlist_catalogue_header_and_options():
    text = netlist_text(_nic(), "N1", form="tree", opamp="catalogue", part="OPA2134", supply=12.0)
    assert "* op-amp part: OPA2134 at +/-12 V" in text and "SBOS058B" in text
    assert "XU1 a U1_m U1_o b SHUNT_N1_OA1" in text and "rails ref +/- 10.8 V" in text
    with pytest.raises(ValueError, match="needs part="):
        netlist_text(_nic(), "N1", opamp="catalogue")
    with pytest.raises(ValueError, match="need opamp='catalogue'"):
        netlist_text(_nic(), "N1", opamp="ideal", part="TL072")
    with pytest.raises(ValueError, match="A0 and GBW come from the part"):
        netlist_text(_nic(), "N1", opamp="catalogue", part="TL072", A0=1e5)
    with pytest.raises(ValueError, match="recommended range"):
        netlist_text(_nic(), "N1", opamp="catalogue", part="TL072", supply=30.0)


@pytest.mark.ngspice
def test_nic_on_catalogue_part_matches_its_two_pole_model(tmp_path):
    """A NIC (Zn = 1 kohm, R1 = R2 = 10 kohm) on the TL072 macro-model: ngspice AC impedance against the
    nodal equations of the same circuit with the two-pole gain behind r_out (DC errors off: the testbench's
    1e12 ohm leak would turn 65 pA into 65 V)."""
    p = CATALOGUE["TL072"]
    path = tmp_path / "nic.cir"
    path.write_text(netlist_text(_nic(), "N1", form="tree", opamp="catalogue", part=p, dc_errors=False))
    f = np.array([10.0, 1e3, 1e5])
    z = ac_impedance(path, "SHUNT_N1", f, runner="batch")
    a = p.gain(f)
    zn, r1, r2, ro = 1e3, 10e3, 10e3, p.r_out
    # unknowns Vo (op-amp output pin) and I (into port p at Vp = 1): KCL at the output node with the source
    # A (Vp - Vm) behind r_out; Vm = Vo r1/(r1 + r2)
    k = r1 / (r1 + r2)
    vo = (a / ro + 1 / zn) / ((1 + a * k) / ro + 1 / r2 * (1 - k) + 1 / zn)
    z_expected = 1 / ((1 - vo) / zn)
    np.testing.assert_allclose(z, z_expected, rtol=1e-6)
    assert z[0].real == pytest.approx(-1e3, rel=0.02)  # the NIC converts: about -Zn R1/R2


@pytest.mark.ngspice
def test_bias_current_without_a_dc_path_saturates_the_nic(tmp_path):
    """A negative capacitance (Zn = C) leaves the NIC's + input without a DC path but the 1e12 ohm leak: the
    TL072's I_B+ = 67.5 pA puts -67.5 V there and the op-amp sits at its rail; without DC errors it does not."""
    from shuntcircuit.circuits import C

    nic = NIC(C(100e-9, "Cn"), 10e3, 10e3, name="U1")
    got = {}
    for dc in (True, False):
        path = tmp_path / f"c{dc}.cir"
        path.write_text(netlist_text(nic, "N1", form="tree", opamp="catalogue", part="TL072", dc_errors=dc))
        deck = f'op\n.include "{path}"\nX1 a 0 SHUNT_N1\nRleak a 0 1e12\n.end\n'
        got[dc] = run_batch(deck, ["op"], ["v(a)", "v(x1.u1_o)"])[0].vectors
    assert got[True]["v(a)"][0] == pytest.approx(-67.5, rel=1e-3)
    assert got[True]["v(x1.u1_o)"][0] < -0.99 * CATALOGUE["TL072"].swing  # at the negative rail
    assert abs(got[False]["v(a)"][0]) < 1e-9


# --- vendor macro-model libraries ----------------------------------------------------------------------------
VENDOR = """* synthetic vendor op-amp: single pole, diode clamps to the rails
* pins: in+ in- V+ V- out
.subckt SYNOA inp inm vcc vee out
.model DCLAMP D(IS=1e-14 N=1)
.param AOL=1e5
Emid mid vee vcc vee 0.5
Rin inp inm 10meg
G1 mid x inp inm 1
R1 x mid {AOL}
+ ; the dominant pole: 1 MHz gain-bandwidth
C1 x mid 159.15494309189535n
D1 x vcc DCLAMP
D2 vee x DCLAMP
E1 out mid x mid 1
.ends SYNOA
"""


def test_vendor_library_is_accepted_with_its_pins():
    lib = read_opamp_library(VENDOR, "synoa")
    assert lib.subckt == "SYNOA" and lib.pins == ("inp", "inm", "vcc", "vee", "out") and lib.source == "<text>"
    lines = vendor_wrapper_subckt("W", lib, 15.0)
    assert "XU inp inn vp vn out SYNOA" in lines and "Vpos vp ref 15" in lines and "Vneg ref vn 15" in lines
    with pytest.raises(ValueError, match="permutation"):
        vendor_wrapper_subckt("W", lib, 15.0, pins=("inp", "inn", "out", "vp"))
    with pytest.raises(ValueError, match="no subcircuit 'OPA1'.*SYNOA"):
        read_opamp_library(VENDOR, "OPA1")


@pytest.mark.parametrize(
    "extra, offset, words",
    [
        (".control\nshell touch /tmp/x\n.endc\n", 0, "the card '.control'"),
        (".include other.lib\n", 0, "the card '.include'"),
        (".lib other.lib typ\n", 0, "the card '.lib'"),
        ("R9 a b 1k\n", 0, "element line outside a .subckt"),
        (".subckt BAD a b\nR1 a b 1k\nB1 a b V = system(1)\n.ends BAD\n", 2, "a shell command"),
        (".subckt BAD a b\nX1 a b NOWHERE\n.ends BAD\n", 1, "'NOWHERE' is not defined in the library"),
        (".exec\n", 0, "the card '.exec'"),
        (".func f(x) = x\n", 0, "the card '.func'"),
        (".end\n", 0, "the card '.end'"),
        ("U1 a b c\n", 0, "neither an element line"),
    ],
)
def test_vendor_library_refusals_name_the_line(extra, offset, words):
    line = VENDOR.count("\n") + 1 + offset
    with pytest.raises(NetlistError) as exc:
        read_opamp_library(VENDOR + extra, "SYNOA")
    msg = str(exc.value)
    assert f"line {line}:" in msg and words in msg and "refused" in msg, msg


def test_vendor_library_from_a_file(tmp_path):
    path = tmp_path / "syn.lib"
    path.write_text(VENDOR)
    assert read_opamp_library(path, "SYNOA").source == str(path)
    with pytest.raises(FileNotFoundError):
        read_opamp_library(tmp_path / "missing.lib", "SYNOA")


@pytest.mark.ngspice
def test_nic_on_vendor_model_simulates():
    """A NIC on the synthetic vendor model: AC impedance from ngspice against the single-pole NIC formula."""
    from shuntcircuit.circuits.nic import nic_impedance

    lib = read_opamp_library(VENDOR, "SYNOA")
    net = netlist_text(_nic(), "NV", form="tree", opamp="vendor", part=lib, supply=15.0)
    assert "include its library before this file" in net
    f = np.array([10.0, 1e3, 1e4])
    deck = (
        f"vendor NIC\n{lib.text}\n{net}\nX1 a 0 SHUNT_NV\nRleak a 0 1e12\nI1 0 a DC 0 AC 1\n.options pivrel=1\n.end\n"
    )
    plots = run_batch(deck, [f"ac lin 1 {x} {x}" for x in f.tolist()], ["v(a)"])
    z_tb = np.array([pl.vectors["v(a)"][0] for pl in plots])
    z = 1 / (1 / z_tb - 1 / 1e12)
    expected = nic_impedance(1e3, 10e3, 10e3, A0=1e5, GBW=1e6, f=f)
    # the vendor model's 10 Mohm input resistance is the only difference from the formula
    np.testing.assert_allclose(z, expected, rtol=1e-3)
