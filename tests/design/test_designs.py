"""Stable shunt designs (shuntcircuit.design.selection): bounds, robustness to Cp drift, honest ranking.

Independent evidence: the blocked-loop verdict of shuntcircuit.stability (a different computation: rational
roots and an MNA pencil), closed-form stability bounds, and the conjugate match (eff = 1 by definition).
"""

import math
import re

import numpy as np
import pytest

from shuntcircuit.circuits import C, R
from shuntcircuit.circuits.topologies import with_leak
from shuntcircuit.config import OpampOptions, SearchOptions, StabilityOptions
from shuntcircuit.design import candidates, selection
from shuntcircuit.design.candidates import evaluate, parallel_nc_design, series_nc_design
from shuntcircuit.design.host import (
    DEFAULT_MARGIN,
    PROXY_FCUT,
    as_built_check,
    efficiency,
    host_model,
    required_damping,
    stability_margin,
)
from shuntcircuit.design.robust import _eq38_as_built, robust_design
from shuntcircuit.design.selection import recommend_design
from shuntcircuit.mechanics.plate import PatchGeometry, Plate
from shuntcircuit.stability import coupled
from shuntcircuit.stability import loop as stability
from shuntcircuit.stability.as_built import modal_as_built_check
from shuntcircuit.transducer.piezo import Patch

PLATE = Plate(1.2, 1.0, 1.5e-3, 70e9, 0.33, 2700.0, 0.04)
PATCH = Patch(PatchGeometry(0.3, 0.33, 0.05), 0.2e-3)


@pytest.fixture(scope="module")
def host():
    return host_model(PLATE, PATCH, n_points=300)


def test_host_model_matches_the_target_module(host):
    from shuntcircuit.transducer import target

    np.testing.assert_allclose(host.Ys, target.source_admittance(PLATE, PATCH, host.f), rtol=1e-9)
    assert host.C_LF == pytest.approx(PATCH.capacitance_bonded(PLATE), rel=1e-12)
    assert host.f[0] == pytest.approx(PLATE.frequency_at_mof(2.0))


def test_efficiency_is_one_for_the_conjugate_and_below_for_a_resistor(host):
    class Conj:  # a "shunt" that is exactly the non-causal conjugate target on the host's grid
        def admittance(self, f):
            return np.conj(host.Ys)

    np.testing.assert_allclose(efficiency(host, Conj()), 1.0, rtol=1e-12)
    eff = efficiency(host, R(1e4))
    assert np.all((eff > 0) & (eff < 1))


def test_nc_designs_respect_their_bounds_and_are_robustly_stable(host):
    par = parallel_nc_design(host)
    ser = series_nc_design(host)
    assert abs(par.values()["Cn"]) < 0.95 * host.Cp  # parallel bound: blocked Cp, with the -5 % drift
    assert abs(ser.values()["Cn"]) > host.C_LF + 0.05 * host.Cp  # series bound: bonded LF capacitance, +5 %
    st = stability_margin(host, par, f_cut=300.0, leak=(math.inf, 1e7))
    assert st["max_re"] < 0 and st["min_damping_ratio"] > 0.005
    # the series NC has no DC path: its conserved charge is a pole at s = 0, damping ratio 0 (never stable)
    st = stability_margin(host, ser, f_cut=300.0)
    assert st["min_damping_ratio"] == 0.0 and st["max_re"] == 0.0
    for sh in (par, ser):
        # independent: the blocked loop (s Cp + Y_sh) by the stability module, at Cp and Cp +/- 5 %
        for scale in (0.95, 1.0, 1.05):
            poles = stability.loop_poles(sh, host.Cp * scale)
            nz = poles[np.abs(poles) > 1e-6 * np.max(np.abs(poles))]
            assert np.all(nz.real < 0)


def test_parallel_nc_outside_its_bound_is_flagged_unstable(host):
    bad = C(-1.01 * host.Cp) | R(1e4)
    c = evaluate(host, bad, "too much NC", f_cut=300.0)
    assert not c.stable and c.max_re > 0


@pytest.fixture(scope="module")
def nc_search():
    """The NC-family search on the six-patch plate's host (parallel and series NC, verified to 400 Hz), shared by
    the tests below that read its report. Treat as read-only."""
    opts = SearchOptions(include=("parallel-nc", "series-nc"), verify_f_cut=400.0)
    return recommend_design(PLATE, PATCH, search=opts, n_points=300)


