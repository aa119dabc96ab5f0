"""Piezo material, patch capacitances, coupling gamma and the patch-stiffness check (issue 4, section 1).

Every expected value comes from a closed form written out here, a literature table, or a second method
(Timoshenko's bimetal formula; the simply supported modal sum with Parseval).
"""

import dataclasses
import math
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from shuntcircuit.mechanics.plate import PatchGeometry, Plate
from shuntcircuit.transducer.piezo import EPS0, PZT5A, Patch, PatchStiffnessWarning, PiezoMaterial

BENCH = Plate(Lx=1.2, Ly=1.0, h=1.5e-3, E=70e9, nu=0.33, rho=2700.0, eta=0.04)


def bench_patch(x=0.3, y=0.33, t=0.2e-3, material=PZT5A):
    return Patch(geometry=PatchGeometry(x, y, 0.05), material=material, thickness=t)


# --- material -------------------------------------------------------------------------------------------
def test_pzt5a_matches_datasheet_coupling_factors():
    # Morgan / Vernitron PZT-5A data sheet: k31 = 0.34, kp = 0.60 (two printed digits)
    assert PZT5A.k31 == pytest.approx(0.34, abs=0.006)
    assert PZT5A.kp == pytest.approx(0.60, abs=0.006)
    assert PZT5A.poisson == pytest.approx(0.35, abs=0.001)


def test_pzt5a_reproduces_erturk_inman_table_e2_beam_constants():
    # Erturk & Inman (2011) Table E.2, PZT-5A: c11 = 61.0 GPa, e31 = -10.4 C/m^2, eps33^S = 13.3 nF/m
    assert PZT5A.E == pytest.approx(61.0e9, rel=1e-3)
    assert PZT5A.e31_beam == pytest.approx(-10.4, abs=0.05)
    assert PZT5A.permittivity("uniaxial") == pytest.approx(13.3e-9, abs=0.05e-9)


def test_planar_permittivity_closed_form():
    # plane stress, in-plane strains blocked: eps = eps33T - 2 d31^2 / (s11 + s12)
    m = PZT5A
    expected = 1700 * 8.8541878128e-12 - 2 * (171e-12) ** 2 / ((16.4 - 5.74) * 1e-12)
    assert m.permittivity("planar") == pytest.approx(expected, rel=1e-12)
    assert m.permittivity("3d") == 830 * EPS0
    assert m.permittivity("free") == m.eps33T


def test_nu_and_s12_are_interchangeable():
    a = PiezoMaterial(d31=-171e-12, s11E=16.4e-12, nu=0.35, eps33T=1700 * EPS0, density=7750)
    assert a.s12E == pytest.approx(-5.74e-12, rel=1e-12)
    b = PiezoMaterial(d31=-171e-12, s11E=16.4e-12, s12E=-5.74e-12, nu=0.35, eps33T=1700 * EPS0, density=7750)
    assert b.kp == pytest.approx(a.kp, rel=1e-12)


def test_replace_keeps_validation():
    # the config loader overrides fields with dataclasses.replace
    m = dataclasses.replace(PZT5A, d31=-190e-12)
    assert m.k31 == pytest.approx(190e-12 / math.sqrt(16.4e-12 * 1700 * EPS0), rel=1e-12)
    with pytest.raises(ValueError, match="s11E"):
        dataclasses.replace(PZT5A, s11E=-1e-12)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(s11E=0.0), "s11E must be > 0"),
        (dict(s11E=float("nan")), "s11E must be finite"),
        (dict(s12E=-20e-12), r"\|s12E\| < s11E"),
        (dict(s12E=16.4e-12), r"\|s12E\| < s11E"),
        (dict(d31=0.0), "d31"),
        (dict(d31=-600e-12), "kp\\^2"),
        (dict(eps33T=-1.0), "eps33T must be > 0"),
        (dict(density=0.0), "density"),
        (dict(eps33S=2000 * EPS0), "eps33S must be < eps33T"),
        (dict(eps33S=1100 * EPS0), "eps33S must be < eps33T"),  # above the planar-clamped 1080 eps0
        (dict(s12E=None), "give s12E"),
        (dict(nu=0.2), "disagrees"),
        (dict(s12E=None, nu=1.0), "nu must lie"),
    ],
)
def test_non_physical_material_rejected(kwargs, match):
    base = dict(d31=-171e-12, s11E=16.4e-12, s12E=-5.74e-12, eps33T=1700 * EPS0, density=7750.0)
    base.update(kwargs)
    with pytest.raises(ValueError, match=match):
        PiezoMaterial(**base)


