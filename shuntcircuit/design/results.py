"""The typed results of the design job: one :class:`PatchDesign` per patch inside one :class:`DesignResult`,
the per-patch :class:`ShuntChoice` with its evidence, and the warnings the job raises. SI units throughout.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from shuntcircuit.circuits.fitting import FitResult
from shuntcircuit.circuits.oneport import OnePort
from shuntcircuit.config import DesignConfig
from shuntcircuit.design.candidates import Candidate
from shuntcircuit.design.hardware import BuiltShunt
from shuntcircuit.design.selection import DesignReport
from shuntcircuit.stability.as_built import AsBuiltCheck
from shuntcircuit.stability.assess import Verdict
from shuntcircuit.stability.nyquist_matrix import DecayMarginResult, PlateSourceMatrix
from shuntcircuit.transducer.piezo import Patch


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
    candidate : Candidate or None
        The search's candidate this choice is (None for the paper-style fit).
    """

    label: str
    oneport: OnePort
    verdict: Verdict
    rms_relative_error: float
    efficiency: float
    fraction: float
    realised: OnePort | None = None  # the NIC realisation with the single-pole op-amp model (config opamp)
    realised_verdict: Verdict | None = None  # blocked loop of ``realised`` on the patch
    as_built: AsBuiltCheck | None = None  # argument principle, op-amp models, drift range
    candidate: Candidate | None = None  # the search's candidate it came from (its model-variant checks)

    @property
    def stable(self) -> bool:
        """Whether the blocked-loop :attr:`verdict` is stable.

        Returns
        -------
        bool
        """
        return bool(self.verdict.stable)


