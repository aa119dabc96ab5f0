"""Modes of the simply supported plate, their coupling to N patch footprints, and the residual modes.

The modal basis shared by the coupled plate model (:mod:`shuntcircuit.stability.coupled`), the N-patch
argument principle (:mod:`shuntcircuit.stability.nyquist_matrix`) and the virtual experiment
(:mod:`shuntcircuit.experiment.virtual`); the finite-plate mobility (:mod:`.mobility.modal`) enumerates its modes
with :func:`mode_indices` too. Derivation in ``docs/coupled.md``. SI units (m, kg, s, Hz, rad/s).

Mode shapes ``phi_mn = sin(m pi x / Lx) sin(n pi y / Ly)`` with the same modal mass ``M = rho h Lx Ly / 4``
for every mode. ``psi_ik`` is the closed-contour integral of ``d(phi_i)/dn`` over patch k
(``= -k_i^2 IntInt phi_i dA``, the paper's Eq. 35 up to its overall sign). Modes above the cut-off enter
through N *residual modes* that reproduce their exact static compliance (``sum_all psi psi^T / K =
diag(A_p) / D``, Parseval) and their second moment, so a model built on the basis has the right
low-frequency (bonded) capacitance and the blocked capacitance at high frequency.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from shuntcircuit import _validation as v
from shuntcircuit.mechanics.plate import PatchGeometry, Plate, footprint

__all__ = ["TAIL_FACTOR", "ModalBasis", "mode_indices", "modal_basis", "basis_for", "patch_geometries"]

#: tail modes up to TAIL_FACTOR x the cut-off enter the second moment of the residual
TAIL_FACTOR = 10.0


def mode_indices(plate: Plate, f_cut: float) -> tuple[np.ndarray, np.ndarray]:
    """All simply supported modes (m, n) with natural frequency ``<= f_cut``.

    Parameters
    ----------
    plate : Plate
        The plate (``Lx``, ``Ly``, ``D``, ``rho h``).
    f_cut : float
        Cut-off frequency, Hz (> 0).

    Returns
    -------
    m, n : ndarray of int
        Mode indices, ordered by ``m`` then ``n`` (not by frequency); empty when ``f_cut`` is below the
        first natural frequency.

    Raises
    ------
    ValueError
        ``f_cut`` not a positive number.
    """
    f_cut = v.positive("f_cut", f_cut, "Hz")
    # omega_mn = sqrt(D / rho h) k^2  ->  k_cut^2
    k2_cut = 2.0 * math.pi * f_cut / math.sqrt(plate.D / plate.mass_per_area)
    m_max = int(math.floor(math.sqrt(k2_cut) * plate.Lx / math.pi))
    if m_max < 1:
        return np.zeros(0, dtype=int), np.zeros(0, dtype=int)
    m = np.arange(1, m_max + 1)
    rem = k2_cut - (m * math.pi / plate.Lx) ** 2
    n_max = np.floor(np.sqrt(np.maximum(rem, 0.0)) * plate.Ly / math.pi).astype(int)
    keep = n_max >= 1
    m, n_max = m[keep], n_max[keep]
    mm = np.repeat(m, n_max)
    # n = 1..n_max for each m, built without a Python loop
    starts = np.repeat(np.cumsum(n_max) - n_max, n_max)
    nn = np.arange(mm.size) - starts + 1
    return mm, nn


def _psi(plate: Plate, g: PatchGeometry, m, n) -> np.ndarray:
    """``psi_mn = -k_mn^2 IntInt_patch phi_mn dA`` (closed form, dimensionless)."""
    am = np.asarray(m, dtype=float) * math.pi / plate.Lx
    bn = np.asarray(n, dtype=float) * math.pi / plate.Ly
    ix = (np.cos(am * g.x1) - np.cos(am * g.x2)) / am
    iy = (np.cos(bn * g.y1) - np.cos(bn * g.y2)) / bn
    return -(am**2 + bn**2) * ix * iy


@dataclass(frozen=True)
class ModalBasis:
    """Retained plate modes plus residual modes for N patches (built by :func:`modal_basis`).

    Attributes
    ----------
    plate : Plate
        The plate the modes belong to.
    m, n : ndarray of int
        Indices of the ``n_plate`` retained (real) modes.
    omega : ndarray
        Natural frequencies (rad/s) of all ``n_plate + n_residual`` modes; real modes first.
    psi : ndarray, shape (n_modes, N)
        Coupling shape functions (dimensionless) of every mode to every patch.
    mass : float
        Modal mass ``rho h Lx Ly / 4`` (kg), the same for every mode (residual modes included).
    n_plate, n_residual : int
        Number of retained plate modes and of residual modes (0 or at most N).
    f_cut : float
        Cut-off (Hz) of the retained modes.
    """

    plate: Plate
    m: np.ndarray
    n: np.ndarray
    omega: np.ndarray
    psi: np.ndarray
    mass: float
    n_plate: int
    n_residual: int
    f_cut: float

    @property
    def n_modes(self) -> int:
        """Number of modes, ``n_plate + n_residual``."""
        return self.n_plate + self.n_residual

    @property
    def n_patches(self) -> int:
        """Number of patches N."""
        return self.psi.shape[1]

    def static_compliance(self) -> np.ndarray:
        """Static compliance matrix ``sum_modes psi psi^T / K`` of the basis, ``K = M omega^2``.

        Returns
        -------
        ndarray, shape (N, N)
            m/N (edge rotation, rad m, per unit line-moment density, N m/m); ``diag(A_p) / D`` (the exact
            static value) when the residual modes are included.
        """
        K = self.mass * self.omega**2
        return (self.psi / K[:, None]).T @ self.psi


def modal_basis(plate: Plate, patches, f_cut: float, residual: bool = True) -> ModalBasis:
    """Modes of the simply supported ``plate`` up to ``f_cut`` and their coupling to ``patches``.

    With ``residual`` (default) the discarded modes are represented by N residual modes (one per patch)
    whose static compliance matrix equals the exact tail ``diag(A_p)/D - sum_retained psi psi^T / K`` and
    whose second moment ``sum psi psi^T M / K^2`` matches that of the modes from ``f_cut`` to
    ``TAIL_FACTOR * f_cut``. They are passive (ordinary modes) and are not driven by the external forces.

    Parameters
    ----------
    plate : Plate
        The simply supported plate.
    patches : PatchGeometry, piezo.Patch or a sequence of them
        Disjoint footprints strictly inside the plate (see :func:`patch_geometries`).
    f_cut : float
        Cut-off of the retained modes, Hz (at least the first natural frequency).
    residual : bool
        Add the residual modes (default True).

    Returns
    -------
    ModalBasis
        Retained modes, then the residual modes, with their couplings to every patch.

    Raises
    ------
    TypeError
        ``plate`` is not a :class:`Plate`.
    ValueError
        ``f_cut`` not positive or below the first natural frequency; bad or overlapping patches.
    """
    if not isinstance(plate, Plate):
        raise TypeError(f"plate must be a Plate; got {type(plate).__name__}")
    f_cut = v.positive("f_cut", f_cut, "Hz")
    geoms = patch_geometries(plate, patches)
    m, n = mode_indices(plate, f_cut)
    if m.size == 0:
        raise ValueError(
            f"f_cut must be at least the first natural frequency "
            f"{float(plate.natural_frequencies(1, 1)):.6g} Hz; got f_cut={f_cut!r} Hz"
        )
    mass = plate.mass_per_area * plate.area / 4.0
    lam = 4.0 * math.pi**2 * plate.natural_frequencies(m, n) ** 2
    psi = np.stack([_psi(plate, g, m, n) for g in geoms], axis=1)
    omega = np.sqrt(lam)
    n_res = 0
    if residual:
        r0 = np.diag([g.area / plate.D for g in geoms]) - (psi / (mass * lam)[:, None]).T @ psi
        mt, nt = mode_indices(plate, TAIL_FACTOR * f_cut)
        lam_t = 4.0 * math.pi**2 * plate.natural_frequencies(mt, nt) ** 2
        tail = lam_t > lam.max() * (1 + 1e-12)
        mt, nt, lam_t = mt[tail], nt[tail], lam_t[tail]
        psi_t = np.stack([_psi(plate, g, mt, nt) for g in geoms], axis=1)
        r1 = (psi_t / (mass * lam_t**2)[:, None]).T @ psi_t
        psi_r, lam_r = _residual_modes(0.5 * (r0 + r0.T), 0.5 * (r1 + r1.T), mass, lam.max())
        n_res = lam_r.size
        psi = np.vstack([psi, psi_r])
        omega = np.concatenate([omega, np.sqrt(lam_r)])
    return ModalBasis(
        plate=plate, m=m, n=n, omega=omega, psi=psi, mass=mass, n_plate=m.size, n_residual=n_res, f_cut=f_cut
    )


def _residual_modes(r0, r1, mass, lam_cut):
    """Modes (shapes psi_r (n_r, N), eigenvalues lam_r) with ``psi_r^T K^-1 psi_r = r0`` and
    ``psi_r^T M K^-2 psi_r = r1`` (K = M lam)."""
    w, Q = np.linalg.eigh(r0)
    keep = w > 1e-12 * max(float(w.max()), 0.0) if w.size and w.max() > 0 else np.zeros(w.size, bool)
    if not np.any(keep):
        return np.zeros((0, r0.shape[0])), np.zeros(0)
    w, Q = w[keep], Q[:, keep]
    Lh = Q * np.sqrt(w)  # r0 ~ Lh Lh^T (N x n_r)
    Li = Q / np.sqrt(w)  # pseudo-inverse factor: Li^T Lh = I
    T = Li.T @ r1 @ Li  # = B diag(1/lam_r) B^T with B orthogonal (n_r x n_r), times M
    mu, B = np.linalg.eigh(0.5 * (T + T.T))
    # mu = M / K = 1 / lam_r; a non-positive or too-large mu (rounding) is replaced by the cut-off value
    mu = np.where((mu > 0) & (mu <= 1.0 / lam_cut), mu, 1.0 / lam_cut)
    lam_r = 1.0 / mu
    # psi_r^T K^-1 psi_r = Lh B B^T Lh^T = r0  ->  psi_r = sqrt(K) B^T Lh^T
    psi_r = np.sqrt(mass * lam_r)[:, None] * (B.T @ Lh.T)
    return psi_r, lam_r


def patch_geometries(plate: Plate, patches) -> list[PatchGeometry]:
    """The footprints of ``patches``, checked to lie inside ``plate`` and not to overlap.

    Parameters
    ----------
    plate : Plate
        The host plate.
    patches : PatchGeometry, an object with ``.geometry`` (e.g. ``piezo.Patch``), or a sequence of them
        The patches (footprints in m).

    Returns
    -------
    list of PatchGeometry
        One per patch, in order.

    Raises
    ------
    ValueError
        Empty sequence, a footprint outside the plate, or two overlapping footprints.
    TypeError
        An entry that is neither a footprint nor has one.
    """
    if isinstance(patches, PatchGeometry) or hasattr(patches, "geometry"):
        patches = [patches]
    if not isinstance(patches, Sequence) or len(patches) == 0:
        raise ValueError("patches must be a non-empty sequence of PatchGeometry or piezo.Patch objects")
    geoms = [footprint(p) for p in patches]
    for i, g in enumerate(geoms):
        g.check_inside(plate, f"patch {i}")
        for j in range(i):
            if g.overlaps(geoms[j]):
                raise ValueError(f"patches {j} and {i} overlap; the model needs disjoint footprints")
    return geoms


def basis_for(plate: Plate, geoms, f_cut: float | None, basis=None, residual: bool = True) -> ModalBasis:
    """The modal basis of a model: built from ``f_cut`` (Hz), or the given ``basis`` (exactly one of the two).

    Parameters
    ----------
    plate : Plate
    geoms : sequence of PatchGeometry
        The patches the basis is for.
    f_cut : float or None
        Modal cut-off, Hz (None when ``basis`` is given).
    basis : ModalBasis, optional
        A basis built before (e.g. shared by models that differ only in the patches' values).
    residual : bool
        Residual modes when building.

    Returns
    -------
    ModalBasis

    Raises
    ------
    TypeError
        ``basis`` is not a ModalBasis.
    ValueError
        Neither or both of ``f_cut`` and ``basis``; a basis for another number of patches.
    """
    if basis is None:
        if f_cut is None:
            raise ValueError("f_cut must be given (Hz, > 0) unless a basis is; got f_cut=None")
        return modal_basis(plate, geoms, f_cut, bool(residual))
    if not isinstance(basis, ModalBasis):
        raise TypeError(f"basis must be a modal_basis.ModalBasis; got {type(basis).__name__}")
    if f_cut is not None:
        raise ValueError(f"give f_cut or basis, not both; got f_cut={f_cut!r} and a basis")
    if basis.n_patches != len(geoms):
        raise ValueError(f"basis must be built for the {len(geoms)} patches; it has {basis.n_patches}")
    return basis
