"""The circuit as a bench sees it: DC paths and leakage, trims, inductor limits, and the benchmark's netlist for
building in a 10 s ngspice transient with the catalogue macro-model (bias, offset, initial charge, leak)."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from shuntcircuit.circuits import realise
from shuntcircuit.circuits.oneport import C, L, R
from shuntcircuit.circuits.topologies import eq38, with_leak
from shuntcircuit.circuits.values import E_SERIES
from shuntcircuit.design import built_checks, parts, trims
from shuntcircuit.design import hardware as hw
from shuntcircuit.stability import assess as sa

CP = 124.63196950198608e-9  # the benchmark patch's blocked capacitance on the plate, F

# the design recommended before the DC path was required (the header of the netlist it wrote): no DC path, a
# conserved loop charge, net DC capacitance Cp + Cn + Co = -18.3 nF on the blocked patch
CHARGE_CONSERVING = {
    "Cn": -113.46649911208914e-9,
    "Ro": 3.2690758999731347e3,
    "Lo1": 3.304513027646516,
    "Co": -29.46232738418947e-9,
    "Lo2": 134.64279904265058e-3,
}


@pytest.mark.parametrize("r_leak", [1e7, 1e9])
def test_the_charge_conserving_design_is_flagged_unstable_with_a_leak(r_leak):
    sh = eq38(**CHARGE_CONSERVING)
    c_dc = CP + CHARGE_CONSERVING["Cn"] + CHARGE_CONSERVING["Co"]
    assert c_dc == pytest.approx(-18.3e-9, rel=2e-3)
    v = sa.assess(sh, CP)
    assert v.status == "marginal" and not v.stable  # the pole at s = 0 alone: never "stable"
    v = sa.assess(sh, CP, leak=(math.inf, r_leak))
    assert v.status == "unstable"
    # closed form: the loop near s = 0 is G + s C_dc, its root +G / |C_dc|
    real = [u for u in v.unstable if u.frequency == 0.0]
    assert len(real) == 1
    assert real[0].growth_rate == pytest.approx(1 / (r_leak * abs(c_dc)), rel=1e-3)


def test_a_negative_dc_path_makes_it_stable_over_the_whole_leak_range():
    rdc = 1e7 / 3
    sh = eq38(**CHARGE_CONSERVING, Rn=-rdc)
    c_dc = CP + CHARGE_CONSERVING["Cn"] + CHARGE_CONSERVING["Co"]
    for r_leak in (math.inf, 1e8, 1e7):
        v = sa.assess(sh, CP, leak=(r_leak,))
        assert v.stable, v.summary
        slow = sorted(v.poles, key=abs)[0]
        g_dc = (0.0 if math.isinf(r_leak) else 1 / r_leak) - 1 / rdc
        assert slow.real == pytest.approx(-g_dc / c_dc, rel=2e-3)
        assert slow.real < 0
    # a leak below R_dc turns the net DC conductance positive: the low-frequency root crosses to +G / |C_dc|
    v = sa.assess(sh, CP, leak=(rdc / 2,))
    assert v.status == "unstable"
    assert min(u.growth_rate for u in v.unstable) == pytest.approx((2 / rdc - 1 / rdc) / abs(c_dc), rel=2e-3)


def test_trims_compensate_the_reference_capacitor_and_r1():
    sh = eq38(**CHARGE_CONSERVING, Rn=-1e7 / 3)
    rz = realise(sh, R1=10e3, R2=5e3)
    targets = hw.trim_targets(rz, [trims.trim_for(rz, "R2_U1"), trims.trim_for(rz, "R2_U2")])
    # the NIC converts C_ref into -C_ref R2 / R1: the targets are the design's |Co| and |Cn|
    assert targets["U1"] == pytest.approx(abs(CHARGE_CONSERVING["Co"]), rel=1e-12)
    assert targets["U2"] == pytest.approx(abs(CHARGE_CONSERVING["Cn"]), rel=1e-12)
    # parts off by their tolerance: after the trim C_ref R2 / R1 is on target again
    off = parts.rebuild(
        rz, {"Co": 1.04 * 2 * 29.46232738418947e-9, "Cn": 0.96 * 2 * 113.46649911208914e-9, "R1_U2": 10.1e3}
    )
    fixed = hw.compensate(off, targets)
    for nic in fixed.nics():
        cref = [e for e in nic.Zn.elements() if e.kind == "C"][0]
        assert cref.value * nic.R2 / nic.R1 == pytest.approx(targets[nic.name], rel=1e-12)
    f = np.geomspace(100.0, 5e3, 50)
    rn = [e for e in fixed.elements() if e.name == "Rn"][0]
    # the impedance is the design's but for Rn (a resistor in Zn, converted with the trimmed gain)
    ideal = eq38(**CHARGE_CONSERVING, Rn=-rn.value * fixed.nics()[1].R1 / fixed.nics()[1].R2)
    np.testing.assert_allclose(realise(ideal).impedance(f), fixed.impedance(f), rtol=1e-9)
    # the trim's range covers the capacitor's tolerance and rounding and R1's tolerance
    opts = parts.BomOptions()
    for t in hw.nic_trims(rz, opts):
        assert t.trim_min <= t.target * (1 - 0.05 - 0.01) and t.trim_max >= t.target * (1 + 0.05 + 0.01)
        assert t.fixed * (1 + t.fixed_tolerance) <= t.trim_min
        # with the trimmer at its end resistance (Bourns 3296: 1 % of its value or 2 ohm) still at the bottom
        assert t.fixed * (1 + t.fixed_tolerance) + max(0.01 * t.trimmer_value, 2.0) <= t.trim_min
        assert t.fixed * (1 - t.fixed_tolerance) + t.trimmer_value * (1 - t.trimmer_tolerance) >= t.trim_max
        assert "LCR meter" in t.procedure and t.designator in t.procedure


def test_inductor_limits_by_bisection():
    # synthetic criteria with known limits: stable iff the inductor's series resistance is below 100 ohm and its
    # winding capacitance below 1 nF (self-resonance 1 / (2 pi sqrt(0.1 H x 1 nF)) = 15.9 kHz)
    tree = R(1e3, "R") + L(0.1, "La")

    def ok(t):
        e = {x.name: x.value for x in t.elements()}
        return e.get("La_esr", 0.0) < 100.0 and e.get("La_cw", 0.0) < 1e-9

    (spec,) = hw.inductor_specs(tree, ok, lambda t: 0.5, steps=30)
    assert spec.designator == "La" and spec.inductance == 0.1
    assert spec.esr_max == pytest.approx(100.0, rel=1e-3)
    assert spec.srf_min == pytest.approx(1 / (2 * math.pi * math.sqrt(0.1 * 1e-9)), rel=1e-3)
    assert "15.92 kHz" in spec.text()


# ------------------------------------------------------------------------------ the benchmark as built
def test_benchmark_recommended_design_as_built(benchmark_design):
    cfg = benchmark_design.config
    lo = min(cfg.hardware.leak_values)
    for d in benchmark_design.patches:
        b = d.built
        assert b is not None and b.part == "TL072"
        assert b.check.stable, b.check.to_dict()
        assert set(b.check.leaks) == {math.inf, lo}
        assert b.fraction > 0.5 and not b.clips  # Eq. (38) as built: 59 % (docs/results.md section 2a)
        # every fixed part is a standard value of its series
        for ln in b.bom:
            if ln.kind in ("resistor", "capacitor"):
                decade = 10 ** math.floor(math.log10(ln.rounded) + 1e-12)
                mant = round(ln.rounded / decade, 2)
                assert mant in E_SERIES[ln.series] or mant == 10.0, (ln.designator, ln.rounded)
        assert {t.designator for t in b.trims} == {"R2_U1", "R2_U2"}  # two NICs
        assert b.monte_carlo is not None and b.monte_carlo.yield_fraction >= 0.9
        assert all(i.esr_max > 10.0 for i in b.inductors)
        assert d.build_files["build"].exists() and d.build_files["bom"].exists()
        assert d.spice_build_vs_model is not None and d.spice_build_vs_model < 1e-2
    assert benchmark_design.built_modal.stable
    lo_d, hi_d = benchmark_design.built_modal.drift_range
    d = cfg.stability.drift + cfg.stability.drift_margin
    assert lo_d < -d and hi_d > d
    # under the other electromechanical model variants only when asked (docs/hardware.md: it passes, +9 s)
    assert benchmark_design.built_modal_variants == {} and not cfg.hardware.built_modal_variants


def _transient(netlist, subckt, leak, tstop=10.0):
    """Time, the patch voltage and each NIC op-amp's output (name -> V) of the netlist for building on its blocked
    patch, 1 V on the patch at t = 0."""
    from shuntcircuit.spice.runner import run_deck

    text = netlist.read_text()
    amps = sorted(set(re.findall(r"\b(U\d+)_o\b", text)))
    deck = "\n".join(
        [
            "* the netlist for building on its blocked patch, 1 V on the patch at t = 0",
            text,
            f"Cp a 0 {CP!r}",
            "" if leak is None else f"Rleak a 0 {leak!r}",
            f"X1 a 0 {subckt}",
            ".options pivrel=1 reltol=1e-4",
            ".ic V(a)=1",
            ".control",
            f"tran 1e-4 {tstop} 0 1e-3",
            "wrdata tran.txt V(a) " + " ".join(f"V(X1.{u}_o)" for u in amps),
            ".endc",
            ".end",
            "",
        ]
    )
    _, files = run_deck(deck, timeout=300)
    d = np.loadtxt(files["tran.txt"].splitlines())
    return d[:, 0], d[:, 1], {u: d[:, 3 + 2 * k] for k, u in enumerate(amps)}


@pytest.mark.parametrize("leak", [None, 1e7, 1e6])
def test_netlist_for_building_survives_10_s_with_bias_offset_charge_and_leak(benchmark_design, leak):
    from shuntcircuit.circuits.opamps import opamp_by_name

    d = benchmark_design.patches[0]
    swing = opamp_by_name(d.built.part).swing_at(d.built.supply)
    path = d.build_files["build"]
    assert "TL072 macro-model" in path.read_text() and "ib = 65p A" in path.read_text()
    # the patch charged to 1 V with the shunt at its DC equilibrium (charge built up slowly, e.g. pyroelectric)
    t, va, outs = _transient(path, f"SHUNT_{d.name}_build", leak)
    peak = max(np.abs(u).max() for u in outs.values())
    if leak is not None and not d.built.leak_limit.holds(leak):
        # below the smallest leak the DC root holds (the summary's instruments line: a 1 Mohm input), the slow
        # root grows and an op-amp runs to its rail, as the closed form says (ngspice may stop there)
        assert leak < d.built.leak_limit.smallest and peak > swing - 1.0
        return
    assert outs and t[-1] == pytest.approx(10.0, rel=1e-3)
    assert leak is None or leak >= d.built.leak_limit.bench_minimum
    assert peak < swing - 1.0  # never near a rail
    late = t > 2.0
    # settles to the DC offsets (mV: vos x NIC gain, bias currents through the DC path), no ramp, no latch
    assert np.abs(va[late]).max() < 0.05 and all(np.abs(u[late]).max() < 0.1 for u in outs.values())
    assert all(np.ptp(u[t > 5.0]) < 1e-3 for u in outs.values())
    # the hot plug (a charged patch onto the discharged shunt): tests/spice/test_hot_plug.py


def test_with_leak_names_its_resistor():
    sh = C(-1e-7, "Cn") | R(1e4, "R")
    assert with_leak(sh, math.inf) is sh
    assert [e.name for e in with_leak(sh, 1e7).elements()][-1] == "Rleak"
    with pytest.raises(ValueError, match="r_leak"):
        with_leak(sh, 0.0)


def test_writer_refuses_a_floating_gic():
    from shuntcircuit.circuits.gic import GIC
    from shuntcircuit.spice.writer import netlist_text

    assert "GIC G1" in netlist_text(R(1e3, "R") + GIC(3.0, 10e3, "G1"), "grounded")
    with pytest.raises(ValueError, match="GIC 'G1' is not grounded"):
        netlist_text(GIC(3.0, 10e3, "G1") + R(1e3, "R"), "floating")


def test_reader_linearises_the_macro_model_and_the_stability_cli_decides(tmp_path):
    # the netlist for building (TL072 macro-model) on the blocked patch: the whitelist reads its soft rail clamp
    # as a zero small-signal conductance inside the rails, the MNA poles decide with the ngspice transient
    from shuntcircuit.spice.writer import netlist_text
    from shuntcircuit.stability.assess import assess_netlist

    sh = eq38(**CHARGE_CONSERVING, Rn=-1e7 / 3)
    rz = realise(sh, R1=10e3, R2=5e3, A0=2e5, GBW=5.25e6)
    txt = netlist_text(rz, "B1", form="tree", opamp="catalogue", part="TL072", supply=15.0)
    v = assess_netlist(txt, CP, spice=True)
    assert v.stable, v.summary
    assert "decided by: the Python MNA poles and the ngspice transient" in v.summary
    # the same circuit without its DC path keeps a pole at s = 0: marginal, never stable
    rz0 = realise(eq38(**CHARGE_CONSERVING), R1=10e3, R2=5e3, A0=2e5, GBW=5.25e6)
    v0 = assess_netlist(netlist_text(rz0, "B0", form="tree", opamp="catalogue", part="TL072"), CP, spice=False)
    assert not v0.stable and v0.status in ("marginal", "unstable")


def test_a_vendor_model_goes_into_the_netlist_for_building(benchmark_design, tmp_path):
    # [opamp] model_file + subckt: the library is screened, copied beside the netlist, the netlist wraps it with
    # the supplies; ngspice with the library included gives the built tree's impedance (a 1 MHz single-pole
    # synthetic vendor op-amp against the TL072 figures: within 2 % in the band)
    import dataclasses

    from test_opamps import VENDOR

    from shuntcircuit.design.files import _write_build_files
    from shuntcircuit.spice.runner import run_batch

    lib = tmp_path / "vendor.lib"
    lib.write_text(VENDOR)
    cfg = benchmark_design.config
    cfg2 = dataclasses.replace(cfg, opamp=dataclasses.replace(cfg.opamp, model_file=str(lib), subckt="SYNOA"))
    d = benchmark_design.patches[0]
    out = tmp_path / "nl"
    out.mkdir()
    files = _write_build_files(out, d.built, cfg2, d.Cp, benchmark_design.built_modal)
    assert files["opamp_library"].read_text() == VENDOR
    txt = files["build"].read_text()
    assert "the vendor model SYNOA (opamp_SYNOA.lib" in txt and "SYNOA" in txt.split(".subckt", 1)[1]
    deck = "\n".join(
        [
            "* vendor build netlist",
            f'.include "{files["opamp_library"]}"',
            f'.include "{files["build"]}"',
            "Vin a 0 dc 0 ac 1",
            f"X1 a 0 SHUNT_{d.name}_build",
            ".options pivrel=1",
            ".end",
            "",
        ]
    )
    res = run_batch(deck, ["ac dec 20 200 3000"], ["frequency", "i(vin)"])
    fz = np.real(res[0].vectors["frequency"])
    z = -1.0 / res[0].vectors["i(vin)"]
    zm = d.built.built.impedance(fz)
    assert np.max(np.abs(z - zm) / np.abs(zm)) < 0.02


def test_config_vendor_model_keys_go_together_and_resolve_relative_to_the_config(tmp_path):
    import tomllib

    from shuntcircuit.config import ConfigError, benchmark_path, config_from_dict, load_config

    d = tomllib.loads(benchmark_path().read_text())
    d["opamp"]["model_file"] = "vendor.lib"
    with pytest.raises(ConfigError, match="opamp.model_file and opamp.subckt go together"):
        config_from_dict(d)
    d["opamp"]["subckt"] = "SYNOA"
    text = (
        benchmark_path()
        .read_text()
        .replace('part = "TL072"', 'part = "TL072"\nmodel_file = "vendor.lib"\nsubckt = "SYNOA"')
    )
    cfg_path = tmp_path / "cfg.toml"
    cfg_path.write_text(text)
    cfg = load_config(cfg_path)
    assert cfg.opamp.model_file == str(tmp_path / "vendor.lib") and cfg.opamp.subckt == "SYNOA"
    with pytest.raises(ConfigError, match="opamp.part must be one of"):
        config_from_dict({**d, "opamp": {**d["opamp"], "part": "LM741"}})
    with pytest.raises(ConfigError, match="hardware.leak_resistance"):
        config_from_dict({**d, "hardware": {"leak_resistance": [1e7, 1e6]}})


def test_model_variants_and_band_averages_are_reported(benchmark_design):
    # the model spread (moment arm, membrane term) is designed for: the benchmark's recommended shunt holds the
    # required drift under every variant, one patch on the infinite plate and all six on the modal plate, each
    # range relative to that variant's own blocked capacitance
    from shuntcircuit.design.report import summary_dict, summary_text
    from shuntcircuit.stability.as_built import modal_cutoff

    cfg = benchmark_design.config
    need = cfg.stability.required_drift + cfg.stability.drift_margin
    v = benchmark_design.variants
    assert list(v) == [name for name, _ in hw.MODEL_VARIANTS]
    default = hw.MODEL_VARIANTS[0][0]
    (vals, chk) = v[default]
    assert vals["Cp"] == pytest.approx(benchmark_design.patches[0].Cp, rel=1e-12)
    assert chk is benchmark_design.patches[0].recommended.as_built  # the design's own model: not redone
    for name, (_, chk) in v.items():
        assert chk.stable, name
        lo, hi = chk.drift_range
        assert lo < -need and hi > need, (name, chk.drift_range)
    # without the membrane term the blocked capacitance is the planar-clamped one (closed form in test_piezo)
    p = cfg.piezo_patches()[0]
    assert v["surface arm, no membrane"][0]["Cp"] == pytest.approx(p.capacitance_blocked, rel=1e-12)
    # recomputed here from scratch (no reuse) for the strain-clamped mid-plane variant: the reported range
    name = "mid-plane arm, no membrane"
    again = built_checks.variant_checks(
        cfg.plate,
        p,
        benchmark_design.patches[0].recommended.oneport,
        benchmark_design.fit_band,
        values=[(name, v[name][0])],
        A0=cfg.opamp.A0,
        GBW=cfg.opamp.GBW,
        spread=cfg.stability.gbw_spread,
        leaks=cfg.hardware.leak_values,
        drift=cfg.stability.required_drift,
        margin=cfg.stability.drift_margin,
        n_patches=len(cfg.patches),
        drift_model=cfg.stability.drift_model,
    )[name][1]
    assert again.drift_range == pytest.approx(v[name][1].drift_range, rel=1e-9)
    # all six patches on the modal plate under every other variant, as the job checked them
    mv = benchmark_design.modal_variants
    assert set(mv) == {n for n, _ in hw.MODEL_VARIANTS[1:]}
    for n, c in mv.items():
        assert c.stable and c.drift_range[0] < -need and c.drift_range[1] > need, (n, c.drift_range)
    text = summary_text(benchmark_design)
    # nothing the job decided on is unstable; the whole-patch line (reported beside the verdicts) may say so
    bad = [ln for ln in text.splitlines() if "NOT stable" in ln and "whole-patch drift (C_b and gamma^2" not in ln]
    assert not bad, bad
    lo, hi = mv[name].drift_range
    assert f"model variant {name}" in text and f"all patches {lo:+.2%} .. {hi:+.2%}" in text
    assert modal_cutoff(cfg.opamp.GBW * cfg.stability.gbw_spread) == pytest.approx(1e5)
    # the circuit as built (TL072 figures, rounded and trimmed values) under every other variant, one patch
    for d in benchmark_design.patches:
        b = d.built
        assert set(b.variants) == {n for n, _ in hw.MODEL_VARIANTS[1:]} and b.stable
        for n, c in b.variants.items():
            assert c.drift_range[0] < -need and c.drift_range[1] > need, (d.name, n, c.drift_range)
        # the tolerance Monte Carlo's draws cycle over all four models
        assert b.monte_carlo_models == tuple(n for n, _ in hw.MODEL_VARIANTS)
        # the trim procedure says what measuring the bonded patch would remove (the benchmark has model values)
        assert all(t.procedure.endswith(hw.uncertainty_step(())) for t in b.trims) and b.trims
    # the decay-rate margin (modal plate, as built) holds under every other variant too
    dv = benchmark_design.decay_variants
    assert set(dv) == {n for n, _ in hw.MODEL_VARIANTS[1:]} and all(dm.stable for dm in dv.values())
    assert all(dm.sigma == benchmark_design.decay_recommended.sigma for dm in dv.values())
    ba = benchmark_design.band_averages["P1"]
    assert ba.headline == "linear" and ba.fraction("log") < ba.headline_fraction
    assert abs(ba.headline_fraction - benchmark_design.patches[0].recommended.fraction) < 3e-3
    d = summary_dict(benchmark_design)
    assert "band_averages" in d and d["model_variants"][name]["modal_check"]["stable"]


@pytest.mark.slow
def test_the_all_patches_check_names_the_patch_that_fails():
    # five patches with the DC-path design, P3 with the charge-conserving one: the all-patches check fails at the
    # leak end, and the rejection names P3 alone (the others pass alone)
    from shuntcircuit.config import benchmark_config
    from shuntcircuit.design.targets import compute_targets
    from shuntcircuit.design.verify import _ModalChecks
    from shuntcircuit.stability.as_built import AsBuiltCheck
    from shuntcircuit.stability.nyquist_matrix import nyquist_check_multi, plate_source_matrix

    cfg = benchmark_config()
    t = compute_targets(cfg)
    m = _ModalChecks.__new__(_ModalChecks)
    # a cheaper modal plate (modes to 3 kHz + residual): the leak instability is a low-frequency one
    m.source = plate_source_matrix(cfg.plate, list(t.patches), f_cut=3000.0, **t.patch_values())
    good = eq38(  # the benchmark's recommended design (netlists/benchmark/P1.cir)
        Cn=-108.15927208295298e-9,
        Rn=-3.3333333333333335e6,
        Ro=2.316456112062178e3,
        Lo1=1.8417126866435978,
        Co=-40.443417824624423e-9,
        Lo2=102.08425634476971e-3,
    )
    shunts = [good] * 6
    shunts[2] = eq38(**CHARGE_CONSERVING)
    # ideal op-amps: the modal model's cut-off does not matter for them (docs/hardware.md)
    res = nyquist_check_multi(m.source, [with_leak(realise(sh), 1e7) for sh in shunts], 1e9)
    chk = AsBuiltCheck(models=((None, None),), results=(res,), drift=0.05, margin=0.002, leaks=(1e7,))
    assert not chk.stable
    text = m.culprits(shunts, chk, t.names)
    assert "failing alone" in text and text.endswith(": P3"), text


@pytest.mark.ngspice
def test_netlist_for_building_swing_agrees_with_the_prediction_and_clips_where_predicted(benchmark_design):
    # the netlist for building (TL072 macro-model: two poles, slew, soft rails, current limit, bias, offset) on its
    # patch, driven by a Norton current whose patch voltage has the predicted spectrum at the stated level (seeded
    # multitone): the rms op-amp outputs agree with the Python prediction (single-pole MNA of the built tree) within
    # 10 %; at 1/1.2 of the predicted clipping level (Rice median peak of the record) no output reaches the rail,
    # at 1.2 times it one does
    from test_headroom import FS, T_RAMP, T_SETTLE, T_WIN, _multitone, _predicted_clip

    from shuntcircuit.circuits.opamps import opamp_by_name
    from shuntcircuit.spice.runner import run_batch

    d = benchmark_design.patches[0]
    b = d.built
    head = b.headroom
    swing = opamp_by_name(b.part).swing_at(b.supply)
    f, S_V = head.f, head.patch_voltage_psd
    clip_ratio, (who, what) = _predicted_clip(f, head.opamps, (swing, opamp_by_name(b.part).i_limit))
    # the Cn NIC swings most: the last NIC of the realisation (Fig. 13: U2 beside Eq. (38)'s U1; the parallel NC's
    # only one, U1)
    assert what == "voltage" and who == max(o.designator for o in head.opamps)
    fk, Vk = _multitone(f, S_V, benchmark_design.fit_band, 20261217)
    Ik = Vk * (2j * np.pi * fk * d.Cp + b.built.admittance(fk))
    t = np.arange(0.0, T_RAMP + T_SETTLE + T_WIN + 0.5 / FS, 1.0 / FS)
    ramp = np.where(t < T_RAMP, 0.5 * (1 - np.cos(np.pi * t / T_RAMP)), 1.0)
    i_t = ramp * np.real(np.exp(2j * np.pi * np.outer(t, fk)) @ Ik)
    lines = ["swing of the netlist for building", d.build_files["build"].read_text()]
    pairs = [f"{float(a)!r} {float(c)!r}" for a, c in zip(t, i_t, strict=True)]
    lines += ["Isrc 0 s PWL("] + ["+ " + " ".join(pairs[i : i + 16]) for i in range(0, len(pairs), 16)]
    lines += ["+ )", "Rs s 0 1"]
    levels = (1.0, clip_ratio / 1.2, clip_ratio * 1.2)
    save = []
    amps = [o.designator.lower() for o in head.opamps]  # the NIC op-amps of the built circuit
    for j, lev in enumerate(levels):
        lines += [f"G{j} 0 a{j} s 0 {lev!r}", f"Cp{j} a{j} 0 {d.Cp!r}", f"X{j} a{j} 0 SHUNT_{d.name}_build"]
        save += [f"v(x{j}.{u}_o)" for u in amps]
    lines += [".options pivrel=1", ".save " + " ".join(save), ".end"]
    tstop = T_RAMP + T_SETTLE + T_WIN
    vec = run_batch("\n".join(lines) + "\n", [f"tran 10u {tstop!r} 0 5u uic"], ["time", *save], timeout=180)[0].vectors
    tt = vec["time"]
    win = tt >= T_RAMP + T_SETTLE

    def ac(x):  # rms about the mean: the DC offsets (mV) are not signal
        y = x[win] - np.mean(x[win])
        return math.sqrt(np.trapezoid(y**2, tt[win]) / (tt[win][-1] - tt[win][0]))

    pred = {o.designator: o.v_rms for o in head.opamps}
    for u in amps:
        assert ac(vec[f"v(x0.{u}_o)"]) == pytest.approx(pred[u.upper()], rel=0.10)
    peak = [max(np.max(np.abs(vec[f"v(x{j}.{u}_o)"][win])) for u in amps) for j in range(3)]
    assert peak[1] < 0.99 * swing < peak[2], (peak, swing)  # soft rails: within 1 % of the rail is clipping


def _whole_patch_fraction(cfg, targets, em, delta, shunt):
    """The second route of the compensation tests: one patch's fraction of the Eq. (6) reduction with the host
    rebuilt from the electromechanics ``em`` drifted as a whole (C_b and gamma^2 by 1 + delta: constant k31), the
    shunt realised on the config's single-pole op-amp."""
    import math

    from shuntcircuit.circuits import realise
    from shuntcircuit.design.host import _ratio_db, efficiency, host_model

    h = host_model(
        cfg.plate,
        targets.patches[0],
        targets.band,
        n_patches=6,
        Cp=em.capacitance_blocked * (1 + delta),
        gamma=em.gamma * math.sqrt(1 + delta),
        stiffness=em.stiffness,
    )
    return _ratio_db(h, efficiency(h, realise(shunt, A0=cfg.opamp.A0, GBW=cfg.opamp.GBW))) / h.eq6_db


