"""Tests of shuntcircuit.circuits.fitting: recovery of known Eq. (38) circuits, noise, signs, generality, bad input.

Expected numbers come from the generating circuits (their component values), from the noise level drawn,
from closed forms (series RLC) or from the OnePort tree evaluation (independent of the fitter's fast model).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import re

import matplotlib.pyplot as plt
import numpy as np
import pytest
from _helpers import CN, TABLE1

from shuntcircuit.circuits import C, L, R, eq38
from shuntcircuit.circuits.fitting import (
    EQ38,
    EQ38_NAMES,
    EQ38_SOLVER,
    PAPER_TABLE1,
    PAPER_TABLE1_P1,
    FitProblem,
    OnePortModel,
    default_cn,
    eq38_initial_guesses,
    fit_eq38,
    fit_oneport,
)

P1 = dict(PAPER_TABLE1_P1)
F_PAPER = np.geomspace(190.0, 3000.0, 300)  # the paper fits from 190 Hz (MOF = 2) up
FITTED = ("Ro", "Lo1", "Co", "Lo2")
# an Eq. (38) circuit unrelated to Table 1 (different corner, resonance and Cn)
OTHER = {"Ro": 1.2e3, "Lo1": 0.8, "Co": -150e-9, "Lo2": -0.05, "Cn": -50e-9}

NO_RESTARTS = dataclasses.replace(EQ38_SOLVER, n_random=0)  # the reasoned starts only
MATCH = dataclasses.replace(EQ38_SOLVER, residual="match")


def _rel(a, b):
    return abs(a / b - 1.0)


def _z(values, f):
    return eq38(**values).impedance(f)


@functools.cache
def _self_fit(patch):
    """The fit of Table 1's own noise-free curve of ``patch`` from the default starts (no paper start), which
    several tests read: computed once per process (the result is frozen)."""
    vals = dict(PAPER_TABLE1[patch])
    return fit_eq38(F_PAPER, _z(vals, F_PAPER), vals["Cn"], include_paper_start=False)


# ------------------------------------------------------------------------------------------------ model
def test_fast_model_matches_circuit_tree():
    f = np.geomspace(10.0, 1e5, 200)
    p = np.array([OTHER[k] for k in EQ38_NAMES])
    z_fast = EQ38.z(p, 2j * np.pi * f)
    np.testing.assert_allclose(z_fast, eq38(**OTHER).impedance(f), rtol=1e-12)


def test_analytic_jacobian_matches_finite_differences():
    f = np.geomspace(190.0, 3000.0, 50)
    s = 2j * np.pi * f
    p = np.array([P1[k] for k in EQ38_NAMES])
    J = EQ38.jacobian_s(p, s)
    for k in range(5):
        h = 1e-6 * abs(p[k])
        dp = np.zeros(5)
        dp[k] = h
        fd = (EQ38.z(p + dp, s) - EQ38.z(p - dp, s)) / (2 * h)
        np.testing.assert_allclose(J[k], fd, rtol=1e-6, atol=1e-9 * np.abs(fd).max())


# ------------------------------------------------------------------------------------------ recovery
def test_paper_table1_transcription():
    # spot checks against the printed table (kohm, H, nF, H)
    assert PAPER_TABLE1["P2"]["Ro"] == 4512.0 and PAPER_TABLE1["P6"]["Lo1"] == 4.902
    assert PAPER_TABLE1["P4"]["Co"] == pytest.approx(-60.69e-9) and PAPER_TABLE1["P3"]["Lo2"] == -0.1669
    assert all(row["Cn"] == -92.68e-9 for row in PAPER_TABLE1.values())
    # every entry against the independent transcription in tests/_helpers.py
    assert sorted(PAPER_TABLE1) == sorted(TABLE1)
    for name, (ro, lo1, co, lo2) in TABLE1.items():
        row = PAPER_TABLE1[name]
        assert (row["Ro"], row["Lo1"], row["Co"], row["Lo2"], row["Cn"]) == pytest.approx(
            (ro, lo1, co, lo2, CN), rel=1e-15
        ), name


@pytest.mark.slow
@pytest.mark.parametrize("patch", ["P1", "P4"])  # one of each of Table 1's two groups
def test_recovers_table1_values_from_their_own_curve(patch):
    vals = dict(PAPER_TABLE1[patch])
    res = _self_fit(patch)
    assert res.success
    for k in FITTED:
        assert _rel(res.values[k], vals[k]) < 1e-6, k
    assert res.values["Cn"] == vals["Cn"]
    assert res.rms_relative_error < 1e-8
    assert res.band == (190.0, 3000.0)


@pytest.mark.slow
def test_recovers_other_circuit_with_free_signs():
    f = np.geomspace(100.0, 5000.0, 200)
    res = fit_eq38(f, _z(OTHER, f), OTHER["Cn"], signs="free", include_paper_start=False)
    for k in FITTED:
        assert _rel(res.values[k], OTHER[k]) < 1e-6, k
    # every sign pattern of the four fitted parameters was started
    assert res.n_starts >= 16


@pytest.mark.parametrize("factors", [(3.0, 0.3, 2.5, 0.4), (0.2, 5.0, 0.3, 4.0)])
def test_optimiser_converges_from_far_starts(factors):
    # start far from the answer so that the nonlinear iterations, not the reasoned guess, do the work
    Z = _z(P1, F_PAPER)
    start = {k: P1[k] * fac for k, fac in zip(FITTED, factors, strict=True)}
    res = fit_eq38(
        F_PAPER,
        Z,
        P1["Cn"],
        starts=[start],
        solver=NO_RESTARTS,
        signs={"Ro": 1, "Lo1": 1, "Co": -1, "Lo2": -1},
    )
    assert res.n_starts == 1
    assert res.outcomes[0].nfev > 3
    for k in FITTED:
        assert _rel(res.values[k], P1[k]) < 1e-6, k


@pytest.mark.slow
def test_one_percent_noise():
    Z = _z(P1, F_PAPER)
    sigma = 0.01
    rng = np.random.default_rng(20261212)
    eps = (rng.standard_normal(F_PAPER.size) + 1j * rng.standard_normal(F_PAPER.size)) / math.sqrt(2)
    Zn = Z * (1.0 + sigma * eps)  # E|sigma eps|^2 = sigma^2
    res = fit_eq38(F_PAPER, Zn, P1["Cn"], include_paper_start=False)
    for k in FITTED:
        assert _rel(res.values[k], P1[k]) < 0.03, (k, res.values[k])
    # RMS misfit ~ the noise level: sigma sqrt(1 - 4/600) for 4 parameters and 600 residuals
    assert 0.9 * sigma < res.rms_relative_error < 1.1 * sigma
    # the true circuit is a feasible point: the optimum cannot be worse than it
    rms_true = np.sqrt(np.mean(np.abs(Z - Zn) ** 2 / np.abs(Zn) ** 2))
    assert res.rms_relative_error <= rms_true * (1 + 1e-9)


@pytest.mark.slow
def test_result_errors_agree_with_independent_evaluation():
    f = np.geomspace(190.0, 3000.0, 120)
    Z = _z(P1, f) * (1 + 0.05 * np.sin(f / 300.0))  # a target Eq. (38) cannot match exactly
    res = fit_eq38(f, Z, P1["Cn"])
    z_tree = res.oneport.impedance(f)  # OnePort tree, not the fitter's fast model
    rel = np.abs(z_tree - Z) / np.abs(Z)
    np.testing.assert_allclose(res.relative_error, rel, rtol=1e-10)
    np.testing.assert_allclose(res.Z_fit, z_tree, rtol=1e-12)
    assert res.rms_relative_error == pytest.approx(np.sqrt(np.mean(rel**2)), rel=1e-10)
    assert res.max_relative_error == pytest.approx(rel.max(), rel=1e-10)
    # unweighted, no penalty: cost = 0.5 sum r^2 = 0.5 N rms^2
    assert res.cost == pytest.approx(0.5 * f.size * res.rms_relative_error**2, rel=1e-9)
    # matching efficiency against the source conj(Z_t): power transfer 4 Re Zs Re Zl / |Zs + Zl|^2
    zs = np.conj(Z)
    eff = 4 * zs.real * z_tree.real / np.abs(zs + z_tree) ** 2
    np.testing.assert_allclose(res.match_efficiency, eff, rtol=1e-10)
    assert res.mean_match_efficiency == pytest.approx(eff.mean(), rel=1e-10)
    assert set(res.values) == set(EQ38_NAMES)
    assert res.oneport.values() == pytest.approx(res.values)


@pytest.mark.slow
def test_match_residual_definition_and_fit():
    f = np.array([200.0, 500.0, 1000.0, 2000.0, 3000.0])
    zt = _z(P1, f) * (1.05 + 0.02j)
    prob = FitProblem.create(f, zt, EQ38, fixed={"Cn": P1["Cn"]}, residual="match")
    theta = np.log([abs(P1[k]) for k in FITTED])
    e = (_z(P1, f) - zt) / (2 * zt.real)
    np.testing.assert_allclose(
        prob.residuals(theta, np.sign([P1[k] for k in FITTED])), np.concatenate([e.real, e.imag]), rtol=1e-12
    )
    # an exact Eq. (38) target is recovered with either normalisation
    res = fit_eq38(
        F_PAPER,
        _z(P1, F_PAPER),
        P1["Cn"],
        solver=MATCH,
        include_paper_start=False,
    )
    assert res.residual == "match"
    for k in FITTED:
        assert _rel(res.values[k], P1[k]) < 1e-6, k
    assert res.match_efficiency.min() > 1 - 1e-12


# ------------------------------------------------------------------------------------------------ signs
@pytest.mark.slow
def test_sign_constraints_respected():
    Z = _z(P1, F_PAPER)
    neg = fit_eq38(F_PAPER, Z, P1["Cn"], signs={"Co": -1, "Lo2": -1}, include_paper_start=False)
    assert neg.values["Co"] < 0 and neg.values["Lo2"] < 0
    assert _rel(neg.values["Co"], P1["Co"]) < 1e-6
    pos = fit_eq38(F_PAPER, Z, P1["Cn"], signs={"Co": "+", "Lo2": 1, "Ro": 1, "Lo1": 1})
    for o in pos.outcomes:  # every local fit, not just the winner
        assert all(o.values[k] > 0 for k in FITTED), o
    # the true (negative Co, Lo2) circuit is excluded, so the fit must be visibly worse
    assert pos.rms_relative_error > 0.05


def test_default_cn():
    assert default_cn(90.86e-9) == pytest.approx(-1.02 * 90.86e-9, rel=1e-15)
    # Table 1's Cn = -92.68 nF is 1.02 Cp with Cp = 90.86 nF (to the 4 printed digits)
    assert default_cn(90.86e-9) == pytest.approx(P1["Cn"], rel=1e-4)
    assert default_cn(1e-9, margin=0.05) == pytest.approx(-1.05e-9)
    with pytest.raises(ValueError, match="margin"):
        default_cn(1e-9, margin=-0.01)
    with pytest.raises(ValueError, match="Cp"):
        default_cn(-1e-9)


# ---------------------------------------------------------------------------------------- generality
def test_general_fitter_on_series_rlc_without_jacobian():
    model = OnePortModel(
        names=("R", "L", "C"), build=lambda p: R(p["R"]) + L(p["L"]) + C(p["C"]), units={"R": "ohm", "L": "H", "C": "F"}
    )
    f = np.geomspace(50.0, 5000.0, 80)
    w = 2 * np.pi * f
    Z = 47.0 + 1j * (w * 0.1 - 1.0 / (w * 2.2e-6))  # closed form of R + L + C
    res = fit_oneport(f, Z, model, starts=[{"R": 10.0, "L": 1.0, "C": 1e-7}], signs={"R": 1, "L": 1, "C": 1})
    assert res.values == pytest.approx({"R": 47.0, "L": 0.1, "C": 2.2e-6}, rel=1e-7)
    with pytest.raises(ValueError, match="starts"):
        fit_oneport(f, Z, model)  # no guess function, no starts


@pytest.mark.slow
def test_penalty_and_bounds_hooks():
    # the stability-constrained fit builds on these: extra residual rows, magnitude bounds
    Z = _z(P1, F_PAPER)
    pen = fit_eq38(
        F_PAPER,
        Z,
        P1["Cn"],
        penalty=lambda vals: [1e3 * (vals["Ro"] / 2000.0 - 1.0)],
        solver=NO_RESTARTS,
        signs="paper",
    )
    assert pen.values["Ro"] == pytest.approx(2000.0, rel=1e-2)
    assert pen.rms_relative_error > 1e-3
    bnd = fit_eq38(
        F_PAPER,
        Z,
        P1["Cn"],
        bounds={"Ro": (100.0, 2000.0)},
        solver=NO_RESTARTS,
        signs={"Ro": 1},
    )
    assert 100.0 <= bnd.values["Ro"] <= 2000.0 * (1 + 1e-9)
    assert all(100.0 * (1 - 1e-9) <= abs(o.values["Ro"]) <= 2000.0 * (1 + 1e-9) for o in bnd.outcomes)


def test_fit_problem_residual_definition():
    f = np.array([200.0, 500.0, 1000.0, 2000.0, 3000.0])
    zt = _z(P1, f) * 1.1
    prob = FitProblem.create(f, zt, EQ38, fixed={"Cn": P1["Cn"]})
    theta = np.log([abs(P1[k]) for k in FITTED])
    sign = np.sign([P1[k] for k in FITTED])
    r = prob.residuals(theta, sign)
    e = (_z(P1, f) - zt) / np.abs(zt)
    np.testing.assert_allclose(r, np.concatenate([e.real, e.imag]), rtol=1e-12)
    J = prob.jacobian(theta, sign)
    for k in range(4):
        d = np.zeros(4)
        d[k] = 1e-6
        fd = (prob.residuals(theta + d, sign) - prob.residuals(theta - d, sign)) / 2e-6
        np.testing.assert_allclose(J[:, k], fd, rtol=1e-5, atol=1e-9)


def test_initial_guess_is_exact_for_noise_free_eq38_curve():
    # the linearisation of Re Z_b and Im Z_b in eq38_initial_guesses is exact for an Eq. (38) curve
    f = np.geomspace(100.0, 5000.0, 50)
    g = eq38_initial_guesses(f, _z(OTHER, f), {"Cn": OTHER["Cn"]}, include_paper_start=False)[0]
    for k in FITTED:
        assert _rel(g[k], OTHER[k]) < 1e-8, k


@pytest.mark.slow
def test_undetermined_element_is_flagged_and_tidied():
    # a target with no Ro || Lo1 corner at all: Cn | (Ro + Co + Lo2), i.e. Eq. (38) with Lo1 -> infinity
    f = np.geomspace(190.0, 3000.0, 150)
    gen = {"Ro": 3e3, "Co": -40e-9, "Lo2": -0.2, "Cn": -100e-9}
    Z = (C(gen["Cn"]) | (R(gen["Ro"]) + C(gen["Co"]) + L(gen["Lo2"]))).impedance(f)
    raw = fit_eq38(f, Z, gen["Cn"], solver=dataclasses.replace(EQ38_SOLVER, tidy=None), include_paper_start=False)
    assert raw.undetermined == ("Lo1",) and raw.tidied == ()
    assert abs(raw.values["Lo1"]) > 1e4  # Ro || Lo1 -> Ro needs omega Lo1 >> Ro over the band
    assert raw.values["Lo1"] > 0  # equal fits: the one with fewer negative elements wins
    assert raw.sensitivity["Lo1"] < 1e-3 < min(raw.sensitivity[k] for k in ("Ro", "Co", "Lo2"))
    tidy = fit_eq38(f, Z, gen["Cn"], include_paper_start=False)  # default tidy=0.01
    assert tidy.tidied == ("Lo1",)
    assert 0 < tidy.values["Lo1"] < raw.values["Lo1"]
    # tidy keeps the misfit within (1 + 0.01) * optimum + 1e-6 (RMS); the others move little (Co most: at
    # high frequency Ro || Lo1 ~ Ro - Ro^2 / (s Lo1), a series capacitance -Lo1 / Ro^2 that Co absorbs)
    assert tidy.rms_relative_error <= 1.01 * raw.rms_relative_error + 1e-6 + 1e-12
    for k in ("Ro", "Co", "Lo2"):
        assert _rel(tidy.values[k], gen[k]) < 1e-2, k
    # and a well-determined fit is left alone
    full = _self_fit("P1")
    assert full.undetermined == () and full.tidied == ()


# --------------------------------------------------------------------------------------------- result
@pytest.mark.slow
def test_result_is_frozen_and_values_is_a_copy():
    res = fit_eq38(F_PAPER[:40], _z(P1, F_PAPER[:40]), P1["Cn"], solver=NO_RESTARTS)
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.rms_relative_error = 0.0
    d = res.values
    d["Ro"] = -1.0
    assert res.values["Ro"] > 0
    with pytest.raises(ValueError):
        res.relative_error[0] = 1.0
    assert "RMS relative error" in res.summary()
    import json

    d = json.loads(json.dumps(res.as_dict()))
    assert d["values"] == pytest.approx(res.values) and d["band_hz"] == list(res.band)
    assert d["rms_relative_error"] == res.rms_relative_error and d["n_starts"] == res.n_starts


# ------------------------------------------------------------------------------------------ bad input
@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"Z_target": np.ones(5, complex)}, "shape of f"),
        ({"Z_target": np.r_[np.nan, np.ones(29)] + 0j}, "Z_target must be finite"),
        ({"Z_target": np.r_[0.0, np.ones(29)] + 0j}, "non-zero"),
        ({"Cn": 1e-9}, "Cn must be < 0"),
        ({"Cn": 0.0}, "Cn"),
        ({"Cn": math.inf}, "Cn"),
        ({"f": np.array([200.0, 300.0, 400.0]), "Z_target": np.ones(3, complex)}, "at least as many"),
        ({"f": -F_PAPER[:30]}, "f must be > 0"),
        ({"signs": {"Rx": 1}}, "unknown parameter 'Rx'"),
        ({"signs": {"Co": 2}}, r"signs\['Co'\]"),
        ({"signs": "positive"}, "signs must be"),
        ({"signs": {"Cn": 1}}, "Cn is fixed"),
        ({"starts": [{"Ro": 1.0, "Lo1": 1.0, "Co": 1e-9}]}, "lacks"),
        ({"starts": [{"Ro": 0.0, "Lo1": 1.0, "Co": 1e-9, "Lo2": 1.0}]}, r"starts\[0\]\['Ro'\]"),
        ({"weights": np.ones(3)}, "weights"),
        ({"bounds": {"Ro": (10.0, 1.0)}}, r"bounds\['Ro'\]"),
        ({"bounds": {"Cn": (1e-9, 1e-7)}}, "not fitted"),
        ({"solver": {"residual": "relative"}}, "residual must be"),
        ({"solver": {"tol": 0.0}}, "tol must be > 0"),
        ({"solver": {"n_random": -1}}, "n_random must be >= 0"),
        ({"Z_target": -np.ones(30, complex), "solver": {"residual": "match"}}, r"Re\(Z_target\) > 0"),
    ],
)
def test_bad_input(kwargs, match):
    f = F_PAPER[:30]
    args = {"f": f, "Z_target": _z(P1, f), "Cn": P1["Cn"], **kwargs}
    if "solver" in args:
        try:
            args["solver"] = dataclasses.replace(EQ38_SOLVER, **args["solver"])
        except ValueError as exc:  # bad solver settings fail where the options are made
            assert re.search(match, str(exc)), str(exc)
            return
    with pytest.raises((ValueError, TypeError), match=match):
        fit_eq38(args.pop("f"), args.pop("Z_target"), args.pop("Cn"), **args)


@pytest.mark.slow
def test_positive_cn_allowed_when_asked():
    f = np.geomspace(100.0, 5000.0, 60)
    vals = {**OTHER, "Cn": 20e-9}
    res = fit_eq38(f, _z(vals, f), 20e-9, negative_cn=False, include_paper_start=False)
    assert _rel(res.values["Lo1"], OTHER["Lo1"]) < 1e-6


# ------------------------------------------------------------------------------------------ benchmark
def _benchmark_p1(points=200):
    """Benchmark plate and patch P1 (issue 4), the Eq. (22) target over f(MOF=2)..3 kHz, Cn = -1.02 Cb (the
    blocked capacitance that goes with the target)."""
    from shuntcircuit.mechanics.plate import PatchGeometry, Plate
    from shuntcircuit.transducer import piezo, target

    plate = Plate(Lx=1.2, Ly=1.0, h=1.5e-3, E=70e9, nu=0.33, rho=2700.0, eta=0.04)
    patch = piezo.Patch(geometry=PatchGeometry(0.3, 0.33, 0.05), material=piezo.PZT5A, thickness=0.2e-3)
    f = np.geomspace(plate.frequency_at_mof(2.0), 3000.0, points)
    Cn = default_cn(target.blocked_capacitance(plate, patch))
    return f, target.optimal_shunt_impedance(plate, patch, f), Cn


@pytest.mark.slow
def test_benchmark_fit_quality():
    f, Z, Cn = _benchmark_p1()
    assert f[0] == pytest.approx(195.0, rel=0.02)  # f(MOF = 2) of the benchmark plate
    res = fit_eq38(f, Z, Cn)
    assert res.success
    assert res.rms_relative_error <= BENCHMARK_RMS_BOUND
    assert res.max_relative_error <= 2 * BENCHMARK_RMS_BOUND
    # absorbed power against the conjugate of the target (achieved: mean 0.994, min 0.971)
    assert res.mean_match_efficiency >= 0.99 and res.match_efficiency.min() >= 0.95


# docs/fitting.md: goal <= 5 % (issue 4); achieved 0.34 %; this bound catches a regression before the goal
BENCHMARK_RMS_BOUND = 0.01


# ------------------------------------------------------------------------------------------------ plot
@pytest.mark.slow
def test_plot_fit_draws_target_dashed_and_fit_solid(tmp_path):
    from shuntcircuit.plots.fitting import plot_fit, save_figure

    res = fit_eq38(F_PAPER[::5], _z(P1, F_PAPER[::5]), P1["Cn"], solver=NO_RESTARTS)
    fig = plot_fit(res)
    axes = fig.axes
    assert len(axes) == 2
    for ax, part in zip(axes, (np.real, np.imag), strict=True):
        styles = sorted(line.get_linestyle() for line in ax.get_lines())
        assert styles == ["-", "--"]
        dashed = next(line for line in ax.get_lines() if line.get_linestyle() == "--")
        np.testing.assert_allclose(dashed.get_ydata(), part(res.Z_target))
    out = save_figure(fig, tmp_path / "sub" / "fig11.png")
    assert out.exists() and out.stat().st_size > 1000
    assert list(out.parent.iterdir()) == [out]  # no temp file left behind
    plt.close(fig)


def test_plot_fit_array_form_shades_band():
    # the form the design report uses: plot_fit(f, Z_target, Z_fit, band=...)
    from matplotlib.patches import Polygon, Rectangle

    from shuntcircuit.plots.fitting import plot_fit

    f = np.geomspace(50.0, 3000.0, 60)
    zt = _z(P1, f)
    fig = plot_fit(f, zt, zt * 1.01, band=(190.0, 3000.0))
    for ax in fig.axes:
        assert any(isinstance(p, Polygon | Rectangle) for p in ax.patches)  # the shaded fitted band
    # |zt * 1.01 - zt| / |zt| = 1 % exactly
    assert "(RMS rel. err. 1 %)" in fig.axes[0].get_legend_handles_labels()[1][0]
    plt.close(fig)
    with pytest.raises(TypeError, match="Z_fit"):
        plot_fit(f, zt)


@pytest.mark.slow
def test_general_fitter_can_fit_cn_too():
    # the EQ38 model with nothing fixed (e.g. for a constrained variant that moves Cn)
    f = np.geomspace(190.0, 3000.0, 120)
    res = fit_oneport(f, _z(P1, f), EQ38, signs={"Cn": -1, "Ro": 1, "Lo1": 1})
    for k in EQ38_NAMES:
        assert _rel(res.values[k], P1[k]) < 1e-6, k
