"""Turn a :class:`shuntcircuit.design.results.DesignResult` into a Table-1-like text table, a JSON summary and figures.

This is the one place (with the examples) where computation meets plotting: the figures come from
:mod:`shuntcircuit.plots`, imported only inside :func:`write_figures`.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np

from shuntcircuit import __version__
from shuntcircuit._io import jsonable, write_text_atomic
from shuntcircuit.design.candidates import passive
from shuntcircuit.design.host import GOAL
from shuntcircuit.stability.nyquist import format_drift_range

_UNITS = {"Ro": ("kohm", 1e-3), "Lo1": ("H", 1.0), "Co": ("nF", 1e9), "Lo2": ("H", 1.0), "Cn": ("nF", 1e9)}


def timing_table(result) -> str:
    """Per-stage wall and CPU time of a design job, for ``shuntcircuit design --verbose``.

    Parameters
    ----------
    result : DesignResult
        From :func:`shuntcircuit.design.job.design`.

    Returns
    -------
    str
        One line per stage: wall time (s), CPU time of this process (s) and their ratio. A ratio well
        below 1 says the machine was busy with other work; above 1, that several threads ran.
    """
    lines = [f"{'stage':<12}{'wall (s)':>10}{'CPU (s)':>10}{'CPU/wall':>10}"]
    for name, wall in result.timings.items():
        cpu = result.cpu_timings.get(name, float("nan"))
        ratio = cpu / wall if wall > 0 else float("nan")
        lines.append(f"{name:<12}{wall:>10.3f}{cpu:>10.3f}{ratio:>10.2f}")
    return "\n".join(lines)


def summary_text(result) -> str:
    """Human-readable summary of a design job: the plate and band, the conventions of the headline, then one
    block per group of identical patches (:attr:`~shuntcircuit.design.results.DesignResult.groups`): the fit,
    the recommended design and its headline, its stable ranges, the circuit as built, the rejected families
    and the files; everything else is in ``summary.json``.

    Parameters
    ----------
    result : DesignResult
        From :func:`shuntcircuit.design.job.design`.

    Returns
    -------
    str
    """
    out = _header_lines(result)
    for g in result.groups:
        out += _group_lines(result, g)
    for remark in result.remarks:
        out.append(f"remark: {remark.text}")
    out.append("timings (s): " + ", ".join(f"{k} {v:.1f}" for k, v in result.timings.items()))
    return "\n".join(out)


def _header_lines(result) -> list[str]:
    cfg = result.config
    avg = next(iter(result.band_averages.values()), None)
    how = avg.headline_text if avg is not None else "linear-frequency mean of the dB reduction over the fit band"
    identified = _identified(result)
    model = "default electromechanical model"
    if identified:
        names = [x.name for x in identified if x is not None]
        model = "the electromechanics identified from the measured admittance" + (
            "" if all(x is not None for x in identified) else f" ({', '.join(names)}; the default model else)"
        )
    return [
        f"shuntcircuit design '{cfg.name}' ({cfg.source}); material {cfg.material.name}",
        f"plate {cfg.plate.Lx} x {cfg.plate.Ly} x {cfg.plate.h} m, eta {cfg.plate.eta}; "
        f"f(MOF=2) = {result.f_mof2:.1f} Hz; fit band {result.fit_band[0]:.1f}-{result.fit_band[1]:.0f} Hz; "
        f"{len(result.patches)} patches",
        f"conventions: '% of Eq. (6)' = {how}, all patches shunted alike, {model}, "
        f"nominal Cp; drift = relative Cp drift ({_DRIFT_MODEL_TEXT[cfg.stability.drift_model]}); must hold "
        f"+/-{cfg.stability.required_drift:.0%} (+ margin {cfg.stability.drift_margin:.1%}), op-amp GBW x/ "
        f"{cfg.stability.gbw_spread:g}, leak {_leaks(cfg.hardware.leak_values)}; modal checks: plate loss factor "
        f"{min(cfg.plate.eta, cfg.stability.plate_loss_floor):g} below {cfg.band.f_min:g} Hz "
        f"([uncertainty] plate_loss_factor), {cfg.plate.eta:g} above",
        *identified_lines(identified, cfg.stability.required_drift),
        "",
    ]


#: how the patch drifts in every drift range, in the summary's conventions line
_DRIFT_MODEL_TEXT = {
    "both": "the whole patch, C_b and gamma^2 together, and C_b alone: every range holds both",
    "whole": "the whole patch: C_b and gamma^2 together",
    "cb": "C_b alone, coupling fixed",
}


def _identified(result) -> tuple:
    targets = getattr(result, "targets", None)
    return () if targets is None else tuple(targets.identified)


def identified_lines(identified, required_drift: float) -> list[str]:
    """The summary's lines on the patches identified from their measured admittance: per patch the identified
    ``C_b``, ``gamma``, ``K`` with one standard uncertainty, the fit's figures and the closest model variant,
    then what the checks hold instead of the model variants.

    Parameters
    ----------
    identified : sequence of (IdentifiedPatch or None)
        :attr:`~shuntcircuit.design.results.Targets.identified`.
    required_drift : float
        The relative ``C_b`` range every check covers (``stability.required_drift``, dimensionless).

    Returns
    -------
    list of str
        Empty when no patch was identified.
    """
    ids = [x for x in identified if x is not None]
    if not ids:
        return []
    out = [
        "identified from the measured admittance (plate model, infinite-plate mobility; +/- one standard "
        "uncertainty; docs/identification.md):"
    ]
    for x in ids:
        fit = x.fit
        se = fit.stderr / abs(fit.values)
        steps = "".join(f"; {s}" for s in x.preprocessing)
        temp = "" if x.temperature is None else f"; measured at {x.temperature:g} degC, taken to the design temperature"
        out.append(
            f"  {x.name} ({Path(x.file).name}, {fit.n_points} points {x.band[0]:.6g}-{x.band[1]:.6g} Hz, "
            f"{x.dropped} invalid dropped{steps}{temp}): C_b {fit.capacitance_blocked * 1e9:.5g} nF +/- {se[0]:.2%}, "
            f"gamma {fit.gamma:.5g} N/V +/- {se[2]:.2%}, K {fit.stiffness:.4g} N/m +/- {se[3]:.1%}, tan_delta "
            f"{fit.tan_delta:.3g}; chi2_reduced {fit.chi2_reduced:.3g}; closest model variant: {fit.closest_variant}"
        )
    cb = max(x.cb_uncertainty for x in ids)
    lo, hi = min(x.gamma_uncertainty for x in ids), max(x.gamma_uncertainty for x in ids)
    g = f"+/-{lo:.1%}" if lo == hi else f"+/-{lo:.1%}..{hi:.1%}"
    out.append(
        f"  the design's figures are under the identified model; its checks hold C_b +/-{cb:.2%} (in the "
        f"+/-{required_drift:.1%} drift) and gamma {g} (K along the fit's gamma-K correlation) in place of the "
        "model variants"
    )
    return out


def _leaks(leaks) -> str:
    lo, hi = min(leaks), max(leaks)
    return f"{lo:.3g} ohm" if lo == hi else f"{lo:.3g}..{hi:.3g} ohm"


def _group_lines(result, g) -> list[str]:
    d, r = g.first, g.recommended
    spec = next((p for p in result.config.patches if p.name == d.name), None)
    origin = f"measured {'+'.join(spec.measured)}" if spec is not None and spec.measured else "model"
    if spec is not None and spec.admittance is not None:
        origin = "identified"
    fit = d.fitted
    vals = ", ".join(f"{k} {d.fit.values[k] * k_:.4g} {u}" for k, (u, k_) in _UNITS.items())
    out = [
        f"{g.names} ({len(g.patches)} patch{'es' if len(g.patches) > 1 else ''}, Cp {d.Cp * 1e9:.3f} nF, {origin}):",
        f"  Eq. (38) fit (paper method): {vals}; RMS error {d.fit.rms_relative_error:.2%}, efficiency "
        f"{fit.efficiency:.1%}; blocked loop {fit.verdict.status} (max Re(s) {fit.verdict.max_real:+.3g} 1/s), "
        f"all patches {result.coupled_fitted.status}" + ("" if fit.stable else ": for study only, do not build"),
    ]
    if r is None:
        out.append("  recommended: NONE (no design passed every check, as built too): nothing to build")
    else:
        out.append(
            f"  recommended: {r.label} {_values(r.oneport)}: {r.fraction:.0%} of Eq. (6) (efficiency "
            f"{r.efficiency:.1%}, RMS error to the target {r.rms_relative_error:.1%})"
        )
        if r.candidate is not None and r.candidate.fallback:
            out.append(
                f"  FALLBACK ({'passive, no op-amp' if r.candidate.passive else 'active: a synthetic inductor'}): no "
                "richer family held every check (rejected below, with what would change each); the goal of "
                f"{GOAL:.0%} of Eq. (6) is {'met' if r.fraction >= GOAL else 'NOT met'}"
            )
        out += _range_lines(result, r)
    out += _built_lines(result, g)
    for rj in result.rejected:
        if set(rj.patches) & {p.name for p in g.patches}:
            out.append(f"  rejected: {rejection_text(rj)}")
    files = sorted({Path(p).name for p in [*d.netlists.values(), *d.build_files.values()]})
    if files:
        out.append(f"  files ({d.name}; the others alike): {', '.join(files)}")
    out.append("")
    return out


def _range_lines(result, r) -> list[str]:
    """The recommended set's stable ranges: ideal op-amps on the coupled plate, as built on one patch and
    with all patches on the modal plate, the decay margin, under every model variant."""
    coupled = ", ".join(
        f"{dr:+.0%} {v.status}" for dr, v in zip(result.drifts, result.coupled_recommended, strict=False)
    )
    line = f"  stable: ideal op-amps, coupled plate: {coupled}"
    if r.as_built is not None:
        how = "as built (no op-amp)" if passive(r.oneport) else "NICs on single-pole op-amps"
        line += f"; {how}, one patch: {format_drift_range(r.as_built.drift_range, percent=True)}"
    m = result.modal_recommended
    if m is not None:
        line += f", all patches (modal plate): {format_drift_range(m.drift_range, percent=True)}"
    dm = result.decay_recommended
    if dm is not None:
        line += f"; every loop mode decays faster than {dm.sigma:g} 1/s: {'yes' if dm.stable else 'NO'}"
    out = [line]
    for name, (vals, chk) in result.variants.items():
        if name == next(iter(result.variants)):
            continue  # the default model: the lines above
        mv = result.modal_variants.get(name)
        out.append(
            f"    model variant {name} (C_b {vals['Cp'] * 1e9:.4g} nF): one patch "
            f"{format_drift_range(chk.drift_range, percent=True)}"
            + ("" if mv is None else f", all patches {format_drift_range(mv.drift_range, percent=True)}")
            + f", {chk.fraction:.0%} of its Eq. (6)"
        )
    return out


def _trim_text(trim, bom) -> str:
    """A trim with its trimmer's part and whether the pair holds the tempco budget (from the BOM)."""
    line = next((ln for ln in bom if ln.designator == trim.trimmer and ln.construction), None)
    if line is None:
        return trim.designator
    verdict = "pair tempco over budget" if "EXCEEDS" in line.construction else "pair tempco within budget"
    if "CANNOT" in line.construction:
        verdict += ", setting accuracy not met"
    return f"{trim.designator} ({line.construction.split(':')[0]}, {verdict})"


