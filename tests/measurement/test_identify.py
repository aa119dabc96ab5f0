"""Identification against closed forms: the plate model on the infinite plate, the variants, a two-mode admittance.

Synthetic data are the closed forms written here (the plate model from the infinite-plate mobility and the
patch's own electromechanics; the modal sum term by term) with seeded 1 % noise on each part of ``Y``.
"""

import math
import warnings

import numpy as np
import pytest

from shuntcircuit.config import benchmark_config
from shuntcircuit.measurement.identify import (
    PeakPickingWarning,
    fit_modal,
    fit_plate_model,
    identify_patch,
    noise_estimate,
)
from shuntcircuit.measurement.readers import MeasuredAdmittance
from shuntcircuit.mechanics.mobility.infinite import line_moment_mobility_infinite
from shuntcircuit.transducer.piezo import MODEL_VARIANTS

CFG = benchmark_config()
PLATE = CFG.plate
PATCH = CFG.piezo_patches()[0]
F = np.geomspace(195.0, 6000.0, 400)
W = 2 * np.pi * F
Y_L = line_moment_mobility_infinite(PLATE, PATCH.geometry, F)
NOISE = 0.01


def plate_y(C, td, g, K):
    # written out: j w C (1 - j td) + g^2 Y_L / (1 + K Y_L / (j w))
    return 1j * W * C * (1 - 1j * td) + g**2 * Y_L / (1 + K * Y_L / (1j * W))


def noisy(Y, seed, noise=NOISE):
    rng = np.random.default_rng(seed)
    return Y * (1 + noise * (rng.standard_normal(Y.size) + 1j * rng.standard_normal(Y.size)))


def test_plate_model_exact_data_recovered():
    em = PATCH.electromechanics(PLATE)
    truth = (em.capacitance_blocked, 0.015, em.gamma, em.stiffness)
    r = fit_plate_model(MeasuredAdmittance(f=F, Y=plate_y(*truth)), Y_L, sigma_rel=NOISE, bootstrap=0)
    np.testing.assert_allclose(r.values, truth, rtol=1e-6)
    assert r.chi2_reduced < 1e-8


def test_plate_model_one_percent_noise():
    em = PATCH.electromechanics(PLATE)
    truth = np.array([em.capacitance_blocked, 0.015, em.gamma, em.stiffness])
    Y = noisy(plate_y(*truth), seed=7)
    r = fit_plate_model(MeasuredAdmittance(f=F, Y=Y), Y_L, sigma_rel=NOISE, bootstrap=10, seed=1)
    # chi^2 of 2n - 4 = 796 degrees of freedom: 1 within 5 of its standard deviations sqrt(2 / 796)
    assert abs(r.chi2_reduced - 1) < 5 * math.sqrt(2 / 796)
    # each parameter within 4 of its stated standard errors, and the stated errors small
    assert np.all(np.abs(r.values - truth) < 4 * r.stderr)
    rel = r.stderr / np.abs(truth)
    assert rel[0] < 2e-3 and rel[2] < 0.02 and r.stderr[1] < 1e-3
    assert abs(r.capacitance_blocked / truth[0] - 1) < 0.003
    assert abs(r.gamma / truth[2] - 1) < 0.03
    em_fit = r.electromechanics()
    assert em_fit.capacitance_blocked == r.capacitance_blocked and em_fit.stiffness == r.stiffness
    assert r.covariance.shape == (4, 4)
    np.testing.assert_allclose(np.sqrt(np.diag(r.covariance)), r.stderr, rtol=1e-9)
    d = r.as_dict()
    assert {"C_b", "C_b_stderr", "gamma_stderr", "K_stderr", "variant_chi2"} <= set(d)


def test_noise_estimate_from_scatter():
    em = PATCH.electromechanics(PLATE)
    Y = noisy(plate_y(em.capacitance_blocked, 0.0, em.gamma, em.stiffness), seed=3)
    assert noise_estimate(MeasuredAdmittance(f=F, Y=Y)) == pytest.approx(NOISE, rel=0.12)


