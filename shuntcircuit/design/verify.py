"""Stage 4 of the design job: the candidate search per patch and the verification of the ranked candidates
as the set that would be built, all patches on the coupled and the modal plate, under every model variant.
SI units throughout.
"""

from __future__ import annotations

from dataclasses import replace

from shuntcircuit.config import DesignConfig
from shuntcircuit.design.results import Recommendation, Rejection, Targets, _names_text, _quiet
from shuntcircuit.design.targets import _choice
from shuntcircuit.stability.nyquist import format_drift_range


class _ModalChecks:
    """The as-built check with all patches on the modal plate (exact drift range), built once per job and
    memoised per shunt set: the search's acceptance and the final verification ask the same question. With
    model variants (``variants``: name and patch values), :meth:`spread` asks it under each, and
    :meth:`accept` needs every one."""

    def __init__(self, config: DesignConfig, patches, say, values: dict | None = None, names=None, variants=()):
        from shuntcircuit.stability.as_built import modal_cutoff
        from shuntcircuit.stability.nyquist_matrix import plate_source_matrix

        self.config, self.patches, self.say = config, list(patches), say
        self.names = None if names is None else list(names)
        self.f_cut = modal_cutoff(config.opamp.GBW * config.stability.gbw_spread)
        # the electromechanics the job computed (measured capacitances included), not recomputed
        self.source = plate_source_matrix(
            config.plate, self.patches, f_cut=self.f_cut, **(values or {}), **config.modal_source_options()
        )
        # one basis for all variants: only the patches' values differ
        self.variant_sources = {
            name: plate_source_matrix(
                config.plate, self.patches, f_cut=None, basis=self.source.basis, **vals, **self.source.options
            )
            for name, vals in variants
        }
        self._memo: dict = {}
        self.refusals: list[str] = []  # why accept() refused, one line per refused design

    def __call__(self, shunts, variant: str | None = None):
        from shuntcircuit.stability.as_built import modal_as_built_check

        key = (variant, repr([repr(sh) for sh in shunts]))
        if key not in self._memo:
            src = self.source if variant is None else self.variant_sources[variant]
            self._memo[key] = modal_as_built_check(
                self.config.plate, None, list(shunts), source=src, **_as_built_options(self.config)
            )
        return self._memo[key]

    def stable_default(self, shunt) -> bool:
        """One design for every patch, the default model only (memoised; :meth:`accept` adds the variants).

        Parameters
        ----------
        shunt : OnePort

        Returns
        -------
        bool
        """
        return self([shunt] * len(self.patches)).stable

    def spread(self, shunts, stop: bool = False) -> dict:
        """The check under every other model variant: name -> AsBuiltCheck (``stop``: up to the first failure).

        Parameters
        ----------
        shunts : sequence of OnePort
            One per patch (ideal values).
        stop : bool
            Stop at the first variant that fails.

        Returns
        -------
        dict
        """
        out = {}
        for name in self.variant_sources:
            out[name] = self(shunts, name)
            if stop and not out[name].stable:
                break
        return out

    def accept(self, shunt) -> bool:
        """One design for every patch: judge it with all of them on the modal plate, under every model variant."""
        shunts = [shunt] * len(self.patches)
        chk = self(shunts)
        bad = None
        if chk.stable:
            bad = next(((n, c) for n, c in self.spread(shunts, stop=True).items() if not c.stable), None)
        ok = chk.stable and bad is None
        verdict = "stable" if chk.stable else f"refused ({chk.status}"
        verdict += "" if chk.stable else (": " + "; ".join(chk.undecided) + ")" if chk.undecided else ")")
        if bad is not None:
            verdict += f", but under the model variant {bad[0]}: {bad[1].status}, drift range " + format_drift_range(
                bad[1].drift_range, percent=True
            )
        self.say(
            f"    Eq. (38) designed as built, all patches on the modal plate (modes to {self.f_cut:g} Hz): "
            f"{verdict}; Cp drift range {format_drift_range(chk.drift_range, percent=True)}"
            + (f"; {len(self.variant_sources)} model variants: all stable" if ok and self.variant_sources else "")
        )
        if not chk.stable:
            self.refusals.append(_modal_failure(chk) + self.culprits(shunts, chk, self.names))
        elif bad is not None:
            self.refusals.append(f"model variant {bad[0]}: " + _modal_failure(bad[1]))
        return ok

    def culprits(self, shunts, chk, names=None) -> str:
        """Which patches' shunts fail the requirement alone (the others open) on the modal plate, at the first
        op-amp model and leak for which the all-patches check failed; "" when the check passed."""
        from shuntcircuit.circuits import realise
        from shuntcircuit.circuits.topologies import with_leak
        from shuntcircuit.stability.nyquist_matrix import nyquist_check_multi

        bad = [
            (m, lk)
            for m, lk, r in zip(chk.models, chk.leaks, chk.results, strict=True)
            if not (
                r.stable
                and r.drift_range is not None
                and r.drift_range[0] < -chk.drift - chk.margin
                and r.drift_range[1] > chk.drift + chk.margin
            )
        ]
        if not bad:
            return ""
        (a0, gbw), lk = bad[0]
        names = list(names) if names is not None else [f"patch {i + 1}" for i in range(len(shunts))]
        alone = []
        for k, sh in enumerate(shunts):
            built = [None] * len(shunts)
            built[k] = with_leak(realise(sh) if a0 is None else realise(sh, A0=a0, GBW=gbw), lk)
            r = nyquist_check_multi(self.source, built, 1e9)
            need = chk.drift + chk.margin
            if not (r.stable and r.drift_range is not None and r.drift_range[0] < -need and r.drift_range[1] > need):
                alone.append(names[k])
        model = "ideal" if a0 is None else f"A0 {a0:g}, GBW {gbw:g} Hz"
        if alone:
            return f"; failing alone (others open; op-amp {model}, leak {lk:g} ohm): {_names_text(alone)}"
        return f"; no patch fails alone (op-amp {model}, leak {lk:g} ohm): the failure comes from their coupling"


