"""Exact drift range of shunts whose elements drift with the patch capacitance, and trim-state schedules.

The fixed-shunt criterion of :mod:`.nyquist` bounds the relative drift ``delta`` of the blocked capacitance
(``Cp -> Cp (1 + delta)``, shunt fixed). Here the shunt co-drifts: ``Y_sh(s; delta)``. The loop zeros are the
zeros of

    F(s; delta) = Y_s(s) + s Cp delta + Y_sh(s; delta).

**Affine shunts** (``Y_sh = Y0 + delta Y1``: e.g. a negative capacitance across the patch realised with a NIC
whose reference capacitor is of the patch's dielectric at the patch's temperature, so that it follows
``Cn (1 + tracking delta)``): ``F = F0 + delta F1`` with ``F0 = Y_s + Y0``, ``F1 = s Cp + Y1``. A zero is on the
``j omega`` axis at a real ``delta`` exactly where

    Phi_t(j omega) = F0 / F1 = -delta,

so every real-axis crossing of ``Phi_t`` at ``x`` bounds the stable drift at ``delta = -x`` (with ``Y1 = 0``
it is the fixed-shunt curve ``Phi``). Zeros move continuously with ``delta`` and the poles of ``Y_sh`` do not
move (``Y1`` may only have left-half-plane poles that ``Y0`` lacks); a zero leaves the left half plane only
across the axis (a crossing, or the DC limit of ``Phi_t``) or through infinity (the high-frequency limit
``(Cp + c0) / (Cp + c1)``, ``c0``, ``c1`` the high-frequency capacitances of ``Y0``, ``Y1``). With the loop
stable at ``delta = 0`` (:func:`shuntcircuit.stability.nyquist.nyquist_check` on ``Y0``), the nearest
candidates on each side bound the open stable interval around 0. :func:`affine_drift_check`.

**Any co-drift** (e.g. every negative capacitance of an Eq. (38) shunt tracking, which is not affine in
``delta``): :func:`codrifting_shunt` gives the shunt at a drift, to be checked with
:func:`shuntcircuit.stability.nyquist.nyquist_check` drift by drift (sampled, not exact). docs/drift.md.

**Trim states** (scheduled compensation, e.g. NIC gains from a digital potentiometer): each state ``k`` has
its own stable interval; :func:`check_trim_schedule` checks that each covers the drifts for which it is
selected widened by the largest drift between two updates, and that neighbours overlap.

SI units (F, S, Hz; ``s`` in rad/s); ``delta`` is dimensionless.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from shuntcircuit import _validation as v
from shuntcircuit._poly import nonzero_roots
from shuntcircuit.circuits.nic import NIC
from shuntcircuit.circuits.oneport import Element, OnePort, Parallel, Series
from shuntcircuit.stability.nyquist import (
    DRIFT_ZERO,
    NyquistResult,
    nyquist_check,
    require_finite,
    shunt_polynomials,
)

__all__ = [
    "CodriftResult",
    "ratio_crossings",
    "affine_drift_check",
    "tracking_split",
    "codrifting_shunt",
    "TrimState",
    "TrimScheduleResult",
    "check_trim_schedule",
    "midpoint_selection",
]

#: a pole of ``Y1`` matches one of ``Y0`` within this relative distance
POLE_MATCH = 1e-7


@dataclass(frozen=True)
class CodriftResult:
    """Stable drift interval of a co-drifting shunt.

    Attributes
    ----------
    status : {"stable", "unstable", "marginal", "unconfirmed"}
        Of the loop at ``delta = 0`` (a critical drift at 0 makes it "unconfirmed").
    nominal : NyquistResult
        The argument-principle check at ``delta = 0``.
    drift_range : tuple of float or None
        Open interval ``(lo, hi)`` of ``delta`` around 0 inside which the loop is stable; None when the
        nominal loop is not stable.
    drift_frequencies : tuple of float or None
        Where each end is attained (Hz; 0 for the DC limit, inf for the high-frequency limit, nan for an
        unbounded side; None for a sampled range, whose ends are not tied to a frequency).
    method : str
        ``"affine"``: the exact ratio criterion (another route, e.g. a sampled scan, names itself).
    notes : tuple of str
        What was not resolved.
    """

    status: str
    nominal: NyquistResult
    drift_range: tuple | None
    drift_frequencies: tuple | None
    method: str
    notes: tuple = ()

    @property
    def stable(self) -> bool:
        """Whether ``status == "stable"``."""
        return self.status == "stable"

    def stable_for(self, drift: float, margin: float = 0.0) -> bool:
        """Whether the loop is stable for every ``delta`` in ``[-drift - margin, drift + margin]``.

        Parameters
        ----------
        drift : float
            Relative drift (e.g. 0.05).
        margin : float
            Extra relative margin.

        Returns
        -------
        bool
        """
        if not self.stable or self.drift_range is None:
            return False
        d = float(drift) + float(margin)
        return self.drift_range[0] < -d and self.drift_range[1] > d


def ratio_crossings(
    F0_of: Callable, F1_of: Callable, f: np.ndarray, n_bisect: int = 40
) -> tuple[np.ndarray, np.ndarray]:
    """Real-axis crossings of ``Phi_t(f) = F0 / F1`` on the grid ``f`` (Hz), refined by bisection.

    The ratio form of :func:`shuntcircuit.stability.nyquist.drift_crossings` (which is the case
    ``F1 = j 2 pi f C_drift``): a loop ``F0 + delta F1`` has a zero on the axis where ``Phi_t = -delta``. Every
    sign change of ``Im Phi_t`` between neighbours is refined by ``n_bisect`` bisections in log frequency; one
    where ``Phi_t`` passes through infinity (``F1 = 0`` on the axis) instead of the real axis is dropped.

    Parameters
    ----------
    F0_of, F1_of : callable
        ``f -> F0``, ``f -> F1`` (S), vectorised over frequencies in Hz.
    f : ndarray
        Grid, Hz (increasing, fine enough that ``Phi_t`` turns by less than a fraction of a turn between
        neighbours: the refined grid of the nominal check).
    n_bisect : int
        Bisection steps per crossing.

    Returns
    -------
    f_cross, x_cross : ndarray
        Crossing frequencies (Hz) and the real parts ``x`` of ``Phi_t`` there.

    Raises
    ------
    FloatingPointError
        ``F0`` or ``F1`` not finite on the grid.
    """
    f = np.asarray(f, dtype=float)

    def phi(fq):
        F0 = require_finite("codrift", "Y_s + Y0", F0_of(fq), fq)
        F1 = require_finite("codrift", "s Cp + Y1", F1_of(fq), fq)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(F1 != 0, F0 / np.where(F1 != 0, F1, 1.0), np.inf + 0j)

    p = phi(f)
    im = p.imag
    ok_pts = np.isfinite(p)
    i = np.flatnonzero(ok_pts[:-1] & ok_pts[1:] & ((im[:-1] == 0.0) | (np.sign(im[:-1]) * np.sign(im[1:]) < 0)))
    if i.size == 0:
        return np.zeros(0), np.zeros(0)
    a, b = np.log(f[i]), np.log(f[i + 1])
    ia, pa, pb = im[i], p[i], p[i + 1]
    for _ in range(int(n_bisect)):
        m = 0.5 * (a + b)
        pm = phi(np.exp(m))
        left = np.sign(pm.imag) * np.sign(ia) <= 0
        b = np.where(left, m, b)
        pb = np.where(left, pm, pb)
        a = np.where(left, a, m)
        ia = np.where(left, ia, pm.imag)
        pa = np.where(left, pa, pm)
    with np.errstate(invalid="ignore"):
        close = np.abs(pb - pa) <= 1e-6 * np.maximum(1.0, np.minimum(np.abs(pa), np.abs(pb)))
    close &= np.isfinite(pa) & np.isfinite(pb)
    x = 0.5 * (pa.real + pb.real)
    return np.exp(0.5 * (a + b))[close], x[close]


def _hf_capacitance(num: np.ndarray, den: np.ndarray, label: str) -> float:
    if num.size > den.size + 1:
        raise ValueError(f"{label} is improper by more than one degree (more than a capacitor at high frequency)")
    return float(num[0] / den[0]) if num.size == den.size + 1 else 0.0


def _order_at_zero(num: np.ndarray, den: np.ndarray) -> int:
    if not np.any(num):
        return 10**6  # identically zero: no term at DC
    _, kz = nonzero_roots(num)
    _, kp = nonzero_roots(den)
    return kz - kp


def _check_poles_fixed(den0: np.ndarray, den1: np.ndarray) -> None:
    """Raise unless every pole of ``Y1`` in the closed right half plane is a pole of ``Y0`` (multiplicity
    counted): otherwise the shunt's unstable pole count changes with delta and continuity does not hold."""
    p0, k0 = nonzero_roots(den0)
    p1, k1 = nonzero_roots(den1)
    if k1 > k0:
        raise ValueError(f"Y1 has {k1} poles at s = 0, Y0 only {k0}: the shunt's poles must not change with delta")
    pool = list(p0)
    for p in p1:
        if p.real < -1e-9 * abs(p):
            continue
        d = np.abs(np.array(pool, complex) - p) if pool else np.zeros(0)
        j = int(np.argmin(d)) if d.size else -1
        if j < 0 or d[j] > POLE_MATCH * max(abs(p), 1e-30):
            raise ValueError(
                f"Y1 has a pole at s = {p:.6g} 1/s (closed right half plane) that Y0 lacks: the shunt's unstable "
                "poles would change with delta; the affine criterion does not apply"
            )
        pool.pop(j)


