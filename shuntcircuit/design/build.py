"""Stages 5-6 of the design job: the recommended shunts as built (catalogue op-amp, standard values, trims,
swing at the stated level) and the whole-patch drift, with the compensation designed beside the fixed shunt
when asked. SI units throughout.
"""

from __future__ import annotations

from dataclasses import replace

from shuntcircuit.config import DesignConfig
from shuntcircuit.design.results import BuiltSet, Recommendation, Rejection, Targets, _quiet
from shuntcircuit.design.targets import _choice
from shuntcircuit.stability.nyquist import format_drift_range
from shuntcircuit.transducer.piezo import MODEL_VARIANTS


def build_stage(
    config: DesignConfig,
    targets: Targets,
    rec: Recommendation,
    say=None,
    shunts=None,
    *,
    drift: float | None = None,
    tolerance: bool = True,
    modal_variants: bool | None = None,
) -> BuiltSet:
    """Stage 5: the recommended shunts as built (:func:`shuntcircuit.design.built_checks.build_shunts`).

    Parameters
    ----------
    config : DesignConfig
    targets : Targets
    rec : Recommendation
        Its recommended shunts (one per patch), search reports and modal sources.
    say : callable, optional
    shunts : sequence of OnePort, optional
        Ideal-valued shunts to build instead of the recommended ones (one per patch; e.g. a compensated design).
    drift : float, optional
        Relative drift every as-built check must hold (default ``[stability] drift``).
    tolerance : bool
        Run the tolerance Monte Carlo (``[hardware] tolerance_draws``).
    modal_variants : bool, optional
        Check the built set on the modal plate under every model variant (default
        ``[hardware] built_modal_variants``).

    Returns
    -------
    BuiltSet
    """
    from shuntcircuit.design.built_checks import build_shunts

    stability, hardware = config.stability, config.hardware
    if drift is not None:
        stability = replace(stability, drift=drift)
    if not tolerance:
        hardware = replace(hardware, tolerance_draws=0)
    variants = hardware.built_modal_variants if modal_variants is None else modal_variants

    def fraction(i, tree):
        return _choice("", tree, None, config, targets, targets.patches[i], targets.Z_target[i]).fraction

    built, modal, modal_v = build_shunts(
        targets.names,
        [r.oneport for r in rec.recommended] if shunts is None else list(shunts),
        [r.host for r in rec.reports],
        plate=config.plate,
        patches=targets.patches,
        band=targets.band,
        opamp=config.opamp,
        stability=stability,
        hardware=hardware,
        excitation=config.excitation,
        modal_source=rec.source,
        values=targets.patch_values(),
        variant_hosts=[r.variant_hosts for r in rec.reports],
        variant_values=targets.variant_values() if variants else (),
        fraction=fraction,
        measured=[
            next((("admittance",) if s.admittance else s.measured for s in config.patches if s.name == n), ())
            for n in targets.names
        ],
        cp_uncertainty=stability.cp_uncertainty,
        say=say or _quiet,
    )
    whole = {}
    # the fixed recommended set only (a schedule's states follow the drift)
    if shunts is None and built and built[0] is not None and rec.source is not None:
        from shuntcircuit.design.built_checks import whole_patch_checks

        whole = whole_patch_checks(
            config.plate, targets.patches, [b.built for b in built], config.opamp, stability, hardware,
            targets.patch_values(), rec.source.options,
        )  # fmt: skip
    return BuiltSet(tuple(built), modal, dict(modal_v), whole)


def build_failures(built: BuiltSet, rec: Recommendation) -> list[Rejection]:
    """The patches whose circuit as built fails: not stable over the drift range and leaks (one patch, or
    all patches on the modal plate, under any model variant) or clipping at the stated level; empty when the
    whole set holds."""
    out = []
    for b, r in zip(built.shunts, rec.recommended, strict=True):
        bad = [n for n, c in b.variants.items() if not c.stable]
        if b.clips:
            why = "clips at the stated vibration level"
        elif not b.check.stable:
            why = "not stable over the drift range and leaks (one patch)"
        elif bad:
            why = f"not stable over the drift range and leaks under the model variant(s) {', '.join(bad)}"
        elif not built.modal_ok:
            why = "not stable with all patches on the modal plate over the drift range and leaks"
        else:
            continue
        out.append(
            Rejection(
                (b.name,),
                r.label,
                "built circuit",
                f"as built ({b.part}, standard values, trims, leak): {why}",
                r.fraction,
                None if built.modal is None else built.modal.drift_range,
            )
        )
    return out


