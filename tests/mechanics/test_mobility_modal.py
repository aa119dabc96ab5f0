"""Finite simply supported plate: shape functions, static residual, convergence, mass loading.

Expected values come from: direct numerical edge integration; Parseval (1-d, factorised); Richardson
extrapolation of the plain modal sum; the generalised eigenproblem of the mass-loaded plate (scipy); the
static solution derived by hand; the infinite plate (independent module) for a heavily damped plate.
"""

import dataclasses
import math

import numpy as np
import pytest
import scipy.integrate as si
import scipy.linalg as sl

from shuntcircuit.mechanics.mobility import modal as M
from shuntcircuit.mechanics.mobility.infinite import line_moment_mobility_infinite, point_force_mobility_infinite
from shuntcircuit.mechanics.modal_basis import mode_indices
from shuntcircuit.mechanics.plate import PatchGeometry, Plate

PLATE = Plate(Lx=1.2, Ly=1.0, h=1.5e-3, E=70e9, nu=0.33, rho=2700.0, eta=0.04)
P1 = PatchGeometry(x=0.3, y=0.33, a=0.05)
RECT = PatchGeometry(x=0.61, y=0.45, a=0.2, b=0.07)  # non-square: catches swapped a/b or x/y
BAND = np.geomspace(50.0, 3000.0, 400)


def _masses(seed, count=10, fraction=0.1, plate=PLATE):
    rng = np.random.default_rng(seed)
    total = fraction * plate.mass_per_area * plate.area
    return M.PointMasses(
        rng.uniform(0.02, plate.Lx - 0.02, count),
        rng.uniform(0.02, plate.Ly - 0.02, count),
        np.full(count, total / count),
    )


# ------------------------------------------------------------------------------------ shape functions


@pytest.mark.parametrize("patch", [P1, RECT])
@pytest.mark.parametrize("mn", [(1, 1), (2, 3), (7, 4), (17, 29), (40, 3)])
def test_shape_function_equals_edge_integral_of_normal_slope(patch, mn):
    m, n = mn
    al, be = m * math.pi / PLATE.Lx, n * math.pi / PLATE.Ly

    def dphidx(x, y):
        return al * math.cos(al * x) * math.sin(be * y)

    def dphidy(x, y):
        return be * math.sin(al * x) * math.cos(be * y)

    g = patch
    xg, wg = np.polynomial.legendre.leggauss(120)  # exact to rounding for these smooth edge integrands

    def edge(fun, lo, hi):
        u = lo + (hi - lo) * (xg + 1) / 2
        return (hi - lo) / 2 * sum(w * fun(t) for t, w in zip(u, wg, strict=True))

    right = edge(lambda y: dphidx(g.x2, y), g.y1, g.y2)
    left = -edge(lambda y: dphidx(g.x1, y), g.y1, g.y2)
    top = edge(lambda x: dphidy(x, g.y2), g.x1, g.x2)
    bottom = -edge(lambda x: dphidy(x, g.y1), g.x1, g.x2)
    expected = right + left + top + bottom
    got = M.line_moment_shape_functions(PLATE, g, np.array([m]), np.array([n]))[0]
    assert got == pytest.approx(expected, rel=1e-9, abs=1e-12)
    # paper's Eq. (35) as printed: same magnitude, opposite overall sign (a convention; squared in Y_L)
    cx = math.cos(al * g.x1) - math.cos(al * g.x2)
    cy = math.cos(be * g.y1) - math.cos(be * g.y2)
    eq35 = (n / m * PLATE.Lx / PLATE.Ly + m / n * PLATE.Ly / PLATE.Lx) * cx * cy
    assert got == pytest.approx(-eq35, rel=1e-12, abs=1e-14)


def test_patch_integral_against_2d_quadrature():
    m, n = np.array([3]), np.array([5])

    def phi(y, x):
        return math.sin(3 * math.pi * x / PLATE.Lx) * math.sin(5 * math.pi * y / PLATE.Ly)

    expected = si.dblquad(phi, RECT.x1, RECT.x2, RECT.y1, RECT.y2, epsabs=0, epsrel=1e-11)[0]
    assert M.patch_integrals(PLATE, RECT, m, n)[0] == pytest.approx(expected, rel=1e-9)


