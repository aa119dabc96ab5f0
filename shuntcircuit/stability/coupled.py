"""Modal plate + N shunted piezoelectric patches: state space, closed-loop poles, frequency response.

Derivation, sign conventions and assumptions in ``docs/coupled.md``. SI units (m, kg, s, F, V, A, N); time
convention ``exp(j omega t)``. The modal basis (plate modes and residual modes) is
:mod:`shuntcircuit.mechanics.modal_basis`, the patch parameters :func:`shuntcircuit.transducer.piezo.patch_parameters`;
the virtual experiment built on :func:`responses_on_basis` is :mod:`shuntcircuit.experiment.virtual`.

Model (simply supported Kirchhoff plate; patch mass neglected as in the paper, patch stiffness kept -- unlike
the paper's Eq. 18, which neglects both)::

    M (q_i'' + 2 zeta_i Omega_i q_i' + Omega_i^2 q_i)
        = -sum_k psi_ik (gamma_k V_k + K_k Theta_k) + F_i,   Theta_k = sum_j psi_jk q_j        (plate modes)
    I_k = Cp_k V_k' - gamma_k sum_i psi_ik q_i'                                            (patch k)
    I_k = -I_sh,k,   I_sh,k = Y_sh,k(s) V_k                                                 (shunt k)

``psi_ik`` is the closed-contour integral of ``d(phi_i)/dn`` over patch k (= ``-k_i^2 IntInt phi_i dA``,
the paper's Eq. 35 up to its overall sign), ``gamma_k`` the edge line-moment density per volt (N/V),
``Cp_k`` the bending-blocked capacitance ``C_b`` (F; with the default electromechanics it includes the
host's membrane term, see :mod:`shuntcircuit.transducer.piezo`) and ``I_k`` the current into the patch's
positive terminal. The same sign of ``gamma psi`` in the force and in the charge is what makes the
transducer conservative (energy argument in the docs); opposite signs would create energy and turn the
open-circuit stiffening into a softening. The patch stiffness ``K_k`` (N/m, from
:func:`shuntcircuit.transducer.piezo.patch_parameters`: the spring model's by default, 0 with
``model="paper"`` or a bare footprint) acts on the edge rotations ``Theta_k`` in the state space and in the
frequency domain alike.

Energies (:class:`FrequencyResponse`): ``total`` counts every mode of the basis, the residual modes included
(their strain energy is the static strain energy of the discarded modes under the patch moments, to leading
order); derivation in ``docs/averaging.md`` ("Energy bookkeeping").

Damping: hysteretic ``K (1 + j eta)`` in the frequency domain; in the time domain (state space) the
equivalent viscous modal damping ``zeta = eta / 2`` (same loss at each resonance).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from shuntcircuit import _validation as v
from shuntcircuit.mechanics.modal_basis import ModalBasis, modal_basis, mode_indices, patch_geometries
from shuntcircuit.mechanics.plate import Plate
from shuntcircuit.stability.nyquist import shunt_polynomials
from shuntcircuit.transducer.piezo import patch_parameters

__all__ = [
    "CUTOFF_FACTOR",
    "shunt_admittance",
    "shunt_admittances",
    "CoupledStateSpace",
    "coupled_state_space",
    "coupled_poles",
    "LoopModel",
    "ShuntRealisation",
    "FrequencyResponse",
    "frequency_response",
    "responses_on_basis",
]

#: default cut-off of the frequency-domain model: modes up to CUTOFF_FACTOR x max(f)
CUTOFF_FACTOR = 2.0


# ----------------------------------------------------------------------------------------- shunts


def _is_open(shunt) -> bool:
    return shunt is None or (isinstance(shunt, str) and shunt == "open")


def _shunt_list(shunts, n: int) -> list:
    if _is_open(shunts) or not isinstance(shunts, Sequence) or isinstance(shunts, str | tuple):
        return [shunts] * n
    shunts = list(shunts)
    if len(shunts) == 1:
        return shunts * n
    if len(shunts) != n:
        raise ValueError(f"shunts must be one shunt or one per patch ({n}); got {len(shunts)}")
    return shunts


def shunt_admittance(shunt, f) -> np.ndarray:
    """Admittance of one shunt at the frequencies ``f``.

    Parameters
    ----------
    shunt : None, "open", OnePort, (num, den), callable or array_like
        ``None``/``"open"`` -> 0; a OnePort; a ``(num, den)`` pair of admittance polynomials in ``s``
        (rad/s, highest power first); a callable ``f -> Y`` (S); or an array of values (S) on ``f``.
    f : float or array_like
        Frequencies, Hz (> 0).

    Returns
    -------
    ndarray of complex
        ``Y_sh``, S, shape of ``f``.

    Raises
    ------
    TypeError, ValueError
        ``f`` is not a valid frequency, ``shunt`` is a string other than ``"open"``, or values of the wrong
        shape.
    """
    f = v.frequency(f)
    if _is_open(shunt):
        return np.zeros(f.shape, dtype=complex)
    if isinstance(shunt, str):
        raise ValueError(f"shunt must be 'open', None, a OnePort, (num, den) or a callable; got {shunt!r}")
    if hasattr(shunt, "admittance") and hasattr(shunt, "impedance"):
        return np.asarray(shunt.admittance(f), dtype=complex)
    if isinstance(shunt, tuple) and len(shunt) == 2:
        s = 2j * np.pi * f
        return np.polyval(np.asarray(shunt[0], float), s) / np.polyval(np.asarray(shunt[1], float), s)
    if callable(shunt):
        return np.broadcast_to(np.asarray(shunt(f), dtype=complex), f.shape).copy()
    arr = np.asarray(shunt, dtype=complex)
    if arr.shape != f.shape:
        raise ValueError(f"a shunt given as values must have the shape of f {f.shape}; got {arr.shape}")
    return arr


def shunt_admittances(shunts, f, n_patches: int) -> np.ndarray:
    """Admittances (S) of the shunts of ``n_patches`` patches at the frequencies ``f``.

    Parameters
    ----------
    shunts : one shunt or a sequence of one per patch
        Each as :func:`shunt_admittance` (``None``/``"open"``, a OnePort, ``(num, den)``, a callable or
        values on ``f``); one shunt is used on every patch.
    f : array_like
        Frequencies, Hz (1-D).
    n_patches : int
        Number of patches N.

    Returns
    -------
    ndarray of complex, shape (f.size, n_patches)
        Admittances, S.

    Raises
    ------
    ValueError
        A count other than one or ``n_patches``, or a shunt :func:`shunt_admittance` refuses.
    """
    return np.stack([shunt_admittance(s, f) for s in _shunt_list(shunts, n_patches)], axis=1)


def _admittance_polys(shunt) -> tuple[np.ndarray, np.ndarray]:
    """``Y_sh = num/den`` of one shunt (``None``/``"open"``: ``0/1``), by
    :func:`shuntcircuit.stability.nyquist.shunt_polynomials`."""
    if _is_open(shunt):
        return np.zeros(1), np.ones(1)
    try:
        return shunt_polynomials(shunt)
    except TypeError as exc:
        raise TypeError(
            f"a shunt for the state-space model must be a OnePort, (num, den) or 'open'; got {type(shunt).__name__}"
        ) from exc


def _shunt_realisation(shunt, w0: float):
    """Split ``Y_sh = C_inf s + G_0 + c^T (sI - A)^-1 b``; returns (C_inf, G_0, A, b, c)."""
    num, den = _admittance_polys(shunt)
    if num.size > den.size + 1:
        raise ValueError(
            f"shunt admittance has numerator degree {num.size - 1} > denominator degree "
            f"{den.size - 1} + 1: it cannot be connected across a capacitance in a state-space "
            "model (improper beyond a capacitor)"
        )
    # scale s = w0 sigma for conditioning
    nd, dd = num.size - 1, den.size - 1
    num_s = num * w0 ** np.arange(nd, -1, -1)
    den_s = den * w0 ** np.arange(dd, -1, -1)
    lead = den_s[0]
    num_s, den_s = num_s / lead, den_s / lead
    if num_s.size == den_s.size + 1:
        q, r = np.polydiv(num_s, den_s)
        c_inf, g0 = q[0] / w0, q[1]
    elif num_s.size == den_s.size:
        q, r = np.polydiv(num_s, den_s)
        c_inf, g0 = 0.0, q[-1]
    else:
        c_inf, g0, r = 0.0, 0.0, num_s
    r = np.atleast_1d(r)
    if dd == 0 or not np.any(r):
        return c_inf, g0, np.zeros((0, 0)), np.zeros(0), np.zeros(0)
    # controllable canonical form of r(sigma) / den_s(sigma) (den_s monic)
    r = np.pad(r, (dd - r.size, 0)) if r.size < dd else r[-dd:]
    a_s = np.zeros((dd, dd))
    a_s[0, :] = -den_s[1:]
    a_s[np.arange(1, dd), np.arange(dd - 1)] = 1.0
    b_s = np.zeros(dd)
    b_s[0] = 1.0
    return c_inf, g0, w0 * a_s, w0 * b_s, r.astype(float)


# ------------------------------------------------------------------------------------ state space


@dataclass(frozen=True)
class CoupledStateSpace:
    """Time-domain model ``x' = A x + B F``, ``y = C x`` of the plate with its shunted patches.

    Inputs ``F``: modal forces of the ``n_plate`` retained modes (N). Outputs ``y``: the modal displacements
    ``q`` (m, retained modes) followed by the patch voltages ``V`` (V). States (scaled for conditioning):
    ``Omega_i sqrt(M) q_i`` and ``sqrt(M) q_i'`` for every mode (residual ones included), the patch
    voltages times ``sqrt(|C_k|)``, then the shunts' internal states.

    Attributes
    ----------
    A, B, C, D : ndarray
        State, input, output and feed-through matrices (``A`` in 1/s).
    basis : ModalBasis
        The modal basis (retained and residual modes).
    Cp, gamma, stiffness : ndarray, shape (N,)
        Blocked capacitances (F), couplings (N/V) and edge-rotation stiffnesses (N/m) used.
    voltage_slice : slice
        Rows of the (scaled) patch voltages in the state vector.
    shunt_slices : tuple of slice
        Rows of each shunt's internal states.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    basis: ModalBasis
    Cp: np.ndarray
    gamma: np.ndarray
    stiffness: np.ndarray
    voltage_slice: slice
    shunt_slices: tuple = field(default_factory=tuple)

    @property
    def n_states(self) -> int:
        """Number of states."""
        return self.A.shape[0]

    def __iter__(self):
        """``A, B, C, D = coupled_state_space(...)`` works."""
        return iter((self.A, self.B, self.C, self.D))


