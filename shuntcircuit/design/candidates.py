"""The candidate shunt families and their evaluation on the host (:func:`evaluate` -> :class:`Candidate`).

Families: the broadband negative-capacitance shunts of Behrens, Fleming & Moheimani (2003), parallel ``-C | R``
(bound: the blocked capacitance) and series ``R + (-C)`` (bound: the bonded low-frequency capacitance), and
Eq. (38) with every value free and the closed-loop poles constrained to a minimum damping ratio (ideal
op-amps). The family designed as built is :mod:`.robust`. SI units (F, ohm, H, Hz, 1/s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from shuntcircuit import _validation as v
from shuntcircuit.circuits.gic import GIC
from shuntcircuit.circuits.oneport import C, L, OnePort, R
from shuntcircuit.circuits.topologies import NO_LEAK, eq38
from shuntcircuit.config import SearchOptions, StabilityOptions
from shuntcircuit.design.host import (
    NC_MARGIN,
    PROXY_FCUT,
    HostModel,
    _ratio_db,
    as_built_check,
    efficiency,
    required_damping,
    stability_margin,
)
from shuntcircuit.stability.as_built import AsBuiltCheck


@dataclass(frozen=True)
class Candidate:
    """One design with its figures of merit.

    ``stable``: every closed-loop pole (a pole at s = 0 included: damping ratio 0) has damping ratio
    ``>= zeta_min`` and real part ``<= -DEFAULT_MARGIN`` for nominal ``Cp`` and ``Cp (1 +/- drift)``, at every leak.
    ``fit_error``: RMS relative error of ``Z_sh`` against the Eq. (22) target on the band.
    ``efficiency``: band mean of eff. ``ratio_db``:
    band-averaged ``10 log10(1 + eff N / (2 pi MOF))``; ``fraction``: ``ratio_db / eq6_db``.
    ``not_checked``: why a check the recommendation needs could not be run or could not decide (a NaN, an
    "unconfirmed" verdict); such a candidate is reported, never recommended, and never counted as rejected
    by a check.

    Attributes
    ----------
    name : str
        Label of the design.
    shunt : OnePort or None
        The design (ideal values); None when no design was built.
    stable : bool
        Coupled-plate verdict with ideal op-amps (see above).
    min_damping_ratio : float
        Worst closed-loop damping ratio ``-Re(s)/|s|`` (dimensionless; NaN when not checked).
    max_re : float
        Worst closed-loop real part, 1/s.
    fit_error : float
        RMS relative error against the Eq. (22) target (dimensionless).
    efficiency : float
        Band mean of the absorbed-power efficiency (dimensionless).
    ratio_db : float
        Band-averaged ``E0/Ec``, dB.
    eq6_db : float
        Band-averaged Eq. (6) value, dB.
    notes : str
        Free-text notes (origin, checks not possible).
    stability : dict
        Output of :func:`stability_margin`.
    as_built : AsBuiltCheck or None
        As-built check, or None when skipped or not possible.
    not_checked : str
        Why a needed check could not run or decide; empty when all ran.
    not_built : str
        Why the family's search found no design (then ``shunt`` is None); empty when it did.
    fallback : bool
        A fallback family's design (resistive, resonant R-L): ranked after every other family, whatever its
        fraction.
    variants : dict
        Model variant name -> its :class:`AsBuiltCheck` (one patch, infinite plate, drift relative to that
        variant's own blocked capacitance); empty when no variants are required.
    """

    name: str
    shunt: OnePort
    stable: bool
    min_damping_ratio: float
    max_re: float
    fit_error: float
    efficiency: float
    ratio_db: float
    eq6_db: float
    notes: str = ""
    stability: dict = field(default_factory=dict, repr=False)
    as_built: AsBuiltCheck | None = field(default=None, repr=False)
    not_checked: str = ""
    variants: dict = field(default_factory=dict, repr=False)
    not_built: str = ""
    fallback: bool = False

    @property
    def fraction(self) -> float:
        """``ratio_db / eq6_db``: the share of the Eq. (6) reduction (in dB) reached.

        Returns
        -------
        float
        """
        return self.ratio_db / self.eq6_db

    @property
    def passive(self) -> bool:
        """No op-amp and no negative element (:func:`passive`): a fallback family, ranked after every active one.

        Returns
        -------
        bool
        """
        return passive(self.shunt)

    @property
    def recommendable(self) -> bool:
        """Stable with ideal op-amps on the coupled modal plate (``stable``) *and* as built over the op-amp
        models and the whole drift interval (``as_built``, argument principle on the infinite plate), the same
        under every model variant (``variants``), and no check left undone (``not_checked``).

        Returns
        -------
        bool
        """
        return bool(
            self.stable
            and self.as_built is not None
            and self.as_built.stable
            and all(c.stable for c in self.variants.values())
            and not self.not_checked
        )

    def to_dict(self) -> dict:
        """JSON-ready summary of the candidate.

        Returns
        -------
        dict
            The fields (element values in SI units under ``values``), ``fraction_of_eq6``, the as-built check as a
            dict and ``recommendable``.
        """
        return {
            "name": self.name,
            "values": None if self.shunt is None else self.shunt.values(),
            "stable": self.stable,
            "min_damping_ratio": self.min_damping_ratio,
            "max_re": self.max_re,
            "fit_error": self.fit_error,
            "efficiency": self.efficiency,
            "ratio_db": self.ratio_db,
            "eq6_db": self.eq6_db,
            "fraction_of_eq6": self.fraction,
            "notes": self.notes,
            "as_built": None if self.as_built is None else self.as_built.to_dict(),
            "not_checked": self.not_checked or None,
            "model_variants": {k: c.to_dict() for k, c in self.variants.items()},
            "recommendable": self.recommendable,
            "passive": self.passive,
            "fallback": self.fallback,
        }


def evaluate(
    host: HostModel,
    shunt: OnePort,
    name: str,
    *,
    drift: float = StabilityOptions.drift,
    zeta_min: float = SearchOptions.zeta_min,
    f_cut: float = SearchOptions.verify_f_cut,
    notes: str = "",
    as_built: dict | bool = True,
    leak=NO_LEAK,
    variants=(),
) -> Candidate:
    """Figures of merit of ``shunt`` on ``host``: stability with ideal op-amps on the coupled model with modes
    up to ``f_cut``; ``as_built`` (True, or keywords of :func:`as_built_check`; False to skip) adds the
    as-built argument-principle check. A check that meets a NaN or cannot decide leaves the candidate in the
    report with :attr:`Candidate.not_checked` saying why (never recommended, never "unstable" for it).

    Parameters
    ----------
    host : HostModel
    shunt : OnePort
        The design (ideal values).
    name : str
        Label of the candidate.
    drift : float
        Relative drift of ``Cp`` the design must survive (dimensionless).
    zeta_min : float
        Requested minimum closed-loop damping ratio (dimensionless; capped by :func:`required_damping`).
    f_cut : float
        Modal cut-off of the coupled model, Hz.
    notes : str
        Notes carried into the candidate.
    as_built : bool or dict
        True, keywords of :func:`as_built_check`, or False to skip the as-built check.
    leak : sequence of float
        Leakage resistances across the patch, ohm (``inf``: none): every check runs at each.
    variants : sequence of (str, HostModel)
        The model variants the as-built check must also pass on (their own blocked capacitance each).

    Returns
    -------
    Candidate
        Its fields as :class:`Candidate` documents them.
    """
    eff = efficiency(host, shunt)
    Z = shunt.impedance(host.f)
    rel = np.abs(Z - host.Z_target) / np.abs(host.Z_target)
    st, unchecked = _coupled_margin(host, shunt, drift, f_cut, leak)
    ab, checks, impossible, more = _as_built_checks(host, shunt, as_built, drift, leak, variants)
    unchecked += more
    if impossible:
        notes = f"{notes}; {impossible}" if notes else impossible
    if unchecked:
        why = "; ".join(unchecked)
        notes = f"{notes}; not checked: {why}" if notes else f"not checked: {why}"
    z_req, m_req = required_damping(host, zeta_min)
    return Candidate(
        name=name,
        shunt=shunt,
        stable=bool(st["min_damping_ratio"] >= z_req and st["max_re"] <= -m_req),
        min_damping_ratio=st["min_damping_ratio"],
        max_re=st["max_re"],
        fit_error=float(np.sqrt(np.mean(rel**2))),
        efficiency=float(np.mean(eff)),
        ratio_db=_ratio_db(host, eff),
        eq6_db=host.eq6_db,
        notes=notes,
        stability=st,
        as_built=ab,
        not_checked="; ".join(unchecked),
        variants=checks,
    )


def _coupled_margin(host: HostModel, shunt: OnePort, drift: float, f_cut: float, leak) -> tuple[dict, list]:
    """:func:`stability_margin` with ideal op-amps, and what could not be checked (a NaN pole)."""
    try:
        return stability_margin(host, shunt, drift=drift, f_cut=f_cut, leak=leak), []
    except FloatingPointError as exc:  # no verdict from NaN poles: the candidate is not checked, not unstable
        return {"min_damping_ratio": math.nan, "max_re": math.nan, "error": str(exc)}, [f"coupled plate: {exc}"]


def _as_built_checks(host: HostModel, shunt: OnePort, as_built, drift: float, leak, variants) -> tuple:
    """The one-patch as-built check on the host and, when it ran, on each variant's host up to the first that
    fails: ``(check or None, variant name -> check, why it was not possible or "", what could not be checked)``."""
    if as_built is False:
        return None, {}, "", []
    kw = {} if as_built is True else dict(as_built)
    unchecked = []
    try:
        ab = as_built_check(host, shunt, drift=drift, leak=leak, **kw)
    except ValueError as exc:  # e.g. no capacitive high-frequency limit: no as-built verdict
        return None, {}, f"as-built check not possible: {exc}", []
    except FloatingPointError as exc:  # a NaN in the check: an error, reported, never a rejection
        return None, {}, "", [f"as built: {exc}"]
    if ab.status == "unconfirmed":
        unchecked.append("as built, undecided: " + " | ".join(ab.undecided))
    checks = {}
    for vname, vhost in variants:
        try:
            checks[vname] = as_built_check(vhost, shunt, drift=drift, leak=leak, **kw)
        except FloatingPointError as exc:
            unchecked.append(f"as built, model variant {vname}: {exc}")
            break
        if checks[vname].status == "unconfirmed":
            unchecked.append(f"as built, model variant {vname}, undecided: " + " | ".join(checks[vname].undecided))
        if not checks[vname].stable:
            break  # one failing variant decides; the others are not needed
    return ab, checks, "", unchecked


def _match_residuals(host, shunt):
    """Efficiency-weighted mismatch: ``sqrt(w) (Y_sh - conj(Y_s)) / (2 Re Y_s)`` (Re and Im), with
    ``1 - eff ~ |.|^2`` for small mismatch and ``w`` the dB sensitivity ``x / (1 + x)`` (normalised)."""
    Ysh = shunt.admittance(host.f)
    r = (Ysh - np.conj(host.Ys)) / (2.0 * host.Ys.real)
    w = host.x / (1.0 + host.x)
    w = np.sqrt(w / w.sum())
    return np.concatenate([w * r.real, w * r.imag])


def _optimise(host, build, starts, *, drift, zeta_min, f_cut=PROXY_FCUT, max_nfev=60, weight=30.0):
    """Minimise the efficiency-weighted mismatch over the parameters ``x`` of ``build`` plus a continuous
    penalty on the constraint violation of the closed-loop poles of the coupled proxy model (``Cp (1 +/-
    drift)``): damping ratio ``>= 1.5 zeta_min`` and real part ``<= -2 DEFAULT_MARGIN`` (stricter than the
    final verdict, so that a penalty optimum that creeps over the wall is still feasible). Least squares from
    each start (feasible or not); returns the evaluated point with the largest band-averaged dB reduction
    that meets the final constraint, (shunt, x), or None."""
    from scipy.optimize import least_squares

    n_res = 2 * host.f.size
    z_fin, m_fin = required_damping(host, zeta_min)
    z_req, m_req = 1.5 * z_fin, 2.0 * m_fin
    re_scale = 2.0 * math.pi * float(host.f[0])

    def violation(sh):
        try:
            st = stability_margin(host, sh, drift=drift, f_cut=f_cut)
        except FloatingPointError:  # no verdict for this point: the search steers away (never returned)
            return 10.0, {"min_damping_ratio": -math.inf, "max_re": math.inf}
        z, re = st["min_damping_ratio"], st["max_re"]
        if not (np.isfinite(z) and np.isfinite(re)):
            return 10.0, st
        return max(z_req - z, 0.0) + max(re + m_req, 0.0) / re_scale, st

    seen: list = []  # best evaluated point meeting the final constraint: (cost, shunt, x)

    def resid(x):
        try:
            sh = build(x)
            r = _match_residuals(host, sh)
        except (ValueError, OverflowError, ZeroDivisionError, FloatingPointError):
            return np.full(n_res + 1, 1e3)
        if not np.all(np.isfinite(r)):
            return np.full(n_res + 1, 1e3)
        viol, st = violation(sh)
        if st["min_damping_ratio"] >= z_fin and st["max_re"] <= -m_fin:
            cost = -_ratio_db(host, efficiency(host, sh))  # keep the feasible point with the most dB
            if not seen or cost < seen[0][0]:
                seen[:] = [(cost, sh, np.array(x, float))]
        return np.append(r, weight * min(viol, 10.0))

    for x0 in starts:
        least_squares(resid, np.asarray(x0, float), method="trf", diff_step=1e-4, max_nfev=max_nfev)
    return None if not seen else (seen[0][1], seen[0][2])


def _grid_best(host, make, grid):
    """The one-port of ``make(p)`` with the highest band-averaged dB reduction over the 1-D ``grid``."""
    scores = [_ratio_db(host, efficiency(host, make(p))) for p in grid]
    return make(grid[int(np.argmax(scores))])


def parallel_nc_design(
    host: HostModel,
    *,
    drift: float = StabilityOptions.drift,
    nc_margin: float = NC_MARGIN,
    cp_floor: float | None = None,
    **_,
) -> OnePort:
    """Parallel ``C(-a Cp) | R``: stable for any ``R > 0`` iff ``a < 1`` (blocked-capacitance bound:
    ``s (Cp - a Cp) + Y_bar + 1/R`` is positive real), so ``a = 1 - drift - nc_margin`` keeps the bound
    under the drift; ``R`` is the best of a log grid for the band-averaged dB reduction.

    Parameters
    ----------
    host : HostModel
    drift : float
        Relative drift of ``Cp`` (dimensionless).
    nc_margin : float
        Extra relative distance from the bound (dimensionless).
    cp_floor : float, optional
        The smallest blocked capacitance the design must hold on (F; e.g. over model variants), default
        ``host.Cp``.
    **_
        Ignored (so that every builder takes the same keywords).

    Returns
    -------
    OnePort
        ``Cn | R`` with ``Cn`` in F and ``R`` in ohm.
    """
    a = 1.0 - drift - nc_margin
    cp = host.Cp if cp_floor is None else min(host.Cp, v.positive("cp_floor", cp_floor, "F"))
    G0 = float(np.mean(host.Ys.real))
    grid = np.geomspace(0.02 / G0, 50.0 / G0, 400)
    return _grid_best(host, lambda r: C(-a * cp, "Cn") | R(float(r), "R"), grid)


def series_nc_design(
    host: HostModel,
    *,
    drift: float = StabilityOptions.drift,
    nc_margin: float = NC_MARGIN,
    dc_resistance: float | None = None,
    **_,
) -> OnePort:
    """Series ``R + C(-b C_LF)``: stable iff ``b > 1`` (bonded low-frequency capacitance bound, Routh-
    Hurwitz), so ``|Cn| = C_LF + (drift + nc_margin) Cp``; ``R`` from a log grid.

    The net DC capacitance of the loop, ``C_LF - |Cn|``, is negative, so the loop is stable at DC only with
    a negative net DC conductance: ``dc_resistance`` (ohm) puts ``-(R + dc_resistance)`` across ``Cn``
    (a resistor across its NIC's reference capacitor), giving ``Y(0) = -1 / dc_resistance``. Without it the
    shunt has no DC path: a pole at s = 0 (marginal), which any leak makes unstable.

    Parameters
    ----------
    host : HostModel
    drift : float
        Relative drift of ``Cp`` (dimensionless).
    nc_margin : float
        Extra relative distance from the bound, in units of ``Cp`` (dimensionless).
    dc_resistance : float, optional
        Magnitude of the net negative DC resistance, ohm (> 0); None: no DC path.
    **_
        Ignored (so that every builder takes the same keywords).

    Returns
    -------
    OnePort
        ``R + Cn`` (or ``R + (Cn | Rn)``) with ``R``, ``Rn`` in ohm and ``Cn`` in F.
    """
    Cn = -(host.C_LF + (drift + nc_margin) * host.Cp)
    w = 2.0 * math.pi * float(np.mean(host.f))
    R0 = float(np.mean(host.Ys.real)) / (w * host.C_LF) ** 2
    grid = np.geomspace(R0 / 50.0, R0 * 50.0, 400)
    if dc_resistance is None:
        return _grid_best(host, lambda r: R(float(r), "R") + C(Cn, "Cn"), grid)
    rdc = v.positive("dc_resistance", dc_resistance, "ohm")
    return _grid_best(host, lambda r: R(float(r), "R") + (C(Cn, "Cn") | R(-(float(r) + rdc), "Rn")), grid)


#: the resonant shunt is tuned to a mode of the lowest third octave of the band (short-circuit frequency from
#: ``f_lo 2^(-1/6)`` to ``f_lo 2^(1/3)``); of those the :data:`TUNED_MODES` most strongly coupled are tried
TUNED_MODES = 6


def passive(shunt: OnePort | None) -> bool:
    """Whether ``shunt`` is a passive family's design: R, L and C elements only, none negative (no op-amp).

    Parameters
    ----------
    shunt : OnePort or None

    Returns
    -------
    bool
    """
    return shunt is not None and not shunt.actives() and all(e.value > 0 for e in shunt.elements())


def resistive_design(host: HostModel, **_) -> OnePort:
    """The resistor with the largest band-averaged share of the Eq. (6) reduction on ``host``: a bounded search
    in ``log10 R`` between a tenth of ``1 / (omega_hi C_b)`` and ten times ``1 / (omega_lo C_b)``. A resistor on a
    passive plate is positive real: every loop it closes is stable.

    Parameters
    ----------
    host : HostModel
    **_
        Ignored (so that every builder takes the same keywords).

    Returns
    -------
    OnePort
        ``R`` (ohm), named ``"R"``.
    """
    from scipy.optimize import minimize_scalar

    lo, hi = float(host.f[0]), float(host.f[-1])

    def loss(x):
        return -_ratio_db(host, efficiency(host, R(10.0**x, "R")))

    bounds = (math.log10(0.1 / (2 * math.pi * hi * host.Cp)), math.log10(10.0 / (2 * math.pi * lo * host.Cp)))
    res = minimize_scalar(loss, bounds=bounds, method="bounded", options={"xatol": 1e-4})
    return R(float(10.0**res.x), "R")


def plate_modes(host: HostModel, f_cut: float) -> tuple[np.ndarray, np.ndarray]:
    """The short-circuit modes of the host's patch alone on the modal (simply supported) plate up to ``f_cut``
    (Hz) plus the residual modes that carry the rest of its static compliance, and each mode's effective coupling
    in the classical form ``Y = s C_b (1 + sum k2_i w_i^2 / (s^2 + w_i^2))`` (undamped).

    The patch's own stiffness ``K`` couples the plate's modes (``M (Omega^2 + (K / M) psi psi^T)``, a rank-one
    update): its eigenvalues are the short-circuit ``w_i^2`` and the eigenvectors give the patch's coupling
    ``psi'_i``, so ``k2_i = gamma^2 psi'_i^2 / (M w_i^2 C_b)`` and ``C_b (1 + sum k2_i)`` is the bonded
    low-frequency capacitance (the modal basis' static compliance is exact with its residual modes).

    Parameters
    ----------
    host : HostModel
    f_cut : float
        Cut-off of the retained modes, Hz.

    Returns
    -------
    f : ndarray
        Short-circuit frequencies, Hz, ascending.
    k2 : ndarray
        Effective coupling squared of each (dimensionless, >= 0).
    """
    from shuntcircuit.mechanics.modal_basis import modal_basis

    b = modal_basis(host.plate, [host.patch], max(float(f_cut), 1.0001 * float(host.plate.natural_frequencies(1, 1))))
    psi, M = b.psi[:, 0], b.mass
    lam, Q = np.linalg.eigh(np.diag(b.omega**2) + (host.K / M) * np.outer(psi, psi))
    k2 = host.gamma**2 * (Q.T @ psi) ** 2 / (M * lam * host.Cp)
    return np.sqrt(lam) / (2.0 * math.pi), k2


def resonant_design(host: HostModel, *, gic_resistor: float = 10e3, **_) -> tuple[OnePort, str]:
    """The series R-L shunt tuned to one of the band's lowest modes (the maximum-damping closed form of
    :func:`shuntcircuit.circuits.classical.mode_shunts`; Hagood and von Flotow 1991; Thomas, Ducarne and Deue
    2012) with the patch's blocked capacitance and the modes of :func:`plate_modes`: of the :data:`TUNED_MODES`
    most strongly coupled modes of the band's lowest third octave (else the mode nearest the band's low edge),
    the one whose shunt has the largest band-averaged share of the Eq. (6) reduction on ``host``.

    The inductor is a wound one when it can be: up to the catalogue limit, or a gapped pot-core winding
    (:func:`shuntcircuit.design.windings.winding_spec`) whose DC resistance is at most half the shunt's ``R`` and
    whose self-resonance is at least twice the band's top; otherwise a grounded synthetic inductor
    (:class:`~shuntcircuit.circuits.gic.GIC`, two op-amps, the active checks apply).

    Parameters
    ----------
    host : HostModel
    gic_resistor : float
        The synthetic inductor's four equal resistors, ohm.
    **_
        Ignored (so that every builder takes the same keywords).

    Returns
    -------
    shunt : OnePort
        ``R + L`` or ``R + GIC(L)`` (ohm, H; the GIC last: its terminal b is ground).
    notes : str
        The mode tuned to, its coupling and the inductor's construction.

    Raises
    ------
    RuntimeError
        When no mode of the band couples to the patch.
    """
    from shuntcircuit.circuits.classical import mode_shunts
    from shuntcircuit.design.parts import CATALOGUE_INDUCTOR_MAX
    from shuntcircuit.design.windings import winding_spec

    lo, hi = float(host.f[0]), float(host.f[-1])
    f, k2 = plate_modes(host, 4.0 * lo)
    modes = list(zip(f.tolist(), [0.0] * f.size, k2.tolist(), strict=True))
    near = np.flatnonzero((f >= lo * 2 ** (-1 / 6)) & (f <= lo * 2 ** (1 / 3)) & (k2 > 1e-12 * k2.max()))
    if near.size == 0:
        coupled_modes = np.flatnonzero(k2 > 1e-12 * k2.max())
        if coupled_modes.size == 0:
            raise RuntimeError("no plate mode couples to the patch: there is nothing to tune a resonant shunt to")
        near = coupled_modes[[int(np.argmin(np.abs(f[coupled_modes] - lo)))]]
    best = None
    for i in near[np.argsort(-k2[near], kind="stable")][:TUNED_MODES]:
        try:
            _, rl = mode_shunts(host.Cp, modes, int(i))
        except ValueError:  # the folded capacitance is not positive: no single-mode shunt for it
            continue
        score = _ratio_db(host, efficiency(host, R(rl.R, "R") + L(rl.L, "L")))
        if best is None or score > best[0]:
            best = (score, rl)
    if best is None:
        raise RuntimeError("no mode of the band's lowest third octave has a single-mode resonant shunt")
    rl = best[1]
    wound = rl.L <= CATALOGUE_INDUCTOR_MAX
    how = "catalogue inductor"
    if not wound:
        try:
            spec = winding_spec(rl.L, esr_max=rl.R, srf_min=hi)
            wound, how = spec.meets, f"wound: {spec.text()}"
        except ValueError as exc:  # no pot core of the table holds it
            how = str(exc)
    shunt = R(rl.R, "R") + (L(rl.L, "L") if wound else GIC(rl.L, gic_resistor, "G1"))
    notes = (
        f"tuned to the mode at {rl.f_Hz:.4g} Hz (k2 {rl.k2:.3g}, C {rl.capacitance * 1e9:.4g} nF; Hagood and von "
        f"Flotow 1991 maximum damping); L {rl.L:.4g} H "
        + (f"passive ({how})" if wound else f"a grounded synthetic inductor (GIC; no winding holds it: {how})")
    )
    return shunt, notes


def eq38_constrained_design(
    host: HostModel,
    start: dict | None = None,
    *,
    drift: float = StabilityOptions.drift,
    zeta_min: float = SearchOptions.zeta_min,
    max_nfev: int = 60,
    continuation: int = 5,
    proxy_f_cut: float = PROXY_FCUT,
    dc_resistance: float | None = None,
) -> OnePort:
    """Eq. (38) ``Cn | ((Ro | Lo1) + Co + Lo2)`` (with ``dc_resistance``: ``Cn | Rn | (...)``,
    ``Rn = -dc_resistance``, the DC path of :func:`~shuntcircuit.circuits.topologies.eq38`), values free,
    fitted to the conjugate target in the efficiency-weighted sense subject to every closed-loop pole of the coupled
    proxy model having damping ratio ``>= zeta_min`` (and real part ``<= -DEFAULT_MARGIN``) for ``Cp (1 +/-
    drift)``.

    Stability structure (Routh-Hurwitz on a host of capacitance C, docs/stable_designs.md): ``Cn`` inside
    the parallel bound ``|Cn| < (1 - drift) Cp``, and the branch a *series* negative capacitance across what
    is left, ``Co < -(C + Cn)``, with ``Lo2 > 0`` (the paper's sign ``Lo2 < 0`` is unstable for any values
    on such a host). The negative capacitance then falls from about ``|Cn| + |Co|`` at low frequency to
    ``|Cn|`` above the branch's corner, tracking ``Im(Y_s)/omega``. The drift is reached by continuation
    (``continuation`` steps from 0), each step starting from the previous optimum. ``start`` adds a start.

    Parameters
    ----------
    host : HostModel
    start : dict, optional
        Eq. (38) values ``Ro`` (ohm), ``Lo1``, ``Lo2`` (H), ``Co``, ``Cn`` (F) of an extra start.
    drift : float
        Relative drift of ``Cp`` (dimensionless).
    zeta_min : float
        Requested minimum closed-loop damping ratio (dimensionless).
    max_nfev : int
        Function-evaluation limit of each least-squares run.
    continuation : int
        Number of drift steps from 0 to ``drift`` (<= 1: the full drift at once).
    proxy_f_cut : float
        Modal cut-off of the proxy coupled model, Hz.
    dc_resistance : float, optional
        Magnitude (ohm, > 0) of the negative resistance across the terminals; None: no DC path.

    Returns
    -------
    OnePort
        The Eq. (38) one-port (F, ohm, H).

    Raises
    ------
    RuntimeError
        When no start leads to a stable design.
    """
    Rn = None if dc_resistance is None else -v.positive("dc_resistance", dc_resistance, "ohm")
    seeds = _eq38_seeds(host, start)
    # the series NC + R is an Eq. (38) circuit (Cn -> 0-, Lo1 -> oo, Lo2 -> 0+): a start that is feasible
    # at the full drift, refined without continuation
    series_seed = _series_seed(host, drift)
    steps_all = [drift] if continuation <= 1 else list(np.linspace(0.0, drift, int(continuation)))
    best = None
    for i, (sg, vals) in enumerate([*seeds, (_EQ38_PHYSICS, series_seed)]):
        steps = [drift] if i == len(seeds) else steps_all
        cur = _continued(host, sg, vals, steps, Rn, zeta_min=zeta_min, max_nfev=max_nfev, f_cut=proxy_f_cut)
        if cur is not None:
            sh = eq38(**{k: cur[k] for k in (*_EQ38_FREE, "Cn")}, Rn=Rn)
            cost = -_ratio_db(host, efficiency(host, sh))
            if best is None or cost < best[1]:
                best = (sh, cost)
    if best is None:
        raise RuntimeError("no stable Eq. (38) design found from the starts")
    return best[0]


#: the Eq. (38) values the constrained search varies on a log scale (``Cn`` rides on a logistic within its bound)
_EQ38_FREE = ("Ro", "Lo1", "Co", "Lo2")


#: their signs on a host of capacitance C (Routh-Hurwitz, see :func:`eq38_constrained_design`)
_EQ38_PHYSICS = {"Ro": 1.0, "Lo1": 1.0, "Co": -1.0, "Lo2": 1.0}


def _eq38_builder(host: HostModel, signs: dict, a_max: float, Rn: float | None):
    """``x -> Eq. (38)``: log-magnitudes of :data:`_EQ38_FREE` with ``signs``, and ``|Cn| < a_max Cp``."""

    def build(x):
        vals = {k: signs[k] * math.exp(xi) for k, xi in zip(_EQ38_FREE, x[:4], strict=True)}
        return eq38(**vals, Cn=-a_max * host.Cp / (1.0 + math.exp(-x[4])), Rn=Rn)

    return build


def _eq38_encode(host: HostModel, vals: dict, a_max: float) -> list:
    """The parameters ``x`` of :func:`_eq38_builder` of Eq. (38) values (``|Cn|`` clipped inside its bound)."""
    cn = min(abs(vals["Cn"]) / host.Cp, 0.999 * a_max)
    return [math.log(abs(vals[k])) for k in _EQ38_FREE] + [math.log(cn / (a_max - cn))]


def _eq38_seeds(host: HostModel, start: dict | None) -> list:
    """``(signs, values)`` starts: four from the structure (``|Cn|`` near the bound, ``Co`` across what is left,
    two ``Ro`` about the source's conductance), then ``start`` with its own signs."""
    G0 = float(np.mean(host.Ys.real))
    w_hi = 2.0 * math.pi * float(host.f[-1])
    seeds = []
    for cn_frac in (0.98, 0.94):
        co = 1.3 * (host.C_LF - cn_frac * host.Cp)
        for ro in (0.3 / G0, 3.0 / G0):
            seeds.append(
                (
                    _EQ38_PHYSICS,
                    {"Ro": ro, "Lo1": ro / w_hi, "Co": -co, "Lo2": 0.2 / (w_hi**2 * co), "Cn": -cn_frac * host.Cp},
                )
            )
    if start is not None:
        seeds.append(({k: math.copysign(1.0, start[k]) for k in _EQ38_FREE}, dict(start)))
    return seeds


def _series_seed(host: HostModel, drift: float) -> dict:
    """The series NC + R design as Eq. (38) values: ``Lo1`` large, ``Lo2`` and ``Cn`` small."""
    ser = series_nc_design(host, drift=drift).values()  # its values only (the DC path is Rn here)
    w_lo = 2.0 * math.pi * float(host.f[0])
    w_hi = 2.0 * math.pi * float(host.f[-1])
    return {
        "Ro": ser["R"],
        "Lo1": 1e3 * ser["R"] / w_lo,
        "Co": ser["Cn"],
        "Lo2": 1e-3 / (w_hi**2 * host.Cp),
        "Cn": -1e-3 * host.Cp,
    }


def _continued(host: HostModel, signs: dict, vals: dict, steps, Rn, *, zeta_min, max_nfev, f_cut) -> dict | None:
    """The constrained optimum from ``vals`` through the drift ``steps``, each from the previous optimum (None:
    a step found no feasible point)."""
    cur = vals
    for d in steps:
        a_max = (1.0 - d) * (1.0 - 1e-3)
        out = _optimise(
            host,
            _eq38_builder(host, signs, a_max, Rn),
            [_eq38_encode(host, cur, a_max)],
            drift=d,
            zeta_min=zeta_min,
            max_nfev=max_nfev,
            f_cut=f_cut,
        )
        if out is None:
            return None
        cur = out[0].values()
    return cur


def _num(x: float, fmt: str) -> str:
    """``x`` formatted, or "--" right-aligned in the same width when it is NaN (never "nan" in a report)."""
    width = int(fmt.split(".")[0])
    return f"{'--':>{width}}" if math.isnan(x) else f"{x:{fmt}}"


def _failed(host, name, why, kind: str = "not built") -> Candidate:
    """A candidate that has no design (``kind`` "not built": its search found none) or whose search could not
    check its designs (``kind`` "not checked"): reported with the reason, never recommended. Its figures of merit
    are undefined (NaN in the fields, "--" in :meth:`DesignReport.summary`)."""
    return Candidate(
        name=name,
        shunt=None,
        stable=False,
        min_damping_ratio=-math.inf,
        max_re=math.inf,
        fit_error=math.nan,
        efficiency=math.nan,
        ratio_db=math.nan,
        eq6_db=host.eq6_db,
        notes=f"{kind}: {why}",
        not_checked=why if kind == "not checked" else "",
        not_built=why if kind == "not built" else "",
    )
