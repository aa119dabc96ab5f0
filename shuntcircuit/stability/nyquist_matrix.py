"""Closed-loop stability of N shunted patches on one plate: the matrix argument principle.

With N shunted patches the loop's natural frequencies are the zeros of

    det F(s),      F(s) = Y_s(s) + diag(Y_sh,k(s)),

``Y_s`` the N x N short-circuit admittance matrix of the patches on the plate (current into patch k per volt
on patch l with the other patches short-circuited; S) and ``Y_sh,k = N_k / D_k`` the rational shunt
admittances. As in :mod:`shuntcircuit.stability.nyquist` (one patch), ``Y_s`` of a passive causal host is analytic in
``Re s > 0``, so on the D-contour

    Z = P - W,     W = (1/pi) * net change of arg H(j omega), omega from 0 to infinity,

``P`` the right-half-plane (RHP) poles of the shunts (after removing common factors of ``N_k`` and ``D_k``),
``Z`` the growing loop modes, and ``H`` the determinant normalised row by row::

    H(s) = det( diag(d_k(s)) F(s) ),    d_k(s) = (s + a)^(r_k - 1) / (C_tot,k s^(r_k)),

``C_tot,k = C_b,k + lim Y_sh,k / s`` (``C_b,k`` the blocked capacitance, ``Y_s -> s diag(C_b)`` at high
frequency), ``r_k`` the order of row k at ``s = 0`` (1 when ``Y_sh,k(0) = 0``, the conserved-charge zero being
excluded from the count as in :func:`shuntcircuit.stability.assess.classify`; 0 with a DC conductance; -1 with a DC
inductive path). ``H -> 1`` at infinity and ``H(0)`` is real, finite and non-zero.

The same function also returns the exact range of a common relative drift ``delta`` of the blocked
capacitances (``C_b,k -> C_b,k (1 + delta)``, coupling fixed) over which the loop stays stable: a zero is on
the ``j omega`` axis exactly when ``-delta`` is a real eigenvalue of ``Phi(omega) = diag(1/(s C_b,k)) F(s)``.

:func:`plate_source_matrix` builds ``Y_s`` from the modal basis of :mod:`shuntcircuit.mechanics.modal_basis`
(plate and residual modes, the spring patch model), so that its zeros of ``det F`` are the eigenvalues of the
state-space :class:`shuntcircuit.stability.coupled.LoopModel` for the same basis. Derivation, assumptions and
checks: ``docs/nyquist_matrix.md``.

SI units: S, F, Hz; ``s`` and ``omega`` in rad/s.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from shuntcircuit import _validation as v
from shuntcircuit._poly import nonzero_roots
from shuntcircuit.mechanics.modal_basis import ModalBasis, basis_for, patch_geometries
from shuntcircuit.mechanics.plate import Plate
from shuntcircuit.stability.nyquist import (
    DRIFT_ZERO,
    F_RESOLUTION,
    MAX_STEP,
    _axis_poles,
    check_drift_model,
    merge_close,
    note_unresolved_phase,
    phase_steps,
    refine_phase_grid,
    require_finite,
    shunt_polynomials,
    winding_count,
)
from shuntcircuit.transducer.piezo import patch_parameters

__all__ = [
    "PlateSourceMatrix",
    "plate_source_matrix",
    "modal_zetas",
    "MultiNyquistResult",
    "nyquist_check_multi",
    "DecayMarginResult",
    "decay_margin_check",
]

#: drift tracking: an interval is refined while the eigenvalue loci of Phi leave their chords (second difference
#: in log frequency) by more than 1/DEV_FACTOR of their distance to the real axis
DEV_FACTOR = 2.0
#: drift tracking: ... or an eigenvalue moves by more than EIG_STEP times its distance to the nearest other one
#: while that move could reach the real axis (ambiguous pairing)
EIG_STEP = 0.5
#: drift tracking: ... or an eigenvalue moves by more than EIG_JUMP (1 + |lambda|)
EIG_JUMP = 0.05
#: drift tracking: deviations and moves below EIG_FLOOR (1 + |lambda|) are not refined further; a locus that close
#: to the real axis counts as touching it (conservative)
EIG_FLOOR = 1e-9
#: drift: a critical drift within this (times 1 + |delta|) of a DC or high-frequency limit value is that limit
LIMIT_MERGE = 1e-8
# from nyquist: F_RESOLUTION (1e-12): frequency intervals are not split below this relative width, and the grids
# are built with no two points closer than that; DRIFT_ZERO (1e-12): a critical drift this close to 0 is at 0
# (a loop zero on the axis at the nominal values: "unconfirmed")
#: drift tracking: refinement rounds (each bisects every interval that needs it)
DRIFT_ROUNDS = 60
#: relative half-widths (multiples of a resonance's damping ratio) of the extra grid points around each
#: lightly damped resonance of the source and of the shunts
_HINT_OFFSETS = np.array([-6.0, -4.0, -3.0, -2.0, -1.5, -1.0, -0.5, 0.0, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0])


# ------------------------------------------------------------------------------------ source matrices


#: the modal sum of :class:`PlateSourceMatrix`: modes beyond this factor of ``|s|`` either way are summed by their
#: series, to this order, in blocks of this many modes (error bound in ``PlateSourceMatrix._compliance``)
_SERIES_RATIO = 10.0
_SERIES_ORDER = 12
_SERIES_BLOCK = 64


class PlateSourceMatrix:
    """``Y_s(s)`` (N x N, S) of patches on a modal plate; build it with :func:`plate_source_matrix`.

    Calling the object, ``Ys(f)``, returns ``Y_s(j 2 pi f)`` of shape ``(f.size, N, N)`` for frequencies ``f``
    in Hz; :meth:`at` evaluates at complex ``s`` (rad/s). With modal dynamic stiffness
    ``Delta_i(s) = M (s^2 + 2 zeta Omega_i s + Omega_i^2)`` (plate and residual modes of ``basis``), coupling
    matrix ``Psi`` (modes x patches), ``Gamma = diag(gamma)`` and the patch stiffness ``K = diag(K_k)``::

        Y_s(s) = s diag(Cp) + s Gamma S (I + K S)^-1 Gamma,     S(s) = Psi^T Delta(s)^-1 Psi

    (the elimination of the modal coordinates from the state-space equations of
    :class:`shuntcircuit.stability.coupled.LoopModel`; derivation in docs/nyquist_matrix.md).

    Parameters
    ----------
    basis : ModalBasis
        The modal basis (retained and residual modes).
    Cp, gamma, stiffness : array_like, shape (N,)
        Blocked capacitances (F), couplings (N/V), edge-rotation stiffnesses (N/m).
    zeta : float
        Viscous modal damping ratio (of the design band).
    damping : {"viscous", "none"}
        Label of the damping model (``"none"`` is refused by :func:`nyquist_check_multi`).
    chunk : int
        Frequencies per evaluation block.
    zetas : array_like, shape (basis.n_modes,), optional
        Per-mode damping ratios (basis order: plate modes, then residual modes), e.g. a lower damping of the
        modes below the design band (:func:`plate_source_matrix` ``loss_floor``); default ``zeta`` for every mode.

    Attributes
    ----------
    basis : ModalBasis
        The modal basis.
    Cp, gamma, stiffness : ndarray, shape (N,)
        Blocked capacitances (F), couplings (N/V), edge-rotation stiffnesses (N/m).
    zeta : float
        Viscous modal damping ratio of the design band (0 for ``damping="none"``).
    zetas : ndarray, shape (basis.n_modes,)
        Per-mode viscous damping ratios (basis order).
    damping : {"viscous", "none"}
        The damping model.
    """

    #: how the patches drift in :func:`nyquist_check_multi`'s ranges on this source ("cb", "whole", "both")
    drift_model = "cb"
    #: the keywords of :func:`plate_source_matrix` besides the patches' values that made this source (loss floor,
    #: drift model): pass them on to sources made like it
    options: dict = {}

    def __init__(self, basis: ModalBasis, Cp, gamma, stiffness, zeta: float, damping: str, chunk: int = 16, zetas=None):
        self.basis = basis
        self.Cp = v.readonly(np.asarray(Cp, dtype=float))
        self.gamma = v.readonly(np.asarray(gamma, dtype=float))
        self.stiffness = v.readonly(np.asarray(stiffness, dtype=float))
        self.zeta = float(zeta)
        zs = np.full(basis.omega.size, self.zeta) if zetas is None else np.asarray(zetas, dtype=float)
        if zs.shape != basis.omega.shape or not np.all(np.isfinite(zs) & (zs >= 0)):
            raise ValueError(f"zetas must be {basis.omega.size} finite damping ratios >= 0 (one per mode)")
        self.zetas = v.readonly(zs)
        self.damping = damping
        self._chunk = int(chunk)
        psi = basis.psi
        apsi = np.abs(psi)
        keep = np.any(apsi > 1e-12 * float(apsi.max()), axis=1) if apsi.size else np.zeros(0, bool)
        order = np.argsort(basis.omega[keep], kind="stable")  # by frequency: the modal sum is split by it
        self._omega = basis.omega[keep][order]  # modes with psi = 0 on every patch do not contribute
        z_kept = zs[keep][order]
        # one damping ratio (the usual case): the series' coefficients are applied per frequency, as always;
        # per-mode ratios: folded into the moment tables (keyed by the ratios)
        self._z_modes = None if np.all(z_kept == self.zeta) else z_kept
        self._zkey = self.zeta if self._z_modes is None else ("modes", self._z_modes.tobytes())
        p = psi[keep][order]
        N = basis.n_patches
        # the symmetric psi_i psi_i^T / M_i by its upper triangle: the modal sum as two real matrix products
        iu = np.triu_indices(N)
        self._Ou = np.ascontiguousarray((p[:, :, None] * p[:, None, :])[:, iu[0], iu[1]] / basis.mass)
        self._moments = None  # block sums of the series far from resonance (_moment_tables)
        full = np.zeros((N, N), dtype=int)
        full[iu] = np.arange(iu[0].size)
        full.T[iu] = np.arange(iu[0].size)
        self._full = full.ravel()

    @property
    def n_patches(self) -> int:
        """Number of patches N."""
        return self.basis.n_patches

    @property
    def C_static(self) -> np.ndarray:
        """Static (bonded) capacitance matrix ``lim Y_s / s`` at ``s -> 0`` (N x N, F), real symmetric."""
        N = self.n_patches
        S0 = self.basis.static_compliance()
        X = np.linalg.solve(np.eye(N) + S0 * self.stiffness[None, :], S0)
        return np.diag(self.Cp) + self.gamma[:, None] * X * self.gamma[None, :]

    @property
    def slowest_decay(self) -> float:
        """``min(zeta * Omega_min)`` (1/s) over the modes (per-mode ratios: ``min_i zeta_i Omega_i``): no mode of the
        damped plate (patch stiffness included) decays slower (:func:`decay_margin_check`); infinite when no mode
        reaches the ports."""
        if not self._omega.size:
            return math.inf
        if self._z_modes is None:
            return self.zeta * float(np.min(self._omega))
        return float(np.min(self._z_modes * self._omega))

    @property
    def resonances(self) -> tuple[np.ndarray, np.ndarray]:
        """Natural frequencies (Hz) of the coupled modes and their relative half-widths (the damping ratio):
        the grid of :func:`nyquist_check_multi` is made dense around them."""
        if self._z_modes is None:
            return self._omega / (2.0 * math.pi), np.full(self._omega.size, max(self.zeta, 1e-4))
        return self._omega / (2.0 * math.pi), np.maximum(self._z_modes, 1e-4)

    def at(self, s) -> np.ndarray:
        """``Y_s(s)`` at complex frequencies ``s``.

        Parameters
        ----------
        s : complex or array_like
            Laplace variable, rad/s (any shape; flattened).

        Returns
        -------
        ndarray of complex, shape (s.size, N, N)
            ``Y_s``, S.
        """
        s = np.asarray(s, dtype=complex).ravel()
        N = self.n_patches
        K, g = self.stiffness, self.gamma
        eye = np.eye(N)[None]
        idx = np.arange(N)
        S = self._compliance(s)
        if np.any(K):
            S = np.linalg.solve(eye + S * K[None, None, :], S)  # (I + S K)^-1 S = S (I + K S)^-1
        Y = s[:, None, None] * (g[None, :, None] * S * g[None, None, :])
        Y[:, idx, idx] += s[:, None] * self.Cp[None, :]
        return Y

    def _moment_tables(self):
        """Block sums for the modal sum far from resonance: ``head[b, m] = sum_{i < bB} O_i Omega_i^m`` and
        ``tail[b, m] = sum_{i >= bB} O_i Omega_i^-(m + 2)`` (modes sorted by frequency, ``B =``
        :data:`_SERIES_BLOCK`), ``m = 0 ..`` :data:`_SERIES_ORDER`; they depend on the basis only (shared by the
        sources on it)."""
        if self._z_modes is not None:
            return self._mode_moment_tables()
        if self._moments is None:
            self._moments = self.basis.__dict__.get("_series_moments")
        if self._moments is None:
            Om, Ou = self._omega, self._Ou
            n, B = Om.size, _SERIES_BLOCK
            starts = np.arange(0, n, B)
            m = np.arange(_SERIES_ORDER + 1)
            K = Ou.shape[1]
            head = np.zeros((starts.size + 1, m.size, K))
            tail = np.zeros((starts.size + 1, m.size, K))
            if n:
                lo = np.add.reduceat(Ou[:, None, :] * (Om[:, None] ** m)[:, :, None], starts, axis=0)
                hi = np.add.reduceat(Ou[:, None, :] * (Om[:, None] ** -(m + 2.0))[:, :, None], starts, axis=0)
                head[1:] = np.cumsum(lo, axis=0)
                tail[:-1] = np.cumsum(hi[::-1], axis=0)[::-1]
            self._moments = (head, tail)
            self.basis.__dict__["_series_moments"] = self._moments
        return self._moments

    def _series_coefficients(self) -> np.ndarray:
        """Per-mode series coefficients ``c_m(zeta_i)``, shape (modes, :data:`_SERIES_ORDER` + 1)."""
        z = self._z_modes
        c = np.zeros((z.size, _SERIES_ORDER + 1))
        c[:, 0] = 1.0
        c[:, 1] = -2.0 * z
        for m in range(2, c.shape[1]):
            c[:, m] = -2.0 * z * c[:, m - 1] - c[:, m - 2]
        return c

    def _mode_moment_tables(self):
        """:meth:`_moment_tables` with per-mode damping: ``head[b, m] = sum_{i < bB} c_m(zeta_i) O_i Omega_i^m``,
        ``tail[b, m] = sum_{i >= bB} c_m(zeta_i) O_i Omega_i^-(m + 2)`` (memoised on the basis per set of ratios)."""
        memo = self.basis.__dict__.setdefault("_mode_series_moments", {})
        if self._zkey not in memo:
            Om, Ou = self._omega, self._Ou
            n, B = Om.size, _SERIES_BLOCK
            starts = np.arange(0, n, B)
            m = np.arange(_SERIES_ORDER + 1)
            c = self._series_coefficients()
            K = Ou.shape[1]
            head = np.zeros((starts.size + 1, m.size, K))
            tail = np.zeros((starts.size + 1, m.size, K))
            if n:
                lo = np.add.reduceat(Ou[:, None, :] * (c * Om[:, None] ** m)[:, :, None], starts, axis=0)
                hi = np.add.reduceat(Ou[:, None, :] * (c * Om[:, None] ** -(m + 2.0))[:, :, None], starts, axis=0)
                head[1:] = np.cumsum(lo, axis=0)
                tail[:-1] = np.cumsum(hi[::-1], axis=0)[::-1]
            memo[self._zkey] = (head, tail)
        return memo[self._zkey]

    def _compliance(self, s: np.ndarray) -> np.ndarray:
        """The plate's rotation compliance matrix ``sum_i psi_i psi_i^T / (M (s^2 + 2 zeta Omega_i s +
        Omega_i^2))`` at ``s`` (rad/s), shape (s.size, N, N): the costly modal sum, which depends on the basis and
        ``zeta`` only, so it is memoised on the basis and shared by sources that differ in the patches' values
        (the model variants of one design job).

        Modes within a factor :data:`_SERIES_RATIO` of ``|s|`` (snapped outwards to blocks of
        :data:`_SERIES_BLOCK`) are summed term by term; those further above and below by the convergent series
        ``1 / (Omega^2 + 2 zeta Omega s + s^2) = sum_m c_m s^m / Omega^(m + 2)`` (``Omega > R |s|``) and ``sum_m
        c_m Omega^m / s^(m + 2)`` (``Omega < |s| / R``), ``c_0 = 1``, ``c_1 = -2 zeta``, ``c_m = -2 zeta c_(m-1) -
        c_(m-2)`` (``|c_m| <= m + 1``), to order :data:`_SERIES_ORDER`: a relative error below ``(P + 2)
        R^-(P + 1)``, 1.4e-12, of the part so summed."""
        N = self.n_patches
        memo = self.basis.__dict__.setdefault("_compliance_memo", {})
        keys = [(self._zkey, complex(x)) for x in s.tolist()]
        new = np.array(list(dict.fromkeys(k[1] for k in keys if k not in memo)), dtype=complex)
        if new.size:
            if len(memo) + new.size > 200_000:  # about 0.2 GB for six patches
                memo.clear()
                new = np.array(list(dict.fromkeys(k[1] for k in keys)), dtype=complex)
            Om, Ou = self._omega, self._Ou
            per_mode = self._z_modes is not None
            z = self._z_modes if per_mode else self.zeta
            n, B, R = Om.size, _SERIES_BLOCK, _SERIES_RATIO
            head, tail = self._moment_tables()
            c = np.zeros(_SERIES_ORDER + 1)
            c[0] = 1.0
            if per_mode:  # the coefficients are in the tables
                c[:] = 1.0
            else:
                if c.size > 1:
                    c[1] = -2.0 * z
                for m in range(2, c.size):
                    c[m] = -2.0 * z * c[m - 1] - c[m - 2]
            mpow = np.arange(c.size)
            new = new[np.argsort(np.abs(new), kind="stable")]  # neighbours in |s| share a window of modes
            for i0 in range(0, new.size, self._chunk):
                ss = new[i0 : i0 + self._chunk]
                a = np.abs(ss)
                b_lo = int(np.searchsorted(Om, a.min() / R)) // B
                b_hi = min(-(-int(np.searchsorted(Om, a.max() * R, side="right")) // B), head.shape[0] - 1)
                if np.max(z, initial=0.0) >= 1.0:  # overdamped: |c_m| unbounded by m + 1: all term by term
                    b_lo, b_hi = 0, head.shape[0] - 1
                j_lo, j_hi = b_lo * B, min(b_hi * B, n)
                # term by term near resonance, in real arithmetic (small blocks stay in cache)
                w = Om[j_lo:j_hi]
                zw = z[j_lo:j_hi] if per_mode else z
                sr, si = ss.real[:, None], ss.imag[:, None]
                dr = w * w + sr * (sr + 2.0 * zw * w) - si * si
                di = si * (2.0 * sr + 2.0 * zw * w)
                inv = 1.0 / (dr * dr + di * di)
                dr *= inv
                di *= -inv
                S = dr @ Ou[j_lo:j_hi] + 1j * (di @ Ou[j_lo:j_hi])
                if j_hi < n:  # modes far above |s|
                    S += (c * ss[:, None] ** mpow) @ tail[b_hi]
                if j_lo > 0:  # modes far below |s|
                    S += (c * ss[:, None] ** -(mpow + 2.0)) @ head[b_lo]
                for x, Sx in zip(ss.tolist(), S[:, self._full].reshape(-1, N, N), strict=True):
                    memo[(self._zkey, x)] = Sx
        return np.array([memo[k] for k in keys]).reshape(s.size, N, N)

    def __call__(self, f) -> np.ndarray:
        f = v.frequency(f).ravel()
        # memoised by frequency: checks of several shunts on one plate share most of their grid
        memo = self.__dict__.setdefault("_memo", {})
        new = np.array([x for x in dict.fromkeys(f.tolist()) if x not in memo], dtype=float)
        if new.size:
            if len(memo) + new.size > 400_000:
                memo.clear()
                new = np.unique(f)
            for x, Y in zip(new.tolist(), self.at(2j * np.pi * new), strict=True):
                memo[x] = Y
        N = self.n_patches
        return np.array([memo[x] for x in f.tolist()]).reshape(f.size, N, N)

    def __repr__(self) -> str:
        return (
            f"PlateSourceMatrix(N={self.n_patches}, modes={self.basis.n_plate}+{self.basis.n_residual}, "
            f"f_cut={self.basis.f_cut:.6g} Hz, damping={self.damping!r}, zeta={self.zeta:.6g})"
        )


def plate_source_matrix(
    plate: Plate,
    patches,
    *,
    f_cut: float | None = None,
    Cp=None,
    gamma=None,
    stiffness=None,
    model: str = "spring",
    damping: str = "viscous",
    residual: bool = True,
    zeta: float | None = None,
    basis: ModalBasis | None = None,
    loss_floor: float | None = None,
    f_floor: float | None = None,
    drift_model: str = "cb",
) -> PlateSourceMatrix:
    """Short-circuit admittance matrix ``Y_s`` of ``patches`` on the simply supported ``plate`` (modal model).

    Same modal basis (:func:`shuntcircuit.mechanics.modal_basis.modal_basis`, residual modes included) and the
    same patch parameters (:func:`shuntcircuit.transducer.piezo.patch_parameters`) as
    :class:`shuntcircuit.stability.coupled.LoopModel`: for the same inputs the zeros of
    ``det(Y_s + diag(Y_sh))`` are exactly the state-space closed-loop poles.

    Parameters
    ----------
    plate : Plate
        Simply supported plate (``eta`` sets the default damping).
    patches : sequence of PatchGeometry or piezo.Patch
        The N patches (disjoint, inside the plate).
    f_cut : float
        Modes up to ``f_cut`` (Hz) are retained (the residual modes carry the rest); or give ``basis``.
    Cp, gamma, stiffness, model
        Blocked capacitance (F), coupling (N/V), edge-rotation stiffness (N/m), one number or one per patch;
        defaults and ``model`` ("spring", "paper", "pin-force") as
        :func:`shuntcircuit.transducer.piezo.patch_parameters`.
    damping : {"viscous", "none"}
        "viscous" (default): modal damping ratio ``zeta`` (default ``plate.eta / 2``, what the state space
        uses); "none": undamped (poles on the ``j omega`` axis: for comparisons, not for
        :func:`nyquist_check_multi`).
    residual : bool
        Add the residual modes (default True): exact static (bonded) capacitance, blocked one at high frequency.
    zeta : float, optional
        Viscous damping ratio (``damping="viscous"`` only).
    basis : ModalBasis, optional
        Use this basis (e.g. ``LoopModel(...).basis``) instead of building one; then ``f_cut`` must be None.
    loss_floor, f_floor : float, optional
        The plate's loss factor below the design band (dimensionless, > 0) and the band's lower edge (Hz, > 0),
        given together: the modes below ``f_floor`` get ``zeta = min(2 zeta, loss_floor) / 2`` (a bare plate is
        often much less damped far below the band than in it; :func:`modal_zetas`). None: one ``zeta``.
    drift_model : {"cb", "whole", "both"}
        How the patches drift in the drift ranges of :func:`nyquist_check_multi` on this source (its default;
        the attribute ``drift_model``).

    Returns
    -------
    PlateSourceMatrix
        Callable ``f -> Y_s(j 2 pi f)``, shape ``(f.size, N, N)``, complex, S; its ``Cp`` are the blocked
        capacitances that :func:`nyquist_check_multi` needs as ``Cp``.

    Raises
    ------
    TypeError
        ``plate`` is not a Plate, ``residual`` not a bool, ``basis`` not a ModalBasis, or a patch has no
        footprint.
    ValueError
        Bad or overlapping patches; missing or invalid patch parameters; unknown ``damping`` (or a non-zero
        ``zeta`` with ``"none"``); neither or both of ``f_cut`` and ``basis``; a ``basis`` for another number
        of patches; an ``f_cut`` below the first natural frequency.
    """
    if not isinstance(plate, Plate):
        raise TypeError(f"plate must be a Plate; got {type(plate).__name__}")
    if not isinstance(residual, bool | np.bool_):
        raise TypeError(f"residual must be True or False; got {residual!r}")
    geoms = patch_geometries(plate, patches)
    Cp_a, gamma_a, K_a = patch_parameters(plate, patches, Cp, gamma, stiffness, model)
    if damping == "viscous":
        z = plate.eta / 2.0 if zeta is None else v.nonnegative("zeta", zeta)
    elif damping == "none":
        if zeta is not None and v.nonnegative("zeta", zeta) != 0.0:
            raise ValueError(f"zeta must be None or 0 with damping='none'; got zeta={zeta!r}")
        z = 0.0
    else:
        raise ValueError(f"damping must be 'viscous' or 'none'; got {damping!r}")
    drift_model = check_drift_model(drift_model)
    basis = basis_for(plate, geoms, f_cut, basis, residual)
    src = PlateSourceMatrix(basis, Cp_a, gamma_a, K_a, z, damping, zetas=modal_zetas(basis, z, loss_floor, f_floor))
    src.drift_model = drift_model
    # what a source on the same plate (another basis, other patch values) needs to be judged alike
    src.options = {"loss_floor": loss_floor, "f_floor": f_floor, "drift_model": drift_model}
    return src


def modal_zetas(basis: ModalBasis, zeta: float, loss_floor: float | None, f_floor: float | None) -> np.ndarray | None:
    """Per-mode viscous damping ratios of ``basis`` with the low-frequency loss floor: ``zeta`` for every mode,
    ``min(2 zeta, loss_floor) / 2`` for the modes below ``f_floor`` (Hz); None when neither is given.

    Parameters
    ----------
    basis : ModalBasis
    zeta : float
        Damping ratio in the design band (dimensionless, >= 0).
    loss_floor : float or None
        Loss factor of the plate below the band (dimensionless, > 0).
    f_floor : float or None
        Lower edge of the design band, Hz (> 0).

    Returns
    -------
    ndarray, shape (basis.n_modes,), or None

    Raises
    ------
    ValueError
        Only one of ``loss_floor`` and ``f_floor`` given, or either not finite and > 0.
    """
    if loss_floor is None and f_floor is None:
        return None
    if loss_floor is None or f_floor is None:
        raise ValueError(
            f"loss_floor and f_floor go together (the loss factor below the band and the band's lower edge); "
            f"got loss_floor={loss_floor!r}, f_floor={f_floor!r}"
        )
    floor = v.positive("loss_floor", loss_floor)
    f_lo = v.positive("f_floor", f_floor, "Hz")
    return np.where(basis.omega < 2.0 * math.pi * f_lo, min(zeta, floor / 2.0), zeta)


# ------------------------------------------------------------------------------------------ shunts


@dataclass(frozen=True)
class _Shunt:
    num: np.ndarray
    den: np.ndarray
    n_rhp_poles: int
    hidden_rhp: np.ndarray
    c_inf: float  # lim Y / s at infinity (F)
    order: int  # r: order of the row at s = 0
    c0: float  # lim Y / s at 0 when Y(0) = 0 (F), else 0
    dc_zero: bool  # Y(0) = 0 (row order 1)
    poles: np.ndarray
    zeros: np.ndarray

    def Y(self, s):
        return np.polyval(self.num, s) / np.polyval(self.den, s)


def _is_open(shunt) -> bool:
    return shunt is None or (isinstance(shunt, str) and shunt == "open")


def _shunt_data(shunt, k: int) -> _Shunt:
    if _is_open(shunt):
        num, den = np.zeros(1), np.ones(1)
    else:
        if isinstance(shunt, str):
            raise ValueError(f"shunts[{k}] must be a OnePort, a (num, den) pair, None or 'open'; got {shunt!r}")
        try:
            num, den = shunt_polynomials(shunt)
        except TypeError as exc:
            raise TypeError(f"shunts[{k}]: {exc}") from exc
        except ValueError as exc:
            raise ValueError(f"shunts[{k}]: {exc}") from exc
    if num.size > den.size + 1:
        raise ValueError(
            f"shunts[{k}] admittance is improper by more than one degree (numerator degree "
            f"{num.size - 1}, denominator degree {den.size - 1}): more than a capacitor at high "
            "frequency"
        )
    c_inf = float(num[0] / den[0]) if num.size == den.size + 1 else 0.0
    if not np.any(num):  # open circuit: Y_sh = 0
        return _Shunt(num, den, 0, np.zeros(0, complex), 0.0, 1, 0.0, True, np.zeros(0, complex), np.zeros(0, complex))
    zr, kz = nonzero_roots(num)
    pr, kp = nonzero_roots(den)
    # common factors of num/den: hidden modes (not seen by the port), as nyquist.nyquist_check
    scale = max(float(np.max(np.abs(np.concatenate([zr, pr, [1.0]])))), 1.0)
    hidden, poles, zeros = [], list(pr), []
    for z in zr:
        if poles:
            d = np.abs(np.array(poles) - z)
            j = int(np.argmin(d))
            if d[j] <= 1e-7 * max(abs(z), 1e-9 * scale):
                hidden.append(poles.pop(j))
                continue
        zeros.append(z)
    hidden = np.array(hidden, complex)
    hidden_rhp = hidden[hidden.real > 1e-9 * np.maximum(np.abs(hidden), 1.0)]
    poles = np.array(poles, complex)
    P = int(np.sum(poles.real > 0))
    m = kz - kp
    c0 = float(num[num.size - 1 - kz] / den[den.size - 1 - kp]) if m == 1 else 0.0
    return _Shunt(num, den, P, hidden_rhp, c_inf, 1 if m >= 1 else m, c0, m >= 1, poles, np.array(zeros))


def _shunt_list(shunts, N: int) -> list:
    if _is_open(shunts) or isinstance(shunts, str):
        return [shunts] * N
    if (
        isinstance(shunts, tuple)
        and len(shunts) == 2
        and not any(hasattr(x, "admittance_polynomials") or _is_open(x) or isinstance(x, tuple) for x in shunts)
    ):
        return [shunts] * N  # one (num, den) pair for every patch
    if hasattr(shunts, "admittance_polynomials"):
        return [shunts] * N
    if isinstance(shunts, Sequence):
        shunts = list(shunts)
        if len(shunts) == 1:
            return shunts * N
        if len(shunts) != N:
            raise ValueError(f"shunts must be one shunt or one per patch ({N}); got {len(shunts)}")
        return shunts
    raise TypeError(
        f"shunts must be a OnePort, a (num, den) pair, or a sequence of them (one per patch); got "
        f"{type(shunts).__name__}"
    )


# ------------------------------------------------------------------------------------------ result


@dataclass(frozen=True)
class MultiNyquistResult:
    """Outcome of :func:`nyquist_check_multi`.

    Attributes
    ----------
    status : {"stable", "unstable", "marginal", "unconfirmed"}
        As :class:`shuntcircuit.stability.nyquist.NyquistResult`.
    n_rhp_zeros : int
        ``Z = P - W``: growing loop modes (a complex pair counts 2), conserved-charge zeros at ``s = 0``
        excluded.
    n_rhp_poles : int
        ``P``: RHP poles of all shunts (after removing common factors of each shunt's numerator and denominator).
    winding : float
        ``W`` before rounding.
    hidden_rhp : ndarray
        RHP roots common to a shunt's numerator and denominator (any of them makes the status "unstable").
    order_at_zero : int
        ``sum r_k``: order of ``det F`` at ``s = 0`` removed by the normalisation.
    orders : tuple of int
        ``r_k`` per patch.
    C_total : ndarray
        ``C_tot,k`` (F) per patch.
    f : ndarray
        Frequencies (Hz) of the refined Nyquist grid.
    H : ndarray
        Normalised determinant on ``f``.
    min_abs_H : float
        Closest approach of ``H`` to the origin.
    min_sigma : float
        Smallest singular value of the normalised matrix ``diag(d_k) F`` on the grid (``|H|`` for N = 1): the
        status is "marginal" when it is below ``tol``.
    drift_range : tuple of float or None
        None unless the result is stable (an "unconfirmed" one has none). For a stable result (and
        ``drift=True``): ``(delta_lo, delta_hi)``, ``delta_lo < 0 < delta_hi``: the loop
        is stable for every common drift ``C_b,k -> C_b,k (1 + delta)`` with ``delta_lo < delta < delta_hi``
        and has a zero on the ``j omega`` axis (or at 0 or infinity) at each finite bound; ``-inf``/``inf``
        when unbounded. ``delta_lo <= -1`` means the range reaches non-positive blocked capacitances.
    drift_frequencies : tuple of float or None
        Frequencies (Hz) where the bounds are attained: 0 for the DC limit, ``inf`` for the high-frequency
        limit, ``nan`` for an unbounded side.
    drift_crossings : ndarray, shape (n, 2)
        The located real-axis crossings of the eigenvalue loci of ``Phi`` as rows ``(f Hz, delta)``, limits
        included (DC at f = 0, high frequency at f = inf). Crossings that cannot tighten the range are not
        all located.
    notes : tuple of str
        What the grid or the frequency range did not resolve (empty when resolved).
    """

    status: str
    n_rhp_zeros: int
    n_rhp_poles: int
    winding: float
    hidden_rhp: np.ndarray
    order_at_zero: int
    orders: tuple
    C_total: np.ndarray
    f: np.ndarray
    H: np.ndarray
    min_abs_H: float
    min_sigma: float
    drift_range: tuple | None = None
    drift_frequencies: tuple | None = None
    drift_crossings: np.ndarray | None = None
    notes: tuple = ()

    @property
    def stable(self) -> bool:
        """Whether ``status == "stable"``."""
        return self.status == "stable"

    @property
    def n_patches(self) -> int:
        """Number of patches N."""
        return len(self.orders)


# ------------------------------------------------------------------------------------------ check


def _int_param(name, value, lo):
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < lo:
        raise ValueError(f"{name} must be an integer >= {lo}; got {value!r}")
    return int(value)


def _grid_params(f_min, f_max, n_points, max_refine) -> tuple[float, float, int, int]:
    """Validated Nyquist grid parameters: ``0 < f_min < f_max`` (Hz), ``n_points >= 100``, ``max_refine >= 0``."""
    f_max = v.positive("f_max", f_max, "Hz")
    f_min = v.positive("f_min", f_min, "Hz")
    if not f_min < f_max:
        raise ValueError(f"f_min must be < f_max; got f_min={f_min!r} Hz, f_max={f_max!r} Hz")
    return f_min, f_max, _int_param("n_points", n_points, 100), _int_param("max_refine", max_refine, 0)


def _hint_points(f0, width, f_min, f_max, spacing) -> np.ndarray:
    """Extra grid points around the resonances ``f0`` (Hz) whose relative half-width is below twice the
    relative grid ``spacing`` (the others are resolved by the log grid)."""
    f0 = np.asarray(f0, dtype=float).ravel()
    width = np.broadcast_to(np.asarray(width, dtype=float), f0.shape)
    ok = np.isfinite(f0) & (f0 > f_min) & (f0 < f_max) & np.isfinite(width) & (width > 0) & (width < 2.0 * spacing)
    if not np.any(ok):
        return np.zeros(0)
    pts = (f0[ok, None] * (1.0 + width[ok, None] * _HINT_OFFSETS[None, :])).ravel()
    return pts[(pts > f_min) & (pts < f_max)]


def smallest_singular_value(M: np.ndarray, det: np.ndarray | None = None) -> float:
    """The smallest singular value over a stack of square matrices, ``min_k sigma_min(M_k)``, exactly as a full
    batched SVD gives it, with the SVD taken only where it can matter.

    Bounds per matrix (``N x N``): ``sigma_min <= min_j |M e_j|`` (a column's norm) and ``sigma_min >= |det M| /
    |M|_F^(N - 1)`` (the other singular values are at most the Frobenius norm). The SVD runs on the matrices with the
    smallest upper bounds, then on every one whose lower bound is below the best value found: on a lightly damped
    plate's dense grid (10^5 frequencies and more) a few hundred SVDs instead of all.

    Parameters
    ----------
    M : ndarray, shape (K, N, N)
        The matrices.
    det : ndarray, shape (K,), optional
        Their determinants, when already known.

    Returns
    -------
    float
    """
    M = np.asarray(M)
    K, N = M.shape[0], M.shape[-1]
    if K <= 256 or N == 1:
        return float(np.min(np.linalg.svd(M, compute_uv=False)[:, -1])) if N > 1 else float(np.min(np.abs(M)))
    d = np.abs(np.linalg.det(M) if det is None else np.asarray(det))
    upper = np.sqrt(np.min(np.sum(np.abs(M) ** 2, axis=1), axis=1))
    fro = np.sqrt(np.sum(np.abs(M) ** 2, axis=(1, 2)))
    with np.errstate(divide="ignore", invalid="ignore"):
        lower = np.where(fro > 0, d / fro ** (N - 1), 0.0)
    first = np.argsort(upper)[:64]
    best = float(np.min(np.linalg.svd(M[first], compute_uv=False)[:, -1]))
    rest = np.setdiff1d(np.flatnonzero(lower <= best), first)
    for i in range(0, rest.size, 4096):
        chunk = rest[i : i + 4096]
        best = min(best, float(np.min(np.linalg.svd(M[chunk], compute_uv=False)[:, -1])))
    return best


def nyquist_check_multi(
    source_matrix,
    shunts,
    f_max: float,
    *,
    Cp=None,
    f_min: float = 1e-3,
    n_points: int = 4000,
    max_refine: int = 12,
    tol: float = 1e-9,
    drift: bool = True,
    drift_model: str | None = None,
) -> MultiNyquistResult:
    """Count the growing modes of N patches (source matrix ``Y_s``) shunted by ``shunts``, and their drift range.

    Parameters
    ----------
    source_matrix : callable
        ``f -> Y_s(j 2 pi f)``, shape ``(f.size, N, N)``, complex, S, vectorised over frequencies in Hz (e.g.
        :func:`plate_source_matrix`, or any callable with the attributes below). Must
        have no DC path (``Y_s(0) = 0``), no poles in ``Re s >= 0`` (passive, causal, damped) and tend to
        ``j 2 pi f diag(Cp)``. Optional attributes used when present: ``Cp`` (the default of the ``Cp`` argument),
        ``C_static`` (``lim Y_s/s`` at 0, N x N, F; the DC limit of the drift; estimated at ``f_min``
        otherwise), ``resonances`` (``(f0 Hz, relative half-width)``: the grid is made dense there).
    shunts : OnePort, (num, den), None/"open", or a sequence of them (one per patch)
        Shunt admittances, polynomials in ``s`` (rad/s, highest power first); one shunt is used on every patch.
    f_max : float
        Highest frequency of the grid, Hz (``H`` must be back near 1 there; checked).
    Cp : float or sequence, optional
        Blocked (high-frequency) capacitance of each patch, F (> 0); default ``source_matrix.Cp``.
    f_min : float
        Lowest frequency, Hz (``H`` must be near its real DC value there; checked).
    n_points : int
        Initial log-spaced grid (>= 100), refined (up to ``max_refine`` bisections) until the phase of ``H``
        changes by less than ``nyquist.MAX_STEP`` rad between neighbours.
    max_refine : int
        Refinement rounds of the Nyquist grid (>= 0).
    tol : float
        A smallest singular value of the normalised matrix ``diag(d_k) F`` below this (``|H|`` for one patch)
        counts as a loop zero on the axis ("marginal"); > 0.
    drift : bool
        Compute ``drift_range`` for a stable result (default True).
    drift_model : {"cb", "whole", "both"}, optional
        How the patches drift in ``drift_range`` (default: the source's ``drift_model`` attribute, else "cb"):
        "cb" the blocked capacitances alone (``C_b,k (1 +
        delta)``, coupling fixed); "whole" the whole patches as the temperature model moves them (``C_b,k`` and
        ``gamma_k^2`` by ``1 + delta``, so ``Y_s -> (1 + delta) Y_s``); "both" the range that holds under both
        (the intersection).

    Returns
    -------
    MultiNyquistResult
        Status, count ``Z = P - W``, the grid and normalised determinant, and for a stable loop the exact
        common drift range.

    Raises
    ------
    TypeError
        ``source_matrix`` is not callable, ``drift`` not a bool, or a shunt of an unsupported type.
    ValueError
        Invalid grid parameters (``0 < f_min < f_max`` Hz, ``n_points >= 100``, ``max_refine >= 0``), ``tol``
        not > 0, an undamped plate source (``damping="none"``), a source of the wrong shape, a shunt count
        other than one or N, invalid ``Cp``, or a shunt improper by more than one degree or whose
        high-frequency capacitance cancels ``Cp``.
    FloatingPointError
        ``Y_s + diag(Y_sh)``, the normalised determinant, an eigenvalue of ``Phi`` or a critical drift is NaN
        or infinite (the message names the quantity and the frequency): an error, never a verdict or a bound.

    Notes
    -----
    **Drift range.** With ``C_b,k -> C_b,k (1 + delta)`` the loop matrix is ``F + delta s diag(C_b)``; as
    ``delta`` moves from 0, ``Z`` can change only when a zero of ``det`` crosses the ``j omega`` axis, i.e.
    at a real ``omega`` where ``det(Phi(omega) + delta I) = 0``: ``-delta`` is a *real* eigenvalue of
    ``Phi = diag(1/(s C_b)) F`` (conjugate symmetry covers ``omega < 0``). So every real-axis crossing of an
    eigenvalue locus of ``Phi(omega)``, ``0 < omega < infinity``, at real part ``x`` gives a critical drift
    ``delta = -x``; the limits add ``omega -> infinity`` (``Phi -> diag(C_tot,k / C_b,k)``: a zero through
    infinity) and ``omega -> 0`` (patches with ``Y_sh,k(0) = 0``: the eigenvalues of
    ``diag(1/C_b) (C_static + diag(c_k))`` on that subset, ``c_k = lim Y_sh,k/s``; a zero through the origin;
    the other patches' eigenvalues go to infinity). The range is bounded by the critical values nearest 0 on
    each side.

    The loci are tracked interval by interval on the Nyquist grid (no global ordering is needed): the
    eigenvalues at the two ends of each interval are paired by minimum total distance (nearest neighbours,
    Hungarian assignment where those are not a permutation). A pair whose imaginary part changes sign is a
    crossing: its frequency is bisected (re-pairing at every midpoint) to a relative width ``F_RESOLUTION`` and
    ``x`` interpolated at ``Im = 0``. Without a sign change, a hidden double crossing would need the locus to
    leave its chord by more than its distance to the real axis, so an interval is bisected (in log frequency)
    while that distance is below ``DEV_FACTOR`` times the locus' deviation from the chord of its neighbours
    (second difference), while a move exceeds ``EIG_JUMP (1 + |lambda|)``, or while the pairing is ambiguous
    (move above ``EIG_STEP`` times the distance to the nearest other eigenvalue) near the axis. Deviations
    below ``EIG_FLOOR (1 + |lambda|)`` are not refined: a locus that close to the axis is counted as touching it
    (conservative by about that much). Only intervals whose eigenvalues could still tighten the current bounds
    are refined or bisected. Critical values within ``LIMIT_MERGE`` of a limit value are attributed to the
    limit (a locus that runs into its limit along the real axis). The method assumes, like the winding count,
    that the loci are resolved by the grid at the scale of their curvature (aliasing of a whole excursion
    between two grid points is not detected) and that ``f_min``/``f_max`` are in the asymptotic ranges.

    **Degenerate loops.** No two grid points are closer than ``F_RESOLUTION`` (relative): coincident hint
    points (degenerate plate modes) are merged. What the grid cannot decide is "unconfirmed" with a note and
    no drift range, never "stable": a shunt pole on the ``j omega`` axis, a phase jump of ``H`` inside an
    interval that cannot be split, a critical drift at ``delta = 0`` (a loop zero on the axis at the nominal
    values, e.g. a zero of ``det F`` at DC beyond the shunts' order). A NaN anywhere raises.
    """
    if not callable(source_matrix):
        raise TypeError(
            f"source_matrix must be a callable f -> Y_s (S, shape (nf, N, N)); got {type(source_matrix).__name__}"
        )
    f_min, f_max, n_points, max_refine = _grid_params(f_min, f_max, n_points, max_refine)
    tol = v.positive("tol", tol)
    if not isinstance(drift, bool | np.bool_):
        raise TypeError(f"drift must be True or False; got {drift!r}")
    if drift_model is None:
        drift_model = getattr(source_matrix, "drift_model", "cb")
    drift_model = check_drift_model(drift_model)
    if getattr(source_matrix, "damping", None) == "none":
        raise ValueError(
            "source_matrix is undamped (damping='none'): its poles lie on the j omega axis, where the "
            "argument principle needs an indented contour; use damping='viscous'"
        )

    def source(f):
        Y = np.array(source_matrix(f), dtype=complex)
        if Y.ndim != 3 or Y.shape[0] != f.size or Y.shape[1] != Y.shape[2]:
            raise ValueError(
                f"source_matrix must return an array of shape (nf, N, N) for nf = {f.size} "
                f"frequencies; got shape {Y.shape}"
            )
        return Y

    N = source(np.array([f_min])).shape[1]
    if Cp is None:
        Cp = getattr(source_matrix, "Cp", None)
        if Cp is None:
            raise ValueError(
                "Cp must be given (blocked capacitance per patch, F) when source_matrix has no "
                "Cb attribute; got Cp=None"
            )
    Cb = np.atleast_1d(np.asarray(Cp, dtype=float)).ravel()
    if Cb.size == 1:
        Cb = np.full(N, float(Cb[0]))
    if Cb.size != N:
        raise ValueError(f"Cp must be one capacitance or one per patch ({N}); got {Cb.size} values")
    for c in Cb:
        v.positive("Cp", c, "F")
    sh = [_shunt_data(s, k) for k, s in enumerate(_shunt_list(shunts, N))]

    P = sum(s.n_rhp_poles for s in sh)
    hidden_rhp = np.concatenate([s.hidden_rhp for s in sh]) if sh else np.zeros(0, complex)
    Ctot = Cb + np.array([s.c_inf for s in sh])
    for k in range(N):
        if abs(Ctot[k]) <= 1e-12 * Cb[k]:
            raise ValueError(
                f"Cp + the high-frequency capacitance of shunts[{k}] is zero ({Cb[k]:.6g} F + "
                f"{sh[k].c_inf:.6g} F): the loop has no capacitive limit; the check needs one"
            )
    r = np.array([s.order for s in sh])
    a = 2.0 * math.pi * math.sqrt(f_min * f_max)

    def F_of(f):
        s = 2j * np.pi * f
        F = source(f)
        for k, s_k in enumerate(sh):
            F[:, k, k] += s_k.Y(s)
        return require_finite("nyquist_check_multi", "Y_s + diag(Y_sh)", F, f)

    def H_of(f, F):
        s = 2j * np.pi * f
        d = (s[:, None] + a) ** (r[None, :] - 1) / (Ctot[None, :] * s[:, None] ** r[None, :])
        return require_finite("nyquist_check_multi", "H (normalised determinant)", np.linalg.det(d[:, :, None] * F), f)

    # grid: log-spaced, dense around the source's resonances and the shunts' lightly damped poles and zeros
    f = np.geomspace(f_min, f_max, n_points)
    spacing = math.log(f_max / f_min) / (n_points - 1)
    extra = [f]
    res = getattr(source_matrix, "resonances", None)
    if res is not None:
        extra.append(_hint_points(res[0], res[1], f_min, f_max, spacing))
    for s_k in sh:
        pz = np.concatenate([s_k.poles, s_k.zeros])
        pz = pz[np.abs(pz) > 0]
        extra.append(_hint_points(np.abs(pz) / (2 * math.pi), np.abs(pz.real) / np.abs(pz), f_min, f_max, spacing))
    # The hint points of different resonances can coincide: on a plate with a rational aspect ratio the natural
    # frequencies are in integer ratios (degenerate pairs such as (5, 4) and (3, 5) on 0.4 x 0.3 m differ only by
    # rounding) and the offsets 1 + k zeta are rational too, so f_a (1 + k_a zeta) and f_b (1 + k_b zeta) can
    # land one or two ulps apart. np.unique kept all of them; three such points have equal log f, and the drift
    # tracking's second difference in log frequency (_deviation) divided 0 by 0: a NaN deviation that silently
    # switched off the refinement of those intervals (and a RuntimeWarning). Points closer than F_RESOLUTION
    # are one frequency: merge them (and never split an interval below it).
    f = merge_close(np.concatenate(extra))
    F = F_of(f)
    H = H_of(f, F)
    notes = []
    axis = np.concatenate([_axis_poles(s_k.poles) for s_k in sh]) if sh else np.zeros(0)
    if axis.size:
        notes.append(
            "a shunt has a pole on the j omega axis at "
            + ", ".join(f"{x:.6g}" for x in np.sort(axis))
            + " Hz: the contour passes through it (it would need an indentation); not decided"
        )
    for _ in range(max_refine):
        bad = np.flatnonzero((phase_steps(H) > MAX_STEP) & (f[1:] / f[:-1] - 1.0 >= 2.0 * F_RESOLUTION))
        if bad.size == 0:
            break
        fm = np.sqrt(f[bad] * f[bad + 1])
        Fm = F_of(fm)
        f = np.insert(f, bad + 1, fm)
        F = np.insert(F, bad + 1, Fm, axis=0)
        H = np.insert(H, bad + 1, H_of(fm, Fm))
    note_unresolved_phase(f, H, max_refine, notes)
    min_abs = float(np.min(np.abs(H)))
    # distance of the normalised matrix to singularity (|H| itself for N = 1): "marginal" below tol
    d_all = (2j * np.pi * f[:, None] + a) ** (r[None, :] - 1) / (
        Ctot[None, :] * (2j * np.pi * f[:, None]) ** r[None, :]
    )
    min_sigma = smallest_singular_value(d_all[:, :, None] * F, H)
    W, Z, status = winding_count(H, P, hidden_rhp.size, min_sigma, tol, notes, f=f, check="nyquist_check_multi")

    drift_range = drift_freqs = crossings = None
    if drift and status == "stable":
        C_static = getattr(source_matrix, "C_static", None)
        if C_static is None:
            w0 = 2 * math.pi * f[0]
            C_static = np.real(source(f[:1])[0] / (1j * w0))
        C_static = np.asarray(C_static, dtype=float)
        if C_static.shape != (N, N) or not np.all(np.isfinite(C_static)):
            raise ValueError(
                f"source_matrix.C_static must be a finite ({N}, {N}) array (F); got shape {C_static.shape}"
            )
        parts, known = [], []
        for whole in {"cb": (False,), "whole": (True,), "both": (False, True)}[drift_model]:
            eig_of = _uniform_eigs(source_matrix, source, sh, Cb, whole)
            if eig_of is None and whole:
                eig_of = _whole_eigs(source)
            parts.append(_drift_range(f, F, Cb, Ctot, sh, C_static, F_of, eig_of, whole, known))
            p = parts[-1]
            if not p[4]:
                break  # undecided: no range
            # the next model's tracking need not refine loci beyond this range (the answer is the intersection)
            known = [(fx, d) for fx, d in zip(p[1], p[0], strict=True) if math.isfinite(d)]
        drift_range, drift_freqs, crossings, decided = _intersect_ranges(parts)
        for p in parts:
            notes.extend(p[3])
        if not decided:  # a degenerate loop (see _drift_range): no verdict and no range
            status = "unconfirmed"
            drift_range = drift_freqs = None
    return MultiNyquistResult(
        status=status,
        n_rhp_zeros=Z,
        n_rhp_poles=P,
        winding=float(W),
        hidden_rhp=v.readonly(hidden_rhp),
        order_at_zero=int(r.sum()),
        orders=tuple(int(x) for x in r),
        C_total=v.readonly(Ctot),
        f=v.readonly(f),
        H=v.readonly(H),
        min_abs_H=min_abs,
        min_sigma=min_sigma,
        drift_range=drift_range,
        drift_frequencies=drift_freqs,
        drift_crossings=None if crossings is None else v.readonly(crossings),
        notes=tuple(notes),
    )


# ------------------------------------------------------------------------------------------ drift


def _eigs(f, F, Cb):
    s = 2j * np.pi * f
    E = np.linalg.eigvals(F / (s[:, None, None] * Cb[None, :, None]))
    return require_finite("nyquist_check_multi (drift)", "an eigenvalue of Phi", E, f)


def _whole_eigs(source):
    """The eigenvalues of ``Psi = Y_s^-1 F`` (the whole-patch drift: ``-delta`` is an eigenvalue where a loop zero
    of ``(1 + delta) Y_s + diag(Y_sh)`` is on the axis) for any shunts."""

    def eig_of(f, F):
        E = np.linalg.eigvals(np.linalg.solve(source(f), F))
        return require_finite("nyquist_check_multi (drift)", "an eigenvalue of Y_s^-1 F", E, f)

    return eig_of


def _intersect_ranges(parts):
    """One drift range from the results of :func:`_drift_range` for several drift models: the intersection
    (the bound nearest 0 on each side, with its frequency), all crossings, decided only when each is."""
    if not all(p[4] for p in parts):
        return None, None, np.concatenate([p[2] for p in parts]), False
    lo, hi, flo, fhi = -math.inf, math.inf, math.nan, math.nan
    for (plo, phi), (pflo, pfhi), *_ in parts:
        if plo > lo:
            lo, flo = plo, pflo
        if phi < hi:
            hi, fhi = phi, pfhi
    return (lo, hi), (flo, fhi), np.concatenate([p[2] for p in parts]), True


def _uniform_eigs(source_matrix, source, sh, Cb, whole=False):
    """The eigenvalues of ``Phi`` when every patch carries the same shunt and blocked capacitance (the usual
    design): ``Phi = (Y_s + y I) / (s C_b)``, so they are ``(eig Y_s + y) / (s C_b)``, with ``eig Y_s``
    memoised per frequency on the source (the checks of every shunt, op-amp model and leak share them);
    ``whole``: those of ``Psi = Y_s^-1 (Y_s + y I)``, ``1 + y / eig Y_s``. None otherwise (the general
    eigenvalue problem per grid)."""
    memo = getattr(source_matrix, "__dict__", None)
    N = Cb.size
    same = all(np.array_equal(x.num, sh[0].num) and np.array_equal(x.den, sh[0].den) for x in sh)
    if N < 2 or memo is None or not same or not np.all(Cb == Cb[0]):
        return None
    memo = memo.setdefault("_eig_memo", {})

    def eig_of(f, F):
        new = np.array([x for x in dict.fromkeys(f.tolist()) if x not in memo], dtype=float)
        if new.size:
            if len(memo) + new.size > 400_000:
                memo.clear()
                new = np.unique(f)
            for x, lam in zip(new.tolist(), np.linalg.eigvals(source(new)), strict=True):
                memo[x] = lam
        s = 2j * np.pi * f
        lam = np.array([memo[x] for x in f.tolist()])
        E = 1.0 + sh[0].Y(s)[:, None] / lam if whole else (lam + sh[0].Y(s)[:, None]) / (s[:, None] * Cb[0])
        return require_finite("nyquist_check_multi (drift)", "an eigenvalue of Phi", E, f)

    return eig_of


def _pair(Ea, Eb, with_index=False):
    """``Eb`` reordered so that ``Eb[:, j]`` is the partner of ``Ea[:, j]`` (minimum total distance; Hungarian
    assignment where the nearest neighbours do not form a permutation), and optionally the indices."""
    n, N = Ea.shape
    if N == 1:
        return (Eb, np.zeros((n, 1), dtype=int)) if with_index else Eb
    D = np.abs(Eb[:, None, :] - Ea[:, :, None])  # D[i, j, k] = |Eb_k - Ea_j|
    idx = np.argmin(D, axis=2)
    perm_ok = np.all(np.sort(idx, axis=1) == np.arange(N)[None, :], axis=1)
    for i in np.flatnonzero(~perm_ok):
        idx[i] = linear_sum_assignment(D[i])[1]
    out = np.take_along_axis(Eb, idx, axis=1)
    return (out, idx) if with_index else out


def _deviation(f, E, idx):
    """Distance of each eigenvalue from the chord of its partners at the neighbouring grid points (the second
    difference in log frequency; the ends take their neighbour's value), shape of ``E``."""
    n, N = E.shape
    dev = np.zeros(E.shape)
    if n < 3:
        return dev
    inv = np.argsort(idx, axis=1)  # partner at i of eigenvalue k at i + 1
    nxt = np.take_along_axis(E[2:], idx[1:], axis=1)  # partners at i + 1 of the eigenvalues at i (i = 1..n-2)
    prv = np.take_along_axis(E[:-2], inv[:-1], axis=1)  # partners at i - 1
    t = np.log(f)
    if not np.all(np.diff(t) > 0):  # the grids are built with no two points closer than F_RESOLUTION
        i = int(np.flatnonzero(np.diff(t) <= 0)[0])
        raise RuntimeError(
            f"nyquist_check_multi (drift): the grid is not strictly increasing in log f at {f[i]:.17g} Hz and "
            f"{f[i + 1]:.17g} Hz: the second difference would divide by zero"
        )
    w = ((t[1:-1] - t[:-2]) / (t[2:] - t[:-2]))[:, None]
    dev[1:-1] = np.abs(E[1:-1] - (prv + (nxt - prv) * w))
    dev[0] = np.take_along_axis(dev[1:2], inv[:1], axis=1)[0]
    dev[-1] = np.take_along_axis(dev[-2:-1], idx[-1:], axis=1)[0]
    return dev


def _separation(E):
    """Distance of each eigenvalue to the nearest other one (inf for N = 1)."""
    N = E.shape[1]
    if N == 1:
        return np.full(E.shape, np.inf)
    D = np.abs(E[:, :, None] - E[:, None, :])
    D[:, np.arange(N), np.arange(N)] = np.inf
    return D.min(axis=2)


def _key(fc, x):
    return (round(math.log(float(fc)), 8), round(float(x), 8))


def _drift_range(f, F, Cb, Ctot, sh, C_static, F_of, eig_of=None, whole=False, known=()):
    """Drift range ``(delta_lo, delta_hi)``, the frequencies of its bounds, the crossings, notes, and whether the
    range is decided (False: a critical drift at ``delta = 0``, within ``DRIFT_ZERO``: a loop zero on the axis
    at the nominal values, e.g. a zero of ``det`` at DC beyond the shunts' order; the winding cannot tell it
    from a stable loop, so there is no verdict). ``whole``: the whole patches drift (``eig_of`` gives the
    eigenvalues of ``Y_s^-1 F``; the DC limit is ``C_static^-1 (C_static + diag(c_k))`` on the patches
    without DC conductance). ``known``: critical drifts ``(f, delta)`` found otherwise (another drift model's
    bounds): they bound the range too, so the loci that cannot tighten them are not refined (the result is the
    intersection)."""
    notes = []
    N = Cb.size
    # limits: omega -> infinity (a zero through infinity) and omega -> 0 (a zero through the origin)
    cands = [(math.inf, -float(Ctot[k] / Cb[k])) for k in range(N)] + [(float(a), float(b)) for a, b in known]
    A = np.array([s.dc_zero for s in sh])
    if np.any(A):
        Mx = C_static[np.ix_(A, A)] + np.diag([s.c0 for s in sh if s.dc_zero])
        lam0 = np.linalg.eigvals(np.linalg.solve(C_static[np.ix_(A, A)], Mx) if whole else Mx / Cb[A][:, None])
        if np.max(np.abs(lam0.imag)) > 1e-9 * max(1.0, float(np.max(np.abs(lam0)))):
            notes.append("the DC limit of Phi has complex eigenvalues (C_static not symmetric?)")
        cands += [(0.0, -float(x)) for x in lam0.real]

    def bounds(cs):
        lo, hi, flo, fhi = -math.inf, math.inf, math.nan, math.nan
        for fc, d in cs:
            if math.isnan(d):  # a NaN compares False with everything: it would drop out silently
                raise FloatingPointError(
                    f"nyquist_check_multi (drift): the critical drift at {fc:.10g} Hz is NaN: a NaN cannot "
                    "bound the drift range"
                )
            if 0 < d < hi:
                hi, fhi = d, fc
            elif lo < d < 0:
                lo, flo = d, fc
        return lo, hi, flo, fhi

    eig_of = eig_of or (lambda fx, Fx: _eigs(fx, Fx, Cb))
    E = eig_of(f, F)
    found: dict = {}
    touched: dict = {}
    cache: dict = {}
    resolved = False
    for _ in range(DRIFT_ROUNDS):
        used = bounds(cands + list(found.values()) + list(touched.values()))
        lo, hi = used[0], used[1]
        touched = {}  # touches are re-evaluated on every grid (refinement can resolve them)
        x_lo, x_hi = -hi, -lo  # the eigenvalue real parts that would tighten the range
        Ea, (Eb, idx) = E[:-1], _pair(E[:-1], E[1:], with_index=True)
        ya, yb = Ea.imag, Eb.imag
        m = np.abs(Eb - Ea)
        scale = 1.0 + np.maximum(np.abs(Ea), np.abs(Eb))
        relevant = (np.minimum(Ea.real, Eb.real) - m < x_hi) & (np.maximum(Ea.real, Eb.real) + m > x_lo)
        cross = (ya == 0) | (ya * yb < 0)
        narrow = (f[1:] / f[:-1] - 1.0 < F_RESOLUTION)[:, None]
        floor = EIG_FLOOR * scale
        dev = _deviation(f, E, idx)
        dev_int = np.maximum(dev[:-1], np.take_along_axis(dev[1:], idx, axis=1))
        ymin = np.minimum(np.abs(ya), np.abs(yb))
        sep = _separation(E)[:-1]
        amb = m > EIG_STEP * sep  # the pairing may be wrong: the true move is at most m + sep
        # a hidden double crossing needs the locus to leave its chord by more than the distance to the axis
        curved = ~cross & (ymin <= DEV_FACTOR * dev_int)
        near_amb = ~cross & amb & (m + sep > EIG_STEP * ymin)
        jump = m > EIG_JUMP * scale
        refine = (
            relevant
            & ~narrow
            & ((curved & (dev_int > floor)) | (near_amb & (m > floor)) | jump | (cross & amb & (m > floor)))
        )
        # crossings (ambiguous pairings are refined first): bisected once (cached per grid interval and
        # eigenvalue), the bracket is not added to the grid
        cr = relevant & cross & ~(amb & (m > floor) & ~narrow)
        todo = []
        for i, j in zip(*np.nonzero(cr), strict=True):
            key = (float(f[i]), float(f[i + 1]), j)
            if key in cache:
                fc, x = cache[key]
                found[_key(fc, x)] = (fc, -x)
            elif ya[i, j] == 0:
                cache[key] = (float(f[i]), float(Ea[i, j].real))
                found[_key(f[i], Ea[i, j].real)] = (float(f[i]), -float(Ea[i, j].real))
            else:
                todo.append((i, j))
        if todo:
            ii, jj = (np.array(t) for t in zip(*todo, strict=True))
            fa, fb = f[ii].copy(), f[ii + 1].copy()
            Sa, ua, ub = E[ii].copy(), Ea[ii, jj].copy(), Eb[ii, jj].copy()
            while True:
                act = np.flatnonzero((fb / fa - 1.0 >= F_RESOLUTION) & (ua.imag != 0) & (ub.imag != 0))
                if act.size == 0:
                    break
                fm = np.sqrt(fa[act] * fb[act])
                Em = eig_of(fm, F_of(fm))
                Em_p = _pair(Sa[act], Em)
                um = Em_p[np.arange(act.size), jj[act]]
                same = np.sign(um.imag) == np.sign(ua[act].imag)
                left, right = act[same], act[~same]
                fa[left], Sa[left], ua[left] = fm[same], Em_p[same], um[same]
                fb[right], ub[right] = fm[~same], um[~same]
            for q, (i, j) in enumerate(todo):
                y1, y2 = ua[q].imag, ub[q].imag
                t = 0.0 if y1 == 0 else (1.0 if y2 == 0 else y1 / (y1 - y2))
                fc = float(fa[q] * (fb[q] / fa[q]) ** t)
                x = float(ua[q].real + t * (ub[q].real - ua[q].real))
                if max(abs(y1), abs(y2)) > 1e-6 * (1.0 + abs(ua[q])):
                    notes.append(
                        f"drift: a locus of Phi jumps across the real axis near {fc:.6g} Hz (pairing "
                        "ambiguous); counted as a crossing (conservative)"
                    )
                cache[(float(f[i]), float(f[i + 1]), j)] = (fc, x)
                found[_key(fc, x)] = (fc, -x)
        touch = relevant & ((curved & ((dev_int <= floor) | narrow)) | (near_amb & ((m <= floor) | narrow)))
        for i, j in zip(*np.nonzero(touch), strict=True):
            e = Ea[i, j] if abs(ya[i, j]) <= abs(yb[i, j]) else Eb[i, j]
            touched[_key(f[i], e.real)] = (float(f[i]), -float(e.real))
        new_f, new_F, new_E = [], [], []
        ir = np.flatnonzero(np.any(refine, axis=1))
        if ir.size:
            fm = np.sqrt(f[ir] * f[ir + 1])
            Fm = F_of(fm)
            new_f.append(fm)
            new_F.append(Fm)
            new_E.append(eig_of(fm, Fm))
        now = bounds(cands + list(found.values()) + list(touched.values()))
        if not new_f and now[:2] == used[:2]:
            resolved = True  # nothing to refine, and the bounds that decided relevance are the final ones
            break
        if not new_f:
            continue
        fn = np.concatenate(new_f)
        Fn = np.concatenate(new_F)
        En = np.concatenate(new_E)
        f_all = np.concatenate([f, fn])
        order = np.argsort(f_all, kind="stable")
        f_all = f_all[order]
        keep = np.concatenate([[True], np.diff(f_all) > 0])
        f = f_all[keep]
        F = np.concatenate([F, Fn])[order][keep]
        E = np.concatenate([E, En])[order][keep]
    if not resolved:
        notes.append(
            f"drift: eigenvalue loci of Phi not resolved after {DRIFT_ROUNDS} rounds; the range may be too wide"
        )
    # the loci must be near their limits at the ends of the grid
    lim_inf = Ctot / Cb
    Eend = _pair(lim_inf[None, :].astype(complex), E[-1:])[0]
    if np.any(np.abs(Eend - lim_inf) > 0.05 * (1.0 + np.abs(lim_inf))):
        notes.append("drift: eigenvalues of Phi at f_max are not near their limits C_tot/C_b: raise f_max")
    # a locus that runs into its DC or high-frequency limit along the real axis touches it at every grid point
    # near the end: candidates within LIMIT_MERGE of a limit value are attributed to that limit
    lim = np.array([d for _, d in cands])
    extra = [
        (fc, d)
        for fc, d in list(found.values()) + list(touched.values())
        if not np.any(np.abs(lim - d) <= LIMIT_MERGE * (1.0 + abs(d)))
    ]
    allc = cands + extra
    lo, hi, flo, fhi = bounds(allc)
    crossings = np.array(sorted(allc, key=lambda t: (t[0], t[1])), dtype=float).reshape(-1, 2)
    at_zero = [fc for fc, d in allc if abs(d) <= DRIFT_ZERO]
    if at_zero:
        notes.append(
            "drift: a critical drift at delta = 0 (at "
            + ", ".join(f"{fc:.6g}" for fc in sorted(set(at_zero)))
            + " Hz; 0 = DC, inf = high-frequency limit): a loop zero on the j omega axis (or a zero of det F at "
            "s = 0 beyond the shunts' order) at the nominal values; the loop is on the margin, not decided"
        )
        return None, None, crossings, notes, False
    return (lo, hi), (flo, fhi), crossings, notes, True


# ------------------------------------------------------------------------------------- decay-rate margin


@dataclass(frozen=True)
class DecayMarginResult:
    """Outcome of :func:`decay_margin_check`: does every loop mode decay at least as fast as ``exp(-sigma t)``?

    Attributes
    ----------
    status : {"stable", "unstable", "unconfirmed"}
        "stable": no loop zero with ``Re s > -sigma`` (conserved-charge zeros at ``s = 0`` excepted).
    sigma : float
        The required decay rate, 1/s.
    n_zeros : int
        Loop modes with ``Re s > -sigma`` (a complex pair counts 2).
    n_poles : int
        Poles of the shunts with ``Re s > -sigma`` (the source has none there: checked).
    winding : float
        ``W`` before rounding.
    notes : tuple of str
        What the grid did not resolve (empty when resolved).
    """

    status: str
    sigma: float
    n_zeros: int
    n_poles: int
    winding: float
    notes: tuple = ()

    @property
    def stable(self) -> bool:
        """Whether ``status == "stable"``."""
        return self.status == "stable"


def decay_margin_check(
    source_matrix,
    shunts,
    sigma: float,
    f_max: float,
    *,
    f_min: float = 1e-3,
    n_points: int = 4000,
    max_refine: int = 12,
) -> DecayMarginResult:
    """Count the loop modes of N shunted patches with ``Re s > -sigma`` (decay slower than ``sigma``, 1/s).

    The argument principle of :func:`nyquist_check_multi` on the shifted line ``s = -sigma + j omega``
    instead of the ``j omega`` axis: ``Z = P - W`` with ``P`` the shunts' poles right of the line (the shunts'
    hidden modes there make the status "unstable") and ``W`` the counter-clockwise winding of the normalised
    ``det(Y_s + diag(Y_sh))``. ``source_matrix`` must evaluate at complex ``s``: a
    :class:`PlateSourceMatrix` (method ``at``). Its own poles (the short-circuited plate's modes) decay at
    least at ``zeta * Omega_min`` (viscous modal damping ``C >= 2 zeta Omega_min M`` bounds the real part of
    every eigenvalue of the damped plate with the patch stiffness), so ``sigma`` must be below that: then
    ``P`` counts the shunts only. The conserved-charge zero at ``s = 0`` of a shunt with ``Y_sh(0) = 0`` is
    divided out (neutral, as in :func:`shuntcircuit.stability.assess.classify`). SI units: 1/s, Hz.

    Parameters
    ----------
    source_matrix : PlateSourceMatrix
        The plate's source matrix (must provide ``at(s)``, ``Cp`` and ``slowest_decay``).
    shunts : OnePort, (num, den), None/"open", or a sequence of them (one per patch)
        As :func:`nyquist_check_multi`.
    sigma : float
        Required decay rate, 1/s (``0 < sigma < source_matrix.slowest_decay``).
    f_max : float
        Highest frequency of the grid, Hz.
    f_min : float
        Lowest frequency, Hz.
    n_points : int
        Initial log-spaced grid (>= 100).
    max_refine : int
        Refinement rounds (>= 0).

    Returns
    -------
    DecayMarginResult

    Raises
    ------
    TypeError
        ``source_matrix`` cannot evaluate at complex ``s``, or a shunt of an unsupported type.
    ValueError
        ``sigma`` not > 0 or not below the plate's slowest modal decay, invalid grid parameters,
        ``2 pi sqrt(f_min f_max) <= sigma``, or an invalid shunt or shunt count.
    """
    at = getattr(source_matrix, "at", None)
    if not callable(at):
        raise TypeError(
            "source_matrix must evaluate at complex s (a PlateSourceMatrix with method at(s)); got "
            f"{type(source_matrix).__name__}"
        )
    sigma = v.positive("sigma", sigma, "1/s")
    bound = float(getattr(source_matrix, "slowest_decay", 0.0))
    if not sigma < bound:
        raise ValueError(
            f"sigma must be below the plate's own slowest modal decay rate zeta * Omega_min = "
            f"{bound:.6g} 1/s (the check assumes no source pole right of -sigma); got {sigma!r} 1/s"
        )
    f_min, f_max, n_points, max_refine = _grid_params(f_min, f_max, n_points, max_refine)
    Cb = np.asarray(source_matrix.Cp, dtype=float)
    N = Cb.size
    sh = [_shunt_data(s, k) for k, s in enumerate(_shunt_list(shunts, N))]
    Ctot = Cb + np.array([s.c_inf for s in sh])
    r = np.array([s.order for s in sh])
    a = 2.0 * math.pi * math.sqrt(f_min * f_max)
    if not a > sigma:
        raise ValueError(f"the normalisation needs 2 pi sqrt(f_min f_max) > sigma; got {a:.6g} rad/s")
    P, hidden = 0, 0
    for s_k in sh:
        P += int(np.sum(s_k.poles.real > -sigma))
        rest = list(nonzero_roots(s_k.den)[0])  # the non-zero roots; what the port does not see is hidden
        for p in s_k.poles:
            if rest:
                rest.pop(int(np.argmin(np.abs(np.array(rest) - p))))
        hidden += int(np.sum(np.array(rest, complex).real > -sigma))

    def H_of(f):
        s = -sigma + 2j * np.pi * f
        F = np.array(at(s), dtype=complex)
        for k, s_k in enumerate(sh):
            F[:, k, k] += s_k.Y(s)
        d = (s[:, None] + a) ** (r[None, :] - 1) / (Ctot[None, :] * s[:, None] ** r[None, :])
        return np.linalg.det(d[:, :, None] * F)

    notes: list = []
    f, H = refine_phase_grid(np.geomspace(f_min, f_max, n_points), H_of, max_refine, notes, "decay_margin_check")
    W, Z, status = winding_count(H, P, hidden, float(np.min(np.abs(H))), 0.0, notes, f=f, check="decay_margin_check")
    if status == "marginal":  # tol 0: not reachable; kept for symmetry with the axis check
        status = "unconfirmed"
    return DecayMarginResult(status=status, sigma=sigma, n_zeros=Z, n_poles=P, winding=W, notes=tuple(notes))