# --- patch capacitances ---------------------------------------------------------------------------------
def test_capacitances_against_eps_area_over_thickness():
    p = bench_patch()
    A, t = 0.05 * 0.05, 0.2e-3
    assert p.capacitance_free == pytest.approx(1700 * 8.8541878128e-12 * A / t, rel=1e-12)  # 188.15 nF
    assert p.capacitance_free == pytest.approx(188.15e-9, rel=1e-4)
    kp2 = 2 * (171e-12) ** 2 / ((16.4e-12 - 5.74e-12) * 1700 * 8.8541878128e-12)
    assert p.capacitance_blocked == pytest.approx(1700 * 8.8541878128e-12 * (1 - kp2) * A / t, rel=1e-12)
    assert p.capacitance("uniaxial") > p.capacitance_blocked  # one strain free: less clamping
    assert p.capacitance("3d") == pytest.approx(830 * EPS0 * A / t)


@pytest.mark.parametrize("t", [0.0, -1e-4, float("inf")])
def test_bad_thickness(t):
    with pytest.raises(ValueError, match="thickness"):
        Patch(geometry=PatchGeometry(0.3, 0.3, 0.05), thickness=t)


def test_thick_patch_rejected():
    with pytest.raises(ValueError, match=r"thickness must be < 0.2 min\(a, b\)"):
        Patch(geometry=PatchGeometry(0.3, 0.3, 0.05), thickness=0.011)


def test_bad_types():
    with pytest.raises(TypeError, match="geometry"):
        Patch(geometry=(0.3, 0.3, 0.05), thickness=1e-4)
    with pytest.raises(TypeError, match="material"):
        Patch(geometry=PatchGeometry(0.3, 0.3, 0.05), thickness=1e-4, material="PZT5A")
    with pytest.raises(TypeError, match="plate"):
        bench_patch().coupling("plate")


def test_patch_off_the_plate():
    p = bench_patch(x=1.19)
    for call in (lambda: p.coupling(BENCH), lambda: p.capacitance_bonded(BENCH), lambda: p.rotational_stiffness(BENCH)):
        with pytest.raises(ValueError, match="must lie inside the plate"):
            call()


def test_unknown_options():
    p = bench_patch()
    with pytest.raises(ValueError, match="coupling model"):
        p.coupling(BENCH, model="exact")
    with pytest.raises(ValueError, match="arm must be"):
        p.coupling(BENCH, arm="top")
    with pytest.raises(ValueError, match="model must be"):
        p.capacitance_bonded(BENCH, model="fem")
    with pytest.raises(ValueError, match="clamping"):
        p.capacitance("biaxial")


# --- coupling gamma ---------------------------------------------------------------------------------------
def test_block_coupling_closed_form_benchmark():
    # block stress d31 V/t E/(1-nu) times t times arm h/2; t cancels
    E_p = 1 / 16.4e-12
    nu_p = 5.74 / 16.4
    expected = 171e-12 * E_p / (1 - nu_p) * 1.5e-3 / 2
    p = bench_patch()
    assert p.coupling(BENCH, arm="surface") == pytest.approx(expected, rel=1e-12)
    assert p.coupling(BENCH, arm="surface") == pytest.approx(0.012031, rel=1e-4)  # by hand: 10.427/0.65*0.75e-3
    assert bench_patch(t=0.4e-3).coupling(BENCH, arm="surface") == pytest.approx(expected, rel=1e-12)
    assert p.coupling(BENCH) == pytest.approx(expected, rel=1e-12)  # the block model's own arm: the bond line
    assert p.coupling(BENCH, arm="midplane") == pytest.approx(expected * (1.7 / 1.5), rel=1e-12)


