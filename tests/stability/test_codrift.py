"""Co-drifting shunts (shuntcircuit.stability.codrift): the ratio criterion against closed forms and roots.

Second method throughout: ``numpy.roots`` of the loop's characteristic polynomial built by hand from the
source and shunt polynomials, at each drift of a grid.
"""

import math

import numpy as np
import pytest

from shuntcircuit.circuits.oneport import C, L, R
from shuntcircuit.stability import codrift as cd
from shuntcircuit.stability.nyquist import capacitor_source, nyquist_check

CP = 100e-9


def scanned_drift_range(source, shunt_of, f_max, *, Cp, deltas, n_bisect=20):
    """Reference route for any co-drift: ``nyquist_check`` on a grid of ``delta`` (source ``Y_s + s Cp delta``,
    shunt ``shunt_of(delta)``), each end of the stable run around 0 bisected ``n_bisect`` times."""
    grid = np.unique(np.asarray(deltas, float))

    def check(d):
        def Ys(f, d=d):
            f = np.asarray(f, dtype=float)
            return np.asarray(source(f), dtype=complex).reshape(f.shape) + 2j * np.pi * f * Cp * d

        return nyquist_check(Ys, shunt_of(float(d)), f_max, Cp=Cp * (1.0 + d))

    i0 = int(np.flatnonzero(grid == 0.0)[0])
    nominal = check(0.0)
    if not nominal.stable:
        return cd.CodriftResult(nominal.status, nominal, None, None, "scanned", nominal.notes)

    def end(step):
        i = i0
        while 0 <= i + step < grid.size:
            if not check(grid[i + step]).stable:
                a, b = grid[i], grid[i + step]
                for _ in range(n_bisect):
                    m = 0.5 * (a + b)
                    a, b = (m, b) if check(m).stable else (a, m)
                return float(0.5 * (a + b))
            i += step
        return float(grid[i])  # stable up to the end of the grid

    return cd.CodriftResult("stable", nominal, (end(-1), end(+1)), None, "scanned")


def trim_state_intervals(source, shunts, f_max, *, Cp):
    """Reference route for a trim schedule's stable intervals: ``affine_drift_check`` of each fixed state."""
    return [cd.affine_drift_check(source, sh, None, f_max, Cp=Cp) for sh in shunts]


def _max_real(P):
    r = np.roots(np.trim_zeros(np.asarray(P, float), "f"))
    r = r[np.abs(r) > 1e-9 * max(1.0, np.max(np.abs(r)))]  # the conserved-charge root at s = 0 is not a mode
    return float(np.max(r.real))


@pytest.mark.parametrize(
    ("tau", "expected"), [(0.0, (-0.05, math.inf)), (1.0, (-1.0, math.inf)), (1.2, (-math.inf, 0.05 / 0.14))]
)
def test_tracking_parallel_nc_with_resistor_closed_form(tau, expected):
    # Cp (1 + d) | -a Cp (1 + tau d) | R: one pole -G / C_tot, C_tot = Cp [(1 - a) + d (1 - a tau)]
    a, G = 0.95, 1e-3
    Y0, Y1 = cd.tracking_split(C(-a * CP) | R(1 / G), tau)
    res = cd.affine_drift_check(capacitor_source(CP), Y0, Y1, 1e8, Cp=CP)
    assert res.stable and res.method == "affine"
    for got, want in zip(res.drift_range, expected, strict=True):
        assert got == pytest.approx(want, rel=1e-9) if math.isfinite(want) else got == want
    for d in np.linspace(-0.9, 0.9, 37) + 0.013:  # second method: the root of s C_tot + G (off the ends)
        inside = res.drift_range[0] < d < res.drift_range[1]
        assert (_max_real([CP * (1 + d) - a * CP * (1 + tau * d), G]) < 0) == inside


def _bvd(Cp, Cm, Lm, Rm):
    """Patch-like source: Cp in parallel with a series Rm-Lm-Cm branch (no DC path)."""

    def Ys(f):
        s = 2j * np.pi * np.asarray(f, float)
        return s * Cp + s * Cm / (Lm * Cm * s**2 + Rm * Cm * s + 1)

    return Ys


BVD = dict(Cm=12e-9, Lm=2.0, Rm=30.0)