def test_mode_indices_are_exactly_the_modes_below_the_cutoff():
    f_cut = 800.0
    m, n = mode_indices(PLATE, f_cut)
    mm, nn = np.meshgrid(np.arange(1, 80), np.arange(1, 80), indexing="ij")
    fn = PLATE.natural_frequencies(mm, nn)
    assert m.size == int(np.sum(fn <= f_cut))
    assert np.all(PLATE.natural_frequencies(m, n) <= f_cut)
    assert len(set(zip(m.tolist(), n.tolist(), strict=True))) == m.size
    # asymptotic mode count n(omega) * omega (Eq. 1) within the usual boundary correction
    assert m.size == pytest.approx(PLATE.modal_density() * 2 * math.pi * f_cut, rel=0.1)


# ------------------------------------------------------------------------------------- static residual


@pytest.mark.slow
@pytest.mark.parametrize("patch", [P1, RECT])
def test_static_identity_by_one_dimensional_parseval(patch):
    # sum psi^2/K = (4/(D Lx Ly)) sum_m Ix_m^2 sum_n Iy_n^2; each 1-d sum is Parseval of an interval indicator
    N = 2_000_000
    k = np.arange(1, N + 1, dtype=float)

    def parseval(L, u1, u2):
        al = k * math.pi / L
        return 2.0 / L * np.sum(((np.cos(al * u1) - np.cos(al * u2)) / al) ** 2)

    sx = parseval(PLATE.Lx, patch.x1, patch.x2)
    sy = parseval(PLATE.Ly, patch.y1, patch.y2)
    assert sx == pytest.approx(patch.a, rel=1e-5)
    assert sy == pytest.approx(patch.b, rel=1e-5)
    assert sx * sy / PLATE.D == pytest.approx(M.static_line_moment_compliance(PLATE, patch), rel=2e-5)


def test_static_identity_by_extrapolated_modal_sum():
    # the code's own psi and K_mn summed over ~256 000 modes; the partial sums converge like 1/k_cut
    def partial(f_cut):
        m, n = mode_indices(PLATE, f_cut)
        psi = M.line_moment_shape_functions(PLATE, P1, m, n)
        return np.sum(
            psi**2
            / (PLATE.D * PLATE.Lx * PLATE.Ly * ((m * math.pi / PLATE.Lx) ** 2 + (n * math.pi / PLATE.Ly) ** 2) ** 2 / 4)
        )

    s1, s2 = partial(2.5e5), partial(1e6)  # k_cut ratio 2
    exact = P1.area / PLATE.D
    assert abs(s2 / exact - 1) > 5e-3  # the plain sum is still far off: the residual is needed
    assert 2 * s2 - s1 == pytest.approx(exact, rel=5e-4)


def test_static_limit_is_patch_area_over_complex_rigidity():
    # by hand: D Lap(w) = m chi with simply supported edges -> Theta/m = A_p / D(1 + j eta)
    f = np.array([1e-4, 1e-3])
    y = M.line_moment_mobility_finite(PLATE, RECT, f)
    expected = RECT.area / (PLATE.D * (1 + 1j * PLATE.eta))
    np.testing.assert_allclose(y / (2j * np.pi * f), expected, rtol=1e-7)


def test_static_ring_point_compliance_against_double_modal_sum():
    m, n = mode_indices(PLATE, 3e6)
    k2 = (m * math.pi / PLATE.Lx) ** 2 + (n * math.pi / PLATE.Ly) ** 2
    K = PLATE.D * PLATE.Lx * PLATE.Ly * k2**2 / 4
    psi = M.line_moment_shape_functions(PLATE, RECT, m, n)
    # outside, just outside an edge, inside, near a plate corner
    pts = [(0.2, 0.8), (RECT.x2 + 1e-3, RECT.y), (RECT.x, RECT.y + 0.01), (0.05, 0.96)]
    got = M.static_ring_point_compliance(PLATE, RECT, [p[0] for p in pts], [p[1] for p in pts])
    for (x, y), g in zip(pts, got, strict=True):
        brute = np.sum(psi * np.sin(m * np.pi * x / PLATE.Lx) * np.sin(n * np.pi * y / PLATE.Ly) / K)
        assert g == pytest.approx(brute, rel=2e-5)