def _timoshenko_curvature(free_strain, h1, h2, E1, E2):
    """Timoshenko (1925) bimetal strip: curvature for a free-strain mismatch; layers (h1, E1), (h2, E2)."""
    m, n, H = h1 / h2, E1 / E2, h1 + h2
    return 6 * free_strain * (1 + m) ** 2 / (H * (3 * (1 + m) ** 2 + (1 + m * n) * (m**2 + 1 / (m * n))))


def _curvature_from_gamma(gamma, plate):
    # a fully covered plate under edge moment m = gamma * 1 V bends equal-biaxially: kappa = 12 m / (E' h^3)
    return 12 * gamma / (plate.E / (1 - plate.nu) * plate.h**3)


@pytest.mark.parametrize("ratio", [0.05, 0.02, 0.01, 0.005])
def test_pin_force_gamma_against_timoshenko_bimetal(ratio):
    """Second method: the exact free bilayer (Timoshenko) with biaxial moduli, patch free strain d31 V / t."""
    h = 2e-3
    t = ratio * h
    plate = Plate(Lx=1.0, Ly=1.0, h=h, E=70e9, nu=0.33, rho=2700.0, eta=0.01)
    p = Patch(geometry=PatchGeometry(0.5, 0.5, 0.1), thickness=t)
    Eb, Ep = 70e9 / (1 - 0.33), 1 / (16.4e-12 - 5.74e-12)
    exact = _timoshenko_curvature(171e-12 / t, h, t, Eb, Ep)
    # pin-force (psi/(psi+4)) with the force at the patch mid-plane: agrees to second order in t/h
    pin_mid = _curvature_from_gamma(p.coupling(plate, "pin-force", arm="midplane"), plate)
    assert abs(pin_mid / exact - 1) < 6 * ratio**2
    # the paper's block-force model is only first-order: error -> (4 Ep/Eb - 1) t/h
    block = _curvature_from_gamma(p.coupling(plate, "block", arm="surface"), plate)
    assert (block / exact - 1) / ratio == pytest.approx(4 * Ep / Eb - 1, rel=12 * ratio)
    # pin-force with the surface arm: error -> -t/h
    pin_surf = _curvature_from_gamma(p.coupling(plate, "pin-force", arm="surface"), plate)
    assert (pin_surf / exact - 1) / ratio == pytest.approx(-1.0, abs=12 * ratio)


def test_pin_force_thin_patch_limit_is_block():
    thick = Plate(Lx=1.0, Ly=1.0, h=20e-3, E=70e9, nu=0.33, rho=2700.0, eta=0.01)
    p = Patch(geometry=PatchGeometry(0.5, 0.5, 0.1), thickness=1e-5)
    assert p.coupling(thick, "pin-force") == pytest.approx(
        p.coupling(thick), rel=2.5e-3 + 1e-5 / 20e-3
    )  # 4/psi = 1.8e-3
    # Crawley & de Luis alpha = 6 (symmetric pair) reduces more than alpha = 4
    assert p.coupling(BENCH, "pin-force", alpha=6) < p.coupling(BENCH, "pin-force")


# --- stiffness, static compliance, bonded capacitance ------------------------------------------------------
@pytest.mark.parametrize("arm", ["surface", "midplane"])
def test_rotational_stiffness_makes_free_capacitance_exact(arm):
    """Energy consistency: a patch with an unrestrained edge rotation (no host) shows its free capacitance."""
    p = bench_patch()
    g = p.coupling(BENCH, arm=arm)
    K = p.rotational_stiffness(BENCH, arm=arm)
    assert p.capacitance_blocked + g**2 / K == pytest.approx(p.capacitance_free, rel=1e-12)