#: default cut-off (Hz) of the state-space model
DEFAULT_FCUT_POLES = 1500.0


def coupled_state_space(
    plate: Plate,
    patches,
    shunts,
    Cp=None,
    gamma=None,
    *,
    stiffness=None,
    model: str = "spring",
    f_cut: float | None = None,
    n_modes: int | None = None,
    residual: bool = True,
    zeta: float | None = None,
    w0: float | None = None,
) -> CoupledStateSpace:
    """State-space model of ``plate`` with ``patches``, each shunted by a rational admittance.

    Parameters
    ----------
    plate : Plate
        Simply supported plate; its hysteretic ``eta`` becomes viscous modal damping ``zeta = eta / 2``.
    patches : sequence of PatchGeometry or piezo.Patch
    shunts : one shunt or one per patch
        OnePort (``admittance_polynomials`` used), ``(num, den)`` admittance polynomials in ``s`` (rad/s), or
        ``None``/``"open"``. The admittance may be improper by one degree (a capacitor), not more.
    Cp, gamma : float or sequence, optional
        Blocked capacitance (F) and coupling (N/V); default from ``piezo.Patch`` attributes.
    stiffness, model
        Patch edge-rotation stiffness K (N/m), see :func:`patch_parameters` (default: the ``piezo.Patch``
        spring model; 0 for a bare footprint or ``model="paper"``).
    f_cut : float, optional
        Modes up to ``f_cut`` Hz are retained (default 1500 Hz; the residual modes carry the rest), or give
        ``n_modes`` (the lowest ones).
    n_modes : int, optional
        Retain the ``n_modes`` lowest modes (>= 1) instead of a cut-off frequency.
    residual : bool
        Add the residual modes (default True): exact static (bonded) capacitance, blocked one at high
        frequency.
    zeta : float or array_like, optional
        Viscous modal damping ratio (default ``plate.eta / 2``), or one per mode of the basis (plate modes, then
        residual modes; e.g. :func:`shuntcircuit.stability.nyquist_matrix.modal_zetas`).
    w0 : float, optional
        Frequency scale (rad/s) of the shunt realisations (default ``2 pi 1 kHz``).

    Returns
    -------
    CoupledStateSpace
        ``A, B, C, D`` (also unpackable) with the basis and the patch parameters.

    Raises
    ------
    TypeError
        ``plate`` is not a Plate, a patch has no footprint, or a shunt has an unsupported type.
    ValueError
        Bad or overlapping patches, missing or invalid ``Cp``/``gamma``/``stiffness``, both ``f_cut`` and
        ``n_modes`` (or an invalid one), a shunt count other than one or N, an admittance improper by more
        than one degree, or ``Cp + C_inf = 0`` for a patch.
    """
    return LoopModel(
        plate,
        patches,
        Cp,
        gamma,
        stiffness=stiffness,
        model=model,
        f_cut=f_cut,
        n_modes=n_modes,
        residual=residual,
        zeta=zeta,
        w0=w0,
    ).state_space(shunts)