@dataclass(frozen=True)
class ImpactCheck:
    """A knock on the plate with the netlists for building on all patches (whole-system deck in ngspice). SI units.

    Attributes
    ----------
    impulse, duration : float
        The stated half-sine pulse: impulse (N s) and duration (s).
    point : (float, float)
        Where it strikes, m.
    open_circuit_voltage : float
        This patch's largest open-circuit voltage under the stated pulse, V (all ports open; the hot plug's
        voltage).
    stated : ImpactRun or None
        The netlists for building under the stated pulse (:func:`shuntcircuit.spice.system.impact_transient`).
    largest : float
        The largest impulse shown to recover, N s (bisection, :func:`shuntcircuit.spice.system.impact_threshold`).
    bracket : tuple
        (recovered, not recovered) impulses, N s (None for a side not seen).
    recovery_time : float
        Back in normal operation after the largest recovered impulse, s.
    undecided : float or None
        The smallest impulse whose run ngspice did not finish or that was still switching at its end, N s.
    f_modes : float
        Plate modes kept in the deck up to this frequency (the others lumped into residual modes), Hz.
    """

    impulse: float
    duration: float
    point: tuple
    open_circuit_voltage: float
    stated: object = None
    largest: float = math.nan
    bracket: tuple = (None, None)
    recovery_time: float = math.nan
    f_modes: float = math.nan
    undecided: float | None = None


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
    texts : dict
        Netlist key (as :attr:`netlists` and :attr:`build_files`) -> the SPICE text of that file.
    hot_plug : tuple of HotPlug
        The netlist for building in an ngspice hot plug of the patch charged to its open-circuit voltage under the
        stated impact (:attr:`impact`; the op-amps' supply voltage when that was not run), with no leak and with
        the smallest leak of the range (:func:`shuntcircuit.spice.checks.hot_plug_transient`; empty when not run).
    impact : ImpactCheck or None
        The stated knock on the plate and the largest one the netlists for building recover from.
    """

    name: str
    patch: Patch
    Cp: float
    Z_target: np.ndarray
    fit: FitResult
    fitted: ShuntChoice
    recommended: ShuntChoice | None
    report: DesignReport | None = None  # all candidates of the search, if searched
    netlists: dict = field(default_factory=dict)
    spice_vs_model: dict = field(default_factory=dict)  # key -> max |Z_spice - Z_model| / |Z_model|
    spice_vs_target: dict = field(default_factory=dict)  # key -> RMS |Z_spice - Z_target| / |Z_target|, fit band
    built: BuiltShunt | None = None
    build_files: dict = field(default_factory=dict)
    spice_build_vs_model: float | None = None
    texts: dict = field(default_factory=dict, repr=False)
    hot_plug: tuple = ()
    impact: ImpactCheck | None = None

    def netlist_text(self, key: str = "recommended") -> str:
        """The SPICE text of one of the patch's netlists.

        Parameters
        ----------
        key : str
            ``"recommended"`` (ideal op-amps, NIC form), ``"recommended_passive"``, ``"fit"``, ``"fit_passive"``,
            ``"build"`` (catalogue op-amp, standard values, trims set), or any key of :attr:`texts`.

        Returns
        -------
        str

        Raises
        ------
        KeyError
            Naming the keys this patch has.
        """
        full = {"recommended": "recommended_nic", "fit": "fit_nic"}.get(key, key)
        if full not in self.texts:
            raise KeyError(f"patch {self.name} has no netlist {key!r}; it has {sorted(self.texts)}")
        return self.texts[full]


@dataclass(frozen=True)
class PatchGroup:
    """Patches with the same design (the same fit, recommended shunt and blocked capacitance): the report
    names them once, e.g. ``"P1-P6"``.

    Attributes
    ----------
    patches : tuple of PatchDesign
        In config order.
    """

    patches: tuple[PatchDesign, ...]

    @property
    def names(self) -> str:
        """The patches' names as the report writes them (``"P1-P6"``)."""
        return _names_text(p.name for p in self.patches)

    @property
    def recommended(self) -> ShuntChoice | None:
        """The group's recommended shunt (None when no design passed)."""
        return self.patches[0].recommended

    @property
    def first(self) -> PatchDesign:
        """The group's first patch (its evidence stands for the group)."""
        return self.patches[0]


@dataclass(frozen=True)
class DesignResult:
    """Everything :func:`~shuntcircuit.design.job.design` found; :mod:`shuntcircuit.design.report` makes the
    tables, JSON and figures.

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
    rejected : tuple of Rejection
        Candidates that were not recommended, and the check that rejected each.
    modal_recommended : AsBuiltCheck or None
        As-built check of the recommended set with all patches on the modal plate.
    drifts : tuple of float
        Relative ``Cp`` drifts of :attr:`coupled_recommended` (dimensionless).
    decay_recommended : DecayMarginResult or None
        Decay-rate margin of the recommended set as built on the modal plate (nominal values).
    remarks : tuple of Remark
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
    coupled_fitted: Verdict | None
    coupled_recommended: tuple = ()  # verdicts of all patches on the plate at Cp (1 + d), d in drifts
    timings: dict = field(default_factory=dict)
    netlist_dir: Path | None = None
    rejected: tuple[Rejection, ...] = ()  # designs not recommended, and the check that rejected each
    modal_recommended: AsBuiltCheck | None = None  # all patches on the modal plate, as built
    drifts: tuple = (0.0, -0.05, 0.05)  # the relative Cp drifts of coupled_recommended (config [stability] drift)
    decay_recommended: DecayMarginResult | None = (
        None  # stability.nyquist_matrix.DecayMarginResult: as built, modal plate, nominal
    )
    remarks: tuple[Remark, ...] = ()  # why a result is suspect (edge proximity, degenerate fit, low fraction)
    cpu_timings: dict = field(default_factory=dict)  # CPU seconds of this process per stage (as ``timings``)
    built: tuple = ()  # hardware.BuiltShunt per patch: the circuit as built (part, standard values, trims, BOM)
    variants: dict = field(default_factory=dict)  # model variant -> (values, AsBuiltCheck), first patch
    modal_variants: dict = field(default_factory=dict)  # model variant -> AsBuiltCheck, all patches, modal plate
    built_modal_variants: dict = field(default_factory=dict)  # the same for the built circuits
    compensation: dict = field(default_factory=dict)  # patch -> (fixed, compensated) CompensationResult
    band_averages: dict = field(default_factory=dict)  # patch -> bands.BandAverages of its recommended shunt
    built_modal: AsBuiltCheck | None = None  # all built shunts on the modal plate
    built_whole_patch: dict = field(default_factory=dict)  # whole-patch drift at the range ends -> AsBuiltCheck
    decay_variants: dict = field(default_factory=dict)  # model variant -> DecayMarginResult (as decay_recommended)
    targets: Targets | None = field(default=None, repr=False)  # stage 1, for stages run after the job
    recommendation: Recommendation | None = field(default=None, repr=False)  # stage 4 (its modal sources)

    @property
    def groups(self) -> tuple[PatchGroup, ...]:
        """The patches grouped by design (same fit, recommended shunt and blocked capacitance), in config order.

        Returns
        -------
        tuple of PatchGroup
        """
        out: dict = {}
        for p in self.patches:
            rec = None if p.recommended is None else repr(p.recommended.oneport)
            key = (repr(p.fit.oneport), rec, round(p.Cp, 15))
            out.setdefault(key, []).append(p)
        return tuple(PatchGroup(tuple(v)) for v in out.values())

    def write(self, out_dir, netlist_dir=None, figures: bool = False) -> dict:
        """Write ``summary.txt`` and ``summary.json`` to ``out_dir`` and every patch's netlists (and files for
        building) to ``netlist_dir/<design name>/`` (default ``out_dir/netlists``); atomic writes.

        Parameters
        ----------
        out_dir : path
        netlist_dir : path, optional
        figures : bool
            Also draw the PNG figures (matplotlib).

        Returns
        -------
        dict
            Name -> path of every file written.
        """
        from shuntcircuit._io import write_text_atomic
        from shuntcircuit.design import report

        root = Path(netlist_dir if netlist_dir is not None else Path(out_dir) / "netlists") / self.config.name
        root.mkdir(parents=True, exist_ok=True)
        written = {}
        for p in self.patches:
            for key, src in {**p.netlists, **p.build_files}.items():
                text = p.texts.get(key)
                if text is None and self.netlist_dir is not None and Path(src).exists():
                    text = Path(src).read_text()
                if text is not None:
                    written[f"{p.name}:{key}"] = write_text_atomic(root / Path(src).name, text)
        result = replace(self, netlist_dir=root)
        figs = report.write_figures(result, out_dir) if figures else {}
        written.update(figs)
        written.update(report.write_summary(result, out_dir, files=list(figs.values())))
        return written

    @property
    def fit_mask(self) -> np.ndarray:
        """Points of :attr:`f` inside the fit band.

        Returns
        -------
        numpy.ndarray of bool
        """
        return (self.f >= self.fit_band[0]) & (self.f <= self.fit_band[1])


#: the checks that can reject a design, as :attr:`Rejection.check` names them
REJECTION_CHECKS = {
    "not built": "the family's search found no design",
    "not checked": "a check the recommendation needs could not run or decide",
    "ideal op-amps": "not stable with ideal op-amps on the coupled plate over the drift and leak range",
    "as built, one patch": "as built (op-amp models, GBW spread) not stable over the whole drift interval",
    "all patches": "the set failed with every patch on the plate",
    "modal acceptance": "the all-patches modal-plate check refused the shared search's designs",
    "built circuit": "the circuit as built (catalogue op-amp, standard values, trims) failed or clips",
}


@dataclass(frozen=True)
class Rejection:
    """A design that is not recommended, as data: whose search or set, which design, the check that rejected it
    (a key of :data:`REJECTION_CHECKS`), the figures that decided and the detail in words.

    Attributes
    ----------
    patches : tuple of str
        The patches whose search or set it was.
    design : str
        The candidate's name (``" / "``-joined for a set of different designs).
    check : str
        A key of :data:`REJECTION_CHECKS`.
    detail : str
        What failed, in words (a drift range in percent, a growth rate in 1/s).
    fraction : float
        The design's share of the Eq. (6) reduction (NaN when it has none).
    drift_range : (float, float) or None
        The relative Cp drift range it does hold, where that decided.
    growth : float or None
        The largest closed-loop real part (1/s) of a growing mode, where that decided.
    growth_hz : float or None
        That pole's frequency ``|Im s| / 2 pi`` (Hz), where known.
    remedy : str
        What would let it pass (:func:`~shuntcircuit.design.remedies.remedy`); empty when not known.
    """

    patches: tuple[str, ...]
    design: str
    check: str
    detail: str = ""
    fraction: float = math.nan
    drift_range: tuple[float, float] | None = None
    growth: float | None = None
    remedy: str = ""
    growth_hz: float | None = None

    def __post_init__(self):
        if self.check not in REJECTION_CHECKS:
            raise ValueError(f"check must be one of {sorted(REJECTION_CHECKS)}; got {self.check!r}")
        object.__setattr__(self, "patches", tuple(self.patches))

    @property
    def check_text(self) -> str:
        """What the check requires, in words (:data:`REJECTION_CHECKS`)."""
        return REJECTION_CHECKS[self.check]

    @property
    def who(self) -> str:
        """The patches as the report names them (``"P1-P6"``)."""
        return _names_text(self.patches)

    def to_dict(self) -> dict:
        """JSON-ready fields (NaN as None)."""
        return {
            "patches": list(self.patches),
            "design": self.design,
            "check": self.check,
            "detail": self.detail,
            "fraction": None if math.isnan(self.fraction) else self.fraction,
            "drift_range": None if self.drift_range is None else list(self.drift_range),
            "growth_per_s": self.growth,
            "growth_hz": self.growth_hz,
            "what_would_change_it": self.remedy or None,
        }


#: what makes a result suspect, as :attr:`Remark.kind` names it
REMARK_KINDS = ("near an edge", "degenerate fit", "low fraction")


@dataclass(frozen=True)
class Remark:
    """Why a result is suspect, as data: whose, which kind (:data:`REMARK_KINDS`), the figure that decided it and
    the detail in words.

    Attributes
    ----------
    patches : tuple of str
    kind : str
    detail : str
    value : float
        The deciding figure: the distance to the edge in bending wavelengths, the fraction of the Eq. (6)
        reduction; NaN for a degenerate fit.
    """

    patches: tuple[str, ...]
    kind: str
    detail: str
    value: float = math.nan

    def __post_init__(self):
        if self.kind not in REMARK_KINDS:
            raise ValueError(f"kind must be one of {REMARK_KINDS}; got {self.kind!r}")
        object.__setattr__(self, "patches", tuple(self.patches))

    @property
    def text(self) -> str:
        """The remark as the report writes it: ``"P1-P6: <detail>"``."""
        return f"{_names_text(self.patches)}: {self.detail}"

    def to_dict(self) -> dict:
        """JSON-ready fields (NaN as None), with the rendered ``text``."""
        value = None if math.isnan(self.value) else self.value
        return {"patches": list(self.patches), "kind": self.kind, "value": value, "text": self.text}


@dataclass(frozen=True)
class BuiltSet:
    """Stage 5: every patch's shunt as built (:class:`~shuntcircuit.design.hardware.BuiltShunt`) and the
    all-patches checks of the built circuits on the modal plate (default model and every other variant).

    Attributes
    ----------
    shunts : tuple of BuiltShunt
        One per patch.
    modal : AsBuiltCheck or None
        All built shunts on the modal plate (None without a modal source).
    modal_variants : dict
        Model variant name -> the same check under it.
    whole_patch : dict
        Whole-patch drift ``delta`` (``C_b`` and ``gamma^2`` by ``1 + delta``) at each end of the required range ->
        all built shunts on the modal plate there (nominal op-amp, every leak;
        :func:`~shuntcircuit.design.built_checks.whole_patch_checks`). Reported beside the C_b-drift verdicts, not
        part of :attr:`modal_ok`.
    """

    shunts: tuple[BuiltShunt, ...]
    modal: AsBuiltCheck | None = None
    modal_variants: dict = field(default_factory=dict)
    whole_patch: dict = field(default_factory=dict)

    @property
    def modal_ok(self) -> bool:
        """The all-patches checks pass (default model and every variant that was checked)."""
        return (self.modal is None or self.modal.stable) and all(c.stable for c in self.modal_variants.values())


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
    rejected : tuple of Rejection
        Rejected candidates and why.
    modal_variants : dict
        Model variant name -> the ``modal`` check under it (each variant's own blocked capacitances).
    decay_variants : dict
        Model variant name -> the ``decay`` margin under it.
    """

    recommended: tuple
    reports: tuple
    coupled: tuple = ()
    modal: AsBuiltCheck | None = None
    decay: DecayMarginResult | None = None
    drifts: tuple = ()
    rejected: tuple[Rejection, ...] = ()
    source: PlateSourceMatrix | None = None  # the modal plate's source matrix of all patches (as the checks used it)
    variant_sources: dict = field(default_factory=dict)  # the same under every other model variant (its basis)
    modal_variants: dict = field(default_factory=dict)
    decay_variants: dict = field(default_factory=dict)
    built: BuiltSet | None = None  # the recommended set as built (stage 5, inside the decision)