@pytest.mark.parametrize("tau", [0.0, 0.5, 1.5])
def test_bvd_source_with_a_tracking_nc_quadratic_closed_form(tau):
    # zeros: s = 0 and Cnet Lm Cm s^2 + Cnet Rm Cm s + (Cnet + Cm) = 0, Cnet = Cp (1 + d) + Cn (1 + tau d):
    # stable (same-sign coefficients) iff Cnet > 0 or Cnet < -Cm; from Cnet(0) > 0 the bound is Cnet = 0
    Cn = -0.9 * CP
    Cm, Lm, Rm = BVD["Cm"], BVD["Lm"], BVD["Rm"]
    res = cd.affine_drift_check(
        _bvd(CP, **BVD), (np.array([Cn, 0.0]), np.ones(1)), (np.array([tau * Cn, 0.0]), np.ones(1)), 1e8, Cp=CP
    )
    d_star = -(CP + Cn) / (CP + tau * Cn)
    want = (d_star, math.inf) if d_star < 0 else (-math.inf, d_star)
    assert res.stable
    for got, w in zip(res.drift_range, want, strict=True):
        assert got == pytest.approx(w, rel=1e-9) if math.isfinite(w) else got == w
    for d in np.linspace(-0.6, 0.6, 49):
        Cnet = CP * (1 + d) + Cn * (1 + tau * d)
        if abs(Cnet) < 1e-3 * CP or abs(Cnet + Cm) < 1e-3 * CP:  # marginal points
            continue
        disc = (Cnet * Rm * Cm) ** 2 - 4 * Cnet * Lm * Cm * (Cnet + Cm)
        roots = (-Cnet * Rm * Cm + np.array([1, -1]) * np.sqrt(complex(disc))) / (2 * Cnet * Lm * Cm)
        # second method: numpy.roots of s [Cnet (Lm Cm s^2 + Rm Cm s + 1) + Cm]
        P = np.polyadd(Cnet * np.array([Lm * Cm, Rm * Cm, 1.0, 0.0]), [Cm, 0.0])
        assert _max_real(P) == pytest.approx(float(np.max(roots.real)), rel=1e-6)
        # stable iff the coefficients share a sign; the stable run around 0 is Cnet > 0
        assert (np.max(roots.real) < 0) == (Cnet > 0 or Cnet < -Cm)
        assert (res.drift_range[0] < d < res.drift_range[1]) == (Cnet > 0)


def _char_poly(d, tau, Cn, R2, L2, Co):
    """Numerator of Y_s + s Cp d + s Cn (1 + tau d) + 1/(R2 + s L2 + 1/(s Co)) on the BVD source."""
    Cm, Lm, Rm = BVD["Cm"], BVD["Lm"], BVD["Rm"]
    Dm = np.array([Lm * Cm, Rm * Cm, 1.0])
    Ns = np.polyadd(np.polymul([CP * (1 + d), 0.0], Dm), [Cm, 0.0])  # Y_s = Ns / Dm
    Db = np.array([L2 * Co, R2 * Co, 1.0])
    Nsh = np.polyadd(np.polymul([Cn * (1 + tau * d), 0.0], Db), [Co, 0.0])  # Y_sh = Nsh / Db
    return np.polyadd(np.polymul(Ns, Db), np.polymul(Nsh, Dm))


@pytest.mark.parametrize("tau", [0.0, 1.0])
def test_two_sided_range_closed_form_and_roots_of_the_characteristic_polynomial(tau):
    # Eq. (38)-like Cn | (R2 + L2 + Co), Co < -(Cp + Cn): a zero escapes through infinity where the net
    # high-frequency capacitance Cp (1 + d) + Cn (1 + tau d) vanishes, and through s = 0 where the net DC
    # capacitance Cp (1 + d) + Cm + Cn (1 + tau d) + Co does (Co fixed: a capacitor outside the tracking)
    Cn, R2, L2, Co = -0.9 * CP, 2e3, 0.05, -0.3 * CP
    Cm = BVD["Cm"]
    Y0, Y1 = cd.tracking_split(C(Cn) | (R(R2) + L(L2) + C(Co)), tau)
    res = cd.affine_drift_check(_bvd(CP, **BVD), Y0, Y1, 1e8, Cp=CP)
    lo_want = -(CP + Cn) / (CP + tau * Cn)
    hi_want = -(CP + Cm + Cn + Co) / (CP + tau * Cn)
    assert res.stable
    assert res.drift_range == (pytest.approx(lo_want, rel=1e-9), pytest.approx(hi_want, rel=1e-9))
    assert res.drift_frequencies == (math.inf, 0.0)
    for end, side in ((lo_want, -1), (hi_want, +1)):
        if end <= -1:
            continue
        assert _max_real(_char_poly(end - side * 1e-3, tau, Cn, R2, L2, Co)) < 0
        assert _max_real(_char_poly(end + side * 1e-3, tau, Cn, R2, L2, Co)) > 0
    for d in np.linspace(max(lo_want, -0.99) + 1e-3, hi_want - 1e-3, 25):
        assert _max_real(_char_poly(d, tau, Cn, R2, L2, Co)) < 0


