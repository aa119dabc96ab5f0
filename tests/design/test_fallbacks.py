"""The fallback families (a resistor, a series R-L tuned to the band's lowest modes) and what the job says of the
families it rejected.

Expected values come from independent routes: the bonded low-frequency capacitance of the patch on the static
host compliance (``HostModel.C_LF``), the patch admittance of the modal plate computed by
:class:`~shuntcircuit.stability.nyquist_matrix.PlateSourceMatrix` (a linear solve, not the eigen-decomposition
the tuning uses), a grid of resistors, the positive-real argument (a passive one-port on a passive plate is stable
for every blocked capacitance), and the winding table's own DC resistance.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from shuntcircuit.circuits.gic import GIC
from shuntcircuit.circuits.oneport import R
from shuntcircuit.config import HardwareOptions, SearchOptions, StabilityOptions, benchmark_config
from shuntcircuit.design import candidates as cd
from shuntcircuit.design.host import efficiency, host_model
from shuntcircuit.design.remedies import remedy
from shuntcircuit.design.selection import DesignReport, with_fallbacks
from shuntcircuit.mechanics.plate import PatchGeometry, Plate
from shuntcircuit.transducer.piezo import Patch

# a small stiff plate (fundamental 127 Hz; f(MOF = 2) above 3 kHz, so its band is set from 400 Hz) with one patch
STIFF = Plate(0.4, 0.3, 3e-3, 70e9, 0.33, 2700.0, 0.02)
STIFF_PATCH = Patch(PatchGeometry(0.15, 0.12, 0.04), 0.2e-3)


@pytest.fixture(scope="module")
def bench_host():
    cfg = benchmark_config()
    return host_model(cfg.plate, cfg.piezo_patches()[0], (cfg.plate.frequency_at_mof(2.0), 3000.0), n_points=60)


@pytest.fixture(scope="module")
def stiff_host():
    return host_model(STIFF, STIFF_PATCH, (400.0, 3000.0), n_points=60)


def test_plate_modes_reproduce_the_bonded_capacitance_and_the_modal_admittance(bench_host):
    from shuntcircuit.stability.nyquist_matrix import plate_source_matrix

    h = bench_host
    f_cut = 2.0 * float(h.f[0])
    f, k2 = cd.plate_modes(h, f_cut)
    assert np.all(np.diff(f) >= 0) and np.all(k2 >= 0)
    # the quasi-static shares of every mode (residual ones included) add up to the bonded capacitance
    assert h.Cp * (1.0 + k2.sum()) == pytest.approx(h.C_LF, rel=1e-9)
    # the classical form s C_b (1 + sum k2 w^2 / (s^2 + w^2)) is the undamped modal plate's patch admittance
    src = plate_source_matrix(h.plate, [h.patch], f_cut=f_cut, Cp=h.Cp, gamma=h.gamma, stiffness=h.K, damping="none")
    w = 2.0 * math.pi * f
    for s in 2.0 * math.pi * np.array([3.0 + 40.0j, 50.0 + 210.0j, 400.0 + 900.0j]):
        Y = s * h.Cp * (1.0 + np.sum(k2 * w**2 / (s**2 + w**2)))
        assert Y == pytest.approx(src.at(s)[0, 0, 0], rel=1e-9)


def test_resistive_design_is_the_optimum_of_a_grid(bench_host):
    h = bench_host
    r = cd.resistive_design(h).values()["R"]
    grid = np.geomspace(r / 3.0, r * 3.0, 301)
    scores = [cd._ratio_db(h, efficiency(h, R(x))) for x in grid]
    assert r == pytest.approx(grid[int(np.argmax(scores))], rel=0.01)
    assert cd._ratio_db(h, efficiency(h, R(r))) >= max(scores) - 1e-9


def test_resonant_design_inductor_is_wound_when_a_winding_holds_it_else_synthetic(bench_host, stiff_host):
    from shuntcircuit.design.windings import winding_spec

    # the band's low edge sets the inductance (about 1 / (C w^2)): the benchmark's 195 Hz needs about 3 H, the
    # small stiff plate's 400 Hz about 1.2 H, a band from 60 Hz on the benchmark plate about 40 H
    low = host_model(bench_host.plate, bench_host.patch, (60.0, 3000.0), n_points=60)
    kinds = []
    for h in (bench_host, stiff_host, low):
        sh, notes = cd.resonant_design(h)
        vals = sh.values()
        gic = [a for a in sh.actives() if isinstance(a, GIC)]
        L = gic[0].L if gic else vals["L"]
        # the electrical resonance with the capacitance seen there lies about the band's lowest third octave
        f_e = 1.0 / (2.0 * math.pi * math.sqrt(L * h.C_LF))
        assert h.f[0] * 2 ** (-1 / 6) < f_e < h.f[0] * 2 ** (1 / 3) * 1.1, notes
        spec = winding_spec(L, esr_max=vals["R"], srf_min=float(h.f[-1]))
        # synthetic exactly when the winding's DC resistance or self-resonance does not leave the shunt its R
        assert bool(gic) == (not (spec.R_dc <= vals["R"] / 2 and spec.srf >= 2 * float(h.f[-1]))), (notes, spec)
        kinds.append("GIC" if gic else "wound")
    assert kinds == ["wound", "wound", "GIC"]


@pytest.mark.parametrize("which", ["resistive", "resonant", "synthetic"])
def test_passive_shunts_pass_every_check_of_the_search(stiff_host, which):
    # positive real on a passive plate: stable for any blocked capacitance, every leak, every op-amp model
    # (a passive one has none; the synthetic inductor's GIC is checked as built like any NIC)
    h = stiff_host
    sh = cd.resistive_design(h) if which == "resistive" else cd.resonant_design(h)[0]
    if which == "synthetic":
        sh = R(sh.values()["R"], "R") + GIC(sh.values()["L"], 10e3, "G1")
    c = cd.evaluate(h, sh, which, leak=HardwareOptions().leak_values, f_cut=300.0)
    assert c.stable and c.recommendable and not c.not_checked, c.notes
    assert np.isfinite(c.max_re) and np.isfinite(c.min_damping_ratio) and c.max_re < 0
    assert c.passive == (which != "synthetic")
    if c.passive:
        assert c.as_built.drift_range[0] <= -0.99 and math.isinf(c.as_built.drift_range[1])
    else:  # the GIC's single-pole op-amps, GBW x/ 2: checked as built, holding more than the required drift
        assert len({m for m in c.as_built.models}) > 1 and c.as_built.stable


def test_fallbacks_rank_after_every_richer_family(stiff_host):
    h = stiff_host
    poor = cd.evaluate(h, R(1e7, "R") | (R(1e6) + (R(1e6) | R(1e6))), "richer family", f_cut=300.0)
    assert poor.recommendable and not poor.fallback
    rep = with_fallbacks(
        DesignReport((poor,), poor, h),
        stability=StabilityOptions(),
        search=SearchOptions(include=("parallel-nc", "resistive", "series-rl"), verify_f_cut=300.0),
    )
    fb = [c for c in rep.candidates if c.fallback]
    assert [c.name for c in fb] == ["resistive shunt (passive)", "resonant shunt (R-L)"]
    assert max(c.fraction for c in fb) > poor.fraction  # better, but still ranked after it
    assert rep.best is poor
    assert rep.to_dict()["candidates"][1]["fallback"] is True
    only_nc = SearchOptions(include=("parallel-nc",), verify_f_cut=300.0)
    alone = with_fallbacks(DesignReport((), None, h), search=only_nc)
    assert [c.name for c in alone.candidates] == ["resistive shunt (passive)"] and alone.best is alone.candidates[0]


def test_remedy_gives_the_drift_the_design_holds_and_the_damping_it_needs():
    cfg = benchmark_config()
    text = remedy("as built, one patch", cfg, drift_range=(-0.031, 0.04))
    assert "+/-2.90%" in text and "[stability] drift" in text  # 3.1 % less the 0.2 % margin
    # a mode growing at 0.5 1/s: the loss factor that damps it at the fundamental (6.2 Hz, below the band: the
    # modal checks damp it at the loss floor) is eta_floor + 2 sigma / omega_11
    w11 = 2 * math.pi * float(cfg.plate.natural_frequencies(1, 1))
    assert w11 / (2 * math.pi) < cfg.band.f_min
    text = remedy("ideal op-amps", cfg, growth=0.5, n_patches=6)
    eta_lf = min(cfg.plate.eta, cfg.stability.plate_loss_floor)
    assert f"{eta_lf + 1.0 / w11:.3g}" in text and "fewer than 6 patches" in text and "plate_loss_factor" in text
    # at a known frequency: eta + 2 sigma / omega there; a growth no damping holds is said to be one
    assert f"{cfg.plate.eta + 2 * 3.0 / (2 * math.pi * 500.0):.3g}" in remedy(
        "ideal op-amps", cfg, growth=3.0, growth_hz=500
    )
    assert "does not suit" in remedy("ideal op-amps", cfg, growth=2e3, growth_hz=50.0)
    assert "velocity_rms" in remedy("built circuit", cfg, clips=True)


def test_a_series_rl_has_no_dc_root_to_lose_at_any_leak():
    from shuntcircuit.circuits.oneport import L
    from shuntcircuit.stability.as_built import smallest_leak

    # Y_sh = 1 / (R + s L) = G0 - s L / R^2 + ...: the first-order "net DC capacitance" C_dc - L / R^2 is negative,
    # but the loop (s C + G)(R + s L) + 1 is second order with positive coefficients at every leak G >= 0
    C, r, ind = 138.7e-9, 213.1, 3.068
    lim = smallest_leak(R(r) + L(ind), C)
    assert lim.C_net < 0 and lim.smallest == 0.0 and math.isinf(lim.largest)
    assert "do not build" not in lim.bench_advice()
    for G in (0.0, 1e-7, 1e-6, 1e-3):
        assert np.all(np.roots(np.polyadd(np.polymul([C, G], [ind, r]), [1.0])).real < 0)
    # a negative resistor keeps its verdict: the loop s C + G - 1 / 1000 is stable only for leaks below 1 kohm
    neg = smallest_leak(R(-1000.0), C)
    assert neg.smallest == 0.0 and neg.largest == pytest.approx(1000.0)


def _new_user_config(plate: dict, patches: list, **band) -> dict:
    """The benchmark's options on another plate, made fast: few band points, the parallel NC family and the
    fallback ones, a low coupled-plate cut-off, the default model only, no Monte Carlo, one leak, a slower op-amp
    (the modal checks' cut-off follows its GBW: 48 kHz)."""
    import tomllib

    from shuntcircuit.config import benchmark_path

    d = tomllib.loads(benchmark_path().read_text())
    d["plate"].update(plate)
    d["patches"] = [{"name": n, "x": x, "y": y, **({"a": a} if a else {})} for n, x, y, a in patches]
    d["band"].update(points=40, **band)
    d["search"] = {"include": ["parallel-nc", "resistive", "series-rl"], "verify_f_cut": 400.0}
    d["uncertainty"]["model_variants"] = False
    d["hardware"].update(tolerance_draws=0, leak_resistance=[1e6, 1e6])
    d["opamp"].update(GBW=4e5, part="OPA547")
    return d


def _toml(d: dict) -> str:
    def val(x):
        if isinstance(x, bool):
            return "true" if x else "false"
        if isinstance(x, str):
            return f'"{x}"'
        if isinstance(x, list):
            return "[" + ", ".join(val(y) for y in x) + "]"
        return "inf" if x == math.inf else repr(x)

    out = []
    for k, tbl in d.items():
        for row in tbl if isinstance(tbl, list) else [tbl]:
            out.append(f"[[{k}]]" if isinstance(tbl, list) else f"[{k}]")
            out += [f"{kk} = {val(vv)}" for kk, vv in row.items()]
    return "\n".join(out) + "\n"


@pytest.mark.slow
def test_on_a_lightly_damped_plate_the_nc_family_is_rejected_and_a_fallback_recommended(tmp_path, capsys):
    import json
    import warnings

    from shuntcircuit.cli import main

    # eta 0.01 on a small plate (f(MOF = 2) far above the band: a new user sets the band from 1 kHz)
    d = _new_user_config(
        {"Lx": 0.4, "Ly": 0.3, "h": 3e-3, "eta": 0.01}, [("P1", 0.16, 0.12, None), ("P2", 0.28, 0.18, None)],
        fit_from=1000.0,
    )  # fmt: skip
    cfg = tmp_path / "light.toml"
    cfg.write_text(_toml(d))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the band below f(MOF = 2), the patches near an edge: said, not tested here
        rc = main(["design", str(cfg), "--out", str(tmp_path / "out"), "--netlists", str(tmp_path / "nl"),
                   "--no-spice", "--no-figures", "--quiet"])  # fmt: skip
    text = capsys.readouterr().out
    assert rc == 0, text
    js = json.loads((tmp_path / "out" / "summary.json").read_text())
    nc = [r for r in js["rejected"] if r["design"] == "parallel NC + R"]
    # the NC family fails with both patches on the modal plate as built, and the job says what would change it
    assert nc and nc[0]["check"] == "all patches" and nc[0]["what_would_change_it"], js["rejected"]
    assert "would pass with" in text and "FALLBACK" in text and "NOT met" in text
    for p in js["patches"]:
        rec = p["recommended"]
        assert rec["fallback"] and rec["label"] in ("resistive shunt (passive)", "resonant shunt (R-L)")
        assert p["goal_met"] is False and rec["fraction_of_eq6_db"] < p["goal"]
        # passive: the built circuit holds every C_b (a positive-real shunt on a passive plate), at every leak
        built = p["as_built"]
        assert rec["passive"] and built["as_built"]["stable"] and not built["clips_at_stated_level"]
        assert built["as_built"]["drift_range"][0] <= -0.99, built["as_built"]["drift_range"]
        assert "do not build" not in built["leak_limit"]["bench"] and not p["hot_plug"]
    assert js["modal_built"]["stable"] and js["modal_built"]["drift_range"][0] <= -0.99
    head = (tmp_path / "nl" / d["design"]["name"] / "P1_build.cir").read_text().split(".subckt")[0]
    assert "STABLE AS BUILT. no op-amp" in head and "R2 trimmed" not in head and "DO NOT BUILD" not in head


# a small stiff plate (0.5 x 0.4 x 2 mm, f11 50 Hz, f(MOF = 2) 1.25 kHz)
STIFF_CFG = {"Lx": 0.5, "Ly": 0.4, "h": 2e-3, "eta": 0.05}


@pytest.mark.slow
@pytest.mark.parametrize(
    "patches, include",
    [
        ([("S1", 0.17, 0.2, None), ("S2", 0.33, 0.2, None)], ["parallel-nc", "resistive", "series-rl"]),
        # twelve patches, one 5 mm from an edge: the fallback alone (the NC search's twelve-patch checks cost more)
        ([("T1", 0.03, 0.1, None)] + [(f"T{i + 1}", 0.1 + 0.1 * (i % 4), 0.1 + 0.1 * (i // 4), None)
                                      for i in range(1, 12)], ["series-rl"]),
    ],
    ids=["stiff", "twelve-with-an-edge-patch"],
)  # fmt: skip
def test_plates_unlike_the_benchmark_each_get_a_recommendation(patches, include):
    import warnings

    from shuntcircuit.config import config_from_dict
    from shuntcircuit.design.job import design

    d = _new_user_config(STIFF_CFG, patches)
    d["search"]["include"] = include
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # an edge patch is remarked on, not tested here
        res = design(config_from_dict(d), spice=False)
    assert all(p.recommended is not None and p.built is not None for p in res.patches)
    assert res.modal_recommended.stable and res.built_modal.stable
    for p in res.patches:
        assert p.built.check.stable and not p.built.clips and np.isfinite(p.recommended.fraction)
        assert p.recommended.candidate.fallback == (p.recommended.label.startswith(("resistive", "resonant")))
    # every rejected family says which check rejected it and what would change that
    assert all(r.check and r.remedy for r in res.rejected if r.check != "not checked"), res.rejected
    if all(cd.passive(p.recommended.oneport) for p in res.patches):  # no NIC gain for a drift schedule to set
        from shuntcircuit.design.job import compensate

        with pytest.raises(ValueError, match="no NIC gain to schedule"):
            compensate(res)
