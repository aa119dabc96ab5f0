"""Trim states scheduled by temperature: the plan, each state's exact checks, the code table and its parts.

``K`` trim states selected by a temperature sensor (error ``sensor_error`` K, at most ``temperature_step`` K between
two updates): state ``k`` is the nominal design with both NICs' gains ``R2 / R1`` (a digital potentiometer of
``steps`` positions over the states' gain span) scaled by ``1 + c_k``, so that ``Cn``, ``Co`` (and the DC path
``Rn``, by ``1 / (1 + c_k)``) follow the patch at the state's centre drift ``c_k``; the residual each state must hold
is half the state spacing plus the sensor's drift error (:func:`schedule_plan`, :func:`schedule_step`).

Each state gets its exact stable interval for a drift of the whole patch
(:func:`~shuntcircuit.design.drift_host.source_scaling_check`; :func:`state_checks`, :func:`built_state_checks` as
built) and the schedule is judged by :func:`~shuntcircuit.stability.codrift.check_trim_schedule`; the controller's
code table (:func:`schedule_table`) and the parts it adds to the bill of materials (:func:`schedule_bom_lines`) are
what gets built. The scheduled design itself is :func:`shuntcircuit.design.compensation.scheduled_design`. SI units
(F, ohm, H, Hz, K, degC).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from shuntcircuit import _validation as v
from shuntcircuit.circuits.oneport import Element, OnePort, Parallel, Series
from shuntcircuit.circuits.topologies import with_leak
from shuntcircuit.config import CompensationOptions
from shuntcircuit.design.bom import BomLine
from shuntcircuit.design.drift_host import (
    AsBuiltSettings,
    DriftingHost,
    common_range,
    drift_grid,
    realised_state,
    scale_nic_gains,
    source_scaling_check,
)
from shuntcircuit.design.parts import BomOptions
from shuntcircuit.design.potentiometers import digital_pot_choice
from shuntcircuit.design.trims import part_draws
from shuntcircuit.stability import codrift
from shuntcircuit.stability.as_built import modal_as_built_check
from shuntcircuit.stability.tolerance import MonteCarloResult, tolerance_monte_carlo

__all__ = [
    "SchedulePlan",
    "schedule_plan",
    "schedule_step",
    "state_checks",
    "ideal_state",
    "modal_state_checks",
    "BuiltStates",
    "built_state_checks",
    "built_state_monte_carlo",
    "ScheduleRow",
    "schedule_table",
    "schedule_csv_text",
    "schedule_bom_lines",
]


@dataclass(frozen=True)
class SchedulePlan:
    """The states of a schedule over ``[-drift, drift]``.

    Attributes
    ----------
    centres : tuple of float
        Drift each state is centred on (cells of equal width ``2 drift / K``).
    selections : tuple of (float, float)
        Measured drift over which each state is selected (:func:`~shuntcircuit.stability.codrift.midpoint_selection`).
    gains : tuple of float
        NIC gain factor of each state: ``1 + c_k`` rounded to the nearest of ``steps`` positions spanning the
        first to the last centre.
    step : float
        Largest drift between the measurement and the true drift at selection (sensor error plus the drift
        between two updates).
    residual : float
        Largest relative drift a state must hold about the capacitance its gain matches:
        ``max_k max((1 + b_k + step) / g_k - 1, 1 - (1 + a_k - step) / g_k)``.
    resolution : float
        Gain step of the potentiometer (0 for one state).
    """

    centres: tuple
    selections: tuple
    gains: tuple
    step: float
    residual: float
    resolution: float


def schedule_plan(states: int, drift: float, step: float, steps: int = 256) -> SchedulePlan:
    """Centres, selections, quantised gains and residual of ``states`` trim states over ``[-drift, drift]``.

    Parameters
    ----------
    states : int
        Number of states ``K`` (>= 1).
    drift : float
        Half-width of the range served (> 0).
    step : float
        Drift between measurement and truth at selection (>= 0).
    steps : int
        Positions of the potentiometer over the gain span (>= ``states``, >= 2).

    Returns
    -------
    SchedulePlan

    Raises
    ------
    ValueError
        A value outside its range.
    """
    K = v.integer_at_least("states", states, 1)
    D = v.positive("drift", drift)
    step = v.nonnegative("step", step)
    steps = v.integer_at_least("steps", steps, max(2, K))
    c = -D + (2 * np.arange(K) + 1) * D / K
    sel = codrift.midpoint_selection(c, -D, D) if K > 1 else [(-D, D)]
    if K == 1:
        g, res = np.ones(1), 0.0
    else:
        g_lo, g_hi = 1.0 + c[0], 1.0 + c[-1]
        res = (g_hi - g_lo) / (steps - 1)
        g = g_lo + np.round((1.0 + c - g_lo) / res) * res
    resid = max(
        max((1.0 + b + step) / gk - 1.0, 1.0 - (1.0 + a - step) / gk) for (a, b), gk in zip(sel, g, strict=True)
    )
    return SchedulePlan(
        centres=tuple(float(x) for x in c),
        selections=tuple((float(a), float(b)) for a, b in sel),
        gains=tuple(float(x) for x in g),
        step=float(step),
        residual=float(resid),
        resolution=float(res),
    )


#: what a schedule does not track, as the largest temperature coefficient of each part, ppm/K (magnitude): the
#: NIC reference capacitors (C0G/NP0, the dielectric the BOM requires: +/-30 ppm/K, EIA class 1), the gain
#: resistors R1 and R2 (thin film, the BOM's <= 15 ppm/K each, untracked: their ratio drifts by up to the sum),
#: and the digital potentiometer in R2 (Analog Devices AD5290, +/-15 V, rheostat mode: 35 ppm/K typical, its data
#: sheet; taken on the whole R2 as the bound)
UNTRACKED_TEMPCOS = (
    ("NIC reference capacitors (C0G/NP0)", 30.0),
    ("gain resistors R1, R2 (thin film, untracked ratio)", 30.0),
    ("digital potentiometer in R2 (AD5290 rheostat, typical)", 35.0),
)


@dataclass(frozen=True)
class ScheduleBudget:
    """What a trim schedule leaves for what it does not track, against what that takes.

    Each state is stable beyond its cell (its selection widened by the schedule's step, which already holds the
    sensor error, the update step and the blocked capacitance's uncertainty) by ``room_below`` / ``room_above``
    (the smallest over the states, relative drift). An untracked relative error ``e`` of a NIC's gain
    (``C_ref R2 / R1``) moves the negative capacitance, which cancels about ``Cp``, as a patch drift of about
    ``e`` (one to one: an assumption, first order in ``e``); over the temperature span ``+/- span_K`` about the
    calibration temperature each part of :data:`UNTRACKED_TEMPCOS` takes ``tempco x span_K``.

    Attributes
    ----------
    room_below, room_above : float
        Smallest stable room beyond a cell, below and above (relative drift).
    drift_per_kelvin : float
        The patch's drift per K at its nominal temperature (1/K).
    span_K : float
        Half-width of the temperature range the schedule serves, K.
    parts : tuple of (str, float, float)
        Each untracked part: name, tempco (ppm/K) and the drift it takes over the span (relative).
    host : str
        Where the rooms were found (the tightest check that set them).
    """

    room_below: float
    room_above: float
    drift_per_kelvin: float
    span_K: float
    parts: tuple
    host: str = "one patch, infinite plate"

    def tightened(self, below: float, above: float, host: str) -> ScheduleBudget:
        """The budget with the rooms of another check where they are smaller (e.g. all patches on the modal
        plate)."""
        if below >= self.room_below and above >= self.room_above:
            return self
        return dataclasses.replace(
            self, room_below=min(self.room_below, below), room_above=min(self.room_above, above), host=host
        )

    @property
    def room(self) -> float:
        """The smaller side, relative drift."""
        return min(self.room_below, self.room_above)

    @property
    def used(self) -> float:
        """What the untracked parts take together (worst case: all one way), relative drift."""
        return float(sum(p[2] for p in self.parts))

    @property
    def holds(self) -> bool:
        """The untracked parts fit in the room (strictly)."""
        return self.used < self.room

    def text(self) -> str:
        """One line for the summary (ASCII)."""
        k = abs(self.drift_per_kelvin)
        return (
            f"schedule budget ({self.host}): each state holds {100 * self.room_below:+.2f} % / "
            f"{100 * self.room_above:+.2f} % beyond its cell (sensor and update step included; {self.room / k:.2f} K "
            "of patch drift); untracked over "
            f"+/-{self.span_K:.1f} K: "
            + ", ".join(f"{n} {tc:g} ppm/K {100 * d:.3f} %" for n, tc, d in self.parts)
            + f" = {100 * self.used:.3f} %: {'fits' if self.holds else 'DOES NOT FIT'}"
        )

    def to_dict(self) -> dict:
        """JSON-ready."""
        return {
            "room_below": self.room_below,
            "room_above": self.room_above,
            "drift_per_kelvin": self.drift_per_kelvin,
            "span_K": self.span_K,
            "parts": [{"part": n, "tempco_ppm_per_K": tc, "drift": d} for n, tc, d in self.parts],
            "used": self.used,
            "holds": self.holds,
            "host": self.host,
        }


def schedule_budget(
    sched: codrift.TrimScheduleResult, dh: DriftingHost, drift: float, tempcos=UNTRACKED_TEMPCOS
) -> ScheduleBudget:
    """:class:`ScheduleBudget` of a checked schedule on its patch.

    Parameters
    ----------
    sched : TrimScheduleResult
        The checked schedule (its ``margins`` are the room beyond each cell).
    dh : DriftingHost
        The patch's temperature model (drift per K).
    drift : float
        The drift range the schedule serves, ``+/- drift`` (relative).
    tempcos : sequence of (str, float)
        The untracked parts and their largest tempco, ppm/K.

    Returns
    -------
    ScheduleBudget
    """
    below = min(m[0] for m in sched.margins)
    above = min(m[1] for m in sched.margins)
    k = (dh.drift_after(0.0, 0.5) - dh.drift_after(0.0, -0.5)) / 1.0
    span = abs(v.positive("drift", drift) / k)
    parts = tuple((str(n), float(tc), float(tc) * 1e-6 * span) for n, tc in tempcos)
    return ScheduleBudget(float(below), float(above), float(k), float(span), parts)


def schedule_step(dh: DriftingHost, options: CompensationOptions) -> float:
    """The schedule's step: the largest drift between the measurement and the true drift at selection.

    The largest drift change over ``sensor_error + temperature_step`` K (at five drifts over the range), plus the
    blocked capacitance's own uncertainty ``cp_uncertainty`` (a state's gain then matches a drift off by up to
    ``(1 + drift) cp_uncertainty`` from the true one).

    Parameters
    ----------
    dh : DriftingHost
        The patch whose temperature model maps temperature to drift.
    options : CompensationOptions
        ``drift``, ``sensor_error`` (K), ``temperature_step`` (K), ``cp_uncertainty``.

    Returns
    -------
    float
        Relative drift (dimensionless).
    """
    D = options.drift
    dT = options.sensor_error + options.temperature_step
    u = (1.0 + D) * options.cp_uncertainty
    if not dT:
        return u
    return u + max(max(abs(dh.drift_after(e, dT) - e), abs(dh.drift_after(e, -dT) - e)) for e in drift_grid(-D, D, 5))


def state_checks(
    source,
    Cp: float,
    shunt: OnePort,
    plan: SchedulePlan,
    *,
    models: Sequence,
    leaks: Sequence = (math.inf,),
    margin: float = 0.0,
    R1: float = 10e3,
    R2: float = 10e3,
    f_max: float = 1e9,
) -> tuple[tuple, codrift.TrimScheduleResult]:
    """Each trim state's exact stable drift interval and the schedule's verdict.

    State ``k`` (``shunt`` realised on each op-amp model, NIC gains times ``plan.gains[k]``, each leak across the
    patch) gets the interval of :func:`~shuntcircuit.design.drift_host.source_scaling_check` about its centre
    ``c_k``, common to every model and leak: the drifts of the whole patch for which that state is stable. The
    schedule is judged by :func:`~shuntcircuit.stability.codrift.check_trim_schedule` with ``step = plan.step +
    margin`` over ``[selections[0][0], selections[-1][1]]``.

    Parameters
    ----------
    source : callable
        ``f -> Y_s`` (S) at ``delta = 0``.
    Cp : float
        Its blocked capacitance, F.
    shunt : OnePort
        The nominal ideal-valued shunt.
    plan : SchedulePlan
    models : sequence of (A0, GBW)
        Op-amp models (``(None, None)``: ideal).
    leaks : sequence of float
        Leak resistances across the patch, ohm.
    margin : float
        Extra drift added to the schedule's step (>= 0).
    R1, R2 : float
        NIC gain resistors of the nominal realisation, ohm.
    f_max : float
        Highest frequency of the argument principle, Hz.

    Returns
    -------
    checks : tuple of tuple of CodriftResult
        Per state, one result per model and leak.
    schedule : TrimScheduleResult
    """
    margin = v.nonnegative("margin", margin)
    return _schedule_checks(
        source,
        Cp,
        plan,
        plan.gains,
        lambda g, m: realised_state(shunt, m, g, R1=R1, R2=R2),
        models,
        leaks,
        margin,
        f_max,
    )


def _schedule_checks(source, Cp, plan, gains, tree_of, models, leaks, margin, f_max) -> tuple:
    """Each state's exact source-scaled interval about its centre, common to every op-amp model and leak
    (``tree_of(gain, model)``: the state's tree), and the schedule judged on them (step plus ``margin``)."""
    checks, states = [], []
    for k, (c, (a, b), g) in enumerate(zip(plan.centres, plan.selections, gains, strict=True)):
        res = tuple(
            source_scaling_check(source, with_leak(tree_of(g, m), r), f_max, Cp=Cp, centre=c)
            for m in models
            for r in leaks
        )
        checks.append(res)
        rng = common_range(res)
        glob = rng if rng is not None and rng[0] < rng[1] else None
        states.append(codrift.TrimState(label=f"{k} (gain {g:.5f})", stable=glob, selected=(a, b)))
    required = (plan.selections[0][0], plan.selections[-1][1])
    return tuple(checks), codrift.check_trim_schedule(states, plan.step + margin, required)


def ideal_state(shunt: OnePort, gain: float) -> OnePort:
    """The ideal-valued shunt a state realises: negative elements converted by the NICs (``C x gain``, ``R / gain``,
    ``L / gain``); positive ones unchanged.

    Parameters
    ----------
    shunt : OnePort
        Ideal-valued shunt at unit gain (F, ohm, H).
    gain : float
        NIC gain factor of the state (> 0).

    Returns
    -------
    OnePort
    """

    def walk(node):
        if isinstance(node, Element):
            if node.value < 0:
                return Element(node.kind, node.value * (gain if node.kind == "C" else 1.0 / gain), node.name)
            return node
        if isinstance(node, Series | Parallel):
            return type(node)(tuple(walk(p) for p in node.parts))
        return node

    return walk(shunt)


def modal_state_checks(
    result,
    dh: DriftingHost,
    options: CompensationOptions,
    settings: AsBuiltSettings,
    source,
    patches,
    values: dict | None = None,
) -> tuple:
    """Every trim state of a scheduled result with all patches on the modal plate, at the patch values of the drift
    its gain matches (``C_b``, ``gamma^2`` by ``g_k``): the exact range of a further common drift of the blocked
    capacitances there (:func:`shuntcircuit.stability.as_built.modal_as_built_check`, every op-amp model and leak) must
    cover the state's selection widened by the sensor step, about that point. (A further drift moves ``C_b``
    alone, the coupling fixed: over the cell's width, a few per cent, the difference to a drift of the whole patch
    is ``(C_LF - C_b) / C_b`` of the drift.)

    Parameters
    ----------
    result : CompensationResult
        A scheduled result.
    dh : DriftingHost
    options : CompensationOptions
    settings : AsBuiltSettings
    source : PlateSourceMatrix
        All patches on the modal plate (its basis is reused for every state).
    patches : sequence of piezo.Patch
        The patches of ``source``.
    values : dict, optional
        ``Cp`` (F), ``gamma`` (N/V), ``stiffness`` (N/m) per patch at no drift under another electromechanical
        model (e.g. ``Targets.variant_values()``): the whole patch then drifts from these (``C_b``, ``gamma^2`` by
        ``g_k``, the stiffness unchanged, as the temperature model moves any variant); default: the drifting
        host's model.

    Returns
    -------
    tuple of (int, float, AsBuiltCheck)
        State, the further drift it must cover (either way), the check.
    """
    from shuntcircuit.stability.nyquist_matrix import plate_source_matrix

    if result.option != "scheduled":
        raise ValueError(f"modal_state_checks needs a scheduled result; got option {result.option!r}")
    st = settings
    D = options.drift
    plan = schedule_plan(len(result.gains), D, schedule_step(dh, options), options.steps)
    n = len(source.Cp)
    out = []
    for k, ((a, b), g) in enumerate(zip(plan.selections, result.gains, strict=True)):
        c = g - 1.0
        lo, hi = max(-D, a - plan.step), min(D, b + plan.step)
        need = max((1 + hi) / (1 + c) - 1, 1 - (1 + lo) / (1 + c))
        if values is None:
            em = dh.electromechanics_at(c)
            vals = {"Cp": [em.capacitance_blocked] * n, "gamma": [em.gamma] * n, "stiffness": [em.stiffness] * n}
        else:
            vals = {
                "Cp": [x * g for x in values["Cp"]],
                "gamma": [x * math.sqrt(g) for x in values["gamma"]],
                "stiffness": list(values["stiffness"]),
            }
        src = plate_source_matrix(dh.plate, list(patches), f_cut=None, basis=source.basis, **vals, **source.options)
        chk = modal_as_built_check(
            dh.plate,
            None,
            result.shunts[k],
            drift=need,
            margin=st.margin,
            A0=st.A0,
            GBW=st.GBW,
            spread=st.spread,
            source=src,
            leak=st.leak,
        )
        out.append((k, need, chk))
    return tuple(out)


@dataclass(frozen=True)
class BuiltStates:
    """The trim states of a scheduled compensation as built, under one electromechanical model.

    Attributes
    ----------
    model : str
        The electromechanical model (:data:`shuntcircuit.transducer.piezo.MODEL_VARIANTS` name).
    checks : tuple of tuple of CodriftResult
        Per state, one exact source-scaled result per op-amp model and leak (about the state's centre).
    schedule : TrimScheduleResult
        The schedule judged on these intervals (coverage with the sensor step plus margin, overlaps).
    """

    model: str
    checks: tuple
    schedule: codrift.TrimScheduleResult

    @property
    def safe(self) -> bool:
        """Whether the schedule is safe as built under this model."""
        return bool(self.schedule.safe)

    def ranges(self) -> list:
        """Per state the drift interval common to its op-amp models and leaks (None: a check failed)."""
        return [common_range(cs) for cs in self.checks]


def built_state_checks(
    result,
    dh: DriftingHost,
    options: CompensationOptions,
    built: OnePort,
    hosts: Sequence,
    *,
    models: Sequence,
    leaks: Sequence = (math.inf,),
    margin: float = 0.0,
) -> tuple:
    """Every trim state of a scheduled result *as built* (catalogue op-amp, standard values, trimmed NIC gains,
    each state's code scaling the trimmed ``R2`` of both NICs) on one patch of the infinite plate, under each
    electromechanical model: the exact source-scaled interval of the whole-patch drift about the state's centre
    (:func:`~shuntcircuit.design.drift_host.source_scaling_check`, every op-amp model and leak), and the schedule
    judged on them (:func:`~shuntcircuit.stability.codrift.check_trim_schedule`, step plus ``margin``).

    Parameters
    ----------
    result : CompensationResult
        A scheduled result.
    dh : DriftingHost
        Its drifting patch (for the sensor step).
    options : CompensationOptions
    built : OnePort
        The built circuit of the nominal state (:attr:`shuntcircuit.design.hardware.BuiltShunt.built`).
    hosts : sequence of (str, HostModel)
        The patch under each electromechanical model (the default first).
    models : sequence of (A0, GBW)
        Op-amp models of the built circuit's checks (``(None, None)``: ideal; GBW in Hz).
    leaks : sequence of float
        Leak resistances across the patch, ohm.
    margin : float
        Extra drift each state must cover (>= 0).

    Returns
    -------
    tuple of BuiltStates
        One per host.
    """
    from shuntcircuit.design.hardware import with_opamp

    if result.option != "scheduled":
        raise ValueError(f"built_state_checks needs a scheduled result; got option {result.option!r}")
    margin = v.nonnegative("margin", margin)
    plan = schedule_plan(len(result.gains), options.drift, schedule_step(dh, options), options.steps)

    def tree_of(g, m):
        return with_opamp(scale_nic_gains(built, g), *m)

    out = []
    for name, host in hosts:
        checks, sched = _schedule_checks(
            host.nyquist_source(), host.Cp, plan, result.gains, tree_of, models, leaks, margin, 1e9
        )
        out.append(BuiltStates(name, checks, sched))
    return tuple(out)


def built_state_monte_carlo(
    result,
    dh: DriftingHost,
    options: CompensationOptions,
    built,
    hosts: Sequence,
    *,
    model: tuple,
    leaks: Sequence = (math.inf,),
    margin: float = 0.0,
    bom_options=None,
    n: int = 40,
    rng=0,
) -> MonteCarloResult:
    """Tolerance Monte Carlo of the trim states as built: each draw (parts within tolerance, NIC gains re-trimmed
    at assembly within the trim resolution, the state's code then scaling ``R2``) is checked as one state under
    one electromechanical model, draw ``j`` as state ``j mod K`` under ``hosts[(j // K) mod len(hosts)]``: 40
    draws with ten states and four models check every pair once. A draw passes when its exact source-scaled
    interval (nominal op-amp model, every leak) covers the state's selection widened by the sensor step plus
    ``margin``.

    Parameters
    ----------
    result : CompensationResult
        A scheduled result.
    dh : DriftingHost
    options : CompensationOptions
    built : BuiltShunt
        The nominal built circuit with its trims (:class:`shuntcircuit.design.hardware.BuiltShunt`).
    hosts : sequence of (str, HostModel)
        The patch under each electromechanical model.
    model : (float, float)
        The op-amp's nominal single-pole model ``(A0, GBW)`` (GBW in Hz).
    leaks : sequence of float
        Leak resistances, ohm.
    margin : float
        Extra drift each state must cover (>= 0).
    bom_options : BomOptions, optional
        Series, tolerances and trim resolution.
    n : int
        Draws (>= 1).
    rng : int or numpy.random.Generator
        Seed of the parts' draws (the trim errors use ``seed + 1``).

    Returns
    -------
    MonteCarloResult
    """
    from shuntcircuit.design.built_checks import CyclingCheck
    from shuntcircuit.design.hardware import compensate, trim_targets, with_opamp

    if result.option != "scheduled":
        raise ValueError(f"built_state_monte_carlo needs a scheduled result; got option {result.option!r}")
    opts = BomOptions() if bom_options is None else bom_options
    plan = schedule_plan(len(result.gains), options.drift, schedule_step(dh, options), options.steps)
    K = len(result.gains)
    targets = trim_targets(built.built, built.trims)
    gen_trim = np.random.default_rng((rng if isinstance(rng, int) else 0) + 1)
    # draw j: state j mod K under host (j // K) mod len(hosts), i.e. the (host, state) pairs in turn
    pairs = [(k, h.nyquist_source(), h.Cp) for _, h in hosts for k in range(K)]

    def check(pair, tree) -> bool:
        k, src, Cp = pair
        a, b = plan.selections[k]
        need = (a - plan.step - margin, b + plan.step + margin)
        t = with_opamp(
            scale_nic_gains(compensate(tree, targets, opts.trim_resolution, gen_trim), result.gains[k]), *model
        )
        for r in leaks:
            chk = source_scaling_check(src, with_leak(t, r), 1e9, Cp=Cp, centre=plan.centres[k], n_points=1500)
            if not (chk.stable and chk.drift_range[0] < need[0] and chk.drift_range[1] > need[1]):
                return False
        return True

    return tolerance_monte_carlo(part_draws(built.built, opts), CyclingCheck(pairs, check), None, n=n, rng=rng)


@dataclass(frozen=True)
class ScheduleRow:
    """One trim state of a scheduled compensation as the controller writes it.

    Attributes
    ----------
    state : int
        State index (0 = coldest).
    temperature : (float, float)
        Patch temperatures (degC) over which the state is selected.
    drift : (float, float)
        The same as relative drifts of the blocked capacitance.
    gain : float
        NIC gain factor of the state (the negative capacitances scale by it).
    code : int
        Potentiometer code (0 .. ``steps - 1``), the same for every NIC.
    R2 : dict
        Designator of each NIC's gain resistor -> its value in this state, ohm.
    """

    state: int
    temperature: tuple
    drift: tuple
    gain: float
    code: int
    R2: dict


def schedule_table(result, dh: DriftingHost, R2: dict, steps: int) -> tuple[ScheduleRow, ...]:
    """The code table of a scheduled compensation: per state the temperatures it is selected at, its gain, the
    potentiometer code and every NIC gain resistor's value (``R2`` of the built circuit times the gain).

    Parameters
    ----------
    result : CompensationResult
        A scheduled result (``result.schedule`` set).
    dh : DriftingHost
        The patch whose temperature model maps drift to temperature.
    R2 : dict
        Designator -> value (ohm) of each NIC gain resistor of the built circuit at gain 1.
    steps : int
        Potentiometer positions over the states' gain span (as the schedule was planned, >= 2).

    Returns
    -------
    tuple of ScheduleRow

    Raises
    ------
    ValueError
        When ``result`` is not a scheduled one, or an ``R2`` value is not > 0.
    """
    if result.option != "scheduled" or len(result.gains) < 1:
        raise ValueError(f"schedule_table needs a scheduled result; got option {result.option!r}")
    R2 = {k: v.positive(f"R2[{k}]", x, "ohm") for k, x in dict(R2).items()}
    gains = np.asarray(result.gains, dtype=float)
    K = gains.size
    D = max(abs(d) for d, _ in result.fractions)
    sel = codrift.midpoint_selection(list(-D + (2 * np.arange(K) + 1) * D / K), -D, D) if K > 1 else [(-D, D)]
    steps = v.integer_at_least("steps", steps, 2)
    res = (gains[-1] - gains[0]) / (steps - 1) if K > 1 else 0.0
    rows = []
    for k, (g, (a, b)) in enumerate(zip(gains, sel, strict=True)):
        code = 0 if res == 0.0 else int(round((g - gains[0]) / res))
        rows.append(
            ScheduleRow(
                state=k,
                temperature=(float(dh.temperature_at(a)), float(dh.temperature_at(b))),
                drift=(float(a), float(b)),
                gain=float(g),
                code=code,
                R2={name: float(val * g) for name, val in R2.items()},
            )
        )
    return tuple(rows)


def schedule_csv_text(rows, circuit: str) -> str:
    """The code table as CSV text (one line per state; temperatures in degC, drifts as fractions, ohm).

    Parameters
    ----------
    rows : sequence of ScheduleRow
    circuit : str
        The shunt's name (first column).

    Returns
    -------
    str
    """
    names = list(rows[0].R2) if rows else []
    head = ["circuit", "state", "from_degC", "to_degC", "drift_from", "drift_to", "gain", "code"]
    out = [",".join(head + [f"{n}_ohm" for n in names])]
    for r in rows:
        vals = [circuit, str(r.state), f"{r.temperature[0]:.3f}", f"{r.temperature[1]:.3f}"]
        vals += [f"{r.drift[0]:.6f}", f"{r.drift[1]:.6f}", f"{r.gain:.6f}", str(r.code)]
        vals += [f"{r.R2[n]:.6g}" for n in names]
        out.append(",".join(vals))
    return "\n".join(out) + "\n"


def schedule_bom_lines(
    rows, circuit: str, sensor_error: float, steps: int, table_file: str = "", sensor: str = ""
) -> tuple:
    """The parts a scheduled compensation adds to the bill of materials: one digital potentiometer per NIC gain
    resistor (rheostat in series with a fixed part that is the state-0 value less the span) and the temperature
    sensor at the patch.

    Parameters
    ----------
    rows : sequence of ScheduleRow
    circuit : str
        The shunt's netlist name.
    sensor_error : float
        The sensor's error bound, K.
    steps : int
        Potentiometer positions.
    table_file : str
        Name of the code table's file (named in the sensor's note).
    sensor : str
        The sensor part (first in its line's note; empty: not named).

    Returns
    -------
    tuple of BomLine
    """
    lines = []
    for name in rows[0].R2:
        lo, hi = rows[0].R2[name], rows[-1].R2[name]
        span = hi - lo
        pot = digital_pot_choice(lo, hi, span / (steps - 1))
        lines.append(
            BomLine(
                circuit=circuit,
                designator=f"{name}_D",
                kind="digital-potentiometer",
                value=span,
                unit="ohm",
                trim_min=lo,
                trim_max=hi,
                fixed_part=name,
                note=(
                    f"{steps}-position rheostat in series with {name} (fixed part {lo:.6g} ohm less the wiper "
                    f"resistance): {name} from {lo:.6g} to {hi:.6g} ohm over the states; rated for the NIC's "
                    "node voltages; codes calibrated at assembly (measured per code)"
                    + ("" if pot.meets else "; the part CANNOT BE MET at this resolution (construction)")
                ),
                construction=pot.text,
            )
        )
    lines.append(
        BomLine(
            circuit=circuit,
            designator="TS1",
            kind="temperature-sensor",
            note=(
                (f"{sensor}; " if sensor else "")
                + f"at the patch (thermal contact), error <= {sensor_error:g} K; the controller selects the state "
                f"from the code table{f' ({table_file})' if table_file else ''} and writes the code to every "
                "potentiometer"
            ),
        )
    )
    return tuple(lines)
