"""Stage 5 of the design job: the recommended shunts built (:mod:`shuntcircuit.design.hardware`) and the checks of
*that* circuit (docs/hardware.md), :func:`build_shunts`:

1. **Checks of the built circuit** at every leak of ``[hardware] leak_resistance`` and op-amp model: the
   drift range on the infinite plate (one patch, :func:`built_check`) and with all patches on the modal plate
   (:func:`built_modal_check`), under the default electromechanical model and the model variants.
2. **Signal swing** at ``[excitation]`` (:mod:`shuntcircuit.experiment.headroom`): patch voltage, op-amp output
   voltages and currents, headroom, the largest level before clipping; the part ratings of the BOM.
3. **Tolerance Monte Carlo** (seeded): the share of draws that pass the as-built check with the trims set
   (the draws cycle over the default electromechanical model and the model variants, :class:`CyclingCheck`, so
   the yield covers the model spread and the tolerances together), and the spread of the % of the Eq. (6)
   reduction (default model).
4. **Inductor limits** (:func:`~shuntcircuit.design.hardware.inductor_specs`) with the quick as-built check.

The ideal-valued shunt under every model variant, one patch: :func:`variant_checks`. SI units throughout.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from shuntcircuit.circuits.oneport import OnePort
from shuntcircuit.circuits.topologies import with_leak
from shuntcircuit.design import bom as bom_mod
from shuntcircuit.design.hardware import (
    BuiltShunt,
    _reference_capacitor,
    compensate,
    element_ratings,
    inductor_specs,
    nic_trims,
    trim_targets,
    uncertainty_step,
    with_inductor_specs,
    with_opamp,
)
from shuntcircuit.design.parts import BomOptions
from shuntcircuit.design.trims import part_draws, rounded_tree, trim_for
from shuntcircuit.stability.tolerance import tolerance_monte_carlo
from shuntcircuit.transducer import piezo

__all__ = ["build_shunts", "CyclingCheck", "variant_checks"]


def _check_models(part, spread: float) -> tuple:
    """The op-amp models of the built circuit's checks: ideal and the part's single pole, GBW x/ ``spread``."""
    from shuntcircuit.stability.as_built import opamp_models

    return opamp_models(part.A0, part.GBW, spread)


def built_check(
    host, tree: OnePort, models, leaks, drift: float, margin: float, n_points: int = 4000, drift_model: str = "cb"
):
    """The argument-principle check of a built tree on the host's infinite plate (one patch), every op-amp
    model and leak (the patch drifting as ``drift_model`` says); an
    :class:`~shuntcircuit.stability.as_built.AsBuiltCheck`."""
    from shuntcircuit.stability.as_built import check_over
    from shuntcircuit.stability.nyquist import nyquist_check

    src = host.nyquist_source()
    return check_over(
        models,
        leaks,
        lambda m: with_opamp(tree, *m),
        lambda t, r: nyquist_check(src, with_leak(t, r), 1e9, Cp=host.Cp, n_points=n_points, drift_model=drift_model),
        drift=drift,
        margin=margin,
        host="infinite plate, one patch, as built (standard values, trimmed)",
    )


def built_modal_check(source, trees, models, leaks, drift: float, margin: float):
    """All built trees on the modal plate (:func:`~shuntcircuit.stability.nyquist_matrix.nyquist_check_multi`),
    every op-amp model but the ideal one, and every leak; an :class:`~shuntcircuit.stability.as_built.AsBuiltCheck`."""
    from shuntcircuit.stability.as_built import check_over
    from shuntcircuit.stability.nyquist_matrix import nyquist_check_multi

    return check_over(
        (m for m in models if m[0] is not None),
        leaks,
        lambda m: [with_opamp(t, *m) for t in trees],
        lambda ts, r: nyquist_check_multi(source, [with_leak(t, r) for t in ts], 1e9),
        drift=drift,
        margin=margin,
        host=f"modal plate, {len(trees)} patches, as built (standard values, trimmed)",
    )


class CyclingCheck:
    """``check(tree)`` of the tolerance Monte Carlo: draw ``k`` is checked as ``check(hosts[k mod len(hosts)],
    tree)`` (e.g. the default model first, then the model variants), so the draws cover the electromechanical model
    spread together with the parts' tolerances at the cost of one check per draw. The Monte Carlo calls it once per
    draw, in draw order."""

    def __init__(self, hosts, check):
        self.hosts, self.check, self.k = tuple(hosts), check, 0

    def __call__(self, tree) -> bool:
        host = self.hosts[self.k % len(self.hosts)]
        self.k += 1
        return self.check(host, tree)


@dataclass(frozen=True)
class _BuildSettings:
    """What one build is made of and must hold: the catalogue op-amp and its supply (V), the purchase options,
    the leaks (ohm), the op-amp models of the checks (ideal, single pole GBW x/ spread), the drift and margin."""

    part: object
    supply: float
    options: BomOptions
    leaks: tuple
    models: tuple
    drift: float
    margin: float
    drift_model: str = "cb"

    @classmethod
    def of(cls, opamp, stability, hardware) -> _BuildSettings:
        """The settings of the ``[opamp]``, ``[stability]`` and ``[hardware]`` options."""
        from shuntcircuit.circuits.opamps import opamp_by_name

        part = opamp_by_name(opamp.part)
        return cls(
            part,
            part.supply if opamp.supply is None else float(opamp.supply),
            BomOptions(
                resistor_series=hardware.resistor_series,
                capacitor_series=hardware.capacitor_series,
                drift_margin=stability.drift_margin,
            ),
            hardware.leak_values,
            _check_models(part, stability.gbw_spread),
            stability.required_drift,
            stability.drift_margin,
            stability.drift_model,
        )


class _Tree(NamedTuple):
    """One patch's shunt as built: the exact NIC realisation, the rounded and trimmed tree, its trims and the
    trim targets (NIC name -> ``C_ref R2 / R1``, F)."""

    realised: OnePort
    built: OnePort
    trims: tuple
    targets: dict


class _PatchChecks(NamedTuple):
    """The checks of one built tree: one patch on the infinite plate, the fraction of the Eq. (6) reduction, the
    tolerance Monte Carlo (or None), the inductor limits and the one-patch check under each model variant."""

    check: object
    fraction: float
    monte_carlo: object
    inductors: tuple
    variants: dict
    leak_limit: object


def _leak_limit(tree: OnePort, models, C_dc: float, leaks=()):
    """The tightest :class:`~shuntcircuit.stability.as_built.LeakLimit` of ``tree`` over the op-amp ``models``,
    with the smallest of the checks' ``leaks`` (ohm) as its ``checked_from``."""
    from shuntcircuit.stability.as_built import smallest_leak

    limits = [smallest_leak(with_opamp(tree, *m), C_dc) for m in models]
    lim = max(limits, key=lambda lim: (lim.smallest, -lim.largest))
    return dataclasses.replace(lim, checked_from=float(min(leaks))) if leaks else lim