def test_compensation_fractions_under_the_other_model_variants_are_recomputed(benchmark_compensation):
    """The job's fractions are the default model's; the same circuits with the patch following each other model
    variant (its own electromechanics drifting as a whole, its own Eq. 6), recomputed by the second route of the
    test below: the host rebuilt from the variant's C_b, gamma and K at each drift."""

    from shuntcircuit.design.report import summary_dict, summary_text
    from shuntcircuit.design.targets import compute_targets

    cfg = benchmark_compensation.config
    fixed, sched, _ = benchmark_compensation.compensation["P1"]
    t = compute_targets(cfg)
    names = [n for n, _ in t.variants]
    assert [n for n, _, _ in sched.variant_worst] == names == [n for n, _, _ in fixed.variant_worst]
    K, D, o = cfg.compensation.states, cfg.compensation.drift, cfg.compensation
    step = 4e-3 * (o.sensor_error + o.temperature_step)
    cells = [(-D + 2 * D * k / K - step, -D + 2 * D * (k + 1) / K + step) for k in range(K)]
    for (name, ems), (_, w_s, d_s), (_, w_f, d_f) in zip(
        t.variants, sched.variant_worst, fixed.variant_worst, strict=True
    ):

        def frac(delta, shunt, em=ems[0]):
            return _whole_patch_fraction(cfg, t, em, delta, shunt)

        assert abs(d_f) <= D and frac(d_f, benchmark_compensation.patches[0].recommended.oneport) == pytest.approx(
            w_f, rel=1e-6
        )
        holding = [k for k, (a, b) in enumerate(cells) if a - 1e-9 <= d_s <= b + 1e-9]
        assert holding and min(frac(d_s, sched.shunts[k]) for k in holding) == pytest.approx(w_s, abs=2e-3), name
    # the worst variant lies below the default model's on the benchmark (61.0 % against 67.0 %)
    assert min(w for _, w, _ in sched.variant_worst) < sched.worst
    assert "if the patch follows another model variant" in summary_text(benchmark_compensation)
    js = summary_dict(benchmark_compensation)["compensation"]["P1"]["compensated"]["worst_if_the_patch_follows"]
    assert set(js) == set(names) and all(0 < x["worst"] < 1 for x in js.values())


