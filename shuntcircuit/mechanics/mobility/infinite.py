"""Infinite thin plate: point-force Green's function, point-moment rotation (Eq. 23, corrected), effective
point-moment mobility (Eqs. 24-26) and the effective line-moment mobility of a rectangular patch (Eq. 27).

Conventions (see ``docs/mobility_infinite.md`` for the derivations and the departures from the paper's print):

* Kirchhoff plate ``D lap^2 w - omega^2 rho h w = q``, time factor ``exp(j omega t)``, SI units.
* Damping: hysteretic, ``D -> D (1 + j eta)`` (``damped=True``, the default) which makes ``k_B`` complex with
  ``Im k_B < 0``; ``damped=False`` uses the real ``D`` and ``k_B`` of the paper.
* A *moment with arm along the unit vector e* at ``r0`` is a force couple ``+F`` at ``r0 + (d/2) e`` and ``-F`` at
  ``r0 - (d/2) e``, ``M = F d``; its work-conjugate rotation is the slope ``e . grad w``. Hence a rotation response
  per unit moment is ``(e_r . grad_r)(e_s . grad_r0) G(|r - r0|)`` with ``G`` the point-force Green's function.
* Line-moment mobility of a patch (the single quantity the toolkit uses): a uniform line-moment density ``m``
  (N m/m) on the four edges, arm along each edge's outward normal; ``Theta`` = edge integral of the outward-normal
  slope (rad m); ``Y_L = j omega Theta / m`` in m/(N s).
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from scipy import special

from shuntcircuit import _validation as v
from shuntcircuit.mechanics.plate import Plate, footprint

__all__ = [
    "point_force_mobility_infinite",
    "point_force_green_infinite",
    "point_moment_rotation_infinite",
    "effective_point_moment_mobility_infinite",
    "line_moment_mobility_infinite",
]

_GAMMA = np.euler_gamma
_SMALL_Z = 1.5  # below this |k r| the Bessel combinations are summed as power series (no 1/z cancellation)
_SERIES_ZMAX = 12.0  # |k_B| * patch diagonal up to which Y_L is summed from the distance-moment series
_N_SERIES = 40  # terms of that series: (6^2)^m / (m!)^2 < 1e-21 at m = 40
_N_MOMENT_NODES = 96  # Gauss-Legendre nodes per radial interval for the frequency-independent moments


def _check_plate(plate) -> Plate:
    if not isinstance(plate, Plate):
        raise TypeError(f"plate must be a shuntcircuit.mechanics.plate.Plate; got {type(plate).__name__}")
    return plate


def _check_distance(r) -> np.ndarray:
    r = np.asarray(r, dtype=float)
    if np.any(~np.isfinite(r)) or np.any(r < 0):
        raise ValueError(f"r must be finite and >= 0 m; got minimum {np.min(r)!r}")
    return r


def _rigidity(plate: Plate, damped: bool):
    return plate.D_complex if damped else plate.D


# ---------------------------------------------------------------------------------------------------------
# Bessel combinations. F(z) = H0^(2)(z) - (2j/pi) K0(z) is the radial shape of the Green's function.
#   F'(z)  = -Q1(z),   Q1 = H1^(2) - (2j/pi) K1
#   F''(z) = -P2(z),   P2 = H0^(2) + (2j/pi) K0 - Q1/z      (note the + sign on K0: K0'' = K0 + K1/z)
# Power series (from the ascending series of J0, Y0, I0, K0, DLMF 10.8.1-2, 10.31.2), with
# t_m = (z/2)^{2m} / (m!)^2, L = log(z/2), H_m the harmonic number, [odd] = 1 for odd m:
#   F(z) = sum_m t_m [ (-1)^m + (4j/pi) [odd] (L + gamma - H_m) ]
# ---------------------------------------------------------------------------------------------------------

_M_SMALL = 16  # (0.75^2)^m/(m!)^2 < 1e-27 at m = 16


def _series_coeffs(n):
    m = np.arange(n, dtype=float)
    harm = np.concatenate(([0.0], np.cumsum(1.0 / m[1:])))
    odd = (np.arange(n) % 2 == 1).astype(float)
    return m, harm, odd


def _series_F_dF_ddF(z):
    """F, F'/z and F'' by their ascending series; accurate for |z| <= ~2."""
    m, harm, odd = _series_coeffs(_M_SMALL)
    z = np.asarray(z, dtype=complex)
    L = np.log(z / 2)[..., None]
    w = (z / 2) ** 2
    # t_m = w^m / (m!)^2 ; u_m = t_m / z^2 = w^(m-1) / (4 (m!)^2)   (m >= 1)
    fact2 = np.array([math.factorial(int(k)) ** 2 for k in m], dtype=float)
    wp = w[..., None] ** m  # w^m
    t = wp / fact2
    sign = np.where(np.arange(_M_SMALL) % 2 == 0, 1.0, -1.0)
    F = np.sum(t * (sign + 4j / np.pi * odd * (L + _GAMMA - harm)), axis=-1)
    wm1 = np.where(m >= 1, w[..., None] ** np.maximum(m - 1, 0), 0.0)
    u = wm1 / (4.0 * fact2)
    a = 2 * m * sign + 4j / np.pi * odd * (2 * m * (L + _GAMMA - harm) + 1.0)  # F' = sum (t_m/z) a_m
    dF_over_z = np.sum(u * a, axis=-1)
    ddF = np.sum(u * ((2 * m - 1) * a + 4j / np.pi * odd * 2 * m), axis=-1)
    return F, dF_over_z, ddF


