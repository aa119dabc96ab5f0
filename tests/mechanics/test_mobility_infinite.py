"""Infinite-plate mobilities: Green's function, Eq. (23), Eqs. (24)-(27).

Every expected value comes from an independent route: mpmath differentiation of the Green's function, a
brute-force edge double integral of the point-moment kernel (written here from scipy/DLMF, not from the module),
the static plate solution, the infinite straight line moment (beam theory), and the radiated-power argument.
"""

import math

import mpmath as mp
import numpy as np
import pytest
from scipy import special as sp

from shuntcircuit.mechanics.mobility import infinite as inf
from shuntcircuit.mechanics.mobility import line_moment_mobility_infinite, point_force_mobility_infinite
from shuntcircuit.mechanics.plate import PatchGeometry, Plate

E, NU, RHO, H = 70e9, 0.33, 2700.0, 1.5e-3


@pytest.fixture(scope="module")
def plate():
    return Plate(Lx=1.2, Ly=1.0, h=H, E=E, nu=NU, rho=RHO, eta=0.04)


@pytest.fixture(scope="module")
def patch():
    return PatchGeometry(x=0.3, y=0.33, a=0.05)


def line_moment_compliance_static_infinite(plate, patch, damped=True):
    """Reference route for the static limit: the static plate solution's ``Theta / m = A_p / D``, m/N."""
    return patch.area / (plate.D_complex if damped else plate.D)


def line_moment_mobility_straight_infinite(plate, f, damped=True):
    """Reference route for the high-frequency limit: the infinite straight line moment (beam theory),
    ``omega (1 + j) / (4 k D)`` per unit length, 1/(N s)."""
    k = plate.wavenumber(f, damped=damped)
    return 2 * np.pi * f * (1 + 1j) / (4.0 * k * (plate.D_complex if damped else plate.D))


def _D(damped=False, eta=0.04):
    D = E * H**3 / (12 * (1 - NU**2))
    return D * (1 + 1j * eta) if damped else D


def _k(f, damped=False, eta=0.04):
    """Bending wavenumber from k^4 = omega^2 rho h / D, root with Re > 0 and Im <= 0 (outgoing, decaying)."""
    k4 = (2 * np.pi * f) ** 2 * RHO * H / _D(damped, eta)
    roots = [k4**0.25 * 1j**n for n in range(4)]
    return complex(next(r for r in roots if r.real > 0 and r.imag <= 1e-30 * abs(r)))


# ------------------------------------------------------------------------------------------------------
# independent kernel for the brute-force edge integral (DLMF series near 0, scipy elsewhere)
# ------------------------------------------------------------------------------------------------------


def _q1_over_z(z):
    """(H1^(2)(z) - (2j/pi) K1(z)) / z. For |z| < 0.5 the 1/z parts of Y1 (DLMF 10.8.1) and K1 (10.31.1)
    are cancelled by hand: Y1 + (2/pi) K1 = (2/pi) log(z/2)(J1 + I1)
    - (1/pi)(z/2) sum_k (psi(k+1) + psi(k+2)) ((-1)^k + 1) (z^2/4)^k / (k! (k+1)!)."""
    z = np.asarray(z, complex)
    out = np.empty(z.shape, complex)
    big = np.abs(z) >= 0.5
    zb = z[big]
    out[big] = (sp.hankel2(1, zb) - 2j / np.pi * sp.kv(1, zb)) / zb
    zs = z[~big]
    s = np.zeros(zs.shape, complex)
    for kk in range(0, 14, 2):
        s += (
            (sp.digamma(kk + 1) + sp.digamma(kk + 2))
            * 2
            * (zs**2 / 4) ** kk
            / (math.factorial(kk) * math.factorial(kk + 1))
        )
    y1k1 = 2 / np.pi * np.log(zs / 2) * (sp.jv(1, zs) + sp.iv(1, zs)) - (zs / 2) * s / np.pi
    out[~big] = (sp.jv(1, zs) - 1j * y1k1) / zs
    return out


