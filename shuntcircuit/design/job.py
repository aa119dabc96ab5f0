"""The main job: plate and patches in, verified shunt designs out (:func:`design`), stage by stage::

    targets (targets) -> fits and their verdicts (targets) -> search, set verification and the set as built
      (verify, build) -> whole-patch drift (build) -> netlists and ngspice (files)

Each stage is a function with a typed result and makes its own decision; the job only runs them in order and
assembles one :class:`~shuntcircuit.design.results.PatchDesign` per patch. Progress goes to the
``shuntcircuit.design`` logger. :mod:`shuntcircuit.design.report` turns the result into tables, JSON and
figures. Computation here never imports plotting. SI units throughout.
"""

from __future__ import annotations

import logging
import tempfile
import time
from dataclasses import replace
from pathlib import Path

from shuntcircuit.config import DesignConfig
from shuntcircuit.design.build import compensation_stage
from shuntcircuit.design.files import (
    _bench_transients,
    _compare_build_netlists,
    _write_build_files,
    _write_patch_netlists,
    compare_with_ngspice,
)
from shuntcircuit.design.remarks import _fraction_remarks, edge_remarks, fit_remarks
from shuntcircuit.design.results import DesignResult, PatchDesign, Recommendation
from shuntcircuit.design.targets import check_fits, compute_targets, fit_targets, with_identified_uncertainty
from shuntcircuit.design.verify import recommend_shunts
from shuntcircuit.stability.nyquist import format_drift_range

log = logging.getLogger("shuntcircuit.design")


class _Clock:
    """Wall and CPU time per stage, in the order run."""

    def __init__(self):
        self.wall: dict[str, float] = {}
        self.cpu: dict[str, float] = {}
        self._t0 = self._start = (time.perf_counter(), time.process_time())

    def lap(self, name: str) -> None:
        now = (time.perf_counter(), time.process_time())
        self.wall[name], self.cpu[name] = now[0] - self._t0[0], now[1] - self._t0[1]
        self._t0 = now

    def total(self) -> None:
        now = (time.perf_counter(), time.process_time())
        self.wall["total"], self.cpu["total"] = now[0] - self._start[0], now[1] - self._start[1]


def design(
    config: DesignConfig,
    netlist_dir: str | Path | None = None,
    *,
    spice: bool = True,
    recommend: bool = True,
) -> DesignResult:
    """Design, verify and netlist the shunts of every patch of ``config``.

    Parameters
    ----------
    config : DesignConfig
        From :func:`shuntcircuit.config.load_config` or :func:`~shuntcircuit.config.benchmark_config`.
    netlist_dir : path, optional
        Netlists go to ``netlist_dir/<design name>/``; None keeps them in memory only
        (:meth:`~shuntcircuit.design.results.PatchDesign.netlist_text`, :meth:`DesignResult.write
        <shuntcircuit.design.results.DesignResult.write>`; the ngspice check runs on a temporary copy).
    spice : bool
        Run the ngspice AC sweep of every netlist against its symbolic model.
    recommend : bool
        Search, verify and build stable alternatives (:func:`~.verify.recommend_shunts`); False: the targets,
        the Eq. (38) fit, its verdicts and its netlists only (``--fit-only``, seconds).

    Returns
    -------
    DesignResult
    """
    if config.opamp.model_file is not None:  # a refused or missing library fails here, before any computation
        from shuntcircuit.spice.reader import read_opamp_library
        from shuntcircuit.spice.writer import vendor_wrapper_subckt

        vendor_wrapper_subckt("CHECK", read_opamp_library(config.opamp.model_file, config.opamp.subckt), 15.0)
    if netlist_dir is None:
        with tempfile.TemporaryDirectory(prefix="shuntcircuit-") as tmp:
            return replace(_compensated(_design(config, Path(tmp), spice, recommend)), netlist_dir=None)
    return _compensated(_design(config, Path(netlist_dir), spice, recommend))