def _as_built_options(config: DesignConfig) -> dict:
    return {
        "A0": config.opamp.A0,
        "GBW": config.opamp.GBW,
        "spread": config.stability.gbw_spread,
        "drift": config.stability.required_drift,
        "margin": config.stability.drift_margin,
        "leak": config.hardware.leak_values,
    }


def search_designs(
    config: DesignConfig, targets: Targets, modal: _ModalChecks | None = None, say=None, fits=None
) -> tuple:
    """Stage 4a: the candidate search (:func:`shuntcircuit.design.selection.recommend_design`) per patch.

    Patches with the same size, thickness and material share one search when the target is the
    (position-independent) infinite-plate one; one design for every patch is searched and accepted with all
    of them on the modal plate.

    Parameters
    ----------
    config : DesignConfig
        Plate and the ``stability``, ``opamp`` and ``search`` options.
    targets : Targets
        From :func:`compute_targets`.
    modal : _ModalChecks, optional
        The memoised modal-plate as-built check (built here when None).
    say : callable, optional
        Called with one progress line per step; None is silent.
    fits : sequence of FitResult, optional
        The job's Eq. (38) fits (:func:`fit_targets`), the constrained search's start; None fits again.

    Returns
    -------
    tuple of shuntcircuit.design.selection.DesignReport
        One per patch (shared searches are the same object).
    """
    from shuntcircuit.design.selection import recommend_design

    say = say or _quiet
    modal = modal or _ModalChecks(
        config, targets.patches, say, targets.patch_values(), targets.names, targets.variant_values()
    )
    keys = [
        (p.geometry.a, p.geometry.b, p.thickness, p.material) if config.fit.target == "infinite" else i
        for i, p in enumerate(targets.patches)
    ]
    one = len(set(keys)) == 1
    shared: dict = {}
    reports = []
    for i, (key, name, p) in enumerate(zip(keys, targets.names, targets.patches, strict=True)):
        if key not in shared:
            say(
                f"  searching stable designs for {name} (series/parallel NC + R, pole-constrained Eq. 38, "
                "Eq. 38 designed as built) ..."
            )
            shared[key] = recommend_design(
                config.plate,
                p,
                targets.band,
                n_patches=len(targets.patches),
                Cp=targets.electromechanics[i].capacitance_blocked,
                gamma=targets.electromechanics[i].gamma,
                stiffness=targets.electromechanics[i].stiffness,
                stability=config.stability,
                opamp=config.opamp,
                search=config.search,
                hardware=config.hardware,
                accept=modal.accept if one else None,
                modal_source=modal.source if one else None,
                modal_check=modal.stable_default if one else None,
                eq38_start=None if fits is None else dict(fits[i].values),
                variants=[
                    (
                        vname,
                        {"Cp": ems[i].capacitance_blocked, "gamma": ems[i].gamma, "stiffness": ems[i].stiffness},
                        modal.variant_sources[vname] if one else None,
                    )
                    for vname, ems in targets.variants
                ],
            )
        reports.append(shared[key])
    return tuple(reports)


