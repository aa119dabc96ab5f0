"""Argument-principle stability check (shuntcircuit.stability.nyquist) against closed forms and polynomial roots."""

from __future__ import annotations

import math

import numpy as np
import pytest

from shuntcircuit.circuits import realise
from shuntcircuit.circuits.oneport import C, R
from shuntcircuit.circuits.topologies import eq38
from shuntcircuit.stability import coupled
from shuntcircuit.stability.nyquist import capacitor_source, nyquist_check

CP = 100e-9


@pytest.fixture(scope="module")
def benchmark_plate_patch():
    from shuntcircuit.config import benchmark_config

    cfg = benchmark_config()
    return cfg.plate, cfg.piezo_patches()[0]


EQ38_856 = dict(
    Ro=5332.859150079084,
    Lo1=4.14016767377089,
    Co=-2.4097488222754274e-08,
    Lo2=0.30675706732785596,
    Cn=-1.1828197065582645e-07,
)


@pytest.mark.parametrize("ratio", [0.5, 0.9, 0.99, 1.01, 1.1, 2.0])
def test_parallel_nc_on_capacitor_bound_is_cp(ratio):
    # F = s (Cp + Cn) + G: one zero at -G/(Cp + Cn), in the RHP iff |Cn| > Cp
    r = nyquist_check(capacitor_source(CP), C(-ratio * CP) | R(1e3), 1e9, Cp=CP)
    assert r.n_rhp_poles == 0
    assert r.n_rhp_zeros == (1 if ratio > 1 else 0)
    assert r.status == ("unstable" if ratio > 1 else "stable")
    assert r.order_at_zero == 0


@pytest.mark.parametrize("ratio", [0.5, 0.9, 0.99, 1.01, 1.1, 2.0])
def test_series_nc_on_capacitor_bound_is_cp(ratio):
    # F = s [Cp (1 + s R Cn) + Cn] / (1 + s R Cn): zero at (Cp + Cn) / (R Cp |Cn|) (RHP iff |Cn| < Cp), and
    # the shunt's own pole at 1 / (R |Cn|) is always in the RHP (P = 1)
    Cn = -ratio * CP
    r = nyquist_check(capacitor_source(CP), R(100.0) + C(Cn), 1e9, Cp=CP)
    assert r.n_rhp_poles == 1
    z = -(CP + Cn) / (100.0 * CP * Cn)
    assert r.n_rhp_zeros == (1 if z > 0 else 0)
    assert r.status == ("unstable" if ratio < 1 else "stable")
    assert r.order_at_zero == 1


def _single_mode_source(Cb, c_mode, f_mode, zeta):
    """Y_s = s Cb + s c_mode W^2 / (s^2 + 2 zeta W s + W^2): a patch on a one-mode host (K = 0)."""
    W = 2 * math.pi * f_mode

    def Y(f):
        s = 2j * np.pi * np.asarray(f, dtype=float)
        return s * Cb + s * c_mode * W**2 / (s**2 + 2 * zeta * W * s + W**2)

    poly = np.array([1.0, 2 * zeta * W, W**2])
    return Y, poly, W


def test_single_mode_host_with_as_built_eq38_matches_polynomial_roots():
    # the loop's characteristic polynomial (s Cb p + c W^2 s) D + N p (p the mode's), roots by numpy: the
    # independent count of growing modes; cases on both sides
    built = realise(eq38(**EQ38_856), A0=1e5, GBW=1e6)
    num, den = built.admittance_polynomials()
    Cb = 124.63e-9
    counts = []
    for f_mode in (300.0, 2881.0, 6000.0, 5e4):
        for c_mode in (2e-9, 11.5e-9):
            Y, p, W = _single_mode_source(Cb, c_mode, f_mode, 0.02)
            char = np.polyadd(
                np.polymul(np.polyadd(Cb * np.polymul([1.0, 0.0], p), [c_mode * W**2, 0.0]), den), np.polymul(num, p)
            )
            roots = np.roots(char)
            z_roots = int(np.sum(roots.real > 1e-6 * np.abs(roots).max()))
            r = nyquist_check(Y, built, 1e9, Cp=Cb)
            assert not r.notes
            assert r.n_rhp_zeros == z_roots, (f_mode, c_mode, r.winding, roots[roots.real > 0])
            counts.append(z_roots)
    assert min(counts) == 0 and max(counts) >= 2  # the cases test both verdicts