@pytest.mark.slow
def test_paper_style_eq38_fit_is_reported_unstable_and_never_recommended(nc_search):
    from shuntcircuit.circuits.fitting import default_cn, fit_eq38

    rep = nc_search
    fit = fit_eq38(rep.host.f, rep.host.Z_target, default_cn(rep.host.Cp))
    paper = evaluate(rep.host, fit.oneport, "eq38 fit (paper)", f_cut=400.0)
    assert paper.fraction > 0.9  # close to the target ...
    assert not paper.stable  # ... but it oscillates on the host
    assert rep.best is not None and rep.best.stable
    assert rep.best.name != paper.name
    assert rep.best.fraction >= max(c.fraction for c in rep.candidates if c.stable) - 0.01
    # the documented rule (docs/stable_designs.md): within that point, no stable candidate has fewer elements
    top = max(c.fraction for c in rep.candidates if c.stable and c.shunt is not None)
    near = [c for c in rep.candidates if c.stable and c.shunt is not None and c.fraction >= top - 0.01]
    assert len(rep.best.shunt.elements()) == min(len(c.shunt.elements()) for c in near)
    # the honest verdict on the goal is carried in the report
    assert rep.goal_met == (rep.best.fraction >= 0.9)
    assert "NOT met" in rep.summary() or rep.goal_met


@pytest.mark.slow
def test_recommended_design_survives_cp_drift_on_the_six_patch_plate(nc_search):
    rec = nc_search.best
    assert rec is not None
    patches = [Patch(PatchGeometry(x, y, 0.05), 0.2e-3) for y in (0.33, 0.67) for x in (0.3, 0.6, 0.9)]
    em = PATCH.electromechanics(PLATE)
    for scale in (0.95, 1.0, 1.05):
        lam = coupled.coupled_poles(
            PLATE,
            patches,
            rec.shunt,
            Cp=em.capacitance_blocked * scale,
            gamma=em.gamma,
            stiffness=em.stiffness,
            f_cut=600.0,
        )
        n0 = rec.stability["neutral"] * len(patches)
        lam = lam[np.argsort(np.abs(lam))][n0:]  # conserved-charge poles at s = 0 (one per series capacitor)
        assert lam.real.max() < -0.1, (scale, lam[np.argmax(lam.real)])


def test_eq38_routh_rule_on_a_capacitive_host():
    """docs/stable_designs.md: on a host of capacitance C with Cc = C + Cn > 0 and Co < 0, Eq. (38) is stable
    iff Co < -Cc and Lo2 > 0. Checked on random values with the stability module's loop roots."""
    from shuntcircuit.circuits import eq38

    rng = np.random.default_rng(5)
    Chost = 1.3e-7
    for _ in range(40):
        Cn = -rng.uniform(0.5, 0.98) * Chost
        Cc = Chost + Cn
        Co = -Cc * rng.uniform(0.3, 3.0)
        Lo2 = rng.choice([-1.0, 1.0]) * 10 ** rng.uniform(-3, 0)
        sh = eq38(10 ** rng.uniform(2, 5), 10 ** rng.uniform(-1, 2), Co, Lo2, Cn)
        poles = stability.loop_poles(sh, Chost)
        nz = poles[np.abs(poles) > 1e-6 * np.max(np.abs(poles))]  # the conserved-charge pole at s = 0
        predicted = (Co < -Cc) and (Lo2 > 0)
        assert (np.max(nz.real) < 0) == predicted, (Co / Cc, Lo2)


@pytest.mark.slow
def test_cheap_proxy_verdict_agrees_with_the_full_model_on_the_candidates(benchmark_design):
    """The optimisers' inner proxy (modes up to PROXY_FCUT plus residual modes) gives the same verdict as the
    full coupled model of the final check (``SearchOptions.verify_f_cut``) on every built candidate and on designs
    just outside their bounds; the recommended design is unchanged (the fewest elements within 1 point of the
    best)."""
    rep = benchmark_design.patches[0].report  # the design job's search for P1 (six patches, modal acceptance)
    host = rep.host
    extra = {
        "parallel NC outside": C(-1.01 * host.Cp) | R(1e4),
        "series NC inside": R(100.0) + C(-0.99 * host.C_LF),
        "eq38 fit (paper)": benchmark_design.patches[0].fit.oneport,  # the job's own Eq. (38) fit
    }
    leak = benchmark_design.config.hardware.leak_values
    full = [c for c in rep.candidates if c.shunt is not None]  # verdicts of the full model (evaluate)
    full += [evaluate(host, sh, name, leak=leak) for name, sh in extra.items()]
    assert len(full) == 7
    verdicts = set()
    for c in full:
        proxy = evaluate(host, c.shunt, c.name, f_cut=PROXY_FCUT, leak=leak)
        # the proxy never rejects what the full model accepts (it cannot make the search miss a design); with a
        # DC path it can be optimistic (the constrained Eq. 38: stable on the proxy, not on the full model),
        # which the final verdict, always the full model's, catches
        assert proxy.stable or not c.stable, c.name
        if c.name != "eq38 constrained":
            assert proxy.stable == c.stable, c.name
        verdicts.add(c.stable)
    assert verdicts == {True, False}  # both kinds of verdict were exercised
    names = {c.name: c for c in full}
    # without a DC path the series NC keeps a pole at s = 0; with one against a 10 Mohm leak its lowest plate
    # modes grow: never stable (docs/hardware.md)
    assert not names["series NC + R"].stable and names["parallel NC + R"].stable
    assert not names["eq38 fit (paper)"].stable
    # with real op-amps the pole-constrained Eq. (38) design loses its drift robustness; the one designed as
    # built keeps it and is recommended (docs/stable_designs.md)
    assert not names["eq38 constrained"].recommendable
    assert names["eq38 robust as built"].recommendable
    assert rep.best.name == "eq38 robust as built"