def _built_lines(result, g) -> list[str]:
    """The group's circuit as built: part, values, drift ranges, swing, yield, trims, inductors, ngspice."""
    b, d, cfg = g.first.built, g.first, result.config
    if b is None:
        return []
    bm = result.built_modal
    out = [
        f"  as built ({f'{b.part} at +/-{b.supply:g} V' if b.built.actives() else 'no op-amp'}, "
        f"{cfg.hardware.resistor_series}/{cfg.hardware.capacitor_series}{', NIC gains trimmed' if b.trims else ''}): "
        f"{'stable' if b.check.stable else 'NOT stable'} for Cp drift "
        f"{format_drift_range(b.check.drift_range, percent=True)} (one patch)"
        + ("" if bm is None else f", {format_drift_range(bm.drift_range, percent=True)} (all patches, modal plate)")
        + f"; {b.fraction:.0%} of Eq. (6)"
    ]
    if result.built_whole_patch:
        out.append(
            "    whole-patch drift (C_b and gamma^2 together), all patches on the modal plate, nominal op-amp, every "
            "leak: "
            + ", ".join(
                f"{delta:+.1%} {'stable' if c.stable else 'NOT stable'}"
                for delta, c in sorted(result.built_whole_patch.items())
            )
            + (
                ""
                if all(c.stable for c in result.built_whole_patch.values())
                else (
                    " (the C_b-drift verdicts above do not cover it)"
                    if cfg.stability.drift_model == "cb"
                    else " (beyond the required range: the verdicts above hold the whole-patch drift within it)"
                )
            )
        )
    if b.variants:
        out.append(
            "    as built under the model variants (one patch): "
            + "; ".join(f"{n} {format_drift_range(c.drift_range, percent=True)}" for n, c in b.variants.items())
        )
    if b.leak_limit is not None:
        out.append(f"    instruments: {b.leak_limit.bench_advice()}")
    heads = [p.built.headroom for p in g.patches if p.built is not None and p.built.headroom is not None]
    if heads and not b.built.actives():
        out.append("    swing: no op-amp to clip (the BOM gives each part's voltage, current and power)")
    elif heads:
        worst = min(heads, key=lambda h: h.headroom)
        lim, clip = worst.limiting, worst.clipping_level
        out.append(
            f"    swing at {worst.excitation.describe()}: headroom x{min(h.headroom for h in heads):.3g}"
            + (f"-{max(h.headroom for h in heads):.3g}" if len(heads) > 1 else "")
            + ("" if lim is None else f", {lim[0]} {lim[1]}-limited")
            + ("" if clip is None else f", clips from {clip.describe()}")
        )
    if b.monte_carlo is not None:
        mc = b.monte_carlo
        out.append(
            f"    tolerance Monte Carlo ({mc.n} draws, seed {mc.seed}): yield {mc.yield_fraction:.0%}; % of Eq. (6) "
            f"5-95 %: {mc.score_p5:.1%}..{mc.score_p95:.1%}"
        )
    if b.trims or b.inductors:
        out.append(
            "    trims: "
            + (", ".join(_trim_text(t, b.bom) for t in b.trims) or "none")
            + " (procedure in the BOM); inductors: "
            + ("; ".join(i.text() for i in b.inductors) or "none")
        )
    comp = result.compensation.get(d.name)
    if comp is not None:
        for c in (x for x in comp[:2] if x is not None):
            out.append(
                f"    whole-patch drift +/-{cfg.compensation.drift:.0%} (one patch), {c.name}: worst {c.worst:.1%} of "
                f"Eq. (6) (at {c.worst_drift:+.2%}), nominal {c.nominal:.1%}, {'stable' if c.stable else 'NOT stable'}"
                + (
                    ""
                    if not c.variant_worst
                    else "; if the patch follows another model variant: worst "
                    + f"{min(w for _, w, _ in c.variant_worst):.1%}"
                )
            )
            if c.budget is not None:
                out.append(f"      {c.budget.text()}")
            if c is comp[1] and c.built is not None and c.built.built.nics():
                from shuntcircuit.design.hardware import failsafe_for

                fs = failsafe_for(c.built)
                out.append(
                    f"      fail-safe in {d.name}_scheduled_build.cir: an NIC output beyond +/-{fs.v_threshold:.3g} V "
                    f"for {fs.t_hold:.3g} s (a state off, growing) latches the shunt passive ({fs.r_safe:.3g} ohm "
                    "across the patch) until reset (docs/hardware.md)"
                )
        if comp[1] is None and cfg.compensation.option == "scheduled":
            co = cfg.compensation
            tried = (co.states,) if co.states is not None else co.state_choices
            out.append(
                "    scheduled compensation: none designed (no state design passed the checks with "
                f"{' or '.join(str(k) for k in tried)} states; the fixed shunt above stands)"
            )
    if d.impact is not None:
        out.append("    " + impact_text(d.impact))
    if d.hot_plug:
        out.append("    " + hot_plug_text(d.hot_plug, d.Cp, d.impact))
    elif not b.built.actives():
        out.append("    hot plug: a passive shunt (no op-amp), nothing to latch")
    if d.spice_vs_model:
        build = "" if d.spice_build_vs_model is None else f", netlist for building {d.spice_build_vs_model:.1e}"
        out.append(
            f"    ngspice vs the model: {len(d.spice_vs_model)} netlists to {max(d.spice_vs_model.values()):.1e}{build}"
        )
    out += [f"    NOTE: {n}" for n in b.notes]
    return out