def _bessel_F_Q1z_P2(z):
    """``F(z)``, ``Q1(z)/z`` and ``P2(z)`` for complex ``z`` (array); series near 0, scipy elsewhere.

    ``z = 0`` gives ``F = 1`` and infinite ``Q1/z``, ``P2`` (the logarithmic singularity of a point moment).
    """
    z = np.asarray(z, dtype=complex)
    F = np.empty(z.shape, complex)
    Q1z = np.empty(z.shape, complex)
    P2 = np.empty(z.shape, complex)
    small = np.abs(z) < _SMALL_Z
    zero = z == 0
    big = ~small
    if np.any(big):
        zb = z[big]
        h0 = special.hankel2(0, zb)
        h1 = special.hankel2(1, zb)
        k0 = special.kv(0, zb)
        k1 = special.kv(1, zb)
        q1 = h1 - 2j / np.pi * k1
        F[big] = h0 - 2j / np.pi * k0
        Q1z[big] = q1 / zb
        P2[big] = h0 + 2j / np.pi * k0 - q1 / zb
    sm = small & ~zero
    if np.any(sm):
        f, dfz, ddf = _series_F_dF_ddF(z[sm])
        F[sm] = f
        Q1z[sm] = -dfz
        P2[sm] = -ddf
    if np.any(zero):
        F[zero] = 1.0
        Q1z[zero] = np.inf
        P2[zero] = np.inf
    return F, Q1z, P2


# ---------------------------------------------------------------------------------------------------------
# Point force
# ---------------------------------------------------------------------------------------------------------


def point_force_mobility_infinite(plate, damped: bool = False):
    """Driving-point force mobility of the infinite thin plate, ``1 / (8 sqrt(D rho h))``, m/(N s).

    Parameters
    ----------
    plate : Plate
        The plate (``D``, ``rho h``; ``eta`` if ``damped``).
    damped : bool
        False (default): the classical real value with the real ``D``. True: ``D (1 + j eta)`` (complex).

    Returns
    -------
    float or complex
        Mobility, m/(N s); frequency independent.

    Raises
    ------
    TypeError
        ``plate`` is not a :class:`~shuntcircuit.mechanics.plate.Plate`.
    """
    plate = _check_plate(plate)
    D = _rigidity(plate, damped)
    y = 1.0 / (8.0 * np.sqrt(D * plate.mass_per_area))
    return complex(y) if damped else float(y)