def _compensated(result: DesignResult) -> DesignResult:
    """``[compensation] enabled``: the job's compensation stage on its own result (:func:`compensate`)."""
    comp = result.config.compensation
    rec = result.recommendation
    if not comp.enabled or comp.option == "fixed" or rec is None or any(r is None for r in rec.recommended):
        return result
    if not all(_has_nic(r.oneport) for r in rec.recommended):  # a fallback shunt: no NIC gain to schedule
        log.info("[design] compensation: not designed (a recommended shunt has no NIC gain to schedule)")
        return result
    return compensate(result)


def _design(config: DesignConfig, netlist_dir: Path, spice: bool, recommend: bool) -> DesignResult:
    say, clock = log.info, _Clock()
    targets = compute_targets(config)
    config = with_identified_uncertainty(config, targets)  # the identified C_b's uncertainty widens every check
    plate = config.plate
    say(
        f"[design {config.name}] plate {plate.Lx} x {plate.Ly} x {plate.h} m, f(MOF=2) = {targets.f_mof2:.1f} Hz; "
        f"fit band {targets.band[0]:.1f}-{targets.band[1]:.0f} Hz; {len(targets.patches)} patches"
    )
    remarks = edge_remarks(config, targets)
    clock.lap("targets")
    fits = fit_targets(config, targets, say)
    remarks += fit_remarks(targets.names, fits)
    clock.lap("fits")
    fitted, coupled_fitted = check_fits(config, targets, fits, say)
    clock.lap("stability")
    drifts = (0.0, -config.stability.required_drift, config.stability.required_drift)
    n = len(fits)
    rec = recommend_shunts(config, targets, say, fits) if recommend else Recommendation((None,) * n, (None,) * n)
    rec = replace(rec, drifts=drifts)
    remarks += _fraction_remarks(targets, fitted, rec.recommended)
    for remark in remarks:
        say(f"  remark: {remark.text}")
    clock.lap("recommend")
    compensated = _fixed_drift(config, targets, rec, say)
    clock.lap("compensation")
    variants, averages = _first_patch_variants(config, targets, rec, say), _band_averages(config, targets, rec)
    clock.lap("variants")
    out_dir = netlist_dir / config.name
    out_dir.mkdir(parents=True, exist_ok=True)
    files = [_patch_files(out_dir, config, targets, i, fitted[i], coupled_fitted, rec) for i in range(n)]
    clock.lap("netlists")
    checks = _ngspice_checks(targets, rec, files, say, config) if spice else [({}, {}, None, (None, None))] * n
    clock.lap("ngspice")
    patches = tuple(_patch_design(targets, i, fits[i], fitted[i], rec, files[i], checks[i], out_dir) for i in range(n))
    clock.total()
    built = rec.built
    return DesignResult(
        config,
        targets.f,
        targets.f_mof2,
        targets.band,
        patches,
        coupled_fitted,
        rec.coupled,
        clock.wall,
        out_dir,
        rec.rejected,
        rec.modal,
        rec.drifts,
        rec.decay,
        tuple(remarks),
        clock.cpu,
        built=(None,) * n if built is None else built.shunts,
        built_modal=None if built is None else built.modal,
        built_modal_variants={} if built is None else built.modal_variants,
        built_whole_patch={} if built is None else built.whole_patch,
        compensation=compensated,
        variants=variants,
        modal_variants=dict(rec.modal_variants),
        band_averages=averages,
        decay_variants=dict(rec.decay_variants),
        targets=targets,
        recommendation=rec,
    )