def hot_plug_text(plugs, Cp: float, impact=None) -> str:
    """One line for the hot plugs of a netlist for building: the charge, the outcome per leak, the recovery time,
    the largest voltage on an op-amp input pin; ``impact`` (:class:`~shuntcircuit.design.results.ImpactCheck`)
    when the charge is the patch's open-circuit voltage under the stated knock."""
    v0 = plugs[0].v0

    def one(h) -> str:
        leak = "no leak" if h.leak is None else f"leak {h.leak:.3g} ohm"
        if h.state != "recovered":
            return f"{leak}: {h.state.upper()}"
        if h.released:
            return f"{leak}: recovers, the supervisor releasing at {1e3 * h.released:.1f} ms"
        return f"{leak}: recovers, off the rails after {1e3 * h.last_on_rail:.1f} ms"

    why = (
        "the op-amps' supply" if impact is None else f"its open-circuit voltage under the {impact.impulse:g} N s knock"
    )
    pins = max((h.input_peak for h in plugs if h.input_peak == h.input_peak), default=math.nan)
    return (
        f"hot plug (ngspice, blocked patch charged to {v0:.3g} V = {1e6 * v0 * Cp:.2f} uC, {why}; latch "
        "supervisor and input clamps in the netlist): "
        + "; ".join(one(h) for h in plugs)
        + ("" if pins != pins else f"; op-amp input pins at most {pins:.2f} V")
    )