def _rejected_as_built(config: DesignConfig, reports, names=None, fallback: bool = False) -> list[Rejection]:
    """The candidates of each search (each report once) that are not recommendable, and the check that rejected
    each, of the richer families or (``fallback``) of the fallback ones; a shared search names all its patches."""
    out: list[Rejection] = []
    seen: list = []
    names = list(names) if names is not None else [f"patch {i + 1}" for i in range(len(reports))]
    for r in reports:
        if any(r is q for q in seen):
            continue
        seen.append(r)
        who = tuple(n for n, q in zip(names, reports, strict=True) if q is r)
        for c in r.candidates:
            if c.fallback != fallback:
                continue
            if c.not_checked:  # could not be checked: say why, never drop it
                out.append(Rejection(who, c.name, "not checked", c.not_checked, c.fraction))
            elif c.shunt is None:
                out.append(Rejection(who, c.name, "not built", c.not_built or c.notes))
            elif not c.stable:
                out.append(
                    Rejection(
                        who,
                        c.name,
                        "ideal op-amps",
                        f"worst max Re(s) {c.max_re:+.3g} 1/s, damping ratio {c.min_damping_ratio:.3g}",
                        c.fraction,
                        growth=c.max_re if c.max_re > 0 else None,
                        growth_hz=c.stability.get("f_max_re") if c.max_re > 0 else None,
                    )
                )
            elif not c.recommendable and c.as_built is not None:
                out.append(
                    Rejection(
                        who,
                        c.name,
                        "as built, one patch",
                        f"single-pole op-amps, GBW x/ {config.stability.gbw_spread:g}: stable only for Cp drift "
                        f"{format_drift_range(c.as_built.drift_range, percent=True)}, not +/-{c.as_built.drift:.0%}",
                        c.fraction,
                        c.as_built.drift_range,
                    )
                )
    return out


def verify_designs(config: DesignConfig, targets: Targets, shunts, modal: _ModalChecks | None = None, say=None):
    """Stage 4b: one shunt per patch, verified as the set that would be built.

    Every patch's shunt must be stable in its blocked loop (ideal op-amps and realised with NICs on the
    config's op-amps); all patches on the coupled plate with ideal op-amps at Cp (1 + d) for d in
    ``(0, -drift, +drift)``; all patches on the modal plate as built over the whole drift interval (exact
    drift range, op-amp GBW spread); every loop mode as built decaying faster than the decay margin.

    Parameters
    ----------
    config : DesignConfig
        Its ``stability`` and ``opamp`` options set the requirements.
    targets : Targets
        From :func:`compute_targets`.
    shunts : sequence of (label, OnePort, as_built) per patch
        ``as_built``: the candidate's one-patch as-built check (kept as evidence), or None.
    modal : _ModalChecks, optional
        The memoised modal-plate as-built check (built here when None).
    say : callable, optional
        Called with one progress line per step; None is silent.

    Returns
    -------
    ok : bool
        True when every check passes.
    choices : tuple of ShuntChoice
    coupled : tuple of Verdict
        One per drift.
    modal_check : AsBuiltCheck
    decay : DecayMarginResult or None
        None when the modal check already failed.
    decay_variants : dict
        Model variant name -> the decay-rate margin under it (the slowest leak's, or the first failing one); up to
        the first variant that fails, empty when an earlier check failed.
    """
    from shuntcircuit.design.host import DEFAULT_MARGIN, PLATE_SHARE

    say = say or _quiet
    modal = modal or _ModalChecks(
        config, targets.patches, say, targets.patch_values(), targets.names, targets.variant_values()
    )
    drifts = (0.0, -config.stability.required_drift, config.stability.required_drift)
    trial = _blocked_loops(config, targets, shunts)
    coupled = _coupled_verdicts(config, targets, [t.oneport for t in trial], drifts)
    modal_check = modal([t.oneport for t in trial])
    # the same under every other model variant (memoised: the search's acceptance may have asked already)
    spread = modal.spread([t.oneport for t in trial], stop=True) if modal_check.stable else {}
    # decay-rate margin as built (nominal op-amps and Cp), all patches on the modal plate, below the plate's
    # own slowest modal decay, which bounds what any shunt can reach
    sigma = min(DEFAULT_MARGIN, PLATE_SHARE * modal.source.slowest_decay)
    decay = _decay_margin(modal.source, trial, sigma, config.hardware.leak_values) if modal_check.stable else None
    # the same margin under every other model variant (their sources share the basis), up to the first failure
    decay_variants = {}
    if decay is not None and decay.stable and all(c.stable for c in spread.values()):
        for name, src in modal.variant_sources.items():
            decay_variants[name] = _decay_margin(src, trial, sigma, config.hardware.leak_values)
            if not decay_variants[name].stable:
                break
    ok = (
        all(v.stable for v in coupled)
        and all(t.stable and t.realised_verdict.stable for t in trial)
        and modal_check.stable
        and all(c.stable for c in spread.values())
        and decay is not None
        and decay.stable
        and len(decay_variants) == len(modal.variant_sources)
        and all(d.stable for d in decay_variants.values())
    )
    say(_set_line(trial, drifts, coupled, modal_check, decay, spread, decay_variants))
    return ok, tuple(trial), coupled, modal_check, decay, decay_variants