@pytest.mark.parametrize("k", range(len(MODEL_VARIANTS)))
def test_closest_variant_named(k):
    # data from variant k (independent of the fit's start, which is the K search), 1 % noise
    name, kw = MODEL_VARIANTS[k]
    em = PATCH.electromechanics(PLATE, **kw)
    Y = noisy(plate_y(em.capacitance_blocked, 0.01, em.gamma, em.stiffness), seed=11 + k)
    r = identify_patch(MeasuredAdmittance(f=F, Y=Y), PLATE, PATCH, bootstrap=0, subbands=0)
    assert r.closest_variant == name
    assert r.variant_chi2[name] < 1.5
    # every other variant worse by at least 0.3 x (2n - 1) = 240 in chi^2 (noise alone: about 1.4 +- 1.7)
    assert all(c > r.variant_chi2[name] + 0.3 for n, c in r.variant_chi2.items() if n != name)


def test_plate_model_bad_input():
    m = MeasuredAdmittance(f=F, Y=plate_y(1e-7, 0, 0.01, 1e3))
    with pytest.raises(ValueError, match="mobility must give"):
        fit_plate_model(m, Y_L[:-1])
    with pytest.raises(TypeError, match="MeasuredAdmittance"):
        fit_plate_model(F, Y_L)
    with pytest.raises(ValueError, match="does not look like a patch"):
        fit_plate_model(MeasuredAdmittance(f=F, Y=-m.Y), Y_L, sigma_rel=0.01)  # a negative capacitance


# --- modal fit --------------------------------------------------------------------------------------------
C_INF, TAN_D = 20e-9, 0.02
# mode 1 split well above its bandwidth (k2 = 0.05 > 4 zeta = 0.04); mode 2 below it (0.03 < 0.08)
MODES = [(1000.0, 0.01, 0.05), (3000.0, 0.02, 0.03)]
FM = np.geomspace(100.0, 2.0e4, 400)


def two_mode(f):
    s = 2j * np.pi * f
    Y = s * C_INF * (1 - 1j * TAN_D)
    for f0, z, k2 in MODES:
        w0 = 2 * np.pi * f0
        Y = Y + s * C_INF * k2 * w0**2 / (s**2 + 2 * z * w0 * s + w0**2)
    return Y


def peak_picked_k2(f, Y, near):
    """k^2 = (f_a^2 - f_r^2) / f_r^2 from the max and the next min of abs(Y) (the classical reading)."""
    i = np.argmin(np.abs(f - near))
    win = slice(max(i - 80, 0), i + 80)
    fw, a = f[win], np.abs(Y[win])
    r = np.argmax(a)
    fa = fw[r + np.argmin(a[r:])]
    return (fa**2 - fw[r] ** 2) / fw[r] ** 2


@pytest.mark.parametrize("n_modes", [2, None])
def test_modal_fit_two_modes(n_modes):
    Y = noisy(two_mode(FM), seed=5)
    with pytest.warns(PeakPickingWarning, match="3e\\+03 Hz|2999|3000"):
        r = fit_modal(MeasuredAdmittance(f=FM, Y=Y), n_modes, sigma_rel=NOISE)
    assert len(r.modes) == 2
    assert r.C_inf == pytest.approx(C_INF, rel=1e-3)
    assert r.tan_delta == pytest.approx(TAN_D, abs=1e-3)
    for m, (f0, z, k2) in zip(r.modes, MODES, strict=True):
        assert m.f_Hz == pytest.approx(f0, rel=2e-3)
        assert m.zeta == pytest.approx(z, rel=0.05)
        assert m.k2 == pytest.approx(k2, rel=0.02)
        assert abs(m.k2 - k2) < 4 * m.k2_stderr
    assert [m.peak_picking_misleading for m in r.modes] == [False, True]
    assert abs(r.chi2_reduced - 1) < 0.2