def test_benchmark_compensation_reaches_the_goal_and_the_fixed_worst_case_is_recomputed(benchmark_compensation):
    # the job's drift-as-a-whole stage: the scheduled compensation of the benchmark config beats the fixed shunt's
    # worst case over +/-5 % by far, stable with a safe schedule; the fixed shunt's worst case is
    # recomputed here by a second route (the host with C_b and gamma^2 scaled by 1 + delta: constant k31)

    from shuntcircuit.design.report import summary_dict, summary_text
    from shuntcircuit.design.targets import compute_targets

    cfg = benchmark_compensation.config
    comp = benchmark_compensation.compensation
    assert list(comp) == [d.name for d in benchmark_compensation.patches]
    fixed, sched, table = comp["P1"]
    K = cfg.compensation.states
    assert sched.option == "scheduled" and len(sched.shunts) == K == len(sched.gains)
    # the schedule lifts the worst case by more than 5 points of the Eq. (6) reduction (67.0 % against 56.5 %:
    # docs/results.md, section 2a)
    assert sched.stable and sched.schedule.safe and sched.worst > fixed.worst + 0.05
    # what is built is the scheduled design itself (its own TL072 circuit, trims and BOM), stable as built over
    # what each state holds, on one patch and with all six on the modal plate
    assert sched.built is not None and sched.built.stable and sched.built_modal.stable
    assert repr(sched.nominal_shunt) != repr(benchmark_compensation.patches[0].recommended.oneport)
    # every state with all six patches on the modal plate (the one-patch design alone oscillates there)
    assert any(
        e.startswith("all patches on the modal plate, every state over its cell: stable") for e in sched.evidence
    )
    assert fixed.stable and fixed.nominal == pytest.approx(
        benchmark_compensation.patches[0].recommended.fraction, abs=0.02
    )
    t = compute_targets(cfg)
    em = t.electromechanics[0]
    d = fixed.worst_drift
    assert abs(d) <= 0.05

    def frac(delta, shunt):
        return _whole_patch_fraction(cfg, t, em, delta, shunt)

    assert frac(d, benchmark_compensation.patches[0].recommended.oneport) == pytest.approx(fixed.worst, rel=1e-6)
    # the scheduled worst case by the same second route: equal cells of 2 D / K, each selection widened by the
    # drift over sensor error + update step (4e-3/K, linear); at the reported worst drift the states whose
    # widened selection holds it, each state realised at unit NIC gain with its scaled elements (the job scales
    # R2: the same ideal impedance, single-pole dynamics within 2e-3 of the fraction)

    D, o = 0.05, cfg.compensation
    step = 4e-3 * (o.sensor_error + o.temperature_step)
    cells = [(-D + 2 * D * k / K - step, -D + 2 * D * (k + 1) / K + step) for k in range(K)]
    dw = sched.worst_drift
    holding = [k for k, (a, b) in enumerate(cells) if a - 1e-9 <= dw <= b + 1e-9]
    assert holding
    assert min(frac(dw, sched.shunts[k]) for k in holding) == pytest.approx(sched.worst, abs=2e-3)
    for delta, k in ((-D, 0), (D, K - 1)):  # the range's ends, each with the state selected there
        assert frac(delta, sched.shunts[k]) >= sched.worst - 2e-3
    assert f"{sched.name}: worst {sched.worst:.1%} of Eq. (6)" in summary_text(benchmark_compensation)
    # the fail-safe the summary states is the one in the scheduled netlist (its threshold read back from the text)
    from shuntcircuit.spice.checks import failsafe_threshold

    v_th = failsafe_threshold(benchmark_compensation.patches[0].build_files["scheduled_build"].read_text())
    assert f"fail-safe in P1_scheduled_build.cir: an NIC output beyond +/-{v_th:.3g} V" in summary_text(
        benchmark_compensation
    )
    assert summary_dict(benchmark_compensation)["compensation"]["P1"]["compensated"]["worst"] == sched.worst
    # the code table the controller writes, in the files and the bill of materials: states contiguous in
    # temperature over 12.5-37.5 degC (C_b linear in T at 4e-3/K for PZT-5A: delta = 4e-3 (T - 25)), codes rising
    # from 0 to steps - 1, every NIC gain resistor at the state's gain times its built value
    import csv

    from shuntcircuit.design.bom import read_bom_csv

    steps = cfg.compensation.steps
    assert len(table) == K and table[0].code == 0 and table[-1].code == steps - 1
    assert table[0].temperature[0] == pytest.approx(12.5, abs=1e-6) and table[-1].temperature[1] == pytest.approx(37.5)
    for a, b in zip(table, table[1:], strict=False):
        assert b.temperature[0] == pytest.approx(a.temperature[1], abs=1e-9) and b.code > a.code
    d0 = benchmark_compensation.patches[0]
    built = {t.designator: t.target for t in sched.built.trims}  # each NIC's R2 as set on the built circuit
    assert set(built) == {"R2_U1", "R2_U2"}
    for r in table:
        assert r.drift[0] == pytest.approx(4e-3 * (r.temperature[0] - 25.0), rel=1e-6, abs=1e-9)
        for name, val in r.R2.items():
            assert val == pytest.approx(r.gain * built[name], rel=1e-12)
    rows = list(csv.DictReader(d0.build_files["schedule"].read_text().splitlines()))
    assert [int(x["code"]) for x in rows] == [r.code for r in table]
    assert not [ln for ln in read_bom_csv(d0.build_files["bom"]) if ln.kind == "digital-potentiometer"]
    assert "scheduled compensation" in d0.build_files["scheduled_build"].read_text()
    bom = read_bom_csv(d0.build_files["scheduled_bom"])
    pots = [ln for ln in bom if ln.kind == "digital-potentiometer"]
    assert {ln.fixed_part for ln in pots} == set(table[0].R2)
    # the states as built (TL072 figures, standard values, trimmed, each code scaling R2) under all four models,
    # and their tolerance Monte Carlo over states and models: safe, every draw passes
    assert [s.model for s in sched.built_states] == [n for n, _ in hw.MODEL_VARIANTS]
    assert all(s.safe for s in sched.built_states)
    assert sched.built_monte_carlo.n == cfg.hardware.tolerance_draws and sched.built_monte_carlo.yield_fraction == 1
    assert summary_dict(benchmark_compensation)["compensation"]["P1"]["compensated"]["built_states"][
        hw.MODEL_VARIANTS[0][0]
    ]["schedule_safe"]
    # the check can fail: the same states with their codes in reverse order (each state's gain matched to the
    # other end of the range) are not safe
    import dataclasses

    from shuntcircuit.circuits.opamps import opamp_by_name
    from shuntcircuit.design.drift_host import DriftingHost
    from shuntcircuit.design.schedule import built_state_checks
    from shuntcircuit.stability.as_built import opamp_models

    part = opamp_by_name(cfg.opamp.part)
    rev = dataclasses.replace(sched, gains=tuple(reversed(sched.gains)))
    dh = DriftingHost.from_targets(cfg, t, 0)
    (bad,) = built_state_checks(
        rev,
        dh,
        cfg.compensation,
        sched.built.built,
        [("default", benchmark_compensation.patches[0].report.host)],
        models=opamp_models(part.A0, part.GBW, cfg.stability.gbw_spread)[:2],
        leaks=cfg.hardware.leak_values,
    )
    assert not bad.safe and bad.schedule.messages and not all(bad.schedule.covered)
    (sensor,) = [ln for ln in bom if ln.kind == "temperature-sensor"]
    assert sensor.note.startswith(cfg.compensation.sensor) and "error <= 0.25 K" in sensor.note


