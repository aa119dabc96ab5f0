"""Degenerate inputs of the argument-principle checks: coincident grid points, NaN, loops the grid cannot decide.

The bug: on a plate with a rational aspect ratio the natural frequencies are in integer ratios, so the grid
points that :func:`nyquist_check_multi` adds around each lightly damped resonance (``f0 (1 + k zeta)``) of
different modes can land one or two ulps apart; three of them have the same ``log f`` and the drift
tracker's second difference divided 0 by 0 (a NaN that silently switched off its refinement there).

Expected values come from independent routes: closed forms (the high-frequency limit ``C_tot / C_b`` and the
DC limit with the bonded capacitance of ``Patch.capacitance_bonded``), the eigenvalues of the state space
``coupled.LoopModel`` on the same modal basis, and the roots of characteristic polynomials.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import replace

import numpy as np
import pytest
from _helpers import FunctionSource, capacitor_source_matrix, diagonal_source_matrix

from shuntcircuit.circuits.oneport import C, L, R
from shuntcircuit.mechanics.plate import PatchGeometry, Plate
from shuntcircuit.stability import coupled
from shuntcircuit.stability import nyquist_matrix as nm
from shuntcircuit.stability.nyquist import (
    F_RESOLUTION,
    capacitor_source,
    format_drift_range,
    nyquist_check,
    winding_count,
)
from shuntcircuit.transducer.piezo import Patch

CP = 100e-9

# 0.4 x 0.3 m: omega_mn ~ 9 m^2 + 16 n^2, so (5, 4) and (3, 5) are degenerate (481) and (6, 3) (468) times
# 1 + 4 zeta with zeta = 13 / (4 * 468) = 1 / 144 is 481 again: three grid points within two ulps
DEGENERATE = Plate(0.4, 0.3, 3e-3, 70e9, 0.33, 2700.0, 1.0 / 72.0)
PATCH = Patch(PatchGeometry(0.124, 0.111, 0.03), 0.2e-3)


@pytest.fixture(scope="module")
def degenerate():
    """LoopModel and PlateSourceMatrix on the same basis: 27 plate modes (to 1 % above f_54) + 1 residual."""
    f_cut = 1.01 * float(DEGENERATE.natural_frequencies(5, 4))
    model = coupled.LoopModel(DEGENERATE, [PATCH], f_cut=f_cut)
    return model, nm.plate_source_matrix(DEGENERATE, [PATCH], basis=model.basis)


def _naive_grid(source, n_points=4000, f_min=1e-3, f_max=1e9):
    """The grid as it was built before the fix: np.unique of the log grid and the resonance hints."""
    spacing = math.log(f_max / f_min) / (n_points - 1)
    f0, width = source.resonances
    hints = nm._hint_points(f0, width, f_min, f_max, spacing)
    return np.unique(np.concatenate([np.geomspace(f_min, f_max, n_points), hints]))


def _equal_log_triples(f):
    t = np.log(f)
    return np.flatnonzero(t[2:] == t[:-2])


def _growing(model, shunt, Cp, n_neutral):
    """Poles with Re > 0 of the state space, the n_neutral smallest (conserved charge at s = 0) excluded."""
    P = model.poles([shunt], Cp=Cp)
    order = np.argsort(np.abs(P))
    assert np.all(np.abs(P[order[:n_neutral]]) <= 1e-9 * np.abs(P).max())
    keep = np.ones(P.size, dtype=bool)
    keep[order[:n_neutral]] = False
    return int(np.sum(P[keep].real > 0))


def test_the_degenerate_plate_has_coincident_grid_points(degenerate):
    # the precondition of the tests below (the case that divided 0 by 0): exact frequencies in integer ratios
    _, Ys = degenerate
    f_54, f_35, f_63 = (float(DEGENERATE.natural_frequencies(m, n)) for m, n in ((5, 4), (3, 5), (6, 3)))
    assert f_35 == pytest.approx(f_54, rel=1e-14)
    assert f_63 * (1 + 4 / 144) == pytest.approx(f_54, rel=1e-14)
    assert _equal_log_triples(_naive_grid(Ys)).size > 0


@pytest.mark.parametrize("kind", ["parallel", "series"])
def test_coincident_resonances_drift_range_matches_closed_form_and_state_space(degenerate, kind):
    model, Ys = degenerate
    Cb = float(Ys.Cp[0])
    c_lf = PATCH.capacitance_bonded(DEGENERATE)  # the static formula, not the modal basis
    if kind == "parallel":  # C_tot = 0.1 Cb: the high-frequency limit bounds the drift at -0.1
        shunt, n_neutral, expected = C(-0.9 * Cb) | R(1e4), 0, (0.9 - 1.0, math.inf)
    else:  # DC limit: Cb (1 + delta) + (C_lf - Cb) - 1.05 C_lf = 0; Y_sh -> 1/R: the HF limit is Cb, delta -1
        shunt, n_neutral, expected = R(100.0) + C(-1.05 * c_lf), 1, (-1.0, 0.05 * c_lf / Cb)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a RuntimeWarning (the 0/0) fails the test
        r = nm.nyquist_check_multi(Ys, [shunt], 1e9)
    assert r.status == "stable" and r.notes == ()
    assert r.n_rhp_zeros == _growing(model, shunt, Cb, n_neutral) == 0
    assert r.drift_range == pytest.approx(expected, rel=1e-9)
    # no two grid points closer than the resolution (the coincident hints are merged)
    assert np.all(r.f[1:] > r.f[:-1] * (1 + F_RESOLUTION))
    # the state space on the same basis, just inside and just outside the finite bound, and far inside the
    # unbounded side
    for bound in r.drift_range:
        if math.isfinite(bound) and bound > -1.0:
            assert _growing(model, shunt, Cb * (1 + 0.99 * bound), n_neutral) == 0
            assert _growing(model, shunt, Cb * (1 + 1.01 * bound), n_neutral) > 0
        elif bound == math.inf:
            assert _growing(model, shunt, Cb * 1.5, n_neutral) == 0


def _one_mode(Cb, c, f_mode, zeta):
    W = 2 * math.pi * f_mode

    def Y(f):
        s = 2j * np.pi * np.asarray(f, dtype=float)
        return s * Cb + s * c * W**2 / (s**2 + 2 * zeta * W * s + W**2)

    return Y, W


def test_ulp_adjacent_resonances_of_a_one_mode_host_match_polynomial_roots():
    # the same degenerate grid built directly: the source reports its resonance three times, one ulp apart
    Cb, c, f_mode, zeta = CP, 0.05 * CP, 500.0, 0.002
    Y, W = _one_mode(Cb, c, f_mode, zeta)
    src = diagonal_source_matrix([Y], Cb, C_static=[Cb + c])
    f1 = np.nextafter(f_mode, math.inf)
    src.resonances = (np.array([f_mode, f1, np.nextafter(f1, math.inf)]), np.full(3, zeta))
    assert _equal_log_triples(_naive_grid(src)).size > 0
    # series R + Cn, Cn = -b (Cb + c): F D (1 + s R Cn) / s = [Cb (1 + s R Cn) + Cn] D + c W^2 (1 + s R Cn),
    # D = s^2 + 2 zeta W s + W^2, for a blocked capacitance Cb (1 + delta)
    Rs, b = 200.0, 1.03
    Cn = -b * (Cb + c)
    D = np.array([1.0, 2 * zeta * W, W**2])

    def n_rhp(delta):
        Cd = Cb * (1 + delta)
        poly = np.polyadd(np.polymul(np.array([Cd * Rs * Cn, Cd + Cn]), D), c * W**2 * np.array([Rs * Cn, 1.0]))
        return int(np.sum(np.roots(poly).real > 0))

    hi = (b - 1) * (Cb + c) / Cb  # the DC limit Cb (1 + delta) + c + Cn = 0, closed form
    assert n_rhp(0.0) == 0 and n_rhp(0.99 * hi) == 0 and n_rhp(1.01 * hi) > 0
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        r = nm.nyquist_check_multi(src, R(Rs) + C(Cn), 1e9)
    assert r.status == "stable" and r.n_rhp_poles == 1 and r.n_rhp_zeros == 0 and r.notes == ()
    assert r.drift_range == pytest.approx((-1.0, hi), rel=1e-9)
    assert r.drift_frequencies == (math.inf, 0.0)


# ------------------------------------------------------------------------------------- NaN is an error


def _nan_after(source, n_calls):
    """``source`` that returns NaN from its ``n_calls``-th call on (e.g. in the drift tracking only)."""
    calls = [0]

    def fn(f):
        calls[0] += 1
        Y = np.array(source(f), dtype=complex)
        if calls[0] > n_calls:
            Y[:] = np.nan
        return Y

    return FunctionSource(fn, source.Cp, getattr(source, "C_static", None))


def test_nan_in_the_source_raises_instead_of_giving_a_verdict():
    # a resonator with negative resistance (P = 2) on a capacitor: its drift bound is a finite-frequency
    # crossing, which the tracker bisects (new source evaluations after the Nyquist grid)
    Lr, Cr, R2, G = 1.0, 10e-9, 100.0, 1 / 200
    den = np.array([Lr * Cr, -R2 * Cr, 1.0])
    shunt = (np.polyadd(G * den, [Cr, 0.0]), den)
    base = capacitor_source_matrix([CP])
    ok = nm.nyquist_check_multi(base, shunt, 1e9)  # the same loop without the NaN
    assert ok.status == "stable" and 0 < ok.drift_frequencies[1] < math.inf
    # NaN from the first call on the Nyquist grid (the winding count), or only after it (the drift bounds)
    for n_calls in (1, 2):
        with pytest.raises(FloatingPointError, match=r"nyquist_check_multi.*not finite at [0-9.e+-]+ Hz"):
            nm.nyquist_check_multi(_nan_after(base, n_calls), shunt, 1e9)

    def nan_one_patch(f):
        out = 2j * np.pi * np.asarray(f, dtype=float) * CP
        return np.where(np.asarray(f) > 1e3, np.nan, out)

    with pytest.raises(FloatingPointError, match=r"nyquist_check: Y_s \+ Y_sh is not finite at [0-9.e+-]+ Hz"):
        nyquist_check(nan_one_patch, C(-0.9 * CP) | R(1e3), 1e9, Cp=CP)


def test_nan_in_a_winding_or_a_drift_bound_is_never_a_verdict():
    H = np.ones(10, dtype=complex)
    H[4] = np.nan
    with pytest.raises(FloatingPointError, match="H .* not finite at 5 Hz"):
        winding_count(H, 0, 0, 1.0, 1e-9, [], f=np.arange(1.0, 11.0), check="test")
    with pytest.raises(FloatingPointError, match="closeness"):
        winding_count(np.ones(10, dtype=complex), 0, 0, math.nan, 1e-9, [])
    with pytest.raises(FloatingPointError, match="NaN"):
        format_drift_range((math.nan, math.nan))
    # AsBuiltCheck refuses a result with a NaN bound (it used to print "drift range +nan .. +nan")
    from shuntcircuit.stability.as_built import AsBuiltCheck

    good = nm.nyquist_check_multi(capacitor_source_matrix([CP]), C(-0.9 * CP) | R(1e3), 1e9)
    assert AsBuiltCheck(models=((None, None),), results=(good,), drift=0.05, margin=0.002).stable
    for bad in (
        replace(good, drift_range=(math.nan, math.nan)),
        replace(good, drift_range=(-0.1, math.nan)),
        replace(good, drift_frequencies=(math.nan, math.nan)),  # a finite bound without its frequency
        replace(good, winding=math.nan),
    ):
        with pytest.raises(FloatingPointError, match="AsBuiltCheck"):
            AsBuiltCheck(models=((None, None),), results=(bad,), drift=0.05, margin=0.002)


# ------------------------------------------------------------------ what the grid cannot decide: unconfirmed


def test_a_double_zero_at_dc_is_unconfirmed_in_both_checks():
    # R + C(-Cp) on Cp: F = s Cp + s Cn / (1 + s R Cn) = -s^2 R Cp^2 / (1 - s R Cp): a double zero at s = 0
    # (one conserved-charge zero, one more: marginal, not stable), closed form
    shunt = R(100.0) + C(-CP)
    r1 = nyquist_check(capacitor_source(CP), shunt, 1e9, Cp=CP)
    rN = nm.nyquist_check_multi(capacitor_source_matrix([CP]), shunt, 1e9)
    for r in (r1, rN):
        assert r.status == "unconfirmed" and not r.stable and r.notes
        assert r.drift_range is None and r.drift_frequencies is None


def test_a_shunt_pole_on_the_axis_is_unconfirmed():
    # lossless series L C shunt: Y_sh = s C / (1 + s^2 L C), poles at +/- j / sqrt(L C) on the contour; the loop
    # zeros s^2 = -(Cp + C) / (Cp L C) are on the axis too (closed form): never "stable"
    Ls, Cs = 1e-3, 50e-9
    shunt = L(Ls) + C(Cs)
    f_pole = 1 / (2 * math.pi * math.sqrt(Ls * Cs))
    for r in (
        nyquist_check(capacitor_source(CP), shunt, 1e9, Cp=CP),
        nm.nyquist_check_multi(capacitor_source_matrix([CP]), shunt, 1e9),
    ):
        assert r.status == "unconfirmed" and r.drift_range is None
        assert any("pole on the j omega axis" in n and f"{f_pole:.6g}" in n for n in r.notes)


def test_a_critical_drift_at_zero_is_unconfirmed():
    # a locus of Phi through 0 at the nominal values is a loop zero on the axis: the drift tracker reports it as
    # undecided (no range), whatever the winding said. Forced here through the DC limit of the tracker itself:
    # the series shunt's c0 = -C_static exactly (the double zero at s = 0 of the test above, closed form)
    src = capacitor_source_matrix([CP])
    sd = [nm._shunt_data(R(100.0) + C(-CP), 0)]

    def F_of(f):
        F = src(f)
        F[:, 0, 0] += sd[0].Y(2j * np.pi * f)
        return F

    f = np.geomspace(1.0, 1e9, 200)
    rng, fr, _, notes, decided = nm._drift_range(f, F_of(f), np.array([CP]), np.array([CP]), sd, np.diag([CP]), F_of)
    assert not decided and rng is None and fr is None
    assert any("delta = 0" in n and "not decided" in n for n in notes)
