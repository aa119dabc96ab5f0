"""Drift compensation of an Eq. (38) shunt: fixed, tracking NIC references, or trim states scheduled by temperature.

A fixed shunt must be stable for every relative drift ``delta`` of the patch's blocked capacitance in
``[-drift, drift]`` (``Cp -> Cp (1 + delta)``, mostly temperature: :mod:`shuntcircuit.transducer.temperature`),
and the price is the match: on the benchmark 82.5 % of the Eq. (6) reduction at 25 degC and 67.7 % at the worst
drift (one patch of the infinite plate; docs/compensation.md). Compensation shrinks the drift the shunt itself
must hold (its *residual*):

* ``"fixed"``: the shunt of :func:`shuntcircuit.design.robust.robust_design` at the full drift (reference);
* ``"tracking"``: the NICs' reference capacitors (``Cn``, ``Co``) are pieces of the patch's ceramic at the
  patch's temperature, trimmed at assembly; they follow ``(1 + tau delta)(1 + mu)`` with a static residual
  ``mu`` (``mismatch``) and a temperature-coefficient ratio ``tau = 1 +/- tc_mismatch``; residual
  ``mismatch + tc_mismatch drift``;
* ``"scheduled"``: ``K`` trim states selected by a temperature sensor (error ``sensor_error`` K, at most
  ``temperature_step`` K between two updates): state ``k`` is the nominal design with both NICs' gains
  ``R2 / R1`` (a digital potentiometer of ``steps`` positions over the states' gain span) scaled by
  ``1 + c_k``, so that ``Cn``, ``Co`` (and the DC path ``Rn``, by ``1 / (1 + c_k)``) follow the patch at the
  state's centre drift ``c_k``; residual half the state spacing plus the sensor's drift error.

Every design is made by :func:`~shuntcircuit.design.robust.robust_design` at its residual (one patch, infinite
plate, default electromechanical model, the job's as-built options: :class:`AsBuiltSettings`) and verified as
built (every op-amp model and leak) over the whole drift range with the patch model of the temperature model:
``C_b`` and ``gamma`` of the drifted patch (:class:`DriftingHost`). Fractions are of the Eq. (6) reduction in dB,
band mean on the linear grid, with the nominal single-pole op-amps and no leak. SI units (F, ohm, H, Hz, K, degC).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from shuntcircuit import _validation as v
from shuntcircuit.circuits.nic import NIC
from shuntcircuit.circuits.oneport import OnePort, Parallel, Series
from shuntcircuit.circuits.topologies import with_leak
from shuntcircuit.config import COMPENSATION_OPTIONS, CompensationOptions
from shuntcircuit.design.host import HostModel, as_built_check, efficiency, host_model
from shuntcircuit.design.robust import robust_design
from shuntcircuit.mechanics.plate import Plate
from shuntcircuit.stability import codrift
from shuntcircuit.stability.as_built import modal_as_built_check, opamp_models
from shuntcircuit.stability.nyquist import nyquist_check
from shuntcircuit.transducer.piezo import Electromechanics, Patch
from shuntcircuit.transducer.temperature import TemperatureModel, material_at

__all__ = [
    "OPTIONS",
    "AsBuiltSettings",
    "CompensationOptions",
    "DriftingHost",
    "SchedulePlan",
    "CompensationResult",
    "scale_nic_gains",
    "BuiltStates",
    "built_state_checks",
    "built_state_monte_carlo",
    "realised_state",
    "fraction_of_eq6",
    "schedule_plan",
    "source_scaling_check",
    "common_range",
    "design_drift",
    "tracking_shunt",
    "state_checks",
    "fixed_design",
    "with_variant_fractions",
    "evaluate_fixed",
    "tracking_residual",
    "tracking_design",
    "scheduled_design",
    "compensate",
    "frontier",
    "format_frontier",
    "ScheduleRow",
    "schedule_table",
    "modal_state_checks",
    "schedule_csv_text",
    "schedule_bom_lines",
    "state_netlist_text",
]

#: the compensation options (defined with the config's options: :data:`shuntcircuit.config.COMPENSATION_OPTIONS`)
OPTIONS = COMPENSATION_OPTIONS

#: temperature change (K) across which the drift slope of a temperature model is measured
_SLOPE_DT = 0.5


# ----------------------------------------------------------------------------------------------- options


@dataclass(frozen=True)
class AsBuiltSettings:
    """How every design is made and checked as built (the design job's options; :meth:`from_config`).

    Parameters
    ----------
    A0 : float
        Op-amp open-loop DC gain (dimensionless, > 0).
    GBW : float
        Nominal gain-bandwidth product, Hz (> 0).
    spread : float
        GBW spread factor (>= 1): models ideal, GBW / spread, GBW, GBW x spread.
    dc_resistance : float or None
        Magnitude of the DC path ``Rn = -dc_resistance`` across ``Cn`` (ohm, > 0); None: no DC path.
    leak : tuple of float
        Leakage resistances across the patch at which every check runs, ohm (> 0; ``inf``: none).
    margin : float
        Extra relative drift every stable range must cover (dimensionless, >= 0).
    R1, R2 : float
        NIC gain resistors of the realisation, ohm (> 0); the trim states scale ``R2``.
    popsize, maxiter : int
        Differential-evolution population multiplier and generations of each ``robust_design`` (>= 1).
    seed : int
        Seed of each ``robust_design`` (reproducible).
    modal_source : PlateSourceMatrix or None
        All patches on the modal plate (blocked capacitances of the nominal patch): each ``robust_design`` keeps
        its clearance there too and verifies its answer on it; None: the infinite plate only.
    variants : tuple of (str, HostModel, PlateSourceMatrix or None)
        Other electromechanical models of the patch at no drift (name, host, and all patches on the modal plate
        under it, or None): each ``robust_design`` keeps its clearance and verifies under each too
        (``robust_design(variants=)``); empty: the default model only.

    Raises
    ------
    ValueError
        A value outside its range (the message names it).
    """

    A0: float = 1e5
    GBW: float = 1e6
    spread: float = 2.0
    dc_resistance: float | None = 1e7 / 3.0
    leak: tuple = (math.inf, 1e7)
    margin: float = 0.002
    R1: float = 10e3
    R2: float = 10e3
    popsize: int = 8
    maxiter: int = 40
    seed: int = 0
    modal_source: object = None
    variants: tuple = ()

    def __post_init__(self):
        object.__setattr__(self, "A0", v.positive("A0", self.A0))
        object.__setattr__(self, "GBW", v.positive("GBW", self.GBW, "Hz"))
        sp = v.finite("spread", self.spread)
        if not sp >= 1.0:
            raise ValueError(f"spread must be >= 1; got {sp!r}")
        object.__setattr__(self, "spread", sp)
        if self.dc_resistance is not None:
            object.__setattr__(self, "dc_resistance", v.positive("dc_resistance", self.dc_resistance, "ohm"))
        leak = tuple(self.leak) if isinstance(self.leak, Sequence) else None
        if not leak:
            raise ValueError(f"leak must be a non-empty sequence of resistances (ohm, inf: none); got {self.leak!r}")
        vals = []
        for r in leak:
            r = v.real_scalar("leak", r)
            if not r > 0:
                raise ValueError(f"leak resistances must be > 0 ohm (inf: none); got {r!r}")
            vals.append(r)
        object.__setattr__(self, "leak", tuple(vals))
        object.__setattr__(self, "margin", v.nonnegative("margin", self.margin))
        object.__setattr__(self, "R1", v.positive("R1", self.R1, "ohm"))
        object.__setattr__(self, "R2", v.positive("R2", self.R2, "ohm"))
        object.__setattr__(self, "popsize", v.integer_at_least("popsize", self.popsize, 1))
        object.__setattr__(self, "maxiter", v.integer_at_least("maxiter", self.maxiter, 1))
        object.__setattr__(self, "seed", v.integer_at_least("seed", self.seed, 0))

    @classmethod
    def from_config(cls, config, **overrides) -> AsBuiltSettings:
        """The design job's options: ``[opamp] A0, GBW``, ``[stability] gbw_spread, drift_margin``,
        ``[hardware] leak_resistance, dc_resistance``.

        Parameters
        ----------
        config : shuntcircuit.config.DesignConfig
        **overrides
            Fields to replace (e.g. ``popsize``).

        Returns
        -------
        AsBuiltSettings
        """
        base = {
            "A0": config.opamp.A0,
            "GBW": config.opamp.GBW,
            "spread": config.stability.gbw_spread,
            "margin": config.stability.drift_margin,
            "leak": tuple(config.hardware.leak_values),
            "dc_resistance": config.hardware.dc_resistance,
        }
        return cls(**{**base, **overrides})

    @property
    def models(self) -> tuple:
        """The op-amp models ``(A0, GBW)`` of :func:`shuntcircuit.stability.as_built.opamp_models`, ideal first."""
        return opamp_models(self.A0, self.GBW, self.spread)

    @property
    def nominal(self) -> tuple:
        """The nominal single-pole model ``(A0, GBW)`` of the fractions."""
        return (self.A0, self.GBW)


# ------------------------------------------------------------------------------------- drifting host


@dataclass(frozen=True)
class DriftingHost:
    """One patch on its plate at any drift of its blocked capacitance, through a temperature model.

    The drift ``delta`` is reached at the temperature ``T(delta)`` where the patch model re-evaluated with the
    material at ``T`` (:func:`~shuntcircuit.transducer.temperature.material_at`, :meth:`Patch.electromechanics`)
    has ``C_b(T) = C_b(T0) (1 + delta)``; ``C_b``, ``gamma`` and ``K`` of the base electromechanics scale by the
    model's ratios (with constant ``k31``, the library default: ``C_b (1 + delta)``, ``gamma sqrt(1 + delta)``,
    ``K`` unchanged).

    Parameters
    ----------
    plate : Plate
        Host plate.
    patch : Patch
        The patch (material at ``temperature.T_ref``).
    band : (float, float)
        Band of the figures of merit, Hz.
    electromechanics : Electromechanics
        The patch's electromechanics at ``T0`` (e.g. the design job's, calibrated to measured capacitances).
    temperature : TemperatureModel
        Temperature dependence of the patch's material.
    n_patches : int
        The N of Eq. (6) (>= 1).
    T0 : float or None
        Temperature of ``delta = 0``, degC (default ``temperature.T_ref``).
    n_points : int
        Band grid points of each host (>= 8).

    Raises
    ------
    TypeError, ValueError
        Wrong types, or a value outside its range.
    """

    plate: Plate
    patch: Patch
    band: tuple
    electromechanics: Electromechanics
    temperature: TemperatureModel
    n_patches: int = 6
    T0: float | None = None
    n_points: int = 600
    _memo: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self):
        for name, cls in (
            ("plate", Plate),
            ("patch", Patch),
            ("electromechanics", Electromechanics),
            ("temperature", TemperatureModel),
        ):
            if not isinstance(getattr(self, name), cls):
                raise TypeError(f"{name} must be a {cls.__name__}; got {type(getattr(self, name)).__name__}")
        lo, hi = (v.positive("band[0]", self.band[0], "Hz"), v.positive("band[1]", self.band[1], "Hz"))
        if not lo < hi:
            raise ValueError(f"band must satisfy f_lo < f_hi; got {self.band!r}")
        object.__setattr__(self, "band", (lo, hi))
        object.__setattr__(self, "n_patches", v.integer_at_least("n_patches", self.n_patches, 1))
        object.__setattr__(self, "n_points", v.integer_at_least("n_points", self.n_points, 8))
        T0 = self.temperature.T_ref if self.T0 is None else v.finite("T0", self.T0, "degC")
        self.temperature.check_temperature(T0)
        object.__setattr__(self, "T0", float(T0))

    @classmethod
    def from_targets(cls, config, tg, index: int = 0, temperature: TemperatureModel | None = None) -> DriftingHost:
        """The design job's patch ``index``, from its :class:`shuntcircuit.design.targets.Targets` (the
        electromechanics it computed, measured capacitances included; not recomputed).

        Parameters
        ----------
        config : shuntcircuit.config.DesignConfig
        tg : shuntcircuit.design.targets.Targets
        index : int
            Patch index (>= 0).
        temperature : TemperatureModel, optional
            Default: the library model of the config's material (by its name).

        Returns
        -------
        DriftingHost
        """
        from shuntcircuit.transducer.piezo import MATERIALS
        from shuntcircuit.transducer.temperature import temperature_model_by_name

        if isinstance(index, bool) or not isinstance(index, int) or not 0 <= index < len(tg.patches):
            raise ValueError(f"index must be an integer in [0, {len(tg.patches) - 1}]; got {index!r}")
        patch = tg.patches[index]
        if temperature is None:
            key = next((k for k, m in MATERIALS.items() if m.name == patch.material.name), None)
            if key is None:
                raise ValueError(
                    f"no library temperature model for the material {patch.material.name!r}: pass temperature="
                )
            temperature = temperature_model_by_name(key)
        return cls(config.plate, patch, tuple(tg.band), tg.electromechanics[index], temperature, len(tg.patches))

    def _state(self, T: float) -> tuple[float, float, float]:
        key = ("state", float(T))
        if key not in self._memo:
            p = dataclasses.replace(self.patch, material=material_at(self.patch.material, self.temperature, T))
            em = p.electromechanics(self.plate)
            self._memo[key] = (em.capacitance_blocked, em.gamma, em.stiffness)
        return self._memo[key]

    def drift_at(self, T: float) -> float:
        """Relative drift of ``C_b`` at the temperature ``T`` (degC) from ``T0``.

        Parameters
        ----------
        T : float
            degC, inside the model's ``T_range``.

        Returns
        -------
        float
        """
        T = float(self.temperature.check_temperature(v.finite("T", T, "degC")))
        return self._state(T)[0] / self._state(self.T0)[0] - 1.0

    def temperature_at(self, delta: float) -> float:
        """The temperature (degC) at which ``C_b`` has drifted by ``delta`` (bisection to 1e-9 K).

        Parameters
        ----------
        delta : float
            Relative drift.

        Returns
        -------
        float

        Raises
        ------
        ValueError
            ``delta`` not reached inside the model's ``T_range``.
        """
        from scipy.optimize import brentq

        delta = v.finite("delta", delta)
        if delta == 0.0:
            return self.T0
        lo, hi = self.temperature.T_range
        end = hi if (self.drift_at(hi) - self.drift_at(self.T0)) * delta > 0 else lo
        if (self.drift_at(end) - delta) * (0.0 - delta) > 0:
            raise ValueError(
                f"delta {delta:+.4g} is not reached between {self.T0:g} and {end:g} degC (the model's T_range)"
            )
        return float(brentq(lambda t: self.drift_at(t) - delta, *sorted((self.T0, end)), xtol=1e-9))

    def drift_after(self, delta: float, dT: float) -> float:
        """The drift after a temperature change ``dT`` (K) from the temperature of ``delta``.

        Parameters
        ----------
        delta : float
            Relative drift.
        dT : float
            Temperature change, K.

        Returns
        -------
        float
        """
        return self.drift_at(self.temperature_at(delta) + v.finite("dT", dT, "K"))

    @property
    def slope(self) -> float:
        """``d delta / d T`` at ``T0`` (1/K; central difference over +/-0.5 K)."""
        return (self.drift_at(self.T0 + _SLOPE_DT) - self.drift_at(self.T0 - _SLOPE_DT)) / (2 * _SLOPE_DT)

    def electromechanics_at(self, delta: float) -> Electromechanics:
        """The patch's electromechanics at the drift ``delta`` (the base values times the model's ratios).

        Parameters
        ----------
        delta : float

        Returns
        -------
        Electromechanics
        """
        T = self.temperature_at(delta)
        c, g, k = self._state(T)
        c0, g0, k0 = self._state(self.T0)
        em = self.electromechanics
        Cb = em.capacitance_blocked * (1.0 + delta)  # exactly the requested drift (c / c0 to 1e-9 K)
        return Electromechanics(Cb, em.gamma * g / g0, em.stiffness * (k / k0 if k0 else 1.0), em.model)

    def scaling_error(self, deltas: Sequence[float]) -> float:
        """Largest ``|Y_s(delta) / ((1 + delta) Y_s(0)) - 1|`` on the band grid over ``deltas``: 0 when the patch's
        admittance drifts as a whole (constant ``k31`` and compliance), the premise of
        :func:`source_scaling_check`.

        Parameters
        ----------
        deltas : sequence of float

        Returns
        -------
        float
        """
        Y0 = self.host(0.0).Ys
        return max(float(np.max(np.abs(self.host(d).Ys / ((1.0 + d) * Y0) - 1.0))) for d in deltas)

    def host(self, delta: float = 0.0) -> HostModel:
        """The :class:`~shuntcircuit.design.host.HostModel` at the drift ``delta`` (memoised).

        Parameters
        ----------
        delta : float

        Returns
        -------
        HostModel
        """
        delta = float(v.finite("delta", delta))
        key = ("host", round(delta, 12))
        if key not in self._memo:
            em = self.electromechanics_at(delta)
            self._memo[key] = host_model(
                self.plate,
                self.patch,
                self.band,
                n_patches=self.n_patches,
                n_points=self.n_points,
                Cp=em.capacitance_blocked,
                gamma=em.gamma,
                stiffness=em.stiffness,
            )
        return self._memo[key]


# ------------------------------------------------------------------------------------- building blocks


def scale_nic_gains(tree: OnePort, factor: float) -> OnePort:
    """Every NIC of a realised tree with its gain ``R2 / R1`` times ``factor`` (``R2 -> factor R2``).

    With an ideal op-amp ``Z_in = -Zn R1 / R2``: a converted capacitance scales by ``factor``, a converted
    resistance or inductance by ``1 / factor``. With a single-pole op-amp the NIC's own dynamics change with the
    gain too (that is what a digital potentiometer in ``R2`` does).

    Parameters
    ----------
    tree : OnePort
        A realised tree (:func:`shuntcircuit.circuits.realise`).
    factor : float
        Gain factor (> 0).

    Returns
    -------
    OnePort

    Raises
    ------
    TypeError
        ``tree`` is not a OnePort.
    ValueError
        ``factor`` not finite and > 0.
    """
    if not isinstance(tree, OnePort):
        raise TypeError(f"tree must be a OnePort; got {type(tree).__name__}")
    factor = v.positive("factor", factor)

    def walk(node):
        if isinstance(node, NIC):
            return dataclasses.replace(node, R2=node.R2 * factor)
        if isinstance(node, Series | Parallel):
            return type(node)(tuple(walk(p) for p in node.parts))
        return node

    return walk(tree)


def realised_state(shunt: OnePort, model: tuple, gain: float = 1.0, *, R1: float = 10e3, R2: float = 10e3) -> OnePort:
    """``shunt`` (ideal values) realised with NICs on the op-amp ``model`` and every NIC gain times ``gain``.

    Parameters
    ----------
    shunt : OnePort
        Ideal-valued shunt.
    model : (float or None, float or None)
        ``(A0, GBW)`` (Hz); ``(None, None)``: ideal op-amps.
    gain : float
        NIC gain factor of the trim state (> 0).
    R1, R2 : float
        NIC gain resistors of the nominal realisation, ohm.

    Returns
    -------
    OnePort
    """
    from shuntcircuit.circuits import realise

    A0, GBW = model
    tree = realise(shunt, R1=R1, R2=R2) if A0 is None else realise(shunt, R1=R1, R2=R2, A0=A0, GBW=GBW)
    return tree if gain == 1.0 else scale_nic_gains(tree, gain)


def fraction_of_eq6(host: HostModel, shunt: OnePort) -> float:
    """Band-averaged dB reduction ``10 log10(1 + eff x)`` of ``shunt`` on ``host`` over the Eq. (6) value.

    Parameters
    ----------
    host : HostModel
    shunt : OnePort
        Ideal-valued or realised.

    Returns
    -------
    float
        Dimensionless (1: the Eq. 6 reduction).
    """
    eff = efficiency(host, shunt)
    db = float(np.mean(10.0 * np.log10(np.maximum(1.0 + eff * host.x, 1e-6))))
    return db / host.eq6_db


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


def source_scaling_check(
    source, shunt, f_max: float, *, Cp: float, centre: float = 0.0, **nyquist_kwargs
) -> codrift.CodriftResult:
    """Exact stable interval of ``delta`` for the loop ``(1 + delta) Y_s + Y_sh``: the whole source drifts.

    With constant ``k31`` and compliance (the library's temperature models) ``C_b`` and ``gamma^2`` both scale
    by ``1 + delta`` and ``K`` is constant, so the patch's Norton admittance ``Y_s = j omega C_b + gamma^2
    Y_L,eff`` scales as a whole (checked by :meth:`DriftingHost.scaling_error`). The loop is then affine in
    ``delta`` with ``F0 = Y_s + Y_sh`` and ``F1 = Y_s``: a zero is on the ``j omega`` axis where
    ``F0 / F1 = 1 + Y_sh / Y_s = -delta`` (:func:`~shuntcircuit.stability.codrift.ratio_crossings` on the refined
    grid of the nominal :func:`~shuntcircuit.stability.nyquist.nyquist_check`); through infinity at
    ``delta = -(Cp + c0) / Cp`` (``c0`` the shunt's high-frequency capacitance); through ``s = 0`` only for a
    shunt without DC conductance, at ``delta = -Re(F0 / F1)`` there (``(C_LF + C_sh,dc) / C_LF``). The shunt's
    poles do not move. Unlike the fixed-coupling criterion of :mod:`~shuntcircuit.stability.nyquist` (``Y_s + j
    omega Cp delta``) the bonded low-frequency capacitance ``C_LF`` drifts by ``delta C_LF``, not ``delta C_b``.

    Parameters
    ----------
    source : callable
        ``f -> Y_s`` (S) at ``delta = 0`` (as for :func:`nyquist_check`).
    shunt : OnePort or (num, den)
        Admittance of the shunt (ideal or realised, leak included).
    f_max : float
        Highest frequency of the check, Hz.
    Cp : float
        Blocked capacitance of the source, F.
    centre : float
        Drift about which the loop is checked (> -1): the source is ``(1 + centre) Y_s`` there and the interval
        is the run of stable drifts containing ``centre``, in drifts from ``delta = 0``.
    **nyquist_kwargs
        Grid options of :func:`nyquist_check`.

    Returns
    -------
    CodriftResult
        ``method = "source-scaled"``; ``drift_range`` the open interval of ``delta`` around ``centre`` (None when
        the loop is not stable at ``centre``).
    """
    from shuntcircuit.stability.nyquist import DRIFT_ZERO, shunt_polynomials

    Cp0 = v.positive("Cp", Cp, "F")
    centre = v.finite("centre", centre)
    if not centre > -1.0:
        raise ValueError(f"centre must be > -1; got {centre!r}")
    q = 1.0 + centre
    Cp = q * Cp0
    num, den = shunt_polynomials(shunt)

    def F1_of(f):
        f = np.asarray(f, dtype=float)
        return q * np.asarray(source(f), dtype=complex).reshape(f.shape)

    nominal = nyquist_check(F1_of, (num, den), f_max, Cp=Cp, **nyquist_kwargs)
    if not nominal.stable:
        return codrift.CodriftResult(nominal.status, nominal, None, None, "source-scaled", nominal.notes)

    def Ysh(f):
        sj = 2j * np.pi * np.asarray(f, dtype=float)
        return np.polyval(num, sj) / np.polyval(den, sj)

    def F0_of(f):
        return F1_of(f) + Ysh(f)

    fc, xc = codrift.ratio_crossings(F0_of, F1_of, nominal.f)
    cand_f, cand_x = list(fc), list(xc)
    if num.size > den.size + 1:
        raise ValueError("the shunt is improper by more than one degree (more than a capacitor at high frequency)")
    c0 = float(num[0] / den[0]) if num.size == den.size + 1 else 0.0
    cand_f.append(math.inf)
    cand_x.append((Cp + c0) / Cp)
    if num[-1] == 0.0:  # no DC conductance: a real DC limit of F0 / F1
        cand_f.append(0.0)
        cand_x.append(float((F0_of(nominal.f[:1]) / F1_of(nominal.f[:1]))[0].real))
    d = -np.asarray(cand_x, dtype=float)
    cf = np.asarray(cand_f, dtype=float)
    if not np.all(np.isfinite(d)):
        raise FloatingPointError(f"source_scaling_check: a critical drift is not finite: {d!r}")
    if np.any(np.abs(d) <= DRIFT_ZERO):
        note = "a critical drift at delta = 0: a loop zero on the j omega axis at the nominal values; not decided"
        return codrift.CodriftResult("unconfirmed", nominal, None, None, "source-scaled", (note,))
    lo, hi = d < 0, d > 0
    x = (float(np.max(d[lo])) if lo.any() else -math.inf, float(np.min(d[hi])) if hi.any() else math.inf)
    freqs = (
        float(cf[lo][np.argmax(d[lo])]) if lo.any() else math.nan,
        float(cf[hi][np.argmin(d[hi])]) if hi.any() else math.nan,
    )
    rng = tuple(q * (1.0 + xi) - 1.0 if math.isfinite(xi) else xi for xi in x)
    return codrift.CodriftResult("stable", nominal, rng, freqs, "source-scaled", ())


def common_range(results: Sequence) -> tuple | None:
    """The drift interval common to several results (None if one is not stable).

    Parameters
    ----------
    results : sequence of CodriftResult or NyquistResult

    Returns
    -------
    (float, float) or None
    """
    if not results or not all(r.stable and r.drift_range is not None for r in results):
        return None
    return (max(r.drift_range[0] for r in results), min(r.drift_range[1] for r in results))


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
    patch) gets the interval of :func:`source_scaling_check` about its centre ``c_k``, common to every model and
    leak: the drifts of the whole patch for which that state is stable. The schedule is judged by
    :func:`~shuntcircuit.stability.codrift.check_trim_schedule` with ``step = plan.step + margin`` over
    ``[selections[0][0], selections[-1][1]]``.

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


# ------------------------------------------------------------------------------------------ results


@dataclass(frozen=True)
class CompensationResult:
    """One compensated design with its evidence.

    Attributes
    ----------
    name : str
        E.g. ``"scheduled, K = 4"``.
    option : str
        ``"fixed"``, ``"tracking"`` or ``"scheduled"``.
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
        Ideal-valued shunt per state (one for fixed and tracking), F, ohm, H.
    gains : tuple of float
        NIC gain factor per state (1 for fixed and tracking).
    fractions : tuple of (float, float)
        ``(delta, fraction)`` of every evaluation (tracking: the worst of its mismatch corners at each delta).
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
        (:func:`built_state_checks`; empty when not checked).
    built_monte_carlo : MonteCarloResult or None
        Scheduled, after the build stage: the tolerance Monte Carlo of the states as built
        (:func:`built_state_monte_carlo`).
    nominal_shunt : OnePort or None
        The ideal-valued design at unit NIC gain (what is built; the states scale its NIC gains).
    built : BuiltShunt or None
        The design job's circuit of ``nominal_shunt`` as built (:class:`shuntcircuit.design.hardware.BuiltShunt`:
        catalogue op-amp, standard values, trims, swing), when it was built.
    built_modal : AsBuiltCheck or None
        All patches' built ``nominal_shunt`` circuits on the modal plate (the job's build-stage check).
    points : tuple of (float, tuple of OnePort)
        What ``fractions`` were evaluated on: each drift with the realised tree(s) whose least fraction is
        reported there (the state's; tracking: its mismatch corners).
    variant_worst : tuple of (str, float, float)
        ``(model variant, worst, where)``: the worst fraction over the same points when the patch follows another
        electromechanical model (:func:`with_variant_fractions`: its own electromechanics drifting through the same
        temperature model, its own Eq. 6); empty until computed.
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


def _design(host: HostModel, drift: float, st: AsBuiltSettings) -> tuple[OnePort, float]:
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


def _fractions(dh: DriftingHost, points) -> tuple:
    """``(delta, least fraction of Eq. 6 of the trees at delta)`` for every point, on the patch ``dh``."""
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
        fr = _fractions(dataclasses.replace(dh, electromechanics=em), result.points)
        d, w = min(fr, key=lambda x: x[1])
        out.append((str(name), float(w), float(d)))
    return dataclasses.replace(result, variant_worst=tuple(out))


def _grid(lo: float, hi: float, n: int) -> np.ndarray:
    return np.unique(np.round(np.linspace(lo, hi, n), 12))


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


def _exact(dh: DriftingHost, tree_of: Callable, st: AsBuiltSettings, centre: float = 0.0) -> tuple:
    h = dh.host(0.0)
    src = h.nyquist_source()
    out = []
    for m in st.models:
        tree = tree_of(m)
        out.extend(source_scaling_check(src, with_leak(tree, r), 1e9, Cp=h.Cp, centre=centre) for r in st.leak)
    return tuple(out)


def _scaling_note(dh: DriftingHost, D: float) -> str:
    err = dh.scaling_error((-D, D))
    exact = "exact" if err < 1e-6 else "NOT exact (use the fixed-coupling checks)"
    return (
        f"temperature model scales Y_s as a whole to {err:.1e} over +/-{100 * D:g} %: "
        f"the source-scaled criterion is {exact}"
    )


def fixed_design(dh: DriftingHost, options: CompensationOptions, settings: AsBuiltSettings) -> CompensationResult:
    """The fixed reference: ``robust_design`` at the full drift (times ``C_LF / C_b``), verified over it.

    Evidence: the exact source-scaled drift range (:func:`source_scaling_check`; every op-amp model and leak) must
    cover ``drift + margin``; the fixed-coupling range of :func:`shuntcircuit.design.host.as_built_check` is
    reported beside it.

    Parameters
    ----------
    dh : DriftingHost
    options : CompensationOptions
        ``drift``, ``n_eval`` (the fraction grid has ``2 n_eval + 1`` points).
    settings : AsBuiltSettings

    Returns
    -------
    CompensationResult
    """
    dd = design_drift(dh, options.drift)
    sh, t_design = _design(dh.host(0.0), dd, settings)
    return evaluate_fixed(dh, sh, options, settings, design_drift_=dd, design_time=t_design)


def evaluate_fixed(
    dh: DriftingHost,
    shunt: OnePort,
    options: CompensationOptions,
    settings: AsBuiltSettings,
    *,
    design_drift_: float | None = None,
    design_time: float = 0.0,
) -> CompensationResult:
    """A given fixed shunt (e.g. the design job's recommended one) over the whole drift range, not redesigned:
    the evidence and fractions of :func:`fixed_design`.

    Parameters
    ----------
    dh : DriftingHost
    shunt : OnePort
        The ideal-valued shunt.
    options : CompensationOptions
        ``drift``, ``n_eval``.
    settings : AsBuiltSettings
    design_drift_ : float, optional
        The drift it was designed for (reported; default ``options.drift``).
    design_time : float
        Seconds its design took (reported).

    Returns
    -------
    CompensationResult
    """
    D = options.drift
    dd = D if design_drift_ is None else float(design_drift_)
    host0 = dh.host(0.0)
    sh, t_design = shunt, design_time
    t = time.perf_counter()
    st = settings

    def tree_of(m):
        return realised_state(sh, m, R1=st.R1, R2=st.R2)

    exact = _exact(dh, tree_of, st)
    rng = common_range(exact)
    need = (1.0 + D) * (1.0 + options.cp_uncertainty) - 1.0 + st.margin  # the drift of an uncertain C_b
    ok = rng is not None and rng[0] < -need and rng[1] > need
    fixed_cp = as_built_check(
        host0, sh, drift=D, margin=st.margin, A0=st.A0, GBW=st.GBW, spread=st.spread, leak=st.leak
    )
    ev = (
        f"source-scaled drift range as built (every op-amp model and leak): {_range_text(rng)} "
        f"(needs +/-{100 * need:.2f} %)",
        f"fixed-coupling drift range (as_built_check): {_range_text(fixed_cp.drift_range)}",
        _scaling_note(dh, D),
    )
    nominal_tree = tree_of(st.nominal)
    pts = tuple((float(d), (nominal_tree,)) for d in _grid(-D, D, 2 * options.n_eval + 1))
    fr = _fractions(dh, pts)
    return _result(
        "fixed",
        "fixed",
        fr,
        dd,
        ok,
        "nothing beyond the fixed circuit",
        (sh,),
        (1.0,),
        ev,
        (*exact, fixed_cp),
        None,
        t_design,
        time.perf_counter() - t,
        points=pts,
    )


def _result(
    name, option, fr, ddrift, ok, needs, shunts, gains, ev, checks, schedule, td, tc, nominal=None, base=None, points=()
):
    i = int(np.argmin([x[1] for x in fr]))
    nom = nominal if nominal is not None else dict(fr).get(0.0, math.nan)
    return CompensationResult(
        name=name,
        option=option,
        nominal=float(nom),
        worst=float(fr[i][1]),
        worst_drift=float(fr[i][0]),
        design_drift=float(ddrift),
        stable=bool(ok),
        needs=needs,
        shunts=tuple(shunts),
        gains=tuple(gains),
        fractions=tuple(fr),
        evidence=tuple(ev),
        checks=tuple(checks),
        schedule=schedule,
        design_seconds=float(td),
        check_seconds=float(tc),
        nominal_shunt=shunts[0] if base is None else base,
        points=tuple(points),
    )


def tracking_residual(options: CompensationOptions) -> float:
    """The residual drift of the tracking option: ``mismatch + tc_mismatch drift + (1 + drift) cp_uncertainty``
    (dimensionless).

    Parameters
    ----------
    options : CompensationOptions

    Returns
    -------
    float
    """
    return options.mismatch + options.tc_mismatch * options.drift + (1.0 + options.drift) * options.cp_uncertainty


def tracking_shunt(tree: OnePort, delta: float, mu: float, tau: float) -> OnePort:
    """A realised tree whose reference (and negative) capacitors are ``(1 + mu)(1 + tau delta)`` times nominal.

    Parameters
    ----------
    tree : OnePort
        Realised tree at ``delta = 0``, ``mu = 0``.
    delta : float
        Drift of the patch.
    mu : float
        Static residual of the references after the trim.
    tau : float
        Ratio of the references' relative drift to the patch's.

    Returns
    -------
    OnePort
    """
    return codrift.codrifting_shunt(codrift.codrifting_shunt(tree, mu, 1.0), delta, tau)


def tracking_design(
    dh: DriftingHost, options: CompensationOptions, settings: AsBuiltSettings, scan_step: float = 0.01
) -> CompensationResult:
    """NIC references of the patch's ceramic: ``robust_design`` at the residual (times ``C_LF / C_b``), verified
    by a co-drift scan with the exact criterion at every point.

    The realised tree's reference capacitors follow ``(1 + mu)(1 + tau delta)`` (:func:`tracking_shunt`) for the
    four corners ``mu = +/- mismatch``, ``tau = 1 +/- tc_mismatch``. At every drift ``d`` of a grid of step
    ``scan_step`` covering ``+/-(drift + margin)``, the shunt frozen at ``d`` gets its exact source-scaled interval
    (:func:`source_scaling_check`, every op-amp model and leak), which must contain ``d`` with at least ``margin``
    on each side. Sampled in the co-drift (the shunt is frozen between grid points), exact in the patch's drift.
    Fractions: every corner on ``2 n_eval + 1`` drifts; the worst corner at each.

    Parameters
    ----------
    dh : DriftingHost
    options : CompensationOptions
        ``drift``, ``mismatch``, ``tc_mismatch``, ``n_eval``.
    settings : AsBuiltSettings
    scan_step : float
        Grid step of the scan (> 0).

    Returns
    -------
    CompensationResult
    """
    scan_step = v.positive("scan_step", scan_step)
    st = settings
    D, mu, tm = options.drift, options.mismatch, options.tc_mismatch
    r = tracking_residual(options)
    host0 = dh.host(0.0)
    dd = design_drift(dh, r)
    sh, t_design = _design(host0, dd, st)
    t = time.perf_counter()
    corners = [(m, tau) for m in sorted({-mu, mu}) for tau in sorted({1.0 - tm, 1.0 + tm})]
    trees = {m: realised_state(sh, m, R1=st.R1, R2=st.R2) for m in st.models}
    need = D + st.margin
    n = int(math.ceil(need / scan_step))
    grid = np.round(np.linspace(-need, need, 2 * n + 1), 12)
    checks, ev, ok = [], [], True
    least = math.inf
    for m_, tau in corners:
        for d in grid:
            res = _exact(dh, lambda mm, d=d, m_=m_, tau=tau: tracking_shunt(trees[mm], d, m_, tau), st, centre=d)
            checks.extend(res)
            rng = common_range(res)
            room = -math.inf if rng is None else min(d - rng[0], rng[1] - d)
            least = min(least, room)
            if not room > st.margin:
                ok = False
                ev.append(f"FAILS at mu {m_:+.3f}, tau {tau:.2f}, drift {100 * d:+.2f} %: stable {_range_text(rng)}")
    ev.append(
        f"co-drift scan ({grid.size} drifts over +/-{100 * need:.2f} %, 4 corners mu = +/-{mu:g}, tau = 1 +/- {tm:g}, "
        f"every op-amp model and leak; exact source-scaled interval at each): least room {100 * least:.2f} % "
        f"(needs > {100 * st.margin:g} %)"
    )
    ev.append(_scaling_note(dh, D))
    nominal_tree = trees[st.nominal]
    pts = tuple(
        (float(d), tuple(tracking_shunt(nominal_tree, d, m_, tau) for m_, tau in corners))
        for d in _grid(-D, D, 2 * options.n_eval + 1)
    )
    fr = _fractions(dh, pts)
    nominal = fraction_of_eq6(host0, nominal_tree)
    needs = (
        f"reference capacitors of Cn and Co cut from the patch's ceramic lot, at the patch's temperature, trimmed "
        f"at assembly to +/-{100 * mu:g} % of the patch; drift coefficient within +/-{100 * tm:g} % of the patch's "
        f"(residual +/-{100 * r:.2f} %)"
    )
    return _result(
        "tracking",
        "tracking",
        fr,
        dd,
        ok,
        needs,
        (sh,),
        (1.0,),
        ev,
        checks,
        None,
        t_design,
        time.perf_counter() - t,
        nominal=nominal,
        points=pts,
    )


def scheduled_design(
    dh: DriftingHost, options: CompensationOptions, settings: AsBuiltSettings, states: int | None = None
) -> CompensationResult:
    """``K`` trim states selected by temperature: ``robust_design`` at the schedule's residual (times
    ``C_LF / C_b``), each state's exact interval and the schedule checked.

    The step between measured and true drift is the largest change of the drift over ``sensor_error +
    temperature_step`` K (temperature model, at five drifts over the range; ``slope x (sensor_error +
    temperature_step)`` for a linear model). Evidence: :func:`state_checks` (exact source-scaled intervals, every
    op-amp model and leak) and :func:`~shuntcircuit.stability.codrift.check_trim_schedule` (coverage with ``step +
    margin``, overlap of neighbours, selections spanning ``[-drift, drift]``). Fractions: ``n_eval`` drifts over
    each state's selection widened by the step (clipped to ``[-drift, drift]``).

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
    st = settings
    D = options.drift
    plan = schedule_plan(K, D, _schedule_step(dh, options), options.steps)
    host0 = dh.host(0.0)
    dd = design_drift(dh, plan.residual)
    sh, t_design = _design(host0, dd, st)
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
    ev = [f"state {s.label}: stable {_range_text(s.stable)}, selected {_range_text(s.selected)}" for s in sched.states]
    ev.append(
        f"trim schedule (step {100 * plan.step:.3f} % + margin {100 * st.margin:g} %): "
        + ("safe" if sched.safe else "NOT safe: " + "; ".join(sched.messages))
    )
    ev.append(_scaling_note(dh, D))
    pts = []
    for (a, b), g in zip(plan.selections, plan.gains, strict=True):
        tree = realised_state(sh, st.nominal, g, R1=st.R1, R2=st.R2)
        lo, hi = max(-D, a - plan.step), min(D, b + plan.step)
        pts.extend((float(d), (tree,)) for d in _grid(lo, hi, options.n_eval))
    fr = _fractions(dh, pts)
    nominal = fraction_of_eq6(host0, realised_state(sh, st.nominal, R1=st.R1, R2=st.R2))
    if K == 1:
        needs = f"one state: nothing beyond the fixed circuit (residual +/-{100 * plan.residual:.2f} %)"
    else:
        needs = (
            f"{K} states: temperature sensor +/-{options.sensor_error:g} K at the patch, update within "
            f"{options.temperature_step:g} K; R2 of both NICs set by a {options.steps}-position digital "
            f"potentiometer (calibrated code table) over gains {plan.gains[0]:.4f} .. {plan.gains[-1]:.4f} "
            f"(resolution {100 * plan.resolution:.3f} %); residual +/-{100 * plan.residual:.2f} %"
        )
    shunts = tuple(_ideal_state(sh, g) for g in plan.gains)
    return _result(
        f"scheduled, K = {K}",
        "scheduled",
        fr,
        dd,
        sched.safe,
        needs,
        shunts,
        plan.gains,
        ev,
        tuple(c for cs in checks for c in cs),
        sched,
        t_design,
        time.perf_counter() - t,
        nominal=nominal,
        base=sh,
        points=pts,
    )


def _schedule_step(dh: DriftingHost, options: CompensationOptions) -> float:
    """Largest drift change over ``sensor_error + temperature_step`` K (at five drifts over the range), plus the
    blocked capacitance's own uncertainty ``cp_uncertainty`` (a state's gain then matches a drift off by up to
    ``(1 + drift) cp_uncertainty`` from the true one)."""
    D = options.drift
    dT = options.sensor_error + options.temperature_step
    u = (1.0 + D) * options.cp_uncertainty
    if not dT:
        return u
    return u + max(max(abs(dh.drift_after(e, dT) - e), abs(dh.drift_after(e, -dT) - e)) for e in _grid(-D, D, 5))


def modal_state_checks(
    result: CompensationResult,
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
    plan = schedule_plan(len(result.gains), D, _schedule_step(dh, options), options.steps)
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
        src = plate_source_matrix(dh.plate, list(patches), f_cut=None, basis=source.basis, **vals)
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
    result: CompensationResult,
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
    (:func:`source_scaling_check`, every op-amp model and leak), and the schedule judged on them
    (:func:`~shuntcircuit.stability.codrift.check_trim_schedule`, step plus ``margin``).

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
    plan = schedule_plan(len(result.gains), options.drift, _schedule_step(dh, options), options.steps)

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
    result: CompensationResult,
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
):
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
    from shuntcircuit.design import bom as bom_mod
    from shuntcircuit.design.hardware import CyclingCheck, compensate, trim_targets, with_opamp

    if result.option != "scheduled":
        raise ValueError(f"built_state_monte_carlo needs a scheduled result; got option {result.option!r}")
    opts = bom_mod.BomOptions() if bom_options is None else bom_options
    plan = schedule_plan(len(result.gains), options.drift, _schedule_step(dh, options), options.steps)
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

    return bom_mod.tolerance_monte_carlo(built.built, CyclingCheck(pairs, check), None, opts, n=n, rng=rng)


def _ideal_state(shunt: OnePort, gain: float) -> OnePort:
    """The ideal-valued shunt a state realises: negative elements converted by the NICs (``C x gain``, ``R / gain``,
    ``L / gain``); positive ones unchanged."""
    from shuntcircuit.circuits.oneport import Element

    def walk(node):
        if isinstance(node, Element):
            if node.value < 0:
                return Element(node.kind, node.value * (gain if node.kind == "C" else 1.0 / gain), node.name)
            return node
        if isinstance(node, Series | Parallel):
            return type(node)(tuple(walk(p) for p in node.parts))
        return node

    return walk(shunt)


def compensate(
    dh: DriftingHost, options: CompensationOptions, settings: AsBuiltSettings | None = None
) -> CompensationResult:
    """The compensated design of ``options.option``; scheduled with ``states=None``: the smallest ``K`` of
    ``state_choices`` that is stable with a worst case reaching ``goal`` (or the last tried).

    Parameters
    ----------
    dh : DriftingHost
    options : CompensationOptions
    settings : AsBuiltSettings, optional
        Default :class:`AsBuiltSettings` (the benchmark job's values).

    Returns
    -------
    CompensationResult
    """
    st = AsBuiltSettings() if settings is None else settings
    if options.option == "fixed":
        return fixed_design(dh, options, st)
    if options.option == "tracking":
        return tracking_design(dh, options, st)
    if options.states is not None:
        return scheduled_design(dh, options, st)
    res = None
    for K in options.state_choices:
        res = scheduled_design(dh, options, st, K)
        if res.stable and res.worst >= options.goal:
            break
    return res


def frontier(
    dh: DriftingHost,
    options: CompensationOptions | None = None,
    settings: AsBuiltSettings | None = None,
    *,
    states: Sequence[int] | None = None,
    say: Callable[[str], None] | None = None,
) -> tuple[CompensationResult, ...]:
    """Fixed, tracking and scheduled designs side by side (the frontier table's rows).

    Parameters
    ----------
    dh : DriftingHost
    options : CompensationOptions, optional
        Shared options (``option`` is overridden per row); default :class:`CompensationOptions`.
    settings : AsBuiltSettings, optional
    states : sequence of int, optional
        The ``K`` of the scheduled rows (default ``options.state_choices``).
    say : callable, optional
        Progress lines.

    Returns
    -------
    tuple of CompensationResult
        fixed, tracking, then one scheduled row per ``K``.
    """
    opts = CompensationOptions() if options is None else options
    st = AsBuiltSettings() if settings is None else settings
    say = say or (lambda s: None)
    rows = []
    for opt in ("fixed", "tracking"):
        r = compensate(dh, dataclasses.replace(opts, option=opt), st)
        say(f"{r.name}: worst {100 * r.worst:.1f} %, nominal {100 * r.nominal:.1f} %, stable {r.stable}")
        rows.append(r)
    so = dataclasses.replace(opts, option="scheduled", states=None)
    for K in opts.state_choices if states is None else states:
        r = scheduled_design(dh, so, st, K)
        say(f"{r.name}: worst {100 * r.worst:.1f} %, nominal {100 * r.nominal:.1f} %, stable {r.stable}")
        rows.append(r)
    return tuple(rows)


def format_frontier(rows: Sequence[CompensationResult], goal: float = 0.9) -> str:
    """The frontier as a Markdown table: option, worst case and nominal (% of Eq. 6), residual, stable, needs.

    Parameters
    ----------
    rows : sequence of CompensationResult
    goal : float
        The goal the worst case is compared with.

    Returns
    -------
    str
    """
    out = [
        "| option | worst case over +/-drift | nominal | robust_design drift | stable | goal | needs |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        out.append(
            f"| {r.name} | {100 * r.worst:.1f} % (at {100 * r.worst_drift:+.2f} %) | {100 * r.nominal:.1f} % | "
            f"+/-{100 * r.design_drift:.2f} % | {'yes' if r.stable else 'no'} | "
            f"{'met' if r.stable and r.worst >= goal else 'not met'} | {r.needs} |"
        )
    return "\n".join(out)


# ------------------------------------------------------------------------------------- what gets built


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


def schedule_table(result: CompensationResult, dh: DriftingHost, R2: dict, steps: int) -> tuple[ScheduleRow, ...]:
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
    from shuntcircuit.design.bom import BomLine

    lines = []
    for name in rows[0].R2:
        lo, hi = rows[0].R2[name], rows[-1].R2[name]
        span = hi - lo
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
                ),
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


def state_netlist_text(build_text: str, row: ScheduleRow, circuit: str) -> str:
    """The netlist for building of one trim state: ``build_text`` (``<patch>_build.cir``, the state of gain 1) with
    each NIC gain resistor at the value the controller sets (``row.R2``: the fixed part plus the potentiometer at
    the state's code, wiper resistance included in the fixed part) and its subcircuits renamed
    ``SHUNT_<circuit>_S<state>`` (unique when several states share one deck).

    Parameters
    ----------
    build_text : str
        The netlist for building, as the design job writes it.
    row : ScheduleRow
        The state (:func:`schedule_table`).
    circuit : str
        Its subcircuit name without ``SHUNT_`` (e.g. ``"P1_build"``).

    Returns
    -------
    str

    Raises
    ------
    ValueError
        ``build_text`` has no subcircuit ``SHUNT_<circuit>`` or no element card for a resistor of ``row.R2``.
    """
    from shuntcircuit.spice.writer import format_value, with_element_values

    text = with_element_values(build_text, f"SHUNT_{circuit}", row.R2, rename=f"SHUNT_{circuit}_S{row.state}")
    head = (
        f"* trim state {row.state} of the scheduled compensation: {row.temperature[0]:.3f} .. "
        f"{row.temperature[1]:.3f} degC, gain {row.gain:.6f}, potentiometer code {row.code}; "
        + ", ".join(f"{d} = {format_value(float(val))} ohm" for d, val in row.R2.items())
        + "\n"
    )
    return head + text