def test_fixed_shunt_reproduces_the_nyquist_drift_range():
    sh = C(-0.8 * CP) | (R(2e3) + L(0.5))
    src = _bvd(CP, **BVD)
    fixed = nyquist_check(src, sh, 1e8, Cp=CP)
    res = cd.affine_drift_check(src, sh, None, 1e8, Cp=CP)
    assert res.stable and fixed.stable
    np.testing.assert_allclose(res.drift_range, fixed.drift_range, rtol=1e-9)
    np.testing.assert_allclose(res.drift_frequencies, fixed.drift_frequencies, rtol=1e-6)


def test_scan_agrees_with_the_affine_criterion_and_tracks_a_nic_reference():
    # codrifting_shunt scales the negative capacitor; the scan brackets the affine bound to its bisection step
    a, G, tau = 0.95, 1e-3, 1.2
    sh = C(-a * CP) | R(1 / G)
    res = scanned_drift_range(
        capacitor_source(CP),
        lambda d: cd.codrifting_shunt(sh, d, tau),
        1e9,
        Cp=CP,
        deltas=np.linspace(-0.5, 0.5, 21),
        n_bisect=12,
    )
    assert res.method == "scanned" and res.drift_range[0] == -0.5
    assert res.drift_range[1] == pytest.approx(0.05 / 0.14, abs=2e-3)
    assert cd.codrifting_shunt(sh, 0.1, tau).parts[0].value == pytest.approx(-a * CP * 1.12)


def test_trim_schedule_of_digital_pot_gains_closed_form():
    # states a_k = 0.88 + 0.01 k on a fixed capacitor + resistor: state k stable for d > a_k - 1 (exact), centred
    # at c_k = a_k - 0.95; nearest-state selection edges at midpoints: safe iff step < 0.05 - 0.01 / 2 = 0.045
    a = 0.88 + 0.01 * np.arange(8)
    shunts = [C(-ak * CP) | R(1e3) for ak in a]
    res = trim_state_intervals(capacitor_source(CP), shunts, 1e8, Cp=CP)
    np.testing.assert_allclose([r.drift_range[0] for r in res], a - 1, rtol=1e-9)
    sel = cd.midpoint_selection(a - 0.95, -0.07, 0.0)
    states = [cd.TrimState(f"k{k}", r.drift_range, s) for k, (r, s) in enumerate(zip(res, sel, strict=True))]
    ok = cd.check_trim_schedule(states, 0.044, required=(-0.07, 0.0))
    assert ok.safe and all(ok.covered) and all(ok.overlaps) and not ok.messages
    bad = cd.check_trim_schedule(states, 0.046, required=(-0.07, 0.0))
    # the first state is selected only from its own centre up: margin -0.07 - 0.046 + 0.12 = 0.004 > 0
    assert not bad.safe and bad.covered[0] and not any(bad.covered[1:])
    gap = cd.check_trim_schedule(states[:3] + states[4:], 0.01)
    assert not gap.safe and gap.gaps


def test_affine_check_refuses_a_y1_with_new_unstable_poles():
    with pytest.raises(ValueError, match="right half plane"):
        cd.affine_drift_check(
            capacitor_source(CP), C(-0.5 * CP) | R(1e3), (np.ones(1), np.array([1.0, -10.0])), 1e8, Cp=CP
        )
    with pytest.raises(ValueError, match="not affine"):
        cd.tracking_split(R(1e3) + C(-2 * CP))
