"""Modal basis (mechanics.modal_basis) and the coupled modal plate + shunted patches (stability.coupled):
closed forms, energy balance, state space against frequency domain. The virtual experiment is tested in
tests/experiment/test_experiment.py.

Every expected value comes from an independent route: Parseval / the paper's Eq. (35), a generalised
symmetric eigenproblem, characteristic polynomials derived by hand below, a dense direct solve, the
state-space transfer function, or a wavenumber-integral infinite-plate mobility (a different formula).
"""

import math

import numpy as np
import pytest
import scipy.linalg

from shuntcircuit.circuits import C, R
from shuntcircuit.mechanics.mobility.infinite import line_moment_mobility_infinite
from shuntcircuit.mechanics.modal_basis import modal_basis
from shuntcircuit.mechanics.plate import PatchGeometry, Plate
from shuntcircuit.stability import coupled
from shuntcircuit.transducer.piezo import Electromechanics, Patch

PLATE = Plate(1.2, 1.0, 1.5e-3, 70e9, 0.33, 2700.0, 0.04)
GEOMS = [PatchGeometry(x, y, 0.05) for y in (0.33, 0.67) for x in (0.3, 0.6, 0.9)]
PATCHES = [Patch(g, 0.2e-3) for g in GEOMS]
CP, GAMMA = 1.2e-7, 0.012  # plain numbers for the closed-form checks (F, N/V)


def test_psi_is_the_papers_eq35_up_to_sign_and_parseval_static_compliance():
    b = modal_basis(PLATE, GEOMS[:2], 800.0, residual=False)
    g = GEOMS[0]
    m, n = b.m.astype(float), b.n.astype(float)
    Lx, Ly = PLATE.Lx, PLATE.Ly
    eq35 = (
        ((n / m) * (Lx / Ly) + (m / n) * (Ly / Lx))
        * (np.cos(m * np.pi * g.x1 / Lx) - np.cos(m * np.pi * g.x2 / Lx))
        * (np.cos(n * np.pi * g.y1 / Ly) - np.cos(n * np.pi * g.y2 / Ly))
    )
    np.testing.assert_allclose(b.psi[:, 0], -eq35, rtol=1e-12, atol=1e-12)
    # with the residual modes the static compliance is Parseval's exact diag(A_p)/D, zero across patches
    br = modal_basis(PLATE, GEOMS, 800.0)
    S = br.static_compliance()
    np.testing.assert_allclose(np.diag(S), [g.area / PLATE.D for g in GEOMS], rtol=1e-10)
    assert np.max(np.abs(S - np.diag(np.diag(S)))) < 1e-10 * S[0, 0]


def test_open_circuit_poles_are_the_stiffened_plate_modes():
    K = 500.0  # patch edge-rotation stiffness, N/m
    ss = coupled.coupled_state_space(PLATE, GEOMS[:3], None, Cp=CP, gamma=GAMMA, stiffness=K, f_cut=150.0, zeta=0.0)
    lam = np.linalg.eigvals(ss.A)
    b = ss.basis
    # independent: symmetric eigenproblem of the modal stiffness + rank-3 open-circuit stiffening
    Kmat = np.diag(b.mass * b.omega**2) + b.psi @ np.diag(np.full(3, K + GAMMA**2 / CP)) @ b.psi.T
    w2 = scipy.linalg.eigh(Kmat, b.mass * np.eye(b.n_modes), eigvals_only=True)
    expected = np.sort(np.sqrt(w2))
    got = np.sort(np.abs(lam.imag[lam.imag > 1e-6]))
    np.testing.assert_allclose(got, expected, rtol=1e-9)
    assert np.max(np.abs(lam.real)) < 1e-8 * np.max(np.abs(lam))  # undamped: on the axis
    # one conserved-charge pole at s = 0 per open patch
    assert np.sum(np.abs(lam) < 1e-6) == 3
    # the stiffening raises every frequency above the bare plate's
    assert np.all(expected >= np.sort(b.omega) * (1 - 1e-12))


def _single_mode(shunt, Cp=CP, gamma=GAMMA):
    ss = coupled.coupled_state_space(
        PLATE, GEOMS[:1], shunt, Cp=Cp, gamma=gamma, stiffness=0.0, n_modes=1, residual=False
    )
    b = ss.basis
    return np.linalg.eigvals(ss.A), b.mass, b.omega[0], b.psi[0, 0], PLATE.eta / 2