def _built_tree(shunt: OnePort, part, nic_ratio: float, options: BomOptions) -> _Tree:
    """``shunt`` realised with NICs on ``part`` (``R2 / R1 = nic_ratio``), rounded to the series, every NIC's ``R2``
    with a single reference capacitor kept exact and trimmed."""
    from shuntcircuit.circuits import realise

    rz = realise(shunt, R1=10e3, R2=10e3 * nic_ratio, A0=part.A0, GBW=part.GBW)
    keep = [f"R2_{n.name}" for n in rz.nics() if _reference_capacitor(n) is not None]
    targets = trim_targets(rz, [trim_for(rz, d, options) for d in keep])
    # the trims as set on the built tree: R2 at the value that compensates the rounded C_ref and R1
    bt = compensate(rounded_tree(rz, options, keep=keep), targets)
    return _Tree(rz, bt, nic_trims(bt, options), targets)


def _trims(trees, measured, cp_uncertainty: float) -> list:
    """Each patch's trims; with ``measured``, the procedure's last step says which measurement of the bonded patch
    removes which uncertainty (:func:`~shuntcircuit.design.hardware.uncertainty_step`)."""
    if measured is None:
        return [t.trims for t in trees]
    return [
        tuple(dataclasses.replace(t, procedure=t.procedure + "; " + uncertainty_step(m, cp_uncertainty)) for t in ts)
        for ts, m in zip((t.trims for t in trees), measured, strict=True)
    ]


