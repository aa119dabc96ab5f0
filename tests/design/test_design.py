"""The main job end to end on the built-in benchmark: targets, fits, verdicts, netlists, ngspice, report.

Expected values come from independent routes: the netlists are re-simulated by ngspice, the fitted circuit
is re-evaluated against the target by this test, the committed netlists are regenerated and compared.
"""

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from shuntcircuit.cli import main
from shuntcircuit.config import benchmark_config, config_from_dict
from shuntcircuit.design.job import design
from shuntcircuit.design.report import summary_dict, summary_text, write_summary
from shuntcircuit.design.results import BandBelowMOFWarning
from shuntcircuit.spice.reader import parse_value
from shuntcircuit.spice.runner import ac_impedance
from shuntcircuit.transducer import target

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def full(benchmark_design):
    """The whole chain with the stable-design search, netlists and ngspice (the `make demo` job)."""
    return benchmark_design


@pytest.mark.ngspice
@pytest.mark.slow
def test_fit_is_what_the_paper_method_gives_and_is_labelled_unstable(full):
    f = full.f[full.fit_mask]
    for d in full.patches:
        # independent re-evaluation of the fitted Eq. (38) circuit against its Eq. (22) target
        Z = d.fit.oneport.impedance(f)
        rel = np.abs(Z - d.Z_target[full.fit_mask]) / np.abs(d.Z_target[full.fit_mask])
        assert np.sqrt(np.mean(rel**2)) < 0.05  # the goal
        assert d.fit.values["Cn"] == pytest.approx(-1.02 * d.Cp, rel=1e-12)
        # the paper-style fit oscillates (docs/stability.md): the toolkit must say so, never "stable"
        assert not d.fitted.stable
        header = Path(d.netlists["fit_nic"]).read_text()
        assert "NOT STABLE" in header and "DO NOT BUILD" in header
    assert not full.coupled_fitted.stable


@pytest.mark.ngspice
@pytest.mark.slow
def test_recommended_designs_are_stable_everywhere_they_are_claimed(full):
    assert len(full.coupled_recommended) == 3  # nominal and Cp -/+ 5 %
    assert all(v.stable for v in full.coupled_recommended)
    for d in full.patches:
        r = d.recommended
        assert r is not None and r.stable
        # independent check of the claimed efficiency with the Norton-source formula
        fl = np.linspace(*full.fit_band, 600)
        Ys = target.source_admittance(full.config.plate, d.patch, fl)
        Ysh = r.oneport.admittance(fl)
        eff = 4 * Ys.real * Ysh.real / np.abs(Ys + Ysh) ** 2
        assert r.efficiency == pytest.approx(np.mean(eff), rel=1e-9)
        assert "Recommended stable design" in Path(d.netlists["recommended_nic"]).read_text()
        # as built, one patch on the infinite plate: the whole drift interval, every op-amp model
        assert r.as_built is not None and r.as_built.stable
        lo, hi = r.as_built.drift_range
        assert lo < -0.05 and hi > 0.05
    # as built, all six patches on the modal plate (matrix argument principle)
    m = full.modal_recommended
    assert m is not None and m.stable and "6 patches" in m.host
    lo, hi = m.drift_range
    assert lo < -0.052 and hi > 0.052
    assert f"{lo:+.2%}" in Path(full.patches[0].netlists["recommended_nic"]).read_text()
    # and with a decay-rate margin as built on the modal plate: 0.1 1/s, or 0.4 of the slowest modal decay when
    # that is slower; with the plate's loss factor 0.005 below the band the fundamental (1, 1) mode decays at
    # (0.005 / 2) Omega_11, Omega_11 = pi^2 sqrt(D / (rho h)) (1/Lx^2 + 1/Ly^2) (closed form)
    assert full.decay_recommended is not None and full.decay_recommended.stable
    pl = full.config.plate
    D = pl.E * pl.h**3 / (12 * (1 - pl.nu**2))
    w11 = math.pi**2 * math.sqrt(D / (pl.rho * pl.h)) * (1 / pl.Lx**2 + 1 / pl.Ly**2)
    zeta11 = min(pl.eta, full.config.stability.plate_loss_floor) / 2
    assert full.decay_recommended.sigma == pytest.approx(min(0.1, 0.4 * zeta11 * w11), rel=1e-9)


@pytest.mark.ngspice
@pytest.mark.slow
def test_every_written_netlist_agrees_with_its_symbolic_model_in_ngspice(full):
    for d in full.patches:
        assert set(d.netlists) >= {"fit_nic", "fit_passive", "recommended_nic", "recommended_passive"}
        assert max(d.spice_vs_model.values()) < 1e-6
        # the simulated fit meets the target as the symbolic fit does (same number, independent route)
        assert d.spice_vs_target["fit_nic"] == pytest.approx(d.fit.rms_relative_error, rel=1e-3)
    # and once more by the batch runner, independently of the run's PySpice runner
    d = full.patches[0]
    f = np.geomspace(10, 1e4, 40)
    Z = ac_impedance(d.netlists["fit_passive"], "SHUNT_P1_fit", f, runner="batch")
    assert np.max(np.abs(Z / d.fit.oneport.impedance(f) - 1)) < 1e-6