@pytest.mark.slow
def test_static_point_compliance_against_double_modal_sum():
    m, n = mode_indices(PLATE, 4e6)
    k2 = (m * math.pi / PLATE.Lx) ** 2 + (n * math.pi / PLATE.Ly) ** 2
    K = PLATE.D * PLATE.Lx * PLATE.Ly * k2**2 / 4
    pairs = [(0.3, 0.33, 0.71, 0.2), (0.05, 0.95, 0.08, 0.9), (0.6, 0.5, 0.62, 0.51)]
    for x1, y1, x2, y2 in pairs:
        brute = np.sum(
            np.sin(m * np.pi * x1 / PLATE.Lx)
            * np.sin(n * np.pi * y1 / PLATE.Ly)
            * np.sin(m * np.pi * x2 / PLATE.Lx)
            * np.sin(n * np.pi * y2 / PLATE.Ly)
            / K
        )
        assert M.static_point_compliance(PLATE, x1, y1, x2, y2) == pytest.approx(brute, rel=1e-6)
    # drive point: the brute sum converges like 1/cut-off; compare with a 2-point Richardson estimate
    sel = K <= np.quantile(K, 0.25)
    phi2 = (np.sin(m * np.pi * 0.3 / PLATE.Lx) * np.sin(n * np.pi * 0.33 / PLATE.Ly)) ** 2
    s_full, s_quarter = np.sum(phi2 / K), np.sum(phi2[sel] / K[sel])
    k2_full, k2_q = np.sqrt(K.max()), np.sqrt(K[sel].max())  # ~ omega_cut
    rich = (s_full * k2_full - s_quarter * k2_q) / (k2_full - k2_q)
    assert M.static_point_compliance(PLATE, 0.3, 0.33) == pytest.approx(rich, rel=2e-5)
    # symmetry
    assert M.static_point_compliance(PLATE, 0.3, 0.33, 0.71, 0.2) == pytest.approx(
        M.static_point_compliance(PLATE, 0.71, 0.2, 0.3, 0.33), rel=1e-13
    )


# ----------------------------------------------------------------------------------------- convergence


@pytest.mark.parametrize("patch", [P1, RECT])
def test_truncation_error_below_1e3_over_the_band(patch):
    y = M.line_moment_mobility_finite(PLATE, patch, BAND)
    ref = M.line_moment_mobility_finite(PLATE, patch, BAND, cutoff_factor=10)
    assert np.max(np.abs(y - ref) / np.abs(ref)) < 1e-3
    # and the error decreases with the cut-off
    errs = [
        np.max(np.abs(M.line_moment_mobility_finite(PLATE, patch, BAND, cutoff_factor=c) - ref) / np.abs(ref))
        for c in (1.1, 1.25, 1.5)
    ]
    assert errs[0] > errs[1] > errs[2]


def test_residual_sum_agrees_with_extrapolated_plain_sum():
    # independent of the residual: the plain sum (Eqs. 30-33) at two huge cut-offs, Richardson in 1/k_cut
    f = np.array([120.0, 700.0, 2900.0])
    y = M.line_moment_mobility_finite(PLATE, P1, f)
    p1 = M.line_moment_mobility_finite(PLATE, P1, f, f_cut=2.5e5, residual=False)
    p2 = M.line_moment_mobility_finite(PLATE, P1, f, f_cut=1e6, residual=False)
    assert np.all(np.abs(p2 - y) / np.abs(y) > 5e-3)
    np.testing.assert_allclose(2 * p2 - p1, y, rtol=3e-4)


@pytest.mark.slow
def test_mass_loaded_truncation_error_below_1e3():
    # random masses, one of them 1 mm outside the patch edge (the slowest case for the cross terms)
    base = _masses(3)
    masses = M.PointMasses(np.r_[base.x, P1.x2 + 1e-3], np.r_[base.y, P1.y], np.r_[base.m, base.m[0]])
    f = BAND[::4]
    y = M.line_moment_mobility_finite(PLATE, P1, f, masses=masses)
    ref = M.line_moment_mobility_finite(PLATE, P1, f, masses=masses, cutoff_factor=6)
    assert np.max(np.abs(y - ref) / np.abs(ref)) < 1e-3
    yp = M.point_force_mobility_finite(PLATE, 0.5, 0.4, f, masses=masses)
    refp = M.point_force_mobility_finite(PLATE, 0.5, 0.4, f, masses=masses, cutoff_factor=6)
    assert np.max(np.abs(yp - refp) / np.abs(refp)) < 1e-3