def _headrooms(plate, patches, built, level, s: _BuildSettings, names, values, say) -> tuple:
    """The signal swing of every built shunt at ``level``, all on the plate at once (None each when it cannot be
    computed)."""
    from shuntcircuit.experiment.headroom import patch_headroom

    try:
        return patch_headroom(
            plate, list(patches), built, level, s.part, names=list(names), supply=s.supply, **(values or {})
        )
    except (ValueError, np.linalg.LinAlgError) as exc:
        say(f"  signal swing not computed: {exc}")
        return (None,) * len(built)


def _set_checks(plate, patches, built, s: _BuildSettings, modal_source, values, variant_values) -> tuple:
    """All built shunts on the modal plate, under the default model and under each of ``variant_values`` (on the
    same basis): ``(check, variant name -> check)``."""
    from shuntcircuit.stability.as_built import MODAL_FCUT
    from shuntcircuit.stability.nyquist_matrix import plate_source_matrix

    # the modal model's static residual misrepresents the plate above its cut-off, where fast op-amps act:
    # the cut-off follows the fastest op-amp model (docs/hardware.md: converged at GBW / 50 for the TL072)
    f_cut = max(MODAL_FCUT, max(m[1] for m in s.models if m[1] is not None) / 50.0)
    src = (
        plate_source_matrix(plate, list(patches), f_cut=f_cut, **(values or {}), **modal_source.options)
        if f_cut > modal_source.basis.f_cut
        else modal_source
    )
    modal = built_modal_check(src, built, s.models, s.leaks, s.drift, s.margin)
    modal_variants = {
        name: built_modal_check(
            plate_source_matrix(plate, list(patches), f_cut=None, basis=src.basis, **vals, **src.options),
            built,
            s.models,
            s.leaks,
            s.drift,
            s.margin,
        )
        for name, vals in variant_values
    }
    return modal, modal_variants


def whole_patch_checks(plate, patches, trees, opamp, stability, hardware, values: dict, options=None) -> dict:
    """All built trees on the modal plate with the whole patch drifted (``C_b`` and ``gamma^2`` by ``1 + delta``,
    the temperature model's drift) to each end of the required range ``delta = +/-(drift + margin)``: the nominal
    single-pole op-amp and every leak, the exact C_b-drift range about that point. A check beside the job's
    C_b-drift verdicts (they move ``C_b`` alone), not part of them: ``delta -> AsBuiltCheck`` (stable when the
    point itself is). ``options``: the keywords of the job's modal sources (loss floor, drift model)."""
    from shuntcircuit.stability.as_built import MODAL_FCUT
    from shuntcircuit.stability.nyquist_matrix import plate_source_matrix

    s = _BuildSettings.of(opamp, stability, hardware)
    nominal = s.models[2] if len(s.models) > 2 else s.models[-1]
    f_cut = max(MODAL_FCUT, nominal[1] / 50.0)
    d = float(stability.required_drift + stability.drift_margin)
    out, basis = {}, None
    for delta in (-d, d):
        vals = {
            "Cp": [c * (1.0 + delta) for c in values["Cp"]],
            "gamma": [g * float(np.sqrt(1.0 + delta)) for g in values["gamma"]],
            "stiffness": list(values["stiffness"]),
        }
        src = plate_source_matrix(
            plate, list(patches), f_cut=None if basis else f_cut, basis=basis, **vals, **(options or {})
        )
        basis = src.basis
        out[delta] = built_modal_check(src, trees, (nominal,), s.leaks, 0.0, 0.0)
    return out