def _rotation(D, k, Rx, Ry, nx, ny, mx, my):
    """Slope along n at the receiver per unit moment with arm m at the source; R = receiver - source.

    (n.grad_r)(m.grad_s) G(|r-s|) = -[g'' (e.m)(e.n) + (g'/R)(m.n - (e.m)(e.n))] with g = c F(kR),
    c = -j/(8 k^2 D): g'' = -c k^2 (H0 + (2j/pi) K0 - Q1/z), g'/R = -c k^2 Q1/z.
    """
    R = np.hypot(Rx, Ry)
    ex, ey = Rx / R, Ry / R
    cm = ex * mx + ey * my
    cn = ex * nx + ey * ny
    z = k * R
    q1z = _q1_over_z(z)
    p2 = sp.hankel2(0, z) + 2j / np.pi * sp.kv(0, z) - q1z
    return -1j / (8 * D) * (p2 * cm * cn + q1z * (mx * nx + my * ny - cm * cn))


def _static_rotation(D, Rx, Ry, nx, ny, mx, my):
    """Same with the static Green's function r^2 log r / (8 pi D)."""
    R = np.hypot(Rx, Ry)
    ex, ey = Rx / R, Ry / R
    cm = ex * mx + ey * my
    cn = ex * nx + ey * ny
    g1r = (2 * np.log(R) + 1) / (8 * np.pi * D)
    g2 = (2 * np.log(R) + 3) / (8 * np.pi * D)
    return -(g2 * cm * cn + g1r * (mx * nx + my * ny - cm * cn))


def _graded(n, L, p):
    x, w = np.polynomial.legendre.leggauss(n)
    x = 0.5 * (x + 1)
    w = 0.5 * w
    return L * x**p, L * p * x ** (p - 1) * w


def _edges(g):
    c = [(g.x1, g.y1), (g.x2, g.y1), (g.x2, g.y2), (g.x1, g.y2)]  # counter-clockwise
    out = []
    for i in range(4):
        p0, p1 = np.array(c[i]), np.array(c[(i + 1) % 4])
        L = float(np.hypot(*(p1 - p0)))
        t = (p1 - p0) / L
        out.append((p0, p1, L, t, np.array([t[1], -t[0]])))  # right-hand normal = outward
    return out


def edge_double_integral(g, kernel, n=48):
    """Theta/m = sum over the 16 (source edge, receiver edge) pairs of int int kernel ds dt, brute force.

    Same edge: log singularity on s = t, nodes graded as sigma^4 toward it (and t^3 toward the edge ends).
    Adjacent edges: nodes graded as s^3, t^3 toward the shared corner. Opposite edges: plain Gauss-Legendre.
    ``kernel(Rx, Ry, nx, ny, mx, my)`` with R = receiver - source computed from parameters (no cancellation).
    """
    E_ = _edges(g)
    tot = 0j
    for i, (a0, a1, La, ta, na) in enumerate(E_):
        for j, (b0, b1, Lb, tb, nb) in enumerate(E_):
            if i == j:
                th, wh = _graded(n, La / 2, 3)
                t = np.concatenate([th, La - th])[:, None]
                wt = np.concatenate([wh, wh])[:, None]
                u, wu = _graded(n, 1.0, 4)
                for side in (-1, 1):
                    span = t if side < 0 else (La - t)
                    dts = -side * span * u[None, :]  # t - s
                    kern = kernel(dts * ta[0], dts * ta[1], nb[0], nb[1], na[0], na[1])
                    tot += np.sum(kern * span * wu[None, :] * wt)
                continue
            shared = [p for p in (a0, a1) if any(np.allclose(p, q) for q in (b0, b1))]
            if shared:
                cpt = shared[0]
                da = ta if np.allclose(cpt, a0) else -ta
                db = tb if np.allclose(cpt, b0) else -tb
                s, ws = _graded(n, La, 3)
                t, wt = _graded(n, Lb, 3)
                Rx = t[:, None] * db[0] - s[None, :] * da[0]
                Ry = t[:, None] * db[1] - s[None, :] * da[1]
            else:
                s, ws = _graded(n, La, 1)
                t, wt = _graded(n, Lb, 1)
                Rx = (b0[0] - a0[0]) + t[:, None] * tb[0] - s[None, :] * ta[0]
                Ry = (b0[1] - a0[1]) + t[:, None] * tb[1] - s[None, :] * ta[1]
            tot += np.sum(kernel(Rx, Ry, nb[0], nb[1], na[0], na[1]) * wt[:, None] * ws[None, :])
    return tot


