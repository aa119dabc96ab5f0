"""Closed-loop stability of a shunted patch by the argument principle (no modal truncation).

The patch (Norton source admittance ``Y_s``) and the shunt (``Y_sh``) are in parallel; the loop's natural
frequencies are the zeros of ``F(s) = Y_s(s) + Y_sh(s)``. ``Y_s`` of a passive, causal host is analytic in
``Re s > 0`` and is known on the ``j omega`` axis from any mobility model (infinite plate, modal plate with
as many modes as wanted); ``Y_sh = N/D`` is a rational function whose right-half-plane (RHP) poles ``P`` are
the roots of ``D``. On the D-contour (the ``j omega`` axis closed through the right half plane)

    Z = P - W,        W = (1/pi) * net change of arg H(j omega) for omega from 0 to infinity

(conjugate symmetry gives the negative half), ``Z`` the RHP zeros of ``F``, i.e. the growing loop modes,
``W`` counted counter-clockwise. ``H`` is ``F`` normalised so that it tends to 1 at infinity and is finite and
non-zero at ``s = 0`` without adding RHP poles or zeros::

    H(s) = F(s) (s + a)^(r - 1) / (C_tot s^r),     C_tot = Cp + lim Y_sh / s,

``r`` the order of ``F`` at ``s = 0`` (1 when ``Y_sh(0) = 0``: the conserved-charge zero of a series
capacitor is excluded from the count, as in :func:`shuntcircuit.stability.assess.classify`; 0 for a shunt with DC
conductance; -1 for a DC inductive path), ``a`` a positive frequency scale. Assumptions: the source has no
DC path (``Y_s(0) = 0``: a piezoelectric patch or a capacitor), tends to ``s Cp`` at high frequency
(the blocked capacitance) and has no RHP poles (passive and causal: use an undamped or viscously damped
mobility for rigour; the constant hysteretic loss factor is not causal and only perturbs ``H`` slightly
near DC). See docs/stable_designs.md (the converged as-built check at its end).

SI units: S, F, Hz; ``s`` in rad/s.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from shuntcircuit import _validation as v
from shuntcircuit._poly import nonzero_roots, trim

__all__ = [
    "NyquistResult",
    "nyquist_check",
    "capacitor_source",
    "patch_source",
    "tabulated_source",
    "shunt_polynomials",
    "drift_crossings",
    "drift_curve",
    "refine_phase_grid",
    "note_unresolved_phase",
    "winding_count",
    "format_drift_range",
    "require_finite",
    "phase_steps",
    "merge_close",
    "F_RESOLUTION",
    "DRIFT_ZERO",
    "DRIFT_MODELS",
    "check_drift_model",
]

#: largest phase step (rad) between neighbouring frequencies after refinement
MAX_STEP = 0.25
#: the endpoint values of H must lie within this angle (rad) of the real axis
END_TOL = 0.35
#: grid frequencies closer than this (relative) are one frequency: intervals are not split below it and
#: points closer than it are merged (their logarithms may be equal in floating point)
F_RESOLUTION = 1e-12
#: a critical drift within this of 0 is at 0: a loop zero on the j omega axis at the nominal values, which the
#: winding cannot tell from a stable loop ("unconfirmed", no drift range)
DRIFT_ZERO = 1e-12
#: how a patch drifts in a drift range: "cb" its blocked capacitance alone (coupling fixed), "whole" the whole
#: patch as the temperature model moves it (``C_b`` and ``gamma^2`` by ``1 + delta``: ``Y_s -> (1 + delta) Y_s``),
#: "both" the range that holds under both
DRIFT_MODELS = ("cb", "whole", "both")


def check_drift_model(drift_model) -> str:
    """``drift_model`` if it is one of :data:`DRIFT_MODELS`, else ``ValueError`` naming it."""
    if not isinstance(drift_model, str) or drift_model not in DRIFT_MODELS:
        raise ValueError(f"drift_model must be one of {', '.join(DRIFT_MODELS)}; got {drift_model!r}")
    return drift_model


def require_finite(check: str, quantity: str, values, f) -> np.ndarray:
    """``values`` (one row per frequency of ``f``, Hz) as an array, or FloatingPointError naming the check, the
    quantity and the first frequency where it is NaN or infinite: a non-finite number is an error, never an
    input to a verdict (a winding count or a drift bound).

    Parameters
    ----------
    check : str
        The check that computes it (e.g. ``"nyquist_check"``), for the message.
    quantity : str
        What ``values`` is (e.g. ``"H"``), for the message.
    values : array_like
        Shape ``(f.size, ...)``.
    f : array_like or None
        Frequencies, Hz (None: the message gives the grid index).

    Returns
    -------
    ndarray
        ``values``.

    Raises
    ------
    FloatingPointError
        A value is NaN or infinite.
    """
    x = np.asarray(values)
    f = np.zeros(0) if f is None else np.atleast_1d(np.asarray(f, dtype=float)).ravel()
    ok = np.isfinite(x).reshape(x.shape[0], -1).all(axis=1) if x.ndim else np.atleast_1d(np.isfinite(x))
    if not np.all(ok):
        i = int(np.flatnonzero(~ok)[0])
        at = f"{f[i]:.10g} Hz" if f.size == ok.size else f"grid point {i}"
        bad = x.reshape(x.shape[0], -1)[i] if x.ndim else np.atleast_1d(x)
        raise FloatingPointError(
            f"{check}: {quantity} is not finite at {at} ({int(np.sum(~ok))} of {ok.size} frequencies; first "
            f"values {bad[:4]}): a NaN or infinity cannot enter a verdict"
        )
    return x


def phase_steps(H: np.ndarray) -> np.ndarray:
    """``|arg(H[i+1] / H[i])|`` (rad) without dividing: 0 where ``H`` is exactly 0 (then ``min |H| = 0`` makes
    the verdict "marginal")."""
    return np.abs(np.angle(H[1:] * np.conj(H[:-1])))


def merge_close(f: np.ndarray, rel: float = F_RESOLUTION) -> np.ndarray:
    """Sorted unique frequencies with every point that is within ``rel`` (relative) of its lower neighbour
    dropped: consecutive points of the result differ by more than ``rel``, so their logarithms differ."""
    f = np.unique(np.asarray(f, dtype=float))
    if f.size < 2:
        return f
    return f[np.concatenate([[True], f[1:] > f[:-1] * (1.0 + rel)])]


@dataclass(frozen=True)
class NyquistResult:
    """Outcome of :func:`nyquist_check`.

    Attributes
    ----------
    status : {"stable", "unstable", "marginal", "unconfirmed"}
        "marginal": ``H`` passes within ``tol`` of the origin on the axis (a loop mode on or next to the
        ``j omega`` axis, or ``F`` of higher order at ``s = 0``); "unconfirmed": the frequency range or the
        grid did not resolve the winding (see ``notes``).
    n_rhp_zeros : int
        ``Z = P - W``: growing loop modes (a complex pair counts 2).
    n_rhp_poles : int
        ``P``: RHP poles of ``Y_sh`` (after removing common factors of its numerator and denominator).
    winding : float
        ``W`` before rounding (its distance from an integer measures the resolution).
    hidden_rhp : ndarray
        RHP roots common to the numerator and denominator of ``Y_sh``: unstable modes invisible at the port
        (their presence makes the status "unstable" whatever ``Z``).
    order_at_zero : int
        ``r`` above.
    f : ndarray
        Frequencies (Hz) of the refined grid.
    H : ndarray
        Normalised ``H(j 2 pi f)`` on ``f``.
    min_abs_H : float
        Closest approach of ``H`` to the origin.
    notes : tuple of str
        What the grid or the frequency range did not resolve (empty when resolved).
    drift_range : tuple of float
        For a stable loop, the open interval ``(delta_lo, delta_hi)`` of relative drifts of the drifting
        capacitance (``C_drift`` of :func:`nyquist_check`, at fixed coupling) inside which the loop stays
        stable: exact to the grid's resolution (see :func:`drift_crossings`); None when the loop is not stable
        (there is no range), the same absent value as the N-patch check.
    drift_frequencies : tuple of float or None
        Frequencies (Hz) where ``delta_lo`` and ``delta_hi`` are attained (0 for the DC limit, inf for the
        high-frequency limit, nan for a side that is unbounded); None when the loop is not stable.
    """

    status: str
    n_rhp_zeros: int
    n_rhp_poles: int
    winding: float
    hidden_rhp: np.ndarray
    order_at_zero: int
    f: np.ndarray
    H: np.ndarray
    min_abs_H: float
    notes: tuple = ()
    drift_range: tuple | None = None
    drift_frequencies: tuple | None = None

    @property
    def stable(self) -> bool:
        """Whether ``status == "stable"``."""
        return self.status == "stable"

    def stable_for(self, drift: float, margin: float = 0.0) -> bool:
        """Whether the loop is stable and stays stable for every relative drift in
        ``[-drift - margin, drift + margin]`` of the drifting capacitance.

        Parameters
        ----------
        drift : float
            Relative drift (dimensionless, e.g. 0.05 for +/-5 %).
        margin : float
            Extra relative margin added to ``drift``.

        Returns
        -------
        bool
        """
        if not self.stable or self.drift_range is None:
            return False
        lo, hi = self.drift_range
        d = float(drift) + float(margin)
        return lo < -d and hi > d


def shunt_polynomials(shunt) -> tuple[np.ndarray, np.ndarray]:
    """``Y_sh = num/den`` of a shunt: the one conversion of a shunt to admittance polynomials.

    Used by this module, :mod:`.nyquist_matrix` and :mod:`.coupled` (which maps an open circuit to ``0/1``
    first).

    Parameters
    ----------
    shunt : OnePort or (num, den)
        A one-port (its ``admittance_polynomials()``) or a pair of admittance polynomial coefficients in
        ``s`` (rad/s), highest power first.

    Returns
    -------
    num, den : ndarray of float
        Without leading zeros (``num = [0.]`` for a zero admittance); the admittance is in S.

    Raises
    ------
    TypeError
        ``shunt`` is neither.
    ValueError
        Non-finite coefficients or a zero denominator.
    """
    if isinstance(shunt, tuple) and len(shunt) == 2:
        num, den = shunt
    elif hasattr(shunt, "admittance_polynomials"):
        num, den = shunt.admittance_polynomials()
    else:
        raise TypeError(
            f"shunt must be a OnePort or a (num, den) pair of admittance polynomials; got {type(shunt).__name__}"
        )
    num, den = trim(num), trim(den)
    if not np.any(den) or not np.all(np.isfinite(den)) or not np.all(np.isfinite(num)):
        raise ValueError("shunt admittance polynomials must be finite with a non-zero denominator")
    return num, den


def capacitor_source(C: float) -> Callable:
    """Source admittance of a capacitor, ``f -> j 2 pi f C``.

    Parameters
    ----------
    C : float
        Capacitance, F (> 0).

    Returns
    -------
    callable
        ``f`` (Hz, array) -> admittance (S).

    Raises
    ------
    TypeError, ValueError
        ``C`` is not finite and > 0.
    """
    C = v.positive("C", C, "F")
    return lambda f: 2j * np.pi * np.asarray(f, dtype=float) * C


def patch_source(
    plate, patch, *, mobility="infinite", damped: bool = False, cp_scale: float = 1.0, chunk: int = 2000, **kwargs
) -> Callable:
    """``f -> Y_s`` (S) of ``patch`` on ``plate`` from :func:`shuntcircuit.transducer.target.source_admittance`.

    ``damped=False`` (default) gives the causal undamped infinite plate (radiation is its only loss), which
    the argument principle needs; ``cp_scale`` multiplies the blocked capacitance only (drift of ``Cp`` at
    fixed coupling). Evaluated in chunks of ``chunk`` frequencies (the infinite-plate quadrature at high
    frequency is memory-hungry).

    Parameters
    ----------
    plate : Plate
        Host plate.
    patch : Patch
        The bonded patch.
    mobility
        See :func:`shuntcircuit.transducer.target.line_moment_mobility` (default the infinite plate).
    damped : bool
        Hysteretic damping in the infinite plate (default False: causal).
    cp_scale : float
        Factor on the blocked capacitance (> 0; 1 = nominal).
    chunk : int
        Frequencies per evaluation.
    **kwargs
        Patch-model options of ``source_admittance`` (``model``, ``arm``, ``alpha``, ``membrane``,
        ``mobility_options``).

    Returns
    -------
    callable
        ``f`` (Hz, array) -> ``Y_s`` (S), flattened.

    Raises
    ------
    TypeError, ValueError
        ``cp_scale`` not finite and > 0, or an invalid plate, patch or patch-model option.
    """
    from shuntcircuit.transducer import target

    cp_scale = v.positive("cp_scale", cp_scale)
    Cb = target.blocked_capacitance(plate, patch, **{k: x for k, x in kwargs.items() if k != "mobility_options"})

    def Y(f):
        f = np.asarray(f, dtype=float).ravel()
        out = np.empty(f.shape, complex)
        for i in range(0, f.size, chunk):
            out[i : i + chunk] = target.source_admittance(
                plate, patch, f[i : i + chunk], mobility, damped=damped, **kwargs
            )
        return out + 2j * np.pi * f * (cp_scale - 1.0) * Cb

    return Y


def drift_curve(source, shunt, f, C_drift: float) -> np.ndarray:
    """``Phi(f) = (Y_s + Y_sh) / (j 2 pi f C_drift)``: the curve whose real-axis crossings bound the stable drift.

    A crossing at ``x`` is a loop zero on the axis at drift ``-x`` (:func:`drift_crossings`). For plots
    (``shuntcircuit.plots.stability``) and inspection.

    Parameters
    ----------
    source : callable
        ``f -> Y_s`` (S), vectorised over frequencies in Hz.
    shunt : OnePort or (num, den)
        The shunt (admittance polynomials in ``s``, rad/s).
    f : float or array_like
        Frequencies, Hz (> 0).
    C_drift : float
        The drifting capacitance, F (> 0).

    Returns
    -------
    ndarray of complex
        ``Phi`` (dimensionless), shape of ``f``.

    Raises
    ------
    TypeError, ValueError
        Invalid ``f``, ``C_drift`` or ``shunt`` (see :func:`shunt_polynomials`).
    """
    f = v.frequency(f)
    C_drift = v.positive("C_drift", C_drift, "F")
    num, den = shunt_polynomials(shunt)
    s = 2j * np.pi * f
    F = np.asarray(source(f), dtype=complex).reshape(f.shape) + np.polyval(num, s) / np.polyval(den, s)
    return F / (s * C_drift)


def drift_crossings(
    F_of: Callable, f: np.ndarray, F: np.ndarray, C_drift: float, n_bisect: int = 40, D_of: Callable | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Real-axis crossings of ``Phi(f) = F / (j 2 pi f C_drift)`` on the grid ``f`` (Hz).

    ``F = Y_s + Y_sh`` (S) sampled at ``f``; ``F_of`` evaluates it at new frequencies. A drift
    ``C_drift -> C_drift (1 + delta)`` turns ``F`` into ``F + delta s C_drift = s C_drift (Phi + delta)``, so
    a loop zero sits on the ``j omega`` axis exactly where ``Phi = -delta``: each crossing of the real axis
    by ``Phi`` at ``x`` bounds the stable drift at ``delta = -x``. Every sign change of ``Im Phi`` between
    neighbours is refined by ``n_bisect`` bisections in log-frequency; one where ``Phi`` passes through
    infinity (a pole of ``F`` on the axis) instead of the real axis is dropped.

    Parameters
    ----------
    F_of : callable
        ``f -> F`` (S), vectorised over frequencies in Hz.
    f : ndarray
        Grid, Hz (increasing).
    F : ndarray of complex
        ``F`` on ``f``, S.
    C_drift : float
        The drifting capacitance, F.
    n_bisect : int
        Bisection steps per crossing.
    D_of : callable, optional
        ``f -> D`` (S): the drifting admittance, ``Phi = F / D`` (default ``j 2 pi f C_drift``; the source ``Y_s``
        itself for a drift of the whole patch, ``F + delta Y_s``).

    Returns
    -------
    f_cross, x_cross : ndarray
        Crossing frequencies (Hz) and the real parts ``x`` of ``Phi`` there.
    """
    f = np.asarray(f, dtype=float)
    if D_of is None:

        def D_of(fx):
            return 2j * np.pi * fx * C_drift

    phi = F / D_of(f)
    im = phi.imag
    i = np.flatnonzero((im[:-1] == 0.0) | (np.sign(im[:-1]) * np.sign(im[1:]) < 0))
    if i.size == 0:
        return np.zeros(0), np.zeros(0)
    a, b = np.log(f[i]), np.log(f[i + 1])
    ia, pa, pb = im[i], phi[i], phi[i + 1]
    for _ in range(int(n_bisect)):
        m = 0.5 * (a + b)
        fm = np.exp(m)
        pm = np.asarray(F_of(fm), dtype=complex) / D_of(fm)
        left = np.sign(pm.imag) * np.sign(ia) <= 0
        b = np.where(left, m, b)
        pb = np.where(left, pm, pb)
        a = np.where(left, a, m)
        ia = np.where(left, ia, pm.imag)
        pa = np.where(left, pa, pm)
    # a genuine crossing closes up; a passage through infinity does not
    ok = np.abs(pb - pa) <= 1e-6 * np.maximum(1.0, np.minimum(np.abs(pa), np.abs(pb)))
    x = 0.5 * (pa.real + pb.real)
    return np.exp(0.5 * (a + b))[ok], x[ok]