def test_single_mode_parallel_nc_poles_and_routh_hurwitz_boundary():
    # derivation: M (s^2 + 2 z w s + w^2) q = -g p V,  s Cp V - g p s q = -(s Cn + G) V
    # -> s (Cc P + g^2 p^2) + G P = 0,  Cc = Cp + Cn, P = M (s^2 + 2 z w s + w^2):
    # M Cc s^3 + M (2 z w Cc + G) s^2 + (w^2 M Cc + g^2 p^2 + 2 z w M G) s + w^2 M G
    # Routh-Hurwitz (G > 0): stable iff Cc > 0, i.e. |Cn| < Cp (the blocked capacitance)
    Rv = 2e3
    for frac, stable in ((0.99, True), (1.01, False)):
        Cn = -frac * CP
        lam, M, w, p, z = _single_mode(C(Cn) | R(Rv))
        Cc, G, g = CP + Cn, 1.0 / Rv, GAMMA
        poly = [M * Cc, M * (2 * z * w * Cc + G), w**2 * M * Cc + g**2 * p**2 + 2 * z * w * M * G, w**2 * M * G]
        np.testing.assert_allclose(np.sort_complex(lam), np.sort_complex(np.roots(poly)), rtol=1e-7)
        assert (np.max(lam.real) < 0) == stable
    # the unstable pole is real, near -G/Cc (the blocked-patch loop) when the coupling is small
    lam, *_ = _single_mode(C(-1.01 * CP) | R(Rv))
    top = lam[np.argmax(lam.real)]
    assert abs(top.imag) < 1e-9 * abs(top) and top.real == pytest.approx(1.0 / Rv / (0.01 * CP), rel=0.05)


def test_single_mode_series_nc_poles_and_bonded_capacitance_boundary():
    # Z_patch + R + 1/(s Cn) = 0 with Y_patch = s Cp + g^2 p^2 s / P:
    # P (Cn + Cp) + g^2 p^2 + s R Cn (Cp P + g^2 p^2) = 0 ->
    # s^3 R Cn Cp M + s^2 (M (Cn+Cp) + 2 z w R Cn Cp M) + s (2 z w M (Cn+Cp) + R Cn (Cp w^2 M + g^2 p^2))
    #   + w^2 M (Cn + C_LF),  C_LF = Cp + g^2 p^2 / (M w^2): stable iff |Cn| > C_LF
    Rv = 300.0
    lam0, M, w, p, z = _single_mode(None)
    C_LF = CP + GAMMA**2 * p**2 / (M * w**2)
    for frac, stable in ((1.01, True), (0.99, False)):
        Cn = -frac * C_LF
        lam, *_ = _single_mode(R(Rv) + C(Cn))
        # the series capacitor traps the loop charge: one exact pole at s = 0 besides the cubic's
        i0 = np.argmin(np.abs(lam))
        assert abs(lam[i0]) < 1e-6
        lam = np.delete(lam, i0)
        g2p2 = GAMMA**2 * p**2
        poly = [
            Rv * Cn * CP * M,
            M * (Cn + CP) + 2 * z * w * Rv * Cn * CP * M,
            2 * z * w * M * (Cn + CP) + Rv * Cn * (CP * w**2 * M + g2p2),
            w**2 * M * (Cn + CP) + g2p2,
        ]
        np.testing.assert_allclose(np.sort_complex(lam), np.sort_complex(np.roots(poly)), rtol=1e-7, atol=1e-9)
        assert (np.max(lam.real) < 0) == stable


@pytest.mark.parametrize("kind", ["parallel", "series"])
def test_multimode_nc_bounds_blocked_and_bonded_capacitance(kind):
    """The rule on the full modal plate: parallel NC bounded by the blocked Cp, series NC by the bonded
    low-frequency capacitance of piezo.Patch.capacitance_bonded (an independent static formula)."""
    p = PATCHES[0]
    em = p.electromechanics(PLATE)
    Cb = em.capacitance_blocked
    C_LF = p.capacitance_bonded(PLATE)
    for frac, stable in ((0.98, True), (1.02, False)) if kind == "parallel" else ((1.02, True), (0.98, False)):
        shunt = C(-frac * Cb) | R(1e4) if kind == "parallel" else R(100.0) + C(-frac * C_LF)
        lam = coupled.coupled_poles(PLATE, [p], shunt, f_cut=300.0)
        lam = lam[np.abs(lam) > 1e-6 * np.max(np.abs(lam))]  # the series loop's conserved charge (s = 0)
        assert (lam.real.max() < 0) == stable, (kind, frac, lam[:3])