def brute_YL(g, f, damped=True, eta=0.04, n=48):
    D, k = _D(damped, eta), _k(f, damped, eta)
    theta = edge_double_integral(g, lambda *a: _rotation(D, k, *a), n=n)
    return 1j * 2 * np.pi * f * theta


# ------------------------------------------------------------------------------------------------------
# point force
# ------------------------------------------------------------------------------------------------------


def test_point_force_mobility_value(plate):
    D = E * H**3 / (12 * (1 - NU**2))
    assert point_force_mobility_infinite(plate) == pytest.approx(1 / (8 * math.sqrt(D * RHO * H)), rel=1e-14)
    yd = point_force_mobility_infinite(plate, damped=True)
    assert yd == pytest.approx(1 / (8 * np.sqrt(D * (1 + 0.04j) * RHO * H)), rel=1e-14)


@pytest.mark.parametrize("damped", [False, True])
def test_green_function_r0_limit_is_point_mobility(plate, damped):
    f = np.array([50.0, 700.0, 3000.0])
    y0 = 1 / (8 * np.sqrt(_D(damped) * RHO * H))
    for r in (0.0, 1e-9):
        G = inf.point_force_green_infinite(plate, f, r, damped=damped)
        np.testing.assert_allclose(1j * 2 * np.pi * f * G, y0, rtol=1e-7)


def _G_mp(r, f, damped):
    k = mp.mpc(_k(f, damped))
    D = mp.mpc(_D(damped))
    z = k * r
    return -1j / (8 * k**2 * D) * (mp.hankel2(0, z) - 2j / mp.pi * mp.besselk(0, z))


@pytest.mark.parametrize("damped", [False, True])
def test_green_function_matches_mpmath(plate, damped):
    f = 800.0
    k = abs(_k(f, damped))
    r = np.array([1e-6, 0.2, 1.0, 1.49, 1.51, 4.0, 30.0]) / k  # both sides of the series switch
    got = inf.point_force_green_infinite(plate, f, r, damped=damped)
    with mp.workdps(30):
        ref = np.array([complex(_G_mp(mp.mpf(x), f, damped)) for x in r])
    np.testing.assert_allclose(got, ref, rtol=1e-12)


@pytest.mark.slow
def test_green_function_solves_plate_equation():
    """(lap^2 - k^4) G = 0 away from the source, and the source strength D * flux(grad lap G) -> 1."""
    f = 500.0
    with mp.workdps(32):
        k = mp.mpc(_k(f, True))
        D = mp.mpc(_D(True))

        def G(r):
            return _G_mp(r, f, True)

        for kr in (0.3, 5.0):
            r = mp.mpf(kr) / abs(k)
            d1, d2, d3, d4 = (mp.diff(G, r, n) for n in (1, 2, 3, 4))
            bilap = d4 + 2 * d3 / r - d2 / r**2 + d1 / r**3
            assert abs(bilap - k**4 * G(r)) < 1e-15 * abs(k**4 * G(r))
        # shear-force flux through a small circle: 2 pi r D d/dr(lap G) = 1 + O((k r)^2 log)
        r = mp.mpf("1e-5") / abs(k)
        d1, d2, d3 = (mp.diff(G, r, n) for n in (1, 2, 3))
        flux = 2 * mp.pi * r * D * (d3 + d2 / r - d1 / r**2)
        assert abs(flux - 1) < 1e-8