def point_force_green_infinite(plate, f, r, damped: bool = True) -> np.ndarray:
    """Point-force Green's function of the infinite plate: displacement per force at distance ``r``, m/N.

    ``G(r) = -j / (8 k^2 D) [H0^(2)(k r) - (2j/pi) K0(k r)]``, which solves
    ``(lap^2 - k^4) G = delta / D`` with outgoing (``exp(-j k r)``) waves for ``exp(j omega t)``;
    ``G(0) = -j / (8 k^2 D)`` so that ``j omega G(0) = 1 / (8 sqrt(D rho h))``.

    Parameters
    ----------
    plate : Plate
        The plate.
    f : float or array_like
        Frequency, Hz (> 0).
    r : float or array_like
        Distance, m (>= 0); broadcast against ``f``.
    damped : bool
        Use ``D (1 + j eta)`` (default) or the real ``D``.

    Returns
    -------
    ndarray of complex
        ``G``, m/N, shape ``broadcast(f, r)``.

    Raises
    ------
    TypeError
        ``plate`` is not a Plate, or ``f`` is not numeric.
    ValueError
        ``f`` is not a valid frequency (non-empty, finite, > 0 Hz) or ``r`` is negative or non-finite.
    """
    plate = _check_plate(plate)
    f = v.frequency(f)
    r = _check_distance(r)
    D = _rigidity(plate, damped)
    k = plate.wavenumber(f, damped=damped)
    k, r = np.broadcast_arrays(k, r)
    F, _, _ = _bessel_F_Q1z_P2(k * r)
    return -1j / (8.0 * k**2 * D) * F


# ---------------------------------------------------------------------------------------------------------
# Point moment, Eq. (23)
# ---------------------------------------------------------------------------------------------------------


def _rotation_kernel(D, k, R, alpha, phi_s, phi_r):
    """Slope along angle ``phi_r`` at the receiver per unit moment with arm at angle ``phi_s`` (rad/(N m)).

    ``R``, ``alpha``: distance and direction angle of (receiver - source). Broadcasts.
    Hessian of the radial ``g = c F(k R)``: ``g'' e_R e_R + (g'/R)(I - e_R e_R)``; with ``c k^2 = -j/(8D)``
    the rotation is ``-(j/(8D)) [P2 cos(a-phi_s) cos(a-phi_r) + (Q1/z) sin(a-phi_s) sin(a-phi_r)]``.
    """
    _, Q1z, P2 = _bessel_F_Q1z_P2(k * R)
    return (
        -1j
        / (8.0 * D)
        * (P2 * np.cos(alpha - phi_s) * np.cos(alpha - phi_r) + Q1z * np.sin(alpha - phi_s) * np.sin(alpha - phi_r))
    )