def _blocked_loops(config: DesignConfig, targets: Targets, shunts) -> list:
    """Each patch's choice with its blocked-loop verdicts, ideal and realised on the config's op-amp (every leak),
    and the candidate's one-patch as-built check as evidence."""
    from shuntcircuit.circuits import realise
    from shuntcircuit.stability import assess

    leak = config.hardware.leak_values
    trial = []
    for (label, shunt, as_built), p, Cp, Zt in zip(shunts, targets.patches, targets.Cp, targets.Z_target, strict=True):
        built = realise(shunt, A0=config.opamp.A0, GBW=config.opamp.GBW)
        trial.append(
            replace(
                _choice(label, shunt, assess.assess(shunt, Cp, leak=leak), config, targets, p, Zt),
                realised=built,
                realised_verdict=assess.assess(built, Cp, leak=leak),
                as_built=as_built,
            )
        )
    return trial


def _coupled_verdicts(config: DesignConfig, targets: Targets, oneports: list, drifts) -> tuple:
    """All patches on the coupled plate with ideal op-amps, one verdict per drift of ``Cp`` (every leak)."""
    from shuntcircuit.stability import assess

    # the modal state space with one residual mode per patch misrepresents the plate above its cut-off, where
    # NICs on real op-amps act (docs/stable_designs.md): all patches on it with ideal op-amps only; the loop
    # as built is judged by the argument principle (modal_check)
    return tuple(
        assess.assess(
            oneports,
            targets.Cp[0],
            plate=config.plate,
            patches=targets.patches,
            coupled_kwargs=targets.patch_values(1 + d),
            leak=config.hardware.leak_values,
        )
        for d in drifts
    )


def _decay_margin(source, trial, sigma: float, leak):
    """The decay-rate margin ``sigma`` (1/s) as built, all patches on ``source``: the slowest leak decides (each
    is checked; the first that fails is kept as the evidence)."""
    from shuntcircuit.circuits.topologies import with_leak
    from shuntcircuit.stability.nyquist_matrix import decay_margin_check

    decay = None
    for r_leak in leak:
        decay = decay_margin_check(source, [with_leak(t.realised, r_leak) for t in trial], sigma, 1e9, n_points=2000)
        if not decay.stable:
            break
    return decay


def _set_line(trial, drifts, coupled, modal_check, decay, spread: dict, decay_variants: dict) -> str:
    """The progress line of a set's verification."""
    return (
        f"  all patches on the coupled plate (ideal op-amps), {trial[0].label} ({trial[0].fraction:.0%} of "
        f"Eq. 6), Cp drift {', '.join(f'{d:+.0%}' for d in drifts)}: "
        + ", ".join(v.status for v in coupled)
        + "; as built, blocked loop: "
        + ", ".join(t.realised_verdict.status for t in trial)
        + "; as built, all patches on the modal plate: drift range "
        + format_drift_range(modal_check.drift_range, percent=True)
        + (
            ""
            if decay is None
            else f", every mode decays faster than {decay.sigma:.3g} 1/s: {'yes' if decay.stable else 'NO'}"
        )
        + "".join(
            f"; model variant {n}: {c.status}, drift range {format_drift_range(c.drift_range, percent=True)}"
            + ("" if n not in decay_variants else f", decay margin {'yes' if decay_variants[n].stable else 'NO'}")
            for n, c in spread.items()
        )
    )