def test_green_function_is_outgoing(plate):
    f = 2000.0
    k = _k(f, False).real
    r = 50.0 / k
    dr = 0.1 / k
    G1, G2 = inf.point_force_green_infinite(plate, f, [r, r + dr], damped=False)
    # far field ~ exp(-j k r) / sqrt(k r) for exp(j omega t)
    expected = np.exp(-1j * k * dr) * math.sqrt(r / (r + dr))
    assert abs(G2 / G1 - expected) < 1e-3


# ------------------------------------------------------------------------------------------------------
# Eq. (23)
# ------------------------------------------------------------------------------------------------------


def _rotation_by_differentiation(f, r, alpha, beta, beta_p, damped):
    """d^2/ds dt of G(|receiver + t e_r - (source + s e_s)|) with mpmath (independent of Eq. 23).

    Moment vector at angle beta -> arm e_s = (-sin beta, cos beta); rotation axis beta_p -> slope along
    e_r = (-sin beta_p, cos beta_p) (Eq. 34)."""
    with mp.workdps(30):
        rx, ry = mp.mpf(r) * mp.cos(alpha), mp.mpf(r) * mp.sin(alpha)
        es = (-mp.sin(beta), mp.cos(beta))
        er = (-mp.sin(beta_p), mp.cos(beta_p))

        def phi(s, t):
            dx = rx + t * er[0] - s * es[0]
            dy = ry + t * er[1] - s * es[1]
            return _G_mp(mp.sqrt(dx**2 + dy**2), f, damped)

        return complex(mp.diff(phi, (0, 0), (1, 1)))


EQ23_POINTS = [
    (0.05, 0.0, 0.3, 0.3),
    (0.4, 1.0, 0.2, -0.7),
    (1.3, 2.5, 1.0, 1.0),
    (3.0, -0.8, 0.0, 1.5708),
    (9.0, 0.6, 2.0, 0.1),
]


@pytest.mark.slow
@pytest.mark.parametrize("damped", [False, True])
@pytest.mark.parametrize("kr,alpha,beta,beta_p", EQ23_POINTS)
def test_eq23_matches_differentiated_green_function(plate, damped, kr, alpha, beta, beta_p):
    f = 1000.0
    r = kr / abs(_k(f, damped))
    got = inf.point_moment_rotation_infinite(plate, f, r, alpha, beta, beta_p, damped=damped)
    ref = _rotation_by_differentiation(f, r, alpha, beta, beta_p, damped)
    assert abs(got - ref) < 1e-9 * abs(ref)


@pytest.mark.slow
def test_eq23_as_printed_disagrees(plate):
    """The print has H0 - j(2/pi)K0 in the sin-sin bracket; the derivative of the Green's function gives +."""
    f, kr, alpha, beta, beta_p = 1000.0, 0.8, 1.0, 0.2, -0.7
    D = _D(False)
    r = kr / _k(f, False).real
    z = kr
    q1 = sp.hankel2(1, z) - 2j / np.pi * sp.kv(1, z)
    printed = (
        (1 / (1j * 2 * np.pi * f))
        * (2 * np.pi * f)
        / (8 * D)
        * (
            np.sin(alpha - beta_p) * np.sin(alpha - beta) * ((sp.hankel2(0, z) - 2j / np.pi * sp.kv(0, z)) - q1 / z)
            + np.cos(alpha - beta_p) * np.cos(alpha - beta) * q1 / z
        )
    )
    ref = _rotation_by_differentiation(f, r, alpha, beta, beta_p, False)
    got = inf.point_moment_rotation_infinite(plate, f, r, alpha, beta, beta_p, damped=False)
    assert abs(got - ref) < 1e-9 * abs(ref)
    assert abs(printed - ref) > 0.1 * abs(ref)