def impact_text(c) -> str:
    """One line for the knock on the plate (:class:`~shuntcircuit.design.results.ImpactCheck`): the stated pulse,
    the patch's open-circuit voltage, the outcome with the netlists for building, the largest impulse recovered."""
    head = (
        f"impact (ngspice, whole system: half-sine {c.impulse:g} N s over {1e3 * c.duration:g} ms at "
        f"({c.point[0]:.3g}, {c.point[1]:.3g}) m): open-circuit voltage {c.open_circuit_voltage:.2f} V"
    )
    if c.stated is None:
        return head + "; the netlists for building not run"
    lo, hi = c.bracket
    largest = (
        f"largest recovered {c.largest:.3g} N s (not recovered: {'none tried' if hi is None else f'{hi:.3g} N s'}"
        + (
            ""
            if c.undecided is None
            else f"; {c.undecided:.3g} N s undecided: ngspice did not finish or still switching"
        )
        + f"; plate modes to {c.f_modes:g} Hz, the rest lumped)"
    )
    rec = "" if c.recovery_time != c.recovery_time else f", back to normal after {1e3 * c.recovery_time:.0f} ms"
    return head + f"; with the netlists for building on all patches: {c.stated.state}; " + largest + rec


def rejection_text(r) -> str:
    """One line for a :class:`~shuntcircuit.design.results.Rejection`: whose, which design, which check, why."""
    share = "" if math.isnan(r.fraction) else f" ({r.fraction:.0%} of the Eq. (6) reduction)"
    return (
        f"{r.who}: {r.design}{share}: {r.check_text}"
        + (f" ({r.detail})" if r.detail else "")
        + (f"; would pass with {r.remedy}" if r.remedy else "")
    )


def _values(oneport) -> str:
    return "(" + ", ".join(f"{k} = {x:.4g}" for k, x in oneport.values().items()) + ")"


UNITS = {
    "frequency (keys *_hz, f_*, band)": "Hz",
    "capacitance (Cp, Co, Cn, values)": "F",
    "resistance, impedance (Ro)": "ohm",
    "inductance (Lo1, Lo2)": "H",
    "length (Lx, Ly, h, x, y, a, b, thickness)": "m",
    "Young's modulus E": "Pa",
    "density rho": "kg/m^3",
    "rates, real parts of poles (max_real, sigma_per_s, decay_margin)": "1/s",
    "time (timings_s)": "s",
    "drift (every key holding 'drift': drift, drift_range, cp_drift, drift_margin; also margin)": (
        "relative change of Cp as a fraction (0.05 = +5 %), never percent"
    ),
    "errors, efficiencies, fractions (rms_*, *_rel_error, efficiency, fraction_*)": "fraction (dimensionless)",
    "gains (A0)": "V/V",
    "GBW": "Hz",
}
"""The ``units`` block of ``summary.json``: one unit per quantity kind (drifts are fractions everywhere in
the JSON; only the human-readable ``summary.txt`` shows them in percent)."""