def tabulated_source(f, Y, Cp: float, *, tail_exponent: float | None = None) -> Callable:
    """A source admittance ``f -> Y_s`` (S) interpolated from samples ``Y`` at the frequencies ``f`` (Hz).

    For sweeps that evaluate many shunts on one host (design searches): the expensive source (e.g. the
    infinite plate up to GHz) is computed once. The smooth ratio ``Y_s / (j 2 pi f Cp) - 1`` (the
    plate's share relative to the blocked capacitance ``Cp``, F) is interpolated by cubic splines in
    ``log f``; the capacitive part is exact. Frequencies outside ``[f[0], f[-1]]`` raise ``ValueError``.
    ``f`` must be strictly increasing and positive; use a grid dense enough for the resonances of ``Y``
    (a modal source needs its peaks resolved; the undamped infinite plate is smooth: 60 points per decade
    interpolate its share to 3e-5 below 100 kHz; above, the share ripples with the patch's edge-to-edge
    interference and the same grid resolves it to ~1 %, i.e. to < 1e-5 of ``Y_s``).

    ``tail_exponent = p`` continues the ratio above ``f[-1]`` as ``ratio(f[-1]) (f[-1] / f)^p`` instead of
    raising (the infinite plate's share decays like ``f^(-1/2)``, measured between 1 MHz and 1 GHz; the
    Kirchhoff model is not valid there anyway, and its share is below 0.2 % of ``j omega Cp``).

    Parameters
    ----------
    f : array_like
        Sample frequencies, Hz (1-D, strictly increasing, > 0, at least 4).
    Y : array_like of complex
        Source admittance at ``f``, S (finite).
    Cp : float
        Blocked capacitance of the source, F (> 0).
    tail_exponent : float, optional
        Decay exponent ``p`` (>= 0) of the share above ``f[-1]``.

    Returns
    -------
    callable
        ``f`` (Hz, array) -> ``Y_s`` (S); raises ``ValueError`` outside the tabulated range.

    Raises
    ------
    TypeError, ValueError
        ``Cp`` not finite and > 0, shapes that differ or are too short, a grid that is not positive and
        strictly increasing, non-finite ``Y``, or a negative ``tail_exponent``.
    """
    from scipy.interpolate import CubicSpline

    f = np.asarray(f, dtype=float).ravel()
    Y = np.asarray(Y, dtype=complex).ravel()
    Cp = v.positive("Cp", Cp, "F")
    if f.size < 4 or f.shape != Y.shape:
        raise ValueError(f"f and Y must be 1-D of equal length >= 4; got {f.shape} and {Y.shape}")
    if not (np.all(f > 0) and np.all(np.diff(f) > 0) and np.all(np.isfinite(Y))):
        raise ValueError("f must be positive and strictly increasing, Y finite")
    ratio = Y / (2j * np.pi * f * Cp) - 1.0
    lf = np.log(f)
    sr, si = CubicSpline(lf, ratio.real), CubicSpline(lf, ratio.imag)
    lo, hi = f[0], f[-1]

    p = None if tail_exponent is None else v.nonnegative("tail_exponent", tail_exponent)
    top = complex(ratio[-1])

    def Ys(fq):
        fq = np.asarray(fq, dtype=float)
        if fq.size and (np.min(fq) < lo * (1 - 1e-12) or (p is None and np.max(fq) > hi * (1 + 1e-12))):
            raise ValueError(
                f"frequency outside the tabulated range [{lo:.6g}, {hi:.6g}] Hz: "
                f"[{np.min(fq):.6g}, {np.max(fq):.6g}] Hz"
            )
        x = np.log(np.clip(fq, lo, hi))
        rq = sr(x) + 1j * si(x)
        if p is not None:
            rq = np.where(fq > hi, top * (hi / np.maximum(fq, hi)) ** p, rq)
        return 2j * np.pi * fq * Cp * (1.0 + rq)

    return Ys