class LoopModel:
    """The plate and its patches of :func:`coupled_state_space`, built once for many shunts and ``Cp`` values.

    The modal basis and the plate block of ``A`` (modes, damping, patch stiffness) do not depend on the
    shunts or on ``Cp``; only the voltage and shunt rows and columns are rebuilt by :meth:`state_space`.

    Parameters
    ----------
    plate, patches, Cp, gamma, stiffness, model, f_cut, n_modes, residual, zeta, w0
        As :func:`coupled_state_space` (without ``shunts``).

    Attributes
    ----------
    basis : ModalBasis
        The modal basis.
    Cp, gamma, stiffness : ndarray, shape (N,)
        Default blocked capacitances (F), couplings (N/V) and stiffnesses (N/m).
    w0 : float
        Frequency scale of the shunt realisations, rad/s.

    Raises
    ------
    TypeError, ValueError
        As :func:`coupled_state_space` for the plate, patches, their parameters and the modal basis.
    """

    def __init__(
        self,
        plate: Plate,
        patches,
        Cp=None,
        gamma=None,
        *,
        stiffness=None,
        model: str = "spring",
        f_cut: float | None = None,
        n_modes: int | None = None,
        residual: bool = True,
        zeta: float | None = None,
        w0: float | None = None,
    ):
        geoms = patch_geometries(plate, patches)
        self.Cp, self.gamma, self.stiffness = patch_parameters(plate, patches, Cp, gamma, stiffness, model)
        self.basis = basis = _basis_for(plate, geoms, f_cut, n_modes, residual)
        if zeta is None:
            zeta = plate.eta / 2.0
        elif np.ndim(zeta) == 0:
            zeta = v.nonnegative("zeta", zeta)
        else:
            zeta = np.asarray(zeta, dtype=float)
            if zeta.shape != basis.omega.shape or not np.all(np.isfinite(zeta) & (zeta >= 0)):
                raise ValueError(f"zeta must be one ratio >= 0 or one per mode ({basis.omega.size}); got {zeta!r}")
        self.w0 = 2.0 * math.pi * 1e3 if w0 is None else v.positive("w0", w0, "rad/s")
        nm, Om, Kp = basis.n_modes, basis.omega, self.stiffness
        A = np.zeros((2 * nm, 2 * nm))
        i1 = np.arange(nm)
        i2 = nm + i1
        A[i1, i2] = Om
        A[i2, i1] = -Om
        A[i2, i2] = -2.0 * zeta * Om
        if np.any(Kp):
            # patch stiffness on the edge rotations Theta_k = psi_k^T q: M q'' += -Psi K Psi^T q
            A[np.ix_(i2, i1)] -= (basis.psi * Kp[None, :]) @ basis.psi.T / (basis.mass * Om[None, :])
        self._A_plate = A
        # modes with a nodal line through every patch edge (psi = 0 to rounding) are decoupled exactly: their
        # poles are the bare modal ones, so the eigenproblem is solved without their 2 x 2 blocks
        apsi = np.abs(basis.psi)
        coupled_modes = np.any(apsi > 1e-12 * float(apsi.max()), axis=1)
        keep = np.flatnonzero(coupled_modes)
        idx = np.concatenate([keep, nm + keep])
        self._reduced = (A[np.ix_(idx, idx)], basis.psi[keep])
        Om_free = Om[~coupled_modes]
        z_free = zeta if np.ndim(zeta) == 0 else zeta[~coupled_modes]
        root = np.sqrt(np.asarray(z_free, dtype=complex) ** 2 - 1.0)
        self._free_poles = np.concatenate([Om_free * (-z_free + root), Om_free * (-z_free - root)])

    def realise(self, shunts) -> ShuntRealisation:
        """State-space realisations of ``shunts`` (one or one per patch), reusable for many ``Cp`` values in
        :meth:`state_space` and :meth:`poles` (which accept them in place of the shunts).

        Parameters
        ----------
        shunts : one shunt, one per patch, or a ShuntRealisation
            OnePort, ``(num, den)`` admittance polynomials (rad/s) or ``None``/``"open"``.

        Returns
        -------
        ShuntRealisation

        Raises
        ------
        TypeError
            A shunt of an unsupported type.
        ValueError
            A count other than one or N, or an admittance improper by more than one degree.
        """
        if isinstance(shunts, ShuntRealisation):
            return shunts
        return ShuntRealisation(
            tuple(_shunt_realisation(s, self.w0) for s in _shunt_list(shunts, self.basis.n_patches))
        )

    def _matrix(self, reals, Cp, A_plate, psi):
        """``A`` on a plate block ``A_plate`` (displacements, then velocities of the rows of ``psi``), the
        patch voltages, then the shunt states; also the voltage scales and the shunt slices."""
        N = self.basis.n_patches
        if Cp is None:
            Cp = self.Cp
        else:
            Cp = np.broadcast_to(np.asarray(Cp, dtype=float), (N,)).copy()
            for c in Cp:
                v.positive("Cp", c, "F")
        Ctot = Cp + np.array([r[0] for r in reals])
        for k, c in enumerate(Ctot):
            if abs(c) <= 1e-12 * Cp[k]:
                raise ValueError(
                    f"patch {k}: Cp + C_inf of the shunt is zero ({Cp[k]:.6g} F + "
                    f"{reals[k][0]:.6g} F); the loop has no state-space form (no V equation)"
                )
        nm = psi.shape[0]
        ns = [r[2].shape[0] for r in reals]
        n_states = 2 * nm + N + sum(ns)
        A = np.zeros((n_states, n_states))
        A[: 2 * nm, : 2 * nm] = A_plate
        i2 = nm + np.arange(nm)
        sc = np.sqrt(np.abs(Ctot))
        beta = psi * self.gamma[None, :] / (math.sqrt(self.basis.mass) * sc[None, :])  # (nm, N)
        iv = 2 * nm + np.arange(N)
        A[np.ix_(i2, iv)] = -beta
        # u = sc V:  u' = (sc / Ctot) (gamma psi^T q' - G0 V - c^T x)
        A[np.ix_(iv, i2)] = (beta * (sc**2 / Ctot)[None, :]).T
        A[iv, iv] = -np.array([r[1] for r in reals]) / Ctot
        slices = []
        off = 2 * nm + N
        for k, (_, _, ak, bk, ck) in enumerate(reals):
            sl = slice(off, off + ns[k])
            slices.append(sl)
            if ns[k]:
                A[sl, sl] = ak
                A[sl, iv[k]] = bk / sc[k]
                A[iv[k], sl] = -(sc[k] / Ctot[k]) * ck
            off += ns[k]
        return A, Cp, sc, tuple(slices)

    def state_space(self, shunts, Cp=None) -> CoupledStateSpace:
        """:class:`CoupledStateSpace` with ``shunts`` and blocked capacitances ``Cp``.

        Parameters
        ----------
        shunts : one shunt, one per patch, or a ShuntRealisation
            As :meth:`realise`.
        Cp : float or sequence, optional
            Blocked capacitances, F (> 0), one number or one per patch; default the model's.

        Returns
        -------
        CoupledStateSpace

        Raises
        ------
        TypeError, ValueError
            As :meth:`realise`; a ``Cp`` that is not > 0, or ``Cp + C_inf = 0`` for a patch.
        """
        basis = self.basis
        N, nm, npl = basis.n_patches, basis.n_modes, basis.n_plate
        A, Cp, sc, slices = self._matrix(self.realise(shunts).parts, Cp, self._A_plate, basis.psi)
        sM = math.sqrt(basis.mass)
        B = np.zeros((A.shape[0], npl))
        B[nm + np.arange(npl), np.arange(npl)] = 1.0 / sM
        C = np.zeros((npl + N, A.shape[0]))
        C[np.arange(npl), np.arange(npl)] = 1.0 / (basis.omega[:npl] * sM)
        C[npl + np.arange(N), 2 * nm + np.arange(N)] = 1.0 / sc
        D = np.zeros((npl + N, npl))
        return CoupledStateSpace(
            A=A,
            B=B,
            C=C,
            D=D,
            basis=basis,
            Cp=Cp,
            gamma=self.gamma,
            stiffness=self.stiffness,
            voltage_slice=slice(2 * nm, 2 * nm + N),
            shunt_slices=slices,
        )

    def poles(self, shunts, Cp=None) -> np.ndarray:
        """Closed-loop poles: the eigenvalues of the state-space ``A``, decoupled modes (``psi = 0`` on every
        patch) in closed form.

        Parameters
        ----------
        shunts : one shunt, one per patch, or a ShuntRealisation
            As :meth:`realise`.
        Cp : float or sequence, optional
            Blocked capacitances, F; default the model's.

        Returns
        -------
        ndarray of complex
            Poles, 1/s, sorted by decreasing real part (see :func:`coupled_poles`).

        Raises
        ------
        TypeError, ValueError
            As :meth:`state_space`.
        """
        A = self._matrix(self.realise(shunts).parts, Cp, *self._reduced)[0]
        lam = np.concatenate([np.linalg.eigvals(A), self._free_poles])
        return lam[np.argsort(-lam.real, kind="stable")]