@pytest.mark.slow
def test_modal_plate_with_residual_mode_matches_state_space(benchmark_plate_patch):
    # the coupled model (modes to 1.5 kHz + residual mode) as a source: same growing pair as its eigenvalues
    plate, patch = benchmark_plate_patch
    built = realise(eq38(**EQ38_856), A0=1e5, GBW=1e6)
    model = coupled.LoopModel(plate, [patch], f_cut=1500.0)
    b, Cb = model.basis, float(model.Cp[0])
    g, K, zeta = float(model.gamma[0]), float(model.stiffness[0]), plate.eta / 2
    psi2, Om = b.psi[:, 0] ** 2, b.omega

    def Y(f):
        s = 2j * np.pi * np.asarray(f, dtype=float)
        out = np.empty(s.shape, complex)
        for i in range(0, s.size, 1000):
            ss = s[i : i + 1000, None]
            YL = ss[:, 0] * (psi2 / (b.mass * (ss**2 + 2 * zeta * Om * ss + Om**2))).sum(1)
            out[i : i + 1000] = ss[:, 0] * Cb + g**2 * YL / (1 + K * YL / ss[:, 0])
        return out

    poles = model.poles([built])
    n_growing = int(np.sum(poles.real > 1e-3))
    assert n_growing == 2
    r = nyquist_check(Y, built, 1e8, Cp=Cb)
    assert r.n_rhp_zeros == n_growing and r.status == "unstable"


def test_bad_inputs_and_unconfirmed_range():
    src = capacitor_source(CP)
    with pytest.raises(ValueError, match="f_max"):
        nyquist_check(src, C(-0.5 * CP) | R(1e3), -1.0, Cp=CP)
    with pytest.raises(ValueError, match="f_min"):
        nyquist_check(src, C(-0.5 * CP) | R(1e3), 10.0, Cp=CP, f_min=100.0)
    with pytest.raises(TypeError, match="source"):
        nyquist_check(1.0, C(-0.5 * CP) | R(1e3), 1e6, Cp=CP)
    with pytest.raises(ValueError, match="Cp"):
        nyquist_check(src, C(-CP), 1e6, Cp=CP)
    # a range that stops before the op-amps' poles is not resolved, never "stable"
    built = realise(eq38(**EQ38_856), A0=1e5, GBW=1e6)
    r = nyquist_check(capacitor_source(124.63e-9), built, 1e4, Cp=124.63e-9)
    assert r.status == "unconfirmed" and not r.stable


# ------------------------------------------------------------------ drift range (exact crossing criterion)


@pytest.mark.parametrize("ratio", [0.5, 0.9, 0.99])
def test_drift_range_parallel_nc_on_capacitor_closed_form(ratio):
    # F(delta) = s (Cp (1 + delta) - ratio Cp) + G: stable iff delta > ratio - 1; no upper bound (DC path)
    r = nyquist_check(capacitor_source(CP), C(-ratio * CP) | R(1e3), 1e9, Cp=CP)
    lo, hi = r.drift_range
    assert lo == pytest.approx(ratio - 1.0, rel=1e-9, abs=1e-12)
    assert hi == math.inf
    assert r.drift_frequencies[0] == math.inf
    assert r.stable_for(0.9 * (1 - ratio)) and not r.stable_for(1.1 * (1 - ratio))


def test_an_unstable_loop_has_no_drift_range_and_says_so():
    # |Cn| = 1.05 Cp in parallel: Cp + Cn < 0, a real pole at +G/|Cp + Cn| (closed form); there is no range,
    # and the absent value is None, as in the N-patch check (never a pair of NaNs)
    from shuntcircuit.stability.nyquist import format_drift_range

    r = nyquist_check(capacitor_source(CP), C(-1.05 * CP) | R(1e3), 1e9, Cp=CP)
    assert r.status == "unstable" and r.n_rhp_zeros == 1
    assert r.drift_range is None and r.drift_frequencies is None
    assert not r.stable_for(0.0)
    assert format_drift_range(r.drift_range) == "none (not stable)"
    assert format_drift_range((-0.0544, 0.0545), percent=True) == "-5.44% .. +5.45%"


@pytest.mark.parametrize("ratio", [1.01, 1.1, 2.0])
def test_drift_range_series_nc_on_capacitor_closed_form(ratio):
    # zero at (Cp (1 + delta) - ratio Cp) / (...): stable iff delta < ratio - 1; the high-frequency limit of
    # Phi is 1 (the series resistor), so the lower bound is delta = -1 (Cp -> 0)
    r = nyquist_check(capacitor_source(CP), R(100.0) + C(-ratio * CP), 1e9, Cp=CP)
    lo, hi = r.drift_range
    assert hi == pytest.approx(ratio - 1.0, rel=1e-6)
    assert lo == pytest.approx(-1.0, rel=1e-9)
    assert r.drift_frequencies == (math.inf, 0.0)


def test_drift_range_single_mode_host_matches_polynomial_roots():
    # as-built Eq. (38) on a one-mode host: the loop just inside the reported drift range has no growing
    # root of the characteristic polynomial, just outside it has some (independent: numpy roots)
    built = realise(eq38(**EQ38_856), A0=1e5, GBW=1e6)
    num, den = built.admittance_polynomials()
    Cb, c_mode, f_mode = 124.63e-9, 11.5e-9, 300.0
    Y, p, W = _single_mode_source(Cb, c_mode, f_mode, 0.02)

    def growing(delta):
        Cd = Cb * (1 + delta)
        char = np.polyadd(
            np.polymul(np.polyadd(Cd * np.polymul([1.0, 0.0], p), [c_mode * W**2, 0.0]), den), np.polymul(num, p)
        )
        roots = np.roots(char)
        return int(np.sum(roots.real > 1e-9 * np.abs(roots).max()))

    r = nyquist_check(Y, built, 1e9, Cp=Cb)
    assert r.stable and growing(0.0) == 0
    lo, hi = r.drift_range
    assert -0.2 < lo < 0 < hi < 0.2  # both bounds finite: the test probes both sides
    for bound in (lo, hi):
        assert growing(bound * 0.99) == 0
        assert growing(bound * 1.01) > 0