def test_point_moment_real_part_limit(plate):
    """Re of the point-moment mobility of an infinite plate is omega/(16 D) (Cremer-Heckl-Petersson)."""
    f = np.array([100.0, 2500.0])
    for alpha in (0.0, 0.7):
        th = inf.point_moment_rotation_infinite(plate, f, 1e-7, alpha, 0.4, 0.4, damped=False)
        np.testing.assert_allclose((1j * 2 * np.pi * f * th).real, 2 * np.pi * f / (16 * _D()), rtol=1e-6)
    assert np.all(np.isinf(inf.point_moment_rotation_infinite(plate, 100.0, 0.0, 0.0, 0.4, 0.4)))


# ------------------------------------------------------------------------------------------------------
# Y_L, Eq. (27)
# ------------------------------------------------------------------------------------------------------


def test_brute_force_kernel_series_matches_mpmath():
    with mp.workdps(25):
        for z in (1e-7 * (1 - 0.01j), 0.01, 0.3 - 0.003j, 0.49, 0.8):
            zz = mp.mpc(z)
            ref = complex((mp.hankel2(1, zz) - 2j / mp.pi * mp.besselk(1, zz)) / zz)
            assert abs(_q1_over_z(np.array([z]))[0] / ref - 1) < 1e-13


@pytest.mark.slow
def test_brute_force_converges():
    g = PatchGeometry(x=0.3, y=0.33, a=0.05, b=0.08)
    y1, y2 = brute_YL(g, 1500.0, n=32), brute_YL(g, 1500.0, n=56)
    assert abs(y1 / y2 - 1) < 1e-8


@pytest.mark.slow
@pytest.mark.parametrize(
    "a,b,f,damped",
    [
        (0.05, 0.05, 120.0, True),
        (0.05, 0.05, 3000.0, True),
        (0.05, 0.09, 900.0, True),
        (0.05, 0.05, 1000.0, False),
        (0.1, 0.1, 6000.0, True),
    ],  # last one: |k| d ~ 18, the fixed-node quadrature branch
)
def test_line_moment_mobility_matches_edge_double_integral(plate, a, b, f, damped):
    g = PatchGeometry(x=0.3, y=0.33, a=a, b=b)
    got = line_moment_mobility_infinite(plate, g, f, damped=damped)
    ref = brute_YL(g, f, damped=damped)
    assert abs(got / ref - 1) < 1e-8


def test_static_limit_by_static_edge_integral(patch):
    """Theta/m -> A_p/D: brute-force edge integral with the static Green's function r^2 log r/(8 pi D)."""
    D = _D()
    theta = edge_double_integral(patch, lambda *a: _static_rotation(D, *a), n=48)
    assert theta.real == pytest.approx(patch.area / D, rel=1e-9)


@pytest.mark.parametrize("damped", [False, True])
def test_low_frequency_limit(plate, patch, damped):
    f = np.array([1e-4, 1e-3])
    Y = line_moment_mobility_infinite(plate, patch, f, damped=damped)
    comp = Y / (1j * 2 * np.pi * f)
    static = patch.area / _D(damped)
    np.testing.assert_allclose(comp, static, rtol=2e-6)
    # the departure is dynamic, ~ k^2 ~ f: ten times f -> ten times the departure
    dev = np.abs(comp / static - 1)
    assert dev[1] / dev[0] == pytest.approx(10.0, rel=0.05)
    assert line_moment_compliance_static_infinite(plate, patch, damped) == pytest.approx(static, rel=1e-14)