def absolute_source(source) -> str:
    """``source`` of a configuration as recorded: a file path made absolute; a description (``<...>``, e.g.
    the built-in benchmark) as it is."""
    src = str(source)
    if src.startswith("<"):
        return src
    return str(Path(src).resolve())


def _asdict(obj) -> dict:
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return dataclasses.asdict(obj)
    return {k: v for k, v in vars(obj).items() if not k.startswith("_")}


def design_inputs(cfg) -> dict:
    """The inputs of a design job: plate, material, patches, band and every options block (SI units).

    Parameters
    ----------
    cfg : DesignConfig

    Returns
    -------
    dict
        ``plate`` (Lx, Ly, h in m, E in Pa, nu, rho in kg/m^3, eta), ``material`` (all its fields, with its
        ``name``), ``patches`` (name, x, y, a, b, thickness in m), ``band`` (Hz), ``fit``, ``opamp``,
        ``stability``, ``search`` and ``ensemble`` options.
    """
    pl = cfg.plate
    material = _asdict(cfg.material)
    material.setdefault("name", getattr(cfg.material, "name", None))
    return {
        "plate": {k: getattr(pl, k) for k in ("Lx", "Ly", "h", "E", "nu", "rho", "eta")},
        "material": material,
        "patches": [
            {
                "name": p.name,
                "x": p.geometry.x,
                "y": p.geometry.y,
                "a": p.geometry.a,
                "b": p.geometry.b,
                "thickness": p.thickness,
                "C_blocked_measured": p.C_blocked,
                "C_lowfreq_measured": p.C_lowfreq,
                **({} if p.admittance is None else {"admittance": _asdict(p.admittance)}),
            }
            for p in cfg.patches
        ],
        "band": _asdict(cfg.band),
        "fit": _asdict(cfg.fit),
        "opamp": _asdict(cfg.opamp),
        "stability": _asdict(cfg.stability),
        "search": _asdict(cfg.search),
        "ensemble": _asdict(cfg.ensemble),
    }


def summary_dict(result, manifest: dict | None = None) -> dict:
    """JSON-ready summary for scripts.

    Parameters
    ----------
    result : DesignResult
        From :func:`shuntcircuit.design.job.design`.
    manifest : dict, optional
        The files of this run (:func:`make_manifest`), recorded under ``manifest``.

    Returns
    -------
    dict
        ``design``, ``source`` (absolute path, or ``<built-in benchmark>``), ``version``, ``units`` (one unit
        per quantity kind, :data:`UNITS`: SI units; every drift a fraction, never percent), ``inputs``
        (:func:`design_inputs`), ``manifest``, ``patches`` (one ``recommended`` each: the job's decision; the
        search's one-patch order is ``candidates.ranking``) and the all-patches evidence; with patches
        identified from their measured admittance, ``identified`` (patch -> the identified values with their
        standard uncertainties, what the checks hold, the closest variant: ``IdentifiedPatch.as_dict``).
    """
    cfg = result.config
    identified = identified_dict(_identified(result))
    return jsonable(
        {
            **({"identified": identified} if identified else {}),
            "design": cfg.name,
            "source": absolute_source(cfg.source),
            "version": __version__,
            "units": UNITS,
            "inputs": design_inputs(cfg),
            "manifest": manifest,
            "f_mof2_hz": result.f_mof2,
            "fit_band_hz": list(result.fit_band),
            "patches": [_patch_dict(d) for d in result.patches],
            "coupled_fitted": result.coupled_fitted.to_dict(),
            "decay_margin_recommended": _decay_dict(result),
            "modal_recommended": None if result.modal_recommended is None else result.modal_recommended.to_dict(),
            "band_averages": {n: ba.to_dict() for n, ba in result.band_averages.items()},
            "model_variants": _variants_dict(result),
            "modal_built": None if result.built_modal is None else result.built_modal.to_dict(),
            "modal_built_model_variants": {n: c.to_dict() for n, c in result.built_modal_variants.items()},
            "modal_built_whole_patch": [
                {"whole_patch_drift": delta, "stable": c.stable, "check": c.to_dict()}
                for delta, c in sorted(result.built_whole_patch.items())
            ],
            "coupled_recommended": [
                {"cp_drift": d, "verdict": v.to_dict()}
                for d, v in zip(result.drifts, result.coupled_recommended, strict=False)
            ],
            "rejected": [r.to_dict() for r in result.rejected],
            "remarks": [r.to_dict() for r in result.remarks],
            "compensation": {name: _compensation_dict(*c) for name, c in result.compensation.items()},
            "timings_s": result.timings,
        }
    )