@dataclass(frozen=True)
class ShuntRealisation:
    """Shunt state-space parts per patch, from :meth:`LoopModel.realise`.

    Attributes
    ----------
    parts : tuple
        One ``(C_inf, G_0, A, b, c)`` per patch: ``Y_sh = C_inf s + G_0 + c^T (sI - A)^-1 b`` with ``C_inf``
        in F, ``G_0`` in S, ``A`` in 1/s.
    """

    parts: tuple


def _basis_for(plate, geoms, f_cut, n_modes, residual):
    if n_modes is not None:
        if f_cut is not None:
            raise ValueError("give f_cut or n_modes, not both")
        n_modes = int(n_modes)
        if n_modes < 1:
            raise ValueError(f"n_modes must be >= 1; got {n_modes}")
        # lowest n_modes modes: raise the cut-off until enough, then keep the lowest
        fc = float(plate.natural_frequencies(1, 1)) * 1.0001
        while mode_indices(plate, fc)[0].size < n_modes:
            fc *= 1.3
        m, n = mode_indices(plate, fc)
        fm = plate.natural_frequencies(m, n)
        fc = float(np.sort(fm)[n_modes - 1]) * (1 + 1e-12)
        return modal_basis(plate, geoms, fc, residual)
    fc = DEFAULT_FCUT_POLES if f_cut is None else f_cut
    return modal_basis(plate, geoms, fc, residual)


