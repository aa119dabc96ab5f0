"""The selection: every candidate family built and evaluated for one patch, ranked by the band-averaged
energy reduction relative to Eq. (6) among those stable with ideal op-amps on the coupled plate and as built
(:func:`recommend_design` -> :class:`DesignReport`). SI units. See ``docs/stable_designs.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from shuntcircuit.config import HardwareOptions, OpampOptions, SearchOptions, StabilityOptions
from shuntcircuit.design.candidates import (
    Candidate,
    _failed,
    _num,
    eq38_constrained_design,
    evaluate,
    parallel_nc_design,
    resistive_design,
    resonant_design,
    series_nc_design,
)
from shuntcircuit.design.host import GOAL, NC_MARGIN, HostModel, host_model
from shuntcircuit.design.robust import robust_design
from shuntcircuit.mechanics.plate import Plate
from shuntcircuit.stability.as_built import _leak_range_text
from shuntcircuit.stability.nyquist import format_drift_range


@dataclass(frozen=True)
class DesignReport:
    """One patch's search: candidates (stable and unstable), the best of them on that patch (``best``: not the
    job's recommendation, which is verified with every patch and as built) and the goal check.

    Attributes
    ----------
    candidates : tuple of Candidate
        Every candidate, in the order built.
    best : Candidate or None
        The best recommendable candidate on one patch; None when none is recommendable.
    host : HostModel
        The host the candidates were evaluated on.
    goal : float
        Fraction of the Eq. (6) reduction (dB, band-averaged) the recommended design should reach.
    variant_hosts : tuple of (str, HostModel)
        The hosts of the other model variants the candidates were also checked on.
    """

    candidates: tuple
    best: Candidate | None
    host: HostModel
    goal: float = GOAL
    variant_hosts: tuple = ()

    @property
    def goal_met(self) -> bool:
        """Whether the best design reaches :attr:`goal` of the Eq. (6) reduction.

        Returns
        -------
        bool
        """
        return self.best is not None and self.best.fraction >= self.goal

    def summary(self) -> str:
        """Plain-text table of the candidates and the recommendation (undefined figures of merit print as "--").

        Returns
        -------
        str
        """
        lines = [
            f"band {self.host.f[0]:.1f}-{self.host.f[-1]:.0f} Hz, N = {self.host.n_patches}, "
            f"Eq. (6) band-averaged {self.host.eq6_db:.3f} dB",
            f"{'design':<28} {'stable':>6} {'zeta_min':>9} {'max Re':>10} {'fit err':>8} {'eff':>6} "
            f"{'E0/Ec dB':>9} {'of Eq.6':>7} {'as built':>9} {'drift range (as built)':>23}",
        ]
        for c in self.candidates:
            if c.shunt is None:  # no design: its figures of merit do not exist (never printed as nan / inf)
                lines.append(f"{c.name:<28} {c.notes}")
                continue
            ab = c.as_built
            if ab is None:
                built, dr = ("not checked" if c.not_checked else "--"), "--"
            elif ab.status == "unconfirmed":
                built, dr = "undecided", "undecided"
            else:
                built, dr = ("yes" if ab.stable else "NO"), format_drift_range(ab.drift_range, percent=True)
            checked = not math.isnan(c.min_damping_ratio)  # NaN: the coupled-plate check could not run
            lines.append(
                f"{c.name:<28} {(('yes' if c.stable else 'NO') if checked else '--'):>6} "
                f"{_num(c.min_damping_ratio, '9.4f')} {_num(c.max_re, '10.4g')} {_num(c.fit_error, '8.3f')} "
                f"{_num(c.efficiency, '6.3f')} {_num(c.ratio_db, '9.3f')} {_num(100 * c.fraction, '6.1f')}% "
                f"{built:>9} {dr:>23}"
            )
            if c.not_checked:
                lines.append(f"{'':<28} not checked: {c.not_checked}")
        lines.append(
            "stable: coupled modal plate, ideal op-amps, Cp and Cp (1 +/- drift); as built: ideal and "
            "single-pole op-amps (GBW spread), argument principle over the whole drift interval"
        )
        if self.best is None:
            lines.append("no stable design found: nothing recommended")
        else:
            lines.append(
                f"best on one patch: {self.best.name} ({100 * self.best.fraction:.1f} % of the "
                f"Eq. (6) reduction; goal {100 * self.goal:.0f} %: "
                f"{'met' if self.goal_met else 'NOT met'})"
            )
        return "\n".join(lines)

    def to_dict(self) -> dict:
        """JSON-ready summary of the report.

        Returns
        -------
        dict
            ``candidates`` (:meth:`Candidate.to_dict`), ``ranking`` (the recommendable candidates' names, best
            first, the fallback families last: the search's order on one patch, not the job's recommendation,
            which is verified with every patch and as built), ``goal``, ``goal_met``, ``eq6_db`` (dB) and
            ``band_hz`` (Hz).
        """
        ranked = sorted((c for c in self.candidates if c.recommendable), key=lambda c: (c.fallback, -c.fraction))
        return {
            "candidates": [c.to_dict() for c in self.candidates],
            "ranking": [c.name for c in ranked],
            "goal": self.goal,
            "goal_met": self.goal_met,
            "eq6_db": self.host.eq6_db,
            "band_hz": [float(self.host.f[0]), float(self.host.f[-1])],
        }


def recommend_design(
    plate: Plate,
    patch,
    f_band=None,
    *,
    n_patches: int = 6,
    stability: StabilityOptions = StabilityOptions(),
    opamp: OpampOptions = OpampOptions(),
    search: SearchOptions = SearchOptions(),
    hardware: HardwareOptions = HardwareOptions(),
    extra: dict | None = None,
    eq38_start: dict | None = None,
    accept=None,
    modal_source=None,
    variants=(),
    modal_check=None,
    **host_kwargs,
) -> DesignReport:
    """Build, evaluate and rank stable shunt designs for ``patch`` on ``plate``.

    Parameters
    ----------
    plate : Plate
    patch : piezo.Patch (or footprint with ``Cp=``, ``gamma=`` in ``host_kwargs``)
    f_band : (f_lo, f_hi), Hz
        Default ``(f(MOF=2), 3000)``.
    n_patches : int
        N of Eq. (6) (the benchmark has six identical patches).
    stability, opamp, search, hardware : StabilityOptions, OpampOptions, SearchOptions, HardwareOptions
        What the designs must survive, the single-pole op-amp of the as-built checks and the "eq38-robust" search,
        the families and search settings, the leak range and DC path: as each dataclass documents its fields (the
        NC + R designs keep ``max(NC_MARGIN, drift_margin + 0.001)`` from their bounds).
    extra : dict, optional
        Further named one-ports to evaluate (e.g. a user's design).
    eq38_start : dict, optional
        Start values for the constrained Eq. (38) design (default: the unconstrained fit, if fitted).
    accept : callable, optional
        ``accept(shunt) -> bool``, an extra verdict on each "eq38-robust" design (e.g.
        :func:`modal_as_built_check` with all patches); None accepts the first.
    modal_source : PlateSourceMatrix, optional
        All patches on the modal plate: the "eq38-robust" search keeps its clearance there too.
    modal_check : callable, optional
        ``modal_check(shunt) -> bool``, that search's exact modal-plate verdict (:func:`robust_design`).
    variants : sequence of (str, dict, PlateSourceMatrix or None)
        Other electromechanical models a recommendable design must also hold on: name, the patch's ``Cp`` (F),
        ``gamma`` (N/V), ``stiffness`` (N/m) under it (:func:`host_model` keywords), all patches' modal source
        under it (or None); every as-built check runs on each, the "eq38-robust" search keeps its clearance on each.
    **host_kwargs
        Passed to :func:`host_model` (e.g. ``n_points``).

    Returns
    -------
    DesignReport
        The recommended design is the best :attr:`Candidate.recommendable` one; within one percentage point of
        the best, the one with the fewest elements.

    Raises
    ------
    ValueError
        On an invalid band or host parameters (:func:`host_model`).
    """
    include, rdc = search.include, hardware.dc_resistance
    host = host_model(plate, patch, f_band, n_patches=n_patches, **host_kwargs)
    vhosts = _variant_hosts(plate, patch, f_band, n_patches, host_kwargs, variants)
    judge = _Judge.of(host, vhosts, stability, opamp, search, hardware)
    start = eq38_start
    if start is None and "eq38-constrained" in include:  # a caller without the job's own fit
        start = _fitted_start(host)
    cp_floor = min([host.Cp] + [h.Cp for _, h, _ in vhosts])
    cands = _nc_candidates(judge, include, stability.drift_margin, rdc, cp_floor)
    if "eq38-constrained" in include:
        cands.append(_constrained_candidate(judge, start, search, rdc))
    if "eq38-robust" in include:
        req = _RobustRequest.of(stability, opamp, search, hardware, modal_source, vhosts, modal_check)
        cands.append(_robust_candidate(judge, req, search.clearance_steps, accept))
    for name, shunt in (extra or {}).items():
        cands.append(judge(name, shunt, "user design"))
    return DesignReport(tuple(cands), _recommended(cands), host, variant_hosts=judge.variants)


def with_fallbacks(
    report: DesignReport,
    *,
    stability: StabilityOptions = StabilityOptions(),
    opamp: OpampOptions = OpampOptions(),
    search: SearchOptions = SearchOptions(),
    hardware: HardwareOptions = HardwareOptions(),
) -> DesignReport:
    """``report`` with the fallback families' candidates added (the families of ``search.include`` among
    :data:`~shuntcircuit.config.FALLBACK_FAMILIES`; the resistor when none is listed), evaluated exactly as the
    others (:func:`evaluate` on the report's host and model variants: coupled plate, as built, every leak and
    drift): the resistor of the largest band-averaged share (:func:`resistive_design`) and the series R-L
    tuned to the band's lowest modes (:func:`resonant_design`). They rank after every other family.

    Parameters
    ----------
    report : DesignReport
        One patch's search (:func:`recommend_design`).
    stability, opamp, search, hardware : StabilityOptions, OpampOptions, SearchOptions, HardwareOptions
        As :func:`recommend_design`.

    Returns
    -------
    DesignReport
        Its candidates followed by the fallback ones; ``best`` the best active one when there is one, else the
        best fallback.
    """
    from shuntcircuit.config import FALLBACK_FAMILIES

    if any(c.fallback for c in report.candidates):
        return report
    vhosts = [(n, h, None) for n, h in report.variant_hosts]
    judge = _Judge.of(report.host, vhosts, stability, opamp, search, hardware)
    families = [k for k in FALLBACK_FAMILIES if k in search.include] or ["resistive"]
    cands = []
    for key in families:
        name = {"resistive": "resistive shunt (passive)", "series-rl": "resonant shunt (R-L)"}[key]
        try:
            if key == "resistive":
                shunt, notes = resistive_design(judge.host), "band-averaged optimum; no op-amp"
            else:
                shunt, notes = resonant_design(judge.host)
            c = judge(name, shunt, notes)
        except RuntimeError as exc:
            c = _failed(judge.host, name, str(exc))
        cands.append(replace(c, fallback=True))
    cands = [*report.candidates, *cands]
    return replace(report, candidates=tuple(cands), best=_recommended(cands))


def _variant_hosts(plate: Plate, patch, f_band, n_patches: int, host_kwargs: dict, variants) -> list:
    """``(name, HostModel, modal source)`` of each model variant: the host's keywords with the variant's values."""
    # the variant's Cp, gamma and stiffness replace the caller's; the grid settings stay
    base = {k: x for k, x in host_kwargs.items() if k not in ("Cp", "gamma", "stiffness")}
    return [
        (name, host_model(plate, patch, f_band, n_patches=n_patches, **base, **vals), ms) for name, vals, ms in variants
    ]


@dataclass(frozen=True)
class _Judge:
    """How every candidate of one search is evaluated (:func:`evaluate`): the host, the model variants' hosts,
    the drift and damping requirements, the coupled model's cut-off, the as-built keywords and the leaks."""

    host: HostModel
    variants: tuple
    drift: float
    zeta_min: float
    f_cut: float
    as_built: dict
    leak: tuple

    @classmethod
    def of(cls, host: HostModel, vhosts, stability, opamp, search, hardware) -> _Judge:
        """The evaluation of the search's options (``vhosts``: ``(name, host, modal source)`` per variant)."""
        as_built = {
            "A0": opamp.A0,
            "GBW": opamp.GBW,
            "spread": stability.gbw_spread,
            "margin": stability.drift_margin,
            "drift_model": stability.drift_model,
        }
        return cls(
            host,
            tuple((n, h) for n, h, _ in vhosts),
            stability.required_drift,
            search.zeta_min,
            search.verify_f_cut,
            as_built,
            hardware.leak_values,
        )

    def __call__(self, name: str, shunt, notes: str = "") -> Candidate:
        """The candidate ``name`` of ``shunt``, evaluated."""
        return evaluate(
            self.host,
            shunt,
            name,
            f_cut=self.f_cut,
            notes=notes,
            as_built=dict(self.as_built),
            leak=self.leak,
            variants=list(self.variants),
            drift=self.drift,
            zeta_min=self.zeta_min,
        )