def refine_phase_grid(
    f: np.ndarray, H_of: Callable, max_refine: int, notes: list, check: str = "nyquist_check"
) -> tuple[np.ndarray, np.ndarray]:
    """A normalised loop function on a grid refined until its phase is resolved.

    Every interval whose phase step exceeds ``MAX_STEP`` (rad) is bisected in log frequency, up to
    ``max_refine`` rounds; intervals narrower than ``2 F_RESOLUTION`` (relative) are not split (their midpoint
    would coincide with an end in floating point).

    Parameters
    ----------
    f : ndarray
        Initial grid, Hz (increasing).
    H_of : callable
        ``f -> H`` (complex, vectorised over frequencies in Hz).
    max_refine : int
        Refinement rounds.
    notes : list of str
        Appended to when phase steps above ``MAX_STEP`` remain (see :func:`note_unresolved_phase`).
    check : str
        Name of the calling check, for error messages.

    Returns
    -------
    f, H : ndarray
        The refined grid (Hz) and ``H`` on it.

    Raises
    ------
    FloatingPointError
        ``H`` is NaN or infinite at a grid frequency.
    """
    f = merge_close(f)
    H = require_finite(check, "H (normalised loop function)", H_of(f), f)
    for _ in range(max_refine):
        bad = np.flatnonzero((phase_steps(H) > MAX_STEP) & (f[1:] / f[:-1] - 1.0 >= 2.0 * F_RESOLUTION))
        if bad.size == 0:
            break
        fm = np.sqrt(f[bad] * f[bad + 1])
        Hm = require_finite(check, "H (normalised loop function)", H_of(fm), fm)
        f = np.insert(f, bad + 1, fm)
        H = np.insert(H, bad + 1, Hm)
    note_unresolved_phase(f, H, max_refine, notes)
    return f, H