def coupled_poles(plate: Plate, patches, shunts, Cp=None, gamma=None, **kwargs) -> np.ndarray:
    """Closed-loop poles of the plate with its shunted patches: eigenvalues of :func:`coupled_state_space`.

    For many shunts on the same plate, build a :class:`LoopModel` once and call its ``poles``.

    Parameters
    ----------
    plate, patches, shunts, Cp, gamma
        As :func:`coupled_state_space`.
    **kwargs
        The keyword options of :func:`coupled_state_space` (``stiffness``, ``model``, ``f_cut``, ``n_modes``,
        ``residual``, ``zeta``, ``w0``).

    Returns
    -------
    ndarray of complex
        Poles, 1/s, sorted by decreasing real part.

    Raises
    ------
    TypeError
        ``plate`` is not a Plate, a patch has no footprint, or a shunt has an unsupported type.
    ValueError
        Bad or overlapping patches, missing or invalid ``Cp``/``gamma``/``stiffness``, both ``f_cut`` and
        ``n_modes`` (or an invalid one), a shunt count other than one or N, an admittance improper by more
        than one degree, or ``Cp + C_inf = 0`` for a patch.
    """
    return LoopModel(plate, patches, Cp, gamma, **kwargs).poles(shunts)


# ------------------------------------------------------------------------------ frequency domain