def affine_drift_check(
    source,
    Y0,
    Y1,
    f_max: float,
    *,
    Cp: float,
    f_min: float = 1e-3,
    n_points: int = 4000,
    max_refine: int = 12,
    tol: float = 1e-9,
) -> CodriftResult:
    """Exact stable interval of ``delta`` for the loop ``Y_s + s Cp delta + Y0 + delta Y1``.

    Parameters
    ----------
    source : callable
        ``f -> Y_s`` (S) at the nominal blocked capacitance ``Cp`` (as for :func:`nyquist_check`: no DC path, no
        right-half-plane poles, tends to ``j 2 pi f Cp``).
    Y0 : OnePort or (num, den)
        The shunt at ``delta = 0`` (admittance polynomials in ``s``, rad/s).
    Y1 : OnePort or (num, den) or None
        The shunt's admittance per unit drift, S (None or ``([0], [1])``: a fixed shunt); e.g.
        ``(tracking Cn s)`` for a tracking negative capacitance ``Cn`` across the patch (:func:`tracking_split`).
        Its poles in the closed right half plane must be poles of ``Y0``.
    f_max, f_min, n_points, max_refine, tol
        Grid and tolerances of the nominal :func:`nyquist_check` (Hz; see there); its refined grid carries the
        crossing search.
    Cp : float
        Blocked capacitance of the source (F), the capacitance that drifts.

    Returns
    -------
    CodriftResult
        ``method = "affine"``.

    Raises
    ------
    TypeError, ValueError
        As :func:`nyquist_check`; ``Y1`` improper by more than one degree or with right-half-plane poles that
        ``Y0`` lacks.
    FloatingPointError
        A non-finite value of the loop functions or of a critical drift.
    """
    Cp = v.positive("Cp", Cp, "F")
    n0, d0 = shunt_polynomials(Y0)
    n1, d1 = (np.zeros(1), np.ones(1)) if Y1 is None else shunt_polynomials(Y1)
    c0 = _hf_capacitance(n0, d0, "Y0")
    c1 = _hf_capacitance(n1, d1, "Y1") if np.any(n1) else 0.0
    if np.any(n1):
        _check_poles_fixed(d0, d1)
    nominal = nyquist_check(
        source, (n0, d0), f_max, Cp=Cp, f_min=f_min, n_points=n_points, max_refine=max_refine, tol=tol
    )
    if not nominal.stable:
        return CodriftResult(nominal.status, nominal, None, None, "affine", nominal.notes)

    def F0_of(f):
        f = np.asarray(f, dtype=float)
        s = 2j * np.pi * f
        return np.asarray(source(f), dtype=complex).reshape(f.shape) + np.polyval(n0, s) / np.polyval(d0, s)

    def F1_of(f):
        f = np.asarray(f, dtype=float)
        s = 2j * np.pi * f
        return s * Cp + np.polyval(n1, s) / np.polyval(d1, s)

    f = nominal.f
    fc, xc = ratio_crossings(F0_of, F1_of, f)
    cand_f, cand_x = list(fc), list(xc)
    notes: list = []
    if Cp + c1 != 0.0:  # zero through infinity where the net high-frequency capacitance vanishes
        cand_f.append(math.inf)
        cand_x.append((Cp + c0) / (Cp + c1))
    # DC: Y_s ~ s C_lf (order 1); a real finite limit of Phi_t when F0 and F1 have the same order at s = 0
    r0 = min(1, _order_at_zero(n0, d0))
    r1 = min(1, _order_at_zero(n1, d1))
    if r0 == r1:
        x_dc = complex(F0_of(f[:1])[0] / F1_of(f[:1])[0])
        cand_f.append(0.0)
        cand_x.append(x_dc.real)
    elif r0 > r1:
        notes.append("Phi_t tends to 0 at DC: a critical drift at delta = 0 (a DC loop zero); not decided")
    d = -np.asarray(cand_x, dtype=float)
    cf = np.asarray(cand_f, dtype=float)
    if not np.all(np.isfinite(d)):
        i = int(np.flatnonzero(~np.isfinite(d))[0])
        raise FloatingPointError(f"affine_drift_check: the critical drift at {cf[i]:.10g} Hz is {d[i]!r}")
    if np.any(np.abs(d) <= DRIFT_ZERO):
        notes.append(
            "a critical drift at delta = 0 (at "
            + ", ".join(f"{x:.6g}" for x in cf[np.abs(d) <= DRIFT_ZERO])
            + " Hz): a loop zero on the j omega axis at the nominal values; not decided"
        )
    if notes:
        return CodriftResult("unconfirmed", nominal, None, None, "affine", tuple(notes))
    lo, hi = d < 0, d > 0
    rng = (
        float(np.max(d[lo])) if lo.any() else -math.inf,
        float(np.min(d[hi])) if hi.any() else math.inf,
    )
    freqs = (
        float(cf[lo][np.argmax(d[lo])]) if lo.any() else math.nan,
        float(cf[hi][np.argmin(d[hi])]) if hi.any() else math.nan,
    )
    return CodriftResult("stable", nominal, rng, freqs, "affine", ())