def test_high_frequency_limit_straight_line():
    """Damped, |k| a >> 1: the edges decouple and Y_L -> P * omega (1 + j) / (4 k D) (infinite line moment)."""
    eta = 0.3
    pl = Plate(Lx=1.2, Ly=1.0, h=H, E=E, nu=NU, rho=RHO, eta=eta)
    g = PatchGeometry(x=0.3, y=0.33, a=0.1)
    ka = 300.0
    f = float(np.sqrt((ka / g.a) ** 4 * _D() / (RHO * H)) / (2 * np.pi))
    k, D = _k(f, True, eta), _D(True, eta)
    beam = 2 * np.pi * f * (1 + 1j) / (4 * k * D)  # infinite beam of width 1, moment mobility
    got = line_moment_mobility_infinite(pl, g, f, normalise="perimeter")
    # opposite-edge coupling ~ exp(-eta k a / 4) ~ 2e-10; the corner terms vanish (docs)
    assert abs(got / beam - 1) < 1e-7
    assert abs(line_moment_mobility_straight_infinite(pl, f) / beam - 1) < 1e-13


def test_straight_line_moment_is_integral_of_point_kernel(plate):
    """Ljunggren's route: the infinite line value is the point-moment rotation integrated along the line."""
    f = 2000.0
    pl = Plate(Lx=1.2, Ly=1.0, h=H, E=E, nu=NU, rho=RHO, eta=0.2)
    k = _k(f, True, 0.2)
    L = 400 / abs(k)  # long: the damped kernel has decayed by exp(-200 * 0.05)
    ye = inf.effective_point_moment_mobility_infinite(pl, f, (0.0, 0.0), (-L, 0.0), (L, 0.0), n_quad=400)
    beam = 2 * np.pi * f * (1 + 1j) / (4 * k * _D(True, 0.2))
    assert abs(ye / beam - 1) < 1e-6


@pytest.mark.slow
def test_paper_route_eq26_eq27(plate):
    """Eq. (27) as the paper builds it: effective point-moment mobility (Eq. 26) integrated along the edges."""
    g = PatchGeometry(x=0.3, y=0.33, a=0.05, b=0.07)
    f = np.array([200.0, 3000.0])
    c = [(g.x1, g.y1), (g.x2, g.y1), (g.x2, g.y2), (g.x1, g.y2)]
    x, w = np.polynomial.legendre.leggauss(16)
    x, w = 0.5 * (x + 1), 0.5 * w
    total = 0
    for j in range(4):
        b0, b1 = np.array(c[j]), np.array(c[(j + 1) % 4])
        L = float(np.hypot(*(b1 - b0)))
        t = (b1 - b0) / L
        normal = math.atan2(-t[0], t[1])
        for lo, hi in ((0.0, L / 2), (L, L / 2)):
            for si, wi in zip(lo + (hi - lo) * x**2, abs(hi - lo) * 2 * x * w, strict=True):
                p = b0 + si * t
                for i in range(4):
                    total = total + wi * inf.effective_point_moment_mobility_infinite(
                        plate, f, p, c[i], c[(i + 1) % 4], response_angle=normal, n_quad=32
                    )
    np.testing.assert_allclose(total, line_moment_mobility_infinite(plate, g, f), rtol=1e-8)


def test_tiny_patch_radiated_power_limit(plate):
    """ka -> 0: Re Y_L -> A^2 k^4 Re(Y_F) (the ring is the point load m A lap(delta); Re G = -J0/(8 k^2 D))."""
    g = PatchGeometry(x=0.3, y=0.33, a=0.002)
    f = np.array([100.0, 1000.0])
    k = np.array([_k(x) for x in f]).real
    Y = line_moment_mobility_infinite(plate, g, f, damped=False)
    yf = 1 / (8 * math.sqrt(_D() * RHO * H))
    np.testing.assert_allclose(Y.real, g.area**2 * k**4 * yf, rtol=1e-3)


@pytest.mark.slow
@pytest.mark.parametrize("damped", [False, True])
def test_real_part_positive(damped):
    pl = Plate(Lx=5.0, Ly=5.0, h=H, E=E, nu=NU, rho=RHO, eta=0.04)
    f = np.geomspace(1.0, 2e5, 300)
    for a, b in ((0.05, 0.05), (0.02, 0.2), (0.3, 0.1)):
        Y = line_moment_mobility_infinite(pl, PatchGeometry(x=2.5, y=2.5, a=a, b=b), f, damped=damped)
        assert np.all(Y.real > 0)
        assert np.all(np.isfinite(Y))