def point_moment_rotation_infinite(plate, f, r, alpha, beta, beta_p, damped: bool = True) -> np.ndarray:
    """Rotation per unit point moment on the infinite plate, Eq. (23) with its misprint corrected, rad/(N m).

    In the paper's notation::

        theta/M = (1/(j omega)) (omega/(8 D)) { sin(alpha-beta_p) sin(alpha-beta) [H0 + (2j/pi) K0 - Q1/z]
                                               + cos(alpha-beta_p) cos(alpha-beta) Q1/z },
        Q1 = H1^(2)(z) - (2j/pi) K1(z),  z = k_B r.

    The print has ``H0 - j (2/pi) K0`` in the first bracket; the differentiated Green's function gives ``+``
    (``K0`` solves the *modified* Bessel equation). Multiply by ``j omega`` for a mobility (1/(N s)).

    Sign conventions (time factor ``exp(j omega t)``):

    * ``alpha``: angle from the x axis of the vector from the moment (source) to the response point.
    * ``beta``: angle from the x axis of the moment *vector* (its axis). The force couple that realises it has
      its arm along ``beta + pi/2``, i.e. ``+F`` at ``r0 + (d/2)(-sin beta, cos beta)``.
    * ``beta_p``: axis of the measured rotation; the rotation is the slope ``dw/ds`` along the direction
      ``beta_p + pi/2`` (Eq. 34: ``Psi = -sin(beta_p) dphi/dx + cos(beta_p) dphi/dy``).

    With ``beta = beta_p`` this is the work-conjugate pair, so that ``Re(j omega theta/M) -> omega/(16 D) > 0``
    as ``r -> 0`` (the real part of the point-moment mobility, Cremer-Heckl). ``r = 0`` returns ``inf``: the
    imaginary part of a Kirchhoff point-moment mobility diverges logarithmically.

    Parameters
    ----------
    plate : Plate
        The plate.
    f : float or array_like
        Frequency, Hz (> 0).
    r : float or array_like
        Source-receiver distance, m (>= 0).
    alpha, beta, beta_p : float or array_like
        Angles, rad (see above). All arguments broadcast together.
    damped : bool
        ``D (1 + j eta)`` (default) or the real ``D``.

    Returns
    -------
    ndarray of complex
        ``theta / M``, rad/(N m), the broadcast shape of the arguments (``inf`` where ``r == 0``).

    Raises
    ------
    TypeError
        ``plate`` is not a Plate, or ``f`` is not numeric.
    ValueError
        ``f`` is not a valid frequency (non-empty, finite, > 0 Hz) or ``r`` is negative or non-finite.
    """
    plate = _check_plate(plate)
    f = v.frequency(f)
    r = _check_distance(r)
    D = _rigidity(plate, damped)
    k = plate.wavenumber(f, damped=damped)
    k, r, alpha, beta, beta_p = np.broadcast_arrays(k, r, *(np.asarray(x, float) for x in (alpha, beta, beta_p)))
    zero = r == 0
    # axis angles -> arm/slope angles: +pi/2 on both (the product is unchanged by a common sign flip)
    out = _rotation_kernel(D, k, np.where(zero, 1.0, r), alpha, beta + np.pi / 2, beta_p + np.pi / 2)
    return np.where(zero, np.inf + 0j, out)


# ---------------------------------------------------------------------------------------------------------
# Effective point-moment mobility of a straight line moment, Eqs. (24)-(26)
# ---------------------------------------------------------------------------------------------------------


@lru_cache(maxsize=32)
def _gauss_legendre01(n: int):
    """Gauss-Legendre nodes (ascending) and weights on [0, 1], cached."""
    x, w = np.polynomial.legendre.leggauss(n)
    x = 0.5 * (x + 1.0)
    w = 0.5 * w
    x.setflags(write=False)
    w.setflags(write=False)
    return x, w


_gauss_legendre01(_N_MOMENT_NODES)  # fill the cache at import (once) so that the first call is fast too