def test_monte_carlo_draws_cycle_over_the_models():
    # draw k is checked under model k mod 4; a check that fails under one model of four fails exactly a quarter
    from shuntcircuit.circuits.oneport import C, R
    from shuntcircuit.stability.tolerance import tolerance_monte_carlo

    seen = []

    def check(host, tree):
        seen.append(host)
        return host != "c"

    res = tolerance_monte_carlo(
        trims.part_draws(R(1e3) | C(1e-9)), built_checks.CyclingCheck("abcd", check), None, n=40, rng=3
    )
    assert res.yield_fraction == pytest.approx(0.75, abs=1e-15)
    assert seen == list("abcd") * 10
    assert not res.passes[2] and res.passes[3]


def test_trim_procedure_says_which_measurement_removes_which_uncertainty():
    none = hw.uncertainty_step(())
    assert "model's C_blocked and C_lowfreq" in none
    assert "C_blocked (impedance analyser" in none and "membrane-term spread: the lower drift bound" in none
    assert "C_lowfreq (quasi-static charge" in none and "moment-arm spread" in none
    one = hw.uncertainty_step(("C_blocked",), 0.02)
    assert one.startswith("the design stands on the measured C_blocked and the model's C_lowfreq")
    assert "+/-2.0% on the blocked capacitance" in one and "membrane-term" not in one and "moment-arm" in one
    both = hw.uncertainty_step(("C_lowfreq", "C_blocked"), 0.02)
    assert "measured C_blocked and C_lowfreq" in both and "spread" not in both