def tracking_split(shunt: OnePort, tracking: float = 1.0) -> tuple[tuple, tuple]:
    """``(Y0, Y1)`` of a shunt whose negative capacitors directly across its terminals track the drift.

    Each such capacitor ``Cn < 0`` becomes ``Cn (1 + tracking delta)``; the rest is fixed. So
    ``Y1 = tracking s sum(Cn)``. ``tracking = 1``: the reference capacitor is of the patch's dielectric at its
    temperature; ``tracking = 1 + mu``: its relative drift is ``(1 + mu)`` times the patch's (a mismatch of
    the temperature coefficients); 0: a fixed shunt.

    Parameters
    ----------
    shunt : OnePort
        An element tree: a negative capacitor, or a :class:`Parallel` with negative-capacitor parts.
    tracking : float
        Tracking ratio (finite).

    Returns
    -------
    Y0, Y1 : tuple of ndarray
        Admittance polynomials ``(num, den)`` in ``s`` (rad/s), S.

    Raises
    ------
    TypeError
        ``shunt`` is not a OnePort.
    ValueError
        No negative capacitor sits directly across the terminals (the dependence on ``delta`` is then not
        affine: check :func:`codrifting_shunt` drift by drift).
    """
    if not isinstance(shunt, OnePort):
        raise TypeError(f"shunt must be a OnePort; got {type(shunt).__name__}")
    tracking = v.finite("tracking", tracking)
    parts = shunt.parts if isinstance(shunt, Parallel) else (shunt,)
    Cn = sum(p.value for p in parts if isinstance(p, Element) and p.kind == "C" and p.value < 0)
    if Cn == 0:
        raise ValueError(
            "no negative capacitor directly across the shunt's terminals: the shunt is not affine in delta; check "
            "codrifting_shunt(shunt, delta) drift by drift"
        )
    return shunt_polynomials(shunt), (np.array([tracking * Cn, 0.0]), np.ones(1))