def test_point_force_truncation_error_below_1e3():
    y = M.point_force_mobility_finite(PLATE, 0.5, 0.4, BAND)
    ref = M.point_force_mobility_finite(PLATE, 0.5, 0.4, BAND, cutoff_factor=10)
    assert np.max(np.abs(y - ref) / np.abs(ref)) < 1e-3


# ------------------------------------------------------------------------------------------ mass loading


def test_woodbury_equals_generalised_eigenproblem():
    # modal reanalysis the textbook way: K v = lambda (M0 + sum m_i phi phi^T) v in the same basis
    masses = _masses(7, count=6, fraction=0.3)
    f_cut = 1500.0
    f = np.geomspace(20, 900, 60)
    y_w = M.line_moment_mobility_finite(PLATE, RECT, f, masses=masses, f_cut=f_cut, residual=False)
    yp_w = M.point_force_mobility_finite(PLATE, 0.4, 0.6, f, masses=masses, f_cut=f_cut, residual=False)
    m, n = mode_indices(PLATE, f_cut)
    mmod = PLATE.mass_per_area * PLATE.Lx * PLATE.Ly / 4
    K = np.diag(mmod * (2 * np.pi * PLATE.natural_frequencies(m, n)) ** 2)
    Phi = np.sin(np.outer(masses.x, m) * np.pi / PLATE.Lx) * np.sin(np.outer(masses.y, n) * np.pi / PLATE.Ly)
    Mmat = mmod * np.eye(m.size) + Phi.T @ np.diag(masses.m) @ Phi
    lam, V = sl.eigh(K, Mmat)
    w = 2 * np.pi * f[:, None]
    for drive, got in (
        (M.line_moment_shape_functions(PLATE, RECT, m, n), y_w),
        (np.sin(m * np.pi * 0.4 / PLATE.Lx) * np.sin(n * np.pi * 0.6 / PLATE.Ly), yp_w),
    ):
        q = V.T @ drive
        expected = 1j * w[:, 0] * np.sum(q**2 / (lam * (1 + 1j * PLATE.eta) - w**2), axis=1)
        np.testing.assert_allclose(got, expected, rtol=1e-9)


def test_vanishing_masses_change_nothing_and_a_mass_at_the_drive_point_adds_its_impedance():
    f = BAND[::8]
    tiny = M.PointMasses([0.4, 0.8], [0.3, 0.7], [1e-12, 1e-12])
    np.testing.assert_allclose(
        M.line_moment_mobility_finite(PLATE, P1, f, masses=tiny, cutoff_factor=2.0),
        M.line_moment_mobility_finite(PLATE, P1, f, cutoff_factor=2.0),
        rtol=1e-9,
    )
    # a mass at the drive point: Y = 1 / (1/Y_bare + j omega m)  (exact, same basis and residual)
    x0, y0, mass = 0.5, 0.4, 0.3
    yb = M.point_force_mobility_finite(PLATE, x0, y0, f, cutoff_factor=2.0)
    ym = M.point_force_mobility_finite(PLATE, x0, y0, f, masses=M.PointMasses([x0], [y0], [mass]), cutoff_factor=2.0)
    np.testing.assert_allclose(ym, 1.0 / (1.0 / yb + 2j * np.pi * f * mass), rtol=1e-9)


# ------------------------------------------------------------------------------ physics and limit checks


def test_real_part_positive():
    for patch in (P1, RECT):
        for eta in (0.001, 0.04, 0.3):
            plate = dataclasses.replace(PLATE, eta=eta)
            y = M.line_moment_mobility_finite(plate, patch, BAND)
            assert np.all(y.real > 0)
            y = M.line_moment_mobility_finite(plate, patch, BAND, masses=_masses(11))
            assert np.all(y.real > 0)
    assert np.all(M.point_force_mobility_finite(PLATE, 0.5, 0.4, BAND).real > 0)