def compensation_stage(config: DesignConfig, targets: Targets, rec: Recommendation, say=None) -> dict:
    """Stage 6: the patch drifting as a whole with temperature (``C_b`` and ``gamma^2`` by ``1 + delta``,
    :mod:`shuntcircuit.transducer.temperature`): the recommended fixed shunt over the whole drift range (its
    worst-case fraction and exact source-scaled stable range), and the configured compensation
    (``[compensation] option``) designed and checked beside it (:mod:`shuntcircuit.design.compensation`).

    Parameters
    ----------
    config : DesignConfig
    targets : Targets
    rec : Recommendation
        A scheduled design is built (when the recommended set was, ``rec.built``) by the same stage 5
        (:func:`build_stage`), its states checked as built
        (:func:`~shuntcircuit.design.schedule.built_state_checks`, the tolerance Monte Carlo), and its code
        table gives its NIC gain resistors' values per state.
    say : callable, optional

    Returns
    -------
    dict
        Patch name -> ``(fixed, compensated, table)``: :class:`~shuntcircuit.design.compensation.CompensationResult`
        (``compensated`` None for ``option = "fixed"``) and the scheduled code table
        (:func:`~shuntcircuit.design.schedule.schedule_table`, empty otherwise); patches of one shared search
        share the results; empty when nothing is recommended.
    """
    from shuntcircuit.design import drift_host as dhost

    say = say or _quiet
    if any(r is None for r in rec.recommended):
        return {}
    # the compensated design keeps its clearance with all patches on the modal plate too (one patch on the
    # infinite plate is not enough: the states of such a design can be unstable with six patches), and under
    # every electromechanical model variant (designed for the default model alone, its states are unstable on
    # the modal plate under the strain-clamped variants, whose blocked capacitance is 4 % lower)
    st = dhost.AsBuiltSettings.from_config(config, modal_source=rec.source)
    memo: dict = {}
    out = {}
    for i, (name, r, report) in enumerate(zip(targets.names, rec.recommended, rec.reports, strict=True)):
        key = (id(report), repr(r.oneport))
        dh = dhost.DriftingHost.from_targets(config, targets, i)
        if key not in memo:
            # the search's variant sources, on its basis: computed once
            sti = replace(st, variants=tuple((n, h, rec.variant_sources.get(n)) for n, h in report.variant_hosts))
            memo[key] = _fixed_and_compensated(config, targets, rec, i, dh, r.oneport, sti)
            say(_drift_line(name, config.compensation.drift, *memo[key]))
        out[name] = memo[key]
    comps = [out[n][1] for n in targets.names]
    if any(c is None or c.option != "scheduled" for c in comps) or rec.built is None:
        return {n: (*out[n], ()) for n in targets.names}
    return _scheduled_as_built(config, targets, rec, out, comps, say)


def _fixed_and_compensated(config: DesignConfig, targets: Targets, rec: Recommendation, i: int, dh, shunt, st):
    """Patch ``i``'s fixed shunt over the whole drift and the configured compensation (None for "fixed"), each
    with the fractions under the other model variants; a scheduled one's states checked on the modal plate."""
    from shuntcircuit.design import compensation as cm

    opts = config.compensation
    fixed = cm.evaluate_fixed(dh, shunt, replace(opts, option="fixed"), st)
    comp = None if opts.option == "fixed" else cm.compensate(dh, opts, st)
    # the fractions are the default model's; the same circuits if the patch follows another variant
    vem = tuple((vname, ems[i]) for vname, ems in targets.variants)
    if vem:
        fixed = cm.with_variant_fractions(fixed, dh, vem)
        comp = None if comp is None else cm.with_variant_fractions(comp, dh, vem)
    if comp is not None and comp.option == "scheduled" and rec.source is not None:
        bad, lines, rooms = _modal_state_evidence(config, targets, rec, comp, dh, st)
        budget = comp.budget if comp.budget is None or rooms is None else comp.budget.tightened(*rooms)
        comp = replace(comp, stable=comp.stable and not bad, evidence=(*lines, *comp.evidence), budget=budget)
    return fixed, comp