def identified_dict(identified) -> dict:
    """The ``identified`` block of ``summary.json``: patch name -> ``IdentifiedPatch.as_dict()`` (SI).

    Parameters
    ----------
    identified : sequence of (IdentifiedPatch or None)
        :attr:`~shuntcircuit.design.results.Targets.identified`.

    Returns
    -------
    dict
        Empty when no patch was identified.
    """
    return {x.name: x.as_dict() for x in identified if x is not None}


def _choice_dict(c) -> dict | None:
    """One :class:`~shuntcircuit.design.results.ShuntChoice` (the fit or the recommended shunt)."""
    if c is None:
        return None
    return {
        "label": c.label,
        "stable_blocked_loop": c.stable,
        "verdict_blocked_loop": c.verdict.to_dict(),
        "rms_relative_error": c.rms_relative_error,
        "efficiency": c.efficiency,
        "fraction_of_eq6_db": c.fraction,
        "values": c.oneport.values(),
        "realised_verdict_blocked_loop": (c.realised_verdict.to_dict() if c.realised_verdict is not None else None),
        "as_built": c.as_built.to_dict() if c.as_built is not None else None,
        "fallback": c.candidate is not None and c.candidate.fallback,
        "passive": c.candidate is not None and c.candidate.passive,
    }


def _patch_dict(d) -> dict:
    return {
        "name": d.name,
        "x": d.patch.geometry.x,
        "y": d.patch.geometry.y,
        "Cp": d.Cp,
        "fit": {"values": d.fit.values, "rms_relative_error": d.fit.rms_relative_error},
        "fitted": _choice_dict(d.fitted),
        "recommended": _choice_dict(d.recommended),
        "goal": GOAL,
        "goal_met": None if d.recommended is None else bool(d.recommended.fraction >= GOAL),
        "candidates": d.report.to_dict() if d.report is not None else None,
        "netlists": {k: str(p) for k, p in d.netlists.items()},
        "ngspice_vs_model_max_rel_error": d.spice_vs_model,
        "as_built": None if d.built is None else d.built.to_dict(),
        "build_files": {k: str(p) for k, p in d.build_files.items()},
        "ngspice_build_vs_model_max_rel_error": d.spice_build_vs_model,
        "hot_plug": [
            {
                "v0_V": h.v0,
                "leak_ohm": h.leak,
                "state": h.state,
                "last_on_rail_s": h.last_on_rail,
                "released_s": h.released,
                "input_pin_peak_V": h.input_peak,
            }
            for h in d.hot_plug
        ],
        "impact": None
        if d.impact is None
        else {
            "impulse_N_s": d.impact.impulse,
            "duration_s": d.impact.duration,
            "point_m": list(d.impact.point),
            "open_circuit_voltage_V": d.impact.open_circuit_voltage,
            "stated_state": None if d.impact.stated is None else d.impact.stated.state,
            "stated_recovery_s": None if d.impact.stated is None else d.impact.stated.recovery_time,
            "largest_recovered_N_s": d.impact.largest,
            "bracket_N_s": list(d.impact.bracket),
            "recovery_s": d.impact.recovery_time,
            "undecided_N_s": d.impact.undecided,
            "plate_modes_to_hz": d.impact.f_modes,
        },
        "ngspice_vs_target_rms_rel_error": d.spice_vs_target,
    }


def _decay_dict(result) -> dict | None:
    dm = result.decay_recommended
    if dm is None:
        return None
    return {
        "sigma_per_s": dm.sigma,
        "met": dm.stable,
        "modes_slower": dm.n_zeros,
        "model_variants": {n: {"met": d.stable, "modes_slower": d.n_zeros} for n, d in result.decay_variants.items()},
    }


def _variants_dict(result) -> dict:
    return {
        name: {
            "values": vals,
            "check": chk.to_dict(),
            "modal_check": result.modal_variants[name].to_dict() if name in result.modal_variants else None,
        }
        for name, (vals, chk) in result.variants.items()
    }


def _compensation_dict(fixed, c, table) -> dict:
    return {
        "fixed": fixed.to_dict(),
        "compensated": None if c is None else c.to_dict(),
        "schedule": [
            {
                "state": r.state,
                "temperature_degC": list(r.temperature),
                "drift": list(r.drift),
                "gain": r.gain,
                "code": r.code,
                "R2_ohm": r.R2,
            }
            for r in table
        ],
    }


