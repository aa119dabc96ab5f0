"""Modal plate + N shunted piezoelectric patches: state space, closed-loop poles, energies and E0/Ec.

The virtual experiment that replaces the paper's COMSOL model (Fig. 15). Derivation, sign conventions and
assumptions in ``docs/coupled.md``. SI units (m, kg, s, F, V, A, N); time convention ``exp(j omega t)``.

Model (simply supported Kirchhoff plate, patch mass and stiffness neglected as in the paper's Eq. 18)::

    M (q_i'' + 2 zeta_i Omega_i q_i' + Omega_i^2 q_i) = -sum_k gamma_k psi_ik V_k + F_i        (plate modes)
    I_k = Cp_k V_k' - gamma_k sum_i psi_ik q_i'                                            (patch k)
    I_k = -I_sh,k,   I_sh,k = Y_sh,k(s) V_k                                                 (shunt k)

``psi_ik`` is the closed-contour integral of ``d(phi_i)/dn`` over patch k (= ``-k_i^2 IntInt phi_i dA``,
the paper's Eq. 35 up to its overall sign), ``gamma_k`` the edge line-moment density per volt (N/V),
``Cp_k`` the blocked capacitance (F) and ``I_k`` the current into the patch's positive terminal. The same
sign of ``gamma psi`` in the force and in the charge is what makes the transducer conservative (energy
argument in the docs); the brief's draft had opposite signs, which creates energy and turns the open-circuit
stiffening into a softening. Modes above the cut-off enter through N *residual modes* that reproduce their
exact static compliance (``sum_all psi psi^T / K = diag(A_p) / D``, Parseval) and their second moment, so the
model has the right low-frequency (bonded) capacitance and the blocked capacitance at high frequency.

Damping: hysteretic ``K (1 + j eta)`` in the frequency domain; in the time domain (state space) the
equivalent viscous modal damping ``zeta = eta / 2`` (same loss at each resonance).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from shuntcircuit import _validation as v
from shuntcircuit.mechanics.mobility.infinite import line_moment_mobility_infinite
from shuntcircuit.transducer.piezo import Electromechanics
from shuntcircuit.mechanics.plate import PatchGeometry, Plate, footprint
from shuntcircuit.transducer.target import energy_ratio

__all__ = [
    "ModalBasis",
    "modal_basis",
    "patch_parameters",
    "shunt_admittance",
    "CoupledStateSpace",
    "coupled_state_space",
    "coupled_poles",
    "LoopModel",
    "ShuntRealisation",
    "FrequencyResponse",
    "frequency_response",
    "source_admittance",
    "optimal_admittance",
    "randomised_plates",
    "ExperimentResult",
    "energy_ratio_experiment",
    "energy_ratio_eq6",
    "modal_density_simply_supported",
]

#: tail modes up to TAIL_FACTOR x the cut-off enter the second moment of the residual
TAIL_FACTOR = 10.0
#: default cut-off of the frequency-domain model: modes up to CUTOFF_FACTOR x max(f)
CUTOFF_FACTOR = 2.0


# ------------------------------------------------------------------------------------------- modes


def _mode_indices(plate: Plate, f_cut: float) -> tuple[np.ndarray, np.ndarray]:
    """All simply supported modes with natural frequency <= f_cut (Hz)."""
    k2_cut = 2.0 * math.pi * f_cut / math.sqrt(plate.D / plate.mass_per_area)
    m_max = int(math.floor(math.sqrt(k2_cut) * plate.Lx / math.pi))
    if m_max < 1:
        return np.zeros(0, dtype=int), np.zeros(0, dtype=int)
    m = np.arange(1, m_max + 1)
    n_max = np.floor(np.sqrt(np.maximum(k2_cut - (m * math.pi / plate.Lx) ** 2, 0.0)) * plate.Ly
                     / math.pi).astype(int)
    keep = n_max >= 1
    m, n_max = m[keep], n_max[keep]
    mm = np.repeat(m, n_max)
    nn = np.arange(mm.size) - np.repeat(np.cumsum(n_max) - n_max, n_max) + 1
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
    m, n : ndarray of int
        Indices of the ``n_plate`` retained (real) modes.
    omega : ndarray
        Natural frequencies (rad/s) of all ``n_plate + n_residual`` modes; real modes first.
    psi : ndarray, shape (n_modes, N)
        Coupling shape functions (dimensionless) of every mode to every patch.
    mass : float
        Modal mass ``rho h Lx Ly / 4`` (kg), the same for every mode (residual modes included).
    n_plate, n_residual : int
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
        return self.n_plate + self.n_residual

    @property
    def n_patches(self) -> int:
        return self.psi.shape[1]

    def static_compliance(self) -> np.ndarray:
        """``sum_modes psi psi^T / K`` (N x N, m/N... per unit line-moment density): ``diag(A_p) / D`` when
        the residual is included (exact static value)."""
        K = self.mass * self.omega**2
        return (self.psi / K[:, None]).T @ self.psi


def modal_basis(plate: Plate, patches, f_cut: float, residual: bool = True) -> ModalBasis:
    """Modes of the simply supported ``plate`` up to ``f_cut`` (Hz) and their coupling to ``patches``.

    With ``residual`` (default) the discarded modes are represented by N residual modes (one per patch)
    whose static compliance matrix equals the exact tail ``diag(A_p)/D - sum_retained psi psi^T / K`` and
    whose second moment ``sum psi psi^T M / K^2`` matches that of the modes from ``f_cut`` to
    ``TAIL_FACTOR * f_cut``. They are passive (ordinary modes) and are not driven by the external forces.
    """
    if not isinstance(plate, Plate):
        raise TypeError(f"plate must be a Plate; got {type(plate).__name__}")
    f_cut = v.positive("f_cut", f_cut, "Hz")
    geoms = _geometries(plate, patches)
    m, n = _mode_indices(plate, f_cut)
    if m.size == 0:
        raise ValueError(f"f_cut must be at least the first natural frequency "
                         f"{float(plate.natural_frequencies(1, 1)):.6g} Hz; got f_cut={f_cut!r} Hz")
    mass = plate.mass_per_area * plate.area / 4.0
    lam = 4.0 * math.pi**2 * plate.natural_frequencies(m, n) ** 2
    psi = np.stack([_psi(plate, g, m, n) for g in geoms], axis=1)
    omega = np.sqrt(lam)
    n_res = 0
    if residual:
        r0 = np.diag([g.area / plate.D for g in geoms]) - (psi / (mass * lam)[:, None]).T @ psi
        mt, nt = _mode_indices(plate, TAIL_FACTOR * f_cut)
        lam_t = 4.0 * math.pi**2 * plate.natural_frequencies(mt, nt) ** 2
        tail = lam_t > lam.max() * (1 + 1e-12)
        mt, nt, lam_t = mt[tail], nt[tail], lam_t[tail]
        psi_t = np.stack([_psi(plate, g, mt, nt) for g in geoms], axis=1)
        r1 = (psi_t / (mass * lam_t**2)[:, None]).T @ psi_t
        psi_r, lam_r = _residual_modes(0.5 * (r0 + r0.T), 0.5 * (r1 + r1.T), mass, lam.max())
        n_res = lam_r.size
        psi = np.vstack([psi, psi_r])
        omega = np.concatenate([omega, np.sqrt(lam_r)])
    return ModalBasis(plate=plate, m=m, n=n, omega=omega, psi=psi, mass=mass, n_plate=m.size,
                      n_residual=n_res, f_cut=f_cut)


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


def _geometries(plate: Plate, patches) -> list[PatchGeometry]:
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


# ---------------------------------------------------------------------------------------- patches


def patch_parameters(plate: Plate, patches, Cp=None, gamma=None, stiffness=None,
                     model: str = "spring") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Bending-blocked capacitances ``Cp`` (F), couplings ``gamma`` (N/V) and edge-rotation stiffnesses
    ``K`` (N/m) of the patches, as arrays of length N.

    Given values (a number or one per patch) win. Otherwise they come from ``piezo.Patch`` objects through
    ``patch.electromechanics(plate, model)`` (``model`` "spring" -- the toolkit's default, patch stiffness
    and host membrane compliance kept --, "paper" -- stiffness neglected as in the paper's Eq. 18, K = 0 --
    or "pin-force"). A bare footprint needs ``Cp`` and ``gamma``; its ``K`` defaults to 0.
    """
    if isinstance(patches, PatchGeometry) or hasattr(patches, "geometry"):
        patches = [patches]
    n = len(patches)
    ems = []
    for p in patches:
        em = None
        if hasattr(p, "electromechanics") and (Cp is None or gamma is None or stiffness is None):
            em = p.electromechanics(plate, model=model)
        ems.append(em)

    def get(name, given, attr, unit, allow_zero=False):
        if given is None:
            vals = []
            for i, em in enumerate(ems):
                if em is None:
                    if allow_zero:
                        vals.append(0.0)
                        continue
                    raise ValueError(f"{name} must be given (patch {i} is a {type(patches[i]).__name__} "
                                     "without piezo data)")
                vals.append(getattr(em, attr))
            given = vals
        arr = np.atleast_1d(np.asarray(given, dtype=float)).ravel()
        if arr.size == 1:
            arr = np.full(n, float(arr[0]))
        if arr.size != n:
            raise ValueError(f"{name} must be one number or one per patch ({n}); got {arr.size} values")
        for x in arr:
            (v.nonnegative if allow_zero else v.positive)(name, x, unit)
        return arr

    return (get("Cp", Cp, "capacitance_blocked", "F"), get("gamma", gamma, "gamma", "N/V"),
            get("stiffness", stiffness, "stiffness", "N/m", allow_zero=True))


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
    """Admittance (S) of one shunt at ``f`` (Hz): ``None``/``"open"`` -> 0; a OnePort; a ``(num, den)``
    pair of admittance polynomials in ``s`` (rad/s, highest power first); a callable ``f -> Y``; or an array
    of values on ``f``."""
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