@pytest.mark.slow
def test_figures_include_the_drift_criterion_of_the_recommended_shunt(benchmark_figures):
    paths = benchmark_figures  # write_figures(full, ..., ensemble=False), drawn once for the session
    assert set(paths) >= {"fig3_energy_ratio.png", "fig11_fit_P1.png", "drift_P1.png"}
    assert paths["drift_P1.png"].stat().st_size > 10_000


@pytest.mark.slow
def test_report_table_json_and_text(full, tmp_path):
    paths = write_summary(full, tmp_path)
    data = json.loads(paths["summary.json"].read_text())
    assert [p["name"] for p in data["patches"]] == ["P1", "P2", "P3", "P4", "P5", "P6"]
    assert data["patches"][0]["fit"]["values"]["Ro"] == pytest.approx(full.patches[0].fit.values["Ro"])
    assert data["coupled_fitted"]["stable"] is False
    text = summary_text(full)
    # identical patches in one block, the fit's values and verdict in it, and short enough to read
    ro = full.patches[0].fit.values["Ro"]
    assert text.count("P1-P6 (6 patches") == 1 and f"Ro {ro * 1e-3:.4g} kohm" in text and "unstable" in text
    assert len(text.splitlines()) <= 60
    assert summary_dict(full)["f_mof2_hz"] == pytest.approx(full.config.plate.frequency_at_mof(2))


def _tokens(text):
    """Lines of a netlist as tokens, numbers parsed (SPICE suffixes) so values compare with a tolerance."""
    out = []
    for line in text.splitlines():
        toks = []
        for tok in re.split(r"([\s,=()]+)", line):
            try:
                toks.append(parse_value(tok))
            except (ValueError, TypeError):
                toks.append(tok)
        out.append(toks)
    return out


@pytest.mark.ngspice
@pytest.mark.slow
def test_committed_benchmark_netlists_are_current(full):
    """The committed netlists are what the design job writes today: same files, same lines, same values.

    The recommended designs come from a seeded search and must agree to 1e-6. The paper-method fits
    (``*_fit*``) are least-squares optima that are flat along Lo1 (tens of henries, barely felt in the band):
    their last digits move with the BLAS/LAPACK build, so their values are held to 1e-3 and, what the fit
    determines, their impedance to 1e-6 from 10 Hz to 100 kHz."""
    from shuntcircuit.spice.reader import read_oneport

    committed = sorted((ROOT / "netlists" / "benchmark").glob("*.cir"))
    fresh = sorted(Path(full.netlist_dir).glob("*.cir"))
    assert [p.name for p in committed] == [p.name for p in fresh], "run `make demo` to regenerate"
    f = np.geomspace(10.0, 1e5, 300)
    for a, b in zip(committed, fresh, strict=True):
        rel = 1e-3 if "_fit" in a.name else 1e-6
        ta, tb = _tokens(a.read_text()), _tokens(b.read_text())
        assert len(ta) == len(tb), a.name
        for la, lb in zip(ta, tb, strict=True):
            if "".join(str(t) for t in la).startswith("* generated by"):
                continue  # the header names the generating module
            assert len(la) == len(lb), (a.name, la, lb)
            for x, y in zip(la, lb, strict=True):
                if isinstance(x, float) and isinstance(y, float):
                    assert x == pytest.approx(y, rel=rel, abs=1e-30), (a.name, la, lb)
                else:
                    assert x == y, (a.name, la, lb)
        if a.name.endswith("_passive.cir"):
            za = read_oneport(a.read_text()).impedance(f)
            zb = read_oneport(b.read_text()).impedance(f)
            assert np.max(np.abs(za - zb) / np.abs(zb)) < 1e-6, a.name


@pytest.mark.slow
def test_fast_chain_without_search_or_netlists():
    import tomllib

    from shuntcircuit.config import benchmark_path

    d = tomllib.loads(benchmark_path().read_text())
    d["patches"] = d["patches"][:2]  # two patches: the chain, not the fits, is under test
    res = design(config_from_dict(d), recommend=False)
    assert res.fit_band[0] == pytest.approx(res.config.plate.frequency_at_mof(2))
    assert len(res.patches) == 2 and res.coupled_fitted is not None
    assert all(d.recommended is None for d in res.patches)  # nothing searched, nothing recommended
    # nothing written: the netlists are held as text, the fit's realised in NICs
    assert res.netlist_dir is None
    for p in res.patches:
        assert f".subckt SHUNT_{p.name}_fit " in p.netlist_text("fit")
        with pytest.raises(KeyError, match="has no netlist 'recommended'"):
            p.netlist_text("recommended")


