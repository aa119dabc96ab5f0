"""Electrical-equivalent plate admittance, Eq. (22) target (target), hybrid FE/SEA Eqs. (2)-(6) (sea), efficiency.

Independent checks: the printed closed forms (Eqs. 20, 22) against the definition, a numerical optimiser on
Eq. (3), Eq. (6) by hand and from Eq. (2) with the Eq. (3) optimum, and a Norton-circuit power computation.
"""

import math

import numpy as np
import pytest
from scipy.optimize import minimize

from shuntcircuit.mechanics.plate import PatchGeometry, Plate
from shuntcircuit.transducer import sea
from shuntcircuit.transducer import target as tg
from shuntcircuit.transducer.piezo import PZT5A, Patch, PatchStiffnessWarning

BENCH = Plate(Lx=1.2, Ly=1.0, h=1.5e-3, E=70e9, nu=0.33, rho=2700.0, eta=0.04)
PATCH = Patch(geometry=PatchGeometry(0.3, 0.33, 0.05), material=PZT5A, thickness=0.2e-3)
F = np.geomspace(50.0, 3000.0, 61)
SEED = 20261212  # each test draws from its own generator: same numbers whatever runs before it


def stand_in_mobility(plate, geom, f):
    """Y_L with the exact static limit j omega A_p / D and a positive (radiation-like) real part."""
    w = 2 * np.pi * np.asarray(f)
    G = geom.area / plate.D
    return 1j * w * G / (1 + 1j * w / 5000.0) + 2e-8 * w


def eq22_printed(f, Z_bar, Cp):
    """Reference route for the Eq. (22) target: the paper's printed closed form, ``X_Cp = -1 / (omega C_p)``."""
    X = -1.0 / (2.0 * np.pi * f * Cp)
    R, I = Z_bar.real, Z_bar.imag
    den = R**2 + (I + X) ** 2
    return X**2 * R / den - 1j * (R**2 * X + X * I * (I + X)) / den


def eq20_printed(f, D_bar, Cp):
    """The paper's printed Eq. (20) in the electrical dynamic stiffness ``D_bar = j omega Z_bar``, as printed
    (docs/target.md: right only with ``Re D_bar`` flipped)."""
    w = 2.0 * np.pi * f
    X = -1.0 / (w * Cp)
    DR, DI = D_bar.real, D_bar.imag
    den = DI**2 + (-DR - w * X) ** 2
    return w * X**2 * DI / den - 1j * (DI**2 * X + X * DR * (DR + w * X)) / den


def random_Z(rng, n):
    return rng.uniform(10, 1e4, n) + 1j * rng.uniform(-1e4, 1e4, n)


# --- Eq. (22): closed form vs conjugate --------------------------------------------------------------------
def test_printed_eq22_equals_conjugate_of_parallel():
    rng = np.random.default_rng(SEED)
    f = rng.uniform(10, 5000, 200)
    Z_bar = random_Z(rng, 200)
    Cp = 90.86e-9
    Z_Cp = 1 / (2j * np.pi * f * Cp)
    by_definition = np.conj(Z_bar * Z_Cp / (Z_bar + Z_Cp))
    np.testing.assert_allclose(eq22_printed(f, Z_bar, Cp), by_definition, rtol=1e-12)
    np.testing.assert_allclose(tg.conjugate_target(f, 1 / Z_bar, Cp), by_definition, rtol=1e-12)


def test_printed_eq22_requires_negative_reactance_convention():
    # with X_Cp = +1/(omega Cp) the printed form would give a different impedance
    f, Cp = np.array([500.0]), 90.86e-9
    Z_bar = np.array([300 - 2000j])
    good = tg.conjugate_target(f, 1 / Z_bar, Cp)
    w = 2 * np.pi * f
    X = 1 / (w * Cp)
    R, I = Z_bar.real, Z_bar.imag
    wrong = (X**2 * R - 1j * (R**2 * X + X * I * (I + X))) / (R**2 + (I + X) ** 2)
    assert abs(wrong - good)[0] > 0.1 * abs(good)[0]


def test_printed_eq20_has_the_sign_of_re_d_flipped():
    rng = np.random.default_rng(SEED + 1)
    f = rng.uniform(10, 5000, 100)
    Z_bar = random_Z(rng, 100)
    Cp = 90.86e-9
    D_dir = 2j * np.pi * f * Z_bar  # D = j omega Z (the paper's relation below Eq. 3)
    good = tg.conjugate_target(f, 1 / Z_bar, Cp)
    printed = eq20_printed(f, D_dir, Cp)
    assert np.median(np.abs(printed - good) / np.abs(good)) > 0.1  # as printed: wrong
    flipped = eq20_printed(f, -np.conj(D_dir), Cp)  # read in D_d = -conj(D_dir): Re flipped
    np.testing.assert_allclose(flipped, good, rtol=1e-10)