def _range_text(chk) -> str:
    """A check's drift range in percent, "none" when there is none."""
    return "none" if chk.drift_range is None else "{:+.2%} .. {:+.2%}".format(*chk.drift_range)


def _set_line(s: _BuildSettings, modal, modal_variants: dict) -> str:
    """The progress line of the built set on the modal plate."""
    return (
        f"  as built with {s.part.name} at +/-{s.supply:g} V, standard values and trimmed NIC gains, all patches on "
        f"the modal plate, leak {min(s.leaks):.3g}..{max(s.leaks):.3g} ohm: {modal.status}; Cp drift range "
        + _range_text(modal)
        + "".join(f"; model variant {n}: {c.status}, " + _range_text(c) for n, c in modal_variants.items())
    )


def _patch_bom(tree: _Tree, name: str, trims, head, options: BomOptions, crest_factor: float) -> tuple:
    """The bill of materials of one built tree, with the part ratings at the stated level when its swing is
    known, and the passive parts' ``(rms, peak)`` currents (A): ``(lines, currents)``."""
    ratings = None
    if head is not None:
        ratings = element_ratings(tree.built, head.f, head.patch_voltage_psd, crest_factor)
    bom_ratings = (
        None
        if ratings is None
        else {k: {q: r_[q] for q in ("voltage", "current", "power")} for k, r_ in ratings.items()}
    )
    lines = bom_mod.bill_of_materials(tree.built, name, options, ratings=bom_ratings, trims=trims)
    currents = {k: (v_["current_rms"], v_["current"]) for k, v_ in (ratings or {}).items()}
    return lines, currents


def _one_patch_checks(
    i: int, tree: _Tree, host, s: _BuildSettings, hardware, fraction, currents: dict, variant_hosts=()
) -> _PatchChecks:
    """The one-patch as-built check, the fraction, the tolerance Monte Carlo (its draws cycling over the default
    model and ``variant_hosts``), the inductor limits and the one-patch check under each variant of a built tree
    (patch ``i``: the seeds)."""
    bt, targets = tree.built, tree.targets
    chk = built_check(host, bt, s.models, s.leaks, s.drift, s.margin, drift_model=s.drift_model)
    frac = float(fraction(i, bt))
    nominal = s.models[2] if len(s.models) > 2 else s.models[-1]

    def quick_on(h, t, _rng=None):
        # the nominal single-pole model on a coarser grid: one check per draw or bisection step
        t = compensate(t, targets, s.options.trim_resolution, _rng)
        return built_check(
            h, t, (nominal,), s.leaks, s.drift, s.margin, n_points=1500, drift_model=s.drift_model
        ).stable

    def quick(t, _rng=None):
        return quick_on(host, t, _rng)

    mc = None
    if hardware.tolerance_draws:
        rng_trim = np.random.default_rng(hardware.seed + 1 + i)
        cycling = CyclingCheck((host, *(h for _, h in variant_hosts)), lambda h, t: quick_on(h, t, _rng=rng_trim))
        mc = tolerance_monte_carlo(
            part_draws(bt, s.options),
            cycling,
            lambda t: float(fraction(i, compensate(t, targets))),
            n=hardware.tolerance_draws,
            rng=hardware.seed + i,
        )
    inductors = inductor_specs(bt, quick, lambda t: float(fraction(i, t)), currents=currents, steps=8)
    variants = {
        n: built_check(h, bt, s.models, s.leaks, s.drift, s.margin, drift_model=s.drift_model) for n, h in variant_hosts
    }
    return _PatchChecks(chk, frac, mc, inductors, variants, _leak_limit(bt, s.models, host.C_LF, s.leaks))