def compensate(result: DesignResult, config: DesignConfig | None = None, netlist_dir=None) -> DesignResult:
    """The drift compensation (``[compensation] option``) of a finished job, designed and built beside its
    fixed shunt: the job's stage 6 run on its own targets and recommendation (nothing recomputed before it).

    Parameters
    ----------
    result : DesignResult
        From :func:`design` with a recommendation.
    config : DesignConfig, optional
        The compensation options to use (default the job's own, enabled).
    netlist_dir : path, optional
        Where the scheduled design's files for building go (``<name>_scheduled_build.cir``, its BOM and code
        table); default the job's netlist folder, or in memory only when it has none.

    Returns
    -------
    DesignResult
        ``result`` with :attr:`~shuntcircuit.design.results.DesignResult.compensation` replaced and its
        stage time in ``timings["compensation"]``.

    Raises
    ------
    ValueError
        When the option is ``"fixed"`` (nothing to compensate), the job recommended nothing, or a shunt without a
        NIC (a fallback: no gain to schedule).
    """
    config = result.config if config is None else config
    if config.compensation.option == "fixed":
        raise ValueError('compensation.option is "fixed": nothing to compensate; set option = "scheduled"')
    rec = result.recommendation
    if rec is None or any(r is None for r in rec.recommended):
        raise ValueError("the job recommended no design for every patch: there is nothing to compensate")
    if not all(_has_nic(r.oneport) for r in rec.recommended):
        raise ValueError(
            "the job recommended a fallback shunt without a NIC (no richer family held every check): there is no "
            "NIC gain to schedule; see the rejected families in the summary for what would change that"
        )
    config = replace(config, compensation=replace(config.compensation, enabled=True))
    clock = _Clock()
    comp = compensation_stage(config, result.targets, rec, log.info)
    clock.lap("compensation")
    timings, cpu = dict(result.timings), dict(result.cpu_timings)
    for total, own in ((timings, clock.wall), (cpu, clock.cpu)):
        if "total" in total:  # the fixed shunt's check it replaces is part of the job's total
            total["total"] += own["compensation"] - total.get("compensation", 0.0)
        total["compensation"] = own["compensation"]
    folder = result.netlist_dir if netlist_dir is None else Path(netlist_dir)
    if folder is None:
        with tempfile.TemporaryDirectory(prefix="shuntcircuit-") as tmp:
            patches = _scheduled_files(Path(tmp), config, result.patches, comp)
    else:
        Path(folder).mkdir(parents=True, exist_ok=True)
        patches = _scheduled_files(Path(folder), config, result.patches, comp)
    return replace(result, config=config, compensation=comp, timings=timings, cpu_timings=cpu, patches=patches)


def _has_nic(shunt) -> bool:
    """Whether ``shunt`` (ideal values) is built with a NIC: a negative element (realised by one) or a NIC node."""
    return bool(shunt.nics()) or any(e.value < 0 for e in shunt.elements())


def _scheduled_files(out_dir: Path, config: DesignConfig, patches, compensated) -> tuple:
    """The patches with the scheduled design's files for building (netlist, BOM with the trim parts, code
    table) written to ``out_dir`` and added to their files and texts."""
    out = []
    for p in patches:
        _, c, table = compensated.get(p.name, (None, None, ()))
        if c is None or c.built is None or not table:
            out.append(p)
            continue
        files = _write_build_files(
            out_dir, c.built, config, p.Cp, c.built_modal, table, stem=f"{p.name}_scheduled", valid=c.stable
        )
        texts = {k: Path(f).read_text() for k, f in files.items()}
        out.append(replace(p, build_files={**p.build_files, **files}, texts={**p.texts, **texts}))
    return tuple(out)


def _fixed_drift(config: DesignConfig, targets, rec: Recommendation, say) -> dict:
    """Stage 6 of every job: the recommended fixed shunt over the whole-patch drift (the compensation, when
    enabled, is :func:`compensate` on the finished job)."""
    if any(r is None for r in rec.recommended):
        return {}
    return compensation_stage(
        replace(config, compensation=replace(config.compensation, option="fixed")), targets, rec, say
    )


