"""The main job: plate and patches in, verified shunt designs out.

``run_design(config)`` does the whole chain for every patch::

    plate + MOF band -> Y_L (mobility) -> Eq. (22) target (target) -> Eq. (38) fit (fitting)
      -> stability verdict of the fit, blocked and coupled to the modal plate (stability, coupled)
      -> a stable recommended design when the fit is unstable (designs)
      -> netlists, nic and passive forms (netlist) -> ngspice AC sweep vs the symbolic model (spice)

It returns a :class:`DesignResult` (numbers, verdicts, paths); :mod:`shuntcircuit.design.report` turns that into
tables, JSON and figures. Computation here never imports plotting. SI units throughout.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from shuntcircuit.config import DesignConfig
from shuntcircuit.stability.nyquist import format_drift_range
from shuntcircuit.transducer.piezo import MODEL_VARIANTS


class BandBelowMOFWarning(UserWarning):
    """The fit band starts below f(MOF = 2), where the plate is not yet non-deterministic."""


class SuspectResultWarning(UserWarning):
    """A result the job computed but whose model or fit is suspect (e.g. a patch near a plate edge, where
    the infinite-plate target is poor); the text is also kept in :attr:`DesignResult.remarks`."""


@dataclass(frozen=True)
class ShuntChoice:
    """One shunt for one patch with its evidence and figures of merit over the fit band.

    ``verdict``: :class:`shuntcircuit.stability.assess.Verdict` of the blocked electrical loop (the plate-coupled
    verdict of the whole plate is :attr:`DesignResult.coupled_fitted` / ``coupled_recommended``);
    ``rms_relative_error``: against the Eq. (22) target; ``efficiency``: band mean of the absorbed-power
    efficiency (1 at the Eq. 22 optimum); ``fraction``: band-averaged E0/Ec in dB with all patches so shunted
    over the Eq. (6) value in dB.

    Attributes
    ----------
    label : str
        Name of the design.
    oneport : OnePort
        The shunt with ideal element values (F, ohm, H).
    verdict : Verdict
        Stability verdict of the blocked electrical loop.
    rms_relative_error : float
        RMS relative error against the Eq. (22) target over the fit band (dimensionless).
    efficiency : float
        Band mean of the absorbed-power efficiency (dimensionless).
    fraction : float
        Band-averaged E0/Ec in dB over the Eq. (6) value in dB (dimensionless).
    realised : OnePort or None
        The NIC realisation with the configured single-pole op-amp model.
    realised_verdict : Verdict or None
        Blocked-loop verdict of ``realised`` on the patch.
    as_built : AsBuiltCheck or None
        Argument-principle check over the op-amp models and the drift range.
    """

    label: str
    oneport: object
    verdict: object
    rms_relative_error: float
    efficiency: float
    fraction: float
    realised: object | None = None  # the NIC realisation with the single-pole op-amp model (config opamp)
    realised_verdict: object | None = None  # blocked loop of ``realised`` on the patch
    as_built: object | None = None  # designs.AsBuiltCheck: argument principle, op-amp models, drift range

    @property
    def stable(self) -> bool:
        """Whether the blocked-loop :attr:`verdict` is stable.

        Returns
        -------
        bool
        """
        return bool(self.verdict.stable)


@dataclass(frozen=True)
class PatchDesign:
    """Result for one patch: target, paper-style fit, verdicts, recommended stable shunt, netlists, ngspice.

    Attributes
    ----------
    name : str
        Patch name from the configuration.
    patch : piezo.Patch
        The patch.
    Cp : float
        Blocked capacitance on the plate, F.
    Z_target : numpy.ndarray
        Eq. (22) target impedance on :attr:`DesignResult.f`, ohm.
    fit : FitResult
        The Eq. (38) least-squares fit.
    fitted : ShuntChoice
        The fitted shunt with its evidence.
    recommended : ShuntChoice or None
        The recommended stable shunt; None when no design passed.
    report : DesignReport or None
        All candidates of the search, if searched.
    netlists : dict
        Netlist key -> path of the written file.
    spice_vs_model : dict
        Netlist key -> max ``|Z_spice - Z_model| / |Z_model|`` (dimensionless).
    spice_vs_target : dict
        Netlist key -> RMS ``|Z_spice - Z_target| / |Z_target|`` over the fit band (dimensionless).
    built : BuiltShunt or None
        The recommended shunt as it would be built (:mod:`shuntcircuit.design.hardware`).
    build_files : dict
        ``"build"`` -> the netlist for building (catalogue op-amp macro-model, standard values, trims set),
        ``"bom"`` -> the bill of materials (CSV).
    spice_build_vs_model : float or None
        Max ``|Z_spice - Z_model| / |Z_model|`` of the netlist for building (two-pole macro-model in ngspice)
        against the built tree with the part's single-pole model, over the fit band (dimensionless).
    """

    name: str
    patch: object
    Cp: float
    Z_target: np.ndarray
    fit: object
    fitted: ShuntChoice
    recommended: ShuntChoice | None
    report: object | None = None  # shuntcircuit.design.search.DesignReport (all candidates), if searched
    netlists: dict = field(default_factory=dict)
    spice_vs_model: dict = field(default_factory=dict)  # key -> max |Z_spice - Z_model| / |Z_model|
    spice_vs_target: dict = field(default_factory=dict)  # key -> RMS |Z_spice - Z_target| / |Z_target|, fit band
    built: object | None = None
    build_files: dict = field(default_factory=dict)
    spice_build_vs_model: float | None = None


@dataclass(frozen=True)
class DesignResult:
    """Everything :func:`run_design` found; see :mod:`shuntcircuit.design.report` for tables, JSON and figures.

    Attributes
    ----------
    config : DesignConfig
        The configuration run.
    f : numpy.ndarray
        Analysis frequency grid, Hz.
    f_mof2 : float
        Frequency at modal overlap factor 2, Hz.
    fit_band : (float, float)
        Fit band ``(f_lo, f_hi)``, Hz.
    patches : tuple of PatchDesign
        One per patch, in config order.
    coupled_fitted : Verdict or None
        Verdict of all fitted shunts on the coupled plate.
    coupled_recommended : tuple of Verdict
        Verdicts of all recommended shunts on the plate at ``Cp (1 + d)``, ``d`` in :attr:`drifts`.
    timings : dict
        Stage name -> wall time, s.
    netlist_dir : pathlib.Path or None
        Directory the netlists were written to; None when none were written.
    rejected : tuple of str
        Candidates stable with ideal op-amps that failed as built (or could not be checked), and why.
    modal_recommended : AsBuiltCheck or None
        As-built check of the recommended set with all patches on the modal plate.
    drifts : tuple of float
        Relative ``Cp`` drifts of :attr:`coupled_recommended` (dimensionless).
    decay_recommended : DecayMarginResult or None
        Decay-rate margin of the recommended set as built on the modal plate (nominal values).
    remarks : tuple of str
        Why a result is suspect: patches near a plate edge (:func:`edge_remarks`), fitted elements the
        target does not determine (:func:`fit_remarks`), a low fraction of the Eq. (6) reduction
        (:func:`low_fraction_remark`).
    cpu_timings : dict
        Stage name -> CPU time of this process, s (as :attr:`timings`; CPU well above wall means several
        threads, well below means the machine was busy with other work).
    """

    config: DesignConfig
    f: np.ndarray
    f_mof2: float
    fit_band: tuple[float, float]
    patches: tuple[PatchDesign, ...]
    coupled_fitted: object | None
    coupled_recommended: tuple = ()  # verdicts of all patches on the plate at Cp (1 + d), d in drifts
    timings: dict = field(default_factory=dict)
    netlist_dir: Path | None = None
    rejected: tuple[str, ...] = ()  # stable-with-ideal-op-amps candidates that failed as built, and why
    modal_recommended: object | None = None  # designs.AsBuiltCheck: all patches on the modal plate, as built
    drifts: tuple = (0.0, -0.05, 0.05)  # the relative Cp drifts of coupled_recommended (config [stability] drift)
    decay_recommended: object | None = (
        None  # stability.nyquist_matrix.DecayMarginResult: as built, modal plate, nominal
    )
    remarks: tuple[str, ...] = ()  # why a result is suspect (edge proximity, degenerate fit, low fraction)
    cpu_timings: dict = field(default_factory=dict)  # CPU seconds of this process per stage (as ``timings``)
    built: tuple = ()  # hardware.BuiltShunt per patch: the circuit as built (part, standard values, trims, BOM)
    variants: dict = field(default_factory=dict)  # model variant -> (values, AsBuiltCheck), first patch
    modal_variants: dict = field(default_factory=dict)  # model variant -> AsBuiltCheck, all patches, modal plate
    built_modal_variants: dict = field(default_factory=dict)  # the same for the built circuits
    compensation: dict = field(default_factory=dict)  # patch -> (fixed, compensated) CompensationResult
    band_averages: dict = field(default_factory=dict)  # patch -> bands.BandAverages of its recommended shunt
    built_modal: object | None = None  # search.AsBuiltCheck: all built shunts on the modal plate
    decay_variants: dict = field(default_factory=dict)  # model variant -> DecayMarginResult (as decay_recommended)

    @property
    def fit_mask(self) -> np.ndarray:
        """Points of :attr:`f` inside the fit band.

        Returns
        -------
        numpy.ndarray of bool
        """
        return (self.f >= self.fit_band[0]) & (self.f <= self.fit_band[1])


def _progress_default(msg: str) -> None:
    import sys

    print(msg, file=sys.stderr, flush=True)


def fit_band_start(config: DesignConfig) -> float:
    """Start (Hz) of the fit band: f(MOF = 2) or the configured frequency (warns below f(MOF = 2)).

    Parameters
    ----------
    config : DesignConfig
        Its ``band.fit_from`` ("mof2" or a frequency in Hz) and ``band.f_min`` (Hz) decide.

    Returns
    -------
    float
        Start of the fit band, Hz.

    Raises
    ------
    ValueError
        When the fit band would be empty: its start (f(MOF = 2) or ``band.fit_from``) is not below
        ``band.f_max``.

    Warns
    -----
    BandBelowMOFWarning
        When the configured start lies below f(MOF = 2).
    """
    f_mof2 = config.plate.frequency_at_mof(2.0)
    f_max = config.band.f_max
    if config.band.fit_from == "mof2":
        f0 = max(f_mof2, config.band.f_min)
        if not f0 < f_max:
            raise ValueError(
                f"f(MOF=2) = {f_mof2:.1f} Hz is above band.f_max = {f_max:g} Hz: the fit band is empty; raise "
                "band.f_max or the plate's damping eta, or set band.fit_from"
            )
        return f0
    f0 = float(config.band.fit_from)
    if not f0 < f_max:
        raise ValueError(f"band.fit_from = {f0:g} Hz is not below band.f_max = {f_max:g} Hz: the fit band is empty")
    if f0 < f_mof2:
        warnings.warn(
            f"band.fit_from = {f0:g} Hz is below f(MOF=2) = {f_mof2:.1f} Hz: the plate is not yet "
            "non-deterministic there and the infinite-plate target is not its mean response",
            BandBelowMOFWarning,
            stacklevel=2,
        )
    return f0


@dataclass(frozen=True)
class Targets:
    """Stage 1: the analysis grid ``f`` (Hz), the fit band and, per patch, its electromechanics on the plate
    (:class:`~shuntcircuit.transducer.piezo.Electromechanics`: blocked capacitance, coupling, stiffness;
    computed once here and handed to every later stage) and the Eq. (22) target impedance ``Z_target`` (ohm)
    on ``f``.

    Attributes
    ----------
    f : numpy.ndarray
        Analysis grid (logarithmic), Hz.
    f_mof2 : float
        Frequency at modal overlap factor 2, Hz.
    band : (float, float)
        Fit band ``(f_lo, f_hi)``, Hz.
    names : tuple of str
        Patch names, in config order.
    patches : tuple of piezo.Patch
        The patches.
    electromechanics : tuple of Electromechanics
        Per patch: blocked capacitance (F), coupling (N/V), stiffness (N/m).
    Z_target : tuple of numpy.ndarray
        Per patch, the Eq. (22) target impedance on ``f``, ohm.
    variants : tuple of (str, tuple of Electromechanics)
        The other electromechanical model variants every check must hold across
        (:data:`~shuntcircuit.transducer.piezo.MODEL_VARIANTS` after the default, each calibrated to the
        measured capacitances): name and one Electromechanics per patch; empty when
        ``stability.model_variants`` is off.
    """

    f: np.ndarray
    f_mof2: float
    band: tuple[float, float]
    names: tuple[str, ...]
    patches: tuple
    electromechanics: tuple
    Z_target: tuple[np.ndarray, ...]
    variants: tuple = ()

    @property
    def Cp(self) -> tuple[float, ...]:
        """Blocked capacitance of each patch on the plate, F.

        Returns
        -------
        tuple of float
            One per patch, F.
        """
        return tuple(em.capacitance_blocked for em in self.electromechanics)

    def patch_values(self, scale: float = 1.0) -> dict:
        """``Cp`` (times ``scale``, a drift), ``gamma`` and ``stiffness`` of every patch, as the coupled-plate
        and search functions take them (so they do not recompute the electromechanics).

        Parameters
        ----------
        scale : float
            Factor on the blocked capacitances, ``1 + drift`` (dimensionless).

        Returns
        -------
        dict
            ``Cp`` (list, F), ``gamma`` (list, N/V) and ``stiffness`` (list, N/m).
        """
        return _values(self.electromechanics, scale)

    def variant_values(self) -> tuple:
        """Name and :meth:`patch_values` of every other model variant (see :attr:`variants`).

        Returns
        -------
        tuple of (str, dict)
        """
        return tuple((name, _values(ems)) for name, ems in self.variants)

    @property
    def mask(self) -> np.ndarray:
        """Points of ``f`` inside the fit band.

        Returns
        -------
        numpy.ndarray of bool
        """
        return (self.f >= self.band[0]) & (self.f <= self.band[1])


@dataclass(frozen=True)
class Recommendation:
    """Stage 4: per patch the recommended :class:`ShuntChoice` (None when no design passed), the search
    reports, and the evidence with all patches on the plate: ``coupled`` (ideal op-amps, one verdict per
    drift of ``drifts``), ``modal`` (as built, exact drift range), ``decay`` (as built, decay-rate margin),
    and why candidates were ``rejected``.

    Attributes
    ----------
    recommended : tuple of ShuntChoice or None
        One per patch.
    reports : tuple of DesignReport
        The search reports, one per patch.
    coupled : tuple of Verdict
        All patches on the coupled plate with ideal op-amps, one per drift of ``drifts``.
    modal : AsBuiltCheck or None
        All patches on the modal plate as built (exact drift range).
    decay : DecayMarginResult or None
        Decay-rate margin as built on the modal plate.
    drifts : tuple of float
        Relative ``Cp`` drifts of ``coupled`` (dimensionless).
    rejected : tuple of str
        Rejected candidates and why.
    modal_variants : dict
        Model variant name -> the ``modal`` check under it (each variant's own blocked capacitances).
    decay_variants : dict
        Model variant name -> the ``decay`` margin under it.
    """

    recommended: tuple
    reports: tuple
    coupled: tuple = ()
    modal: object | None = None
    decay: object | None = None
    drifts: tuple = ()
    rejected: tuple[str, ...] = ()
    source: object | None = None  # the modal plate's source matrix of all patches (as the checks used it)
    variant_sources: dict = field(default_factory=dict)  # the same under every other model variant (its basis)
    modal_variants: dict = field(default_factory=dict)
    decay_variants: dict = field(default_factory=dict)


def _values(ems, scale: float = 1.0) -> dict:
    return {
        "Cp": [em.capacitance_blocked * scale for em in ems],
        "gamma": [em.gamma for em in ems],
        "stiffness": [em.stiffness for em in ems],
    }


def measured_electromechanics(em, spec, G: float):
    """``em`` with the measured capacitances of ``spec`` (:class:`shuntcircuit.config.PatchSpec`): ``C_blocked``
    replaces the blocked capacitance; ``C_lowfreq`` sets the coupling so that the static capacitance on the host
    ``C_b + gamma^2 G / (1 + K G)`` (``G`` the host's static rotation compliance, m/N) equals it.

    Parameters
    ----------
    em : Electromechanics
        The model's values.
    spec : PatchSpec
        The config entry (its ``C_blocked``, ``C_lowfreq`` in F, or None).
    G : float
        Static rotation compliance of the host at the patch, m/N.

    Returns
    -------
    Electromechanics
        ``em`` itself when nothing is measured.

    Raises
    ------
    ValueError
        When the measured low-frequency capacitance does not exceed the blocked one.
    """
    if not spec.measured:
        return em
    cb = em.capacitance_blocked if spec.C_blocked is None else float(spec.C_blocked)
    gamma = em.gamma
    if spec.C_lowfreq is not None:
        if not spec.C_lowfreq > cb:
            raise ValueError(
                f"patch {spec.name}: C_lowfreq {spec.C_lowfreq!r} F must exceed the blocked capacitance {cb!r} F"
            )
        gamma = float(np.sqrt((spec.C_lowfreq - cb) * (1.0 + em.stiffness * G) / G))
    return replace(em, capacitance_blocked=cb, gamma=gamma, model=f"{em.model}, measured {'+'.join(spec.measured)}")


def compute_targets(config: DesignConfig) -> Targets:
    """Stage 1: the Eq. (22) target of every patch from the configured mobility model.

    Parameters
    ----------
    config : DesignConfig
        Plate, patches, band (Hz) and the target's mobility model (``fit.target``, ``ensemble``).

    Returns
    -------
    Targets

    Warns
    -----
    BandBelowMOFWarning
        When the configured fit band starts below f(MOF = 2) (:func:`fit_band_start`).
    """
    from shuntcircuit.transducer import target

    band = (fit_band_start(config), config.band.f_max)  # first: refuses an empty fit band before any work
    plate = config.plate
    f = np.geomspace(config.band.f_min, config.band.f_max, config.band.points)
    patches = tuple(config.piezo_patches())
    mob_opts = None
    if config.fit.target == "ensemble":
        mob_opts = {
            "n": config.ensemble.n,
            "seed": config.ensemble.seed,
            "randomisation": config.ensemble.randomisation,
        }

    # the model target.* uses by default, calibrated to the measured capacitances where the config gives them
    def calibrated(**kw):
        return tuple(
            measured_electromechanics(p.electromechanics(plate, **kw), spec, p.static_compliance(plate))
            for p, spec in zip(patches, config.patches, strict=True)
        )

    ems = calibrated()
    variants = ()
    if config.stability.model_variants:
        # the same calibration to the measured capacitances: a fully measured patch leaves little spread
        variants = tuple((name, calibrated(**kw)) for name, kw in MODEL_VARIANTS[1:])
    # Eq. (22) from the electromechanics just computed: conj(Z_bar || Z_Cb) with Y_bar = gamma^2 Y_L,eff
    Zt = tuple(
        target.conjugate_target(
            f,
            em.admittance(f, target.line_moment_mobility(plate, p, f, config.fit.target, mobility_options=mob_opts)),
            em.capacitance_blocked,
        )
        for p, em in zip(patches, ems, strict=True)
    )
    return Targets(
        f,
        plate.frequency_at_mof(2.0),
        band,
        tuple(s.name for s in config.patches),
        patches,
        ems,
        Zt,
        variants,
    )


def fit_targets(config: DesignConfig, targets: Targets, say=None) -> tuple:
    """Stage 2: the paper's method, an Eq. (38) least-squares fit to each target over the fit band.

    Parameters
    ----------
    config : DesignConfig
        Its ``fit`` options (``cn_margin``, ``signs``) set the fit.
    targets : Targets
        From :func:`compute_targets`.
    say : callable, optional
        Called with one progress line per step; None is silent.

    Returns
    -------
    tuple of shuntcircuit.circuits.fitting.FitResult
        One per patch, in config order.
    """
    from shuntcircuit.circuits.fitting import default_cn, fit_eq38

    say = say or _quiet
    m = targets.mask
    fits = []
    done: dict = {}  # identical targets (identical patches, infinite-plate target) are fitted once
    for name, Zt, Cp in zip(targets.names, targets.Z_target, targets.Cp, strict=True):
        key = (Zt[m].tobytes(), float(Cp))
        if key not in done:
            done[key] = fit_eq38(targets.f[m], Zt[m], default_cn(Cp, config.fit.cn_margin), signs=config.fit.signs)
        fits.append(done[key])
        say(f"  fit {name}: Eq. (38) RMS relative error {fits[-1].rms_relative_error:.2%}")
    return tuple(fits)


def check_fits(config: DesignConfig, targets: Targets, fits, say=None):
    """Stage 3: verdicts of the fitted shunts, each in its blocked loop, then all on the coupled plate.

    Parameters
    ----------
    config : DesignConfig
        Its plate carries the patches for the coupled verdict.
    targets : Targets
        From :func:`compute_targets`.
    fits : sequence of FitResult
        From :func:`fit_targets`, one per patch.
    say : callable, optional
        Called with one progress line per step; None is silent.

    Returns
    -------
    fitted : tuple of ShuntChoice
    coupled : shuntcircuit.stability.assess.Verdict
    """
    from shuntcircuit.stability import assess

    say = say or _quiet
    leak = config.hardware.leak_values
    fitted = []
    for name, p, res, Cp, Zt in zip(targets.names, targets.patches, fits, targets.Cp, targets.Z_target, strict=True):
        fitted.append(
            _choice(
                "eq38 fit (paper method)",
                res.oneport,
                assess.assess(res.oneport, Cp, leak=leak),
                config,
                targets,
                p,
                Zt,
            )
        )
        say(
            f"  stability {name}: blocked loop {fitted[-1].verdict.status} "
            f"(max Re(s) {fitted[-1].verdict.max_real:+.3g} 1/s)"
        )
    coupled = assess.assess(
        [r.oneport for r in fits],
        targets.Cp[0],
        plate=config.plate,
        patches=targets.patches,
        coupled_kwargs=targets.patch_values(),
        leak=leak,
    )
    say(
        f"  stability, all fitted shunts on the coupled plate: {coupled.status} (max Re(s) {coupled.max_real:+.3g} 1/s)"
    )
    return tuple(fitted), coupled


class _ModalChecks:
    """The as-built check with all patches on the modal plate (exact drift range), built once per job and
    memoised per shunt set: the search's acceptance and the final verification ask the same question. With
    model variants (``variants``: name and patch values), :meth:`spread` asks it under each, and
    :meth:`accept` needs every one."""

    def __init__(self, config: DesignConfig, patches, say, values: dict | None = None, names=None, variants=()):
        from shuntcircuit.design.search import modal_cutoff
        from shuntcircuit.stability.nyquist_matrix import plate_source_matrix

        self.config, self.patches, self.say = config, list(patches), say
        self.names = None if names is None else list(names)
        self.f_cut = modal_cutoff(config.opamp.GBW * config.stability.gbw_spread)
        # the electromechanics the job computed (measured capacitances included), not recomputed
        self.source = plate_source_matrix(config.plate, self.patches, f_cut=self.f_cut, **(values or {}))
        # one basis for all variants: only the patches' values differ
        self.variant_sources = {
            name: plate_source_matrix(config.plate, self.patches, f_cut=None, basis=self.source.basis, **vals)
            for name, vals in variants
        }
        self._memo: dict = {}
        self.refusals: list[str] = []  # why accept() refused, one line per refused design

    def __call__(self, shunts, variant: str | None = None):
        from shuntcircuit.design.search import modal_as_built_check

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
                bad[1].drift_range
            )
        self.say(
            f"    Eq. (38) designed as built, all patches on the modal plate (modes to {self.f_cut:g} Hz): "
            f"{verdict}; Cp drift range {format_drift_range(chk.drift_range)}"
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


def search_designs(config: DesignConfig, targets: Targets, modal: _ModalChecks | None = None, say=None) -> tuple:
    """Stage 4a: the candidate search (:func:`shuntcircuit.design.search.recommend_design`) per patch.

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

    Returns
    -------
    tuple of shuntcircuit.design.search.DesignReport
        One per patch (shared searches are the same object).
    """
    from shuntcircuit.design.search import recommend_design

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


def _rejected_as_built(config: DesignConfig, reports, names=None) -> list[str]:
    """Candidates stable with ideal op-amps that fail as built, and why (each report once), each entry
    starting with the patch(es) whose search it is (a shared search names them all, e.g. ``"P1-P6"``)."""
    out: list[str] = []
    seen: list = []
    names = list(names) if names is not None else [f"patch {i + 1}" for i in range(len(reports))]
    for r in reports:
        if any(r is q for q in seen):
            continue
        seen.append(r)
        who = _names_text(n for n, q in zip(names, reports, strict=True) if q is r)
        for c in r.candidates:
            if c.not_checked or c.shunt is None:  # could not be built or checked: say why, never drop it
                if c.not_checked:
                    why = f"not checked: {c.not_checked}"
                else:  # the search's own note already says "not built: ..."
                    why = c.notes if c.notes.startswith("not built") else f"not built: {c.notes}"
                out.append(f"{who}: {c.name}: {why}")
            elif not c.stable and not c.name.startswith("eq38 fit"):  # the paper-style fit has its own report
                out.append(
                    f"{who}: {c.name} ({c.fraction:.0%} of the Eq. (6) reduction): not stable with ideal op-amps on "
                    f"the coupled plate over the Cp drift and leak range (worst max Re(s) {c.max_re:+.3g} 1/s, "
                    f"damping ratio {c.min_damping_ratio:.3g})"
                )
            elif c.stable and not c.recommendable and c.as_built is not None:
                out.append(
                    f"{who}: {c.name} ({c.fraction:.0%} of the Eq. (6) reduction): stable with ideal op-amps "
                    f"but as built (single-pole op-amps, GBW x/ {config.stability.gbw_spread:g}) "
                    f"stable only for Cp drift {format_drift_range(c.as_built.drift_range)}, "
                    f"not +/-{c.as_built.drift:.0%}"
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
    from shuntcircuit.circuits import realise
    from shuntcircuit.circuits.topologies import with_leak
    from shuntcircuit.design.search import DEFAULT_MARGIN, PLATE_SHARE
    from shuntcircuit.stability import assess
    from shuntcircuit.stability.nyquist_matrix import decay_margin_check

    say = say or _quiet
    modal = modal or _ModalChecks(
        config, targets.patches, say, targets.patch_values(), targets.names, targets.variant_values()
    )
    drifts = (0.0, -config.stability.required_drift, config.stability.required_drift)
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
    # the modal state space with one residual mode per patch misrepresents the plate above its cut-off, where
    # NICs on real op-amps act (docs/stable_designs.md): all patches on it with ideal op-amps only; the loop
    # as built is judged by the argument principle (modal_check)
    coupled = tuple(
        assess.assess(
            [t.oneport for t in trial],
            targets.Cp[0],
            plate=config.plate,
            patches=targets.patches,
            coupled_kwargs=targets.patch_values(1 + d),
            leak=leak,
        )
        for d in drifts
    )
    modal_check = modal([t.oneport for t in trial])
    # the same under every other model variant (memoised: the search's acceptance may have asked already)
    spread = modal.spread([t.oneport for t in trial], stop=True) if modal_check.stable else {}
    # decay-rate margin as built (nominal op-amps and Cp), all patches on the modal plate, below the plate's
    # own slowest modal decay, which bounds what any shunt can reach
    sigma = min(DEFAULT_MARGIN, PLATE_SHARE * modal.source.slowest_decay)
    decay = None
    if modal_check.stable:
        # the slowest leak decides (each is checked; the first that fails is kept as the evidence)
        for r_leak in leak:
            decay = decay_margin_check(
                modal.source, [with_leak(t.realised, r_leak) for t in trial], sigma, 1e9, n_points=2000
            )
            if not decay.stable:
                break
    # the same margin under every other model variant (their sources share the basis), up to the first failure
    decay_variants = {}
    if decay is not None and decay.stable and all(c.stable for c in spread.values()):
        for name, src in modal.variant_sources.items():
            for r_leak in leak:
                d = decay_margin_check(src, [with_leak(t.realised, r_leak) for t in trial], sigma, 1e9, n_points=2000)
                decay_variants[name] = d
                if not d.stable:
                    break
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
    say(
        f"  all patches on the coupled plate (ideal op-amps), {trial[0].label} ({trial[0].fraction:.0%} of "
        f"Eq. 6), Cp drift {', '.join(f'{d:+.0%}' for d in drifts)}: "
        + ", ".join(v.status for v in coupled)
        + "; as built, blocked loop: "
        + ", ".join(t.realised_verdict.status for t in trial)
        + f"; as built, all patches on the modal plate: drift range {format_drift_range(modal_check.drift_range)}"
        + (
            ""
            if decay is None
            else f", every mode decays faster than {decay.sigma:.3g} 1/s: {'yes' if decay.stable else 'NO'}"
        )
        + "".join(
            f"; model variant {n}: {c.status}, drift range {format_drift_range(c.drift_range)}"
            + ("" if n not in decay_variants else f", decay margin {'yes' if decay_variants[n].stable else 'NO'}")
            for n, c in spread.items()
        )
    )
    return ok, tuple(trial), coupled, modal_check, decay, decay_variants


def _set_rejection(
    targets: Targets, pick, trial, drifts, coupled, modal_check, decay, modal=None, decay_variants=None
) -> str:
    """Why a set of candidates failed with all patches: which patch's loop, which drift, which bound."""
    labels = list(dict.fromkeys(c.name for c in pick))
    head = (
        f"{_names_text(targets.names)}: {' / '.join(labels)} ({pick[0].fraction:.0%} of the Eq. (6) reduction), "
        "with all patches: "
    )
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
        f"drift range {format_drift_range(modal_check.drift_range)}"
        + "".join(f" ({u})" for u in modal_check.undecided)
        + "; blocked loop as built: "
        + ", ".join(t.realised_verdict.status for t in trial)
        + "]"
    )
    return head + ("failed: " + "; ".join(failed) if failed else "failed") + tail


def recommend_shunts(config: DesignConfig, targets: Targets, say=None) -> Recommendation:
    """Stage 4: search (:func:`search_designs`), then verify the ranked candidates as a set
    (:func:`verify_designs`); the first rank whose set passes every check is recommended.

    Parameters
    ----------
    config : DesignConfig
        Plate and the ``stability``, ``opamp`` and ``search`` options.
    targets : Targets
        From :func:`compute_targets`.
    say : callable, optional
        Called with one progress line per step; None is silent.

    Returns
    -------
    Recommendation
    """
    say = say or _quiet
    modal = _ModalChecks(config, targets.patches, say, targets.patch_values(), targets.names, targets.variant_values())
    reports = search_designs(config, targets, modal, say)
    drifts = (0.0, -config.stability.required_drift, config.stability.required_drift)
    rejected = _rejected_as_built(config, reports, targets.names)
    if modal.refusals:  # the all-patches check inside the shared search: say which check and bound failed
        every = _names_text(targets.names)
        rejected.append(
            f"{every}: the all-patches check refused {len(modal.refusals)} Eq. (38) designed-as-built "
            "design(s) of the shared search: " + " | ".join(dict.fromkeys(modal.refusals))
        )
    # candidates stable with ideal op-amps on the one-patch coupled plate and as built, best first
    ranked = [sorted((c for c in r.candidates if c.recommendable), key=lambda c: -c.fraction) for r in reports]
    found = None
    for k in range(max((len(r) for r in ranked), default=0)):
        if any(not r for r in ranked):
            break
        pick = [r[min(k, len(r) - 1)] for r in ranked]
        ok, trial, coupled, modal_check, decay, decay_v = verify_designs(
            config, targets, [(c.name, c.shunt, c.as_built) for c in pick], modal, say
        )
        if ok:
            found = Recommendation(tuple(trial), reports, coupled, modal_check, decay, drifts, tuple(rejected))
            found = replace(found, modal_variants=modal.spread([t.oneport for t in trial]), decay_variants=decay_v)
            break
        rejected.append(_set_rejection(targets, pick, trial, drifts, coupled, modal_check, decay, modal, decay_v))
    if found is None:
        found = Recommendation((None,) * len(reports), reports, drifts=drifts, rejected=tuple(rejected))
    found = replace(found, source=modal.source, variant_sources=dict(modal.variant_sources))
    for name, r in zip(targets.names, found.recommended, strict=True):
        say(
            f"  recommended {name}: "
            + (
                f"{r.label}, {r.fraction:.0%} of the Eq. (6) reduction (dB)"
                if r
                else "NONE (no design passed every stability check)"
            )
        )
    return found


def build_stage(config: DesignConfig, targets: Targets, rec: Recommendation, say=None, shunts=None) -> tuple:
    """Stage 5: the recommended shunts as built (:func:`shuntcircuit.design.hardware.build_shunts`).

    Parameters
    ----------
    config : DesignConfig
    targets : Targets
    rec : Recommendation
    say : callable, optional
    shunts : sequence of OnePort, optional
        Ideal-valued shunts to build instead of the recommended ones (one per patch; e.g. a compensated design).

    Returns
    -------
    built : tuple of BuiltShunt or None
    modal : AsBuiltCheck or None
    modal_variants : dict
        Model variant name -> the all-patches check of the built shunts under it.
    """
    from shuntcircuit.design.hardware import build_shunts

    if any(r is None for r in rec.recommended):
        return (None,) * len(rec.recommended), None, {}

    def fraction(i, tree):
        return _choice("", tree, None, config, targets, targets.patches[i], targets.Z_target[i]).fraction

    return build_shunts(
        targets.names,
        [r.oneport for r in rec.recommended] if shunts is None else list(shunts),
        [r.host for r in rec.reports],
        plate=config.plate,
        patches=targets.patches,
        band=targets.band,
        opamp=config.opamp,
        stability=config.stability,
        hardware=config.hardware,
        excitation=config.excitation,
        modal_source=rec.source,
        values=targets.patch_values(),
        variant_hosts=[r.variant_hosts for r in rec.reports],
        variant_values=targets.variant_values() if config.hardware.built_modal_variants else (),
        fraction=fraction,
        measured=[next((s.measured for s in config.patches if s.name == n), ()) for n in targets.names],
        cp_uncertainty=config.stability.cp_uncertainty,
        say=say or _quiet,
    )


def compensation_stage(config: DesignConfig, targets: Targets, rec: Recommendation, say=None, built=None) -> dict:
    """Stage 6: the patch drifting as a whole with temperature (``C_b`` and ``gamma^2`` by ``1 + delta``,
    :mod:`shuntcircuit.transducer.temperature`): the recommended fixed shunt over the whole drift range (its
    worst-case fraction and exact source-scaled stable range), and the configured compensation
    (``[compensation] option``) designed and checked beside it (:mod:`shuntcircuit.design.compensation`).

    Parameters
    ----------
    config : DesignConfig
    targets : Targets
    rec : Recommendation
    say : callable, optional
    built : sequence of BuiltShunt, optional
        The recommended shunts as built (None, or one None: the compensated design is not built either). A
        scheduled design is built by the same stage 5 (:func:`build_stage`), its states checked as built
        (:func:`~shuntcircuit.design.schedule.built_state_checks`, the tolerance Monte Carlo), and its code
        table gives its NIC gain resistors' values per state.

    Returns
    -------
    dict
        Patch name -> ``(fixed, compensated, table)``: :class:`~shuntcircuit.design.compensation.CompensationResult`
        (``compensated`` None for ``option = "fixed"``) and the scheduled code table
        (:func:`~shuntcircuit.design.schedule.schedule_table`, empty otherwise); patches of one shared search
        share the results; empty when nothing is recommended.
    """
    from shuntcircuit.design import compensation as cm
    from shuntcircuit.design import drift_host as dhost
    from shuntcircuit.design import schedule as sch

    say = say or _quiet
    if any(r is None for r in rec.recommended):
        return {}
    # the compensated design keeps its clearance with all patches on the modal plate too (one patch on the
    # infinite plate is not enough: the states of such a design can be unstable with six patches), and under
    # every electromechanical model variant (designed for the default model alone, its states are unstable on
    # the modal plate under the strain-clamped variants, whose blocked capacitance is 4 % lower)
    st = dhost.AsBuiltSettings.from_config(config, modal_source=rec.source)
    opts = config.compensation
    variant_sources = rec.variant_sources  # the search's, on its basis: computed once
    memo: dict = {}
    out = {}
    for i, (name, r, report) in enumerate(zip(targets.names, rec.recommended, rec.reports, strict=True)):
        key = (id(report), repr(r.oneport))
        dh = dhost.DriftingHost.from_targets(config, targets, i)
        if key not in memo:
            st = replace(st, variants=tuple((n, h, variant_sources.get(n)) for n, h in report.variant_hosts))
            fixed = cm.evaluate_fixed(dh, r.oneport, replace(opts, option="fixed"), st)
            comp = None if opts.option == "fixed" else cm.compensate(dh, opts, st)
            # the fractions are the default model's; the same circuits if the patch follows another variant
            vem = tuple((vname, ems[i]) for vname, ems in targets.variants)
            if vem:
                fixed = cm.with_variant_fractions(fixed, dh, vem)
                comp = None if comp is None else cm.with_variant_fractions(comp, dh, vem)
            if comp is not None and comp.option == "scheduled" and rec.source is not None:
                # every state with all patches on the modal plate, over its cell widened by the sensor step
                mchk = sch.modal_state_checks(comp, dh, opts, st, rec.source, targets.patches)
                bad = [k for k, _, c in mchk if not c.stable]
                line = (
                    "all patches on the modal plate, every state over its cell: "
                    + ("stable" if not bad else f"NOT stable (states {', '.join(map(str, bad))})")
                    + "; "
                    + ", ".join(
                        f"{k}: {format_drift_range(c.drift_range, percent=True)} (needs +/-{d:.2%})" for k, d, c in mchk
                    )
                )
                lines = [line]
                if opts.modal_variants and config.stability.model_variants:  # the same under every other variant
                    for vname, vals in targets.variant_values():
                        vchk = sch.modal_state_checks(comp, dh, opts, st, rec.source, targets.patches, values=vals)
                        vbad = [k for k, _, c in vchk if not c.stable]
                        bad += vbad
                        lines.append(
                            f"the same under the model variant {vname}: "
                            + ("stable" if not vbad else f"NOT stable (states {', '.join(map(str, vbad))})")
                            + "; least room "
                            + (
                                "--"
                                if vbad
                                else f"{min(min(-c.drift_range[0] - d, c.drift_range[1] - d) for _, d, c in vchk):+.2%}"
                            )
                        )
                comp = replace(comp, stable=comp.stable and not bad, evidence=(*lines, *comp.evidence))
            memo[key] = (fixed, comp)
            say(
                f"  drift as a whole (temperature), {name}'s recommended fixed shunt over +/-{opts.drift:.0%}: "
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
        out[name] = memo[key]
    comps = [out[n][1] for n in targets.names]
    if any(c is None or c.option != "scheduled" for c in comps) or built is None or any(b is None for b in built):
        return {n: (*out[n], ()) for n in targets.names}
    # what is built is the compensated design at unit gain (its states scale the NIC gains): the same stage 5
    # as the fixed shunt (catalogue op-amp, standard values, trims, swing, every patch on the modal plate)
    # its checks cover what a state must hold, the design drift (the residual times C_LF / C_b, so that the
    # fixed-coupling criterion of stage 5 covers the whole patch's drift), not the whole range
    say(f"  the {comps[0].name} design as built (each state holds +/-{max(c.design_drift for c in comps):.2%}):")
    # (its tolerance Monte Carlo is the states' one, below; the model variants on one patch there too)
    cfg_states = replace(
        config,
        stability=replace(config.stability, drift=max(c.design_drift for c in comps)),
        hardware=replace(config.hardware, tolerance_draws=0, built_modal_variants=False),
    )
    cbuilt, cmodal, cmodal_v = build_stage(cfg_states, targets, rec, say, shunts=[c.nominal_shunt for c in comps])
    modal_ok = (cmodal is None or cmodal.stable) and all(c.stable for c in cmodal_v.values())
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
        table = sch.schedule_table(c, dh, {t.designator: t.target for t in b.trims}, opts.steps) if b.trims else ()
        result[name] = (fixed, c, table)
    return result


def _built_states(config: DesignConfig, comp, dh, report, b, i: int):
    """A scheduled compensation's states as built (``b``: the patch's built circuit): every state under every
    electromechanical model, every op-amp model and leak, and the tolerance Monte Carlo over states and models;
    a state that fails as built makes the result not stable."""
    from shuntcircuit.circuits.opamps import opamp_by_name
    from shuntcircuit.design import schedule as sch
    from shuntcircuit.design.parts import BomOptions
    from shuntcircuit.design.search import opamp_models
    from shuntcircuit.transducer.piezo import MODEL_VARIANTS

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
            bom_options=BomOptions(resistor_series=hw.resistor_series, capacitor_series=hw.capacitor_series),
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


def _cp_origin(config: DesignConfig, name: str) -> str:
    """``"measured"`` when the config gives the patch's blocked capacitance, else ``"model"``."""
    spec = next((p for p in config.patches if p.name == name), None)
    return "measured" if spec is not None and spec.C_blocked is not None else "model"


def _write_build_files(
    out_dir: Path, b, config: DesignConfig, Cp: float, modal, schedule=(), stem=None, valid: bool = True
) -> dict:
    """The netlist for building (``<stem>_build.cir``, ``stem`` default the patch name) and the bill of materials
    (``<stem>_bom.csv``); with a scheduled compensation (``schedule``: its code table) the code table
    (``<patch>_schedule.csv``) and its parts in the bill of materials. Keys: ``build``, ``bom``, ``schedule``,
    prefixed ``scheduled_`` for the scheduled design's (``stem`` given); ``valid`` False marks the netlist DO NOT
    BUILD whatever its own checks say (e.g. a schedule that is not safe)."""
    stem = b.name if stem is None else stem
    from shuntcircuit.design.bom import write_bom_csv
    from shuntcircuit.spice.writer import format_value, write_netlist

    ok = valid and b.stable and (modal is None or modal.stable) and not b.clips
    rng = "none" if b.check.drift_range is None else "({:+.2%}, {:+.2%})".format(*b.check.drift_range)
    mrng = "none" if modal is None or modal.drift_range is None else "({:+.2%}, {:+.2%})".format(*modal.drift_range)
    lo, hi = min(config.hardware.leak_values), max(config.hardware.leak_values)
    verdict = "STABLE AS BUILT" if ok else "NOT STABLE AS BUILT OR CLIPS - DO NOT BUILD"
    note = (
        f"For building: {verdict}. {b.part} +/-{b.supply:g} V, {config.hardware.resistor_series}/"
        f"{config.hardware.capacitor_series} values, R2 trimmed ({stem}_bom.csv); leak {lo:.3g}..{hi:.3g} ohm; "
        f"stable for Cp drift {rng} (one patch) and {mrng} (all patches, modal plate); {b.fraction:.0%} of Eq. (6)"
        + ("" if not schedule else " at unit gain")
        + ("" if b.headroom is None else f"; headroom {b.headroom.headroom:.2f} at {b.headroom.excitation.describe()}")
    )
    if len(note) > 300:  # the long form of the level: keep the header line within the writer's limit
        note = note.split("; headroom")[0] + (
            "" if b.headroom is None else f"; headroom {b.headroom.headroom:.2f} at the stated level"
        )
    if schedule:
        add = f"; scheduled compensation: NIC R2 per temperature state in {b.name}_schedule.csv (these are gain 1)"
        note += add if len(note) + len(add) <= 390 else f"; R2 per state: {b.name}_schedule.csv"
    sub = f"{stem}_build"
    files = {}
    model = {"opamp": "catalogue", "part": b.part}
    check = (
        f"shuntcircuit stability {sub}.cir --cp {format_value(Cp)} (Cp = {format_value(Cp)}F, the patch's "
        f"blocked capacitance on the plate, {_cp_origin(config, b.name)})"
    )
    if config.opamp.model_file is not None:
        from shuntcircuit._io import write_text_atomic
        from shuntcircuit.spice.reader import read_opamp_library

        lib = read_opamp_library(config.opamp.model_file, config.opamp.subckt)
        libname = f"opamp_{lib.subckt}.lib"
        files["opamp_library"] = Path(write_text_atomic(out_dir / libname, lib.text))
        model = {"opamp": "vendor", "part": lib}
        note += (
            f"; op-amps: the vendor model {lib.subckt} ({libname}, .include it first; checked with {b.part} figures)"
        )
        check = f"ngspice with {libname} included (the stability CLI reads the catalogue macro-model only)"
    path = write_netlist(
        b.built,
        out_dir / f"{sub}.cir",
        sub,
        form="tree",
        supply=b.supply,
        generator=netlist_generator(config),
        note=note,
        check=check,
        **model,
    )
    lines = tuple(b.bom)
    if schedule:
        from shuntcircuit._io import write_text_atomic
        from shuntcircuit.design.schedule import schedule_bom_lines, schedule_csv_text

        comp = config.compensation
        lines += schedule_bom_lines(
            schedule,
            sub,
            comp.sensor_error,
            comp.steps,
            table_file=f"{b.name}_schedule.csv",
            sensor=comp.sensor,
        )
        files["schedule"] = Path(
            write_text_atomic(out_dir / f"{b.name}_schedule.csv", schedule_csv_text(schedule, sub))
        )
    bom = write_bom_csv(lines, out_dir / f"{stem}_bom.csv")
    files = {"build": Path(path), "bom": Path(bom), **files}
    return files if stem == b.name else {("scheduled_" + k if k != "schedule" else k): p for k, p in files.items()}


def _compare_build_netlists(targets: Targets, built, files, say=None) -> list:
    """ngspice AC of each netlist for building (macro-model) against its built tree (single-pole model)."""
    from shuntcircuit.spice.runner import ac_impedance

    say = say or _quiet
    out: list = []
    m = targets.mask
    for b, fl in zip(built, files, strict=True):
        if b is None or "build" not in fl or "opamp_library" in fl:  # a vendor model needs its library included
            out.append(None)
            continue
        Zs = ac_impedance(fl["build"], f"SHUNT_{b.name}_build", targets.f[m])
        Zm = b.built.impedance(targets.f[m])
        out.append(float(np.max(np.abs(Zs - Zm) / np.abs(Zm))))
        say(
            f"  ngspice {b.name}_build ({b.part} macro-model) vs the built tree, fit band: max rel. error {out[-1]:.1e}"
        )
    return out


def compare_with_ngspice(targets: Targets, netlists, say=None) -> tuple[list[dict], list[dict]]:
    """Stage 6: AC sweep of every written netlist in ngspice against its symbolic model and the target.

    Parameters
    ----------
    targets : Targets
        The grid ``f`` (Hz), the fit band and the targets (ohm).
    netlists : sequence of dict
        Per patch, netlist key -> ``(path, subckt name, OnePort)``.
    say : callable, optional
        Called with one progress line per step; None is silent.

    Returns
    -------
    agreement : list of dict
        Per patch, netlist key -> max ``|Z_spice - Z_model| / |Z_model|`` on ``targets.f``.
    vs_target : list of dict
        Per patch, netlist key -> RMS ``|Z_spice - Z_target| / |Z_target|`` over the fit band.
    """
    from shuntcircuit.spice.runner import ac_impedance

    say = say or _quiet
    m = targets.mask
    agreement: list[dict] = [{} for _ in netlists]
    vs_target: list[dict] = [{} for _ in netlists]
    for i, name in enumerate(targets.names):
        for key, (path, subckt, oneport) in netlists[i].items():
            Zs = ac_impedance(path, subckt, targets.f)
            Zm = oneport.impedance(targets.f)
            agreement[i][key] = float(np.max(np.abs(Zs - Zm) / np.abs(Zm)))
            Zt = targets.Z_target[i][m]
            vs_target[i][key] = float(np.sqrt(np.mean(np.abs(Zs[m] - Zt) ** 2 / np.abs(Zt) ** 2)))
        if agreement[i]:
            say(
                f"  ngspice {name}: {len(agreement[i])} netlists, max |Z_spice - Z_model| / |Z_model| = "
                f"{max(agreement[i].values()):.1e}; RMS |Z_spice - Z_target| / |Z_target| over the band: "
                + ", ".join(f"{k} {x:.1%}" for k, x in vs_target[i].items())
            )
    return agreement, vs_target


def _quiet(_msg: str) -> None:
    return None


def _names_text(names) -> str:
    """Patch names for a message: ``"P1"``, ``"P1, P3"``, or a run of three or more in config order
    ``"P1-P6"``."""
    names = list(names)
    if len(names) >= 3:
        return f"{names[0]}-{names[-1]}"
    return ", ".join(names)


def _report_names(names, reports) -> list[str]:
    """Per report (each once, in order of first use): the names of the patches that share it."""
    out: list[str] = []
    seen: list = []
    for r in reports:
        if any(r is q for q in seen):
            continue
        seen.append(r)
        out.append(_names_text(n for n, q in zip(names, reports, strict=True) if q is r))
    return out


def edge_remarks(config: DesignConfig, targets: Targets) -> list[str]:
    """Patches closer to a plate edge than one bending wavelength at the fit band's lowest frequency.

    There the infinite-plate mobility (the paper's target, ``fit.target = "infinite"``) misses the
    reflections from the edge; ``fit.target = "ensemble"`` uses the finite plates.

    Parameters
    ----------
    config : DesignConfig
        Plate and ``fit.target``.
    targets : Targets
        From :func:`compute_targets` (patches and fit band, Hz).

    Returns
    -------
    list of str
        One remark per patch nearer than a wavelength (distance in mm and in wavelengths).

    Warns
    -----
    SuspectResultWarning
        Once per such patch, with the remark.
    """
    plate = config.plate
    f_lo = targets.band[0]
    lam = 2 * np.pi / float(plate.wavenumber(f_lo, damped=False))
    out = []
    for name, p in zip(targets.names, targets.patches, strict=True):
        g = p.geometry
        dist = min(g.x1, plate.Lx - g.x2, g.y1, plate.Ly - g.y2)
        if dist >= lam:
            continue
        text = (
            f"{name} is {dist * 1e3:.1f} mm from a plate edge, {dist / lam:.2f} bending wavelengths at the fit "
            f"band's lowest frequency {f_lo:.1f} Hz (wavelength {lam * 1e3:.0f} mm): "
            + (
                'the infinite-plate target is poor there (fit.target = "ensemble" uses the finite plates)'
                if config.fit.target == "infinite"
                else "the infinite-plate figures of merit (Eq. 6 fraction, efficiency) are poor there"
            )
        )
        warnings.warn(text, SuspectResultWarning, stacklevel=3)
        out.append(text)
    return out


_UNITS = {"R": "ohm", "L": "H", "C": "F"}


def fit_remarks(names, fits) -> list[str]:
    """Fitted elements the target does not determine (a degenerate fit: the element went towards an open
    or a short), per patch, with their values.

    Parameters
    ----------
    names : sequence of str
        Patch names.
    fits : sequence of FitResult
        One per patch (its ``undetermined``, ``tidied`` and ``values``).

    Returns
    -------
    list of str
        One remark per distinct degenerate fit, naming its patch(es) (``"P1-P6: ..."``).
    """
    groups: dict = {}  # identical remarks (identical patches) once, naming every patch
    for name, fit in zip(names, fits, strict=True):
        und = tuple(getattr(fit, "undetermined", ()) or ())
        if not und:
            continue
        values = fit.values
        tidied = set(getattr(fit, "tidied", ()) or ())
        parts = []
        for el in und:
            val = values.get(el)
            unit = _UNITS.get(el[:1], "")
            parts.append(
                (f"{el} = {val:.3g} {unit}".rstrip() if val is not None else el)
                + (" (tidied: moved back from its extreme value)" if el in tidied else "")
            )
        body = (
            f"degenerate Eq. (38) fit: the target does not determine {', '.join(parts)} "
            "(the element only tends to an open or a short; its value is arbitrary)"
        )
        groups.setdefault(body, []).append(name)
    return [f"{_names_text(who)}: {body}" for body, who in groups.items()]


LOW_FRACTION = 0.5  # below this fraction of the Eq. (6) reduction a design gets a remark on why


def low_fraction_remark(fraction: float, band, f_mof2: float, who: str = "the design") -> str | None:
    """Why a design reaches less than :data:`LOW_FRACTION` of the Eq. (6) reduction, or None.

    Parameters
    ----------
    fraction : float
        Band-averaged dB reduction over the Eq. (6) value (dimensionless).
    band : (float, float)
        Fit band, Hz.
    f_mof2 : float
        Frequency at modal overlap factor 2, Hz.
    who : str
        What the fraction belongs to (e.g. ``"P1-P6 recommended design"``).

    Returns
    -------
    str or None
        None at or above :data:`LOW_FRACTION` (or for a non-finite fraction).
    """
    if not np.isfinite(fraction) or fraction >= LOW_FRACTION:
        return None
    lo, hi = float(band[0]), float(band[1])
    head = f"{who} reaches {fraction:.0%}, below half of the Eq. (6) reduction"
    pos = (f_mof2 - lo) / (hi - lo)
    if pos >= 2 / 3:
        return (
            f"{head}: f(MOF = 2) = {f_mof2:.1f} Hz lies in the top third of the fit band {lo:.1f}-{hi:.0f} Hz, "
            "so most of the band is modal (not yet non-deterministic), where Eq. (6) and the target do not hold"
        )
    if hi / lo < 2:
        return (
            f"{head}: the fit band {lo:.1f}-{hi:.0f} Hz is narrow (less than an octave), so its average is "
            "dominated by the MOF = 2 end, where Eq. (6) asks for the most"
        )
    return head


def _fraction_remarks(targets: Targets, fitted, recommended) -> list[str]:
    """:func:`low_fraction_remark` per patch (recommended design, or the fit with none), grouped."""
    groups: dict = {}
    for name, fc, rc in zip(targets.names, fitted, recommended, strict=True):
        choice, what = (rc, "recommended design") if rc is not None else (fc, "Eq. (38) fit (no recommendation)")
        key = (what, choice.label, round(float(choice.fraction), 4))
        groups.setdefault(key, []).append(name)
    out = []
    for (what, label, frac), names in groups.items():
        text = low_fraction_remark(frac, targets.band, targets.f_mof2, f"{_names_text(names)} {what} ({label})")
        if text is not None:
            out.append(text)
    return out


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
    return f"{where}: drift range {format_drift_range(dr)}" + (f": {', '.join(bounds)}" if bounds else "")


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
        rec = recommend_shunts(config, targets, say)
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
    compensated = compensation_stage(config, targets, rec, say, built) if recommend else {}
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
        from shuntcircuit.design import bands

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


# ---------------------------------------------------------------------------------------------------------
BAND_POINTS = 600  # linear grid for band averages (as shuntcircuit.design.search), so both report the same numbers


def _choice(label, oneport, verdict, config: DesignConfig, targets: Targets, patch, Zt) -> ShuntChoice:
    from shuntcircuit.circuits.fitting import relative_error
    from shuntcircuit.transducer import target

    m = targets.mask
    rms = float(np.sqrt(np.mean(relative_error(oneport.impedance(targets.f[m]), Zt[m]) ** 2)))
    # band averages of power and dB on a linear grid: every hertz of the band counts the same
    plate = config.plate
    f = np.linspace(targets.band[0], targets.band[1], BAND_POINTS)
    em = targets.electromechanics[targets.patches.index(patch)]
    Ys = em.source_admittance(f, target.line_moment_mobility(plate, patch, f))
    eff = target.absorbed_power_efficiency(Ys, 1.0 / oneport.impedance(f))
    x = len(targets.patches) / (2 * np.pi * plate.modal_overlap(f))
    # an active shunt can feed power (eff < 0): clip before the log
    got = np.mean(10 * np.log10(np.maximum(1 + eff * x, 1e-6)))
    return ShuntChoice(label, oneport, verdict, rms, float(np.mean(eff)), float(got / np.mean(10 * np.log10(1 + x))))


def _drift_text(choice) -> str:
    if choice.as_built is None:
        return "(not checked)"
    if choice.as_built.drift_range is None:
        return "(none: not stable)"
    lo, hi = choice.as_built.drift_range
    return f"({lo:+.2%}, {hi:+.2%})"


def netlist_generator(config: DesignConfig) -> str:
    """The generator line of the design's netlist headers, ``shuntcircuit design (<config source>)``.

    The source (a path may hold any character) is made one line of printable ASCII, as netlist comments must
    be: non-ASCII characters become ``\\xXX``/``\\uXXXX`` escapes, control characters ``?``, and a long
    path keeps its last 300 characters.

    Parameters
    ----------
    config : DesignConfig
        Its ``source`` is named.

    Returns
    -------
    str
    """
    src = str(config.source).encode("ascii", "backslashreplace").decode("ascii")
    src = "".join(ch if 32 <= ord(ch) < 127 else "?" for ch in src)
    if len(src) > 300:
        src = "..." + src[-297:]
    return f"shuntcircuit design ({src})"


def _write_patch_netlists(
    out_dir: Path,
    name: str,
    fitted: ShuntChoice,
    rec: ShuntChoice | None,
    coupled_fitted,
    config: DesignConfig,
    Cp: float,
    modal=None,
) -> dict:
    """Write the fitted design (labelled when unstable) and the recommended one; each note ends with the
    patch's blocked capacitance and the command that checks the file on it.

    Returns key -> (path, subckt name, one-port)."""
    from shuntcircuit.spice.writer import format_value, write_netlist

    out = {}
    opamp = config.opamp.model
    gen = netlist_generator(config)
    ok = fitted.stable and coupled_fitted.stable
    status = (
        "STABLE"
        if ok
        else f"NOT STABLE (blocked loop: {fitted.verdict.status}, coupled plate: "
        f"{coupled_fitted.status}) - FOR STUDY ONLY, DO NOT BUILD"
    )
    jobs = [("fit", fitted, f"{name}_fit", f"Eq. (38) least-squares fit (paper method). Stability: {status}")]
    d = 100 * config.stability.required_drift
    if rec is not None:
        jobs.append(
            (
                "recommended",
                rec,
                name,
                f"Recommended stable design: {rec.label}; ideal op-amps, all patches on the coupled plate: stable at "
                f"Cp -{d:g}/0/+{d:g} %, leak {min(config.hardware.leak_values):.3g} ohm..none; as built (NICs, ideal "
                f"and single-pole op-amps A0 {config.opamp.A0:g}, GBW {config.opamp.GBW:g} Hz x/ "
                f"{config.stability.gbw_spread:g}, same leaks): stable for Cp drift {_drift_text(rec)} (one patch)"
                + (
                    ""
                    if modal is None or modal.drift_range is None
                    else f" and {'({:+.2%}, {:+.2%})'.format(*modal.drift_range)} (all patches, modal plate)"
                )
                + f"; blocked-loop max Re(s) {rec.realised_verdict.max_real:.4g} 1/s",
            )
        )
    for key, choice, sub, note in jobs:
        if len(note) > 390:  # a header line holds at most 400 characters: drop the least needed clause
            note = note.rsplit("; blocked-loop", 1)[0]
        for form in ("nic", "passive"):
            suffix = "" if form == "nic" else "_passive"
            kw = {"A0": config.opamp.A0, "GBW": config.opamp.GBW} if (form == "nic" and opamp == "single-pole") else {}
            path = write_netlist(
                choice.oneport,
                out_dir / f"{sub}{suffix}.cir",
                sub,
                form=form,
                opamp=opamp if form == "nic" else "ideal",
                generator=gen,
                note=note,
                check=f"shuntcircuit stability {sub}{suffix}.cir --cp {format_value(Cp)} (Cp = {format_value(Cp)}F, "
                f"the patch's blocked capacitance on the plate, {_cp_origin(config, name)})",
                **kw,
            )
            out[f"{key}_{form}"] = (path, f"SHUNT_{sub}", choice.oneport)
    return out