def _dense_energies(basis, f, Cp, gamma, K, Ysh):
    """Independent route: augmented system [Delta + Psi K Psi^T, Psi g; -j w g Psi^T, j w Cp + Ysh] solved
    column by column for a unit force on every retained mode (rain on the roof = white modal forces)."""
    w = 2 * np.pi * f
    nm, npl, N = basis.n_modes, basis.n_plate, basis.n_patches
    M, Om, Psi = basis.mass, basis.omega, basis.psi
    out = []
    for i, wi in enumerate(w):
        A = np.zeros((nm + N, nm + N), complex)
        A[:nm, :nm] = np.diag(M * (Om**2 * (1 + 1j * PLATE.eta) - wi**2)) + Psi @ np.diag(K) @ Psi.T
        A[:nm, nm:] = Psi * gamma[None, :]
        A[nm:, :nm] = -1j * wi * (Psi * gamma[None, :]).T
        A[nm:, nm:] = np.diag(1j * wi * Cp + Ysh[i])
        rhs = np.zeros((nm + N, npl), complex)
        rhs[np.arange(npl), np.arange(npl)] = 1.0
        X = np.linalg.solve(A, rhs)
        q, V = X[:npl], X[nm:]
        s_f = PLATE.area / 4
        kin = 0.25 * wi**2 * M * s_f * np.sum(np.abs(q) ** 2)
        shunt = 0.5 * np.real(Ysh[i]) * s_f * np.sum(np.abs(V) ** 2, axis=1)
        out.append((kin, shunt))
    return np.array([o[0] for o in out]), np.array([o[1] for o in out])


def test_woodbury_energies_match_a_dense_direct_solve_and_energy_balance():
    f = np.linspace(60.0, 400.0, 23)
    Cp = np.array([1.2e-7, 1.1e-7])
    gamma = np.array([0.012, 0.015])
    K = np.array([300.0, 0.0])
    shunts = [R(1500.0) + C(-1.6e-7), C(-1.0e-7) | R(3e3)]
    geoms = GEOMS[:2]
    r = coupled.frequency_response(PLATE, geoms, shunts, f, Cp=Cp, gamma=gamma, stiffness=K, f_cut=500.0)
    basis = modal_basis(PLATE, geoms, 500.0)
    Ysh = np.stack([s.admittance(f) for s in shunts], axis=1)
    kin, sh = _dense_energies(basis, f, Cp, gamma, K, Ysh)
    np.testing.assert_allclose(r.kinetic, kin, rtol=1e-8)
    np.testing.assert_allclose(r.shunt, sh, rtol=1e-8)
    # power balance: input = structural damping (all modes) + shunts (an active shunt may feed power)
    np.testing.assert_allclose(r.input, r.damping + r.shunt.sum(axis=1), rtol=1e-9)


def _dense_mode_energies(basis, f, Cp, gamma, K, Ysh, forced):
    """Independent route for every mode's energy: the augmented system of ``_dense_energies`` solved for a
    unit force on each mode of ``forced`` (indices); returns per frequency and mode the time-averaged
    kinetic and potential energies per unit rain intensity, shape (F, n_modes) each."""
    w = 2 * np.pi * f
    nm, N = basis.n_modes, basis.n_patches
    M, Om, Psi = basis.mass, basis.omega, basis.psi
    s_f = PLATE.area / 4
    kin, pot = [], []
    for i, wi in enumerate(w):
        A = np.zeros((nm + N, nm + N), complex)
        A[:nm, :nm] = np.diag(M * (Om**2 * (1 + 1j * PLATE.eta) - wi**2)) + Psi @ np.diag(K) @ Psi.T
        A[:nm, nm:] = Psi * gamma[None, :]
        A[nm:, :nm] = -1j * wi * (Psi * gamma[None, :]).T
        A[nm:, nm:] = np.diag(1j * wi * Cp + Ysh[i])
        rhs = np.zeros((nm + N, forced.size), complex)
        rhs[forced, np.arange(forced.size)] = 1.0
        q2 = np.sum(np.abs(np.linalg.solve(A, rhs)[:nm]) ** 2, axis=1)
        kin.append(0.25 * wi**2 * M * s_f * q2)
        pot.append(0.25 * M * Om**2 * s_f * q2)
    return np.array(kin), np.array(pot)