def _admittance_polys(shunt) -> tuple[np.ndarray, np.ndarray]:
    if _is_open(shunt):
        return np.zeros(1), np.ones(1)
    if isinstance(shunt, tuple) and len(shunt) == 2:
        num, den = (np.atleast_1d(np.asarray(p, dtype=float)) for p in shunt)
    elif hasattr(shunt, "admittance_polynomials"):
        num, den = shunt.admittance_polynomials()
    elif hasattr(shunt, "expr"):
        import sympy

        # fallback for one-ports without polynomials()
        num_z, den_z = sympy.fraction(sympy.cancel(shunt.expr))
        s = shunt.s
        num = np.array([float(c) for c in sympy.Poly(den_z, s).all_coeffs()])
        den = np.array([float(c) for c in sympy.Poly(num_z, s).all_coeffs()])
    else:
        raise TypeError(f"a shunt for the state-space model must be a OnePort, (num, den) or 'open'; got "
                        f"{type(shunt).__name__}")
    num = np.trim_zeros(np.asarray(num, float), "f")
    den = np.trim_zeros(np.asarray(den, float), "f")
    if den.size == 0:
        raise ValueError("shunt admittance denominator is identically zero")
    if num.size == 0:
        num = np.zeros(1)
    return num, den


def _shunt_realisation(shunt, w0: float):
    """Split ``Y_sh = C_inf s + G_0 + c^T (sI - A)^-1 b``; returns (C_inf, G_0, A, b, c)."""
    num, den = _admittance_polys(shunt)
    if num.size > den.size + 1:
        raise ValueError(f"shunt admittance has numerator degree {num.size - 1} > denominator degree "
                         f"{den.size - 1} + 1: it cannot be connected across a capacitance in a state-space "
                         "model (improper beyond a capacitor)")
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
        return self.A.shape[0]

    def __iter__(self):
        """``A, B, C, D = coupled_state_space(...)`` works."""
        return iter((self.A, self.B, self.C, self.D))


