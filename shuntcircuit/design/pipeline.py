"""The main job: plate and patches in, verified shunt designs out.

``run_design(config)`` does the whole chain for every patch::

    plate + MOF band -> Y_L (mobility) -> Eq. (22) target (target) -> Eq. (38) fit (fitting)
      -> stability verdict of the fit, blocked and coupled to the modal plate (stability, coupled)
      -> a stable recommended design when the fit is unstable (designs)
      -> netlists, nic and passive forms (netlist) -> ngspice AC sweep vs the symbolic model (spice)

It returns a :class:`DesignResult` (numbers, verdicts, paths); :mod:`shuntcircuit.design.report` turns that into
tables, JSON and figures. Computation here never imports plotting. SI units throughout.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from shuntcircuit.config import DesignConfig


class BandBelowMOFWarning(UserWarning):
    """The fit band starts below f(MOF = 2), where the plate is not yet non-deterministic."""


@dataclass(frozen=True)
class ShuntChoice:
    """One shunt for one patch with its evidence and figures of merit over the fit band.

    ``verdict``: :class:`shuntcircuit.stability.assess.Verdict` of the blocked electrical loop (the plate-coupled
    verdict of the whole plate is :attr:`DesignResult.coupled_fitted` / ``coupled_recommended``);
    ``rms_relative_error``: against the Eq. (22) target; ``efficiency``: band mean of the absorbed-power
    efficiency (1 at the Eq. 22 optimum); ``fraction``: band-averaged E0/Ec in dB with all patches so shunted
    over the Eq. (6) value in dB.
    """

    label: str
    oneport: object
    verdict: object
    rms_relative_error: float
    efficiency: float
    fraction: float
    realised: object | None = None  # the NIC realisation with the single-pole op-amp model (config opamp)
    realised_verdict: object | None = None  # blocked loop of ``realised`` on the patch
    as_built: object | None = None  # designs.AsBuiltCheck: argument principle, op-amp models, drift range

    @property
    def stable(self) -> bool:
        return bool(self.verdict.stable)


@dataclass(frozen=True)
class PatchDesign:
    """Result for one patch: target, paper-style fit, verdicts, recommended stable shunt, netlists, ngspice."""

    name: str
    patch: object
    Cp: float
    Z_target: np.ndarray
    fit: object
    fitted: ShuntChoice
    recommended: ShuntChoice | None
    report: object | None = None  # shuntcircuit.design.search.DesignReport (all candidates), if searched
    netlists: dict = field(default_factory=dict)
    spice_vs_model: dict = field(default_factory=dict)  # key -> max |Z_spice - Z_model| / |Z_model|
    spice_vs_target: dict = field(default_factory=dict)  # key -> RMS |Z_spice - Z_target| / |Z_target|, fit band


@dataclass(frozen=True)
class DesignResult:
    """Everything :func:`run_design` found; see :mod:`shuntcircuit.design.report` for tables, JSON and figures."""

    config: DesignConfig
    f: np.ndarray
    f_mof2: float
    fit_band: tuple[float, float]
    patches: tuple[PatchDesign, ...]
    coupled_fitted: object | None
    coupled_recommended: tuple = ()  # verdicts of all patches on the plate at Cp (1 + d), d in drifts
    timings: dict = field(default_factory=dict)
    netlist_dir: Path | None = None
    rejected: tuple[str, ...] = ()  # stable-with-ideal-op-amps candidates that failed as built, and why
    modal_recommended: object | None = None  # designs.AsBuiltCheck: all patches on the modal plate, as built
    drifts: tuple = (0.0, -0.05, 0.05)  # the relative Cp drifts of coupled_recommended (config [stability] drift)
    decay_recommended: object | None = None  # nyquist_multi.DecayMarginResult: as built, modal plate, nominal

    @property
    def fit_mask(self) -> np.ndarray:
        return (self.f >= self.fit_band[0]) & (self.f <= self.fit_band[1])


DRIFTS = (0.0, -0.05, 0.05)  # relative Cp drifts the recommended set must survive on the coupled plate


def _progress_default(msg: str) -> None:
    import sys

    print(msg, file=sys.stderr, flush=True)


def fit_band_start(config: DesignConfig) -> float:
    """Start (Hz) of the fit band: f(MOF = 2) or the configured frequency (warns below f(MOF = 2))."""
    f_mof2 = config.plate.frequency_at_mof(2.0)
    if config.band.fit_from == "mof2":
        return max(f_mof2, config.band.f_min)
    f0 = float(config.band.fit_from)
    if f0 < f_mof2:
        warnings.warn(
            f"band.fit_from = {f0:g} Hz is below f(MOF=2) = {f_mof2:.1f} Hz: the plate is not yet "
            "non-deterministic there and the infinite-plate target is not its mean response",
            BandBelowMOFWarning, stacklevel=2,
        )
    return f0


def run_design(config: DesignConfig, netlist_dir: str | Path | None = None, *, spice: bool = True,
               recommend: bool = True, progress: Callable[[str], None] | None = _progress_default) -> DesignResult:
    """Run the whole design chain for ``config``.

    Parameters
    ----------
    config : DesignConfig
        From :func:`shuntcircuit.config.load_config` or :func:`~shuntcircuit.config.benchmark_config`.
    netlist_dir : path, optional
        Netlists go to ``netlist_dir/<design name>/``; None writes none (and skips the ngspice check).
    spice : bool
        Run the ngspice AC sweep of every written netlist against its symbolic model.
    recommend : bool
        Search stable alternatives (:func:`shuntcircuit.design.search.recommend_design`). Patches with the same
        size, thickness and material share one search when the target is the (position-independent)
        infinite-plate one; every recommendation is then verified with all patches on the coupled plate.
    progress : callable or None
        Called with one line per stage (default: print to stderr).
    """
    from shuntcircuit.stability import assess as stability
    from shuntcircuit.transducer import target
    from shuntcircuit.circuits import realise
    from shuntcircuit.circuits.fitting import default_cn, fit_eq38

    say = progress or (lambda _m: None)
    timings: dict[str, float] = {}
    t_all = time.perf_counter()
    t0 = [t_all]

    def lap(name):
        now = time.perf_counter()
        timings[name] = now - t0[0]
        t0[0] = now

    plate = config.plate
    f = np.geomspace(config.band.f_min, config.band.f_max, config.band.points)
    f_mof2 = plate.frequency_at_mof(2.0)
    band = (fit_band_start(config), config.band.f_max)
    mask = (f >= band[0]) & (f <= band[1])
    patches = config.piezo_patches()
    names = [s.name for s in config.patches]
    N = len(patches)
    say(f"[design {config.name}] plate {plate.Lx} x {plate.Ly} x {plate.h} m, f(MOF=2) = {f_mof2:.1f} Hz; "
        f"fit band {band[0]:.1f}-{band[1]:.0f} Hz; {N} patches")

    mob_opts = None
    if config.fit.target == "ensemble":
        mob_opts = {"n": config.ensemble.n, "seed": config.ensemble.seed,
                    "randomisation": config.ensemble.randomisation}
    Cps = [target.blocked_capacitance(plate, p) for p in patches]
    targets = [target.optimal_shunt_impedance(plate, p, f, mobility=config.fit.target, mobility_options=mob_opts)
               for p in patches]
    say(f"  targets: Eq. (22) from the {config.fit.target}-plate Y_L; Cp = {Cps[0] * 1e9:.2f} nF")
    lap("targets")

    fits = []
    for name, Zt, Cp in zip(names, targets, Cps, strict=True):
        fits.append(fit_eq38(f[mask], Zt[mask], default_cn(Cp, config.fit.cn_margin), signs=config.fit.signs))
        say(f"  fit {name}: Eq. (38) RMS relative error {fits[-1].rms_relative_error:.2%}")
    lap("fits")

    # per patch, the blocked electrical loop (two methods); the plate-coupled check then runs once with
    # every patch and its shunt on the modal plate: the configuration that would be built
    fitted = []
    for name, p, res, Cp, Zt in zip(names, patches, fits, Cps, targets, strict=True):
        fitted.append(_choice("eq38 fit (paper method)", res.oneport, stability.assess(res.oneport, Cp),
                              plate, p, f[mask], Zt[mask], N, band))
        say(f"  stability {name}: blocked loop {fitted[-1].verdict.status} "
            f"(max Re(s) {fitted[-1].verdict.margin:+.3g} 1/s)")
    coupled_fitted = stability.assess([r.oneport for r in fits], Cps[0], plate=plate, patches=patches)
    say(f"  stability, all fitted shunts on the coupled plate: {coupled_fitted.status} "
        f"(max Re(s) {coupled_fitted.margin:+.3g} 1/s)")
    lap("stability")

    recs: list[ShuntChoice | None] = [None] * N
    reports: list = [None] * N
    coupled_rec: tuple = ()
    modal_rec = decay_rec = None
    drifts = (0.0, -config.stability.drift, config.stability.drift)
    rejected: list[str] = []
    if recommend:
        from shuntcircuit.design.search import DEFAULT_MARGIN, MODAL_FCUT, PLATE_SHARE, modal_as_built_check, recommend_design
        from shuntcircuit.stability.nyquist_matrix import decay_margin_check, plate_source_matrix

        opamp = {"A0": config.opamp.A0, "GBW": config.opamp.GBW, "spread": config.stability.gbw_spread,
                 "drift": config.stability.drift, "margin": config.stability.drift_margin}
        Ys_modal = plate_source_matrix(plate, patches, f_cut=MODAL_FCUT)
        keys = [(p.geometry.a, p.geometry.b, p.thickness, p.material) if config.fit.target == "infinite" else i
                for i, p in enumerate(patches)]

        modal_cache: dict = {}

        def modal_check(shunts):
            key = repr([repr(sh) for sh in shunts])
            if key not in modal_cache:
                modal_cache[key] = modal_as_built_check(plate, patches, list(shunts), source=Ys_modal, **opamp)
            return modal_cache[key]

        def accept(sh):  # one design for every patch: judge it with all of them on the modal plate
            chk = modal_check([sh] * len(patches))
            lo, hi = chk.drift_range
            say(f"    Eq. (38) designed as built, all patches on the modal plate (modes to {MODAL_FCUT:g} Hz): "
                f"{'stable' if chk.stable else 'refused'} for Cp drift {lo:+.4f} .. {hi:+.4f}")
            return chk.stable

        shared: dict = {}
        for i, (name, p) in enumerate(zip(names, patches, strict=True)):
            key = keys[i]
            if key not in shared:
                say(f"  searching stable designs for {name} (series/parallel NC + R, pole-constrained Eq. 38, "
                    "Eq. 38 designed as built) ...")
                one = len(set(keys)) == 1  # one design for every patch: search and judge it with all of them
                shared[key] = recommend_design(plate, p, band, n_patches=N, eq38_continuation=1, **opamp,
                                               accept=accept if one else None,
                                               modal_source=Ys_modal if one else None)
            reports[i] = shared[key]
        # candidates stable with ideal op-amps on the one-patch coupled plate and as built (argument principle,
        # op-amp models, whole drift interval), best first; the first rank whose shunts also pass with all
        # patches on the coupled plate (ideal op-amps, Cp +/- drift) and in the blocked loop as built wins
        ranked = [sorted((c for c in r.candidates if c.recommendable), key=lambda c: -c.fraction) for r in reports]
        seen_reports: list = []
        for r in reports:
            if any(r is q for q in seen_reports):
                continue
            seen_reports.append(r)
            for c in r.candidates:
                if c.stable and c.shunt is not None and not c.recommendable and c.as_built is not None:
                    lo, hi = c.as_built.drift_range
                    rejected.append(f"{c.name} ({c.fraction:.0%} of the Eq. (6) reduction): stable with ideal op-amps "
                                    f"but as built (single-pole op-amps, GBW x/ {config.stability.gbw_spread:g}) "
                                    f"stable only for Cp drift {lo:+.4f} .. {hi:+.4f}, not +/-{c.as_built.drift:.0%}")
        for k in range(max((len(r) for r in ranked), default=0)):
            if any(not r for r in ranked):
                break
            pick = [r[min(k, len(r) - 1)] for r in ranked]
            trial = []
            for c, p, Cp, Zt in zip(pick, patches, Cps, targets, strict=True):
                built = realise(c.shunt, A0=config.opamp.A0, GBW=config.opamp.GBW)
                trial.append(replace(_choice(c.name, c.shunt, stability.assess(c.shunt, Cp), plate, p, f[mask],
                                             Zt[mask], N, band),
                                     realised=built, realised_verdict=stability.assess(built, Cp),
                                     as_built=c.as_built))
            # the modal state space with one residual mode per patch misrepresents the plate above its cut-off,
            # where NICs on real op-amps act (docs/stable_designs.md): all patches on it with ideal op-amps;
            # the as-built loop was judged by the argument principle (Candidate.as_built)
            checks = tuple(
                stability.assess([t.oneport for t in trial], Cps[0], plate=plate, patches=patches,
                                 coupled_kwargs={"Cp": [c * (1 + d) for c in Cps]})
                for d in drifts)
            modal = modal_check([t.oneport for t in trial])
            # decay-rate margin of the loop as built (nominal op-amps and Cp), all patches on the modal plate
            # (below the plate's own slowest modal decay, which bounds what any shunt can reach)
            sigma = min(DEFAULT_MARGIN, PLATE_SHARE * Ys_modal.slowest_decay)
            decay = decay_margin_check(Ys_modal, [t.realised for t in trial], sigma, 1e9, n_points=2000) \
                if modal.stable else None
            ok = (all(v.stable for v in checks) and all(t.stable and t.realised_verdict.stable for t in trial)
                  and modal.stable and decay is not None and decay.stable)
            lo, hi = modal.drift_range
            say(f"  all patches on the coupled plate (ideal op-amps), {pick[0].name} ({pick[0].fraction:.0%} of "
                f"Eq. 6), Cp drift {', '.join(f'{d:+.0%}' for d in drifts)}: " + ", ".join(v.status for v in checks)
                + "; as built, blocked loop: " + ", ".join(t.realised_verdict.status for t in trial)
                + f"; as built, all patches on the modal plate: drift range {lo:+.4f} .. {hi:+.4f}"
                + ("" if decay is None else f", every mode decays faster than {decay.sigma:.3g} 1/s: "
                   f"{'yes' if decay.stable else 'NO'}"))
            if ok:
                recs, coupled_rec, modal_rec, decay_rec = trial, checks, modal, decay
                break
            worst = max(checks, key=lambda v: v.margin)
            rejected.append(f"{pick[0].name} ({pick[0].fraction:.0%} of the Eq. (6) reduction): with all patches, "
                            f"coupled plate (ideal op-amps) max Re(s) {worst.margin:+.4g} 1/s; modal plate as "
                            f"built drift range {lo:+.4f} .. {hi:+.4f}; blocked loop as built: "
                            + ", ".join(t.realised_verdict.status for t in trial))
        for name, r in zip(names, recs, strict=True):
            say(f"  recommended {name}: " + (f"{r.label}, {r.fraction:.0%} of the Eq. (6) reduction (dB)"
                                              if r else "NONE (no design passed every stability check)"))
    lap("recommend")

    netlists: list[dict] = [{} for _ in patches]
    out_dir = None
    if netlist_dir is not None:
        out_dir = Path(netlist_dir) / config.name
        out_dir.mkdir(parents=True, exist_ok=True)
        for i, name in enumerate(names):
            netlists[i] = _write_patch_netlists(out_dir, name, fitted[i], recs[i], coupled_fitted, config,
                                                modal_rec)
    lap("netlists")

    agreement: list[dict] = [{} for _ in patches]
    vs_target: list[dict] = [{} for _ in patches]
    if netlist_dir is not None and spice:
        from shuntcircuit.spice.runner import ac_impedance

        for i, name in enumerate(names):
            for key, (path, subckt, oneport) in netlists[i].items():
                Zs = ac_impedance(path, subckt, f)
                Zm = oneport.impedance(f)
                agreement[i][key] = float(np.max(np.abs(Zs - Zm) / np.abs(Zm)))
                Zt = targets[i][mask]
                vs_target[i][key] = float(np.sqrt(np.mean(np.abs(Zs[mask] - Zt) ** 2 / np.abs(Zt) ** 2)))
            say(f"  ngspice {name}: {len(agreement[i])} netlists, max |Z_spice - Z_model| / |Z_model| = "
                f"{max(agreement[i].values()):.1e}; RMS |Z_spice - Z_target| / |Z_target| over the band: "
                + ", ".join(f"{k} {x:.1%}" for k, x in vs_target[i].items()))
    lap("ngspice")

    designs = tuple(
        PatchDesign(name, p, Cp, Zt, res, fc, rc, rep, {k: v[0] for k, v in nl.items()}, ag, vt)
        for name, p, Cp, Zt, res, fc, rc, rep, nl, ag, vt in zip(
            names, patches, Cps, targets, fits, fitted, recs, reports, netlists, agreement, vs_target, strict=True)
    )
    timings["total"] = time.perf_counter() - t_all
    return DesignResult(config, f, f_mof2, band, designs, coupled_fitted, coupled_rec, timings, out_dir,
                        tuple(rejected), modal_rec, drifts, decay_rec)


# ---------------------------------------------------------------------------------------------------------
BAND_POINTS = 600  # linear grid for band averages (as shuntcircuit.design.search), so both report the same numbers


def _choice(label, oneport, verdict, plate, patch, f, Zt, n_patches, band) -> ShuntChoice:
    from shuntcircuit.transducer import target
    from shuntcircuit.circuits.fitting import relative_error

    rms = float(np.sqrt(np.mean(relative_error(oneport.impedance(f), Zt) ** 2)))
    # band averages of power and dB on a linear grid: every hertz of the band counts the same
    f = np.linspace(band[0], band[1], BAND_POINTS)
    eff = target.shunt_efficiency(plate, patch, f, oneport)
    x = n_patches / (2 * np.pi * plate.modal_overlap(f))
    # an active shunt can feed power (eff < 0): clip before the log
    got = np.mean(10 * np.log10(np.maximum(1 + eff * x, 1e-6)))
    return ShuntChoice(label, oneport, verdict, rms, float(np.mean(eff)), float(got / np.mean(10 * np.log10(1 + x))))


def _drift_text(choice) -> str:
    if choice.as_built is None:
        return "(not checked)"
    lo, hi = choice.as_built.drift_range
    return f"({lo:+.2%}, {hi:+.2%})"


def _write_patch_netlists(out_dir: Path, name: str, fitted: ShuntChoice, rec: ShuntChoice | None,
                          coupled_fitted, config: DesignConfig, modal=None) -> dict:
    """Write the fitted design (labelled when unstable) and the recommended one.

    Returns key -> (path, subckt name, one-port)."""
    from shuntcircuit.spice.writer import write_netlist

    out = {}
    opamp = config.opamp.model
    gen = f"shuntcircuit design ({config.source})"
    ok = fitted.stable and coupled_fitted.stable
    status = ("STABLE" if ok else f"NOT STABLE (blocked loop: {fitted.verdict.status}, coupled plate: "
              f"{coupled_fitted.status}) - FOR STUDY ONLY, DO NOT BUILD")
    jobs = [("fit", fitted, f"{name}_fit", f"Eq. (38) least-squares fit (paper method). Stability: {status}")]
    d = 100 * config.stability.drift
    if rec is not None:
        jobs.append(("recommended", rec, name,
                     f"Recommended stable design: {rec.label}; all patches on the coupled plate, ideal op-amps: "
                     f"stable at Cp -{d:g} %, 0, +{d:g} %; as built with NICs (ideal, and single-pole op-amps A0 "
                     f"{config.opamp.A0:g}, GBW {config.opamp.GBW:g} Hz x/ {config.stability.gbw_spread:g}): "
                     f"stable for every Cp drift in "
                     f"{_drift_text(rec)} (argument principle, infinite plate)"
                     + ("" if modal is None else
                        f" and {'({:+.2%}, {:+.2%})'.format(*modal.drift_range)} with all patches on the modal plate")
                     + f"; blocked-loop max Re(s) {rec.realised_verdict.margin:.4g} 1/s"))
    for key, choice, sub, note in jobs:
        for form in ("nic", "passive"):
            suffix = "" if form == "nic" else "_passive"
            kw = {"A0": config.opamp.A0, "GBW": config.opamp.GBW} if (form == "nic" and opamp == "single-pole") \
                else {}
            path = write_netlist(choice.oneport, out_dir / f"{sub}{suffix}.cir", sub, form=form,
                                 opamp=opamp if form == "nic" else "ideal", generator=gen, note=note, **kw)
            out[f"{key}_{form}"] = (path, f"SHUNT_{sub}", choice.oneport)
    return out