def test_heavily_damped_single_plate_matches_infinite_plate():
    # eta = 0.3: waves reflected by the edges are attenuated by ~exp(-4) over 0.6 m at 500 Hz, so one finite
    # plate already equals the infinite one (independent module: wavenumber/Bessel formulation).
    plate = dataclasses.replace(PLATE, eta=0.3)
    g = PatchGeometry(x=0.5, y=0.45, a=0.05)
    f = np.geomspace(500, 3000, 30)
    y = M.line_moment_mobility_finite(plate, g, f)
    np.testing.assert_allclose(y, line_moment_mobility_infinite(plate, g, f), rtol=1e-2)
    yf = M.point_force_mobility_finite(plate, 0.5, 0.45, f)
    np.testing.assert_allclose(yf, point_force_mobility_infinite(plate, damped=True), rtol=2.5e-2)


def test_mirror_symmetry_of_the_simply_supported_plate():
    f = BAND[::10]
    mirrored = PatchGeometry(x=PLATE.Lx - RECT.x, y=PLATE.Ly - RECT.y, a=RECT.a, b=RECT.b)
    np.testing.assert_allclose(
        M.line_moment_mobility_finite(PLATE, mirrored, f), M.line_moment_mobility_finite(PLATE, RECT, f), rtol=1e-10
    )


def test_vectorised_over_frequency_shapes():
    y2d = M.line_moment_mobility_finite(PLATE, P1, BAND[:12].reshape(3, 4))
    assert y2d.shape == (3, 4)
    np.testing.assert_allclose(y2d.ravel(), M.line_moment_mobility_finite(PLATE, P1, BAND[:12]), rtol=1e-13)
    assert M.line_moment_mobility_finite(PLATE, P1, 1000.0).shape == ()


# ------------------------------------------------------------------------------------------- bad input


def test_bad_input_errors():
    with pytest.raises(ValueError, match="patch must lie inside the plate"):
        M.line_moment_mobility_finite(PLATE, PatchGeometry(x=1.19, y=0.5, a=0.05), BAND)
    with pytest.raises(ValueError, match="f must be > 0"):
        M.line_moment_mobility_finite(PLATE, P1, [100.0, -1.0])
    with pytest.raises(ValueError, match="f_cut must be > 0"):
        M.line_moment_mobility_finite(PLATE, P1, BAND, f_cut=0.0)
    with pytest.raises(ValueError, match="cutoff_factor must be > 0"):
        M.line_moment_mobility_finite(PLATE, P1, BAND, cutoff_factor=-2)
    with pytest.raises(ValueError, match="modal cut-off must exceed the highest frequency"):
        M.line_moment_mobility_finite(PLATE, P1, BAND, f_cut=2000.0)
    with pytest.raises(ValueError, match="modal cut-off must exceed the highest frequency"):
        M.point_force_mobility_finite(PLATE, 0.5, 0.5, BAND, cutoff_factor=0.9)
    # without the residual any cut-off is allowed (the plain sum of the print)
    assert np.all(np.isfinite(M.line_moment_mobility_finite(PLATE, P1, BAND, f_cut=2000.0, residual=False)))
    with pytest.raises(ValueError, match="masses must lie inside the plate"):
        off = M.PointMasses([0.5, 1.3], [0.5, 0.5], [0.1, 0.1])
        M.line_moment_mobility_finite(PLATE, P1, BAND, masses=off)
    with pytest.raises(TypeError, match="masses must be a PointMasses"):
        M.line_moment_mobility_finite(PLATE, P1, BAND, masses=[0.1])
    with pytest.raises(ValueError, match="PointMasses.m must be > 0 kg"):
        M.PointMasses([0.5], [0.5], [0.0])
    with pytest.raises(ValueError, match="same length"):
        M.PointMasses([0.5, 0.6], [0.5], [0.1])
    with pytest.raises(ValueError, match="drive point must lie inside the plate"):
        M.point_force_mobility_finite(PLATE, 0.0, 0.5, BAND)