def test_static_compliance_equals_simply_supported_modal_sum():
    """Second method: sum over SS modes of psi_mn^2 / K_mn; the sum factorises into two 1-D Parseval sums."""
    p = bench_patch()
    Lx, Ly, D = BENCH.Lx, BENCH.Ly, BENCH.D
    g = p.geometry
    M = 200_000
    k = np.arange(1, M + 1)

    def one_d(L, a1, a2):
        # (2/L) (int_a1^a2 sin(k pi s / L) ds)^2, summed over k (Parseval -> a2 - a1)
        integral = L / (k * np.pi) * (np.cos(k * np.pi * a1 / L) - np.cos(k * np.pi * a2 / L))
        return np.sum(2 / L * integral**2)

    # psi_mn = -k_mn^2 int phi, K_mn = D Lx Ly k_mn^4 / 4  ->  psi^2/K = (int phi)^2 / (D Lx Ly / 4)
    modal = one_d(Lx, g.x1, g.x2) * one_d(Ly, g.y1, g.y2) / D
    assert p.static_compliance(BENCH) == pytest.approx(modal, rel=1e-4)


def test_bonded_capacitance_benchmark_by_hand():
    p = bench_patch()
    Cp, Cf = p.capacitance_blocked, p.capacitance_free
    A = 0.05**2
    G = A / BENCH.D
    Ep = 1 / (16.4e-12 - 5.74e-12)
    e31, k = 171e-12 * Ep, Ep * 0.2e-3 / (2 * A)
    z_s, z_m = 1.5e-3 / 2, (1.5e-3 + 0.2e-3) / 2  # surface (the paper's) and mid-plane (default spring) arms
    # the paper's model: block force at the bond line, no patch stiffness
    assert p.capacitance_bonded(BENCH, "paper") == pytest.approx(Cp + (e31 * z_s) ** 2 * G, rel=1e-12)
    for z, arm in ((z_m, None), (z_s, "surface")):
        K = Ep * 0.2e-3 * z**2 / (2 * A)
        expected = Cp + (e31 * z) ** 2 * G / (1 + K * G)
        assert p.capacitance_bonded(BENCH, membrane=False, arm=arm) == pytest.approx(expected, rel=1e-12)
        # with the membrane: charge from the bond-line area change q = C_h N, C_h = C_m + z^2 G (direct form)
        C_h = A * (1 - 0.33**2) / (70e9 * 1.5e-3) + z**2 * G
        assert p.capacitance_bonded(BENCH, arm=arm) == pytest.approx(Cp + e31**2 * C_h / (1 + k * C_h), rel=1e-12)
    assert p.stiffness_check(BENCH) == pytest.approx(Ep * 0.2e-3 * z_s**2 / (2 * A) * G, rel=1e-12)
    for model in ("spring", "paper", "pin-force"):
        c = p.capacitance_bonded(BENCH, model)
        assert Cp < c < Cf
        assert p.material_coupling(BENCH, model) == pytest.approx(math.sqrt(1 - Cp / c), rel=1e-12)
        assert p.material_coupling(BENCH, model) < PZT5A.kp
        assert p.effective_coupling(BENCH, model) <= p.material_coupling(BENCH, model)
    # without the membrane term (and for the paper / pin-force models) the two couplings coincide
    for model, membrane in (("spring", False), ("paper", True), ("pin-force", True)):
        assert p.effective_coupling(BENCH, model, membrane=membrane) == pytest.approx(
            p.material_coupling(BENCH, model, membrane=membrane), rel=1e-12
        )