# --- electrical-equivalent admittance and target with a stand-in mobility ---------------------------------
def test_plate_admittance_is_gamma_squared_mobility_and_passive():
    Y_L = stand_in_mobility(BENCH, PATCH.geometry, F)
    g = PATCH.coupling(BENCH)
    Yp = tg.plate_admittance_electrical(BENCH, PATCH, F, stand_in_mobility, model="paper")
    np.testing.assert_allclose(Yp, g**2 * Y_L, rtol=1e-13)
    Ys = tg.plate_admittance_electrical(BENCH, PATCH, F, Y_L, membrane=False)  # array input
    K = PATCH.rotational_stiffness(BENCH)  # the spring model's default arm: the patch mid-plane
    g_mid = PATCH.coupling(BENCH, arm="midplane")
    np.testing.assert_allclose(Ys, g_mid**2 / (1 / Y_L + K / (2j * np.pi * F)), rtol=1e-13)
    Yd = tg.plate_admittance_electrical(BENCH, PATCH, F, Y_L)  # default: spring + membrane
    em = PATCH.electromechanics(BENCH)
    np.testing.assert_allclose(Yd, em.gamma**2 / (1 / Y_L + em.stiffness / (2j * np.pi * F)), rtol=1e-13)
    assert tg.blocked_capacitance(BENCH, PATCH) == em.capacitance_blocked
    assert tg.blocked_capacitance(BENCH, PATCH, model="paper") == PATCH.capacitance_blocked
    assert np.all(Ys.real > 0) and np.all(Yp.real > 0) and np.all(Yd.real > 0)


@pytest.mark.parametrize("model", ["spring", "paper", "pin-force"])
def test_optimal_shunt_is_conjugate_match(model):
    Z_sh = tg.optimal_shunt_impedance(BENCH, PATCH, F, stand_in_mobility, model=model)
    w = 2 * np.pi * F
    Cp = tg.blocked_capacitance(BENCH, PATCH, model=model)
    Y_bar = tg.plate_admittance_electrical(BENCH, PATCH, F, stand_in_mobility, model=model)
    # Z_sh || Z_Cp must equal conj(Z_bar): the plate sees its conjugate
    Z_el = 1 / (1 / Z_sh + 1j * w * Cp)
    np.testing.assert_allclose(Z_el, np.conj(1 / Y_bar), rtol=1e-12)
    assert np.all(Z_sh.real > 0)
    eff = tg.shunt_efficiency(BENCH, PATCH, F, Z_sh, stand_in_mobility, model=model)
    np.testing.assert_allclose(eff, 1.0, rtol=1e-12)


def test_target_independent_of_membrane_split():
    # with and without the membrane part the source admittance differs, but each target matches its own source
    Ys = tg.source_admittance(BENCH, PATCH, F, stand_in_mobility)
    np.testing.assert_allclose(
        tg.optimal_shunt_impedance(BENCH, PATCH, F, stand_in_mobility), np.conj(1 / Ys), rtol=1e-12
    )


def test_non_passive_or_malformed_mobility_rejected():
    with pytest.raises(ValueError, match="passive"):
        tg.plate_admittance_electrical(BENCH, PATCH, F, -stand_in_mobility(BENCH, PATCH.geometry, F).conj())
    with pytest.raises(ValueError, match="one value per frequency"):
        tg.plate_admittance_electrical(BENCH, PATCH, F, np.ones(3, complex))
    with pytest.raises(ValueError, match="mobility must be one of"):
        tg.plate_admittance_electrical(BENCH, PATCH, F, "fem")
    with pytest.raises(ValueError, match="finite"):
        tg.plate_admittance_electrical(BENCH, PATCH, [100.0], [complex("nan")])


def test_bad_patch_and_frequency():
    off = Patch(geometry=PatchGeometry(1.19, 0.5, 0.05), thickness=0.2e-3)
    with pytest.raises(ValueError, match="must lie inside the plate"):
        tg.optimal_shunt_impedance(BENCH, off, F, stand_in_mobility)
    with pytest.raises(TypeError, match="piezo.Patch"):
        tg.optimal_shunt_impedance(BENCH, PATCH.geometry, F, stand_in_mobility)
    with pytest.raises(ValueError, match="> 0 Hz"):
        tg.optimal_shunt_impedance(BENCH, PATCH, [0.0, 100.0], stand_in_mobility)