# ------------------------------------------------------------------ designed as built (argument principle)


def test_fast_eq38_builder_is_what_realise_builds():
    from shuntcircuit.circuits import eq38, realise

    rng = np.random.default_rng(3)
    f = np.geomspace(1.0, 1e8, 400)
    for _ in range(10):
        vals = {
            "Cn": -(10 ** rng.uniform(-7.5, -6.5)),
            "Ro": 10 ** rng.uniform(2, 5),
            "Lo1": 10 ** rng.uniform(-2, 1),
            "Co": -(10 ** rng.uniform(-9, -7.3)),
            "Lo2": 10 ** rng.uniform(-4, 0),
        }
        ref = realise(eq38(**vals), A0=1e5, GBW=1e6)
        fast = _eq38_as_built(vals, A0=1e5, GBW=1e6)
        assert repr(fast) == repr(ref)
        np.testing.assert_allclose(fast.admittance(f), ref.admittance(f), rtol=1e-12)


LEAK = (math.inf, 1e7)


@pytest.fixture(scope="module")
def one_patch_plate(host):
    from shuntcircuit.stability.nyquist_matrix import plate_source_matrix

    # with a DC path the lowest plate modes matter, which the infinite plate does not have: the search holds its
    # clearance on the modal plate too (as the design job does)
    return plate_source_matrix(PLATE, [PATCH], f_cut=3000.0, Cp=host.Cp, gamma=host.gamma, stiffness=host.K)


@pytest.fixture(scope="module")
def robust(host, one_patch_plate):
    return robust_design(host, popsize=6, maxiter=25, dc_resistance=1e7 / 3, leak=LEAK, modal_source=one_patch_plate)


@pytest.mark.slow
def test_robust_design_is_stable_as_built_for_every_drift_and_op_amp(host, robust):
    from shuntcircuit.circuits import realise
    from shuntcircuit.stability.nyquist import nyquist_check

    chk = as_built_check(host, robust, leak=LEAK)
    assert chk.stable and set(chk.leaks) == set(LEAK)
    lo, hi = chk.drift_range
    assert lo < -0.05 - StabilityOptions.drift_margin and hi > 0.05 + StabilityOptions.drift_margin
    # independent of the crossing formula: the winding number of the drifted loop itself (source capacitance
    # scaled), inside the interval for every op-amp model, and just outside the reported bound
    src = host.nyquist_source()
    for (A0, GBW), r_leak, res in zip(chk.models, chk.leaks, chk.results, strict=True):
        built = with_leak(realise(robust) if A0 is None else realise(robust, A0=A0, GBW=GBW), r_leak)
        for delta in (-0.05, -0.025, 0.025, 0.05):

            def drifted(f, d=delta):
                return src(f) + 2j * np.pi * np.asarray(f) * d * host.Cp

            assert nyquist_check(drifted, built, 1e9, Cp=host.Cp * (1 + delta)).status == "stable"
        for bound in res.drift_range:
            if np.isfinite(bound) and abs(bound) < 0.5:

                def outside(f, d=bound * 1.02):
                    return src(f) + 2j * np.pi * np.asarray(f) * d * host.Cp

                r = nyquist_check(outside, built, 1e9, Cp=host.Cp * (1 + bound * 1.02))
                assert r.n_rhp_zeros > 0
    # ideal op-amps on the coupled modal plate (state space, another model of the host) at Cp -5 %, 0, +5 %
    st = stability_margin(host, robust, f_cut=400.0, leak=LEAK)
    assert st["max_re"] < -DEFAULT_MARGIN