def effective_point_moment_mobility_infinite(
    plate, f, point, start, end, arm_angle=None, response_angle=None, damped: bool = True, n_quad: int = 48
) -> np.ndarray:
    """Effective point-moment mobility, Eqs. (24)-(26): rotation velocity at ``point`` per unit line-moment
    density on the segment ``start -> end``, 1/(N s)  (i.e. rad/s per N m/m).

    ``Y_e = j omega / m * int_segment theta(point; s) ds`` with the kernel of
    :func:`point_moment_rotation_infinite` (corrected Eq. 23).

    Parameters
    ----------
    plate : Plate
        The plate.
    f : float or array_like
        Frequency, Hz (> 0).
    point, start, end : (float, float)
        Response point and segment end points, m.
    arm_angle : float, optional
        Direction (rad) of the moment arm. Default: the right-hand normal of ``start -> end``
        (``direction - pi/2``), which is the outward normal when the patch edges are traversed
        counter-clockwise.
    response_angle : float, optional
        Direction (rad) along which the slope is taken at ``point``; default ``arm_angle``.
    damped : bool
        ``D (1 + j eta)`` (default) or the real ``D``.
    n_quad : int
        Gauss-Legendre nodes on each side of the point's projection; the nodes are graded (cubic) toward the
        projection, where the kernel is log-singular if ``point`` lies on the segment. Relative accuracy is about
        1e-8 for the default when ``|k| L`` is a few units.

    Returns
    -------
    ndarray of complex
        ``Y_e``, 1/(N s), shape of ``f``.

    Raises
    ------
    TypeError
        ``plate`` is not a Plate, or ``f`` or an angle is not numeric.
    ValueError
        ``f`` is not a valid frequency, a point is not a pair of finite coordinates, the segment has zero
        length, an angle is not finite, or ``n_quad`` is too small.
    """
    plate = _check_plate(plate)
    f = v.frequency(f)
    p = np.asarray(point, float)
    s0 = np.asarray(start, float)
    s1 = np.asarray(end, float)
    for name, val in (("point", p), ("start", s0), ("end", s1)):
        if val.shape != (2,) or not np.all(np.isfinite(val)):
            raise ValueError(f"{name} must be a pair of finite coordinates (m); got {val!r}")
    seg = s1 - s0
    length = float(np.hypot(*seg))
    if length == 0:
        raise ValueError("start and end must differ (segment length > 0 m)")
    tvec = seg / length
    direction = math.atan2(tvec[1], tvec[0])
    phi_s = direction - np.pi / 2 if arm_angle is None else v.finite("arm_angle", arm_angle, "rad")
    phi_r = phi_s if response_angle is None else v.finite("response_angle", response_angle, "rad")
    n_quad = int(n_quad)
    if n_quad < 4:
        raise ValueError(f"n_quad must be >= 4; got {n_quad}")
    # arc-length parameter of the projection, clipped to the segment
    sp_ = float(np.clip(np.dot(p - s0, tvec), 0.0, length))
    x, w = _gauss_legendre01(n_quad)
    nodes, weights = [], []
    for lo, hi in ((sp_, 0.0), (sp_, length)):  # graded toward sp_: s = sp_ + (hi - sp_) u^3
        span = hi - lo
        if span == 0:
            continue
        nodes.append(lo + span * x**3)
        weights.append(abs(span) * 3 * x**2 * w)
    s = np.concatenate(nodes)
    ws = np.concatenate(weights)
    src = s0[None, :] + s[:, None] * tvec[None, :]
    d = p[None, :] - src
    R = np.hypot(d[:, 0], d[:, 1])
    alpha = np.arctan2(d[:, 1], d[:, 0])
    D = _rigidity(plate, damped)
    k = plate.wavenumber(f, damped=damped)
    omega = 2 * np.pi * f
    kern = _rotation_kernel(D, k[..., None], R, alpha, phi_s, phi_r)
    return 1j * omega * np.sum(kern * ws, axis=-1)


# ---------------------------------------------------------------------------------------------------------
# Line moment on the four edges of a rectangle, Eq. (27)
# ---------------------------------------------------------------------------------------------------------


def _radial_density(r, a, b):
    """Angular integral of the rectangle's covariogram ``C(u) = (a-|u_x|)^+ (b-|u_y|)^+`` on the circle |u|=r.

    ``K(r) = int_0^{2 pi} C(r cos t, r sin t) dt`` (m^2), so that ``int C(u) f(|u|) du = int K(r) f(r) r dr``.
    Closed form on each quadrant, t in [t0, t1] with ``t0 = arccos(min(1, a/r))``, ``t1 = arcsin(min(1, b/r))``.
    """
    r = np.asarray(r, float)
    with np.errstate(divide="ignore", invalid="ignore"):
        ca = np.where(r > a, a / r, 1.0)
        sb = np.where(r > b, b / r, 1.0)
    t0 = np.arccos(ca)
    t1 = np.arcsin(sb)
    c0, s0 = ca, np.sin(t0)
    c1, s1 = np.cos(t1), sb
    quarter = a * b * (t1 - t0) - a * r * (c0 - c1) - b * r * (s1 - s0) + 0.5 * r**2 * (s1**2 - s0**2)
    return np.where(t1 > t0, 4.0 * quarter, 0.0)