def test_effective_coupling_is_the_shunt_relevant_one_and_material_coupling_is_named():
    """Closed forms by hand (benchmark patch, spring model with the membrane term): the bending-blocked
    C_b = Cp + e31^2 C_m / (1 + k C_m) and the bonded C_LF = Cp + e31^2 C_h / (1 + k C_h), C_h = C_m + z^2 A/D;
    k_eff^2 = 1 - C_b / C_LF (what the shunt can exchange: 0.101), k_m^2 = 1 - Cp / C_LF (0.138); default mid-plane
    arm z = (h + t) / 2 (with the surface arm h / 2: 0.0845 and 0.122)."""
    p = bench_patch()
    Cp = p.capacitance_blocked
    A = 0.05**2
    Ep = 1 / (16.4e-12 - 5.74e-12)
    e31, k, z = 171e-12 * Ep, Ep * 0.2e-3 / (2 * A), (1.5e-3 + 0.2e-3) / 2  # the default mid-plane arm
    C_m = A * (1 - 0.33**2) / (70e9 * 1.5e-3)
    C_h = C_m + z**2 * A / BENCH.D
    C_b = Cp + e31**2 * C_m / (1 + k * C_m)
    C_LF = Cp + e31**2 * C_h / (1 + k * C_h)
    assert p.electromechanics(BENCH).capacitance_blocked == pytest.approx(C_b, rel=1e-12)
    assert p.effective_coupling(BENCH) ** 2 == pytest.approx(1 - C_b / C_LF, rel=1e-10)
    assert p.material_coupling(BENCH) ** 2 == pytest.approx(1 - Cp / C_LF, rel=1e-10)
    assert p.effective_coupling(BENCH) ** 2 == pytest.approx(0.1013, abs=5e-4)
    assert p.material_coupling(BENCH) ** 2 == pytest.approx(0.1378, abs=5e-4)
    assert p.effective_coupling(BENCH, arm="surface") ** 2 == pytest.approx(0.0845, abs=5e-4)


def test_membrane_decomposition_matches_direct_form():
    """j omega C_b + gamma'^2 Y_L,eff' equals the direct host-compliance form for any Y_L."""
    p = bench_patch()
    f = np.geomspace(10, 5000, 30)
    w = 2 * np.pi * f
    Y_L = (1 + 0.3j) * 1e-4 * np.sqrt(w) + 1j * w * p.static_compliance(BENCH) / (1 + 1j * w / 3000)
    em = p.electromechanics(BENCH)
    Ep = 1 / (16.4e-12 - 5.74e-12)
    e31, k, z = 171e-12 * Ep, Ep * 0.2e-3 / (2 * 0.05**2), (1.5e-3 + 0.2e-3) / 2
    C_h = 0.05**2 * (1 - 0.33**2) / (70e9 * 1.5e-3) + z**2 * Y_L / (1j * w)
    direct = 1j * w * (p.capacitance_blocked + e31**2 / (1 / C_h + k))
    np.testing.assert_allclose(em.source_admittance(f, Y_L), direct, rtol=1e-12)
    assert np.all(em.admittance(f, Y_L).real > 0)
    assert em.capacitance_blocked > p.capacitance_blocked
    no_membrane = p.electromechanics(BENCH, membrane=False)
    assert no_membrane.capacitance_blocked == p.capacitance_blocked
    assert no_membrane.gamma == p.coupling(BENCH, arm="midplane")
    assert no_membrane.stiffness == p.rotational_stiffness(BENCH)