def test_paper_model_warns_through_target_when_unphysical():
    thin = Plate(Lx=1.2, Ly=1.0, h=0.5e-3, E=70e9, nu=0.33, rho=2700.0, eta=0.04)
    p = Patch(geometry=PatchGeometry(0.3, 0.33, 0.05), thickness=0.5e-3)
    with pytest.warns(PatchStiffnessWarning):
        tg.optimal_shunt_impedance(thin, p, F, stand_in_mobility, model="paper")


# --- Eq. (3): maximum at D_d = -conj(D_dir) -----------------------------------------------------------------
@pytest.mark.parametrize("D_dir", [3.0 + 2.0j, -5.0 + 0.7j, 1e-3 + 4e-3j])
def test_eq3_scalar_maximum_by_optimiser(D_dir):
    scale = abs(D_dir)

    def neg(p):
        return -sea.controller_loss((p[0] + 1j * p[1]) * scale, D_dir)

    best = None
    for x0 in ([1.0, 1.0], [-1.0, 3.0], [2.0, 0.1], [0.0, 0.5]):
        r = minimize(neg, x0, method="Nelder-Mead", options=dict(xatol=1e-10, fatol=1e-14, maxiter=4000))
        if best is None or r.fun < best.fun:
            best = r
    D_opt = (best.x[0] + 1j * best.x[1]) * scale
    assert D_opt == pytest.approx(-np.conj(D_dir), rel=1e-5)  # Eqs. (4)-(5) as printed
    assert -best.fun == pytest.approx(1 / (2 * np.pi), rel=1e-9)
    # D_d = conj(D_dir) (the reading "conjugate of the stiffness") is an active controller: negative loss
    assert sea.controller_loss(np.conj(D_dir), D_dir) < 0


def test_eq3_matrix_maximum_by_optimiser():
    # 2 x 2 symmetric direct-field stiffness with positive definite imaginary part
    D_dir = np.array([[4.0 + 2.0j, 1.0 + 0.5j], [1.0 + 0.5j, 3.0 + 1.5j]])

    def build(p):
        re = np.array([[p[0], p[1]], [p[1], p[2]]])
        im = np.array([[p[3], p[4]], [p[4], p[5]]])
        return re + 1j * im

    def neg(p):
        return -sea.controller_loss(build(p), D_dir, matrix=True)

    best = None
    for seed in range(4):
        x0 = np.random.default_rng(seed).uniform(-1, 3, 6)
        x0[3], x0[5] = abs(x0[3]) + 1, abs(x0[5]) + 1
        r = minimize(neg, x0, method="BFGS", options=dict(gtol=1e-10))
        if best is None or r.fun < best.fun:
            best = r
    assert -best.fun == pytest.approx(2 / (2 * np.pi), rel=1e-6)
    np.testing.assert_allclose(build(best.x), -np.conj(D_dir), atol=2e-3)
    assert sea.controller_loss(-np.conj(D_dir), D_dir, matrix=True) == pytest.approx(1 / np.pi, rel=1e-12)


def test_eq3_matrix_diagonal_is_sum_of_scalars_and_broadcasts():
    a, b = 2 + 1j, 1 + 3j
    c, d = 0.5 + 0.2j, -1 + 2j
    M = sea.controller_loss(np.diag([a, b]), np.diag([c, d]), matrix=True)
    assert M == pytest.approx(sea.controller_loss(a, c) + sea.controller_loss(b, d), rel=1e-12)
    stack = np.broadcast_to(np.diag([a, b]), (5, 2, 2))
    assert sea.controller_loss(stack, np.diag([c, d]), matrix=True).shape == (5,)
    with pytest.raises(ValueError, match="square"):
        sea.controller_loss(np.ones((2, 3)), np.ones((2, 3)), matrix=True)


# --- Eq. (6) --------------------------------------------------------------------------------------------
def test_energy_ratio_bound_by_hand():
    D = 70e9 * 1.5e-3**3 / (12 * (1 - 0.33**2))
    n = 1.2 * 1.0 / (4 * math.pi) * math.sqrt(2700 * 1.5e-3 / D)  # modal density per rad/s, Eq. (1)
    f = np.array([100.0, 195.0, 1000.0, 3000.0])
    mof = n * 2 * math.pi * f * 0.04
    for N in (1, 2, 4, 6):
        expected = 1 + N / (2 * math.pi * mof)
        np.testing.assert_allclose(sea.energy_ratio_bound(BENCH, f, N), expected, rtol=1e-12)
    f2 = 2 / (n * 2 * math.pi * 0.04)  # MOF = 2
    assert sea.energy_ratio_bound(BENCH, f2, 1) == pytest.approx(1 + 1 / (4 * math.pi), rel=1e-12)