@dataclass(frozen=True)
class FrequencyResponse:
    """Rain-on-the-roof response of one plate with given shunts (all arrays over ``f``).

    Energies are time-averaged, per unit rain intensity (modal force variance ``Lx Ly / 4`` per unit
    spatially white pressure spectral density). The external forces drive the retained plate modes only;
    the residual modes (the discarded modes' share, see :func:`shuntcircuit.mechanics.modal_basis.modal_basis`)
    move under the patch moments alone and their energies are kept apart, in ``residual_kinetic`` and
    ``residual_potential``; :attr:`total` counts all four (``docs/averaging.md``, "Energy bookkeeping").

    Attributes
    ----------
    f : ndarray
        Frequencies, Hz.
    kinetic, potential : ndarray
        Expected kinetic and potential (strain) energies of the retained plate modes, J.
    input : ndarray
        Input power, W.
    damping : ndarray
        Power dissipated by the structural damping (all modes, residual included), W.
    shunt : ndarray, shape (F, N)
        Power absorbed by each shunt, W.
    voltage_power : ndarray, shape (F, N)
        ``E|V_k|^2``, V^2.
    residual_kinetic, residual_potential : ndarray
        Expected kinetic and potential (strain) energies of the residual modes, J (zero without them). At
        low frequency the potential part is the discarded modes' static strain energy
        ``(1/4) E[(gamma V)^H R0 (gamma V)]`` (``R0`` their static compliance), the kinetic part is smaller
        by about ``(omega / Omega_r)^2``.
    """

    f: np.ndarray
    kinetic: np.ndarray
    potential: np.ndarray
    input: np.ndarray
    damping: np.ndarray
    shunt: np.ndarray
    voltage_power: np.ndarray
    residual_kinetic: np.ndarray
    residual_potential: np.ndarray

    @property
    def total(self) -> np.ndarray:
        """Total energy of the plate, J (the ``E`` of Eq. 2): kinetic + potential of the retained modes plus
        kinetic + potential of the residual modes."""
        return self.kinetic + self.potential + self.residual_kinetic + self.residual_potential

    @property
    def retained_total(self) -> np.ndarray:
        """``kinetic + potential`` of the retained plate modes only (the residual modes left out), J: the
        ``total`` of versions before the residual bookkeeping."""
        return self.kinetic + self.potential


class _Kernel:
    """Per-frequency modal quantities of one basis, shared by every shunt case (Woodbury in N x N)."""

    def __init__(self, basis: ModalBasis, f, damping: str = "hysteretic", zeta=None):
        self.basis = basis
        self.f = f
        w = 2.0 * math.pi * f
        self.w = w
        M = basis.mass
        Om = basis.omega
        eta = basis.plate.eta
        if damping == "hysteretic":
            dyn = M * (Om[None, :] ** 2 * (1 + 1j * eta) - w[:, None] ** 2)
            self.loss = (eta * M * Om**2)[None, :] * np.ones_like(w)[:, None]  # Im(Delta) = w_diss
        elif damping == "viscous":
            z = eta / 2.0 if zeta is None else zeta
            dyn = M * (Om[None, :] ** 2 + 2j * z * Om[None, :] * w[:, None] - w[:, None] ** 2)
            self.loss = 2.0 * z * M * Om[None, :] * w[:, None]
        else:
            raise ValueError(f"damping must be 'hysteretic' or 'viscous'; got {damping!r}")
        a = 1.0 / dyn
        N = basis.n_patches
        P = basis.psi
        O = (P[:, :, None] * P[:, None, :]).reshape(P.shape[0], N * N)
        forced = np.zeros(basis.n_modes)
        forced[: basis.n_plate] = 1.0
        a2 = np.abs(a) ** 2

        def proj(x):
            x = np.asarray(x)
            if np.iscomplexobj(x):
                return ((x.real @ O) + 1j * (x.imag @ O)).reshape(-1, N, N)
            return (x @ O).reshape(-1, N, N)

        self.S = proj(a)  # Psi^T A Psi
        self.Qf = proj(a2 * forced)  # forced columns
        self.Qk = self.Qf  # kinetic rows (retained modes) = forced set
        self.Qk_pot = proj(a2 * forced * M * Om**2)  # potential weights
        residual = 1.0 - forced
        self.Qr = proj(a2 * residual)  # kinetic rows of the residual modes (not forced: only the W terms)
        self.Qr_pot = proj(a2 * residual * M * Om**2)  # potential rows of the residual modes
        self.has_residual = basis.n_residual > 0
        self.Qd = proj(a2 * self.loss)  # damping weights (all modes)
        self.Pk = proj(a * a2 * forced)  # P with w = f = forced
        self.Pk_pot = proj(a * a2 * forced * M * Om**2)
        self.Pd = proj(a * a2 * forced * self.loss)
        self.T = proj(a**2 * forced)
        self.sum_k = np.sum(a2 * forced, axis=1)
        self.sum_pot = np.sum(a2 * forced * M * Om**2, axis=1)
        self.sum_d = np.sum(a2 * forced * self.loss, axis=1)
        self.sum_a = np.sum(a * forced, axis=1)