def test_total_energy_counts_the_residual_modes_dense_solve_and_dissipation_identity():
    """Bookkeeping (docs/averaging.md, "Energy bookkeeping"): ``total`` = retained kinetic + potential +
    residual kinetic + potential. Checked row by row against a dense solve on the same basis, and against
    the hysteretic identity ``P_damping = 2 omega eta E_pot`` summed over *all* modes (the damping power is
    computed by its own weights over every mode and is itself checked by the power balance)."""
    f = np.linspace(60.0, 400.0, 12)
    Cp = np.array([1.2e-7, 1.1e-7])
    gamma = np.array([0.012, 0.015])
    K = np.array([300.0, 0.0])
    shunts = [R(1500.0) + C(-1.6e-7), C(-1.0e-7) | R(3e3)]
    geoms = GEOMS[:2]
    r = coupled.frequency_response(PLATE, geoms, shunts, f, Cp=Cp, gamma=gamma, stiffness=K, f_cut=500.0)
    basis = modal_basis(PLATE, geoms, 500.0)
    assert basis.n_residual == 2
    Ysh = np.stack([s.admittance(f) for s in shunts], axis=1)
    kin, pot = _dense_mode_energies(basis, f, Cp, gamma, K, Ysh, np.arange(basis.n_plate))
    npl = basis.n_plate
    np.testing.assert_allclose(r.potential, pot[:, :npl].sum(axis=1), rtol=1e-8)
    np.testing.assert_allclose(r.residual_potential, pot[:, npl:].sum(axis=1), rtol=1e-8)
    np.testing.assert_allclose(r.residual_kinetic, kin[:, npl:].sum(axis=1), rtol=1e-8)
    np.testing.assert_allclose(r.total, kin.sum(axis=1) + pot.sum(axis=1), rtol=1e-8)
    np.testing.assert_allclose(r.retained_total, r.kinetic + r.potential, rtol=0)
    assert np.all(r.residual_potential > 0) and np.all(r.total > r.retained_total)
    w = 2 * np.pi * f
    np.testing.assert_allclose(r.damping, 2 * w * PLATE.eta * (r.potential + r.residual_potential), rtol=1e-9)
    # without residual modes the new fields are zero and the total is the old one
    r0 = coupled.frequency_response(
        PLATE, geoms, shunts, f, Cp=Cp, gamma=gamma, stiffness=K, f_cut=500.0, residual=False
    )
    assert np.all(r0.residual_kinetic == 0) and np.all(r0.residual_potential == 0)
    np.testing.assert_array_equal(r0.total, r0.retained_total)


def test_residual_strain_energy_is_the_static_strain_energy_of_the_discarded_modes():
    """One patch, K = 0, well below the cut-off: the residual modes store the discarded modes' static strain
    energy under the patch moment, ``(1/4) gamma^2 R0 E|V|^2 / (1 + eta^2)`` with the closed-form (Parseval)
    ``R0 = A_p / D - sum_retained psi^2 / K`` (hysteretic stiffness ``K (1 + j eta)``); the correction is of
    order ``(f / f_cut)^2``."""
    g = GEOMS[0]
    f = np.array([15.0, 30.0, 60.0])
    r = coupled.frequency_response(PLATE, [g], R(2e3), f, Cp=CP, gamma=GAMMA, stiffness=0.0, f_cut=1000.0)
    b = modal_basis(PLATE, [g], 1000.0, residual=False)
    R0 = g.area / PLATE.D - np.sum(b.psi[:, 0] ** 2 / (b.mass * b.omega**2))
    static = 0.25 * GAMMA**2 * R0 * r.voltage_power[:, 0] / (1 + PLATE.eta**2)
    err = np.abs(r.residual_potential / static - 1)
    assert np.all(err < 3 * (f / 1000.0) ** 2)
    assert err[-1] > err[0]  # a dynamic correction, growing with frequency