def _set_rejection(
    targets: Targets, pick, trial, drifts, coupled, modal_check, decay, modal=None, decay_variants=None
) -> Rejection:
    """Why a set of candidates failed with all patches: which patch's loop, which drift, which bound."""
    labels = list(dict.fromkeys(c.name for c in pick))
    failed = []
    for d, v in zip(drifts, coupled, strict=True):
        if not v.stable:
            failed.append(
                f"coupled plate (ideal op-amps) {v.status} at Cp drift {d:+.0%} (max Re(s) {v.max_real:+.4g} 1/s)"
            )
    bad = [n for n, t in zip(targets.names, trial, strict=True) if not t.stable]
    if bad:
        failed.append(f"blocked loop (ideal op-amps) not stable for {_names_text(bad)}")
    bad = [n for n, t in zip(targets.names, trial, strict=True) if not t.realised_verdict.stable]
    if bad:
        failed.append(
            f"blocked loop as built not stable for {_names_text(bad)} ("
            + ", ".join(t.realised_verdict.status for t in trial if not t.realised_verdict.stable)
            + ")"
        )
    if not modal_check.stable:
        why = _modal_failure(modal_check)
        if modal is not None:
            why += modal.culprits([t.oneport for t in trial], modal_check, targets.names)
        failed.append(why)
    if modal is not None and modal_check.stable:
        for n, c in modal.spread([t.oneport for t in trial], stop=True).items():
            if not c.stable:
                failed.append(f"model variant {n}: " + _modal_failure(c))
    if decay is not None and not decay.stable:
        failed.append(f"as built, a loop mode decays slower than {decay.sigma:.3g} 1/s")
    for n, d in (decay_variants or {}).items():
        if not d.stable:
            failed.append(f"model variant {n}: as built, a loop mode decays slower than {d.sigma:.3g} 1/s")
    worst = max(coupled, key=lambda v: v.max_real)
    tail = (
        f" [coupled plate max Re(s) {worst.max_real:+.4g} 1/s; modal plate as built {modal_check.status}, "
        f"drift range {format_drift_range(modal_check.drift_range, percent=True)}"
        + "".join(f" ({u})" for u in modal_check.undecided)
        + "; blocked loop as built: "
        + ", ".join(t.realised_verdict.status for t in trial)
        + "]"
    )
    return Rejection(
        targets.names,
        " / ".join(labels),
        "all patches",
        "; ".join(failed) + tail,
        pick[0].fraction,
        modal_check.drift_range,
        growth=worst.max_real if worst.max_real > 0 else None,
    )


def recommend_shunts(config: DesignConfig, targets: Targets, say=None, fits=None) -> Recommendation:
    """Stage 4: search (:func:`search_designs`), then verify the ranked candidates as a set
    (:func:`verify_designs`) and build it (:func:`~shuntcircuit.design.build.build_stage`); the first rank
    whose set passes every check, as built too, is recommended. The decision is made here: a set that fails
    as built (or clips at the stated level) is rejected with its reason and the next rank is tried.

    Parameters
    ----------
    config : DesignConfig
        Plate and the ``stability``, ``opamp``, ``search`` and ``hardware`` options.
    targets : Targets
        From :func:`compute_targets`.
    say : callable, optional
        Called with one progress line per step; None is silent.
    fits : sequence of FitResult, optional
        The job's Eq. (38) fits, the constrained search's start.

    Returns
    -------
    Recommendation
        With the built circuits of the recommended set (``built``, ``built_modal``, ``built_modal_variants``).
    """

    say = say or _quiet
    modal = _ModalChecks(config, targets.patches, say, targets.patch_values(), targets.names, targets.variant_values())
    reports = search_designs(config, targets, modal, say, fits)
    drifts = (0.0, -config.stability.required_drift, config.stability.required_drift)
    rejected = _rejected_as_built(config, reports, targets.names)
    if modal.refusals:  # the all-patches check inside the shared search: say which check and bound failed
        rejected.append(
            Rejection(
                targets.names,
                "eq38 robust as built",
                "modal acceptance",
                f"{len(modal.refusals)} design(s) refused: " + " | ".join(dict.fromkeys(modal.refusals)),
            )
        )
    base = Recommendation(
        (None,) * len(reports),
        reports,
        drifts=drifts,
        source=modal.source,
        variant_sources=dict(modal.variant_sources),
    )
    found = None
    for pick in _ranked_sets(reports):
        found = _verified_and_built(config, targets, base, modal, [(c.name, c.shunt, c.as_built) for c in pick],
                                    pick, rejected, say)  # fmt: skip
        if found is not None:
            break
    if found is None:  # always an answer: the fallback families (a resistor at least), checked like any other
        say("  no set of the richer families holds every check: the fallback families (resistive, resonant R-L)")
        reports = _with_fallbacks(config, reports)
        base = replace(base, reports=reports)
        rejected += _rejected_as_built(config, reports, targets.names, fallback=True)
        for pick in _ranked_sets(reports, fallback=True):
            found = _verified_and_built(config, targets, base, modal, [(c.name, c.shunt, c.as_built) for c in pick],
                                        pick, rejected, say)  # fmt: skip
            if found is not None:
                break
    found = replace(found or base, rejected=tuple(_with_remedy(config, r) for r in rejected))
    for name, r in zip(targets.names, found.recommended, strict=True):
        say(
            f"  recommended {name}: "
            + (
                f"{r.label}, {r.fraction:.0%} of the Eq. (6) reduction (dB)"
                if r
                else "NONE (no design passed every stability check, as built too)"
            )
        )
    return found


