"""``shuntcircuit identify``: identified.json from a closed-form two-mode admittance and from the virtual bench;
user errors exit 2 with one line naming the option, before anything is read or written."""

from __future__ import annotations

import json

import numpy as np
import pytest

from shuntcircuit.cli import main
from shuntcircuit.config import benchmark_config, benchmark_path
from shuntcircuit.experiment.bench import bench_admittance, bench_truth
from shuntcircuit.measurement.identify import modal_admittance
from shuntcircuit.measurement.readers import MeasuredAdmittance
from shuntcircuit.measurement.writers import write_measurement

C_INF, TAN_D = 100e-9, 0.01
MODES = [(400.0, 0.01, 0.08), (1100.0, 0.02, 0.05)]  # (f_Hz, zeta, k2)
NOISE = 0.01


@pytest.fixture
def two_modes(tmp_path):
    """The closed-form two-mode admittance with 1 % noise per part of Y, as the project CSV (with sigma)."""
    f = np.geomspace(100.0, 2000.0, 200)
    Y = modal_admittance(f, C_INF, TAN_D, MODES)
    rng = np.random.default_rng(7)
    Ym = Y * (1.0 + NOISE * (rng.standard_normal(f.size) + 1j * rng.standard_normal(f.size)))
    return write_measurement(tmp_path / "beam.csv", MeasuredAdmittance(f=f, Y=Ym, sigma=NOISE * np.abs(Y)))


def _err(capsys) -> str:
    err = capsys.readouterr().err
    assert "Traceback" not in err and err.count("\n") == 1
    return err


def test_identify_recovers_two_modes(tmp_path, two_modes, capsys):
    out = tmp_path / "o"
    (out / "classical").mkdir(parents=True)
    (out / "classical" / "mode3_RL.cir").write_text("* from an earlier run with three modes\n")
    assert main(["identify", str(two_modes), "--modes", "2", "--out", str(out)]) == 0
    r = json.loads((out / "identified.json").read_text())
    assert (out / "identified.png").stat().st_size > 10_000
    assert "modal fit: C_inf" in capsys.readouterr().out
    for key in ("C_inf", "tan_delta", "modes", "chi2_reduced", "rms_relative_residual", "dropped_points"):
        assert key in r
    assert "C_b" not in r and "plate_model" not in r and r["dropped_points"] == 0
    # white noise of known sigma: the reduced chi^2 is 1 within 4 of its sd sqrt(2 / dof)
    dof = 2 * 200 - 8
    assert abs(r["chi2_reduced"] - 1.0) < 4.0 * np.sqrt(2.0 / dof)
    # RMS of abs(Y_fit / Y - 1) is the noise's, sqrt(2) NOISE (two parts), the fit's own error being far smaller
    assert r["rms_relative_residual"] == pytest.approx(np.sqrt(2.0) * NOISE, rel=0.15)
    # each parameter within 4 standard errors, the standard errors themselves from the stated noise; and those
    # errors small against the truth (the test could not pass with a wrong mode)
    assert r["C_inf"] == pytest.approx(C_INF, abs=4 * r["C_inf_stderr"])
    assert r["C_inf_stderr"] < 0.01 * C_INF
    assert r["tan_delta"] == pytest.approx(TAN_D, abs=4 * r["tan_delta_stderr"])
    assert len(r["modes"]) == 2
    for got, (f0, z, k2) in zip(r["modes"], MODES, strict=True):
        assert got["f_Hz"] == pytest.approx(f0, abs=4 * got["f_Hz_stderr"])
        assert got["zeta"] == pytest.approx(z, abs=4 * got["zeta_stderr"])
        assert got["k2"] == pytest.approx(k2, abs=4 * got["k2_stderr"])
        assert got["f_Hz_stderr"] < 1e-3 * f0 and got["zeta_stderr"] < 0.05 * z and got["k2_stderr"] < 0.05 * k2
    _check_classical(r, out)


def _check_classical(r, out):
    """The classical shunts of each identified mode: the closed forms written out by hand from the json's own
    modes, and the truth's predicted damping; the netlists hold the values; an earlier run's netlist is gone."""
    assert "maximum damping" in r["classical_shunts_conventions"]
    assert not (out / "classical" / "mode3_RL.cir").exists()
    for i, m in enumerate(r["modes"]):
        res, rl, rl_ep = m["classical_shunts"]
        # the other mode folded in at this one's frequency: C_i = C_inf (1 + k2_j f_j^2 / (f_j^2 - f_i^2))
        (j,) = {0, 1} - {i}
        fj, k2j = r["modes"][j]["f_Hz"], r["modes"][j]["k2"]
        C_i = r["C_inf"] * (1 + k2j * fj**2 / (fj**2 - m["f_Hz"] ** 2))
        k2 = r["C_inf"] * m["k2"] / C_i
        w = 2 * np.pi * m["f_Hz"]
        assert res["kind"] == "resistive" and res["R_ohm"] == pytest.approx((1 + k2) ** -0.75 / (C_i * w), rel=1e-9)
        assert rl["kind"] == "series_RL"
        assert rl["L_H"] == pytest.approx(1 / (C_i * w**2 * (1 + k2) ** 2), rel=1e-9)
        assert rl["R_ohm"] == pytest.approx(2 * np.sqrt(k2) / ((1 + k2) ** 1.5 * C_i * w), rel=1e-9)
        # the equal-peak R-L: tuned to the open-circuit frequency, R C w = sqrt(3 k2 / ((1 + k2)(2 + k2)))
        assert rl_ep["kind"] == "series_RL" and "equal peak" in rl_ep["criterion"]
        assert rl_ep["L_H"] == pytest.approx(1 / (C_i * w**2 * (1 + k2)), rel=1e-9)
        assert rl_ep["R_ohm"] == pytest.approx(np.sqrt(3 * k2 / ((1 + k2) * (2 + k2))) / (C_i * w), rel=1e-9)
        assert rl_ep["peak_amplification"] == pytest.approx(np.sqrt(2 / (k2 * (1 + k2))), rel=1e-9)
        assert rl["peak_amplification"] is None
        assert (out / "classical" / f"mode{i + 1}_RL_equal_peak.cir").is_file()
        # against the truth: k2 is identified to a few per cent, so zeta = k / 2 to about half that
        ft, _, k2t = MODES[i]
        fo, _, k2o = MODES[j]
        k2_truth = k2t / (1 + k2o * fo**2 / (fo**2 - ft**2))
        assert rl["zeta_added"] == pytest.approx(np.sqrt(k2_truth) / 2, rel=0.03)
        assert res["zeta_added"] == pytest.approx((np.sqrt(1 + k2_truth) - 1) / 2, rel=0.06)
        # 100 nF: about 1.3 H and 0.19 H, below the synthetic-inductor threshold, so one passive netlist each
        assert not rl["synthetic_inductor"] and len(rl["netlists"]) == 1
        text = (out / "classical" / f"mode{i + 1}_RL.cir").read_text()
        assert f"SHUNT_mode{i + 1}_RL" in text and "L1 n1 b" in text and "predicted added damping ratio" in text
        assert (out / "classical" / f"mode{i + 1}_R.cir").is_file()


