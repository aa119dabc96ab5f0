"""Finite simply supported plate: line-moment and point-force mobilities by modal summation.

Paper Eqs. (15)-(16), (28)-(37); derivation and departures from the print in ``docs/mobility_finite.md``.
SI units; time convention ``exp(j omega t)``; hysteretic damping ``K_mn (1 + j eta)``.

Mode shapes ``phi_mn = sin(m pi x / Lx) sin(n pi y / Ly)``, modal mass ``M = rho h Lx Ly / 4``, modal
stiffness ``K_mn = M omega_mn^2 = D Lx Ly k_mn^4 / 4`` with ``k_mn^2 = (m pi / Lx)^2 + (n pi / Ly)^2``.

Line-moment loading (the definition the whole toolkit uses): a uniform moment density ``m`` (N m/m) on the
four edges of the patch, arm along each edge's outward normal; its work-conjugate is
``Theta = closed-contour integral of dw/dn`` (rad m), and ``Y_L = j omega Theta / m`` (m/(N s)). By the
divergence theorem the generalised force of the ring on mode mn (Eq. 35) and the edge-integrated rotation
shape function (Eq. 37) are the same number::

    psi_mn = contour-integral dphi_mn/dn ds = IntInt_patch Lap(phi_mn) dA = -k_mn^2 IntInt_patch phi_mn dA

The plain modal sum converges only like 1/sqrt(cut-off) for this loading (its tail is stiffness-like). The
retained modes (``f_mn <= f_cut``) are summed exactly; the discarded ones enter through the expansion
``1/(lam' - w^2) = sum_k w^(2(k-1)) / lam'^k`` whose first (static) moment is known exactly
(``sum_all psi^2 / K = A_p / D``, Parseval) and whose higher moments converge fast (summed over the discarded
modes up to ``TAIL_FACTOR`` x the cut-off). Error ~ ``(f / f_cut)^(2 TAIL_ORDER)`` x the static tail.

Point masses (the paper's Eq. (12) randomisation) are treated exactly within the retained basis by the
Sherman-Morrison-Woodbury identity (rank p = number of masses); the exact static moments of the discarded
modes at the mass points come from closed-form (Levy-type) single series.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from shuntcircuit import _validation as v
from shuntcircuit.mechanics.modal_basis import mode_indices
from shuntcircuit.mechanics.plate import Plate, footprint

__all__ = [
    "PointMasses",
    "mode_shapes",
    "line_moment_shape_functions",
    "patch_integrals",
    "static_line_moment_compliance",
    "static_point_compliance",
    "static_ring_point_compliance",
    "default_cutoff",
    "line_moment_mobility_finite",
    "point_force_mobility_finite",
]

#: default modal cut-off: retained modes have f_mn <= DEFAULT_CUTOFF_FACTOR * max(f)
DEFAULT_CUTOFF_FACTOR = 1.5
#: default for mass-loaded plates
DEFAULT_CUTOFF_FACTOR_MASSES = 1.5
#: discarded modes up to TAIL_FACTOR x the cut-off enter through TAIL_ORDER moments
TAIL_FACTOR = 10.0
TAIL_ORDER = 8
#: at least this many modes are retained (matters only for very low bands)
MIN_MODES = 60


@dataclass(frozen=True)
class PointMasses:
    """Point masses added to the plate (the paper's Eq. (12) ``M_ptmass``).

    Parameters
    ----------
    x, y : array_like
        Positions, m (inside the plate).
    m : array_like
        Masses, kg (> 0), same length as ``x`` and ``y``.

    Raises
    ------
    ValueError
        An array is not one-dimensional or not finite, the lengths differ, or a mass is not > 0.
        (Whether the masses lie on a plate is checked by :meth:`check_inside`.)
    """

    x: np.ndarray
    y: np.ndarray
    m: np.ndarray

    def __post_init__(self):
        arrs = {}
        for name in ("x", "y", "m"):
            a = np.atleast_1d(np.asarray(getattr(self, name), dtype=float)).copy()
            if a.ndim != 1:
                raise ValueError(f"PointMasses.{name} must be one-dimensional; got shape {a.shape}")
            if not np.all(np.isfinite(a)):
                raise ValueError(f"PointMasses.{name} must be finite; got {a!r}")
            a.setflags(write=False)
            arrs[name] = a
        if not (arrs["x"].shape == arrs["y"].shape == arrs["m"].shape):
            raise ValueError(
                "PointMasses x, y and m must have the same length; got "
                f"{arrs['x'].size}, {arrs['y'].size}, {arrs['m'].size}"
            )
        if np.any(arrs["m"] <= 0):
            raise ValueError(f"PointMasses.m must be > 0 kg; got minimum {arrs['m'].min()!r}")
        for name, a in arrs.items():
            object.__setattr__(self, name, a)

    def __len__(self) -> int:
        return int(self.m.size)

    @property
    def total(self) -> float:
        """Total added mass, kg."""
        return float(self.m.sum())

    def check_inside(self, plate: Plate) -> None:
        """Check that every mass lies strictly inside ``plate``.

        Parameters
        ----------
        plate : Plate
            The host plate.

        Raises
        ------
        ValueError
            A mass lies on or outside an edge (the message gives the first one).
        """
        bad = (self.x <= 0) | (self.x >= plate.Lx) | (self.y <= 0) | (self.y >= plate.Ly)
        if np.any(bad):
            i = int(np.flatnonzero(bad)[0])
            raise ValueError(
                f"masses must lie inside the plate (0 < x < Lx={plate.Lx} m, 0 < y < Ly={plate.Ly} m); "
                f"got mass {i} at x={self.x[i]}, y={self.y[i]} m"
            )


# ---------------------------------------------------------------------------------------------- modes


def _modes_for(plate: Plate, f_cut: float) -> tuple[np.ndarray, np.ndarray]:
    m, n = mode_indices(plate, f_cut)
    if m.size >= MIN_MODES:
        return m, n
    # low band: raise the cut-off until MIN_MODES are retained (asymptotic count N(f) = n_w * 2 pi f)
    f_min_modes = MIN_MODES / (2.0 * math.pi * plate.modal_density())
    return mode_indices(plate, max(f_cut, 2.0 * f_min_modes))


def default_cutoff(f, factor: float = DEFAULT_CUTOFF_FACTOR) -> float:
    """Default modal cut-off: ``factor * max(f)``.

    Parameters
    ----------
    f : float or array_like
        Frequencies of the evaluation, Hz (> 0).
    factor : float
        Cut-off factor (> 0), default ``DEFAULT_CUTOFF_FACTOR``.

    Returns
    -------
    float
        Cut-off frequency, Hz.

    Raises
    ------
    TypeError, ValueError
        ``f`` is not a valid frequency (non-empty, finite, > 0 Hz) or ``factor`` is not finite and > 0.
    """
    f = v.frequency(f)
    return v.positive("cutoff_factor", factor) * float(f.max())


def mode_shapes(plate: Plate, m, n, x, y) -> np.ndarray:
    """Simply supported mode shapes ``phi_mn(x, y) = sin(m pi x/Lx) sin(n pi y/Ly)`` (dimensionless).

    Parameters
    ----------
    plate : Plate
        The plate (``Lx``, ``Ly``).
    m, n : array_like of int
        Mode indices (1-d, same length).
    x, y : float or array_like
        Points, m (1-d, same length).

    Returns
    -------
    ndarray
        Shape (points, modes).
    """
    x = np.atleast_1d(np.asarray(x, dtype=float))[:, None]
    y = np.atleast_1d(np.asarray(y, dtype=float))[:, None]
    return np.sin(np.asarray(m) * math.pi * x / plate.Lx) * np.sin(np.asarray(n) * math.pi * y / plate.Ly)


def patch_integrals(plate: Plate, patch, m, n) -> np.ndarray:
    """Closed-form patch integrals ``IntInt_patch phi_mn dx dy`` of the mode shapes.

    Parameters
    ----------
    plate : Plate
        The plate (``Lx``, ``Ly``).
    patch : PatchGeometry or object with ``.geometry``
        The patch footprint.
    m, n : array_like of int
        Mode indices (>= 1), broadcast against each other.

    Returns
    -------
    ndarray
        Integrals, m^2, the broadcast shape of ``m`` and ``n``.

    Raises
    ------
    TypeError
        ``patch`` has no footprint.
    """
    g = footprint(patch)
    am = np.asarray(m, dtype=float) * math.pi / plate.Lx
    bn = np.asarray(n, dtype=float) * math.pi / plate.Ly
    ix = (np.cos(am * g.x1) - np.cos(am * g.x2)) / am
    iy = (np.cos(bn * g.y1) - np.cos(bn * g.y2)) / bn
    return ix * iy


def line_moment_shape_functions(plate: Plate, patch, m, n) -> np.ndarray:
    """Line-moment (= edge-integrated rotation) shape function ``psi_mn`` of the patch ring (dimensionless).

    ``psi_mn = contour-integral of d(phi_mn)/dn ds`` over the patch boundary (outward normal)
    ``= -k_mn^2 IntInt_patch phi_mn dA``. It is the generalised force of a unit line-moment density on mode
    mn (the paper's Eq. 35, which prints the same expression with the opposite overall sign) and equally the
    rotation shape function integrated along the edges (Eqs. 34, 36-37).

    Parameters
    ----------
    plate : Plate
        The plate (``Lx``, ``Ly``).
    patch : PatchGeometry or object with ``.geometry``
        The patch footprint.
    m, n : array_like of int
        Mode indices (>= 1), broadcast against each other.

    Returns
    -------
    ndarray
        ``psi_mn`` (dimensionless: rad m per unit modal amplitude), the broadcast shape of ``m`` and ``n``.

    Raises
    ------
    TypeError
        ``patch`` has no footprint.
    """
    k2 = (np.asarray(m, dtype=float) * math.pi / plate.Lx) ** 2 + (np.asarray(n, dtype=float) * math.pi / plate.Ly) ** 2
    return -k2 * patch_integrals(plate, patch, m, n)


def _omega2(plate: Plate, m, n) -> np.ndarray:
    k2 = (m * math.pi / plate.Lx) ** 2 + (n * math.pi / plate.Ly) ** 2
    return plate.D / plate.mass_per_area * k2**2


def _modal_mass(plate: Plate) -> float:
    return plate.mass_per_area * plate.Lx * plate.Ly / 4.0


# --------------------------------------------------------------------------------------- static parts


def static_line_moment_compliance(plate: Plate, patch) -> float:
    """Exact static ``Theta / m`` of the simply supported plate (undamped): ``A_p / D``, m/N.

    From ``D Lap(Lap w) = m Lap(chi)`` with simply supported edges, ``D Lap(w) = m chi`` and
    ``Theta = IntInt_patch Lap(w) = m A_p / D``; equivalently Parseval on the modal sum.

    Parameters
    ----------
    plate : Plate
        The plate (real ``D``).
    patch : PatchGeometry or object with ``.geometry``
        The patch footprint (only its area enters).

    Returns
    -------
    float
        ``A_p / D``, m/N.

    Raises
    ------
    TypeError
        ``patch`` has no footprint.
    """
    return footprint(patch).area / plate.D


def _t_series(c: np.ndarray, t: np.ndarray) -> np.ndarray:
    """``sum_{n>=1} cos(n t) / (n^2 + c^2)^2`` for ``c > 0``, ``0 <= t <= 2 pi`` (closed form)."""
    tp = 2.0 * math.pi
    e1 = np.exp(-c * t)
    e2 = np.exp(-c * (tp - t))
    q = -np.expm1(-tp * c)  # 1 - exp(-2 pi c)
    E = (e1 + e2) / q
    dE = -(t * e1 + (tp - t) * e2) / q - (e1 + e2) * tp * np.exp(-tp * c) / q**2
    # S = sum cos(nt)/(n^2+c^2) = pi E / (2c) - 1/(2c^2);  T = -(1/(2c)) dS/dc
    return -math.pi * dE / (4.0 * c**2) + math.pi * E / (4.0 * c**3) - 1.0 / (2.0 * c**4)


def static_point_compliance(plate: Plate, x1, y1, x2=None, y2=None, m_terms: int | None = None) -> np.ndarray:
    """Static transfer compliance ``w(x2, y2) / F(x1, y1)`` of the simply supported plate, m/N (undamped).

    ``sum_mn phi(P1) phi(P2) / K_mn`` with the sum over n done in closed form (Levy-type single series); the
    remaining series over m converges like ``m^-3``. Arrays broadcast against each other; (x2, y2) default to
    (x1, y1) (drive-point compliance). ``m_terms`` defaults to 1000 (relative error ~1e-6) plus enough terms
    to resolve points close to a y-edge (the terms decay like ``exp(-2 pi m d / Lx)`` at a distance d).

    Parameters
    ----------
    plate : Plate
        The plate (real ``D``).
    x1, y1 : float or array_like
        Force positions, m (inside the plate).
    x2, y2 : float or array_like, optional
        Response positions, m; default ``(x1, y1)``.
    m_terms : int, optional
        Terms of the series over m (default: see above).

    Returns
    -------
    ndarray
        Compliance, m/N, the broadcast shape of the coordinates.
    """
    x1 = np.asarray(x1, dtype=float)
    y1 = np.asarray(y1, dtype=float)
    x2 = x1 if x2 is None else np.asarray(x2, dtype=float)
    y2 = y1 if y2 is None else np.asarray(y2, dtype=float)
    x1, y1, x2, y2 = np.broadcast_arrays(x1, y1, x2, y2)
    shape = x1.shape
    x1, y1, x2, y2 = (a.reshape(-1, 1) for a in (x1, y1, x2, y2))
    if m_terms is None:
        d = min(float(np.min(np.minimum(y1 + y2, 2 * plate.Ly - y1 - y2))) / 2, plate.Ly)
        m_terms = 1000 + int(min(20000, math.ceil(8.0 * plate.Lx / (2.0 * math.pi * max(d, 1e-9)))))
    m = np.arange(1, int(m_terms) + 1, dtype=float)[None, :]
    c = m * plate.Ly / plate.Lx
    t1 = math.pi * np.abs(y1 - y2) / plate.Ly
    t2 = math.pi * (y1 + y2) / plate.Ly
    ysum = 0.5 * (_t_series(c, t1) - _t_series(c, t2))
    xs = np.sin(m * math.pi * x1 / plate.Lx) * np.sin(m * math.pi * x2 / plate.Lx)
    # K_mn = D Lx Ly k^4 / 4, k^2 = (pi/Ly)^2 (n^2 + c^2)
    pref = 4.0 / (plate.D * plate.Lx * plate.Ly) * (plate.Ly / math.pi) ** 4
    return (pref * np.sum(xs * ysum, axis=1)).reshape(shape)


def _dirichlet_band_response(alpha: np.ndarray, L: float, u1: float, u2: float, u: np.ndarray) -> np.ndarray:
    """``Y(u)`` solving ``-Y'' + alpha^2 Y = 1 on [u1, u2]`` (0 elsewhere), ``Y(0) = Y(L) = 0``; overflow-free."""
    a = alpha
    e = np.exp
    d1, d2 = np.abs(u - u1), np.abs(u - u2)  # every exponent below is <= 0
    inside = (u > u1) & (u < u2)
    sgn = np.where(u <= u1, 1.0, -1.0)  # below the band: +, above: - (unused inside)
    # I1 = int_{u1}^{u2} exp(-a |u - s|) ds ; I4 = exp(-2 a L) int_{u1}^{u2} exp(+a |u - s|) ds
    i1 = np.where(inside, 2.0 - e(-a * d1) - e(-a * d2), sgn * (e(-a * d1) - e(-a * d2)))
    i4 = np.where(
        inside,
        e(-a * (2 * L - d1)) + e(-a * (2 * L - d2)) - 2.0 * e(-2.0 * a * L),
        sgn * (e(-a * (2 * L - d2)) - e(-a * (2 * L - d1))),
    )
    i2 = e(-a * (u + u1)) - e(-a * (u + u2))
    i3 = e(-a * (2 * L - u - u2)) - e(-a * (2 * L - u - u1))
    return (i1 + i4 - i2 - i3) / (2.0 * a * a * (-np.expm1(-2.0 * a * L)))


def static_ring_point_compliance(plate: Plate, patch, x, y, m_terms: int = 2000) -> np.ndarray:
    """Static cross compliance ``sum_mn psi_mn phi_mn(x, y) / K_mn`` between the patch ring and points, m/N.

    By reciprocity: the static deflection at (x, y) per unit ring moment density, or the static ``Theta`` per
    unit point force at (x, y). Single series over m; the sum over n is the closed-form solution of
    ``-Y'' + alpha_m^2 Y = chi_[y1, y2]`` with ``Y(0) = Y(Ly) = 0``.

    Parameters
    ----------
    plate : Plate
        The plate (real ``D``).
    patch : PatchGeometry or object with ``.geometry``
        The patch footprint.
    x, y : float or array_like
        Points, m (1-d, same length).
    m_terms : int
        Terms of the series over m.

    Returns
    -------
    ndarray
        Compliance, m/N (deflection per unit ring moment density, or rad m per N), one value per point.

    Raises
    ------
    TypeError
        ``patch`` has no footprint.
    """
    g = footprint(patch)
    x = np.atleast_1d(np.asarray(x, dtype=float))
    y = np.atleast_1d(np.asarray(y, dtype=float))
    m = np.arange(1, int(m_terms) + 1, dtype=float)[:, None]
    al = m * math.pi / plate.Lx
    ix = (np.cos(al * g.x1) - np.cos(al * g.x2)) / al
    Y = _dirichlet_band_response(al, plate.Ly, g.y1, g.y2, y[None, :])
    return -2.0 / (plate.D * plate.Lx) * np.sum(ix * np.sin(al * x[None, :]) * Y, axis=0)


# ------------------------------------------------------------------------------------------ kernels


def _omega(f) -> np.ndarray:
    return 2.0 * math.pi * v.frequency(f)


def _tail_terms(w2: np.ndarray, moments: np.ndarray, eta: float, lam_ref: float) -> np.ndarray:
    """Discarded modes by the expansion ``1/(lam'-w^2) = sum_k w^(2(k-1)) / lam'^k`` (valid for w < w_cut).

    ``moments[k-1, ...] = lam_ref^(k-1) sum_tail d_i d_j / (M lam^k)`` (undamped, scaled by ``lam_ref`` so that
    no weight underflows); returns shape (F, ...).
    """
    eps = 1.0 + 1j * eta
    x = w2 / lam_ref
    out = 0.0
    for k in range(moments.shape[0]):
        out = out + np.multiply.outer(x**k / eps ** (k + 1), moments[k])
    return out


def _moment_weights(md) -> np.ndarray:
    """``lam_ref^(k-1) / (M lam_t^k)``, k = 1..TAIL_ORDER, for the tail modes: (TAIL_ORDER, N_t), no underflow."""
    r = md.lam_ref / md.lam_t  # <= 1
    return np.cumprod(np.broadcast_to(r, (TAIL_ORDER, r.size)), axis=0) / (md.mmodal * md.lam_ref)


class _Modal:
    """Retained modes (summed exactly) and tail modes (up to TAIL_FACTOR x the cut-off, moments only)."""

    def __init__(self, plate: Plate, f_cut: float, tail: bool = True):
        m, n = _modes_for(plate, f_cut)
        lam_cut = float(np.max(_omega2(plate, m, n)))
        if tail:
            mb, nb = mode_indices(plate, TAIL_FACTOR * max(f_cut, math.sqrt(lam_cut) / (2.0 * math.pi)))
        else:
            mb, nb = m, n
        lam = _omega2(plate, mb, nb)
        keep = lam <= lam_cut * (1.0 + 1e-12)
        self.plate = plate
        self.m, self.n, self.lam = mb[keep], nb[keep], lam[keep]
        self.mt, self.nt, self.lam_t = mb[~keep], nb[~keep], lam[~keep]
        self.mmodal = _modal_mass(plate)
        self.lam_ref = lam_cut

    def ring(self, g):
        return (
            line_moment_shape_functions(self.plate, g, self.m, self.n),
            line_moment_shape_functions(self.plate, g, self.mt, self.nt),
        )

    def points(self, x, y):
        return (mode_shapes(self.plate, self.m, self.n, x, y).T, mode_shapes(self.plate, self.mt, self.nt, x, y).T)


def _drive_sum(md: _Modal, w2, d, d_t, s_dd, residual, block: int = 64):
    """Compliance ``sum_all d^2 / (M (lam' - w^2))``: retained modes exactly, tail by moments, shape (F,).

    Evaluated in blocks of frequencies so that the (F, N) intermediate stays in cache.
    """
    dd = d * d
    im = md.lam * md.plate.eta
    dd_c, ddim_c = dd[:, None], (dd * im)[:, None]
    out = np.empty(w2.size, dtype=complex)
    for s in range(0, w2.size, block):
        # 1/(M (lam (1 + j eta) - w^2)) = (re - j im) / (M (re^2 + im^2)); real BLAS products
        re = md.lam[None, :] - w2[s : s + block, None]
        inv = 1.0 / (md.mmodal * (re * re + im * im))
        out[s : s + block] = ((re * inv) @ dd_c)[:, 0] - 1j * (inv @ ddim_c)[:, 0]
    if residual:
        mom = _moment_weights(md) @ (d_t * d_t)
        mom[0] = s_dd - np.sum(dd / (md.mmodal * md.lam))
        out = out + _tail_terms(w2, mom, md.plate.eta, md.lam_ref)
    return out


def _loaded(md: _Modal, w2, d, d_t, s_dd, U, U_t, Ms, S_uu, residual, s_du=None):
    """Woodbury for point masses ``Ms`` at mode-shape rows ``U`` (N, p): ``a + b^T (C^-1 - G)^-1 b``.

    ``a = d^T A^-1 d``, ``b = U^T A^-1 d``, ``G = U^T A^-1 U``, ``C = w^2 diag(Ms)``, ``A`` the modal
    dynamic stiffness of the bare plate (diagonal). The tail enters a, b and G through its moments; their static
    (first) moments are the exact full sums ``s_dd``, ``s_du`` (if given) and ``S_uu`` minus the retained parts.
    """
    eta = md.plate.eta
    p = Ms.size
    iu, ju = np.triu_indices(p)  # G is symmetric: upper triangle only

    def columns(dv, Uv):  # [d d, d U_j, U_i U_j (i <= j)] for every mode
        return np.concatenate([(dv * dv)[:, None], dv[:, None] * Uv, Uv[:, iu] * Uv[:, ju]], axis=1)

    # 1 / (M (lam (1 + j eta) - w^2)) as real and imaginary parts, so that the product below goes to BLAS
    re = md.lam[None, :] - w2[:, None]
    im = md.lam * eta
    den = md.mmodal * (re * re + im * im)
    R = columns(d, U)
    S = (re / den) @ R - 1j * ((im / den) @ R)  # (F, 1 + p + p(p+1)/2)
    if residual:
        Rt = columns(d_t, U_t)
        mom = _moment_weights(md) @ Rt
        stat_r = ((1.0 / (md.mmodal * md.lam))[None, :] @ R)[0]
        mom[0, 0] = s_dd - stat_r[0]
        if s_du is not None:
            mom[0, 1 : 1 + p] = s_du - stat_r[1 : 1 + p]
        mom[0, 1 + p :] = S_uu[iu, ju] - stat_r[1 + p :]
        S = S + _tail_terms(w2, mom, eta, md.lam_ref)
    a, b = S[:, 0], S[:, 1 : 1 + p]
    G = np.empty((w2.size, p, p), dtype=complex)
    G[:, iu, ju] = S[:, 1 + p :]
    G[:, ju, iu] = S[:, 1 + p :]
    Cinv = np.zeros((w2.size, p, p), dtype=complex)
    Cinv[:, np.arange(p), np.arange(p)] = 1.0 / (w2[:, None] * Ms[None, :])
    sol = np.linalg.solve(Cinv - G, b[:, :, None])[:, :, 0]
    return a + np.einsum("fp,fp->f", b, sol)


def _check_masses(plate, masses):
    if masses is None:
        return None
    if not isinstance(masses, PointMasses):
        raise TypeError(f"masses must be a PointMasses or None; got {type(masses).__name__}")
    masses.check_inside(plate)
    return masses if len(masses) else None


def _cutoff(f, f_cut, cutoff_factor, masses=None, residual=True):
    if cutoff_factor is None:
        cutoff_factor = DEFAULT_CUTOFF_FACTOR if masses is None else DEFAULT_CUTOFF_FACTOR_MASSES
    if f_cut is None:
        f_cut = default_cutoff(f, cutoff_factor)
    else:
        f_cut = v.positive("f_cut", f_cut, "Hz")
    f_max = float(np.max(f))
    if residual and not f_cut > f_max:
        # the expansion of the discarded modes in (omega / omega_mn)^2 needs omega < omega_cut
        raise ValueError(
            f"the modal cut-off must exceed the highest frequency (f_cut > max(f) = {f_max!r} Hz) when "
            f"residual=True; got f_cut={f_cut!r} Hz (cutoff_factor > 1)"
        )
    return f_cut


def _mass_static(plate, masses):
    p = len(masses)
    i, j = np.triu_indices(p)
    s = static_point_compliance(plate, masses.x[i], masses.y[i], masses.x[j], masses.y[j])
    out = np.empty((p, p))
    out[i, j] = s
    out[j, i] = s
    return out


# ------------------------------------------------------------------------------------------- public


def line_moment_mobility_finite(
    plate: Plate,
    patch,
    f,
    *,
    masses: PointMasses | None = None,
    f_cut: float | None = None,
    cutoff_factor: float | None = None,
    residual: bool = True,
) -> np.ndarray:
    """Line-moment mobility ``Y_L = j omega Theta / m`` of a patch on one simply supported plate, m/(N s).

    Parameters
    ----------
    plate : Plate
        The plate (simply supported on all four edges); hysteretic loss factor ``plate.eta``.
    patch : PatchGeometry or object with ``.geometry``
        Patch footprint (must lie inside the plate).
    f : float or array_like
        Frequencies, Hz (> 0). Vectorised: no loop over frequencies.
    masses : PointMasses, optional
        Added point masses (paper's Eq. 12), treated exactly within the retained modal basis (Woodbury), with
        the static flexibility of the discarded modes at the mass points from closed-form series.
    f_cut : float, optional
        Modal cut-off, Hz: modes with natural frequency ``<= f_cut`` are summed exactly. Default
        ``cutoff_factor * max(f)`` (at least ``MIN_MODES`` modes).
    cutoff_factor : float, optional
        See ``f_cut``. Default 1.5 (``DEFAULT_CUTOFF_FACTOR``, ``DEFAULT_CUTOFF_FACTOR_MASSES``): truncation
        error below 3e-4 relative over the band (tested; the requirement is 1e-3).
    residual : bool
        If True (default) the discarded modes enter through their exact static sum (``A_p / D`` minus the
        retained static sum) and ``TAIL_ORDER - 1`` further terms of the expansion in
        ``(omega / omega_mn)^2``; if False,
        the plain truncated sum of Eqs. (30)-(33) (it converges only like 1/cut-off).

    Returns
    -------
    ndarray of complex, shape of ``f``
        ``Y_L`` in m/(N s); ``Re(Y_L) > 0`` (the plate absorbs power).

    Raises
    ------
    TypeError
        ``patch`` has no footprint, ``masses`` is not a :class:`PointMasses`, or ``f`` is not numeric.
    ValueError
        The patch or a mass is not strictly inside the plate, ``f`` is not a valid frequency (non-empty,
        finite, > 0 Hz), ``f_cut`` or ``cutoff_factor`` is not > 0, or ``residual`` is True and the cut-off
        does not exceed ``max(f)``.
    """
    g = footprint(patch)
    g.check_inside(plate)
    omega = _omega(f)
    w2 = omega.ravel() ** 2
    masses = _check_masses(plate, masses)
    md = _Modal(plate, _cutoff(omega / (2.0 * math.pi), f_cut, cutoff_factor, masses, residual), tail=residual)
    d, d_t = md.ring(g)
    s_dd = static_line_moment_compliance(plate, g)
    if masses is None:
        comp = _drive_sum(md, w2, d, d_t, s_dd, residual)
    else:
        U, U_t = md.points(masses.x, masses.y)
        s_du = static_ring_point_compliance(plate, g, masses.x, masses.y)
        comp = _loaded(md, w2, d, d_t, s_dd, U, U_t, masses.m, _mass_static(plate, masses), residual, s_du)
    return (1j * omega.ravel() * comp).reshape(omega.shape)


def point_force_mobility_finite(
    plate: Plate,
    x: float,
    y: float,
    f,
    *,
    masses: PointMasses | None = None,
    f_cut: float | None = None,
    cutoff_factor: float | None = None,
    residual: bool = True,
) -> np.ndarray:
    """Drive-point force mobility ``v / F`` of the simply supported plate at (x, y), m/(N s).

    Same modal model and parameters as :func:`line_moment_mobility_finite`; the exact static flexibility
    comes from the closed-form :func:`static_point_compliance`.

    Parameters
    ----------
    plate : Plate
        The plate (simply supported); hysteretic loss factor ``plate.eta``.
    x, y : float
        Drive point, m (strictly inside the plate).
    f : float or array_like
        Frequencies, Hz (> 0).
    masses, f_cut, cutoff_factor, residual
        As in :func:`line_moment_mobility_finite`.

    Returns
    -------
    ndarray of complex, shape of ``f``
        Mobility ``v / F``, m/(N s); ``Re > 0``.

    Raises
    ------
    TypeError
        ``x``, ``y`` or ``f`` is not numeric, or ``masses`` is not a :class:`PointMasses`.
    ValueError
        The drive point or a mass is not strictly inside the plate, ``f`` is not a valid frequency, or the
        cut-off is invalid (as in :func:`line_moment_mobility_finite`).
    """
    x = v.finite("x", x, "m")
    y = v.finite("y", y, "m")
    if not (0 < x < plate.Lx and 0 < y < plate.Ly):
        raise ValueError(
            f"the drive point must lie inside the plate (0 < x < Lx={plate.Lx} m, 0 < y < Ly={plate.Ly} m); "
            f"got x={x}, y={y} m"
        )
    omega = _omega(f)
    w2 = omega.ravel() ** 2
    masses = _check_masses(plate, masses)
    md = _Modal(plate, _cutoff(omega / (2.0 * math.pi), f_cut, cutoff_factor, masses, residual), tail=residual)
    d, d_t = md.points(x, y)
    d, d_t = d[:, 0], d_t[:, 0]
    s_dd = float(static_point_compliance(plate, x, y))
    if masses is None:
        comp = _drive_sum(md, w2, d, d_t, s_dd, residual)
    else:
        U, U_t = md.points(masses.x, masses.y)
        s_du = static_point_compliance(plate, x, y, masses.x, masses.y)
        comp = _loaded(md, w2, d, d_t, s_dd, U, U_t, masses.m, _mass_static(plate, masses), residual, s_du)
    return (1j * omega.ravel() * comp).reshape(omega.shape)