def test_energy_ratio_from_eq2_with_the_eq3_optimum():
    """Second route: solve Eq. (2) for E with N optimal controllers (loss from Eq. 3) and with none."""
    f = np.geomspace(100, 3000, 7)
    w = 2 * np.pi * f
    n = BENCH.modal_density()
    D_dir = 5.0 + 2.0j
    loss = sea.controller_loss(-np.conj(D_dir), D_dir)
    P_in = 1.0
    for N in (1, 2, 4, 6):
        E0 = P_in * n / (w * BENCH.eta * n)
        Ec = P_in * n / (N * loss + w * BENCH.eta * n)
        np.testing.assert_allclose(sea.energy_ratio_bound(BENCH, f, N), E0 / Ec, rtol=1e-12)


def test_energy_ratio_with_efficiency_and_bad_input():
    f = np.array([200.0, 2000.0])
    eff = np.array([0.5, 0.9])
    bound = sea.energy_ratio_bound(BENCH, f, 4)
    np.testing.assert_allclose(sea.energy_ratio(BENCH, f, 4, eff) - 1, eff * (bound - 1), rtol=1e-12)
    assert np.all(sea.energy_ratio(BENCH, f, 0) == 1.0)
    np.testing.assert_allclose(sea.energy_ratio_db(10.0), 10.0)
    with pytest.raises(ValueError, match="N"):
        sea.energy_ratio_bound(BENCH, f, -1)
    with pytest.raises(ValueError, match="eff"):
        sea.energy_ratio(BENCH, f, 1, 1.5)
    undamped = Plate(Lx=1.2, Ly=1.0, h=1.5e-3, E=70e9, nu=0.33, rho=2700.0, eta=0.0)
    with pytest.raises(ValueError, match="eta"):
        sea.energy_ratio_bound(undamped, f, 1)


# --- absorbed-power efficiency ----------------------------------------------------------------------------
def test_efficiency_against_norton_power_computation():
    n = 300
    rng = np.random.default_rng(SEED + 2)
    Ys = rng.uniform(1e-6, 1e-3, n) + 1j * rng.uniform(-1e-3, 1e-3, n)
    Ysh = rng.uniform(-1e-4, 1e-3, n) + 1j * rng.uniform(-1e-3, 1e-3, n)
    I = rng.normal(size=n) + 1j * rng.normal(size=n)  # Norton current, peak amplitude
    V = I / (Ys + Ysh)
    P_shunt = 0.5 * Ysh.real * np.abs(V) ** 2
    P_avail = np.abs(I) ** 2 / (8 * Ys.real)
    np.testing.assert_allclose(tg.absorbed_power_efficiency(Ys, Ysh), P_shunt / P_avail, rtol=1e-12)
    np.testing.assert_allclose(tg.absorbed_power_efficiency(Ys, np.conj(Ys)), 1.0, rtol=1e-13)
    assert np.all(tg.absorbed_power_efficiency(Ys, Ysh) <= 1 + 1e-12)
    with pytest.raises(ValueError, match="Re\\(Y_s\\) > 0"):
        tg.absorbed_power_efficiency(-Ys, Ysh)


def test_efficiency_is_eq3_loss_over_its_maximum():
    # D = j omega Z for both sides of the junction (source 1/Ys, load 1/Ysh): Eq. (3) loss * 2 pi = eff
    w = 2 * np.pi * 700.0
    Ys, Ysh = 2e-4 + 5e-4j, 1e-4 - 2e-4j
    loss = sea.controller_loss(1j * w / Ysh, 1j * w / Ys)
    assert 2 * np.pi * loss == pytest.approx(tg.absorbed_power_efficiency(Ys, Ysh), rel=1e-12)


def test_shunt_efficiency_accepts_oneport():
    from shuntcircuit.circuits.oneport import C, R

    shunt = R(1e3) | C(-1.02 * PATCH.capacitance_blocked)
    eff = tg.shunt_efficiency(BENCH, PATCH, F, shunt, stand_in_mobility)
    from_array = tg.shunt_efficiency(BENCH, PATCH, F, shunt.impedance(F), stand_in_mobility)
    np.testing.assert_allclose(eff, from_array, rtol=1e-13)
    assert np.all(eff <= 1)