def test_series_and_quadrature_branches_agree():
    for a, b in ((0.05, 0.05), (0.04, 0.09)):
        d = math.hypot(a, b)
        k = np.array([11.0, 12.0, 13.0]) / d * (1 - 0.01j)
        s = inf._patch_F_integral_series(k * d, a, b)
        q = inf._patch_F_integral_quadrature(k, a, b)
        np.testing.assert_allclose(s, q, rtol=1e-9)


def test_distance_moments_closed_form():
    """mu_n = int C(u) |u|^{2n} du by the binomial expansion of (ux^2 + uy^2)^n."""
    for a, b in ((0.05, 0.05), (0.03, 0.08)):
        d = math.hypot(a, b)
        mu, _ = inf._distance_moments(a, b, 25)

        def one(L, p):  # int_{-L}^{L} (L - |x|) x^p dx
            return 2 * L ** (p + 2) / ((p + 1) * (p + 2))

        for n in (0, 1, 3, 10, 24):
            ref = sum(math.comb(n, j) * one(a, 2 * j) * one(b, 2 * (n - j)) for j in range(n + 1)) / d ** (2 * n)
            assert mu[n] == pytest.approx(ref, rel=1e-12)


def test_vectorised_shapes_and_normalisations(plate, patch):
    f = np.linspace(50, 3000, 400)
    Y = line_moment_mobility_infinite(plate, patch, f)
    assert Y.shape == (400,) and Y.dtype == complex
    f2 = f.reshape(20, 20)
    np.testing.assert_array_equal(line_moment_mobility_infinite(plate, patch, f2), Y.reshape(20, 20))
    y0 = line_moment_mobility_infinite(plate, patch, 700.0)
    assert y0.shape == ()
    assert y0 == pytest.approx(line_moment_mobility_infinite(plate, patch, [700.0])[0], rel=1e-15)
    P = patch.perimeter
    np.testing.assert_allclose(line_moment_mobility_infinite(plate, patch, f, normalise="perimeter"), Y / P)
    np.testing.assert_allclose(line_moment_mobility_infinite(plate, patch, f, normalise="perimeter2"), Y / P**2)


def test_accepts_object_with_geometry(plate, patch):
    class Piezo:
        geometry = patch

    np.testing.assert_array_equal(
        line_moment_mobility_infinite(plate, Piezo(), [100.0, 200.0]),
        line_moment_mobility_infinite(plate, patch, [100.0, 200.0]),
    )


def test_bad_inputs(plate, patch):
    with pytest.raises(ValueError, match="f must be > 0"):
        line_moment_mobility_infinite(plate, patch, [100.0, 0.0])
    with pytest.raises(ValueError, match="f must be finite"):
        line_moment_mobility_infinite(plate, patch, np.nan)
    with pytest.raises(ValueError, match="patch must lie inside the plate"):
        line_moment_mobility_infinite(plate, PatchGeometry(x=1.19, y=0.5, a=0.05), 100.0)
    with pytest.raises(TypeError, match="plate must be"):
        line_moment_mobility_infinite("plate", patch, 100.0)
    with pytest.raises(TypeError, match="patch must be"):
        line_moment_mobility_infinite(plate, 0.05, 100.0)
    with pytest.raises(ValueError, match="normalise"):
        line_moment_mobility_infinite(plate, patch, 100.0, normalise="area")
    with pytest.raises(ValueError, match="r must be"):
        inf.point_force_green_infinite(plate, 100.0, -1.0)
    with pytest.raises(ValueError, match="start and end"):
        inf.effective_point_moment_mobility_infinite(plate, 100.0, (0, 0), (1, 1), (1, 1))