def _modal_state_evidence(config: DesignConfig, targets: Targets, rec: Recommendation, comp, dh, st):
    """A scheduled design's states with all patches on the modal plate, each over its cell widened by the sensor
    step, under the default model and (``[compensation] modal_variants``) every other: the failing states, the
    evidence lines and the smallest room beyond a cell there (below, above, where; None when a state fails)."""
    from shuntcircuit.design import schedule as sch

    opts = config.compensation
    mchk = sch.modal_state_checks(comp, dh, opts, st, rec.source, targets.patches)
    bad = [k for k, _, c in mchk if not c.stable]
    line = (
        "all patches on the modal plate, every state over its cell: "
        + ("stable" if not bad else f"NOT stable (states {', '.join(map(str, bad))})")
        + "; "
        + ", ".join(f"{k}: {format_drift_range(c.drift_range, percent=True)} (needs +/-{d:.2%})" for k, d, c in mchk)
    )
    lines = [line]
    # the room beyond each cell there (the drift ranges are about each state's centre): the schedule's budget
    rooms = None
    if not bad:
        rooms = (
            min(-c.drift_range[0] - d for _, d, c in mchk),
            min(c.drift_range[1] - d for _, d, c in mchk),
            f"{len(targets.patches)} patches on the modal plate",
        )
    if opts.modal_variants and config.stability.model_variants:  # the same under every other variant
        for vname, vals in targets.variant_values():
            vchk = sch.modal_state_checks(comp, dh, opts, st, rec.source, targets.patches, values=vals)
            vbad = [k for k, _, c in vchk if not c.stable]
            bad += vbad
            room = "--" if vbad else f"{min(min(-c.drift_range[0] - d, c.drift_range[1] - d) for _, d, c in vchk):+.2%}"
            lines.append(
                f"the same under the model variant {vname}: "
                + ("stable" if not vbad else f"NOT stable (states {', '.join(map(str, vbad))})")
                + "; least room "
                + room
            )
    return bad, lines, rooms


def _drift_line(name: str, drift: float, fixed, comp) -> str:
    """The progress line of a patch's drift as a whole: the fixed shunt and the compensation, worst and nominal."""
    return (
        f"  drift as a whole (temperature), {name}'s recommended fixed shunt over +/-{drift:.0%}: "
        f"worst {fixed.worst:.1%} of the Eq. (6) reduction (at {fixed.worst_drift:+.2%}), nominal "
        f"{fixed.nominal:.1%}, {'stable' if fixed.stable else 'NOT stable'}"
        + (
            ""
            if comp is None
            else f"; {comp.name}: worst {comp.worst:.1%} (at {comp.worst_drift:+.2%}), nominal "
            f"{comp.nominal:.1%}, {'stable' if comp.stable else 'NOT stable'}"
        )
        + " (default model"
        + "".join(
            f"; if the patch follows another model variant: fixed {min(w for _, w, _ in r.variant_worst):.1%}"
            if r is fixed
            else f", {r.name} {min(w for _, w, _ in r.variant_worst):.1%} at worst"
            for r in (fixed, comp)
            if r is not None and r.variant_worst
        )
        + ")"
    )