def test_peak_picking_misleads_where_warned():
    # the independent reading: right for the well-split mode, far off for the warned one
    f = np.geomspace(100.0, 2.0e4, 20001)
    Y = two_mode(f)
    assert peak_picked_k2(f, Y, 1000.0) == pytest.approx(0.05, rel=0.15)
    assert abs(peak_picked_k2(f, Y, 3000.0) / 0.03 - 1) > 0.3


def test_modal_fit_no_warning_when_split():
    f = np.geomspace(300.0, 3000.0, 300)
    s = 2j * np.pi * f
    w0 = 2 * np.pi * 1000.0
    Y = s * C_INF + s * C_INF * 0.05 * w0**2 / (s**2 + 2 * 0.005 * w0 * s + w0**2)
    with warnings.catch_warnings():
        warnings.simplefilter("error", PeakPickingWarning)
        r = fit_modal(MeasuredAdmittance(f=f, Y=noisy(Y, seed=2)), 1, sigma_rel=NOISE)
    assert r.modes[0].k2 == pytest.approx(0.05, rel=0.02) and not r.warnings


def test_modal_fit_too_many_modes_asked():
    f = np.geomspace(100.0, 500.0, 100)
    with pytest.raises(ValueError, match="asked for 3 modes"):
        fit_modal(MeasuredAdmittance(f=f, Y=2j * np.pi * f * C_INF * (1 - 0.01j)), 3, sigma_rel=0.01)


def test_modal_fit_under_model_error_takes_the_spread_over_refits():
    # dielectric dispersion (C falling 5 % per e-fold of frequency) is not in the modal model: chi^2 >> 1, so each
    # standard error is at least how far the same mode moves when fitted otherwise (refits here, one by one)
    rng = np.random.default_rng(1)
    f = np.geomspace(300.0, 3000.0, 200)
    s, w0 = 2j * np.pi * f, 2 * np.pi * 1000.0
    Y = s * C_INF * (1 - 0.05 * np.log(f / 1000.0)) * (1 - 0.01j)
    Y = Y + s * C_INF * 0.05 * w0**2 / (s**2 + 2 * 0.01 * w0 * s + w0**2)
    Y = Y * (1 + 1e-3 * (rng.standard_normal(f.size) + 1j * rng.standard_normal(f.size)))
    r = fit_modal(MeasuredAdmittance(f=f, Y=Y), 1, sigma_rel=1e-3, warn=False)
    assert r.chi2_reduced > 100 and r.spread_methods is not None
    k2 = r.modes[0].k2
    refits = [
        fit_modal(MeasuredAdmittance(f=f[k], Y=Y[k]), 1, sigma_rel=1e-3, warn=False)
        for k in (slice(20, None), slice(None, -20))
    ]
    two = fit_modal(MeasuredAdmittance(f=f, Y=Y), 2, sigma_rel=1e-3, warn=False)
    moved = [abs(x.modes[0].k2 - k2) for x in refits] + [
        abs(min(two.modes, key=lambda m: abs(m.f_Hz - 1000.0)).k2 - k2)
    ]
    assert r.modes[0].k2_stderr >= max(moved) * (1 - 1e-9)
    assert r.modes[0].k2_stderr > 1.1 * math.sqrt(r.covariance[4, 4])  # the covariance alone says less
    # without model error no spread is taken
    clean = s * C_INF * (1 - 0.01j) + s * C_INF * 0.05 * w0**2 / (s**2 + 2 * 0.01 * w0 * s + w0**2)
    c = fit_modal(MeasuredAdmittance(f=f, Y=noisy(clean, seed=3)), 1, sigma_rel=NOISE, warn=False)
    assert c.spread_methods is None and c.modes[0].k2_stderr == pytest.approx(math.sqrt(c.covariance[4, 4]))