@lru_cache(maxsize=64)
def _distance_moments(a: float, b: float, n: int):
    """``mu_m = int C(u) rho^{2m} du`` and ``nu_m = int C(u) rho^{2m} log(rho) du``, ``rho = |u|/d``, m^4.

    ``d = sqrt(a^2 + b^2)``. On ``[0, min(a, b)]`` the radial density is the polynomial
    ``2 pi a b - 4 (a+b) r + 2 r^2`` and the integrals are exact; beyond, Gauss-Legendre in ``s`` with
    ``rho = lo + (hi - lo) s^2`` removes the ``(r - a)^{3/2}`` branch points of ``K(r)`` at ``r = a, b``.
    """
    d = math.hypot(a, b)
    lo_, hi_ = min(a, b), max(a, b)
    m = np.arange(n)
    q = 2 * m + 1  # rho^{2m} * rho (area element)
    c = lo_ / d
    mu = np.zeros(n)
    nu = np.zeros(n)
    # exact inner part, K(d rho) = p0 + p1 rho + p2 rho^2
    for j, pj in enumerate((2 * np.pi * a * b, -4.0 * (a + b) * d, 2.0 * d**2)):
        e = q + j + 1.0
        mu += pj * c**e / e
        nu += pj * c**e * (math.log(c) / e - 1.0 / e**2)
    x, w = _gauss_legendre01(_N_MOMENT_NODES)
    for lo, hi in ((lo_ / d, hi_ / d), (hi_ / d, 1.0)):
        if hi <= lo:
            continue
        rho = lo + (hi - lo) * x**2
        wr = 2.0 * (hi - lo) * x * w
        K = _radial_density(d * rho, a, b)
        base = K * wr * rho  # rho^1 of the area element
        pw = rho[None, :] ** (2 * m[:, None])
        mu += np.sum(pw * base, axis=1)  # elementwise sums, not BLAS (see _patch_F_integral_series)
        nu += np.sum(pw * (base * np.log(rho)), axis=1)
    mu *= d**2
    nu *= d**2
    mu.setflags(write=False)
    nu.setflags(write=False)
    return mu, nu


def _series_coefficients(a: float, b: float):
    """Frequency-independent coefficients (A_m, B_m) with ``II(z) = sum_m t_m(z) (A_m + B_m log(z/2))``."""
    mu, nu = _distance_moments(a, b, _N_SERIES)
    m, harm, odd = _series_coeffs(_N_SERIES)
    sign = np.where(np.arange(_N_SERIES) % 2 == 0, 1.0, -1.0)
    A = sign * mu + 4j / np.pi * odd * ((_GAMMA - harm) * mu + nu)
    B = 4j / np.pi * odd * mu
    fact2 = np.array([math.factorial(k) ** 2 for k in range(_N_SERIES)], dtype=float)
    return A / fact2, B / fact2


def _patch_F_integral_series(z, a, b):
    """``II = int int_{P x P} F(k |r - r'|) dA dA'`` (m^4) for ``z = k d`` by the distance-moment series."""
    A, B = _series_coefficients(a, b)
    w = (z / 2) ** 2
    # Horner, elementwise: no BLAS call (a threaded matmul pays for waking its threads on a busy machine)
    pa = np.full(w.shape, A[-1], dtype=complex)
    pb = np.full(w.shape, B[-1], dtype=complex)
    for m in range(_N_SERIES - 2, -1, -1):
        pa = pa * w + A[m]
        pb = pb * w + B[m]
    return pa + np.log(z / 2) * pb


def _patch_F_integral_quadrature(k, a, b):
    """Same integral by fixed-node radial quadrature ``int_0^d K(r) F(k r) r dr`` (large ``|k| d``).

    Each interval ``[0, min(a,b)]``, ``[min, max]``, ``[max, d]`` is mapped by ``r = lo + (hi - lo) s^2``, which
    smooths both the ``r^3 log r`` behaviour at 0 and the ``(r - a)^{3/2}`` branch points; the node count grows
    with ``max |k| d`` (one node per radian of phase, at least 48 per interval).
    """
    d = math.hypot(a, b)
    lo_, hi_ = min(a, b), max(a, b)
    kmax = float(np.max(np.abs(k)))
    total = np.zeros(k.shape, complex)
    for lo, hi in ((0.0, lo_), (lo_, hi_), (hi_, d)):
        if hi <= lo:
            continue
        n = max(48, int(math.ceil(kmax * (hi - lo))) + 24)
        x, w = _gauss_legendre01(n)
        r = lo + (hi - lo) * x**2
        wr = 2 * (hi - lo) * x * w
        K = _radial_density(r, a, b)
        F, _, _ = _bessel_F_Q1z_P2(k[:, None] * r[None, :])
        total += np.sum(F * (K * r * wr), axis=1)
    return total