def _fitted_start(host: HostModel) -> dict:
    """The unconstrained Eq. (38) fit on about 200 band points: the constrained search's start."""
    from shuntcircuit.circuits.fitting import default_cn, fit_eq38

    step = max(1, host.f.size // 200)
    return dict(fit_eq38(host.f[::step], host.Z_target[::step], default_cn(host.Cp)).values)


def _nc_candidates(judge: _Judge, include, margin: float, rdc: float, cp_floor: float) -> list:
    """The parallel and the series NC + R candidates asked for in ``include``, in that order; a family whose
    search fails is reported as not built. ``cp_floor``: the smallest blocked capacitance over the variants."""
    builders = {
        "parallel-nc": ("parallel NC + R", parallel_nc_design, "Behrens et al. 2003 family; bound: blocked Cp"),
        "series-nc": (
            "series NC + R",
            series_nc_design,
            f"bound: bonded low-frequency capacitance; DC path: net -{rdc:.3g} ohm across the patch",
        ),
    }
    out = []
    for key, (name, fn, notes) in builders.items():
        if key not in include:
            continue
        try:
            # the NC + R designs keep more than the drift margin from their bound (NC_MARGIN)
            nc = {"nc_margin": max(NC_MARGIN, margin + 0.001)}
            if key == "parallel-nc":
                nc["cp_floor"] = cp_floor
            if key == "series-nc":
                nc["dc_resistance"] = rdc
            out.append(judge(name, fn(judge.host, drift=judge.drift, zeta_min=judge.zeta_min, **nc), notes))
        except RuntimeError as exc:
            out.append(_failed(judge.host, name, str(exc)))
    return out


def _constrained_candidate(judge: _Judge, start: dict | None, search: SearchOptions, rdc: float) -> Candidate:
    """The pole-constrained Eq. (38) candidate from ``start`` (not built when its search finds none)."""
    name = "eq38 constrained"
    it = {} if search.max_nfev is None else {"max_nfev": int(search.max_nfev)}
    try:
        sh = eq38_constrained_design(
            judge.host,
            start,
            drift=judge.drift,
            zeta_min=judge.zeta_min,
            **it,
            continuation=search.eq38_continuation,
            dc_resistance=rdc,
        )
        return judge(name, sh, f"all five values free, poles constrained; DC path Rn = -{rdc:.3g} ohm")
    except RuntimeError as exc:
        return _failed(judge.host, name, str(exc))


@dataclass(frozen=True)
class _RobustRequest:
    """What every clearance of the "eq38-robust" search is asked (the keywords of :func:`robust_design`);
    ``opamp`` is ``(A0, GBW, spread)``, ``variants`` ``(name, host, modal source or None)``."""

    drift: float
    margin: float
    seed: int
    dc_resistance: float
    leak: tuple
    opamp: tuple
    modal_source: object
    variants: tuple
    modal_check: object

    @classmethod
    def of(cls, stability, opamp, search, hardware, modal_source, vhosts, modal_check) -> _RobustRequest:
        """The request of the search's options; the variants' modal sources only with the default's."""
        return cls(
            stability.required_drift,
            stability.drift_margin,
            search.seed,
            hardware.dc_resistance,
            hardware.leak_values,
            (opamp.A0, opamp.GBW, stability.gbw_spread),
            modal_source,
            tuple((n, h, ms if modal_source is not None else None) for n, h, ms in vhosts),
            modal_check,
        )

    def design(self, host: HostModel, clearance: float):
        """The robust design keeping ``clearance`` from the stability slab."""
        A0, GBW, spread = self.opamp
        return robust_design(
            host,
            drift=self.drift,
            margin=self.margin,
            seed=self.seed,
            clearance=clearance,
            modal_source=self.modal_source,
            dc_resistance=self.dc_resistance,
            leak=self.leak,
            variants=list(self.variants),
            modal_check=self.modal_check,
            A0=A0,
            GBW=GBW,
            spread=spread,
        )


@dataclass(frozen=True)
class _Unchecked:
    """A robust design (None: the search itself) that could not be checked, at which clearance and why."""

    shunt: object
    clearance: float
    reason: str


def _robust_candidate(judge: _Judge, req: _RobustRequest, steps, accept) -> Candidate:
    """The "eq38-robust" candidate: the first clearance whose design the caller accepts; else the first design
    that could not be checked (reported as such, never recommended), else not built with the reason."""
    name = "eq38 robust as built"
    found, unchecked, why = _clearance_loop(judge.host, req, steps, accept)
    if found is not None:
        sh, clr = found
        A0, GBW, spread = req.opamp
        return judge(
            name,
            sh,
            f"designed as built: stable for ideal and single-pole op-amps (A0 {A0:g}, GBW {GBW:g} Hz "
            f"x/ {spread:g}) over Cp +/-{req.drift:.0%} (exact drift range, infinite plate, clearance "
            f"{clr:g}), DC path Rn = -{req.dc_resistance:.3g} ohm, leak {_leak_range_text(req.leak)}"
            + ("" if accept is None else "; accepted by the caller's check")
            + ("" if unchecked is None else f"; clearance {unchecked.clearance:g} not checked: {unchecked.reason}"),
        )
    if unchecked is None:
        return _failed(judge.host, name, why)
    # reported as "not checked" (and never recommended), with the design when there is one: an error in a check
    # is not a reason to drop the candidate from the report
    if unchecked.shunt is None:
        return _failed(judge.host, name, unchecked.reason, kind="not checked")
    c = judge(
        name,
        unchecked.shunt,
        f"designed as built (clearance {unchecked.clearance:g}); not checked: {unchecked.reason}",
    )
    return replace(c, not_checked="; ".join(x for x in (c.not_checked, unchecked.reason) if x))


def _clearance_loop(host: HostModel, req: _RobustRequest, steps, accept) -> tuple:
    """The clearances ``drift_margin + step`` in turn: ``((shunt, clearance) or None, _Unchecked or None, why)``,
    the first design the caller accepts, the first that could not be checked and why none was accepted."""
    why, unchecked = "no clearance tried", None
    for step in steps:
        clr = req.margin + float(step)
        try:
            sh = req.design(host, clr)
        except RuntimeError as exc:  # a wider clearance cannot do better
            return None, unchecked, str(exc)
        except FloatingPointError as exc:  # a NaN in a verification: the search could not check its points
            return None, _Unchecked(None, clr, f"the search could not verify its designs: {exc}"), why
        try:
            ok = accept is None or accept(sh)
        except FloatingPointError as exc:  # the caller's check met a NaN: not a refusal; try a wider one
            if unchecked is None:
                unchecked = _Unchecked(sh, clr, f"the caller's check failed on a NaN: {exc}")
            continue
        if ok:
            return (sh, clr), unchecked, why
        why = f"the caller's check refused the designs up to clearance {clr:g}"
    return None, unchecked, why


def _recommended(cands) -> Candidate | None:
    """The best recommendable candidate, a fallback family's only when no other is; within one percentage point
    of the best, the one with the fewest elements (None when none is recommendable)."""
    ok = [c for c in cands if c.recommendable and c.shunt is not None]
    ok = [c for c in ok if not c.fallback] or ok  # a fallback family only when nothing else holds
    if not ok:
        return None
    top = max(c.fraction for c in ok)
    near = [c for c in ok if c.fraction >= top - 0.01]
    return min(near, key=lambda c: (len(c.shunt.elements()), -c.fraction))