def test_tabulated_source_matches_direct_and_refuses_outside(benchmark_plate_patch):
    from shuntcircuit.stability.nyquist import patch_source, tabulated_source
    from shuntcircuit.transducer import target

    plate, patch = benchmark_plate_patch
    Cb = target.blocked_capacitance(plate, patch)
    src = patch_source(plate, patch)
    fg = np.geomspace(1e-2, 1e6, 600)
    tab = tabulated_source(fg, src(fg), Cb)
    ft = np.geomspace(0.02, 1e5, 211)
    Yd = src(ft)
    err = np.abs(tab(ft) - Yd) / np.abs(Yd - 2j * np.pi * ft * Cb)  # relative to the plate's share
    assert err.max() < 1e-4
    with pytest.raises(ValueError, match="tabulated range"):
        tab(np.array([2e6]))
    tail = tabulated_source(fg, src(fg), Cb, tail_exponent=0.5)
    f_hi = np.array([1e6, 4e6])
    ratio = tail(f_hi) / (2j * np.pi * f_hi * Cb) - 1
    assert ratio[1] == pytest.approx(ratio[0] / 2.0, rel=1e-12)  # (1 MHz / 4 MHz)^(1/2)
    with pytest.raises(ValueError, match="Cp"):
        tabulated_source(fg, src(fg), -1.0)
    with pytest.raises(ValueError, match="increasing"):
        tabulated_source(fg[::-1], src(fg)[::-1], Cb)


@pytest.mark.ngspice
def test_drift_bound_of_the_as_built_blocked_loop_is_confirmed_by_ngspice_transients():
    # the benchmark's recommended Eq. (38) values (inputs), NICs on 1 MHz single-pole op-amps, blocked patch:
    # just inside the reported lower drift bound ngspice's kicked response decays, just outside it grows at
    # the rate of the loop's own rightmost pole (stability.loop_poles, a third method)
    from _helpers import ngspice_transient  # the window from the loop poles

    from shuntcircuit.stability import loop as stability

    sh = eq38(Cn=-117.64148e-9, Co=-25.597008e-9, Lo1=3.9339795, Lo2=4.4770616e-3, Ro=6095.839)
    built = realise(sh, A0=1e5, GBW=1e6)
    Cp = 124.632e-9
    r = nyquist_check(capacitor_source(Cp), built, 1e9, Cp=Cp)
    lo = r.drift_range[0]
    assert -0.2 < lo < 0 and 1e3 < r.drift_frequencies[0] < 1e5  # a finite-frequency crossing (a pair)
    inside = ngspice_transient(built, Cp * (1 + 0.9 * lo))
    assert inside["verdict"] == "decaying"
    outside = ngspice_transient(built, Cp * (1 + 1.1 * lo))
    poles = stability.loop_poles(built, Cp * (1 + 1.1 * lo))
    assert outside["verdict"] == "growing"
    assert outside["growth_rate"] == pytest.approx(poles.real.max(), rel=0.05)
    assert abs(poles[np.argmax(poles.real)].imag) / (2 * np.pi) == pytest.approx(r.drift_frequencies[0], rel=0.05)


def test_drift_curve_closed_form_and_its_plot():
    # parallel NC -a Cp | R on a capacitor: Phi = 1 - a + 1 / (j omega R Cp), a vertical line at Re = 1 - a
    from shuntcircuit.plots.stability import plot_drift_criterion
    from shuntcircuit.stability.nyquist import drift_curve

    f = np.geomspace(1.0, 1e6, 50)
    phi = drift_curve(capacitor_source(CP), C(-0.9 * CP) | R(1e3), f, CP)
    np.testing.assert_allclose(phi, 0.1 + 1.0 / (2j * np.pi * f * 1e3 * CP), rtol=1e-12)
    fig = plot_drift_criterion([("NC", phi), ("again", phi)], 0.05)
    ax = fig.axes[0]
    segment = [ln for ln in ax.lines if list(ln.get_xdata()) == [-0.05, 0.05]]
    assert len(segment) == 1 and list(segment[0].get_ydata()) == [0.0, 0.0]
    assert len([ln for ln in ax.lines if len(ln.get_xdata()) == 50]) == 2
    import matplotlib.pyplot as plt

    plt.close(fig)
    with pytest.raises(ValueError, match="drift must lie in"):
        plot_drift_criterion([("NC", phi)], 0.3)
    with pytest.raises(ValueError, match="curves"):
        plot_drift_criterion([], 0.05)