def note_unresolved_phase(f: np.ndarray, H: np.ndarray, max_refine: int, notes: list) -> None:
    """Append to ``notes`` what the refined grid ``f`` (Hz) leaves unresolved in the phase of ``H``: steps above
    ``MAX_STEP`` after ``max_refine`` rounds, or (a "cannot decide" case) a step across an interval that cannot
    be split any more, where ``H`` passes next to the origin (a loop zero on or next to the axis)."""
    bad = phase_steps(H) > MAX_STEP
    if not np.any(bad):
        return
    narrow = f[1:] / f[:-1] - 1.0 < 2.0 * F_RESOLUTION
    if np.any(bad & narrow):
        i = int(np.flatnonzero(bad & narrow)[0])
        notes.append(
            f"the phase of H jumps by {float(phase_steps(H[i : i + 2])[0]):.3g} rad within a frequency interval "
            f"narrower than {F_RESOLUTION:g} (relative) at {f[i]:.10g} Hz: H passes next to the origin there "
            "(a loop zero on or next to the j omega axis, or a shunt pole on it); not decided"
        )
    if np.any(bad & ~narrow):
        notes.append(f"phase steps above {MAX_STEP} rad remain after {max_refine} refinements")


def winding_count(
    H: np.ndarray,
    P: int,
    n_hidden_rhp: int,
    closeness: float,
    tol: float,
    notes: list,
    *,
    f: np.ndarray | None = None,
    check: str = "winding count",
) -> tuple[float, int, str]:
    """Winding of ``H`` over ``0 < f < infinity``, the count ``Z = P - W`` and the status.

    Parameters
    ----------
    H : ndarray
        Normalised loop function on a refined grid (real at DC, tending to 1 at the top).
    P : int
        Right-half-plane poles of the shunts.
    n_hidden_rhp : int
        Right-half-plane modes the port does not see (any makes the status "unstable").
    closeness : float
        How near the loop comes to singular on the axis (``min |H|``, or a singular value).
    tol : float
        ``closeness`` below this is "marginal".
    notes : list of str
        Appended to with what the grid did not resolve.
    f : ndarray, optional
        The grid (Hz) of ``H``, for error messages.
    check : str
        Name of the calling check, for error messages.

    Returns
    -------
    W : float
        Counter-clockwise winding in half turns of the full D-contour (before rounding).
    Z : int
        Growing loop modes, ``P - round(W)``.
    status : {"stable", "unstable", "marginal", "unconfirmed"}

    Raises
    ------
    FloatingPointError
        ``H`` or ``closeness`` is NaN (or infinite): never a verdict.
    """
    H = np.asarray(H)
    require_finite(check, "H (normalised loop function)", H, f)
    if not math.isfinite(float(closeness)):
        raise FloatingPointError(
            f"{check}: the closeness of the loop to singular on the axis is {closeness!r}: a NaN or "
            "infinity cannot enter a verdict"
        )
    ph = np.unwrap(np.angle(H))
    # DC: H is real there; at infinity H -> 1
    start = 0.0 if H[0].real > 0 else math.pi
    if abs(math.remainder(float(ph[0]) - start, 2 * math.pi)) > END_TOL:
        notes.append(f"H(f_min) = {H[0]:.4g} is not near the real axis: lower f_min")
    if abs(float(np.angle(H[-1]))) > END_TOL or abs(H[-1] - 1.0) > 0.5:
        notes.append(f"H(f_max) = {H[-1]:.4g} is not near 1: raise f_max")
    # endpoint corrections: from the exact real DC direction to H(f_min), from H(f_max) to 1
    total = (ph[-1] - ph[0]) + math.remainder(float(ph[0]) - start, 2 * math.pi) - float(np.angle(H[-1]))
    W = total / math.pi
    Z = P - int(round(W))
    if abs(W - round(W)) > 0.05:
        notes.append(f"winding {W:.4f} is not close to an integer")
    if notes:
        status = "unconfirmed"
    elif closeness < tol:
        status = "marginal"
    elif Z > 0 or n_hidden_rhp:
        status = "unstable"
    else:
        status = "stable"
    if Z < 0:
        notes.append(f"negative count Z = {Z}: the source has RHP poles or the assumptions do not hold")
        status = "unconfirmed"
    return float(W), Z, status