@pytest.mark.slow
def test_residual_energy_is_what_explicit_modes_above_the_cut_off_carry():
    """The residual modes stand for the discarded ones: a dense solve with explicit modes up to F1 (no
    residual), forced on the same modes as the reduced model, puts an energy in its modes above the cut-off
    that grows towards the reduced model's residual energy as F1 grows (the edge-moment tail converges
    slowly, docs/coupled.md), and never exceeds it by more than rounding."""
    geoms = GEOMS[:2]
    f = np.array([70.0, 95.0])
    Cp, gamma, K = np.array([1.2e-7, 1.1e-7]), np.array([0.012, 0.015]), np.zeros(2)
    shunts = [R(3000.0), R(2000.0)]
    F0 = 400.0
    r = coupled.frequency_response(PLATE, geoms, shunts, f, Cp=Cp, gamma=gamma, stiffness=K, f_cut=F0)
    res = r.residual_kinetic + r.residual_potential
    Ysh = np.stack([s.admittance(f) for s in shunts], axis=1)
    errs = []
    for F1 in (1600.0, 3200.0, 6400.0):
        b = modal_basis(PLATE, geoms, F1, residual=False)
        low = b.omega <= 2 * np.pi * F0 * (1 + 1e-12)
        kin, pot = _dense_mode_energies(b, f, Cp, gamma, K, Ysh, np.flatnonzero(low))
        tail = (kin + pot)[:, ~low].sum(axis=1)
        errs.append(1 - tail / res)
    errs = np.array(errs)
    assert np.all(errs > 0) and np.all(np.diff(errs, axis=0) < 0)  # from below, monotonically
    assert np.all(errs[-1] < 0.3)
    # Richardson in 1/F1 from the last two: within 20 % of the residual energy
    assert np.all(np.abs(2 * errs[-1] - errs[-2]) < 0.2)


def test_frequency_domain_matches_the_state_space_transfer_function():
    """With the time-domain (viscous) damping, the frequency-domain Woodbury solution and the state-space
    model ``C (sI - A)^-1 B`` are two independent implementations of the same equations."""
    f = np.array([35.0, 90.0, 170.0, 260.0])
    shunt = (R(800.0) + C(2e-7)) | C(-0.9e-7)
    geoms = GEOMS[:2]
    kw = dict(Cp=CP, gamma=GAMMA, stiffness=200.0)
    r = coupled.frequency_response(PLATE, geoms, shunt, f, f_cut=300.0, damping="viscous", **kw)
    ss = coupled.coupled_state_space(PLATE, geoms, shunt, f_cut=300.0, **kw)
    npl = ss.basis.n_plate
    kin = []
    for fi in f:
        s = 2j * np.pi * fi
        H = ss.C @ np.linalg.solve(s * np.eye(ss.n_states) - ss.A, ss.B)
        kin.append(0.25 * (2 * np.pi * fi) ** 2 * ss.basis.mass * PLATE.area / 4 * np.sum(np.abs(H[:npl]) ** 2))
    np.testing.assert_allclose(r.kinetic, kin, rtol=1e-8)


def _wavenumber_integral_mobility(plate, g, f, n_theta=384):
    """Test oracle, independent of the paper's Eqs. (23)-(27) and of the mobility package's covariogram
    series: the wavenumber-domain form ``Y_L = j omega (1/4 pi^2) IntInt k^4 |chi(k)|^2 / (D_c k^4 - omega^2
    rho h) d^2k`` (``chi`` the Fourier transform of the patch indicator), written as the exact static part
    ``A_p / D_c`` plus a fast converging dynamic part (radial integral on a log grid fine enough for the loss
    factor; needs eta > 0)."""
    w = 2.0 * math.pi * np.asarray(f, float)
    Dc, mu = plate.D_complex, plate.mass_per_area
    kB = (w.max() ** 2 * mu / plate.D) ** 0.25
    kBmin = (w.min() ** 2 * mu / plate.D) ** 0.25
    du = min(plate.eta / 40.0, 0.005)
    k = np.exp(np.arange(math.log(1e-3 * kBmin), math.log(40.0 * kB), du))
    th, wt = np.polynomial.legendre.leggauss(n_theta)
    th = (th + 1.0) * math.pi / 4.0
    wt = wt * math.pi / 4.0
    kx = k[:, None] * np.cos(th)[None, :]
    ky = k[:, None] * np.sin(th)[None, :]
    chi2 = (g.area * np.sinc(kx * g.a / (2 * math.pi)) * np.sinc(ky * g.b / (2 * math.pi))) ** 2
    gk = 4.0 * chi2 @ wt  # the full circle from one quadrant (the indicator is even in kx and ky)
    wts = np.full(k.size, du)
    wts[0] = wts[-1] = du / 2
    dyn = (w[:, None] ** 2 * mu) / (Dc * (Dc * k[None, :] ** 4 - w[:, None] ** 2 * mu))  # radial k dk = k^2 du
    return 1j * w * (g.area / Dc + dyn @ (k**2 * gk * wts) / (4.0 * math.pi**2))