@pytest.mark.slow
def test_robust_design_beats_the_nc_shunts_and_is_reproducible(host, robust, one_patch_plate):
    rob = evaluate(host, robust, "robust", f_cut=300.0, leak=LEAK)
    par = evaluate(host, parallel_nc_design(host), "parallel", f_cut=300.0, leak=LEAK)
    assert rob.recommendable and par.recommendable
    assert rob.as_built.fraction > par.as_built.fraction + 0.15
    again = robust_design(
        host,
        popsize=6,
        maxiter=25,
        seed=np.random.default_rng(0),
        dc_resistance=1e7 / 3,
        leak=LEAK,
        modal_source=one_patch_plate,
    )
    assert again.values() == robust.values()  # same seed, same design
    with pytest.raises(ValueError, match="clearance"):
        robust_design(host, clearance=0.001, margin=0.002)
    with pytest.raises(ValueError, match="popsize must be an integer >= 1; got 0"):
        robust_design(host, popsize=0)


def test_modal_as_built_check_agrees_with_the_state_space_on_two_patches():
    # same modal basis (modes to 400 Hz + residual) in both: the drift bound of the matrix argument principle
    # against the eigenvalues of the coupled state space just inside and just outside it
    from shuntcircuit.circuits import realise

    patches = [PATCH, Patch(PatchGeometry(0.9, 0.67, 0.05), 0.2e-3)]
    em = PATCH.electromechanics(PLATE)
    sh = R(100.0) + C(-1.02 * PATCH.capacitance_bonded(PLATE))  # series NC: the DC bound is the upper drift
    chk = modal_as_built_check(PLATE, patches, sh, f_cut=400.0, spread=1.0)
    assert len(chk.results) == 1
    lo, hi = chk.drift_range
    assert 0.0 < hi < 0.1
    model = coupled.LoopModel(PLATE, patches, f_cut=400.0)
    built = realise(sh, A0=OpampOptions.A0, GBW=OpampOptions.GBW)
    real = model.realise([built, built])

    def growing(delta):
        lam = model.poles(real, Cp=em.capacitance_blocked * (1 + delta))
        lam = lam[np.argsort(np.abs(lam))][2:]  # one conserved-charge pole at 0 per series capacitor
        return int(np.sum(lam.real > 1e-6 * np.abs(lam).max()))

    assert growing(0.0) == 0 and growing(0.99 * hi) == 0 and growing(1.01 * hi) > 0
    assert not chk.stable  # +/-5 % is outside the range of this shunt