@pytest.mark.slow  # ~1.5 s: the modal-plate bench, the bootstrap (100 refits) and the figure
def test_identify_plate_model_on_bench_data(tmp_path, capsys):
    config = benchmark_config()
    f = np.geomspace(195.0, 6000.0, 50)
    meas = bench_admittance(config, "P1", f, noise=NOISE, c_cable=100e-12, seed=2)
    path = write_measurement(tmp_path / "P1.s1p", meas)
    out = tmp_path / "o"
    args = ["identify", str(path), "--config", str(benchmark_path()), "--patch", "P1", "--c-parallel", "100p"]
    assert main([*args, "--out", str(out)]) == 0
    r = json.loads((out / "identified.json").read_text())
    assert "plate model (P1" in capsys.readouterr().out
    truth = bench_truth(config, "P1")
    for name in ("C_b", "gamma", "K"):
        assert r[f"{name}_stderr"] > 0
    assert r["plate_model"]["C_b"] == r["C_b"] and r["plate_model"]["gamma_stderr"] == r["gamma_stderr"]
    assert set(r["variant_chi2"]) == set(r["plate_model"]["variant_chi2"]) and len(r["variant_chi2"]) == 4
    # C_b: 50 points of 1 % noise pin it to well under 1 % (docs/identification.md: 0.1 % at 1601 points)
    assert r["C_b"] == pytest.approx(truth.capacitance_blocked, rel=0.01)
    assert r["gamma"] == pytest.approx(truth.gamma, rel=0.1)
    assert r["closest_variant"] == "mid-plane arm, membrane (default)"
    assert "C_inf" in r and "modal_fit" in r  # the modal fit is always there


def test_identify_bad_inputs_exit_2_before_writing(tmp_path, two_modes, capsys):
    out = tmp_path / "o"
    base = ["identify", str(two_modes), "--out", str(out)]
    cases = [
        (["--band", "2k", "100"], "--band"),
        (["--band", "0", "100"], "--band"),
        (["--open", str(two_modes)], "--open needs --short"),
        (["--short", str(two_modes)], "--short needs --open"),
        (["--open", str(two_modes), "--short", str(two_modes), "--c-parallel", "1n"], "--c-parallel"),
        (["--c-parallel=-1n"], "--c-parallel"),
        (["--config", str(benchmark_path())], "--config needs --patch"),
        (["--patch", "P1"], "--patch needs --config"),
        (["--config", str(benchmark_path()), "--patch", "P9"], "--patch must be one of"),
        (["--modes", "99"], "--modes"),
        (["--format", "xls"], "--format"),
    ]
    for extra, expect in cases:
        assert main([*base, *extra]) == 2, extra
        assert expect in _err(capsys), extra
    assert main(["identify", str(tmp_path / "missing.s1p"), "--out", str(out)]) == 2
    assert "missing.s1p" in _err(capsys)
    assert not out.exists()


def test_classical_netlists_with_a_synthetic_inductor_and_an_unshuntable_mode(tmp_path):
    """Above 10 H the R-L also gets a grounded GIC netlist; a mode with k2 <= 0 gets a reason, not a crash."""
    from types import SimpleNamespace

    from shuntcircuit.cli.identify import _classical
    from shuntcircuit.measurement.identify import Mode

    modal = SimpleNamespace(C_inf=10e-9, modes=(Mode(80.0, 0.01, 0.05), Mode(900.0, 0.01, -0.001)))
    per_mode, files = _classical(modal, tmp_path)
    res, rl, rl_ep = per_mode[0]
    assert rl["L_H"] > 10 and rl["synthetic_inductor"] and len(rl["netlists"]) == 2
    assert rl_ep["synthetic_inductor"] and len(rl_ep["netlists"]) == 2
    gic = (tmp_path / "mode1_RL_gic.cir").read_text()
    assert "GIC" in gic and "XG1A" in gic  # the op-amp realisation, grounded at terminal b
    assert per_mode[1][0]["kind"] == "none" and "k2 must be > 0" in per_mode[1][0]["reason"]
    assert sorted(p.name for p in files) == [
        "mode1_R.cir",
        "mode1_RL.cir",
        "mode1_RL_equal_peak.cir",
        "mode1_RL_equal_peak_gic.cir",
        "mode1_RL_gic.cir",
    ]