@pytest.mark.slow
def test_source_admittance_uses_the_mobility_package_checked_by_a_wavenumber_integral():
    # the source of the experiment's ideal shunts: Electromechanics on the mobility package's infinite plate
    f = np.array([30.0, 195.0, 700.0, 2000.0, 3000.0])
    Y_L = _wavenumber_integral_mobility(PLATE, GEOMS[0], f)
    K = 100.0
    expected = 2j * np.pi * f * CP + GAMMA**2 / (1.0 / Y_L + K / (2j * np.pi * f))
    Y_inf = line_moment_mobility_infinite(PLATE, GEOMS[0], f)
    np.testing.assert_allclose(Electromechanics(CP, GAMMA, K).source_admittance(f, Y_inf), expected, rtol=1e-6)
    # a patch with its own piezo data: the same quantity as the target module's
    from shuntcircuit.transducer import target

    em = PATCHES[0].electromechanics(PLATE)
    np.testing.assert_allclose(
        em.source_admittance(f, Y_inf), target.source_admittance(PLATE, PATCHES[0], f), rtol=1e-12
    )


def test_bad_inputs_name_the_parameter():
    with pytest.raises(ValueError, match="overlap"):
        modal_basis(PLATE, [GEOMS[0], PatchGeometry(0.31, 0.33, 0.05)], 500.0)
    with pytest.raises(ValueError, match="Cp"):
        coupled.coupled_state_space(PLATE, GEOMS[:1], None, Cp=-1e-7, gamma=GAMMA)
    with pytest.raises(ValueError, match="Cp must be given"):
        coupled.coupled_state_space(PLATE, GEOMS[:1], None, gamma=GAMMA)
    with pytest.raises(ValueError, match="one per patch"):
        coupled.coupled_state_space(PLATE, GEOMS[:2], [None, None, None], Cp=CP, gamma=GAMMA)
    with pytest.raises(ValueError, match="improper"):
        coupled.coupled_state_space(PLATE, GEOMS[:1], ([1.0, 0.0, 0.0], [1.0]), Cp=CP, gamma=GAMMA, f_cut=100.0)
    with pytest.raises(ValueError, match="zero"):
        coupled.coupled_state_space(PLATE, GEOMS[:1], C(-CP), Cp=CP, gamma=GAMMA, f_cut=100.0)
    with pytest.raises(ValueError, match="f_cut"):
        modal_basis(PLATE, GEOMS[:1], 1.0)


def test_loop_model_poles_with_decoupled_modes_match_the_dense_eigenvalues():
    """A patch centred on Lx/2 has every mode with even m decoupled (psi = 0); LoopModel solves without them
    and adds their bare poles: the result must be the eigenvalues of the whole state-space matrix."""
    geom = PatchGeometry(0.6, 0.33, 0.05)
    model = coupled.LoopModel(PLATE, [geom], CP, GAMMA, stiffness=300.0, f_cut=300.0)
    assert np.sum(np.abs(model.basis.psi[:, 0]) < 1e-12 * np.abs(model.basis.psi).max()) > 10
    for shunt, Cp in ((R(100.0) + C(-1.4e-7), CP), (C(-1.25e-7) | R(1e4), 1.1 * CP), (None, CP)):
        got = model.poles(shunt, Cp=Cp)
        A = coupled.coupled_state_space(PLATE, [geom], shunt, Cp=Cp, gamma=GAMMA, stiffness=300.0, f_cut=300.0).A
        ref = np.linalg.eigvals(A)
        assert got.size == ref.size
        scale = np.max(np.abs(ref))
        assert max(np.min(np.abs(ref - p)) for p in got) < 1e-10 * scale
        assert max(np.min(np.abs(got - p)) for p in ref) < 1e-10 * scale
        assert np.all(np.diff(got.real) <= 0)  # sorted by decreasing real part