#: default cut-off (Hz) of the state-space model
DEFAULT_FCUT_POLES = 1500.0


def coupled_state_space(plate: Plate, patches, shunts, Cp=None, gamma=None, *, stiffness=None,
                        model: str = "spring", f_cut: float | None = None, n_modes: int | None = None,
                        residual: bool = True, zeta: float | None = None,
                        w0: float | None = None) -> CoupledStateSpace:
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
    residual : bool
        Add the residual modes (default True): exact static (bonded) capacitance, blocked one at high
        frequency.
    zeta : float, optional
        Viscous modal damping ratio (default ``plate.eta / 2``).
    w0 : float, optional
        Frequency scale (rad/s) of the shunt realisations (default ``2 pi 1 kHz``).
    """
    return LoopModel(plate, patches, Cp, gamma, stiffness=stiffness, model=model, f_cut=f_cut, n_modes=n_modes,
                     residual=residual, zeta=zeta, w0=w0).state_space(shunts)


class LoopModel:
    """The plate and its patches of :func:`coupled_state_space`, built once for many shunts and ``Cp`` values.

    The modal basis and the plate block of ``A`` (modes, damping, patch stiffness) do not depend on the
    shunts or on ``Cp``; only the voltage and shunt rows and columns are rebuilt by :meth:`state_space`.
    Parameters as :func:`coupled_state_space` (without ``shunts``).
    """

    def __init__(self, plate: Plate, patches, Cp=None, gamma=None, *, stiffness=None, model: str = "spring",
                 f_cut: float | None = None, n_modes: int | None = None, residual: bool = True,
                 zeta: float | None = None, w0: float | None = None):
        geoms = _geometries(plate, patches)
        self.Cp, self.gamma, self.stiffness = patch_parameters(plate, patches, Cp, gamma, stiffness, model)
        self.basis = basis = _basis_for(plate, geoms, f_cut, n_modes, residual)
        zeta = plate.eta / 2.0 if zeta is None else v.nonnegative("zeta", zeta)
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
        root = np.sqrt(np.complex128(zeta) ** 2 - 1.0)
        self._free_poles = np.concatenate([Om_free * (-zeta + root), Om_free * (-zeta - root)])

    def realise(self, shunts) -> ShuntRealisation:
        """State-space realisations of ``shunts`` (one or one per patch), reusable for many ``Cp`` values in
        :meth:`state_space` and :meth:`poles` (which accept them in place of the shunts)."""
        if isinstance(shunts, ShuntRealisation):
            return shunts
        return ShuntRealisation(tuple(_shunt_realisation(s, self.w0)
                                      for s in _shunt_list(shunts, self.basis.n_patches)))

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
                raise ValueError(f"patch {k}: Cp + C_inf of the shunt is zero ({Cp[k]:.6g} F + "
                                 f"{reals[k][0]:.6g} F); the loop has no state-space form (no V equation)")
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
        """:class:`CoupledStateSpace` with ``shunts`` (one or one per patch, or :meth:`realise` of them) and
        blocked capacitances ``Cp`` (F, one number or one per patch; default the model's)."""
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
        return CoupledStateSpace(A=A, B=B, C=C, D=D, basis=basis, Cp=Cp, gamma=self.gamma,
                                 stiffness=self.stiffness, voltage_slice=slice(2 * nm, 2 * nm + N),
                                 shunt_slices=slices)

    def poles(self, shunts, Cp=None) -> np.ndarray:
        """Closed-loop poles (1/s), sorted by decreasing real part (see :func:`coupled_poles`): the
        eigenvalues of the state-space ``A``, decoupled modes (``psi = 0`` on every patch) in closed form.
        ``shunts`` as :meth:`state_space`."""
        A = self._matrix(self.realise(shunts).parts, Cp, *self._reduced)[0]
        lam = np.concatenate([np.linalg.eigvals(A), self._free_poles])
        return lam[np.argsort(-lam.real, kind="stable")]


@dataclass(frozen=True)
class ShuntRealisation:
    """Shunt state-space parts ``(C_inf, G_0, A, b, c)`` per patch, from :meth:`LoopModel.realise`."""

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
        while _mode_indices(plate, fc)[0].size < n_modes:
            fc *= 1.3
        m, n = _mode_indices(plate, fc)
        fm = plate.natural_frequencies(m, n)
        fc = float(np.sort(fm)[n_modes - 1]) * (1 + 1e-12)
        return modal_basis(plate, geoms, fc, residual)
    fc = DEFAULT_FCUT_POLES if f_cut is None else f_cut
    return modal_basis(plate, geoms, fc, residual)


def coupled_poles(plate: Plate, patches, shunts, Cp=None, gamma=None, **kwargs) -> np.ndarray:
    """Closed-loop poles (1/s, complex) of the plate with its shunted patches: eigenvalues of
    :func:`coupled_state_space` (same parameters), sorted by decreasing real part. For many shunts on the
    same plate, build a :class:`LoopModel` once and call its ``poles``."""
    return LoopModel(plate, patches, Cp, gamma, **kwargs).poles(shunts)


# ------------------------------------------------------------------------------ frequency domain


@dataclass(frozen=True)
class FrequencyResponse:
    """Rain-on-the-roof response of one plate with given shunts (all arrays over ``f``).

    Energies are time-averaged, per unit rain intensity (modal force variance ``rho... = Lx Ly / 4`` per
    unit spatially white pressure spectral density, N^2/m^2): ``kinetic`` and ``potential`` (J) of the
    retained plate modes; powers (W): ``input``, ``damping`` (all modes, residual included) and
    ``shunt`` (per patch, shape (F, N)); ``voltage_power`` = E|V_k|^2 (V^2).
    """

    f: np.ndarray
    kinetic: np.ndarray
    potential: np.ndarray
    input: np.ndarray
    damping: np.ndarray
    shunt: np.ndarray
    voltage_power: np.ndarray

    @property
    def total(self) -> np.ndarray:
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
    trH = ker.sum_a - np.einsum("fij,fji->f", W, ker.T)
    inp = 0.5 * s_f * np.real(1j * w * trH)
    # V = diag(j w gamma / E) Psi^T H F,  Psi^T H = (I - S W) U^T
    X = eye - ker.S @ W
    TT = X @ ker.Qf @ np.conj(np.swapaxes(X, 1, 2))
    vpow = s_f * np.abs(w[:, None] * gamma[None, :] / E) ** 2 * np.real(np.einsum("fkk->fk", TT))
    shunt = 0.5 * np.real(Ysh) * vpow
    return FrequencyResponse(f=ker.f, kinetic=kinetic, potential=potential, input=inp, damping=damping,
                             shunt=shunt, voltage_power=vpow)


def frequency_response(plate: Plate, patches, shunts, f, Cp=None, gamma=None, *, stiffness=None,
                       model: str = "spring", f_cut: float | None = None,
                       cutoff_factor: float = CUTOFF_FACTOR, residual: bool = True,
                       damping: str = "hysteretic", chunk: int = 512) -> FrequencyResponse:
    """Rain-on-the-roof energies and powers of ``plate`` with shunted ``patches`` at ``f`` (Hz).

    Excitation: spatially uncorrelated (white in space) pressure of unit spectral density on the whole plate,
    which drives every retained mode with independent forces of variance ``Lx Ly / 4`` (N^2); the expected
    energies follow from the Frobenius norm of the coupled receptance, evaluated with the Woodbury identity
    in N x N per frequency (no large inverse). Shunts as in :func:`shunt_admittance` (one or one per patch).
    ``damping``: "hysteretic" (default, ``K (1 + j eta)``) or "viscous" (``zeta = eta / 2``, the time-domain
    model's). Modes up to ``f_cut`` (default ``cutoff_factor * max(f)``) plus residual modes.
    """
    f = v.frequency(f)
    shape = f.shape
    f = f.ravel()
    geoms = _geometries(plate, patches)
    Cp, gamma, Kp = patch_parameters(plate, patches, Cp, gamma, stiffness, model)
    fc = v.positive("cutoff_factor", cutoff_factor) * float(f.max()) if f_cut is None else f_cut
    basis = modal_basis(plate, geoms, max(fc, float(plate.natural_frequencies(1, 1)) * 1.0001), residual)
    shunts = _shunt_list(shunts, len(geoms))
    Ysh = np.stack([shunt_admittance(s, f) for s in shunts], axis=1)
    return _reshape(_response_on_basis(basis, f, Cp, gamma, Kp, [Ysh], damping, chunk)[0], shape)


def _reshape(r: FrequencyResponse, shape) -> FrequencyResponse:
    def rs(x):
        return x.reshape(shape + x.shape[1:])

    return FrequencyResponse(f=rs(r.f), kinetic=rs(r.kinetic), potential=rs(r.potential), input=rs(r.input),
                             damping=rs(r.damping), shunt=rs(r.shunt), voltage_power=rs(r.voltage_power))


def _response_on_basis(basis, f, Cp, gamma, Kp, Ysh_list, damping="hysteretic", chunk=512):
    """Responses for several shunt cases (list of (F, N) admittance arrays), chunked over frequency."""
    parts: list[list[FrequencyResponse]] = [[] for _ in Ysh_list]
    for i0 in range(0, f.size, chunk):
        sl = slice(i0, i0 + chunk)
        ker = _Kernel(basis, f[sl], damping)
        for j, Y in enumerate(Ysh_list):
            parts[j].append(_solve_case(ker, Cp, gamma, Kp, Y[sl]))
    out = []
    for p in parts:
        out.append(FrequencyResponse(*(np.concatenate([getattr(r, name) for r in p])
                                       for name in ("f", "kinetic", "potential", "input", "damping",
                                                    "shunt", "voltage_power"))))
    return out


# ------------------------------------------------------------------ infinite-plate source, targets


def source_admittance(plate: Plate, patch, f, Cp: float, gamma: float, stiffness: float = 0.0,
                      Y_L=None) -> np.ndarray:
    """Norton admittance (S) of a patch on the infinite plate, ``j omega Cp + gamma^2 Y_L,eff`` with
    ``Y_L,eff = 1 / (1/Y_L + K / (j omega))`` (patch stiffness ``K`` on the edge rotation, N/m), for given
    ``Cp`` (F), ``gamma`` (N/V) and ``K``: :meth:`shuntcircuit.piezo.Electromechanics.source_admittance` on
    the mobility package's infinite-plate ``Y_L`` (m/(N s)) unless ``Y_L`` is given. For a ``piezo.Patch``
    with its own data, :func:`shuntcircuit.target.source_admittance` is the same quantity."""
    f = v.frequency(f)
    if Y_L is None:
        Y_L = line_moment_mobility_infinite(plate, footprint(patch), f)
    return Electromechanics(Cp, gamma, stiffness).source_admittance(f, Y_L)


def optimal_admittance(plate: Plate, patch, f, Cp: float, gamma: float, stiffness: float = 0.0,
                       Y_L=None) -> np.ndarray:
    """Ideal conjugate shunt admittance (S): ``conj(Y_s)``, :func:`source_admittance` on the infinite
    plate (Eq. 22 written as an admittance). Non-causal: it is the patch admittance reflected to ``-s``; no
    circuit realises it over all frequencies."""
    return np.conj(source_admittance(plate, patch, f, Cp, gamma, stiffness, Y_L))


# ------------------------------------------------------------------------------------ experiment


def randomised_plates(plate: Plate, n_members: int = 20, seed=0, spread: float = 0.1) -> list[Plate]:
    """Ensemble of plates: aspect ratio randomised at constant area (``Lx (1+e)``, ``Ly / (1+e)``,
    ``e ~ U(-spread, spread)``), so each member keeps the nominal asymptotic modal density and MOF (the x-axis
    of Eq. 6) while its natural frequencies move by many modal spacings. ``seed``: int or Generator."""
    n_members = int(n_members)
    if n_members < 1:
        raise ValueError(f"n_members must be >= 1; got {n_members}")
    spread = v.in_open_interval("spread", spread, 0.0, 0.5)
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    e = rng.uniform(-spread, spread, n_members)
    import dataclasses

    return [dataclasses.replace(plate, Lx=plate.Lx * (1 + x), Ly=plate.Ly / (1 + x)) for x in e]


def modal_density_simply_supported(plate: Plate, f) -> np.ndarray:
    """Modal density (per rad/s) of the simply supported plate with its edge correction:
    ``n = A/(4 pi) sqrt(rho h / D) (1 - (Lx + Ly) / (A k))`` (lattice count ``A k^2/(4 pi) - (Lx+Ly) k/(2 pi)``
    of the modes (m, n >= 1) below wavenumber ``k``; undamped ``k``)."""
    k = plate.wavenumber(f, damped=False)
    return plate.modal_density() * (1.0 - (plate.Lx + plate.Ly) / (plate.area * k))


def energy_ratio_eq6(plate: Plate, f, N: int, efficiency=1.0, modal_density: str = "asymptotic") -> np.ndarray:
    """``E0/Ec = 1 + eff N / (2 pi omega eta n)``: the paper's Eq. (6) for ``eff = 1`` and the asymptotic
    modal density (``modal_density="asymptotic"``); ``"simply_supported"`` uses
    :func:`modal_density_simply_supported` (the finite plate has fewer modes than the asymptotic count).
    The asymptotic case is :func:`shuntcircuit.target.energy_ratio`."""
    f = v.frequency(f)
    if modal_density == "asymptotic":
        return energy_ratio(plate, f, N, efficiency)
    if modal_density == "simply_supported":
        mof = modal_density_simply_supported(plate, f) * 2.0 * math.pi * f * plate.eta
    else:
        raise ValueError(f"modal_density must be 'asymptotic' or 'simply_supported'; got {modal_density!r}")
    return 1.0 + np.asarray(efficiency) * N / (2.0 * math.pi * mof)


@dataclass(frozen=True)
class ExperimentResult:
    """Ensemble virtual experiment (Fig. 15). Ratios are E0/Ec of the plate's kinetic (or total) energy.

    ``members``: (n_members, F) ratios; ``mean``: their ensemble mean; ``ratio_of_means``: mean E0 / mean Ec;
    ``eq6``: Eq. (6) on the nominal plate; ``eq6_ss``: the same with the simply supported modal density;
    ``mof``: nominal MOF. ``band``: boolean mask of MOF > 2.
    """

    f: np.ndarray
    members: np.ndarray
    E0: np.ndarray
    Ec: np.ndarray
    eq6: np.ndarray
    eq6_ss: np.ndarray
    mof: np.ndarray
    plates: tuple
    label: str = ""
    responses: tuple = ()

    @property
    def mean(self) -> np.ndarray:
        return self.members.mean(axis=0)

    @property
    def ratio_of_means(self) -> np.ndarray:
        return self.E0.mean(axis=0) / self.Ec.mean(axis=0)

    @property
    def band(self) -> np.ndarray:
        return self.mof > 2.0

    def band_average_db(self, which: str = "mean") -> float:
        """Band average over MOF > 2 of ``10 log10`` of the mean ratio ("mean"), the ratio of means
        ("ratio_of_means"), Eq. 6 ("eq6") or Eq. 6 with the simply supported modal density ("eq6_ss"), dB."""
        x = {"mean": self.mean, "ratio_of_means": self.ratio_of_means, "eq6": self.eq6,
             "eq6_ss": self.eq6_ss}[which]
        return float(np.mean(10.0 * np.log10(x[self.band])))

    def fraction_of_eq6(self, which: str = "mean", reference: str = "eq6") -> float:
        """Band-averaged dB reduction relative to Eq. 6's (``reference`` "eq6" or "eq6_ss"; 1.0 = reached)."""
        return self.band_average_db(which) / self.band_average_db(reference)


def energy_ratio_experiment(plate: Plate, patches, shunts="optimal", f=None, *, n_members: int = 20, seed=0,
                            Cp=None, gamma=None, stiffness=None, model: str = "spring",
                            spread: float = 0.1, members: Sequence[Plate] | None = None,
                            f_cut: float | None = None, cutoff_factor: float = CUTOFF_FACTOR,
                            energy: str = "total", keep_responses: bool = False,
                            label: str = "") -> ExperimentResult:
    """Monte Carlo virtual experiment: E0/Ec of randomised plates with N shunted patches (Fig. 15).

    Parameters
    ----------
    plate : Plate
        Nominal plate (target design, MOF axis and Eq. 6 use it).
    patches : sequence of PatchGeometry or piezo.Patch
        Patch positions are absolute (m) and the same on every member.
    shunts : "optimal", one shunt, or one per patch
        ``"optimal"``: the ideal conjugate admittance of :func:`optimal_admittance` on the nominal plate
        (exact per frequency, non-causal: a bound, not a circuit). Otherwise as :func:`shunt_admittance`.
    f : array_like, optional
        Frequencies, Hz (default 1 Hz steps from 10 Hz to 3 kHz).
    n_members, seed, spread : see :func:`randomised_plates`; or pass ``members`` (plates) directly.
    energy : "total" (default: kinetic + potential of the plate modes, the E of Eq. 6) or "kinetic".
    """
    f = np.arange(10.0, 3000.0 + 0.5, 1.0) if f is None else v.frequency(f).ravel()
    geoms = _geometries(plate, patches)
    Cp_a, gamma_a, K_a = patch_parameters(plate, patches, Cp, gamma, stiffness, model)
    if energy not in ("kinetic", "total"):
        raise ValueError(f"energy must be 'kinetic' or 'total'; got {energy!r}")
    if isinstance(shunts, str) and shunts == "optimal":
        cache: dict = {}
        cols = []
        for k, g in enumerate(geoms):
            key = (g.a, g.b)
            if key not in cache:
                cache[key] = line_moment_mobility_infinite(plate, g, f)
            cols.append(optimal_admittance(plate, g, f, Cp_a[k], gamma_a[k], K_a[k], Y_L=cache[key]))
        Ysh = np.stack(cols, axis=1)
        label = label or "ideal conjugate (non-causal)"
    else:
        Ysh = np.stack([shunt_admittance(s, f) for s in _shunt_list(shunts, len(geoms))], axis=1)
    plates = list(members) if members is not None else randomised_plates(plate, n_members, seed, spread)
    fc = cutoff_factor * float(f.max()) if f_cut is None else f_cut
    E0, Ec, resp = [], [], []
    Y0 = np.zeros_like(Ysh)
    for p in plates:
        basis = modal_basis(p, geoms, fc, True)
        r_open, r_sh = _response_on_basis(basis, f, Cp_a, gamma_a, K_a, [Y0, Ysh])
        pick = (lambda r: r.kinetic) if energy == "kinetic" else (lambda r: r.total)
        E0.append(pick(r_open))
        Ec.append(pick(r_sh))
        if keep_responses:
            resp.append((r_open, r_sh))
    E0 = np.array(E0)
    Ec = np.array(Ec)
    return ExperimentResult(f=f, members=E0 / Ec, E0=E0, Ec=Ec,
                            eq6=energy_ratio_eq6(plate, f, len(geoms)),
                            eq6_ss=energy_ratio_eq6(plate, f, len(geoms), modal_density="simply_supported"),
                            mof=plate.modal_overlap(f),
                            plates=tuple(plates), label=label, responses=tuple(resp))