def _scheduled_as_built(config: DesignConfig, targets: Targets, rec: Recommendation, out: dict, comps, say) -> dict:
    """The scheduled design built by stage 5 at unit gain, its states checked as built per patch, and each
    patch's code table: patch name -> ``(fixed, compensated, table)``."""
    from shuntcircuit.design import drift_host as dhost
    from shuntcircuit.design import schedule as sch

    # what is built is the compensated design at unit gain (its states scale the NIC gains): the same stage 5
    # as the fixed shunt (catalogue op-amp, standard values, trims, swing, every patch on the modal plate)
    # its checks cover what a state must hold, the design drift (the residual times C_LF / C_b, so that the
    # fixed-coupling criterion of stage 5 covers the whole patch's drift), not the whole range
    say(f"  the {comps[0].name} design as built (each state holds +/-{max(c.design_drift for c in comps):.2%}):")
    # (its tolerance Monte Carlo is the states' one, below; the model variants on one patch there too)
    states = build_stage(
        config,
        targets,
        rec,
        say,
        shunts=[c.nominal_shunt for c in comps],
        drift=max(c.design_drift for c in comps),
        tolerance=False,
        modal_variants=False,
    )
    cbuilt, cmodal, modal_ok = states.shunts, states.modal, states.modal_ok
    result, done = {}, {}
    for i, (name, report) in enumerate(zip(targets.names, rec.reports, strict=True)):
        fixed, comp = out[name]
        b = cbuilt[i]
        key = (id(comp), repr(b.built))
        dh = dhost.DriftingHost.from_targets(config, targets, i)
        if key not in done:  # patches with the same design and built circuit share the states' checks
            done[key] = _built_states(config, comp, dh, report, b, i)
        c = done[key]
        ok = b.stable and modal_ok and not b.clips
        line = (
            f"the circuit as built ({b.part}, standard values, trims; {name}_scheduled_build.cir): one patch "
            f"{b.check.status}, all patches on the modal plate {'stable' if modal_ok else 'NOT stable'}"
            + ("" if cmodal is None else f" ({format_drift_range(cmodal.drift_range, percent=True)})")
            + f", {b.fraction:.1%} of the Eq. (6) reduction at unit gain"
            + ("; clips at the stated level" if b.clips else "")
        )
        c = replace(c, stable=c.stable and ok, evidence=(line, *c.evidence), built=b, built_modal=cmodal)
        # each NIC gain resistor as set on this patch's built circuit (its trim target), scaled per state
        table = (
            sch.schedule_table(c, dh, {t.designator: t.target for t in b.trims}, config.compensation.steps)
            if b.trims
            else ()
        )
        result[name] = (fixed, c, table)
    return result


def _built_states(config: DesignConfig, comp, dh, report, b, i: int):
    """A scheduled compensation's states as built (``b``: the patch's built circuit): every state under every
    electromechanical model, every op-amp model and leak, and the tolerance Monte Carlo over states and models;
    a state that fails as built makes the result not stable."""
    from shuntcircuit.circuits.opamps import opamp_by_name
    from shuntcircuit.design import schedule as sch
    from shuntcircuit.design.parts import BomOptions
    from shuntcircuit.stability.as_built import opamp_models

    opts, hw = config.compensation, config.hardware
    part = opamp_by_name(config.opamp.part)
    hosts = [(MODEL_VARIANTS[0][0], report.host), *report.variant_hosts]
    leaks, margin = hw.leak_values, config.stability.drift_margin
    states = sch.built_state_checks(
        comp,
        dh,
        opts,
        b.built,
        hosts,
        models=opamp_models(part.A0, part.GBW, config.stability.gbw_spread),
        leaks=leaks,
        margin=margin,
    )
    mc = None
    if hw.tolerance_draws:
        mc = sch.built_state_monte_carlo(
            comp,
            dh,
            opts,
            b,
            hosts,
            model=(part.A0, part.GBW),
            leaks=leaks,
            margin=margin,
            bom_options=BomOptions(
                resistor_series=hw.resistor_series, capacitor_series=hw.capacitor_series, drift_margin=margin
            ),
            n=hw.tolerance_draws,
            rng=hw.seed + i,
        )
    bad = [s.model for s in states if not s.safe]
    line = (
        f"as built ({part.name}, standard values, trimmed NIC gains, each state's code scaling R2; one patch, "
        f"{len(states)} electromechanical models, op-amp GBW x/ {config.stability.gbw_spread:g}, leak "
        f"{min(leaks):.3g}..{max(leaks):.3g} ohm): schedule "
        + ("safe under every model" if not bad else f"NOT safe under {', '.join(bad)}")
        + "; "
        + "; ".join(
            f"{s.model}: least room beyond the widened cells {min(min(m) for m in s.schedule.margins):+.2%}"
            for s in states
        )
        + (
            ""
            if mc is None
            else f"; tolerance Monte Carlo ({mc.n} draws over the states and models, seed {mc.seed}): yield "
            f"{mc.yield_fraction:.0%}"
        )
    )
    return replace(
        comp,
        stable=comp.stable and not bad,
        evidence=(line, *comp.evidence),
        built_states=states,
        built_monte_carlo=mc,
    )