def _solve_case(ker: _Kernel, Cp, gamma, Kp, Ysh) -> FrequencyResponse:
    """Energies and powers for shunt admittances ``Ysh`` (F, N) on the kernel's basis.

    Coupled receptance ``H = (Delta + Psi G Psi^T)^-1`` with ``G_k = K_k + j w gamma_k^2 / E_k``,
    ``E_k = j w Cp_k + Ysh_k``; Woodbury: ``H = A - U W U^T``, ``U = A Psi``, ``W = (G^-1 + S)^-1``.
    """
    w = ker.w
    N = Cp.size
    E = 1j * w[:, None] * Cp[None, :] + Ysh
    Gk = Kp[None, :] + 1j * w[:, None] * gamma[None, :] ** 2 / E
    eye = np.eye(N)[None]
    W = np.linalg.inv(eye / Gk[:, :, None] + ker.S)
    WH = np.conj(np.swapaxes(W, 1, 2))

    def fro(sum_w, Pw, Qw):
        t2 = np.einsum("fij,fji->f", W, Pw)
        t3 = np.einsum("fij,fjk,fkl,fli->f", WH, Qw, W, ker.Qf)
        return np.real(sum_w - 2.0 * t2.real + t3)

    s_f = ker.basis.plate.area / 4.0  # modal force variance per unit rain intensity
    M = ker.basis.mass
    kinetic = 0.25 * w**2 * M * s_f * fro(ker.sum_k, ker.Pk, ker.Qk)
    potential = 0.25 * s_f * fro(ker.sum_pot, ker.Pk_pot, ker.Qk_pot)
    damping = 0.5 * w * s_f * fro(ker.sum_d, ker.Pd, ker.Qd)
    if ker.has_residual:
        # rows of unforced modes: H_ij = -(U W U^T)_ij only (A is diagonal), so only the quartic term remains
        def quartic(Qw):
            return np.real(np.einsum("fij,fjk,fkl,fli->f", WH, Qw, W, ker.Qf))

        res_kin = 0.25 * w**2 * M * s_f * quartic(ker.Qr)
        res_pot = 0.25 * s_f * quartic(ker.Qr_pot)
    else:
        res_kin = res_pot = np.zeros_like(w)
    trH = ker.sum_a - np.einsum("fij,fji->f", W, ker.T)
    inp = 0.5 * s_f * np.real(1j * w * trH)
    # V = diag(j w gamma / E) Psi^T H F,  Psi^T H = (I - S W) U^T
    X = eye - ker.S @ W
    TT = X @ ker.Qf @ np.conj(np.swapaxes(X, 1, 2))
    vpow = s_f * np.abs(w[:, None] * gamma[None, :] / E) ** 2 * np.real(np.einsum("fkk->fk", TT))
    shunt = 0.5 * np.real(Ysh) * vpow
    return FrequencyResponse(
        f=ker.f,
        kinetic=kinetic,
        potential=potential,
        input=inp,
        damping=damping,
        shunt=shunt,
        voltage_power=vpow,
        residual_kinetic=res_kin,
        residual_potential=res_pot,
    )