@pytest.mark.slow
def test_as_built_robustness_example_runs(benchmark_design, capsys):
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "examples" / "as_built_robustness.py"
    spec = importlib.util.spec_from_file_location("as_built_robustness", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    args = ["--members", "1", "--draws", "3", "--tol", "0.001", "--netlists", str(benchmark_design.netlist_dir)]
    assert mod.main(args) == 0
    out = capsys.readouterr().out
    # the plate scatter: the member's drift range and the count (a study, not a requirement)
    assert re.search(r"member  0: .* drift [+-]\d\.\d{4} \.\. ", out) and "cover +/-5 %: " in out
    # a 0.1 % tolerance is well inside the recommended design's drift margin (>= 0.2 % by construction)
    assert "3 of 3 draws stable" in out


def test_required_damping_never_exceeds_the_plates_own():
    # closed form: the bare plate's fundamental decays at (eta/2) Omega_11; requirements are capped at 40 %
    import math

    assert required_damping(host_model(PLATE, PATCH, n_points=50)) == (0.005, 0.1)
    light = Plate(1.2, 1.0, 1.5e-3, 70e9, 0.33, 2700.0, 0.004)
    h = host_model(light, PATCH, (light.frequency_at_mof(2.0), 3000.0), n_points=50)
    D = 70e9 * 1.5e-3**3 / (12 * (1 - 0.33**2))
    w11 = math.pi**2 * math.sqrt(D / (2700.0 * 1.5e-3)) * (1 / 1.2**2 + 1)
    z, m = required_damping(h)
    assert z == pytest.approx(0.4 * 0.002) and m == pytest.approx(0.4 * 0.002 * w11)


@pytest.mark.slow
def test_robust_design_with_the_modal_plate_in_its_constraint_passes_the_modal_check(host):
    # two patches on a modal plate (modes to 3 kHz): the design searched with it passes the exact check there
    from shuntcircuit.stability.nyquist_matrix import plate_source_matrix

    pats = [PATCH, Patch(PatchGeometry(0.9, 0.67, 0.05), 0.2e-3)]
    Ys = plate_source_matrix(PLATE, pats, f_cut=3000.0)
    sh = robust_design(host, popsize=6, maxiter=15, modal_source=Ys)
    chk = modal_as_built_check(PLATE, None, sh, source=Ys)
    assert chk.stable and "2 patches" in chk.host
    assert as_built_check(host, sh).stable
    with pytest.raises(ValueError, match="blocked capacitance"):
        robust_design(host, modal_source=plate_source_matrix(PLATE, pats, f_cut=500.0, Cp=1e-7))


@pytest.mark.slow
def test_a_candidate_that_could_not_be_checked_is_reported_never_recommended_nor_printed_as_nan(monkeypatch):
    # the "eq38 robust" candidate used to vanish behind a NaN (printed "-inf inf nan nan%", or rejected with
    # "drift range +nan .. +nan"); a check that meets a NaN now raises, and the report says "not checked: why"
    ser = parallel_nc_design(host_model(PLATE, PATCH, n_points=300))
    monkeypatch.setattr(selection, "robust_design", lambda host, **kw: ser)  # a stable design, instantly

    def nan_check(shunt):
        raise FloatingPointError("nyquist_check_multi: H is not finite at 1234 Hz")

    opts = SearchOptions(include=("parallel-nc", "eq38-robust"), verify_f_cut=400.0, clearance_steps=(0.002,))
    rep = recommend_design(PLATE, PATCH, search=opts, n_points=300, accept=nan_check)
    names = {c.name: c for c in rep.candidates}
    rob = names["eq38 robust as built"]
    assert rob.shunt is not None and "1234 Hz" in rob.not_checked and not rob.recommendable
    assert rep.best is not None and rep.best.name == "parallel NC + R"  # the same shunt, checked
    text = rep.summary()
    assert "not checked: the caller's check failed on a NaN" in text
    assert re.search(r"\bnan\b", text) is None  # a float NaN prints as "nan"
    assert rob.to_dict()["not_checked"] == rob.not_checked and rob.to_dict()["recommendable"] is False

    # the search itself meets a NaN: no design, reported as not checked (not as "not built", not dropped)
    def nan_search(host, **kw):
        raise FloatingPointError("nyquist_check: H (normalised loop function) is not finite at 99 Hz")

    monkeypatch.setattr(selection, "robust_design", nan_search)
    rep = recommend_design(PLATE, PATCH, search=opts, n_points=300)
    rob = {c.name: c for c in rep.candidates}["eq38 robust as built"]
    assert rob.shunt is None and rob.notes.startswith("not checked: the search could not verify")
    line = next(x for x in rep.summary().splitlines() if x.startswith("eq38 robust as built"))
    assert "99 Hz" in line and re.search(r"\b(nan|inf)\b", line) is None

    # the as-built check of a candidate meets a NaN: the candidate stays, marked, and is not recommended
    def nan_as_built(host, shunt, **kw):
        raise FloatingPointError("nyquist_check: Y_s + Y_sh is not finite at 5 Hz")

    monkeypatch.setattr(candidates, "as_built_check", nan_as_built)
    c = evaluate(host_model(PLATE, PATCH, n_points=300), ser, "series", f_cut=300.0)
    assert c.stable and c.as_built is None and "5 Hz" in c.not_checked and not c.recommendable


def test_a_small_stiff_plate_gets_a_proxy_model_with_its_fundamental():
    # 0.4 x 0.3 x 3 mm aluminium: f_11 = (pi / 2) sqrt(D / rho h) (1 / Lx^2 + 1 / Ly^2) = 127 Hz (closed form),
    # above the search's 100 Hz proxy cut-off, where the modal basis used to refuse to be built
    import math

    small = Plate(0.4, 0.3, 3e-3, 70e9, 0.33, 2700.0, 0.04)
    D = 70e9 * 3e-3**3 / (12 * (1 - 0.33**2))
    f11 = math.pi / 2 * math.sqrt(D / (2700.0 * 3e-3)) * (1 / 0.4**2 + 1 / 0.3**2)
    assert f11 > PROXY_FCUT
    patch = Patch(PatchGeometry(0.1, 0.1, 0.0167), 0.2e-3)
    h = host_model(small, patch, (4000.0, 12000.0), n_points=50)
    st = stability_margin(h, parallel_nc_design(h), f_cut=PROXY_FCUT)
    assert st["max_re"] < 0
    model = h.loop_model(PROXY_FCUT)
    assert model.basis.n_plate == 1 and model.basis.omega[0] == pytest.approx(2 * math.pi * f11, rel=1e-12)
    assert h.loop_model(400.0).basis.f_cut == 400.0  # above the fundamental: unchanged