@pytest.mark.parametrize("ratio", [0.05, 0.02, 0.01])
def test_spring_membrane_model_on_free_bilayer_is_pin_force_and_timoshenko(ratio):
    """On a fully covered free plate (host compliances by hand) the spring + membrane model must give the
    pin-force result with alpha = 4 exactly, and Timoshenko's curvature to second order (mid-plane arm)."""
    h = 2e-3
    t = ratio * h
    plate = Plate(Lx=1.0, Ly=1.0, h=h, E=70e9, nu=0.33, rho=2700.0, eta=0.01)
    p = Patch(geometry=PatchGeometry(0.5, 0.5, 0.1), thickness=t)
    A, D = p.area, plate.D
    G_free = 2 * A / (D * (1 + 0.33))  # uniform curvature m / (D (1 + nu)), Theta = 2 kappa A
    Cm_free = 2 * A * (1 - 0.33) / (70e9 * h)  # membrane strain N (1 - nu) / (E h), area change 2 eps A
    em = p.electromechanics(plate, arm="surface", membrane_compliance=Cm_free)
    assert em.moment_per_volt(G_free) == pytest.approx(p.coupling(plate, "pin-force", alpha=4), rel=1e-12)
    # with the surface arm the curvature is only first-order accurate (error -t/h): why the mid-plane is default
    kappa_s = _curvature_from_gamma(em.moment_per_volt(G_free), plate)
    em_mid = p.electromechanics(plate, arm="midplane", membrane_compliance=Cm_free)
    Eb, Ep = 70e9 / (1 - 0.33), 1 / (16.4e-12 - 5.74e-12)
    exact = _timoshenko_curvature(171e-12 / t, h, t, Eb, Ep)
    kappa = _curvature_from_gamma(em_mid.moment_per_volt(G_free), plate)
    assert abs(kappa / exact - 1) < 6 * ratio**2
    assert (kappa_s / exact - 1) / ratio == pytest.approx(-1.0, abs=12 * ratio)
    assert p.electromechanics(plate, membrane_compliance=Cm_free) == em_mid  # the default is the mid-plane arm


@pytest.mark.parametrize("h", [0.3e-3, 0.5e-3, 1e-3, 3e-3, 10e-3])
@pytest.mark.parametrize("t", [0.05e-3, 0.5e-3, 2e-3])
def test_spring_model_never_exceeds_free_capacitance(h, t):
    plate = Plate(Lx=1.2, Ly=1.0, h=h, E=70e9, nu=0.33, rho=2700.0, eta=0.04)
    p = bench_patch(t=t)
    c = p.capacitance_bonded(plate)
    assert p.capacitance_blocked < c < p.capacitance_free
    assert p.effective_coupling(plate) <= p.material_coupling(plate) < PZT5A.kp
    # the paper's model exceeds the free capacitance exactly when K A_p / D >= 1
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        c_paper = p.capacitance_bonded(plate, "paper")
    violated = p.stiffness_check(plate) >= 1
    assert (c_paper >= p.capacitance_free) == violated
    assert any(issubclass(w.category, PatchStiffnessWarning) for w in rec) == violated
    assert p.capacitance_bonded(plate, "pin-force") < p.capacitance_free


def test_paper_model_warns_on_thick_patch_thin_plate():
    plate = Plate(Lx=1.2, Ly=1.0, h=0.5e-3, E=70e9, nu=0.33, rho=2700.0, eta=0.04)
    p = bench_patch(t=0.5e-3)
    with pytest.warns(PatchStiffnessWarning, match="model='spring'"):
        c = p.capacitance_bonded(plate, model="paper")
    assert c > p.capacitance_free
    with pytest.warns(PatchStiffnessWarning):
        p.effective_coupling(plate, model="paper")
    with pytest.warns(PatchStiffnessWarning):
        p.material_coupling(plate, model="paper")
    # no warning for the default model (warnings are errors in this test suite)
    assert p.capacitance_bonded(plate) < p.capacitance_free
    # the benchmark is safe under the paper's assumption (no warning raised)
    # by hand: K A_p / D, K = Ep t (h/2)^2 / (2 A_p) = 2110.7 N/m, A_p / D = 1.1316e-4 m/N (as in the bonded test)
    assert bench_patch().stiffness_check(BENCH) == pytest.approx(0.2388, abs=1e-3)
    bench_patch().capacitance_bonded(BENCH, model="paper")


def test_electrical_admittance_spring_static_limit_is_bonded_capacitance():
    """Stand-in Y_L with the exact static limit j omega A_p/D plus a positive real part."""
    p = bench_patch()
    f = np.array([1e-3, 1e-2])
    w = 2 * np.pi * f
    G = 0.05**2 / BENCH.D
    Y_L = 1j * w * G + 1e-5 * w**2
    for model in ("spring", "paper", "pin-force"):
        Yb = p.electrical_admittance(BENCH, f, Y_L, model=model)
        C_em = (Yb / (1j * w)).real
        C_b = p.electromechanics(BENCH, model).capacitance_blocked
        assert C_b + C_em[0] == pytest.approx(p.capacitance_bonded(BENCH, model), rel=1e-6)
        assert np.all(Yb.real > 0)