def _scale_caps(node: OnePort, factor: float) -> OnePort:
    """Every capacitor of ``node`` times ``factor`` (a NIC's reference network)."""
    if isinstance(node, Element):
        return Element("C", node.value * factor, node.name) if node.kind == "C" else node
    if isinstance(node, Series | Parallel):
        return type(node)(tuple(_scale_caps(p, factor) for p in node.parts))
    return node


def codrifting_shunt(shunt: OnePort, delta: float, tracking: float = 1.0) -> OnePort:
    """``shunt`` at the drift ``delta``: every negative capacitance scaled by ``1 + tracking delta``.

    Negative capacitors (``C`` elements with a negative value) and the capacitors in the reference network of
    each :class:`~shuntcircuit.circuits.nic.NIC` (same dielectric, same temperature) scale; resistors,
    inductors, positive capacitors outside NICs and other active one-ports are unchanged.

    Parameters
    ----------
    shunt : OnePort
        Element tree (ideal elements or realised with NICs).
    delta : float
        Relative drift of the patch capacitance (> -1).
    tracking : float
        Tracking ratio (see :func:`tracking_split`).

    Returns
    -------
    OnePort

    Raises
    ------
    TypeError, ValueError
        ``shunt`` not a OnePort, ``delta`` not finite and > -1, a scale factor ``1 + tracking delta <= 0``.
    """
    if not isinstance(shunt, OnePort):
        raise TypeError(f"shunt must be a OnePort; got {type(shunt).__name__}")
    delta = v.finite("delta", delta)
    tracking = v.finite("tracking", tracking)
    if not delta > -1.0:
        raise ValueError(f"delta must be > -1 (a positive capacitance); got {delta!r}")
    k = 1.0 + tracking * delta
    if not k > 0:
        raise ValueError(f"1 + tracking delta must be > 0; got {k!r} (tracking={tracking!r}, delta={delta!r})")

    def walk(node):
        if isinstance(node, Element):
            return Element("C", node.value * k, node.name) if node.kind == "C" and node.value < 0 else node
        if isinstance(node, NIC):
            return dataclasses.replace(node, Zn=_scale_caps(node.Zn, k))
        if isinstance(node, Series | Parallel):
            return type(node)(tuple(walk(p) for p in node.parts))
        return node

    return walk(shunt)


