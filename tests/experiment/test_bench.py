"""The virtual bench, its files, and the round trip bench -> identification for every model variant.

Independent references: the static limit of the patch's admittance (``Patch.capacitance_bonded``, a closed form
of the patch model; the modal plate's static compliance is exact and diagonal), the noise level seen in the
data's own scatter, each variant's electromechanics as the truth the identification must recover, and for the
"others open" Schur complement two other routes: the open patches' stiffening folded into the plate model
(an open patch's moment is ``-(K + gamma^2 / Cp) Theta``), and the whole-system ngspice deck with those ports open.
"""

import numpy as np
import pytest

from shuntcircuit.config import benchmark_config
from shuntcircuit.experiment.bench import bench_admittance, bench_band, bench_truth, variant_by_name
from shuntcircuit.measurement.identify import identify_patch, noise_estimate
from shuntcircuit.measurement.preprocess import preprocess
from shuntcircuit.measurement.readers import read_measurement
from shuntcircuit.measurement.writers import write_measurement
from shuntcircuit.spice.system import OPEN, _ac_runs, build_system
from shuntcircuit.stability.nyquist_matrix import plate_source_matrix
from shuntcircuit.transducer.piezo import MODEL_VARIANTS

CFG = benchmark_config()


def test_static_limit_and_cable():
    # far below the first mode (about 6 Hz) Y / (j w) is the bonded static capacitance plus the cable
    f = np.array([0.01, 0.02])
    for k, (name, kw) in enumerate(MODEL_VARIANTS):
        m = bench_admittance(CFG, "P2", f, variant=k, noise=0.0, c_cable=100e-12)
        c = (m.Y / (2j * np.pi * f)).real
        expected = CFG.piezo_patches()[1].capacitance_bonded(CFG.plate, **kw) + 100e-12
        np.testing.assert_allclose(c, expected, rtol=1e-4, err_msg=name)


def test_noise_level_and_seed():
    f = np.geomspace(200.0, 3000.0, 600)
    a = bench_admittance(CFG, "P1", f, noise=0.01, seed=4)
    b = bench_admittance(CFG, "P1", f, noise=0.01, seed=4)
    np.testing.assert_array_equal(a.Y, b.Y)
    assert noise_estimate(a) == pytest.approx(0.01, rel=0.15)
    np.testing.assert_allclose(a.sigma / np.abs(a.Y), 0.01, rtol=0.1)


def test_bad_input():
    with pytest.raises(ValueError, match="configured patches"):
        bench_admittance(CFG, "P9")
    with pytest.raises(ValueError, match="variant must be"):
        variant_by_name("cantilever")
    with pytest.raises(ValueError, match="noise"):
        bench_admittance(CFG, "P1", [100.0], noise=-0.1)
    assert variant_by_name("surface arm, no")[0] == MODEL_VARIANTS[3][0]
    assert variant_by_name("2")[0] == MODEL_VARIANTS[2][0]


@pytest.mark.parametrize("fmt, ext", [("s1p", ".s1p"), ("csv", ".csv")])
def test_files_read_back(tmp_path, fmt, ext):
    m = bench_admittance(CFG, "P3", np.geomspace(200.0, 3000.0, 50), seed=1)
    path = write_measurement(tmp_path / f"P3{ext}", m, fmt)
    back = read_measurement(path)
    np.testing.assert_allclose(back.f, m.f, rtol=1e-14)
    np.testing.assert_allclose(back.Y, m.Y, rtol=1e-9)
    if fmt == "csv":
        np.testing.assert_allclose(back.sigma, m.sigma, rtol=1e-14)


