"""The main job: plate and patches in, verified shunt designs out (``run_design``), stage by stage::

    targets (targets) -> fits and their verdicts (targets) -> search and set verification (verify)
      -> as built and whole-patch drift (build) -> netlists and ngspice (files)

It returns a :class:`~shuntcircuit.design.results.DesignResult`; :mod:`shuntcircuit.design.report` turns it into
tables, JSON and figures. Computation here never imports plotting. SI units throughout.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

from shuntcircuit.config import DesignConfig
from shuntcircuit.design.build import build_stage, compensation_stage
from shuntcircuit.design.files import (
    _compare_build_netlists,
    _write_build_files,
    _write_patch_netlists,
    compare_with_ngspice,
)
from shuntcircuit.design.remarks import _fraction_remarks, edge_remarks, fit_remarks
from shuntcircuit.design.results import DesignResult, PatchDesign, Recommendation, _quiet
from shuntcircuit.design.targets import check_fits, compute_targets, fit_targets
from shuntcircuit.design.verify import recommend_shunts
from shuntcircuit.transducer.piezo import MODEL_VARIANTS


def _progress_default(msg: str) -> None:
    import sys

    print(msg, file=sys.stderr, flush=True)


def run_design(
    config: DesignConfig,
    netlist_dir: str | Path | None = None,
    *,
    spice: bool = True,
    recommend: bool = True,
    progress: Callable[[str], None] | None = _progress_default,
) -> DesignResult:
    """Run the whole design chain for ``config``: :func:`compute_targets`, :func:`fit_targets`,
    :func:`check_fits`, :func:`recommend_shunts`, the netlists, :func:`compare_with_ngspice`.

    Parameters
    ----------
    config : DesignConfig
        From :func:`shuntcircuit.config.load_config` or :func:`~shuntcircuit.config.benchmark_config`.
    netlist_dir : path, optional
        Netlists go to ``netlist_dir/<design name>/``; None writes none (and skips the ngspice check).
    spice : bool
        Run the ngspice AC sweep of every written netlist against its symbolic model.
    recommend : bool
        Search and verify stable alternatives (:func:`recommend_shunts`).
    progress : callable or None
        Called with one line per stage (default: print to stderr).

    Returns
    -------
    DesignResult
    """
    say = progress or _quiet
    timings: dict[str, float] = {}
    cpu: dict[str, float] = {}
    t_all, c_all = time.perf_counter(), time.process_time()
    t0 = [t_all, c_all]

    def lap(name):
        now, cnow = time.perf_counter(), time.process_time()
        timings[name], cpu[name] = now - t0[0], cnow - t0[1]
        t0[0], t0[1] = now, cnow

    plate = config.plate
    if config.opamp.model_file is not None:  # a refused or missing library fails here, before any computation
        from shuntcircuit.spice.reader import read_opamp_library
        from shuntcircuit.spice.writer import vendor_wrapper_subckt

        vendor_wrapper_subckt("CHECK", read_opamp_library(config.opamp.model_file, config.opamp.subckt), 15.0)
    targets = compute_targets(config)
    say(
        f"[design {config.name}] plate {plate.Lx} x {plate.Ly} x {plate.h} m, f(MOF=2) = {targets.f_mof2:.1f} Hz; "
        f"fit band {targets.band[0]:.1f}-{targets.band[1]:.0f} Hz; {len(targets.patches)} patches"
    )
    say(f"  targets: Eq. (22) from the {config.fit.target}-plate Y_L; Cp = {targets.Cp[0] * 1e9:.2f} nF")
    remarks = edge_remarks(config, targets)
    for text in remarks:
        say(f"  remark: {text}")
    lap("targets")
    fits = fit_targets(config, targets, say)
    for text in fit_remarks(targets.names, fits):
        say(f"  remark: {text}")
        remarks.append(text)
    lap("fits")
    fitted, coupled_fitted = check_fits(config, targets, fits, say)
    lap("stability")
    if recommend:
        rec = recommend_shunts(config, targets, say, fits)
    else:
        rec = Recommendation(
            (None,) * len(fits),
            (None,) * len(fits),
            drifts=(0.0, -config.stability.required_drift, config.stability.required_drift),
        )
    for text in _fraction_remarks(targets, fitted, rec.recommended):
        say(f"  remark: {text}")
        remarks.append(text)
    lap("recommend")
    built, built_modal, built_modal_variants = (
        build_stage(config, targets, rec, say) if recommend else ((None,) * len(fits), None, {})
    )
    modal_ok = (built_modal is None or built_modal.stable) and all(c.stable for c in built_modal_variants.values())
    failed = [b for b in built if b is not None and (not b.stable or not modal_ok or b.clips)]
    for b in failed:
        why = "clips at the stated vibration level" if b.clips else "is NOT stable over the drift range and leaks"
        bad = [n for n, c in b.variants.items() if not c.stable]
        if bad and b.check.stable and not b.clips:
            why = f"is NOT stable over the drift range and leaks under the model variant(s) {', '.join(bad)}"
        rec = replace(
            rec,
            rejected=(
                *rec.rejected,
                f"{b.name}: {rec.recommended[targets.names.index(b.name)].label}: as built ({b.part}, standard "
                f"values, trims, leak) it {why}: not recommended",
            ),
        )
    if failed:
        # a design is recommended only as it would be built: none of the set survives when one fails
        rec = replace(rec, recommended=(None,) * len(rec.recommended))
        say("  recommended: NONE (the recommended set failed as built: " + ", ".join(b.name for b in failed) + ")")
    lap("build")
    # the compensation is designed on request; the fixed shunt's whole-patch drift is always checked
    comp_config = (
        config
        if config.compensation.enabled
        else replace(config, compensation=replace(config.compensation, option="fixed"))
    )
    compensated = compensation_stage(comp_config, targets, rec, say, built) if recommend else {}
    lap("compensation")
    variants = {}
    if recommend and rec.recommended[0] is not None:
        from shuntcircuit.design.hardware import variant_checks

        # the model spread (moment arm, membrane term) on the first patch, as the search checked it
        first = rec.recommended[0]
        cand = next(
            (c for c in rec.reports[0].candidates if c.shunt is not None and repr(c.shunt) == repr(first.oneport)),
            None,
        )
        known = {MODEL_VARIANTS[0][0]: first.as_built, **({} if cand is None else cand.variants)}
        one = {k: x[0] for k, x in targets.patch_values().items()}
        variants = variant_checks(
            config.plate,
            targets.patches[0],
            first.oneport,
            targets.band,
            values=[(MODEL_VARIANTS[0][0], one)]
            + [(n, {k: x[0] for k, x in vals.items()}) for n, vals in targets.variant_values()],
            A0=config.opamp.A0,
            GBW=config.opamp.GBW,
            spread=config.stability.gbw_spread,
            leaks=config.hardware.leak_values,
            drift=config.stability.required_drift,
            margin=config.stability.drift_margin,
            n_patches=len(targets.patches),
            known={k: c for k, c in known.items() if c is not None},
        )
        for vname, (_, chk) in variants.items():
            say(
                f"  model variant {vname} ({targets.names[0]}, one patch, infinite plate): {chk.status}, Cp drift "
                + ("none" if chk.drift_range is None else "{:+.2%} .. {:+.2%}".format(*chk.drift_range))
                + f", {chk.fraction:.0%} of Eq. (6)"
            )
    averages = {}
    if recommend:
        from shuntcircuit.transducer import bands

        for name, r, p, em in zip(
            targets.names, rec.recommended, targets.patches, targets.electromechanics, strict=True
        ):
            if r is not None:
                averages[name] = bands.band_averages(
                    config.plate,
                    len(targets.patches),
                    bands.shunt_efficiency(config.plate, p, r.oneport, em),
                    targets.band,
                    label=f"{name} recommended",
                    lower_name="f(MOF=2)" if config.band.fit_from == "mof2" else "band.fit_from",
                )
    lap("variants")
    netlists: list[dict] = [{} for _ in fits]
    out_dir = None
    if netlist_dir is not None:
        out_dir = Path(netlist_dir) / config.name
        out_dir.mkdir(parents=True, exist_ok=True)
        netlists = [
            _write_patch_netlists(out_dir, name, fc, rc, coupled_fitted, config, Cp, rec.modal)
            for name, fc, rc, Cp in zip(targets.names, fitted, rec.recommended, targets.Cp, strict=True)
        ]
    build_files: list[dict] = [{} for _ in fits]
    if netlist_dir is not None:
        build_files = [
            _write_build_files(out_dir, b, config, Cp, built_modal) if b is not None else {}
            for b, Cp in zip(built, targets.Cp, strict=True)
        ]
        for files, name, Cp in zip(build_files, targets.names, targets.Cp, strict=True):
            _, c, table = compensated.get(name, (None, None, ()))
            if c is not None and c.built is not None and table:
                # the scheduled design as built: its netlist (unit gain), BOM with the trim parts, code table
                files.update(
                    _write_build_files(
                        out_dir, c.built, config, Cp, c.built_modal, table, stem=f"{name}_scheduled", valid=c.stable
                    )
                )
    lap("netlists")
    agreement, vs_target = ([{} for _ in fits], [{} for _ in fits])
    build_agreement: list = [None for _ in fits]
    if netlist_dir is not None and spice:
        agreement, vs_target = compare_with_ngspice(targets, netlists, say)
        build_agreement = _compare_build_netlists(targets, built, build_files, say)
    lap("ngspice")
    designs = tuple(
        PatchDesign(name, p, Cp, Zt, res, fc, rc, rep, {k: v[0] for k, v in nl.items()}, ag, vt, b, bf, ba)
        for name, p, Cp, Zt, res, fc, rc, rep, nl, ag, vt, b, bf, ba in zip(
            targets.names,
            targets.patches,
            targets.Cp,
            targets.Z_target,
            fits,
            fitted,
            rec.recommended,
            rec.reports,
            netlists,
            agreement,
            vs_target,
            built,
            build_files,
            build_agreement,
            strict=True,
        )
    )
    timings["total"], cpu["total"] = time.perf_counter() - t_all, time.process_time() - c_all
    return DesignResult(
        config,
        targets.f,
        targets.f_mof2,
        targets.band,
        designs,
        coupled_fitted,
        rec.coupled,
        timings,
        out_dir,
        rec.rejected,
        rec.modal,
        rec.drifts,
        rec.decay,
        tuple(remarks),
        cpu,
        built=tuple(built),
        built_modal=built_modal,
        built_modal_variants=built_modal_variants,
        compensation=compensated,
        variants=variants,
        modal_variants=dict(rec.modal_variants) if recommend else {},
        band_averages=averages,
        decay_variants=dict(rec.decay_variants) if recommend else {},
    )