def write_summary(result, out_dir, files=(), netlist_dir=None) -> dict[str, Path]:
    """Write ``summary.txt`` and ``summary.json`` into ``out_dir`` (atomically), ``summary.json`` last and
    with the run's manifest (:func:`make_manifest`): these two, ``files`` and the design's netlists.

    Parameters
    ----------
    result : DesignResult
        From :func:`shuntcircuit.design.job.design`.
    out_dir : str or pathlib.Path
        Output directory (created when missing).
    files : iterable of path
        The other files this run wrote into ``out_dir`` (the figures of :func:`write_figures`).
    netlist_dir : path, optional
        The folder holding the design's netlists (default ``result.netlist_dir``; give it when they were
        copied elsewhere).

    Returns
    -------
    dict of str to pathlib.Path
        File name -> written path.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    netlist_dir = result.netlist_dir if netlist_dir is None else Path(netlist_dir)
    netlists = [Path(p).name for d in result.patches for p in (*d.netlists.values(), *d.build_files.values())]
    manifest = make_manifest(out_dir, [*files, "summary.txt", "summary.json"], netlist_dir, netlists)
    paths = {"summary.txt": write_text_atomic(out_dir / "summary.txt", summary_text(result) + "\n")}
    paths["summary.json"] = write_text_atomic(
        out_dir / "summary.json", json.dumps(summary_dict(result, manifest), indent=2, sort_keys=True) + "\n"
    )
    return paths


# ---------------------------------------------------------------------------------------------------------
# the outputs of one run as a set: a manifest in summary.json, and the files of the previous run it
# does not write again removed after it succeeded

GENERATED_HEADER = "* generated by shuntcircuit"
"""Netlists written by shuntcircuit carry this line in their header (:func:`shuntcircuit.spice.writer`)."""

# what write_summary, write_figures and the co-simulation after the design ([cosim] after_design) write
_OUT_PATTERNS = ("summary.txt", "summary.json", "*.png", "cosim/system.cir", "cosim/cosim.json")


def make_manifest(out_dir, out_files, netlist_dir=None, netlist_files=()) -> dict:
    """The files of one design run: ``out`` relative to ``out_dir`` (summaries, figures) and ``netlists``
    relative to ``netlist_dir`` (``<netlists>/<design name>/``), with both folders as absolute paths.

    Parameters
    ----------
    out_dir : path
    out_files : iterable of path
        Files in ``out_dir`` (absolute, or relative to it).
    netlist_dir : path, optional
    netlist_files : iterable of path
        Files in ``netlist_dir`` (absolute, or relative to it).

    Returns
    -------
    dict
        ``out_dir``, ``out`` (sorted names), ``netlist_dir`` (None without netlists), ``netlists``.
    """
    out_dir = Path(out_dir).resolve()

    def rel(folder, p):
        p = Path(p)
        return (p.resolve().relative_to(folder) if p.is_absolute() else p).as_posix()

    nd = None if netlist_dir is None else Path(netlist_dir).resolve()
    return {
        "out_dir": str(out_dir),
        "out": sorted({rel(out_dir, p) for p in out_files}),
        "netlist_dir": None if nd is None else str(nd),
        "netlists": [] if nd is None else sorted({rel(nd, p) for p in netlist_files}),
    }


def read_manifest(out_dir) -> dict | None:
    """The manifest recorded in ``out_dir/summary.json`` by an earlier run; None when there is none (no file,
    not JSON, or written before manifests existed)."""
    try:
        data = json.loads((Path(out_dir) / "summary.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    m = data.get("manifest") if isinstance(data, dict) else None
    return m if isinstance(m, dict) else None


def is_generated_netlist(path) -> bool:
    """Whether ``path`` is a netlist written by shuntcircuit: the ``* generated by shuntcircuit`` header line
    among its first lines."""
    try:
        with open(path, encoding="ascii", errors="replace") as fh:
            head = [fh.readline() for _ in range(8)]
    except OSError:
        return False
    return any(line.startswith(GENERATED_HEADER) for line in head)


def _inside(folder: Path, name) -> Path | None:
    """``folder/name`` when ``name`` is a plain relative path to a regular file (no symlink) inside ``folder``."""
    if not isinstance(name, str) or not name:
        return None
    rel = Path(name)
    if rel.is_absolute() or ".." in rel.parts:
        return None
    p = folder / rel
    if p.is_symlink() or not p.is_file():
        return None
    try:
        p.resolve().relative_to(folder.resolve())
    except ValueError:
        return None
    return p


def remove_stale_outputs(previous: dict | None, current: dict) -> list[Path]:
    """After a run succeeded: remove the files of the previous run of the same job that this run did not
    write, so that every output folder holds one run's set (no old recommended netlist beside a new
    NOT-STABLE fit, no figure of a patch that is gone).

    Removed: in ``current["out_dir"]``, the summaries and figures ``previous["out"]`` lists that
    ``current["out"]`` does not; in ``current["netlist_dir"]``, every ``*.cir`` written by shuntcircuit (its
    ``* generated by shuntcircuit`` header) that ``current["netlists"]`` does not list. A file shuntcircuit did
    not write (a netlist without the header, any other file) is never touched.

    Parameters
    ----------
    previous : dict or None
        :func:`read_manifest` of the output folder before the run (None: nothing listed).
    current : dict
        The manifest of this run (:func:`read_manifest` after it, or :func:`make_manifest`).

    Returns
    -------
    list of pathlib.Path
        The removed files.
    """
    removed: list[Path] = []
    out_dir = Path(current["out_dir"])
    keep = set(current.get("out") or ())
    for name in (previous or {}).get("out") or ():
        if name in keep or not any(Path(str(name)).match(pat) for pat in _OUT_PATTERNS):
            continue
        p = _inside(out_dir, name)
        if p is not None:
            p.unlink()
            removed.append(p)
    if current.get("netlist_dir"):
        nd = Path(current["netlist_dir"])
        keep = set(current.get("netlists") or ())
        stale = {p.name for p in nd.glob("*.cir")} if nd.is_dir() else set()  # (.csv, .lib: when listed)
        prev = previous or {}
        listed: set = set()
        if prev.get("netlist_dir") and Path(prev["netlist_dir"]).resolve() == nd.resolve():
            listed = {str(n) for n in prev.get("netlists") or ()}
            stale |= listed
        for name in sorted(stale - keep):
            p = _inside(nd, name)
            # a netlist by its header; a bill of materials only when the previous manifest listed it
            if p is not None and (
                (p.suffix == ".cir" and is_generated_netlist(p)) or (p.suffix in (".csv", ".lib") and name in listed)
            ):
                p.unlink()
                removed.append(p)
    return removed


def write_figures(result, out_dir, ensemble: bool = True) -> dict[str, Path]:
    """Figures 3, 8 and 11 analogues as PNG in ``out_dir``, and the recommended shunt against the drift
    criterion (``drift_<patch>.png``).

    Parameters
    ----------
    result : DesignResult
        From :func:`shuntcircuit.design.job.design`.
    out_dir : str or pathlib.Path
        Output directory (created when missing).
    ensemble : bool
        Also compute the Monte Carlo mobility ensemble and draw the Fig. 8 analogue.

    Returns
    -------
    dict of str to pathlib.Path
        File name -> written path.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from shuntcircuit.mechanics.mobility import line_moment_mobility_ensemble
    from shuntcircuit.plots import mobility as pmob
    from shuntcircuit.plots import target as ptar

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    cfg = result.config
    paths = {}

    fig = ptar.plot_energy_ratio(cfg.plate, result.f, N=(1, 2, 4, 6))
    paths["fig3_energy_ratio.png"] = _save(fig, out_dir / "fig3_energy_ratio.png", plt)

    if ensemble:
        g = cfg.patches[0].geometry
        ens = line_moment_mobility_ensemble(
            cfg.plate, g, result.f, n=cfg.ensemble.n, seed=cfg.ensemble.seed, randomisation=cfg.ensemble.randomisation
        )
        fig = pmob.plot_fig8(ens, title=f"{cfg.patches[0].name}: effective line-moment mobility (Fig. 8)")
        paths["fig8_mobility.png"] = _save(fig, out_dir / "fig8_mobility.png", plt)

    for d in result.patches:
        fig = fit_figure(result, d)
        paths[f"fig11_fit_{d.name}.png"] = _save(fig, out_dir / f"fig11_fit_{d.name}.png", plt)

    d = next((d for d in result.patches if d.recommended is not None and d.report is not None), None)
    if d is not None:  # the recommended shunt as built against the drift criterion (first such patch)
        from shuntcircuit.circuits import realise
        from shuntcircuit.plots import stability as pstab
        from shuntcircuit.stability.as_built import opamp_models
        from shuntcircuit.stability.nyquist import drift_curve

        host = d.report.host
        f = np.geomspace(1.0, 1e8, 6000)
        curves = []
        for A0, GBW in opamp_models(cfg.opamp.A0, cfg.opamp.GBW, cfg.stability.gbw_spread):
            built = realise(d.recommended.oneport) if A0 is None else realise(d.recommended.oneport, A0=A0, GBW=GBW)
            curves.append(
                (
                    "ideal op-amps" if A0 is None else f"GBW {GBW:.3g} Hz",
                    drift_curve(host.nyquist_source(), built, f, host.Cp),
                )
            )
        fig = pstab.plot_drift_criterion(
            curves,
            cfg.stability.required_drift,
            title=f"{d.name}: {d.recommended.label} (NICs), one patch, infinite plate",
        )
        paths[f"drift_{d.name}.png"] = _save(fig, out_dir / f"drift_{d.name}.png", plt)
    return paths