def _verified_and_built(config, targets, base, modal, shunts, pick, rejected, say):
    """One set (``(label, OnePort, as_built)`` per patch) verified with every patch and built: the recommendation
    when it holds as built, else None with the reason appended to ``rejected``."""
    from shuntcircuit.design.build import build_failures, build_stage

    drifts = base.drifts
    ok, trial, coupled, modal_check, decay, decay_v = verify_designs(config, targets, shunts, modal, say)
    if not ok:
        rejected.append(_set_rejection(targets, pick, trial, drifts, coupled, modal_check, decay, modal, decay_v))
        return None
    chosen = tuple(replace(t, candidate=c) for t, c in zip(trial, pick, strict=True))
    trial_rec = replace(
        base,
        recommended=tuple(chosen),
        coupled=coupled,
        modal=modal_check,
        decay=decay,
        modal_variants=modal.spread([t.oneport for t in trial]),
        decay_variants=decay_v,
    )
    built = build_stage(config, targets, trial_rec, say)
    failures = build_failures(built, trial_rec)
    if failures:
        rejected += failures
        return None
    return replace(trial_rec, built=built)


def _with_remedy(config: DesignConfig, r: Rejection) -> Rejection:
    """``r`` with what would let it pass (:func:`~shuntcircuit.design.remedies.remedy`)."""
    from shuntcircuit.design.remedies import remedy

    clips = r.check == "built circuit" and "clips" in r.detail
    text = remedy(
        r.check, config, drift_range=r.drift_range, growth=r.growth, growth_hz=r.growth_hz, clips=clips,
        n_patches=len(r.patches),
    )  # fmt: skip
    return replace(r, remedy=text)


def _with_fallbacks(config: DesignConfig, reports) -> tuple:
    """Each search (each shared one once) with its fallback families' candidates added
    (:func:`~shuntcircuit.design.selection.with_fallbacks`)."""
    from shuntcircuit.design.selection import with_fallbacks

    done: dict = {}
    for r in reports:
        if id(r) not in done:
            done[id(r)] = with_fallbacks(
                r, stability=config.stability, opamp=config.opamp, search=config.search, hardware=config.hardware
            )
    return tuple(done[id(r)] for r in reports)


def _ranked_sets(reports, fallback: bool = False):
    """One candidate per patch, rank by rank: each search's recommendable candidates best first (a search with
    fewer keeps its last), of the richer families or (``fallback``) of the fallback ones; nothing when a search
    has none."""
    ranked = [
        sorted((c for c in r.candidates if c.recommendable and c.fallback == fallback), key=lambda c: -c.fraction)
        for r in reports
    ]
    if any(not r for r in ranked):
        return
    for k in range(max(len(r) for r in ranked)):
        yield [r[min(k, len(r) - 1)] for r in ranked]


def _modal_failure(chk) -> str:
    """Which part of an all-patches modal-plate as-built check failed: the drift bound or the models."""
    need = chk.drift + chk.margin
    where = f"as built, {getattr(chk, 'host', 'modal plate')}"
    dr = chk.drift_range
    if dr is None:
        why = "; ".join(chk.undecided) if chk.undecided else "not stable for every op-amp model at nominal Cp"
        return f"{where}: {chk.status} ({why})"
    lo, hi = dr
    bounds = []
    if not lo < -need:
        bounds.append(f"lower drift bound {lo:+.2%} does not reach -{need:.2%}")
    if not hi > need:
        bounds.append(f"upper drift bound {hi:+.2%} does not reach +{need:.2%}")
    return f"{where}: drift range {format_drift_range(dr, percent=True)}" + (f": {', '.join(bounds)}" if bounds else "")