@dataclass(frozen=True)
class TrimState:
    """One state of a trimmed (scheduled) shunt.

    Attributes
    ----------
    label : str
        E.g. the potentiometer code.
    stable : tuple of float
        Open stable interval ``(lo, hi)`` of the drift ``delta`` (from the criterion); None if the state is
        not stable at ``delta = 0``.
    selected : tuple of float
        Closed interval ``[a, b]`` of measured drift over which the scheduler selects this state.
    """

    label: str
    stable: tuple | None
    selected: tuple

    def __post_init__(self):
        if not isinstance(self.label, str):
            raise TypeError(f"label must be a str; got {type(self.label).__name__}")
        a = v.finite("selected[0]", self.selected[0])
        b = v.finite("selected[1]", self.selected[1])
        if not a <= b:
            raise ValueError(f"selected must be an interval [a, b] with a <= b; got {self.selected!r}")
        object.__setattr__(self, "selected", (a, b))
        if self.stable is not None:
            lo, hi = float(self.stable[0]), float(self.stable[1])
            if math.isnan(lo) or math.isnan(hi) or not lo < hi:
                raise ValueError(f"stable must be an interval (lo, hi) with lo < hi; got {self.stable!r}")
            object.__setattr__(self, "stable", (lo, hi))


@dataclass(frozen=True)
class TrimScheduleResult:
    """Verdict on a trim schedule (:func:`check_trim_schedule`).

    Attributes
    ----------
    safe : bool
        Every check passed.
    states : tuple of TrimState
        The states, ordered by their selection intervals.
    step : float
        Largest drift between two updates (dimensionless).
    covered : tuple of bool
        Per state: ``lo < a - step`` and ``hi > b + step`` (stable over its selection widened by the step).
    margins : tuple of tuple of float
        Per state: ``(a - step - lo, hi - b - step)``; negative where it fails.
    overlaps : tuple of bool
        Per neighbouring pair: their stable intervals share the switching band ``[b_k - step, b_k + step]``.
    gaps : tuple of str
        Selection intervals that neither abut nor cover the required range (empty when contiguous).
    messages : tuple of str
        Why it is not safe (empty when safe).
    """

    safe: bool
    states: tuple
    step: float
    covered: tuple
    margins: tuple
    overlaps: tuple
    gaps: tuple
    messages: tuple