def _quiet(_msg: str) -> None:
    return None


def _names_text(names) -> str:
    """Patch names for a message: ``"P1"``, ``"P1, P3"``, or a run of three or more in config order
    ``"P1-P6"``."""
    names = list(names)
    if len(names) >= 3:
        return f"{names[0]}-{names[-1]}"
    return ", ".join(names)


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
        The other electromechanical models every check must hold across: name and one Electromechanics per
        patch; empty when ``stability.model_variants`` is off. Without identified patches the
        :data:`~shuntcircuit.transducer.piezo.MODEL_VARIANTS` after the default, each calibrated to the
        measured capacitances; with them, the identified patches at ``gamma (1 +/- u_gamma)`` (K along the
        fit's gamma-K regression) and, when some patches are not identified, the model variants of those.
    identified : tuple of (IdentifiedPatch or None)
        Per patch, what was identified from its measured admittance (None: the model's); empty when no patch
        names one.
    """

    f: np.ndarray
    f_mof2: float
    band: tuple[float, float]
    names: tuple[str, ...]
    patches: tuple
    electromechanics: tuple
    Z_target: tuple[np.ndarray, ...]
    variants: tuple = ()
    identified: tuple = ()

    @property
    def nominal_name(self) -> str:
        """The name of the nominal electromechanics: the default model variant, ``"identified"`` when every
        patch was identified, ``"identified + <default>"`` when some were."""
        from shuntcircuit.transducer.piezo import MODEL_VARIANTS

        ident = [x is not None for x in self.identified]
        if not any(ident):
            return MODEL_VARIANTS[0][0]
        return "identified" if all(ident) else f"identified + {MODEL_VARIANTS[0][0]}"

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


@dataclass(frozen=True, eq=False)
class IdentifiedPatch:
    """One patch identified from its measured admittance (:func:`shuntcircuit.design.targets.identify_patches`):
    the plate-model fit, the electromechanics the job designs with and the uncertainty its checks hold.

    Attributes
    ----------
    name : str
        The patch.
    file : str
        The measurement file read.
    fit : shuntcircuit.measurement.identify.PlateFit
        The fit (infinite-plate mobility): values, ``stderr``, ``covariance``, ``variant_chi2``, ``closest_variant``.
    cb_uncertainty : float
        Relative uncertainty of ``C_b`` the checks hold: ``max(k stderr_rel(C_b), floor)`` (dimensionless).
    gamma_uncertainty : float
        Relative uncertainty of ``gamma`` the checks hold: ``max(k stderr_rel(gamma), floor)`` (dimensionless).
    k_per_gamma : float
        ``cov(gamma, K) / var(gamma)`` of the fit, (N/m)/(N/V): how far ``K`` moves with ``gamma`` in the checks.
    band : (float, float)
        Frequencies fitted, Hz.
    preprocessing : tuple of str
        The pre-processing steps applied.
    dropped : int
        Invalid points dropped.
    temperature : float or None
        The patch temperature during the measurement, degC.
    to_design_temperature : tuple of float or None
        With a stated temperature: the factors on ``(C_b, gamma, K)`` that take the identified patch to the design
        temperature (the temperature model's ``T_ref``), applied in :attr:`electromechanics`; None: used as
        measured.
    """

    name: str
    file: str
    fit: object
    cb_uncertainty: float
    gamma_uncertainty: float
    k_per_gamma: float
    band: tuple[float, float]
    preprocessing: tuple = ()
    dropped: int = 0
    temperature: float | None = None
    to_design_temperature: tuple | None = None

    @property
    def electromechanics(self):
        """The identified :class:`~shuntcircuit.transducer.piezo.Electromechanics` (``C_b``, ``gamma``, ``K``), at the
        design temperature when the measurement states its own."""
        em = replace(self.fit.electromechanics(), model=f"identified from {Path(self.file).name}")
        if self.to_design_temperature is None:
            return em
        rc, rg, rk = self.to_design_temperature
        return replace(
            em,
            capacitance_blocked=em.capacitance_blocked * rc,
            gamma=em.gamma * rg,
            stiffness=em.stiffness * rk,
            model=f"{em.model} at {self.temperature:g} degC, taken to the design temperature",
        )

    def spread(self, sign: int):
        """The electromechanics at ``gamma (1 + sign u_gamma)``, ``K`` moved along the fit's gamma-K regression
        (clipped at 0), ``C_b`` unchanged (its uncertainty widens the drift instead).

        Parameters
        ----------
        sign : {+1, -1}

        Returns
        -------
        Electromechanics
        """
        em = self.electromechanics
        dg = sign * self.gamma_uncertainty * em.gamma
        return replace(
            em,
            gamma=em.gamma + dg,
            stiffness=max(0.0, em.stiffness + self.k_per_gamma * dg),
            model=f"{em.model}, gamma {sign * self.gamma_uncertainty:+.1%}",
        )

    def as_dict(self) -> dict:
        """JSON-ready (SI): the identified values with their standard uncertainties, what the checks hold, the
        closest model variant and the fit's figures."""
        fd = self.fit.as_dict()
        keep = ("C_b", "C_b_stderr", "tan_delta", "tan_delta_stderr", "gamma", "gamma_stderr", "K", "K_stderr")
        return {
            "file": self.file,
            **{k: fd[k] for k in keep},
            "checks_hold": {
                "C_b_relative": self.cb_uncertainty,
                "gamma_relative": self.gamma_uncertainty,
                "K_per_gamma": self.k_per_gamma,
            },
            "closest_variant": fd["closest_variant"],
            "variant_chi2": fd["variant_chi2"],
            "chi2_reduced": fd["chi2_reduced"],
            "rms_relative_residual": fd["rms_relative_residual"],
            "uncertainty": fd["uncertainty"],
            "n_points": fd["n_points"],
            "band_Hz": list(self.band),
            "dropped_points": self.dropped,
            "preprocessing": list(self.preprocessing),
            "temperature_degC": self.temperature,
            "to_design_temperature": None
            if self.to_design_temperature is None
            else dict(zip(("C_b", "gamma", "K"), self.to_design_temperature, strict=True)),
            "mobility": "infinite plate",
            "covariance": fd["covariance"],
            "parameters": fd["parameters"],
        }


def _values(ems, scale: float = 1.0) -> dict:
    return {
        "Cp": [em.capacitance_blocked * scale for em in ems],
        "gamma": [em.gamma for em in ems],
        "stiffness": [em.stiffness for em in ems],
    }