def _built_shunt(name: str, s: _BuildSettings, tree: _Tree, trims, lines, pc: _PatchChecks, head, level):
    """One patch's :class:`~shuntcircuit.design.hardware.BuiltShunt`, with a note when it clips at ``level``."""
    notes = []
    if head is not None and head.headroom < 1.0:
        notes.append(
            f"clips at the stated level ({level.describe()}): headroom {head.headroom:.2f}; largest level "
            f"{head.clipping_level.describe() if head.clipping_level else '--'}"
        )
    lines = with_inductor_specs(lines, pc.inductors)
    lim = pc.leak_limit
    if lim is not None and 0.0 < lim.bench_minimum < float("inf"):
        lines = (*lines, bom_mod.BomLine(
            name, "Rleak_min", "bench-limit", value=lim.bench_minimum, unit="ohm", nodes=("a", "b"),
            note="smallest resistance across the patch (instrument input, cable, board) the circuit holds "
            "(the DC root and the checked leak range); "
            + lim.bench_advice().split(": ")[-1],
        ))  # fmt: skip
    return BuiltShunt(
        name,
        s.part.name,
        s.supply,
        tree.realised,
        tree.built,
        tuple(trims),
        lines,
        pc.check,
        pc.fraction,
        head,
        pc.monte_carlo,
        pc.inductors,
        tuple(notes),
        pc.variants,
        (piezo.MODEL_VARIANTS[0][0], *pc.variants) if pc.monte_carlo is not None else (),
        pc.leak_limit,
    )


def _built_line(name: str, pc: _PatchChecks, head, level) -> str:
    """The progress line of one built shunt."""
    mc = pc.monte_carlo
    return (
        f"  built {name}: {pc.check.status} on the infinite plate (drift "
        + _range_text(pc.check)
        + f"), {pc.fraction:.0%} of the Eq. (6) reduction"
        + ("" if head is None else f"; headroom {head.headroom:.2f} at {level.describe()}")
        + ("" if mc is None else f"; tolerance yield {mc.yield_fraction:.0%} of {mc.n}")
        + "".join(f"; model variant {n}: {c.status} (drift " + _range_text(c) + ")" for n, c in pc.variants.items())
    )


def build_shunts(
    names,
    shunts,
    hosts,
    *,
    plate,
    patches,
    band,
    opamp,
    stability,
    hardware,
    excitation,
    modal_source,
    fraction: Callable[[int, OnePort], float],
    values: dict | None = None,
    variant_hosts=None,
    variant_values=(),
    measured=None,
    cp_uncertainty: float = 0.0,
    say=None,
):
    """Stage 5: each recommended shunt as it would be built (module docstring), checked as built.

    Parameters
    ----------
    names, shunts, hosts : sequence
        Per patch: its name, its recommended ideal-valued shunt (None: nothing to build) and the search's host
        model (infinite plate).
    plate, patches, band, modal_source : Plate, sequence, (float, float), PlateSourceMatrix
        The plate, the piezo patches, the fit band (Hz) and all patches on the modal plate (built from them).
    opamp, stability, hardware, excitation : OpampOptions, StabilityOptions, HardwareOptions, ExcitationOptions
        The part and supply; the drift, margin and GBW spread; leaks, series, NIC ratio, Monte Carlo; the level.
    fraction : callable
        ``fraction(i, tree)``: % of the Eq. (6) reduction (fraction) of patch ``i`` with ``tree``.
    values, variant_values : dict or None, sequence of (str, dict)
        ``Cp`` (F), ``gamma`` (N/V), ``stiffness`` (N/m) per patch as the job computed them (None: from the
        patches), and the same per other model variant: all built shunts on the modal plate under each too.
    variant_hosts : sequence of sequence of (str, HostModel), optional
        Per patch, the other model variants' hosts: the one-patch check runs on each (``BuiltShunt.variants``).
    measured, cp_uncertainty : sequence of tuple of str or None, float
        Per patch, the capacitances the config gives as measured, and the blocked capacitance's uncertainty the
        design holds: the trim procedure's last step (:func:`~shuntcircuit.design.hardware.uncertainty_step`).
    say : callable, optional
        Progress lines.

    Returns
    -------
    built : tuple of BuiltShunt or None
        One per patch (all None when a shunt is None).
    modal : AsBuiltCheck or None
        All built shunts on the modal plate.
    modal_variants : dict
        Variant name -> the same check under that variant.
    """
    from shuntcircuit.experiment.headroom import ExcitationLevel

    say = say or (lambda _m: None)
    if any(sh is None for sh in shunts):
        return (None,) * len(shunts), None, {}
    s = _BuildSettings.of(opamp, stability, hardware)
    trees = [_built_tree(sh, s.part, hardware.nic_ratio, s.options) for sh in shunts]
    trims_all = _trims(trees, measured, cp_uncertainty)
    # signal swing at the stated level, all built shunts on the plate at once
    level = ExcitationLevel.velocity(excitation.velocity_rms, band, excitation.crest_factor)
    built = [t.built for t in trees]
    heads = _headrooms(plate, patches, built, level, s, names, values, say)
    modal, modal_variants = _set_checks(plate, patches, built, s, modal_source, values, variant_values)
    say(_set_line(s, modal, modal_variants))
    # patches that shared one search (same host: same size, thickness, material, infinite-plate target) and got the
    # same built tree share the one-patch checks, the Monte Carlo and the inductor limits: computed once
    out, memo = [], {}
    for i, (name, tree, trims, host) in enumerate(zip(names, trees, trims_all, hosts, strict=True)):
        lines, currents = _patch_bom(tree, name, trims, heads[i], s.options, excitation.crest_factor)
        key = (id(host), repr(tree.built))
        if key not in memo:
            vh = () if variant_hosts is None else tuple(variant_hosts[i])
            memo[key] = _one_patch_checks(i, tree, host, s, hardware, fraction, currents, vh)
        out.append(_built_shunt(name, s, tree, trims, lines, memo[key], heads[i], level))
        say(_built_line(name, memo[key], heads[i], level))
    return tuple(out), modal, modal_variants