#: a shunt pole with ``|Re p| <= AXIS_POLE |p|`` lies on the j omega axis (the contour passes through it)
AXIS_POLE = 1e-12


def _axis_poles(poles: np.ndarray) -> np.ndarray:
    """Frequencies (Hz) of the non-zero poles on the ``j omega`` axis (upper half), sorted."""
    p = np.asarray(poles, complex)
    p = p[(np.abs(p) > 0) & (np.abs(p.real) <= AXIS_POLE * np.abs(p)) & (p.imag > 0)]
    return np.sort(p.imag / (2.0 * math.pi))


def nyquist_check(
    source,
    shunt,
    f_max: float,
    *,
    Cp: float,
    f_min: float = 1e-3,
    n_points: int = 4000,
    max_refine: int = 12,
    tol: float = 1e-9,
    C_drift: float | None = None,
    drift_model: str = "cb",
) -> NyquistResult:
    """Count the growing modes of a patch (source admittance ``source``) shunted by ``shunt``.

    Parameters
    ----------
    source : callable
        ``f -> Y_s(j 2 pi f)`` (S), vectorised over an array of frequencies in Hz (e.g.
        :func:`patch_source`, :func:`capacitor_source`, or a modal sum). Must have no DC path, no RHP poles,
        and tend to ``j 2 pi f Cp``.
    shunt : OnePort or (num, den)
        The shunt's admittance (polynomials in ``s``, rad/s), e.g. a :func:`shuntcircuit.circuits.realise`
        tree with single-pole op-amps.
    f_max : float
        Highest frequency of the grid, Hz; must be high enough that ``H`` is back near 1 (a few times above
        the op-amps' gain-bandwidth product for an as-built circuit); checked.
    Cp : float
        High-frequency capacitance of the source (F), the patch's blocked capacitance.
    f_min : float
        Lowest frequency, Hz (``H`` must be near its real DC value there; checked).
    n_points : int
        Initial log-spaced grid (>= 100); intervals whose phase step exceeds ``MAX_STEP`` are bisected up to
        ``max_refine`` times.
    max_refine : int
        Refinement rounds of the grid.
    tol : float
        ``|H|`` below this counts as passing through the origin ("marginal").
    C_drift : float or None
        The capacitance whose relative drift ``drift_range`` reports (F; default ``Cp``).
    drift_model : {"cb", "whole", "both"}
        "cb" (default): ``C_drift`` drifts alone (``F + delta s C_drift``); "whole": the whole patch drifts
        (``C_b`` and ``gamma^2`` by ``1 + delta``, so ``F + delta Y_s``: crossings of ``F / Y_s``, the DC limit
        ``(C_LF + C_sh) / C_LF``); "both": the range that holds under both (:data:`DRIFT_MODELS`).

    Returns
    -------
    NyquistResult
        Status, count ``Z = P - W``, the refined grid and ``H``, and for a stable loop the exact drift range.

    Raises
    ------
    TypeError
        ``source`` is not callable, or ``shunt`` is neither a OnePort nor ``(num, den)``.
    ValueError
        ``f_min``/``f_max``/``Cp``/``C_drift`` not finite and > 0, ``f_min >= f_max``, ``n_points`` not an
        integer >= 100, invalid shunt polynomials, a shunt admittance improper by more than one degree, or
        ``Cp`` plus the shunt's high-frequency capacitance equal to zero.
    FloatingPointError
        ``Y_s + Y_sh`` (hence ``H``), the winding or a critical drift is NaN or infinite at a grid frequency
        (the message names the quantity and the frequency): an error, never a verdict.

    Notes
    -----
    Degenerate loops the grid cannot decide are "unconfirmed" (with a note, and no drift range), never
    "stable": a shunt pole on the ``j omega`` axis, a phase jump of ``H`` inside an interval narrower than
    ``F_RESOLUTION``, a critical drift at ``delta = 0`` (within ``DRIFT_ZERO``). ``H`` exactly 0 at a grid point
    is a loop zero on the axis: "marginal".
    """
    if not callable(source):
        raise TypeError(f"source must be a callable f -> Y_s (S); got {type(source).__name__}")
    f_max = v.positive("f_max", f_max, "Hz")
    f_min = v.positive("f_min", f_min, "Hz")
    if not f_min < f_max:
        raise ValueError(f"f_min must be < f_max; got f_min={f_min!r} Hz, f_max={f_max!r} Hz")
    Cp = v.positive("Cp", Cp, "F")
    C_d = Cp if C_drift is None else v.positive("C_drift", C_drift, "F")
    drift_model = check_drift_model(drift_model)
    if isinstance(n_points, bool) or not isinstance(n_points, int | np.integer) or n_points < 100:
        raise ValueError(f"n_points must be an integer >= 100; got {n_points!r}")
    num, den = shunt_polynomials(shunt)

    # common factors of num/den: hidden modes (not seen by the port); the RHP ones are reported
    zr, kz = nonzero_roots(num)
    pr, kp = nonzero_roots(den)
    scale = max(float(np.max(np.abs(np.concatenate([zr, pr, [1.0]])))), 1.0)
    hidden, poles = [], list(pr)
    for z in zr:
        if poles:
            d = np.abs(np.array(poles) - z)
            j = int(np.argmin(d))
            if d[j] <= 1e-7 * max(abs(z), 1e-9 * scale):
                hidden.append(poles.pop(j))
    hidden = np.array(hidden, complex)
    hidden_rhp = hidden[hidden.real > 1e-9 * np.maximum(np.abs(hidden), 1.0)]
    P = int(np.sum(np.array(poles, complex).real > 0)) if poles else 0

    c_sh = num[0] / den[0] if num.size == den.size + 1 else 0.0
    if num.size > den.size + 1:
        raise ValueError(
            "shunt admittance is improper by more than one degree (more than a capacitor at high frequency)"
        )
    C_tot = Cp + c_sh
    if abs(C_tot) <= 1e-12 * Cp:
        raise ValueError(
            f"Cp + the shunt's high-frequency capacitance is zero ({Cp:.6g} F + "
            f"{c_sh:.6g} F): the loop has no capacitive limit; the check needs one"
        )
    m = kz - kp
    r = 1 if m >= 1 else m
    a = 2.0 * math.pi * math.sqrt(f_min * f_max)

    def F_of(f):
        s = 2j * np.pi * f
        F = np.asarray(source(f), dtype=complex).reshape(f.shape) + np.polyval(num, s) / np.polyval(den, s)
        return require_finite("nyquist_check", "Y_s + Y_sh", F, f)

    def H_of(f):
        s = 2j * np.pi * f
        return F_of(f) * (s + a) ** (r - 1) / (C_tot * s**r)

    notes: list = []
    axis = _axis_poles(np.array(poles, complex))
    if axis.size:
        notes.append(
            "the shunt has a pole on the j omega axis at "
            + ", ".join(f"{x:.6g}" for x in axis)
            + " Hz: the contour passes through it (it would need an indentation); not decided"
        )
    f, H = refine_phase_grid(np.geomspace(f_min, f_max, int(n_points)), H_of, max_refine, notes)
    min_abs = float(np.min(np.abs(H)))
    W, Z, status = winding_count(H, P, hidden_rhp.size, min_abs, tol, notes, f=f, check="nyquist_check")
    drift_range = drift_f = None
    if status == "stable":
        F = H * C_tot * (2j * np.pi * f) ** r / (2j * np.pi * f + a) ** (r - 1)
        cand_f, cand_x = [], []

        def Ys_of(fx):
            return np.asarray(source(fx), dtype=complex).reshape(np.shape(fx))

        for whole in {"cb": (False,), "whole": (True,), "both": (False, True)}[drift_model]:
            fc, xc = drift_crossings(F_of, f, F, C_d, D_of=Ys_of if whole else None)
            cand_f += list(fc)
            cand_x += list(xc)
            cand_f.append(math.inf)
            cand_x.append(C_tot / (Cp if whole else C_d))  # high-frequency limit (Y_s -> s Cp)
            if r == 1:  # F ~ s C_LF at DC: Phi tends to a real limit
                cand_f.append(0.0)
                D0 = Ys_of(f[:1])[0] if whole else 2j * np.pi * f[0] * C_d
                cand_x.append(float((F[0] / D0).real))
        d = -np.asarray(cand_x, dtype=float)
        cf = np.asarray(cand_f, dtype=float)
        if not np.all(np.isfinite(d)):
            i = int(np.flatnonzero(~np.isfinite(d))[0])
            raise FloatingPointError(
                f"nyquist_check: the critical drift at {cf[i]:.10g} Hz is {d[i]!r}: a NaN or infinity cannot "
                "bound the drift range"
            )
        if np.any(np.abs(d) <= DRIFT_ZERO):
            # a real-axis crossing of Phi at 0 is a loop zero on the j omega axis at the nominal values (or the
            # DC limit at 0: a double zero of F at s = 0): the winding said "stable", the crossing says
            # "marginal"; the grid cannot tell which, so neither is reported
            notes.append(
                "drift: a critical drift at delta = 0 (at "
                + ", ".join(f"{x:.6g}" for x in cf[np.abs(d) <= DRIFT_ZERO])
                + " Hz): a loop zero on the j omega axis (or a double zero at s = 0) at the nominal values; "
                "not decided"
            )
            status = "unconfirmed"
        else:
            lo, hi = d < 0, d > 0
            drift_range = (
                float(np.max(d[lo])) if lo.any() else -math.inf,
                float(np.min(d[hi])) if hi.any() else math.inf,
            )
            drift_f = (
                float(cf[lo][np.argmax(d[lo])]) if lo.any() else math.nan,
                float(cf[hi][np.argmin(d[hi])]) if hi.any() else math.nan,
            )
    return NyquistResult(
        status=status,
        n_rhp_zeros=Z,
        n_rhp_poles=P,
        winding=float(W),
        hidden_rhp=hidden_rhp,
        order_at_zero=r,
        f=v.readonly(f),
        H=v.readonly(H),
        min_abs_H=min_abs,
        notes=tuple(notes),
        drift_range=drift_range,
        drift_frequencies=drift_f,
    )


def format_drift_range(drift_range, percent: bool = False) -> str:
    """``"-0.0544 .. +0.0545"`` (or ``"-5.44% .. +5.45%"``) for a drift range; ``"none (not stable)"`` for
    None, the absent value of :attr:`NyquistResult.drift_range` and of the N-patch check. A NaN bound raises
    FloatingPointError: it is an error, never a range to print."""
    if drift_range is None:
        return "none (not stable)"
    lo, hi = drift_range
    if math.isnan(lo) or math.isnan(hi):
        raise FloatingPointError(f"drift range {drift_range!r} holds a NaN: an error, not a range")
    return f"{lo:+.2%} .. {hi:+.2%}" if percent else f"{lo:+.4f} .. {hi:+.4f}"