@pytest.mark.ngspice
def test_the_job_knocks_the_plate_and_hot_plugs_at_the_open_circuit_voltage(benchmark_design):
    # the stated knock (a 0.01 N s half-sine) leaves each open patch charged to its open-circuit voltage; the
    # netlist for building (latch supervisor, input clamps) recovers from a hot plug of that charge, with no leak
    # and with the range's smallest leak, and all six recover from the knock itself on the plate
    from shuntcircuit.design.report import summary_dict, summary_text

    d = benchmark_design.patches[0]
    c = d.impact
    assert c is not None and c.impulse == 0.01 and 1.0 < c.open_circuit_voltage < 15.0
    assert [h.leak for h in d.hot_plug] == [None, min(benchmark_design.config.hardware.leak_values)]
    assert all(h.v0 == pytest.approx(c.open_circuit_voltage) and h.state == "recovered" for h in d.hot_plug)
    assert all(h.input_peak < d.built.supply + 0.3 for h in d.hot_plug)
    from shuntcircuit.design.files import IMPACT_T_STOP

    # judged on the last quarter of each run: back to normal within its first three quarters
    assert c.stated.state == "recovered" and c.largest >= c.impulse and 0 < c.recovery_time < 0.75 * IMPACT_T_STOP
    assert c.stated.recovery_time <= c.recovery_time  # a larger knock takes longer
    vocs = [p.impact.open_circuit_voltage for p in benchmark_design.patches]
    assert len(set(vocs)) == len(vocs)  # one knock at one point: each patch its own voltage
    text = summary_text(benchmark_design)
    assert "its open-circuit voltage under the 0.01 N s knock" in text and "impact (ngspice, whole system" in text
    js = summary_dict(benchmark_design)["patches"][0]
    assert [h["state"] for h in js["hot_plug"]] == ["recovered", "recovered"]
    assert js["impact"]["stated_state"] == "recovered" and js["impact"]["largest_recovered_N_s"] >= 0.01