# --- property test: the default model is physical for any valid material, plate and patch ------------------
@settings(max_examples=60, deadline=None)
@given(
    s11=st.floats(5e-12, 50e-12),
    nu=st.floats(-0.5, 0.6),
    kp_frac=st.floats(0.05, 0.95),
    h=st.floats(0.2e-3, 20e-3),
    t=st.floats(0.02e-3, 5e-3),
    E_b=st.floats(1e9, 400e9),
    arm=st.sampled_from(["surface", "midplane"]),
)
def test_spring_model_is_physical_for_any_data(s11, nu, kp_frac, h, t, E_b, arm):
    eps = 1500 * EPS0
    # choose d31 so that kp = kp_frac (< 1): kp^2 = 2 d31^2 / (s11 (1 - nu) eps)
    d31 = -kp_frac * math.sqrt(s11 * (1 - nu) * eps / 2)
    mat = PiezoMaterial(d31=d31, s11E=s11, nu=nu, eps33T=eps, density=7800.0)
    plate = Plate(Lx=1.0, Ly=0.8, h=h, E=E_b, nu=0.3, rho=2700.0, eta=0.02)
    p = Patch(geometry=PatchGeometry(0.5, 0.4, 0.06, 0.04), material=mat, thickness=t)
    c = p.capacitance_bonded(plate, arm=arm)
    assert p.capacitance_blocked < c < p.capacitance_free
    em = p.electromechanics(plate, arm=arm)
    assert em.capacitance_blocked + em.gamma**2 / em.stiffness == pytest.approx(p.capacitance_free, rel=1e-9)
    f = np.array([10.0, 1000.0])
    Y_L = np.array([1e-3 + 1e-2j, 1e-6 - 1e-1j])  # any passive mobility
    assert np.all(em.admittance(f, Y_L).real > 0)


def test_membrane_term_between_the_clamped_and_free_limits():
    """Closed-form limits of the bending-blocked capacitance C_b = Cp + e31^2 C_m / (1 + k C_m): a rigid sheet
    (C_m -> 0) clamps the patch (the planar-clamped eps33 A / t); an infinitely compliant one frees it (C_free)."""
    p = bench_patch()
    assert p.electromechanics(BENCH, membrane_compliance=0.0).capacitance_blocked == p.capacitance_blocked
    c_free = p.electromechanics(BENCH, membrane_compliance=1e6).capacitance_blocked
    assert c_free == pytest.approx(p.capacitance_free, rel=1e-9)
    # the benchmark's sheet: k C_m = 0.080, so C_b lies 1 - 1/(1 + 0.080) of the way from clamped to free
    Ep = 1 / (16.4e-12 - 5.74e-12)
    kCm = Ep * 0.2e-3 / (2 * 0.05**2) * 0.05**2 * (1 - 0.33**2) / (70e9 * 1.5e-3)
    assert kCm == pytest.approx(0.080, abs=5e-4)
    share = (p.electromechanics(BENCH).capacitance_blocked - p.capacitance_blocked) / (
        p.capacitance_free - p.capacitance_blocked
    )
    assert share == pytest.approx(kCm / (1 + kCm), rel=1e-12)


def test_model_variants_start_with_the_default_and_cover_arm_and_membrane():
    from shuntcircuit.transducer.piezo import DEFAULT_ARM, MODEL_VARIANTS

    p = bench_patch()
    assert p.electromechanics(BENCH, **MODEL_VARIANTS[0][1]) == p.electromechanics(BENCH)
    assert MODEL_VARIANTS[0][1]["arm"] == DEFAULT_ARM == "midplane"
    combos = {(kw["arm"], kw["membrane"]) for _, kw in MODEL_VARIANTS}
    assert combos == {(a, m) for a in ("surface", "midplane") for m in (True, False)}