def fit_figure(result, d):
    """The Fig. 11 analogue of one patch: the Eq. (22) target and the Eq. (38) fit (the paper's method) and,
    beside them, the recommended stable design (dash-dotted) when there is one.

    Parameters
    ----------
    result : DesignResult
    d : PatchDesign
        One of ``result.patches``.

    Returns
    -------
    matplotlib.figure.Figure
        Two panels, real and imaginary part of the impedance (ohm) against frequency (Hz).
    """
    from shuntcircuit.plots import fitting as pfit

    rec = d.recommended
    fig = pfit.plot_fit(
        result.f,
        d.Z_target,
        d.fit.oneport.impedance(result.f),
        band=result.fit_band,
        title=f"{d.name}: Eq. (22) target vs Eq. (38) fit"
        + (f" and the recommended {rec.label}" if rec is not None else " (no recommended design)"),
        label="Eq. (38) fit" + ("" if d.fitted.stable else " (NOT stable)"),
    )
    if rec is not None:
        Z = rec.oneport.impedance(result.f)
        axes = [a for a in fig.axes if a.get_lines()][:2]
        for ax, part in zip(axes, (np.real, np.imag), strict=False):
            ax.plot(
                result.f,
                part(Z),
                "-.",
                color="tab:green",
                lw=1.4,
                label=f"recommended: {rec.label} (RMS rel. err. {100 * rec.rms_relative_error:.2g} %)",
            )
        if axes:
            axes[0].legend(fontsize="small")
    return fig


def _save(fig, path: Path, plt) -> Path:
    from shuntcircuit.plots._common import save_figure

    try:
        return save_figure(fig, path, dpi=110)
    finally:
        plt.close(fig)