@pytest.mark.parametrize("k", range(len(MODEL_VARIANTS)))
def test_bench_to_identification(k):
    # the goal: 1 % noise, finite modal plate, 100 pF cable de-embedded, the fit on the infinite-plate mobility
    name = MODEL_VARIANTS[k][0]
    m = bench_admittance(CFG, "P1", variant=k, noise=0.01, c_cable=100e-12, tan_delta=0.015, seed=20 + k)
    fit = identify_patch(preprocess(m, c_parallel=100e-12), CFG.plate, CFG.piezo_patches()[0], bootstrap=20, seed=k)
    truth = bench_truth(CFG, "P1", k)
    err_c = fit.capacitance_blocked / truth.capacitance_blocked - 1
    err_g = fit.gamma / truth.gamma - 1
    assert abs(err_c) < 0.003, (name, err_c)
    # gamma: over 12 seeds per variant the error is +1.2 to +1.35 % on average (the infinite plate's
    # hysteretic loss against the modal plate's viscous modal damping), std 0.5-0.7 %, largest 2.4 %: the 2 %
    # goal holds for most seeds, not all; 3 % is what holds for every seed seen (docs/identification.md)
    assert abs(err_g) < 0.03, (name, err_g)
    assert fit.closest_variant == name
    # the same damping mismatch lowers the loss tangent by about 2e-3 (docs/identification.md)
    assert fit.tan_delta == pytest.approx(0.015, abs=4e-3)
    # the stated uncertainty covers C_b's error; gamma's bias (above) is not covered by it (up to 3.5 of its
    # standard uncertainties here): a known limit, docs/identification.md
    assert abs(err_c) * truth.capacitance_blocked < 3 * fit.stderr[0]
    assert bench_band(CFG)[1] == 2 * CFG.band.f_max


# --- the others-open admittance, two more ways ----------------------------------------------------------------
F_OPEN = np.array([60.0, 150.0, 310.0])  # below, between and above the first modes, Hz
F_CUT = 500.0  # few retained modes: the ngspice deck stays small


def _parameters(variant):
    _, kw = variant_by_name(variant)
    ems = [p.electromechanics(CFG.plate, **kw) for p in CFG.piezo_patches()]
    return (np.array([getattr(e, a) for e in ems]) for a in ("capacitance_blocked", "gamma", "stiffness"))


@pytest.mark.parametrize("k", range(len(MODEL_VARIANTS)))
def test_others_open_is_the_plate_with_open_circuit_stiffening(k):
    # I_l = s Cp V_l - gamma s Theta_l = 0 for an open patch l, so its moment -gamma V_l - K Theta_l is
    # -(K + gamma^2 / Cp) Theta_l: the driven patch's short-circuit admittance on that plate is the measurement
    Cp, g, K = _parameters(k)
    d = 2  # P3
    K_open = K + g**2 / Cp
    K_open[d] = K[d]
    expected = plate_source_matrix(CFG.plate, CFG.piezo_patches(), f_cut=F_CUT, Cp=Cp, gamma=g, stiffness=K_open)
    y = expected(F_OPEN)[:, d, d] + 2j * np.pi * F_OPEN * 100e-12
    m = bench_admittance(CFG, "P3", F_OPEN, variant=k, noise=0.0, c_cable=100e-12, f_cut=F_CUT)
    np.testing.assert_allclose(m.Y, y, rtol=1e-12)
    # and the test can tell: with the other patches shorted instead the admittance differs by ~3e-4
    shorted = plate_source_matrix(CFG.plate, CFG.piezo_patches(), f_cut=F_CUT, Cp=Cp, gamma=g, stiffness=K)
    y_sc = shorted(F_OPEN)[:, d, d] + 2j * np.pi * F_OPEN * 100e-12
    assert np.max(np.abs(m.Y / y_sc - 1)) > 1e-4


@pytest.mark.ngspice
def test_others_open_against_the_whole_system_deck():
    # the same plate, patches and modal basis as one ngspice deck: port P2 driven by 1 V AC, the five others
    # open (only the deck's 1e12 ohm leak), the current read from the source
    k, d = 3, 1
    Cp, g, K = _parameters(k)
    basis = plate_source_matrix(CFG.plate, CFG.piezo_patches(), f_cut=F_CUT, Cp=Cp, gamma=g, stiffness=K).basis
    shunts = [OPEN] * len(CFG.patches)
    shunts[d] = None
    sd = build_system(CFG.plate, CFG.piezo_patches(), shunts, basis=basis, Cp=Cp, gamma=g, stiffness=K)
    (run,) = _ac_runs(sd.text, F_OPEN, [[f"alter @vp{d + 1}[acmag]=1"]], [f"i(vp{d + 1})"], 120.0)
    y_spice = -run[f"i(vp{d + 1})"]
    m = bench_admittance(CFG, "P2", F_OPEN, variant=k, noise=0.0, c_cable=0.0, f_cut=F_CUT)
    np.testing.assert_allclose(m.Y, y_spice, rtol=1e-9)
