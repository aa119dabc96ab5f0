"""Drift compensation of an Eq. (38) shunt: the fixed shunt over the drift, or trim states scheduled by temperature.

A fixed shunt must be stable for every relative drift ``delta`` of the patch's blocked capacitance in
``[-drift, drift]`` (``Cp -> Cp (1 + delta)``, mostly temperature: :mod:`shuntcircuit.transducer.temperature`),
and the price is the match: on the benchmark 82.5 % of the Eq. (6) reduction at 25 degC and 67.7 % at the worst
drift (one patch of the infinite plate; docs/compensation.md). Compensation shrinks the drift the shunt itself
must hold (its *residual*):

* ``"fixed"``: no compensation; :func:`evaluate_fixed` checks the job's recommended shunt over the full drift;
* ``"scheduled"``: ``K`` trim states selected by a temperature sensor, the NIC gains of each state scaled by a
  digital potentiometer (:mod:`shuntcircuit.design.schedule`); residual half the state spacing plus the sensor's
  drift error (:func:`scheduled_design`, :func:`compensate`).

Every design is made by :func:`~shuntcircuit.design.robust.robust_design` at its residual (one patch, infinite
plate, default electromechanical model, the job's as-built options:
:class:`~shuntcircuit.design.drift_host.AsBuiltSettings`) and verified as built (every op-amp model and leak) over
the whole drift range with the patch model of the temperature model: ``C_b`` and ``gamma`` of the drifted patch
(:class:`~shuntcircuit.design.drift_host.DriftingHost`). Fractions are of the Eq. (6) reduction in dB, band mean
on the linear grid, with the nominal single-pole op-amps and no leak. SI units (F, ohm, H, Hz, K, degC).
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np

from shuntcircuit import _validation as v
from shuntcircuit.circuits.oneport import OnePort
from shuntcircuit.config import CompensationOptions
from shuntcircuit.design.drift_host import (
    AsBuiltSettings,
    DriftingHost,
    common_range,
    drift_grid,
    exact_checks,
    fraction_of_eq6,
    realised_state,
    scaling_note,
)
from shuntcircuit.design.host import HostModel, as_built_check
from shuntcircuit.design.robust import robust_design
from shuntcircuit.design.schedule import (
    ScheduleBudget,
    SchedulePlan,
    ideal_state,
    schedule_budget,
    schedule_plan,
    schedule_step,
    state_checks,
)
from shuntcircuit.stability import codrift

__all__ = [
    "CompensationResult",
    "robust_shunt",
    "least_fractions",
    "with_variant_fractions",
    "design_drift",
    "evaluate_fixed",
    "scheduled_design",
    "compensate",
]


@dataclass(frozen=True)
class CompensationResult:
    """One compensated design with its evidence.

    Attributes
    ----------
    name : str
        E.g. ``"scheduled, K = 4"``.
    option : str
        ``"fixed"`` or ``"scheduled"``.
    nominal : float
        Fraction of the Eq. (6) reduction of the nominal design at ``delta = 0`` (dimensionless).
    worst : float
        Smallest fraction over the evaluated drifts of ``[-drift, drift]`` (edges of every state included).
    worst_drift : float
        Where it is attained.
    design_drift : float
        Residual drift the design was made for (``robust_design(drift=...)``).
    stable : bool
        Every piece of stability evidence passed.
    needs : str
        What the option needs beyond the fixed circuit.
    shunts : tuple of OnePort
        Ideal-valued shunt per state (one for fixed), F, ohm, H.
    gains : tuple of float
        NIC gain factor per state (1 for fixed).
    fractions : tuple of (float, float)
        ``(delta, fraction)`` of every evaluation (the least over its trees at each delta).
    evidence : tuple of str
        The stability evidence, one line each.
    checks : tuple
        The underlying ``AsBuiltCheck`` / ``CodriftResult`` objects.
    schedule : TrimScheduleResult or None
        Scheduled only.
    design_seconds, check_seconds : float
        Wall time of ``robust_design`` and of the checks, s.
    built_states : tuple of BuiltStates
        Scheduled, after the build stage: the states as built under each electromechanical model
        (:func:`~shuntcircuit.design.schedule.built_state_checks`; empty when not checked).
    built_monte_carlo : MonteCarloResult or None
        Scheduled, after the build stage: the tolerance Monte Carlo of the states as built
        (:func:`~shuntcircuit.design.schedule.built_state_monte_carlo`).
    nominal_shunt : OnePort or None
        The ideal-valued design at unit NIC gain (what is built; the states scale its NIC gains).
    built : BuiltShunt or None
        The design job's circuit of ``nominal_shunt`` as built (:class:`shuntcircuit.design.hardware.BuiltShunt`:
        catalogue op-amp, standard values, trims, swing), when it was built.
    built_modal : AsBuiltCheck or None
        All patches' built ``nominal_shunt`` circuits on the modal plate (the job's build-stage check).
    points : tuple of (float, tuple of OnePort)
        What ``fractions`` were evaluated on: each drift with the realised tree(s) whose least fraction is
        reported there (the state's).
    variant_worst : tuple of (str, float, float)
        ``(model variant, worst, where)``: the worst fraction over the same points when the patch follows another
        electromechanical model (:func:`with_variant_fractions`: its own electromechanics drifting through the same
        temperature model, its own Eq. 6); empty until computed.
    budget : ScheduleBudget or None
        Scheduled only: the room each state leaves beyond its cell against the untracked parts' tempcos
        (:func:`~shuntcircuit.design.schedule.schedule_budget`).
    """

    name: str
    option: str
    nominal: float
    worst: float
    worst_drift: float
    design_drift: float
    stable: bool
    needs: str
    shunts: tuple
    gains: tuple
    fractions: tuple
    evidence: tuple
    checks: tuple = ()
    schedule: codrift.TrimScheduleResult | None = None
    design_seconds: float = 0.0
    check_seconds: float = 0.0
    built_states: tuple = ()
    built_monte_carlo: object = None
    nominal_shunt: object = None
    built: object = None
    built_modal: object = None
    points: tuple = ()
    variant_worst: tuple = ()
    budget: ScheduleBudget | None = None

    def values(self) -> list:
        """The ideal element values of each state's shunt: ``[{name: value}, ...]`` (F, ohm, H)."""
        return [{e.name: e.value for e in sh.named().elements()} for sh in self.shunts]

    def to_dict(self) -> dict:
        """JSON-ready summary (no objects)."""
        return {
            "name": self.name,
            "option": self.option,
            "nominal": self.nominal,
            "worst": self.worst,
            "worst_drift": self.worst_drift,
            "design_drift": self.design_drift,
            "stable": self.stable,
            "needs": self.needs,
            "gains": list(self.gains),
            "values": self.values(),
            "fractions": [list(x) for x in self.fractions],
            "worst_if_the_patch_follows": {name: {"worst": w, "worst_drift": d} for name, w, d in self.variant_worst},
            "evidence": list(self.evidence),
            "schedule_safe": None if self.schedule is None else self.schedule.safe,
            "budget": None if self.budget is None else self.budget.to_dict(),
            "design_seconds": self.design_seconds,
            "check_seconds": self.check_seconds,
            "built_states": {
                b.model: {"schedule_safe": b.safe, "state_ranges": [None if r is None else list(r) for r in b.ranges()]}
                for b in self.built_states
            },
            "nominal_values": None
            if self.nominal_shunt is None
            else {e.name: e.value for e in self.nominal_shunt.named().elements()},
            "as_built": None
            if self.built is None
            else {
                "stable_one_patch": self.built.stable,
                "fraction_of_eq6": self.built.fraction,
                "clips_at_stated_level": self.built.clips,
                "modal_check": None if self.built_modal is None else self.built_modal.to_dict(),
            },
            "built_monte_carlo": None
            if self.built_monte_carlo is None
            else {
                "n": self.built_monte_carlo.n,
                "seed": self.built_monte_carlo.seed,
                "yield": self.built_monte_carlo.yield_fraction,
            },
        }


def robust_shunt(host: HostModel, drift: float, st: AsBuiltSettings) -> tuple[OnePort, float]:
    """:func:`~shuntcircuit.design.robust.robust_design` on ``host`` at ``drift`` with the settings ``st``, timed.

    Parameters
    ----------
    host : HostModel
        The patch at no drift.
    drift : float
        Relative drift the design must hold (>= 0).
    st : AsBuiltSettings

    Returns
    -------
    shunt : OnePort
        The ideal-valued design.
    seconds : float
        Wall time of the search, s.
    """
    t = time.perf_counter()
    sh = robust_design(
        host,
        drift=drift,
        margin=st.margin,
        A0=st.A0,
        GBW=st.GBW,
        spread=st.spread,
        dc_resistance=st.dc_resistance,
        leak=st.leak,
        popsize=st.popsize,
        maxiter=st.maxiter,
        seed=st.seed,
        modal_source=st.modal_source,
        variants=st.variants,
    )
    return sh, time.perf_counter() - t


def least_fractions(dh: DriftingHost, points) -> tuple:
    """``(delta, least fraction of Eq. 6 of the trees at delta)`` for every point ``(delta, trees)``, on the patch
    ``dh`` (:func:`~shuntcircuit.design.drift_host.fraction_of_eq6` on its host at ``delta``)."""
    return tuple((d, min(fraction_of_eq6(dh.host(d), t) for t in trees)) for d, trees in points)


def with_variant_fractions(result: CompensationResult, dh: DriftingHost, variants) -> CompensationResult:
    """``result`` with :attr:`~CompensationResult.variant_worst`: its worst fraction of the Eq. (6) reduction,
    over the drifts and trees it was evaluated on, when the patch follows each of ``variants`` instead of the
    model ``dh`` carries.

    The design holds (stays stable under) the model variants; its fractions are the default model's. A variant
    as the real patch drifts through the same temperature model from its own electromechanics, and its Eq. (6)
    is its own. On the benchmark the job's scheduled design reaches 88.5 % under the default model and 67-80 %
    under the others (docs/compensation.md).

    Parameters
    ----------
    result : CompensationResult
        With :attr:`~CompensationResult.points` (any option).
    dh : DriftingHost
        The patch under the default model.
    variants : sequence of (str, Electromechanics)
        Name and the patch's electromechanics at ``T0`` under each other model.

    Returns
    -------
    CompensationResult

    Raises
    ------
    ValueError
        ``result`` has no evaluated points.
    """
    if not result.points:
        raise ValueError(f"{result.name}: no evaluated points (a result made before they were kept)")
    out = []
    for name, em in variants:
        fr = least_fractions(dataclasses.replace(dh, electromechanics=em), result.points)
        d, w = min(fr, key=lambda x: x[1])
        out.append((str(name), float(w), float(d)))
    return dataclasses.replace(result, variant_worst=tuple(out))


def _range_text(rng) -> str:
    return "none" if rng is None else f"{100 * rng[0]:+.2f} % .. {100 * rng[1]:+.2f} %"


def design_drift(dh: DriftingHost, residual: float) -> float:
    """The drift ``robust_design`` is given for a residual: ``residual C_LF / C_b``.

    ``robust_design``'s criterion drifts ``C_b`` at fixed coupling; the patch drifts as a whole (``C_LF`` by
    ``delta C_LF``), so its DC (series-type) bound needs ``C_LF / C_b`` (1.11 on the benchmark) times the drift;
    the high-frequency bound is unchanged. The answer is then verified by the exact criterion.

    Parameters
    ----------
    dh : DriftingHost
    residual : float
        Drift to hold (>= 0).

    Returns
    -------
    float
    """
    h = dh.host(0.0)
    return v.nonnegative("residual", residual) * max(1.0, h.C_LF / h.Cp)


def evaluate_fixed(
    dh: DriftingHost, shunt: OnePort, options: CompensationOptions, settings: AsBuiltSettings
) -> CompensationResult:
    """A given fixed shunt (e.g. the design job's recommended one) over the whole drift range, not redesigned.

    Evidence: the exact source-scaled drift range (:func:`~shuntcircuit.design.drift_host.source_scaling_check`;
    every op-amp model and leak) must cover ``(1 + drift)(1 + cp_uncertainty) - 1 + margin``; the fixed-coupling
    range of :func:`shuntcircuit.design.host.as_built_check` is reported beside it. Fractions: the nominal
    single-pole realisation on ``2 n_eval + 1`` drifts of ``[-drift, drift]``.

    Parameters
    ----------
    dh : DriftingHost
    shunt : OnePort
        The ideal-valued shunt.
    options : CompensationOptions
        ``drift``, ``n_eval``, ``cp_uncertainty``.
    settings : AsBuiltSettings

    Returns
    -------
    CompensationResult
        ``design_drift`` is ``options.drift``; no design time.
    """
    D, st = options.drift, settings
    t = time.perf_counter()

    def tree_of(m):
        return realised_state(shunt, m, R1=st.R1, R2=st.R2)

    exact = exact_checks(dh, tree_of, st)
    rng = common_range(exact)
    need = (1.0 + D) * (1.0 + options.cp_uncertainty) - 1.0 + st.margin  # the drift of an uncertain C_b
    fixed_cp = as_built_check(
        dh.host(0.0), shunt, drift=D, margin=st.margin, A0=st.A0, GBW=st.GBW, spread=st.spread, leak=st.leak
    )
    ev = (
        f"source-scaled drift range as built (every op-amp model and leak): {_range_text(rng)} "
        f"(needs +/-{100 * need:.2f} %)",
        f"fixed-coupling drift range (as_built_check): {_range_text(fixed_cp.drift_range)}",
        scaling_note(dh, D),
    )
    nominal_tree = tree_of(st.nominal)
    pts = tuple((float(d), (nominal_tree,)) for d in drift_grid(-D, D, 2 * options.n_eval + 1))
    return _result(
        least_fractions(dh, pts),
        name="fixed",
        option="fixed",
        design_drift=D,
        stable=bool(rng is not None and rng[0] < -need and rng[1] > need),
        needs="nothing beyond the fixed circuit",
        shunts=(shunt,),
        gains=(1.0,),
        evidence=ev,
        checks=(*exact, fixed_cp),
        check_seconds=time.perf_counter() - t,
        nominal_shunt=shunt,
        points=pts,
    )


def _result(fractions, nominal=None, **fields) -> CompensationResult:
    """The result with its worst case (the least fraction and where) and its nominal fraction (given, or the
    fraction at ``delta = 0``) from ``fractions``; the other fields as given."""
    i = int(np.argmin([x[1] for x in fractions]))
    nom = nominal if nominal is not None else dict(fractions).get(0.0, math.nan)
    return CompensationResult(
        nominal=float(nom),
        worst=float(fractions[i][1]),
        worst_drift=float(fractions[i][0]),
        fractions=tuple(fractions),
        **fields,
    )


def scheduled_design(
    dh: DriftingHost, options: CompensationOptions, settings: AsBuiltSettings, states: int | None = None
) -> CompensationResult:
    """``K`` trim states selected by temperature: ``robust_design`` at the schedule's residual (times
    ``C_LF / C_b``), each state's exact interval and the schedule checked.

    The step between measured and true drift is :func:`~shuntcircuit.design.schedule.schedule_step` (the largest
    change of the drift over ``sensor_error + temperature_step`` K; ``slope x (sensor_error + temperature_step)``
    for a linear model). Evidence: :func:`~shuntcircuit.design.schedule.state_checks` (exact source-scaled
    intervals, every op-amp model and leak) and :func:`~shuntcircuit.stability.codrift.check_trim_schedule`
    (coverage with ``step + margin``, overlap of neighbours, selections spanning ``[-drift, drift]``). Fractions:
    ``n_eval`` drifts over each state's selection widened by the step (clipped to ``[-drift, drift]``).

    Parameters
    ----------
    dh : DriftingHost
    options : CompensationOptions
    settings : AsBuiltSettings
    states : int, optional
        ``K`` (default ``options.states``, which must then be set).

    Returns
    -------
    CompensationResult

    Raises
    ------
    ValueError
        No number of states given.
    """
    K = options.states if states is None else v.integer_at_least("states", states, 1)
    if K is None:
        raise ValueError("states must be given (an integer >= 1) for one scheduled design; got None")
    st, D = settings, options.drift
    plan = schedule_plan(K, D, schedule_step(dh, options), options.steps)
    host0 = dh.host(0.0)
    dd = design_drift(dh, plan.residual)
    sh, t_design = robust_shunt(host0, dd, st)
    t = time.perf_counter()
    checks, sched = state_checks(
        host0.nyquist_source(),
        host0.Cp,
        sh,
        plan,
        models=st.models,
        leaks=st.leak,
        margin=st.margin,
        R1=st.R1,
        R2=st.R2,
    )
    pts = _state_points(sh, plan, st, D, options.n_eval)
    return _result(
        least_fractions(dh, pts),
        nominal=fraction_of_eq6(host0, realised_state(sh, st.nominal, R1=st.R1, R2=st.R2)),
        name=f"scheduled, K = {K}",
        option="scheduled",
        design_drift=float(dd),
        stable=bool(sched.safe),
        needs=_schedule_needs(K, options, plan),
        shunts=tuple(ideal_state(sh, g) for g in plan.gains),
        gains=tuple(plan.gains),
        evidence=tuple(_schedule_evidence(sched, plan, dh, D, st.margin)),
        checks=tuple(c for cs in checks for c in cs),
        schedule=sched,
        budget=schedule_budget(sched, dh, D) if all(st_.stable is not None for st_ in sched.states) else None,
        design_seconds=float(t_design),
        check_seconds=time.perf_counter() - t,
        nominal_shunt=sh,
        points=tuple(pts),
    )


def _state_points(sh: OnePort, plan: SchedulePlan, st: AsBuiltSettings, D: float, n_eval: int) -> list:
    """Where the fractions are evaluated: each state's tree (nominal op-amp) on ``n_eval`` drifts of its selection
    widened by the step, clipped to ``[-D, D]``."""
    pts = []
    for (a, b), g in zip(plan.selections, plan.gains, strict=True):
        tree = realised_state(sh, st.nominal, g, R1=st.R1, R2=st.R2)
        lo, hi = max(-D, a - plan.step), min(D, b + plan.step)
        pts.extend((float(d), (tree,)) for d in drift_grid(lo, hi, n_eval))
    return pts


def _schedule_evidence(sched: codrift.TrimScheduleResult, plan: SchedulePlan, dh: DriftingHost, D, margin) -> list:
    """One line per state (stable and selected ranges), the schedule's verdict, the criterion's exactness."""
    ev = [f"state {s.label}: stable {_range_text(s.stable)}, selected {_range_text(s.selected)}" for s in sched.states]
    ev.append(
        f"trim schedule (step {100 * plan.step:.3f} % + margin {100 * margin:g} %): "
        + ("safe" if sched.safe else "NOT safe: " + "; ".join(sched.messages))
    )
    ev.append(scaling_note(dh, D))
    return ev


def _schedule_needs(K: int, options: CompensationOptions, plan: SchedulePlan) -> str:
    """What the schedule needs beyond the fixed circuit (sensor, update rate, potentiometer), one line."""
    if K == 1:
        return f"one state: nothing beyond the fixed circuit (residual +/-{100 * plan.residual:.2f} %)"
    return (
        f"{K} states: temperature sensor +/-{options.sensor_error:g} K at the patch, update within "
        f"{options.temperature_step:g} K; R2 of both NICs set by a {options.steps}-position digital "
        f"potentiometer (calibrated code table) over gains {plan.gains[0]:.4f} .. {plan.gains[-1]:.4f} "
        f"(resolution {100 * plan.resolution:.3f} %); residual +/-{100 * plan.residual:.2f} %"
    )


def compensate(
    dh: DriftingHost, options: CompensationOptions, settings: AsBuiltSettings | None = None
) -> CompensationResult:
    """The scheduled compensation of ``options``: with ``states=None`` the smallest ``K`` of ``state_choices`` that
    is stable with a worst case reaching ``goal`` (or the last tried).

    Parameters
    ----------
    dh : DriftingHost
    options : CompensationOptions
        ``option = "scheduled"``.
    settings : AsBuiltSettings, optional
        Default :class:`~shuntcircuit.design.drift_host.AsBuiltSettings` (the benchmark job's values).

    Returns
    -------
    CompensationResult or None
        None when no number of states has a design (``robust_design`` found none: e.g. the plate's loss floor
        below the band rules Eq. (38) out, docs/stability.md section 6b).

    Raises
    ------
    ValueError
        ``option`` is ``"fixed"`` (no compensation: :func:`evaluate_fixed` checks a fixed shunt over the drift).
    """
    if options.option != "scheduled":
        raise ValueError(
            f"compensate designs the scheduled compensation; got option {options.option!r} (a fixed shunt is "
            "checked over the drift by evaluate_fixed)"
        )
    st = AsBuiltSettings() if settings is None else settings
    res = None
    for K in (options.states,) if options.states is not None else options.state_choices:
        try:
            res = scheduled_design(dh, options, st, K)
        except RuntimeError:  # no state design for this K: more states may leave a smaller residual
            continue
        if res.stable and res.worst >= options.goal:
            break
    return res