def frequency_response(
    plate: Plate,
    patches,
    shunts,
    f,
    Cp=None,
    gamma=None,
    *,
    stiffness=None,
    model: str = "spring",
    f_cut: float | None = None,
    cutoff_factor: float = CUTOFF_FACTOR,
    residual: bool = True,
    damping: str = "hysteretic",
    chunk: int = 512,
) -> FrequencyResponse:
    """Rain-on-the-roof energies and powers of ``plate`` with shunted ``patches`` at ``f`` (Hz).

    Excitation: spatially uncorrelated (white in space) pressure of unit spectral density on the whole plate,
    which drives every retained mode with independent forces of variance ``Lx Ly / 4`` (N^2); the expected
    energies follow from the Frobenius norm of the coupled receptance, evaluated with the Woodbury identity
    in N x N per frequency (no large inverse). Shunts as in :func:`shunt_admittance` (one or one per patch).
    ``damping``: "hysteretic" (default, ``K (1 + j eta)``) or "viscous" (``zeta = eta / 2``, the time-domain
    model's). Modes up to ``f_cut`` (default ``cutoff_factor * max(f)``) plus residual modes.

    Parameters
    ----------
    plate : Plate
        Simply supported plate (``eta`` its loss factor).
    patches : sequence of PatchGeometry or piezo.Patch
        The N patches (disjoint, inside the plate).
    shunts : one shunt or one per patch
        As :func:`shunt_admittance`.
    f : float or array_like
        Frequencies, Hz (> 0); any shape.
    Cp, gamma, stiffness, model
        Patch parameters, see :func:`shuntcircuit.transducer.piezo.patch_parameters` (F, N/V, N/m).
    f_cut : float, optional
        Modal cut-off, Hz.
    cutoff_factor : float
        Default cut-off as a multiple of ``max(f)`` (> 0).
    residual : bool
        Add the residual modes (default True).
    damping : {"hysteretic", "viscous"}
        Damping model.
    chunk : int
        Frequencies per chunk (memory bound).

    Returns
    -------
    FrequencyResponse
        Arrays of the shape of ``f`` (``shunt`` and ``voltage_power`` with a trailing patch axis).

    Raises
    ------
    TypeError, ValueError
        Invalid ``f``, plate, patches, patch parameters, shunts, ``cutoff_factor`` or ``damping``.
    """
    f = v.frequency(f)
    shape = f.shape
    f = f.ravel()
    geoms = patch_geometries(plate, patches)
    Cp, gamma, Kp = patch_parameters(plate, patches, Cp, gamma, stiffness, model)
    fc = v.positive("cutoff_factor", cutoff_factor) * float(f.max()) if f_cut is None else f_cut
    basis = modal_basis(plate, geoms, max(fc, float(plate.natural_frequencies(1, 1)) * 1.0001), residual)
    Ysh = shunt_admittances(shunts, f, len(geoms))
    return _reshape(responses_on_basis(basis, f, Cp, gamma, Kp, [Ysh], damping, chunk)[0], shape)


def _reshape(r: FrequencyResponse, shape) -> FrequencyResponse:
    def rs(x):
        return x.reshape(shape + x.shape[1:])

    return FrequencyResponse(
        f=rs(r.f),
        kinetic=rs(r.kinetic),
        potential=rs(r.potential),
        input=rs(r.input),
        damping=rs(r.damping),
        shunt=rs(r.shunt),
        voltage_power=rs(r.voltage_power),
        residual_kinetic=rs(r.residual_kinetic),
        residual_potential=rs(r.residual_potential),
    )


_FIELDS = (
    "f",
    "kinetic",
    "potential",
    "input",
    "damping",
    "shunt",
    "voltage_power",
    "residual_kinetic",
    "residual_potential",
)


def responses_on_basis(
    basis: ModalBasis, f, Cp, gamma, Kp, Ysh_list, damping: str = "hysteretic", chunk: int = 512
) -> list[FrequencyResponse]:
    """Rain-on-the-roof responses of one modal basis for several shunt cases, chunked over frequency.

    The per-frequency modal quantities are computed once per chunk and shared by every case (as in
    :func:`frequency_response`, which is this for one case).

    Parameters
    ----------
    basis : ModalBasis
        The modal basis (its plate's ``eta`` sets the damping).
    f : ndarray
        Frequencies, Hz (1-D).
    Cp, gamma, Kp : ndarray, shape (N,)
        Blocked capacitances (F), couplings (N/V) and edge-rotation stiffnesses (N/m), e.g. from
        :func:`shuntcircuit.transducer.piezo.patch_parameters`.
    Ysh_list : sequence of ndarray, shape (f.size, N)
        Shunt admittances (S) of each case (:func:`shunt_admittances`).
    damping : {"hysteretic", "viscous"}
        Damping model.
    chunk : int
        Frequencies per chunk.

    Returns
    -------
    list of FrequencyResponse
        One per case, in order.

    Raises
    ------
    ValueError
        Unknown ``damping``.
    """
    parts: list[list[FrequencyResponse]] = [[] for _ in Ysh_list]
    for i0 in range(0, f.size, chunk):
        sl = slice(i0, i0 + chunk)
        ker = _Kernel(basis, f[sl], damping)
        for j, Y in enumerate(Ysh_list):
            parts[j].append(_solve_case(ker, Cp, gamma, Kp, Y[sl]))
    out = []
    for p in parts:
        out.append(FrequencyResponse(*(np.concatenate([getattr(r, name) for r in p]) for name in _FIELDS)))
    return out