def midpoint_selection(centres: Sequence[float], lo: float, hi: float) -> list[tuple[float, float]]:
    """Selection intervals of a nearest-state scheduler: state ``k`` (drift centre ``centres[k]``, increasing)
    is selected between the midpoints to its neighbours; the first from ``lo``, the last up to ``hi``.

    Parameters
    ----------
    centres : sequence of float
        Drift at which each state is centred (strictly increasing).
    lo, hi : float
        The drift range the scheduler must cover (``lo < hi``).

    Returns
    -------
    list of (a, b)

    Raises
    ------
    ValueError
        ``centres`` not strictly increasing, or ``lo >= hi``.
    """
    c = np.asarray(centres, dtype=float)
    lo, hi = v.finite("lo", lo), v.finite("hi", hi)
    if c.ndim != 1 or c.size == 0 or not np.all(np.diff(c) > 0) or not np.all(np.isfinite(c)) or not lo < hi:
        raise ValueError(f"centres must be finite and strictly increasing and lo < hi; got {centres!r}, {lo}, {hi}")
    edges = np.concatenate([[lo], 0.5 * (c[1:] + c[:-1]), [hi]])
    return [(float(edges[k]), float(edges[k + 1])) for k in range(c.size)]


def check_trim_schedule(states: Sequence[TrimState], step: float, required: tuple | None = None) -> TrimScheduleResult:
    """Whether a trim schedule is safe: no drift between two updates can make the loop unstable.

    Conditions (``[a_k, b_k]`` the selection interval of state ``k``, ``(lo_k, hi_k)`` its stable interval,
    ``step`` the largest drift between two updates): (1) coverage: ``lo_k < a_k - step`` and
    ``hi_k > b_k + step`` -- once selected inside ``[a_k, b_k]`` the state stays stable until the next update;
    (2) neighbours overlap over the switching band: both stable on ``[b_k - step, b_k + step]`` (implied by
    (1) when ``b_k = a_{k+1}``; checked separately so a gap in the selections shows); (3) the selection
    intervals abut (``b_k = a_{k+1}``) and cover ``required`` (the drift range to serve, if given).

    Parameters
    ----------
    states : sequence of TrimState
        The states (any order; sorted by ``selected``).
    step : float
        Largest relative drift between two updates (>= 0), e.g. the drift rate times the update period.
    required : tuple of float, optional
        ``(lo, hi)``: the drift range the schedule must serve.

    Returns
    -------
    TrimScheduleResult

    Raises
    ------
    TypeError, ValueError
        Not TrimStates, none given, ``step`` negative or non-finite.
    """
    step = v.nonnegative("step", step)
    states = list(states)
    if not states or not all(isinstance(s, TrimState) for s in states):
        raise TypeError("states must be a non-empty sequence of TrimState")
    states.sort(key=lambda s: s.selected)
    msgs, covered, margins, overlaps, gaps = [], [], [], [], []
    for s in states:
        a, b = s.selected
        if s.stable is None:
            covered.append(False)
            margins.append((-math.inf, -math.inf))
            msgs.append(f"state {s.label}: not stable at delta = 0")
            continue
        lo, hi = s.stable
        m = (a - step - lo, hi - b - step)
        margins.append(m)
        ok = m[0] > 0 and m[1] > 0
        covered.append(ok)
        if not ok:
            msgs.append(
                f"state {s.label}: stable ({lo:+.4f}, {hi:+.4f}) does not cover its selection [{a:+.4f}, {b:+.4f}] "
                f"widened by the step {step:.4f}"
            )
    for s, t in zip(states[:-1], states[1:], strict=True):
        b, a_next = s.selected[1], t.selected[0]
        if b != a_next:
            gaps.append(f"between {s.label} and {t.label}: selections end at {b:+.4f} and start at {a_next:+.4f}")
        band = (min(b, a_next) - step, max(b, a_next) + step)
        both = [x.stable for x in (s, t)]
        ov = all(x is not None and x[0] < band[0] and x[1] > band[1] for x in both)
        overlaps.append(ov)
        if not ov:
            msgs.append(f"states {s.label} and {t.label}: not both stable over the switching band {band}")
    if required is not None:
        rlo, rhi = v.finite("required[0]", required[0]), v.finite("required[1]", required[1])
        if states[0].selected[0] > rlo or states[-1].selected[1] < rhi:
            gaps.append(
                f"selections span [{states[0].selected[0]:+.4f}, {states[-1].selected[1]:+.4f}], required "
                f"[{rlo:+.4f}, {rhi:+.4f}]"
            )
    msgs.extend(gaps)
    return TrimScheduleResult(
        safe=not msgs,
        states=tuple(states),
        step=step,
        covered=tuple(covered),
        margins=tuple(margins),
        overlaps=tuple(overlaps),
        gaps=tuple(gaps),
        messages=tuple(msgs),
    )