# --- integration with the real mobility models (infinite and finite plate) ----------------------------------
def test_infinite_plate_static_limit_matches_bonded_capacitance():
    """The infinite-plate Y_L against our closed-form static compliance A_p/D (independent codes)."""
    f = np.array([1e-3, 1e-2])
    w = 2 * np.pi * f
    Y_L = tg.line_moment_mobility(BENCH, PATCH, f, damped=False)
    np.testing.assert_allclose((Y_L / (1j * w)).real, PATCH.static_compliance(BENCH), rtol=1e-5)
    for model in ("spring", "paper", "pin-force"):
        Yb = tg.plate_admittance_electrical(BENCH, PATCH, f, model=model, damped=False)
        C_em = (Yb / (1j * w)).real[0]
        expected = PATCH.capacitance_bonded(BENCH, model) - tg.blocked_capacitance(BENCH, PATCH, model=model)
        assert C_em == pytest.approx(expected, rel=1e-5)


def test_infinite_plate_target_over_the_band():
    Y_bar = tg.plate_admittance_electrical(BENCH, PATCH, F)
    assert np.all(Y_bar.real > 0)  # power flows into the plate
    Z_sh = tg.optimal_shunt_impedance(BENCH, PATCH, F)
    assert np.all(Z_sh.real > 0)
    # Y_sh + j omega C_b = conj(Y_bar), with Y_L from the mobility package directly
    em = PATCH.electromechanics(BENCH)
    Y_L = tg.line_moment_mobility(BENCH, PATCH, F)
    w = 2 * np.pi * F
    np.testing.assert_allclose(
        1 / Z_sh + 1j * w * em.capacitance_blocked,
        np.conj(em.gamma**2 / (1 / Y_L + em.stiffness / (1j * w))),
        rtol=1e-12,
    )
    # the infinite plate is the ensemble's mean (MOF > 2): default target == explicit "infinite"
    np.testing.assert_array_equal(Z_sh, tg.optimal_shunt_impedance(BENCH, PATCH, F, "infinite"))


def test_ensemble_target_at_the_patch_position():
    f = np.geomspace(BENCH.frequency_at_mof(2.0), 3000.0, 40)
    opts = dict(n=6, seed=3)
    Z_e = tg.optimal_shunt_impedance(BENCH, PATCH, f, "ensemble", mobility_options=opts)
    Y_e = tg.line_moment_mobility(BENCH, PATCH, f, "ensemble", mobility_options=opts)
    np.testing.assert_allclose(Z_e, tg.optimal_shunt_impedance(BENCH, PATCH, f, Y_e), rtol=1e-12)
    assert np.all(Z_e.real > 0)
    # reproducible: the same seed gives the same target
    np.testing.assert_array_equal(Z_e, tg.optimal_shunt_impedance(BENCH, PATCH, f, "ensemble", mobility_options=opts))
    # above MOF = 2 the ensemble mean is close to the infinite plate (Fig. 8), so are the targets
    Z_i = tg.optimal_shunt_impedance(BENCH, PATCH, f)
    assert np.median(np.abs(Z_e / Z_i - 1)) < 0.05


# --- Fig. 3 plot and example ----------------------------------------------------------------------------
@pytest.mark.slow
def test_fig3_plot_curves_are_eq6_and_example_writes_png(tmp_path):
    import importlib.util
    from pathlib import Path

    import matplotlib.pyplot as plt

    from shuntcircuit.plots.target import plot_energy_ratio

    f = np.geomspace(100, 3000, 20)
    fig = plot_energy_ratio(BENCH, f)
    lines = [ln for ln in fig.axes[0].get_lines() if ln.get_label().startswith("N = ")]
    assert [ln.get_label() for ln in lines] == ["N = 1", "N = 2", "N = 4", "N = 6"]
    mof = BENCH.modal_overlap(f)
    for ln, N in zip(lines, (1, 2, 4, 6), strict=True):
        np.testing.assert_allclose(ln.get_ydata(), 10 * np.log10(1 + N / (2 * np.pi * mof)), rtol=1e-12)
    plt.close(fig)

    path = Path(__file__).resolve().parents[2] / "examples" / "fig3_energy_ratio.py"
    spec = importlib.util.spec_from_file_location("fig3_example", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert mod.main(["--out", str(tmp_path)]) == 0
    png = tmp_path / "fig3_energy_ratio.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temp file left behind
    plt.close("all")