@pytest.mark.slow
def test_band_below_mof2_warns_but_runs():
    import tomllib

    from shuntcircuit.config import benchmark_path

    d = tomllib.loads(benchmark_path().read_text())
    d["band"]["fit_from"] = 100.0
    d["patches"] = d["patches"][:1]
    from shuntcircuit.design.results import SuspectResultWarning

    # at 100 Hz the bending wavelength (383 mm) exceeds P1's 275 mm from the edge: that is flagged too
    with pytest.warns(SuspectResultWarning, match="P1: 275.0 mm from a plate edge"):
        with pytest.warns(BandBelowMOFWarning, match="below f\\(MOF=2\\)"):
            res = design(config_from_dict(d), recommend=False)
    assert res.fit_band[0] == 100.0


def test_cli_design_rejects_a_bad_config(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[plate]\nLx = 1.0\n")
    assert main(["design", str(bad), "--out", str(tmp_path)]) == 2
    assert "plate.Ly" in capsys.readouterr().err


@pytest.mark.slow
def test_stability_requirements_come_from_the_config():
    """The [stability] and [opamp] options set what the verification stage demands: the same shunts pass
    with +/-3 % drift and a 1.5x GBW spread, and fail with +/-8 % (beyond their exact drift range)."""
    import dataclasses

    from shuntcircuit.config import HardwareOptions, StabilityOptions
    from shuntcircuit.design.targets import compute_targets
    from shuntcircuit.design.verify import verify_designs
    from shuntcircuit.spice.reader import read_oneport

    # the recommended shunts as committed (test_committed_benchmark_netlists_are_current keeps them the job's):
    # no wait for the design job, so this runs beside it
    # (their passive form: the same element tree with the negative values)
    shunts = [
        ("recommended", read_oneport((ROOT / "netlists" / "benchmark" / f"P{k}_passive.cir").read_text()), None)
        for k in range(1, 7)
    ]
    # one leak value (lo = hi) and the default model only: the leak range and the model variants are tested
    # elsewhere; this test is about the drift, spread and margin of [stability]
    cfg = dataclasses.replace(
        benchmark_config(),
        stability=StabilityOptions(drift=0.03, gbw_spread=1.5, drift_margin=0.004, model_variants=False),
        hardware=HardwareOptions(leak_resistance=(1e7, 1e7)),
    )
    targets = compute_targets(cfg)
    ok, choices, coupled, m, decay, decay_v = verify_designs(cfg, targets, shunts)
    assert decay_v == {}  # model_variants off: no variant is checked
    assert ok and len(coupled) == 3 and all(v.stable for v in coupled)
    assert m.drift == 0.03 and m.stable and m.margin == 0.004
    assert sorted({g for _, g in m.models}) == pytest.approx([1e6 / 1.5, 1e6, 1.5e6])
    assert set(m.leaks) == {1e7}  # every model at the configured leak
    lo, hi = m.drift_range
    assert lo < -0.034 and hi > 0.034
    assert decay is not None and decay.stable
    # one op-amp model (no spread) is enough to show the wider requirement fails
    # (a drift well beyond the nearer end of the exact drift range: the nominal op-amp alone holds a wider range)
    d_wide = 0.2
    wide = dataclasses.replace(cfg, stability=StabilityOptions(drift=d_wide, gbw_spread=1.0, model_variants=False))
    ok, _, coupled, m, decay, decay_v = verify_designs(wide, targets, shunts)
    assert not ok and not m.stable and m.drift == d_wide and decay is None and decay_v == {}
    assert min(-lo, hi) < d_wide  # why: the exact drift range of this design ends before it


@pytest.mark.ngspice
def test_the_stability_cli_confirms_every_netlist_the_job_writes(full, capsys):
    """Each netlist says in its header how to check it; run that command: exit 0 (stable) for every
    recommended netlist, exit 1 (unstable) for the paper-method fits the job labels NOT STABLE."""
    import shlex

    paths = sorted(Path(full.netlist_dir).glob("*.cir"))
    # per patch: fit, fit passive, recommended, recommended passive, for building (TL072); the compensation's
    # circuits are written only when it is asked for
    assert len(paths) == 30
    assert sum(p.name.endswith("_build.cir") for p in paths) == 6
    for path in paths:
        check = [ln for ln in path.read_text().splitlines() if ln.startswith("* check: shuntcircuit stability ")]
        assert len(check) == 1, path.name
        args = shlex.split(check[0][len("* check: shuntcircuit ") :].split(" (")[0])
        assert args[1] == path.name
        args[1] = str(path)
        cp = parse_value(args[3])
        assert cp == pytest.approx(full.patches[0].Cp, rel=1e-12)  # the blocked capacitance the job designed for
        rc = main(args)
        out = capsys.readouterr().out
        assert rc == (1 if "_fit" in path.name else 0), (path.name, out)