def line_moment_mobility_infinite(plate, patch, f, damped: bool = True, normalise: str = "none") -> np.ndarray:
    """Effective line-moment mobility of a rectangular patch on the infinite plate, Eq. (27), m/(N s).

    A uniform line-moment density ``m`` (N m/m) acts on the four edges, arm along each edge's outward normal;
    ``Theta`` is the edge integral of the outward-normal slope (rad m); ``Y_L = j omega Theta / m``.
    Computed exactly from (``chi`` the patch indicator, ``A_p`` its area, ``G`` the Green's function)::

        Theta/m = <lap chi, G * lap chi> = A_p/D + k^4 int int_{P x P} G(|r - r'|) dA dA'
        Y_L     = j omega A_p/D + omega k^2/(8 D) int_{R^2} C(u) [H0^(2) - (2j/pi) K0](k |u|) du

    with ``C`` the rectangle's covariogram. The last integral is a power series in ``(k d)^2`` (and
    ``log(k d)``) whose coefficients are distance moments of the rectangle computed once (``d`` the diagonal),
    so the cost per frequency is a 40-term polynomial; for ``|k| d > 12`` a fixed-node radial quadrature
    vectorised over frequency is used instead. Accuracy about 1e-10 relative (series range).

    Parameters
    ----------
    plate : Plate
    patch : PatchGeometry or object with ``.geometry``
        Must lie inside ``plate`` (the same patch is used on the finite plates).
    f : float or array_like
        Frequency, Hz (> 0).
    damped : bool
        ``D (1 + j eta)`` and complex ``k_B`` (default) or the paper's real ``D`` and ``k_B``.
    normalise : {"none", "perimeter", "perimeter2"}
        ``"none"``: ``Y_L`` (m/(N s)), the quantity used by the electrical conversion. ``"perimeter"``:
        ``Y_L / P`` (1/(N s), rotation velocity per unit length per unit moment density, comparable with the
        infinite straight line moment's ``omega (1 + j) / (4 k D)``). ``"perimeter2"``: ``Y_L / P^2``
        (1/(N m s)), the edge-averaged rotation velocity per total edge moment ``m P``.

    Returns
    -------
    ndarray of complex
        ``Y_L`` in m/(N s) (or normalised as above), shape of ``f``; ``Re > 0`` (the plate absorbs power).

    Raises
    ------
    TypeError
        ``plate`` is not a Plate, ``patch`` has no footprint, or ``f`` is not numeric.
    ValueError
        The patch is not strictly inside the plate, ``f`` is not a valid frequency (non-empty, finite,
        > 0 Hz), or ``normalise`` is not one of the three names.
    """
    plate = _check_plate(plate)
    g = footprint(patch)
    g.check_inside(plate, "patch")
    f = v.frequency(f)
    if normalise not in ("none", "perimeter", "perimeter2"):
        raise ValueError(f"normalise must be 'none', 'perimeter' or 'perimeter2'; got {normalise!r}")
    a, b = float(g.a), float(g.b)
    d = math.hypot(a, b)
    D = _rigidity(plate, damped)
    fl = f.reshape(-1)
    omega = 2 * np.pi * fl
    k = np.asarray(plate.wavenumber(fl, damped=damped), dtype=complex)
    z = k * d
    II = np.empty(fl.shape, complex)
    ser = np.abs(z) <= _SERIES_ZMAX
    if np.any(ser):
        II[ser] = _patch_F_integral_series(z[ser], a, b)
    if np.any(~ser):
        II[~ser] = _patch_F_integral_quadrature(k[~ser], a, b)
    Y = 1j * omega * (g.area / D) + omega * k**2 / (8.0 * D) * II
    if normalise == "perimeter":
        Y = Y / g.perimeter
    elif normalise == "perimeter2":
        Y = Y / g.perimeter**2
    return Y.reshape(f.shape)
