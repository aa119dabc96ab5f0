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
    series_nc_design,
)
from shuntcircuit.design.host import GOAL, NC_MARGIN, HostModel, host_model
from shuntcircuit.design.robust import robust_design
from shuntcircuit.mechanics.plate import Plate
from shuntcircuit.stability.as_built import _leak_range_text
from shuntcircuit.stability.nyquist import format_drift_range


@dataclass(frozen=True)
class DesignReport:
    """Candidates (stable and unstable), the recommended one (best stable, or None) and the goal check.

    Attributes
    ----------
    candidates : tuple of Candidate
        Every candidate, in the order built.
    recommended : Candidate or None
        The recommended candidate; None when none is recommendable.
    host : HostModel
        The host the candidates were evaluated on.
    goal : float
        Fraction of the Eq. (6) reduction (dB, band-averaged) the recommended design should reach.
    variant_hosts : tuple of (str, HostModel)
        The hosts of the other model variants the candidates were also checked on.
    """

    candidates: tuple
    recommended: Candidate | None
    host: HostModel
    goal: float = GOAL
    variant_hosts: tuple = ()

    @property
    def goal_met(self) -> bool:
        """Whether a design is recommended and reaches :attr:`goal` of the Eq. (6) reduction.

        Returns
        -------
        bool
        """
        return self.recommended is not None and self.recommended.fraction >= self.goal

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
        if self.recommended is None:
            lines.append("no stable design found: nothing recommended")
        else:
            lines.append(
                f"recommended: {self.recommended.name} ({100 * self.recommended.fraction:.1f} % of the "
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
            first: the search's order on one patch, not the job's recommendation, which is verified with every
            patch and as built), ``goal``, ``goal_met``, ``eq6_db`` (dB) and ``band_hz`` (Hz).
        """
        ranked = sorted((c for c in self.candidates if c.recommendable), key=lambda c: -c.fraction)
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
    stability : StabilityOptions
        What the design must survive: the relative ``drift`` of ``Cp``, the op-amps' ``gbw_spread`` and the
        ``drift_margin`` every as-built check must cover beyond ``drift`` (the NC + R designs keep
        ``max(NC_MARGIN, drift_margin + 0.001)`` from their bounds).
    opamp : OpampOptions
        Single-pole op-amp (``A0``, ``GBW`` in Hz) of the as-built checks and of the "eq38-robust" search;
        its GBW is spread by ``stability.gbw_spread`` either way.
    search : SearchOptions
        Which candidates to build and how (damping requirement, verdict cut-off, iteration limits, drift
        continuation, seed, clearance steps).
    hardware : HardwareOptions
        The leakage range every check runs over and the DC path (``dc_resistance``) given to the shunts
        whose net DC capacitance is negative (series NC + R, Eq. 38).
    extra : dict, optional
        Further named one-ports to evaluate (e.g. a user's design).
    eq38_start : dict, optional
        Start values for the constrained Eq. (38) design (default: the unconstrained fit, if fitted).
    accept : callable, optional
        ``accept(shunt) -> bool``, an extra verdict on each "eq38-robust" design (e.g.
        :func:`modal_as_built_check` with all patches); None accepts the first.
    modal_source : PlateSourceMatrix, optional
        All patches on the modal plate, each to carry the design: the "eq38-robust" search keeps its clearance
        there too (:func:`robust_design`).
    variants : sequence of (str, dict, PlateSourceMatrix or None)
        Other electromechanical models of the patch a recommendable design must also hold on: name, the
        patch's ``Cp`` (F), ``gamma`` (N/V) and ``stiffness`` (N/m) under it (keywords of :func:`host_model`),
        and the modal source matrix of all patches under it (or None). Every candidate's as-built check runs on
        each; the "eq38-robust" search keeps its clearance on each.
    modal_check : callable, optional
        ``modal_check(shunt) -> bool``, the exact modal-plate verdict the "eq38-robust" search uses (see
        :func:`robust_design`), e.g. the memoised check behind ``accept``.
    **host_kwargs
        Passed to :func:`host_model` (e.g. ``n_points``).

    Returns
    -------
    DesignReport
        The recommended design is the best :attr:`Candidate.recommendable` one (stable with ideal op-amps
        on the coupled plate and as built for every op-amp model over the whole drift interval); within one
        percentage point of the best, the one with the fewest elements.

    Raises
    ------
    ValueError
        On an invalid band or host parameters (:func:`host_model`).
    """
    drift, margin, seed = stability.required_drift, stability.drift_margin, search.seed
    A0, GBW, spread = opamp.A0, opamp.GBW, stability.gbw_spread
    zeta_min, verify_f_cut, include = search.zeta_min, search.verify_f_cut, search.include
    max_nfev, eq38_continuation, clearance_steps = search.max_nfev, search.eq38_continuation, search.clearance_steps
    host = host_model(plate, patch, f_band, n_patches=n_patches, **host_kwargs)
    base = {k: x for k, x in host_kwargs.items() if k not in ("Cp", "gamma", "stiffness")}
    vhosts = [
        (name, host_model(plate, patch, f_band, n_patches=n_patches, **base, **vals), ms) for name, vals, ms in variants
    ]
    kw = {"drift": drift, "zeta_min": zeta_min}
    opamp = {"A0": A0, "GBW": GBW, "spread": spread}
    it = {} if max_nfev is None else {"max_nfev": int(max_nfev)}
    leak, rdc = hardware.leak_values, hardware.dc_resistance
    cands = []

    def add(name, shunt, notes=""):
        cands.append(
            evaluate(
                host,
                shunt,
                name,
                f_cut=verify_f_cut,
                notes=notes,
                as_built={**opamp, "margin": margin},
                leak=leak,
                variants=[(n, h) for n, h, _ in vhosts],
                **kw,
            )
        )

    start = eq38_start
    if start is None and "eq38-constrained" in include:  # a caller without the job's own fit
        from shuntcircuit.circuits.fitting import default_cn, fit_eq38

        step = max(1, host.f.size // 200)
        start = dict(fit_eq38(host.f[::step], host.Z_target[::step], default_cn(host.Cp)).values)
    builders = {
        "parallel-nc": ("parallel NC + R", parallel_nc_design, "Behrens et al. 2003 family; bound: blocked Cp"),
        "series-nc": (
            "series NC + R",
            series_nc_design,
            f"bound: bonded low-frequency capacitance; DC path: net -{rdc:.3g} ohm across the patch",
        ),
    }
    for key, (name, fn, notes) in builders.items():
        if key in include:
            try:
                nc = {"nc_margin": max(NC_MARGIN, margin + 0.001)}
                if key == "parallel-nc":
                    nc["cp_floor"] = min([host.Cp] + [h.Cp for _, h, _ in vhosts])
                if key == "series-nc":
                    nc["dc_resistance"] = rdc
                add(name, fn(host, **kw, **nc), notes)
            except RuntimeError as exc:
                cands.append(_failed(host, name, str(exc)))
    if "eq38-constrained" in include:
        try:
            add(
                "eq38 constrained",
                eq38_constrained_design(host, start, **kw, **it, continuation=eq38_continuation, dc_resistance=rdc),
                f"all five values free, poles constrained; DC path Rn = -{rdc:.3g} ohm",
            )
        except RuntimeError as exc:
            cands.append(_failed(host, "eq38 constrained", str(exc)))
    if "eq38-robust" in include:
        name = "eq38 robust as built"
        why, done, unchecked = "no clearance tried", False, None
        for step in clearance_steps:
            clr = margin + float(step)
            try:
                sh = robust_design(
                    host,
                    drift=drift,
                    margin=margin,
                    seed=seed,
                    clearance=clr,
                    modal_source=modal_source,
                    dc_resistance=rdc,
                    leak=leak,
                    variants=[(n, h, ms if modal_source is not None else None) for n, h, ms in vhosts],
                    modal_check=modal_check,
                    **opamp,
                )
            except RuntimeError as exc:  # a wider clearance cannot do better
                why = str(exc)
                break
            except FloatingPointError as exc:  # a NaN in a verification: the search could not check its points
                unchecked = (None, clr, f"the search could not verify its designs: {exc}")
                break
            try:
                ok = accept is None or accept(sh)
            except FloatingPointError as exc:  # the caller's check met a NaN: not a refusal; try a wider one
                if unchecked is None:
                    unchecked = (sh, clr, f"the caller's check failed on a NaN: {exc}")
                continue
            if ok:
                done = True
                add(
                    name,
                    sh,
                    f"designed as built: stable for ideal and single-pole op-amps (A0 {A0:g}, GBW {GBW:g} Hz "
                    f"x/ {spread:g}) over Cp +/-{drift:.0%} (exact drift range, infinite plate, clearance "
                    f"{clr:g}), DC path Rn = -{rdc:.3g} ohm, leak {_leak_range_text(leak)}"
                    + ("" if accept is None else "; accepted by the caller's check")
                    + ("" if unchecked is None else f"; clearance {unchecked[1]:g} not checked: {unchecked[2]}"),
                )
                break
            why = f"the caller's check refused the designs up to clearance {clr:g}"
        if not done and unchecked is not None:
            # reported as "not checked" (and never recommended), with the design when there is one: an error in
            # a check is not a reason to drop the candidate from the report
            sh, clr, reason = unchecked
            if sh is None:
                cands.append(_failed(host, name, reason, kind="not checked"))
            else:
                c = evaluate(
                    host,
                    sh,
                    name,
                    f_cut=verify_f_cut,
                    notes=f"designed as built (clearance {clr:g}); not checked: {reason}",
                    as_built={**opamp, "margin": margin},
                    leak=leak,
                    variants=[(n, h) for n, h, _ in vhosts],
                    **kw,
                )
                cands.append(replace(c, not_checked="; ".join(x for x in (c.not_checked, reason) if x)))
        elif not done:
            cands.append(_failed(host, name, why))
    for name, shunt in (extra or {}).items():
        add(name, shunt, "user design")
    ok = [c for c in cands if c.recommendable and c.shunt is not None]
    rec = None
    if ok:
        top = max(c.fraction for c in ok)
        # within one percentage point of the best, the circuit with the fewest elements wins
        near = [c for c in ok if c.fraction >= top - 0.01]
        rec = min(near, key=lambda c: (len(c.shunt.elements()), -c.fraction))
    return DesignReport(
        candidates=tuple(cands), recommended=rec, host=host, variant_hosts=tuple((n, h) for n, h, _ in vhosts)
    )