def variant_checks(
    plate,
    patch,
    shunt,
    band,
    *,
    values,
    A0: float,
    GBW: float,
    spread: float,
    leaks,
    drift: float,
    margin: float,
    n_patches: int,
    known=None,
    drift_model: str = "cb",
):
    """The shunt (ideal values) on one patch of the infinite plate under each electromechanical model of
    ``values``: one :func:`~shuntcircuit.design.host.as_built_check` per variant (ideal and single-pole
    op-amps ``(A0, GBW)`` x/ ``spread``, every leak), each drift range relative to that variant's own blocked
    capacitance, and the fraction of the Eq. (6) reduction under that model.

    Parameters
    ----------
    plate : Plate
    patch : piezo.Patch
    shunt : OnePort
        The ideal-valued shunt.
    band : (float, float)
        The fit band, Hz.
    values : sequence of (str, dict)
        Variant name and the patch's ``Cp`` (F), ``gamma`` (N/V), ``stiffness`` (N/m) under it (the job's
        values, calibrated to measured capacitances; :data:`~shuntcircuit.transducer.piezo.MODEL_VARIANTS` names them).
    A0 : float
        Op-amp DC gain.
    GBW : float
        Op-amp gain-bandwidth product, Hz.
    spread : float
        GBW spread factor.
    leaks : sequence of float
        Leak resistances, ohm.
    drift, margin : float
        Required relative drift and extra margin.
    n_patches : int
        N of Eq. (6).
    known : dict, optional
        Variant name -> an :class:`~shuntcircuit.stability.as_built.AsBuiltCheck` already made with the same
        arguments (e.g. by the search): reused, not redone.
    drift_model : {"cb", "whole", "both"}
        How the patch drifts in each check.

    Returns
    -------
    dict
        Variant name -> ``(values, AsBuiltCheck)``.
    """
    from shuntcircuit.design.host import as_built_check, host_model

    out = {}
    for name, vals in values:
        chk = (known or {}).get(name)
        if chk is None:
            host = host_model(plate, patch, band, n_patches=n_patches, **vals)
            chk = as_built_check(
                host, shunt, drift=drift, margin=margin, A0=A0, GBW=GBW, spread=spread, leak=leaks,
                drift_model=drift_model,
            )  # fmt: skip
        out[name] = (dict(vals), chk)
    return out