@pytest.mark.ngspice
def test_whole_patch_drift_with_all_patches_is_checked_and_holds(benchmark_design):
    # every drift range of the job holds the whole patch drifting (C_b and gamma^2 together) and C_b alone; the job
    # also drifts the whole patch to each end of +/-(5 % + 0.2 %) with the six built shunts on the modal plate. A
    # second route: the committed netlist for building (TL072 two-pole macro-model) as the admittance of its MNA
    # pencil, on source matrices with C_b and gamma^2 scaled (the job's loss floor below the band): stable at both
    # ends, and unstable just beyond the whole-patch bound the job reports
    from shuntcircuit.design.report import summary_text
    from shuntcircuit.spice.reader import flatten, parse_netlist, pick_subckt
    from shuntcircuit.stability.mna import netlist_polynomials
    from shuntcircuit.stability.nyquist_matrix import nyquist_check_multi, plate_source_matrix

    cfg = benchmark_design.config
    assert cfg.stability.drift_model == "both"
    wp = benchmark_design.built_whole_patch
    assert sorted(wp) == [pytest.approx(-0.052), pytest.approx(0.052)]
    assert {round(d, 3): c.stable for d, c in wp.items()} == {-0.052: True, 0.052: True}
    assert "-5.2% stable, +5.2% stable" in summary_text(benchmark_design)
    t = benchmark_design.targets
    text = (Path(__file__).resolve().parents[2] / "netlists" / "benchmark" / "P1_build.cir").read_text()
    subs = parse_netlist(text)
    num, den = netlist_polynomials(flatten(subs, pick_subckt(subs, None)))
    base = t.patch_values()
    opts = {k: v for k, v in cfg.modal_source_options().items() if k != "drift_model"}
    nominal = plate_source_matrix(cfg.plate, list(t.patches), f_cut=1e5, **base, **opts)
    whole = nyquist_check_multi(nominal, [(num, den)] * 6, 1e9, drift_model="whole")
    lo = whole.drift_range[0]
    assert whole.stable and lo < -0.052
    for d, expect in ((-0.052, True), (0.052, True), (lo * 1.01, False)):
        vals = {"Cp": [c * (1 + d) for c in base["Cp"]], "gamma": [g * math.sqrt(1 + d) for g in base["gamma"]],
                "stiffness": base["stiffness"]}  # fmt: skip
        src = plate_source_matrix(cfg.plate, list(t.patches), basis=nominal.basis, **vals, **opts)
        assert (nyquist_check_multi(src, [(num, den)] * 6, 1e9, drift=False).status == "stable") is expect, d