def _first_patch_variants(config: DesignConfig, targets, rec: Recommendation, say) -> dict:
    """The model spread (moment arm, membrane term) on the first patch, as the search checked it."""
    first = rec.recommended[0] if rec.recommended else None
    if first is None:
        return {}
    from shuntcircuit.design.built_checks import variant_checks

    known = {targets.nominal_name: first.as_built, **({} if first.candidate is None else first.candidate.variants)}
    one = {k: x[0] for k, x in targets.patch_values().items()}
    variants = variant_checks(
        config.plate,
        targets.patches[0],
        first.oneport,
        targets.band,
        values=[(targets.nominal_name, one)]
        + [(n, {k: x[0] for k, x in vals.items()}) for n, vals in targets.variant_values()],
        A0=config.opamp.A0,
        GBW=config.opamp.GBW,
        spread=config.stability.gbw_spread,
        leaks=config.hardware.leak_values,
        drift=config.stability.required_drift,
        margin=config.stability.drift_margin,
        n_patches=len(targets.patches),
        known={k: c for k, c in known.items() if c is not None},
        drift_model=config.stability.drift_model,
    )
    for vname, (_, chk) in variants.items():
        say(
            f"  model variant {vname} ({targets.names[0]}, one patch, infinite plate): {chk.status}, Cp drift "
            f"{format_drift_range(chk.drift_range, percent=True)}, {chk.fraction:.0%} of Eq. (6)"
        )
    return variants


def _band_averages(config: DesignConfig, targets, rec: Recommendation) -> dict:
    """Patch name -> the band averages of its recommended shunt (third octaves, both conventions)."""
    from shuntcircuit.transducer import bands

    out = {}
    for name, r, p, em in zip(targets.names, rec.recommended, targets.patches, targets.electromechanics, strict=True):
        if r is not None:
            out[name] = bands.band_averages(
                config.plate,
                len(targets.patches),
                bands.shunt_efficiency(config.plate, p, r.oneport, em),
                targets.band,
                label=f"{name} recommended",
                lower_name="f(MOF=2)" if config.band.fit_from == "mof2" else "band.fit_from",
            )
    return out


def _patch_files(out_dir: Path, config: DesignConfig, targets, i: int, fitted, coupled_fitted, rec):
    """Patch ``i``'s netlists (fit, recommended; nic and passive) and, when built, its files for building
    (netlist, BOM): ``(netlists, build_files)``."""
    name, Cp = targets.names[i], targets.Cp[i]
    netlists = _write_patch_netlists(out_dir, name, fitted, rec.recommended[i], coupled_fitted, config, Cp, rec.modal)
    build_files: dict = {}
    if rec.built is not None:
        build_files = _write_build_files(out_dir, rec.built.shunts[i], config, Cp, rec.built.modal)
    return netlists, build_files


def _ngspice_checks(targets, rec: Recommendation, files, say, config: DesignConfig) -> list:
    """Per patch: ngspice against the symbolic model and against the target, and the netlist for building
    against the built tree."""
    agreement, vs_target = compare_with_ngspice(targets, [nl for nl, _ in files], say)
    built = (None,) * len(files) if rec.built is None else rec.built.shunts
    build = _compare_build_netlists(targets, built, [bf for _, bf in files], say)
    plugs = _bench_transients(targets, built, [bf for _, bf in files], config, say)
    return list(zip(agreement, vs_target, build, plugs, strict=True))


def _patch_design(targets, i: int, fit, fitted, rec: Recommendation, files, checks, out_dir: Path) -> PatchDesign:
    """Patch ``i``'s record: its target, fit, verdicts, recommendation, built circuit, files (with their text,
    read back once) and ngspice checks."""
    netlists, build_files = files
    paths = {k: v[0] for k, v in netlists.items()}
    texts = {k: Path(p).read_text() for k, p in {**paths, **build_files}.items()}
    agreement, vs_target, build_agreement, (plugs, impact) = checks
    return PatchDesign(
        targets.names[i],
        targets.patches[i],
        targets.Cp[i],
        targets.Z_target[i],
        fit,
        fitted,
        rec.recommended[i],
        rec.reports[i],
        paths,
        agreement,
        vs_target,
        None if rec.built is None else rec.built.shunts[i],
        build_files,
        build_agreement,
        texts=texts,
        hot_plug=() if plugs is None else plugs,
        impact=impact,
    )
