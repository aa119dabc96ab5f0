"""Design configuration: a TOML file (or the built-in benchmark) -> validated frozen dataclasses.

Every table and key is checked: an unknown key, a missing key or a value of the wrong kind raises
:class:`ConfigError` naming the key (``plate.h``, ``patches[2].x``...) and what is expected.
See ``examples/benchmark.toml`` for the full schema; SI units throughout.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from shuntcircuit import _validation as _v
from shuntcircuit.circuits.oneport import check_name
from shuntcircuit.mechanics.plate import PatchGeometry, Plate


class ConfigError(ValueError):
    """A configuration file is malformed; the message names the key."""


def _check(ok: bool, message: str) -> None:
    if not ok:
        raise ConfigError(message)


def _is_number(x) -> bool:
    return not isinstance(x, bool) and isinstance(x, int | float) and math.isfinite(x)


@dataclass(frozen=True)
class Band:
    """Frequency band (Hz): analysis grid ``f_min..f_max`` with ``points`` log-spaced points; fits start at
    ``fit_from`` ("mof2" = the frequency where MOF = 2, or a number in Hz).

    Parameters
    ----------
    f_min : float
        Lowest analysis frequency, Hz (> 0).
    f_max : float
        Highest analysis frequency, Hz (> ``f_min``).
    points : int
        Number of log-spaced grid points (integer >= 10).
    fit_from : str or float
        "mof2" or a start frequency in ``[f_min, f_max)``, Hz.

    Raises
    ------
    ConfigError
        Naming the field (``band.f_max`` ...), its value and the valid range.
    """

    f_min: float = 50.0
    f_max: float = 3000.0
    points: int = 400
    fit_from: str | float = "mof2"

    def __post_init__(self):
        _check(
            _is_number(self.f_min) and _is_number(self.f_max) and 0 < self.f_min < self.f_max,
            f"band: need 0 < f_min < f_max (Hz); got f_min={self.f_min}, f_max={self.f_max}",
        )
        _check(
            isinstance(self.points, int) and not isinstance(self.points, bool) and self.points >= 10,
            f"band.points must be an integer >= 10; got {self.points!r}",
        )
        if isinstance(self.fit_from, str):
            _check(self.fit_from == "mof2", f'band.fit_from must be "mof2" or a frequency in Hz; got {self.fit_from!r}')
        else:
            _check(
                _is_number(self.fit_from), f'band.fit_from must be "mof2" or a frequency in Hz; got {self.fit_from!r}'
            )
            _check(
                self.f_min <= self.fit_from < self.f_max,
                f"band.fit_from must lie in [f_min, f_max) = [{self.f_min}, {self.f_max}) Hz; got {self.fit_from}",
            )


@dataclass(frozen=True)
class FitOptions:
    """Eq. (38) fit: ``target`` mobility model ("infinite" plate or Monte Carlo "ensemble"), ``cn_margin``
    (relative distance of Cn from -Cp, in [0, 1)) and the element ``signs`` ("free" or "paper").

    Parameters
    ----------
    target : str
        Mobility model of the target: "infinite" or "ensemble".
    cn_margin : float
        Relative distance of Cn from -Cp, in [0, 1) (dimensionless).
    signs : str
        Element signs of the fit: "free" or "paper".

    Raises
    ------
    ConfigError
        Naming the field (``fit.target`` ...), its value and the valid range.
    """

    target: str = "infinite"
    cn_margin: float = 0.02
    signs: str = "free"

    def __post_init__(self):
        _check(
            self.target in ("infinite", "ensemble"),
            f"fit.target must be one of ['infinite', 'ensemble']; got {self.target!r}",
        )
        _check(
            _is_number(self.cn_margin) and 0 <= self.cn_margin < 1,
            f"fit.cn_margin must lie in [0, 1); got {self.cn_margin!r}",
        )
        _check(self.signs in ("free", "paper"), f"fit.signs must be one of ['free', 'paper']; got {self.signs!r}")


@dataclass(frozen=True)
class OpampOptions:
    """Op-amps: the model of the design netlists ("ideal" or "single-pole" with open-loop gain ``A0`` (> 1)
    and gain-bandwidth ``GBW`` (Hz, > 0), also the model of the search's as-built checks, spread by
    ``stability.gbw_spread``) and the catalogue ``part`` at ``supply`` (+/- V) the circuit is built with: the
    netlists "for building" carry its macro-model, and the built circuit is checked with its own
    single-pole figures (:mod:`shuntcircuit.circuits.opamps`).

    Parameters
    ----------
    model : str
        "ideal" or "single-pole".
    A0 : float
        Open-loop DC gain (dimensionless, > 1).
    GBW : float
        Gain-bandwidth product, Hz (> 0).
    part : str
        Catalogue op-amp of the built circuit (``shuntcircuit.circuits.opamps.CATALOGUE``).
    supply : float or None
        Symmetric supply, V (+/-); None: the part's nominal supply.
    model_file : str or None
        A vendor macro-model library (path; relative paths are relative to the config file) for the netlists
        for building, with ``subckt`` its op-amp subcircuit (5 pins ``in+ in- V+ V- out``); screened by
        :func:`shuntcircuit.spice.reader.read_opamp_library`. ``part`` still gives the figures of the linear
        checks (the netlist header says so).
    subckt : str or None
        The op-amp subcircuit of ``model_file``.

    Raises
    ------
    ConfigError
        Naming the field (``opamp.model`` ...), its value and the valid range.
    """

    model: str = "ideal"
    A0: float = 1e5
    GBW: float = 1e6
    part: str = "TL072"
    supply: float | None = None
    model_file: str | None = None
    subckt: str | None = None

    def __post_init__(self):
        from shuntcircuit.circuits.opamps import CATALOGUE

        _check(
            self.model in ("ideal", "single-pole"),
            f"opamp.model must be one of ['ideal', 'single-pole']; got {self.model!r}",
        )
        _check(
            isinstance(self.part, str) and self.part in CATALOGUE,
            f"opamp.part must be one of {sorted(CATALOGUE)}; got {self.part!r}",
        )
        if self.supply is not None:
            _check(_is_number(self.supply), f"opamp.supply must be a number of volts (+/-); got {self.supply!r}")
            try:
                CATALOGUE[self.part].check_supply(self.supply)
            except ValueError as exc:
                raise ConfigError(f"opamp.supply: {exc}") from None
        _check(
            (self.model_file is None) == (self.subckt is None),
            f"opamp.model_file and opamp.subckt go together; got model_file={self.model_file!r}, "
            f"subckt={self.subckt!r}",
        )
        for key in ("model_file", "subckt"):
            val = getattr(self, key)
            _check(
                val is None or (isinstance(val, str) and val.strip() != ""),
                f"opamp.{key} must be a string; got {val!r}",
            )
        _check(
            _is_number(self.A0) and _is_number(self.GBW) and self.A0 > 1 and self.GBW > 0,
            f"opamp: need A0 > 1 and GBW > 0 Hz; got A0={self.A0}, GBW={self.GBW}",
        )


#: default loss factor of the plate below the design band (:attr:`StabilityOptions.plate_loss_floor`): the material
#: loss factor of aluminium is about 1e-4 and of iron 2-6e-4 (bending loss factors of L. Cremer, M. Heckl,
#: "Structure-Borne Sound", Springer 1988, as tabulated in the SolidWorks Simulation help, "Viscous damping
#: ratios"); supports, joints and air bring a built-up bare plate to a few 1e-3; docs/stability.md, "The plate's
#: damping below the band"
PLATE_LOSS_FLOOR = 0.005


@dataclass(frozen=True)
class StabilityOptions:
    """What a recommended design must survive: relative drift of the blocked capacitance ``drift`` (the
    temperature drift, e.g. 0.05 = +/-5 %, in [0, 0.5)), the op-amps' gain-bandwidth spread ``gbw_spread``
    (a factor either way about ``opamp.GBW``, in [1, 100]) and ``drift_margin``, the extra relative drift
    every as-built check must cover (room for what is not modelled, e.g. component tolerances: about 1.2
    times the tolerance of the negative capacitors and NIC resistors; in [0, 0.1)). The TOML key of
    ``drift_margin`` is ``margin``.

    Parameters
    ----------
    drift : float
        Relative drift of the blocked capacitance, in [0, 0.5) (dimensionless).
    gbw_spread : float
        Factor either way about the op-amps' GBW, in [1, 100] (dimensionless).
    drift_margin : float
        Extra relative drift every as-built check must cover, in [0, 0.1) (dimensionless).
    cp_uncertainty : float
        Relative uncertainty of the blocked capacitance itself (e.g. the stated accuracy of a measured
        ``C_blocked``), in [0, 0.3): the checks cover every drift of the true value, i.e. the relative range
        :attr:`required_drift` of the value given (dimensionless). TOML: ``[uncertainty] capacitance``; there
        its default is :data:`MEASURED_CB_ACCURACY` when a patch gives a measured ``C_blocked``, else 0; the
        design job raises it to the identified ``C_b``'s uncertainty of patches that name their measured
        admittance (:func:`shuntcircuit.design.targets.with_identified_uncertainty`).
    model_variants : bool
        Hold every check across the electromechanical model variants
        (:data:`shuntcircuit.transducer.piezo.MODEL_VARIANTS`: moment arm, membrane term), each calibrated to the
        measured capacitances where the config gives them (fully measured patches leave almost no spread);
        default True. False: the default model only. TOML: ``[uncertainty] model_variants``.
    drift_model : {"both", "whole", "cb"}
        How a patch drifts in every drift check: "whole" as the temperature model moves it (``C_b`` and
        ``gamma^2`` together by ``1 + delta``), "cb" its blocked capacitance alone (coupling fixed), "both"
        (default) every range must hold under both. TOML: ``[stability] drift_model``.
    plate_loss_floor : float
        The plate's loss factor below the design band (below ``band.f_min``), in (0, 1): every modal check
        damps the modes there with ``zeta = min(plate.eta, plate_loss_floor) / 2`` (the plate's ``eta`` holds in
        the band; a bare metal plate far below it is often damped much less). Default
        :data:`PLATE_LOSS_FLOOR`. TOML: ``[uncertainty] plate_loss_factor``.

    Raises
    ------
    ConfigError
        Naming the field (``stability.drift`` ...), its value and the valid range.
    """

    drift: float = 0.05
    gbw_spread: float = 2.0
    drift_margin: float = 0.002
    cp_uncertainty: float = 0.0
    model_variants: bool = True
    drift_model: str = "both"
    plate_loss_floor: float = PLATE_LOSS_FLOOR

    @property
    def required_drift(self) -> float:
        """The relative range of the given blocked capacitance every check must cover: ``(1 + drift)(1 + u) - 1``
        (the true value within ``+/-u`` of the given one, then drifting by ``+/-drift``; the larger, upper side
        for both signs), dimensionless.

        Returns
        -------
        float
        """
        if not self.cp_uncertainty:
            return self.drift  # exactly the configured drift (no rounding of 1 + d - 1)
        return (1.0 + self.drift) * (1.0 + self.cp_uncertainty) - 1.0

    def __post_init__(self):
        _check(
            _is_number(self.drift) and 0 <= self.drift < 0.5,
            f"stability.drift must lie in [0, 0.5) (relative Cp drift); got {self.drift}",
        )
        _check(
            _is_number(self.drift_margin) and 0 <= self.drift_margin < 0.1,
            f"stability.margin must lie in [0, 0.1) (relative Cp drift); got {self.drift_margin}",
        )
        _check(
            _is_number(self.gbw_spread) and 1 <= self.gbw_spread <= 100,
            f"stability.gbw_spread must lie in [1, 100] (factor either way); got {self.gbw_spread}",
        )
        _check(
            _is_number(self.cp_uncertainty) and 0 <= self.cp_uncertainty < 0.3,
            "uncertainty.capacitance (StabilityOptions.cp_uncertainty) must lie in [0, 0.3) (relative Cp "
            f"uncertainty); got {self.cp_uncertainty}",
        )
        _check(
            isinstance(self.model_variants, bool),
            "uncertainty.model_variants (StabilityOptions.model_variants) must be true or false; got "
            f"{self.model_variants!r}",
        )
        _check(
            self.drift_model in ("both", "whole", "cb"),
            f"stability.drift_model must be one of both, whole, cb; got {self.drift_model!r}",
        )
        _check(
            _is_number(self.plate_loss_floor) and 0 < self.plate_loss_floor < 1,
            "uncertainty.plate_loss_factor (StabilityOptions.plate_loss_floor) must lie in (0, 1) (the plate's "
            f"loss factor below the band); got {self.plate_loss_floor}",
        )


#: relative accuracy assumed for a measured blocked capacitance when ``[uncertainty] capacitance`` is not given:
#: an impedance-analyser reading at the top of the band minus the model's small plate part (docs/piezo.md, 1-2 %)
MEASURED_CB_ACCURACY = 0.02

#: a patch identified from its measured admittance (docs/identification.md, "How the identification enters the
#: design"): the checks hold ``C_b`` within ``max(IDENTIFIED_SIGMAS * stderr_rel, IDENTIFIED_CB_FLOOR)`` and
#: ``gamma`` within ``max(IDENTIFIED_SIGMAS * stderr_rel, IDENTIFIED_GAMMA_FLOOR)``; 3 standard uncertainties: on
#: the bench round trip C_b's error stays within 3 of them, gamma's reaches 3.5 (its floor covers that bias)
IDENTIFIED_SIGMAS = 3.0
#: floor of the identified ``C_b``'s relative uncertainty: twice the bench round trip's worst error (0.15 %)
IDENTIFIED_CB_FLOOR = 0.003
#: floor of the identified ``gamma``'s relative uncertainty: the +1.2-1.4 % bias of the damping law, and some
IDENTIFIED_GAMMA_FLOOR = 0.015

_CANDIDATES = ("parallel-nc", "series-nc", "eq38-constrained", "eq38-robust", "resistive", "series-rl")
#: the fallback families: built and checked only when no set of the others holds every check, ranked after them
FALLBACK_FAMILIES = ("resistive", "series-rl")


@dataclass(frozen=True)
class SearchOptions:
    """How the stable-design search works (what it must survive is :class:`StabilityOptions`).

    Parameters
    ----------
    include : tuple of str
        Candidate families to build, from ``"parallel-nc"``, ``"series-nc"``, ``"eq38-constrained"`` (poles
        constrained, ideal op-amps, started from the job's Eq. (38) fit), ``"eq38-robust"`` (designed as
        built) and the fallback families :data:`FALLBACK_FAMILIES`, ``"resistive"`` and ``"series-rl"`` (tuned
        to the band's lowest modes), built only when no set of the others holds every check (the resistor
        even when not listed: the job always answers).
    zeta_min : float
        Minimum damping ratio -Re(s)/|s| of every closed-loop pole, in [0, 1).
    verify_f_cut : float
        Cut-off (Hz, > 0) of the coupled model of every candidate's final verdict.
    max_nfev : int or None
        Iteration limit of each least-squares run (None: each search's own default).
    eq38_continuation : int
        Steps (>= 1) of the drift continuation of the constrained Eq. (38) search.
    seed : int
        Seed (>= 0) of the as-built robust search (differential evolution).
    clearance_steps : tuple of float
        Extra relative drift (each >= 0, increasing) the robust search keeps beyond the drift margin, tried in
        turn until the caller's acceptance takes the design.

    Raises
    ------
    ConfigError
        Naming the field (``search.include`` ...), its value and the valid range.
    """

    include: tuple = ("parallel-nc", "series-nc", "eq38-constrained", "eq38-robust", "resistive", "series-rl")
    zeta_min: float = 0.005
    verify_f_cut: float = 1500.0
    max_nfev: int | None = None
    eq38_continuation: int = 1
    seed: int = 0
    clearance_steps: tuple = (0.002, 0.004, 0.006, 0.008, 0.010)

    def __post_init__(self):
        inc = tuple(self.include) if isinstance(self.include, list | tuple) else (self.include,)
        bad = [x for x in inc if x not in _CANDIDATES]
        _check(
            not bad and inc, f"search.include must be a non-empty subset of {list(_CANDIDATES)}; got {self.include!r}"
        )
        object.__setattr__(self, "include", inc)
        _check(
            _is_number(self.zeta_min) and 0 <= self.zeta_min < 1,
            f"search.zeta_min must lie in [0, 1); got {self.zeta_min!r}",
        )
        _check(
            _is_number(self.verify_f_cut) and self.verify_f_cut > 0,
            f"search.verify_f_cut must be > 0 Hz; got {self.verify_f_cut!r}",
        )
        _check(
            self.max_nfev is None or (isinstance(self.max_nfev, int) and self.max_nfev >= 1),
            f"search.max_nfev must be None or an integer >= 1; got {self.max_nfev!r}",
        )
        _check(
            isinstance(self.eq38_continuation, int) and self.eq38_continuation >= 1,
            f"search.eq38_continuation must be an integer >= 1; got {self.eq38_continuation!r}",
        )
        _check(
            isinstance(self.seed, int) and not isinstance(self.seed, bool) and self.seed >= 0,
            f"search.seed must be an integer >= 0; got {self.seed!r}",
        )
        steps = tuple(self.clearance_steps)
        _check(
            len(steps) > 0 and all(_is_number(x) and x >= 0 for x in steps) and list(steps) == sorted(steps),
            f"search.clearance_steps must be increasing numbers >= 0; got {self.clearance_steps!r}",
        )
        object.__setattr__(self, "clearance_steps", steps)


def _resistance_pair(value, name: str) -> tuple[float, float]:
    """``[lo, hi]`` ohm with ``0 < lo <= hi``; ``hi`` may be ``inf`` (TOML ``inf`` or the string ``"inf"``)."""
    vals = list(value) if isinstance(value, list | tuple) else [value]
    out = []
    for x in vals:
        if isinstance(x, str) and x.strip().lower() in ("inf", "+inf", "infinity"):
            x = math.inf
        if isinstance(x, bool) or not isinstance(x, int | float) or math.isnan(x):
            out = None
            break
        out.append(float(x))
    _check(
        out is not None and len(out) == 2 and 0 < out[0] <= out[1] and math.isfinite(out[0]),
        f"{name} must be [lo, hi] in ohm with 0 < lo <= hi (hi may be inf); got {value!r}",
    )
    return (out[0], out[1])


@dataclass(frozen=True)
class HardwareOptions:
    """What the circuit as built meets: the leakage resistance across each patch (cables, board, the patch's
    own insulation) anywhere in ``leak_resistance`` = ``(lo, hi)`` ohm (``hi`` may be ``inf``: no leak), and
    how far the shunt's own DC path keeps the loop's net DC conductance from zero.

    A shunt whose net low-frequency capacitance (patch + shunt) is negative is stable at DC only when the net
    DC conductance is negative too (the loop near s = 0 is ``s C_dc + G_dc``; its root ``-G_dc / C_dc``).
    Such a shunt gets a negative resistance ``-R_dc`` across its negative capacitor (a resistor across the
    NIC's reference capacitor) with ``1 / R_dc = dc_ratio / lo``, so that ``G_dc <= (1 - dc_ratio) / lo < 0``
    for every leak in the range. A bias resistor of an op-amp input is part of the circuit, not leak.

    Parameters
    ----------
    leak_resistance : (float, float)
        Range of the leakage resistance across each patch, ohm: ``0 < lo <= hi``, ``hi`` may be ``inf``.
        Default ``(1e7, inf)``: a 10x probe, cables and board. A 1 Mohm scope or DAQ input (``1e6``) costs the
        benchmark its Eq. (38) design under the plate's loss factor below the band (docs/results.md, section 2a);
        the summary's ``instruments:`` line and the BOM's ``Rleak_min`` say what each circuit holds.
    dc_ratio : float
        Net negative DC conductance of a negative-DC-capacitance shunt, in units of the largest leak
        conductance ``1 / lo`` (dimensionless, in (1, 1000]).
    resistor_series, capacitor_series : str
        Standard series the built values are rounded to (``E3`` .. ``E192``; tolerance: the series' usual
        one, E96 1 %, E24 5 %).
    tolerance_draws : int
        Draws of the tolerance Monte Carlo of the built circuit (0: none).
    seed : int
        Seed of the tolerance Monte Carlo (>= 0).
    nic_ratio : float
        ``R2 / R1`` of the built NICs, in [0.05, 20] (``R1`` = 10 kohm): a NIC's op-amp swings
        ``(1 + R2/R1)`` times its port voltage, and its reference element is scaled by ``R1 / R2``
        (``Z_in = -Zn R1 / R2``); below 1 it buys headroom with a larger reference capacitor.
    built_modal_variants : bool
        Also check all built shunts on the modal plate under every electromechanical model variant (default
        False: about 9 s more on the benchmark, which passes it (docs/hardware.md); the one-patch built check
        always runs under every variant).

    Raises
    ------
    ConfigError
        Naming the field (``hardware.leak_resistance`` ...), its value and the valid range.
    """

    leak_resistance: tuple = (1e7, math.inf)
    dc_ratio: float = 3.0
    resistor_series: str = "E96"
    capacitor_series: str = "E24"
    tolerance_draws: int = 40
    seed: int = 0
    nic_ratio: float = 0.5
    built_modal_variants: bool = False

    def __post_init__(self):
        from shuntcircuit.circuits.values import E_SERIES

        _check(
            isinstance(self.built_modal_variants, bool),
            f"hardware.built_modal_variants must be true or false; got {self.built_modal_variants!r}",
        )
        for key in ("resistor_series", "capacitor_series"):
            val = getattr(self, key)
            _check(val in E_SERIES, f"hardware.{key} must be one of {sorted(E_SERIES)}; got {val!r}")
        _check(
            isinstance(self.tolerance_draws, int)
            and not isinstance(self.tolerance_draws, bool)
            and 0 <= self.tolerance_draws <= 100000,
            f"hardware.tolerance_draws must be an integer in [0, 100000]; got {self.tolerance_draws!r}",
        )
        _check(
            isinstance(self.seed, int) and not isinstance(self.seed, bool) and self.seed >= 0,
            f"hardware.seed must be an integer >= 0; got {self.seed!r}",
        )
        _check(
            _is_number(self.nic_ratio) and 0.05 <= self.nic_ratio <= 20,
            f"hardware.nic_ratio must lie in [0.05, 20] (R2/R1 of the built NICs); got {self.nic_ratio!r}",
        )
        object.__setattr__(self, "leak_resistance", _resistance_pair(self.leak_resistance, "hardware.leak_resistance"))
        _check(
            _is_number(self.dc_ratio) and 1 < self.dc_ratio <= 1000,
            f"hardware.dc_ratio must lie in (1, 1000] (times the largest leak conductance); got {self.dc_ratio!r}",
        )

    @property
    def leak_values(self) -> tuple[float, ...]:
        """The leak resistances every as-built check runs at, ohm: ``hi`` (``inf`` = no leak) and ``lo``.

        The loop's low-frequency root ``-(G_leak + G_sh) / C_dc`` is linear in ``G_leak``, so the two ends
        decide it; the band's loop zeros move by ``G_leak / (omega C)``, below 1 % for ``lo >= 1e6`` ohm
        above 160 Hz on a 100 nF patch (docs/stability.md).

        Returns
        -------
        tuple of float
        """
        lo, hi = self.leak_resistance
        return (hi,) if lo == hi else (hi, lo)

    @property
    def dc_resistance(self) -> float:
        """The magnitude ``R_dc = lo / dc_ratio`` (ohm) of the negative resistance across a negative capacitor.

        Returns
        -------
        float
        """
        return self.leak_resistance[0] / self.dc_ratio


@dataclass(frozen=True)
class ExcitationOptions:
    """The vibration level the shunts must handle without clipping: the bare plate's band-rms velocity
    ``velocity_rms`` (m/s, spatial mean square over the plate, over the MOF > 2 band, rain on the roof);
    the peak of a signal is estimated as ``crest_factor`` times its rms (Gaussian noise: 4 is exceeded
    6e-5 of the time).

    Parameters
    ----------
    velocity_rms : float
        Band-rms velocity of the bare plate, m/s (> 0).
    crest_factor : float
        Peak-to-rms ratio of the peak estimate, in [1, 10] (dimensionless).

    Raises
    ------
    ConfigError
        Naming the field (``excitation.velocity_rms`` ...), its value and the valid range.
    """

    velocity_rms: float = 1e-3
    crest_factor: float = 4.0

    def __post_init__(self):
        _check(
            _is_number(self.velocity_rms) and self.velocity_rms > 0,
            f"excitation.velocity_rms must be > 0 m/s; got {self.velocity_rms!r}",
        )
        _check(
            _is_number(self.crest_factor) and 1 <= self.crest_factor <= 10,
            f"excitation.crest_factor must lie in [1, 10]; got {self.crest_factor!r}",
        )


#: the netlist of each patch the co-simulation reads: <patch><suffix>.cir (as ``shuntcircuit cosim --variant``)
COSIM_VARIANTS = {"recommended": "", "build": "_build", "passive": "_passive"}


@dataclass(frozen=True)
class CosimOptions:
    """The whole-system ngspice co-simulation the design job runs on its own netlists (``[cosim]``;
    docs/system.md): the modal plate (modes to the band top plus the residual), every patch and its shunt
    netlist in one deck, the AC patch voltages under a point force against the Python model.

    Parameters
    ----------
    after_design : bool
        Run it at the end of ``shuntcircuit design`` (default False: it adds about half a minute on the
        benchmark with the netlists for building).
    variant : {"recommended", "build", "passive"}
        Which netlist of each patch: ``<name>.cir`` (ideal op-amps), ``<name>_build.cir`` (catalogue op-amps as
        built, default) or ``<name>_passive.cir``.
    points : int
        AC frequencies, log-spaced over the config's band, in [2, 2000].
    transient : float
        Simulated seconds of a transient under seeded rain on the roof at ``[excitation] velocity_rms`` (0:
        none; at most 10 s; the cost grows about linearly, docs/system.md), run as a second command on a reduced
        deck (``transient_f_hi``) into ``<out>/transient/``.
    transient_f_hi : float
        Hz: the transient's deck keeps the plate modes below it and lumps the rest into residual modes
        (``shuntcircuit cosim --reduce 0 F``; default 500 Hz: ~1 min per simulated second on the benchmark; the
        cost grows ~x5 per doubling); in (0, 20000].
    seed : int
        Seed of the transient's forces (>= 0).

    Raises
    ------
    ConfigError
        Naming the field (``cosim.points`` ...), its value and the valid range.
    """

    after_design: bool = False
    variant: str = "build"
    points: int = 40
    transient: float = 0.0
    transient_f_hi: float = 500.0
    seed: int = 0

    def __post_init__(self):
        _check(
            isinstance(self.after_design, bool), f"cosim.after_design must be true or false; got {self.after_design!r}"
        )
        _check(
            self.variant in COSIM_VARIANTS,
            f"cosim.variant must be one of {', '.join(map(repr, COSIM_VARIANTS))}; got {self.variant!r}",
        )
        _check(
            isinstance(self.points, int) and not isinstance(self.points, bool) and 2 <= self.points <= 2000,
            f"cosim.points must be an integer in [2, 2000]; got {self.points!r}",
        )
        _check(
            _is_number(self.transient) and 0 <= self.transient <= 10,
            f"cosim.transient must lie in [0, 10] s (0: no transient); got {self.transient!r}",
        )
        _check(
            _is_number(self.transient_f_hi) and 0 < self.transient_f_hi <= 20_000,
            f"cosim.transient_f_hi must lie in (0, 20000] Hz; got {self.transient_f_hi!r}",
        )
        _check(
            isinstance(self.seed, int) and not isinstance(self.seed, bool) and self.seed >= 0,
            f"cosim.seed must be an integer >= 0; got {self.seed!r}",
        )


@dataclass(frozen=True)
class ExperimentOptions:
    """The virtual experiment (Fig. 15): ``n_members`` randomised plates (>= 1; aspect ratio scattered by
    ``+/-spread`` at constant area, ``spread`` in (0, 0.5)) drawn from ``seed`` (integer >= 0), modes up to
    ``f_cut`` Hz (None: ``cutoff_factor`` (>= 1) times the highest frequency) plus the residual modes, and the
    ``energy`` compared ("total": kinetic + potential, the E of Eq. 6; or "kinetic").

    Parameters
    ----------
    n_members : int
        Number of randomised plates (>= 1).
    seed : int
        Random seed (>= 0).
    spread : float
        Relative scatter of the aspect ratio, in (0, 0.5) (dimensionless).
    f_cut : float or None
        Modal cut-off, Hz (> 0); None: ``cutoff_factor`` times the highest frequency.
    cutoff_factor : float
        Factor (>= 1) on the highest frequency giving the cut-off when ``f_cut`` is None.
    energy : str
        "total" (kinetic + potential) or "kinetic".
    damping : str
        "hysteretic" (the loss factor ``eta`` on every modal stiffness, the paper's; default) or "viscous"
        (``zeta = eta / 2`` per mode, the same loss at each resonance: the time-domain model of the whole-system
        ngspice deck, docs/system.md).

    Raises
    ------
    ConfigError
        Naming the field (``experiment.n_members`` ...), its value and the valid range.
    """

    n_members: int = 20
    seed: int = 0
    spread: float = 0.1
    f_cut: float | None = None
    cutoff_factor: float = 2.0
    energy: str = "total"
    damping: str = "hysteretic"

    def __post_init__(self):
        _check(
            isinstance(self.n_members, int) and not isinstance(self.n_members, bool) and self.n_members >= 1,
            f"experiment.n_members must be an integer >= 1; got {self.n_members!r}",
        )
        _check(
            isinstance(self.seed, int) and not isinstance(self.seed, bool) and self.seed >= 0,
            f"experiment.seed must be an integer >= 0; got {self.seed!r}",
        )
        _check(
            _is_number(self.spread) and 0 < self.spread < 0.5,
            f"experiment.spread must lie in (0, 0.5); got {self.spread!r}",
        )
        _check(
            self.f_cut is None or (_is_number(self.f_cut) and self.f_cut > 0),
            f"experiment.f_cut must be None or > 0 Hz; got {self.f_cut!r}",
        )
        _check(
            _is_number(self.cutoff_factor) and self.cutoff_factor >= 1,
            f"experiment.cutoff_factor must be a number >= 1; got {self.cutoff_factor!r}",
        )
        _check(
            self.energy in ("total", "kinetic"),
            f"experiment.energy must be one of ['total', 'kinetic']; got {self.energy!r}",
        )
        _check(
            self.damping in ("hysteretic", "viscous"),
            f"experiment.damping must be one of ['hysteretic', 'viscous']; got {self.damping!r}",
        )


@dataclass(frozen=True)
class EnsembleOptions:
    """Monte Carlo ensemble of finite plates: ``n`` members (>= 1), integer ``seed``, ``randomisation``
    ("perturbation" of the plate or added point "masses").

    Parameters
    ----------
    n : int
        Number of ensemble members (>= 1).
    seed : int
        Random seed (>= 0).
    randomisation : str
        "perturbation" or "masses".

    Raises
    ------
    ConfigError
        Naming the field (``ensemble.n`` ...), its value and the valid range.
    """

    n: int = 50
    seed: int = 0
    randomisation: str = "perturbation"

    def __post_init__(self):
        _check(
            isinstance(self.n, int) and not isinstance(self.n, bool) and self.n >= 1,
            f"ensemble.n must be an integer >= 1; got {self.n!r}",
        )
        _check(
            isinstance(self.seed, int) and not isinstance(self.seed, bool) and self.seed >= 0,
            f"ensemble.seed must be an integer >= 0; got {self.seed!r}",
        )
        _check(
            self.randomisation in ("perturbation", "masses"),
            f"ensemble.randomisation must be one of ['perturbation', 'masses']; got {self.randomisation!r}",
        )


#: the compensation options of ``[compensation] option``
COMPENSATION_OPTIONS = ("fixed", "scheduled")


@dataclass(frozen=True)
class CompensationOptions:
    """What a compensated design must do and what it may use.

    Parameters
    ----------
    option : {"fixed", "scheduled"}
        The compensation (``"fixed"``: none, the recommended fixed shunt is checked over the drift only).
    drift : float
        Half-width of the drift range to serve, ``delta`` in ``[-drift, drift]`` (0 < drift < 0.5; default 0.05:
        12.5-37.5 degC for PZT-5A).
    states : int or None
        Scheduled: number ``K`` of trim states (>= 1); None: the smallest of ``state_choices`` whose worst case
        reaches ``goal``.
    state_choices : tuple of int
        Scheduled, ``states=None``: the ``K`` tried, in increasing order (each >= 1).
    sensor_error : float
        Scheduled: the temperature sensor's error bound at the patch, K (>= 0; default 1 K, e.g. a class-A Pt100
        is +/-0.2 K at 25 degC (IEC 60751), a +/-0.5 K digital sensor, plus its thermal contact to the patch; a
        TI TMP117 is +/-0.1 K maximum from -20 to 50 degC, datasheet SNOSD82).
    sensor : str
        Scheduled: the sensor part the bill of materials names (free ASCII text, at most 120 characters; empty:
        none named).
    temperature_step : float
        Scheduled: the largest temperature change between two updates of the state, K (>= 0; default 0.1 K,
        e.g. 1 K/min with an update every 6 s).
    steps : int
        Scheduled: positions of the digital potentiometer that sets each NIC's ``R2`` over the states' gain
        span (>= 2 and >= ``states``; default 256, an 8-bit part; its codes calibrated at assembly).
    goal : float
        Fraction of the Eq. (6) reduction the worst case must reach (0 < goal <= 1; default 0.9).
    n_eval : int
        Drift points at which each state (or the whole range) is evaluated, edges included (>= 2).
    cp_uncertainty : float
        Relative uncertainty of the blocked capacitance, in [0, 0.3): widens the residual every option must hold
        (a state's gain matches a drift off by up to ``(1 + drift) cp_uncertainty``; the fixed shunt's required
        range becomes ``(1 + drift)(1 + cp_uncertainty) - 1``). The config loader sets it from
        ``[uncertainty] capacitance``; not a ``[compensation]`` key.
    modal_variants : bool
        Scheduled: also check every state with all patches on the modal plate under each other electromechanical
        model variant (default False: on the benchmark about 12 s per variant for ten states; without it the
        search verifies the design on the modal plate under every variant, and the states as built are checked
        under every variant on one patch).
    enabled : bool
        Design the compensation ``option`` in the design job (default False: the job checks the fixed shunt
        over the whole-patch drift only; ``shuntcircuit compensate`` sets it).

    Raises
    ------
    ValueError
        A value outside its range (the message names it).
    """

    option: str = "scheduled"
    drift: float = 0.05
    states: int | None = None
    state_choices: tuple = (2, 3, 4, 6)
    sensor_error: float = 1.0
    sensor: str = ""
    temperature_step: float = 0.1
    steps: int = 256
    goal: float = 0.9
    n_eval: int = 5
    modal_variants: bool = False
    cp_uncertainty: float = 0.0
    enabled: bool = False

    def __post_init__(self):
        if not isinstance(self.enabled, bool):
            raise ValueError(f"enabled must be true or false; got {self.enabled!r}")
        if self.option not in COMPENSATION_OPTIONS:
            raise ValueError(f"option must be one of {', '.join(map(repr, COMPENSATION_OPTIONS))}; got {self.option!r}")
        object.__setattr__(self, "drift", _v.in_open_interval("drift", self.drift, 0.0, 0.5))
        if self.states is not None:
            object.__setattr__(self, "states", _v.integer_at_least("states", self.states, 1))
        choices = tuple(self.state_choices) if isinstance(self.state_choices, list | tuple) else None
        if not choices:
            raise ValueError(f"state_choices must be a non-empty sequence of integers >= 1; got {self.state_choices!r}")
        choices = tuple(_v.integer_at_least("state_choices", k, 1) for k in choices)
        if list(choices) != sorted(set(choices)):
            raise ValueError(f"state_choices must be strictly increasing; got {choices!r}")
        object.__setattr__(self, "state_choices", choices)
        object.__setattr__(self, "sensor_error", _v.nonnegative("sensor_error", self.sensor_error, "K"))
        if (
            not (isinstance(self.sensor, str) and self.sensor.isascii() and self.sensor.isprintable())
            or len(self.sensor) > 120
        ):
            raise ValueError(f"sensor must be printable ASCII text of at most 120 characters; got {self.sensor!r}")
        object.__setattr__(self, "temperature_step", _v.nonnegative("temperature_step", self.temperature_step, "K"))
        object.__setattr__(self, "steps", _v.integer_at_least("steps", self.steps, 2))
        kmax = self.states if self.states is not None else max(choices)
        if self.option == "scheduled" and self.steps < kmax:
            raise ValueError(f"steps must be >= the number of states ({kmax}); got {self.steps}")
        g = _v.finite("goal", self.goal)
        if not 0.0 < g <= 1.0:
            raise ValueError(f"goal must be in (0, 1]; got {g!r}")
        object.__setattr__(self, "goal", g)
        object.__setattr__(self, "n_eval", _v.integer_at_least("n_eval", self.n_eval, 2))
        if not isinstance(self.modal_variants, bool):
            raise ValueError(f"modal_variants must be true or false; got {self.modal_variants!r}")
        u = _v.nonnegative("cp_uncertainty", self.cp_uncertainty)
        if not u < 0.3:
            raise ValueError(f"cp_uncertainty must be in [0, 0.3); got {u!r}")
        object.__setattr__(self, "cp_uncertainty", u)


@dataclass(frozen=True)
class AdmittanceSpec:
    """The measured admittance a ``[[patches]]`` entry names (``admittance = "P1.s1p"``): the design job
    identifies the patch from it (docs/identification.md) and designs with what it identified.

    Attributes
    ----------
    path : str
        The measurement file (a path relative to the config file's folder, resolved).
    format : str or None
        A reader of :data:`shuntcircuit.measurement.readers.FORMATS`; None: detected.
    temperature : float or None
        The patch temperature during the measurement, degC (the identified patch is taken from it to the design
        temperature, the temperature model's ``T_ref``).
    band : (float, float) or None
        Keep ``F_LO <= f <= F_HI``, Hz; None: the whole file.
    c_parallel : float or None
        A known parallel (cable, fixture) capacitance to remove, F.
    open, short : str or None
        Open- and shorted-fixture measurements (resolved paths) for the open/short compensation, both or neither.
    """

    path: str
    format: str | None = None
    temperature: float | None = None
    band: tuple[float, float] | None = None
    c_parallel: float | None = None
    open: str | None = None
    short: str | None = None


#: the keys of a ``[[patches]]`` entry that describe its measured admittance
_ADMITTANCE_KEYS = ("admittance", "format", "temperature", "band", "c_parallel", "open", "short")


@dataclass(frozen=True)
class PatchSpec:
    """One ``[[patches]]`` entry of the configuration.

    Attributes
    ----------
    name : str
        Patch name (a valid netlist name, unique in the configuration).
    geometry : PatchGeometry
        Position and size on the plate, m.
    thickness : float
        Patch thickness, m.
    C_blocked : float or None
        Measured blocked (high-frequency) capacitance of the patch on the plate, F; used in place of the
        model's (docs/piezo.md, "Measured capacitances").
    C_lowfreq : float or None
        Measured bonded low-frequency (quasi-static) capacitance on the plate, F (> ``C_blocked``); it sets the
        model's coupling ``gamma`` so that ``C_b + gamma^2 G / (1 + K G)`` equals it.
    admittance : AdmittanceSpec or None
        The patch's measured admittance: the design job identifies ``C_b``, ``gamma`` and ``K`` from it and
        uses them in place of the model's (excludes ``C_blocked`` and ``C_lowfreq``).
    """

    name: str
    geometry: PatchGeometry
    thickness: float
    C_blocked: float | None = None
    C_lowfreq: float | None = None
    admittance: AdmittanceSpec | None = None

    @property
    def measured(self) -> tuple[str, ...]:
        """The capacitances given as measured (``"C_blocked"``, ``"C_lowfreq"``)."""
        return tuple(k for k in ("C_blocked", "C_lowfreq") if getattr(self, k) is not None)


@dataclass(frozen=True)
class DesignConfig:
    """Everything ``shuntcircuit design`` needs. Build with :func:`load_config` or :func:`benchmark_config`.

    Attributes
    ----------
    name : str
        Design name (used for output directories and netlists).
    plate : Plate
        The host plate (SI units).
    material : PiezoMaterial
        Piezoelectric material of the patches.
    patches : tuple of PatchSpec
        The patches, in config order.
    band : Band
        Frequency band, Hz.
    fit : FitOptions
        Eq. (38) fit options.
    opamp : OpampOptions
        Op-amp model of the written netlists and as-built checks.
    ensemble : EnsembleOptions
        Monte Carlo ensemble of the "ensemble" target.
    source : str
        Where the configuration came from (file path or a description).
    stability : StabilityOptions
        What a recommended design must survive.
    search : SearchOptions
        How the stable-design search works.
    hardware : HardwareOptions
        Leakage range and DC path of the circuits as built.
    excitation : ExcitationOptions
        The vibration level the shunts must handle.
    compensation : CompensationOptions
        The drift compensation the job designs beside the fixed shunt (``[compensation]``; docs/compensation.md).
    cosim : CosimOptions
        The whole-system ngspice co-simulation the job may run on its netlists (``[cosim]``; docs/system.md).
    """

    name: str
    plate: Plate
    material: object  # shuntcircuit.transducer.piezo.PiezoMaterial
    patches: tuple[PatchSpec, ...]
    band: Band
    fit: FitOptions
    opamp: OpampOptions
    ensemble: EnsembleOptions
    source: str = "<built-in benchmark>"
    stability: StabilityOptions = StabilityOptions()
    search: SearchOptions = SearchOptions()
    hardware: HardwareOptions = HardwareOptions()
    excitation: ExcitationOptions = ExcitationOptions()
    compensation: CompensationOptions = CompensationOptions(option="fixed")
    cosim: CosimOptions = CosimOptions()

    def modal_source_options(self) -> dict:
        """Keywords of :func:`shuntcircuit.stability.nyquist_matrix.plate_source_matrix` for every modal check:
        the plate's loss floor below the band (``loss_floor``, ``f_floor = band.f_min`` Hz) and how the patches
        drift (``drift_model``).

        Returns
        -------
        dict
        """
        st = self.stability
        return {"loss_floor": st.plate_loss_floor, "f_floor": self.band.f_min, "drift_model": st.drift_model}

    def piezo_patches(self):
        """The patches as :class:`shuntcircuit.transducer.piezo.Patch` objects, in config order.

        Returns
        -------
        list of shuntcircuit.transducer.piezo.Patch
        """
        from shuntcircuit.transducer.piezo import Patch

        return [Patch(geometry=p.geometry, material=self.material, thickness=p.thickness) for p in self.patches]


_TABLES = {
    "design",
    "plate",
    "material",
    "patch_defaults",
    "patches",
    "band",
    "fit",
    "opamp",
    "ensemble",
    "stability",
    "uncertainty",
    "search",
    "hardware",
    "excitation",
    "compensation",
    "cosim",
}


def benchmark_path() -> Path:
    """Path of the built-in benchmark TOML (the same text as ``examples/benchmark.toml``).

    Returns
    -------
    pathlib.Path
    """
    return Path(str(resources.files("shuntcircuit") / "data" / "benchmark.toml"))


def benchmark_config() -> DesignConfig:
    """The built-in benchmark: 1.2 x 1.0 x 0.0015 m aluminium plate, six 50 mm PZT-5A patches (Fig. 10).

    Returns
    -------
    DesignConfig
    """
    return load_config(benchmark_path(), _source="<built-in benchmark>")


def load_config(path, _source: str | None = None) -> DesignConfig:
    """Read and validate a design TOML file. Raises :class:`ConfigError` naming the offending key.

    Parameters
    ----------
    path : str or pathlib.Path
        The TOML file.
    _source : str, optional
        Overrides the ``source`` recorded in the result (default: ``path``).

    Returns
    -------
    DesignConfig

    Raises
    ------
    FileNotFoundError
        When ``path`` does not exist.
    ConfigError
        When the file is not valid TOML or a table or key is unknown, missing or invalid.
    """
    path = Path(path)
    return config_from_dict(read_toml(path), source=_source or str(path))


def read_toml(path, what: str = "config") -> dict:
    """A TOML file parsed: FileNotFoundError naming ``what`` and the path, ConfigError naming the path when it
    is not valid TOML (the one reader of the project's TOML inputs: configs and sweep grids).

    Parameters
    ----------
    path : path-like
    what : str
        What the file is, for the message (``"config"``, ``"grid"``).

    Returns
    -------
    dict
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise FileNotFoundError(f"{what} file not found: {path}") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}") from None


def config_from_dict(data: dict, source: str = "<dict>") -> DesignConfig:
    """Validate a parsed TOML mapping (see :func:`load_config`).

    Parameters
    ----------
    data : dict
        The parsed TOML document.
    source : str
        Recorded as :attr:`DesignConfig.source`.

    Returns
    -------
    DesignConfig

    Raises
    ------
    ConfigError
        When a table or key is unknown, missing or invalid (the message names it), patch names repeat, or
        patches overlap or leave the plate.
    """
    _no_unknown(data, _TABLES, "")
    design = _table(data, "design", required=False)
    _no_unknown(design, {"name"}, "design.")
    name = design.get("name", "design")
    try:
        check_name(name, "design.name")
    except ValueError as exc:
        raise ConfigError(str(exc)) from None

    plate_t = _table(data, "plate")
    keys = ("Lx", "Ly", "h", "E", "nu", "rho", "eta")
    _no_unknown(plate_t, set(keys), "plate.")
    plate_kw = {k: _number(plate_t, k, "plate.") for k in keys}
    plate = _build("plate", Plate, plate_kw)

    material = _material(_table(data, "material", required=False))

    defaults = _table(data, "patch_defaults", required=False)
    _no_unknown(defaults, {"a", "b", "thickness"}, "patch_defaults.")  # measured values are per patch
    plist = data.get("patches")
    if not isinstance(plist, list) or not plist:
        raise ConfigError("patches: expected at least one [[patches]] table with name, x, y (and a, thickness)")
    patches = []
    for i, p in enumerate(plist):
        where = f"patches[{i}]."
        if not isinstance(p, dict):
            raise ConfigError(f"patches[{i}]: expected a table, got {type(p).__name__}")
        _no_unknown(p, {"name", "x", "y", "a", "b", "thickness", "C_blocked", "C_lowfreq", *_ADMITTANCE_KEYS}, where)
        pname = p.get("name", f"P{i + 1}")
        try:
            check_name(pname, f"{where}name")
        except ValueError as exc:
            raise ConfigError(str(exc)) from None
        merged = {**defaults, **p}
        a = _number(merged, "a", where)
        b = _number(merged, "b", where) if "b" in merged else None
        geom = _build(
            where.rstrip("."), PatchGeometry, {"x": _number(p, "x", where), "y": _number(p, "y", where), "a": a, "b": b}
        )
        try:
            geom.check_inside(plate, name=f"{where}(x, y, a, b)")
        except ValueError as exc:
            raise ConfigError(str(exc)) from None
        thickness = _number(merged, "thickness", where)
        if not thickness > 0:
            raise ConfigError(f"{where}thickness must be > 0 m; got {thickness!r}")
        meas = {}
        for key in ("C_blocked", "C_lowfreq"):
            if key in p:
                val = _number(p, key, where)
                if not 0 < val < 1e-3:
                    raise ConfigError(f"{where}{key} must be a measured capacitance in (0, 1e-3) F; got {val!r}")
                meas[key] = val
        if "C_blocked" in meas and "C_lowfreq" in meas and not meas["C_lowfreq"] > meas["C_blocked"]:
            raise ConfigError(
                f"{where}C_lowfreq must exceed C_blocked (the plate's compliance adds capacitance at low "
                f"frequency); got C_lowfreq={meas['C_lowfreq']!r}, C_blocked={meas['C_blocked']!r}"
            )
        if "admittance" in p and meas:
            raise ConfigError(
                f"{where}admittance and {where}{'/'.join(meas)} exclude each other: the identification from the "
                "measured admittance gives the capacitances"
            )
        adm = _admittance(p, where, source)
        patches.append(PatchSpec(pname, geom, thickness, **meas, admittance=adm))
    names = [p.name for p in patches]
    if len(set(names)) != len(names):
        raise ConfigError(f"patches: names must be unique; got {names}")
    for i in range(len(patches)):
        for j in range(i + 1, len(patches)):
            if patches[i].geometry.overlaps(patches[j].geometry):
                raise ConfigError(f"patches[{i}] ({patches[i].name}) and patches[{j}] ({patches[j].name}) overlap")

    band_t = _options_table(data, "band", Band)
    band = _build(
        "band",
        Band,
        {
            "f_min": _number(band_t, "f_min", "band.", Band.f_min),
            "f_max": _number(band_t, "f_max", "band.", Band.f_max),
            "points": _integer(band_t, "points", "band.", Band.points),
            "fit_from": band_t.get("fit_from", Band.fit_from),
        },
    )
    fit_t = _options_table(data, "fit", FitOptions)
    fit = _build(
        "fit",
        FitOptions,
        {k: fit_t.get(k, getattr(FitOptions, k)) for k in ("target", "signs")}
        | {"cn_margin": _number(fit_t, "cn_margin", "fit.", FitOptions.cn_margin)},
    )
    op_t = _options_table(data, "opamp", OpampOptions)
    opamp = _build(
        "opamp",
        OpampOptions,
        {
            "model": op_t.get("model", OpampOptions.model),
            "A0": _number(op_t, "A0", "opamp.", OpampOptions.A0),
            "GBW": _number(op_t, "GBW", "opamp.", OpampOptions.GBW),
            "part": op_t.get("part", OpampOptions.part),
            "supply": _number(op_t, "supply", "opamp.") if "supply" in op_t else None,
            "model_file": _relative_file(op_t.get("model_file"), source),
            "subckt": op_t.get("subckt"),
        },
    )
    ens_t = _options_table(data, "ensemble", EnsembleOptions)
    ens = _build(
        "ensemble",
        EnsembleOptions,
        {
            "n": _integer(ens_t, "n", "ensemble.", EnsembleOptions.n),
            "seed": _integer(ens_t, "seed", "ensemble.", EnsembleOptions.seed),
            "randomisation": ens_t.get("randomisation", EnsembleOptions.randomisation),
        },
    )
    st_t = _table(data, "stability", required=False)
    for key, new in (("cp_uncertainty", "capacitance"), ("model_variants", "model_variants")):
        if key in st_t:
            raise ConfigError(f"stability.{key} has moved: write it as uncertainty.{new} (table [uncertainty])")
    _no_unknown(st_t, {"drift", "gbw_spread", "margin", "drift_model"}, "stability.")
    # what is not known about the capacitances the stability bounds depend on: without a stated value, the
    # expected accuracy of a measured blocked capacitance when one is given (docs/piezo.md), else none (the
    # model variants carry the model's own spread)
    un_t = _table(data, "uncertainty", required=False)
    _no_unknown(un_t, {"capacitance", "model_variants", "plate_loss_factor"}, "uncertainty.")
    measured_cb = any(p.C_blocked is not None for p in patches)
    stab = _build(
        "stability",
        StabilityOptions,
        {
            "drift": _number(st_t, "drift", "stability.", StabilityOptions.drift),
            "gbw_spread": _number(st_t, "gbw_spread", "stability.", StabilityOptions.gbw_spread),
            "drift_margin": _number(st_t, "margin", "stability.", StabilityOptions.drift_margin),
            "cp_uncertainty": _number(
                un_t, "capacitance", "uncertainty.", MEASURED_CB_ACCURACY if measured_cb else 0.0
            ),
            "model_variants": un_t.get("model_variants", StabilityOptions.model_variants),
            "drift_model": st_t.get("drift_model", StabilityOptions.drift_model),
            "plate_loss_floor": _number(un_t, "plate_loss_factor", "uncertainty.", StabilityOptions.plate_loss_floor),
        },
    )

    search = _build("search", SearchOptions, dict(_options_table(data, "search", SearchOptions)))
    hardware = _build("hardware", HardwareOptions, dict(_options_table(data, "hardware", HardwareOptions)))
    excitation = _build("excitation", ExcitationOptions, dict(_options_table(data, "excitation", ExcitationOptions)))
    comp_t = dict(_options_table(data, "compensation", CompensationOptions))
    if "cp_uncertainty" in comp_t:
        raise ConfigError(
            "compensation.cp_uncertainty is not a [compensation] key: write it as uncertainty.capacitance"
        )
    if "state_choices" in comp_t and isinstance(comp_t["state_choices"], list):
        comp_t["state_choices"] = tuple(comp_t["state_choices"])
    compensation = _build(
        "compensation", CompensationOptions, {"option": "fixed", **comp_t, "cp_uncertainty": stab.cp_uncertainty}
    )
    cosim = _build("cosim", CosimOptions, dict(_options_table(data, "cosim", CosimOptions)))
    return DesignConfig(
        name,
        plate,
        material,
        tuple(patches),
        band,
        fit,
        opamp,
        ens,
        source,
        stab,
        search,
        hardware,
        excitation,
        compensation,
        cosim,
    )


# ---------------------------------------------------------------------------------------------------------
def _material(t: dict):
    """``[material]``: a library preset (``preset``, default ``"PZT5A"``) plus optional field overrides.

    Overriding any numeric field relabels the material ``"<preset name> (modified: <fields>)"`` and notes the
    change in its ``source``, unless ``name`` / ``source`` are given explicitly.
    """
    from shuntcircuit.transducer import piezo

    preset = t.get("preset", "PZT5A")
    try:
        base = piezo.material_by_name(preset)
    except ValueError:
        raise ConfigError(f"material.preset must be one of {sorted(piezo.MATERIALS)}; got {preset!r}") from None
    labels = {"name", "source"}
    fields = {f.name for f in dataclasses.fields(base)}
    overrides = {k: v for k, v in t.items() if k != "preset"}
    unknown = set(overrides) - fields
    if unknown:
        valid = ", ".join(sorted(fields))
        raise ConfigError(f"material: unknown key(s) {sorted(unknown)}; valid keys: preset, {valid}")
    if not overrides:
        return base
    for k, v in overrides.items():
        if k in labels:
            if not isinstance(v, str):
                raise ConfigError(f"material.{k} must be a string; got {v!r}")
        elif isinstance(v, bool) or not isinstance(v, int | float):
            raise ConfigError(f"material.{k} must be a number; got {v!r}")
    changed = sorted(set(overrides) - labels)
    if changed:
        overrides.setdefault("name", f"{base.name} (modified: {', '.join(changed)})")
        overrides.setdefault("source", f"{base.source}; modified in the config: {', '.join(changed)}")
    try:
        return dataclasses.replace(base, **overrides)
    except (ValueError, TypeError) as exc:
        raise ConfigError(f"material: {exc}") from None


def _admittance(p: dict, where: str, source: str) -> AdmittanceSpec | None:
    """The measured admittance a ``[[patches]]`` entry names, checked (its files exist; nothing is read)."""
    from shuntcircuit.measurement.readers import FORMATS

    if "admittance" not in p:
        extra = [k for k in _ADMITTANCE_KEYS if k in p]
        if extra:
            raise ConfigError(
                f"{where}{extra[0]} describes a measured admittance: it needs {where}admittance (the file)"
            )
        return None

    def file(key):
        val = p[key]
        if not isinstance(val, str) or not val.strip():
            raise ConfigError(f"{where}{key} must be a file path (relative to the config file); got {val!r}")
        path = Path(_relative_file(val, source))
        if not path.is_file():
            raise ConfigError(f"{where}{key}: file not found: {path}")
        return str(path)

    fmt = p.get("format")
    if fmt is not None and fmt not in FORMATS:
        raise ConfigError(f"{where}format must be one of {sorted(FORMATS)} (or absent: detected); got {fmt!r}")
    temperature = None
    if "temperature" in p:
        temperature = _number(p, "temperature", where)
        if not temperature > -273.15:
            raise ConfigError(f"{where}temperature must be above -273.15 degC; got {temperature!r}")
    band = None
    if "band" in p:
        b = p["band"]
        if not (isinstance(b, list) and len(b) == 2 and all(_is_number(x) for x in b) and 0 <= b[0] < b[1]):
            raise ConfigError(f"{where}band must be [F_LO, F_HI] in Hz with 0 <= F_LO < F_HI; got {b!r}")
        band = (float(b[0]), float(b[1]))
    c_par = None
    if "c_parallel" in p:
        c_par = _number(p, "c_parallel", where)
        if not 0 <= c_par < 1e-6:
            raise ConfigError(f"{where}c_parallel must be a capacitance in [0, 1e-6) F; got {c_par!r}")
    if ("open" in p) != ("short" in p):
        given, missing = ("open", "short") if "open" in p else ("short", "open")
        raise ConfigError(f"{where}{given} needs {where}{missing} (the open and the shorted fixture go together)")
    if "open" in p and c_par is not None:
        raise ConfigError(f"{where}c_parallel and {where}open/short exclude each other (the open already holds it)")
    return AdmittanceSpec(
        file("admittance"),
        fmt,
        temperature,
        band,
        c_par,
        file("open") if "open" in p else None,
        file("short") if "short" in p else None,
    )


def _relative_file(value, source: str):
    """A file named in the config, relative to the config file's folder (as given when absolute)."""
    if value is None or not isinstance(value, str):
        return value
    p = Path(value)
    if not p.is_absolute() and not source.startswith("<"):
        p = Path(source).parent / p
    return str(p)


def _options_table(data: dict, key: str, cls) -> dict:
    """The optional table ``[key]``, checked to hold only the fields of the dataclass ``cls``."""
    t = _table(data, key, required=False)
    _no_unknown(t, {f.name for f in dataclasses.fields(cls)}, f"{key}.")
    return t


def _table(data: dict, key: str, required: bool = True) -> dict:
    if key not in data:
        if required:
            raise ConfigError(f"missing table [{key}]")
        return {}
    t = data[key]
    if not isinstance(t, dict):
        raise ConfigError(f"{key}: expected a table, got {type(t).__name__}")
    return t


def _no_unknown(t: dict, allowed: set, prefix: str) -> None:
    unknown = set(t) - set(allowed)
    if unknown:
        raise ConfigError(
            f"unknown key(s) {sorted(prefix + k for k in unknown)}; valid: "
            f"{', '.join(sorted(prefix + k for k in allowed))}"
        )


def _number(t: dict, key: str, prefix: str, default=None) -> float:
    if key not in t:
        if default is None:
            raise ConfigError(f"missing key {prefix}{key} (a number, SI units)")
        return default
    v = t[key]
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise ConfigError(f"{prefix}{key} must be a finite number (SI units); got {v!r}")
    return float(v)


def _integer(t: dict, key: str, prefix: str, default: int) -> int:
    v = t.get(key, default)
    if isinstance(v, bool) or not isinstance(v, int):
        raise ConfigError(f"{prefix}{key} must be an integer; got {v!r}")
    return v


def _build(where: str, cls, kwargs):
    try:
        return cls(**kwargs)
    except ConfigError:
        raise  # the options dataclasses name their field themselves
    except (ValueError, TypeError) as exc:
        raise ConfigError(f"{where}: {exc}") from None
