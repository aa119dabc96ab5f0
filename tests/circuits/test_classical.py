"""Classical shunts: the closed forms against their small-coupling limits and the closed loop's poles.

The second method builds the characteristic polynomial of the modal admittance loaded by the shunt's own
one-port (``Y_patch Z_sh + 1 = 0``, numpy.roots) and reads the damping ratios of its complex poles.
"""

import math

import numpy as np
import pytest
from scipy.optimize import minimize, minimize_scalar

from shuntcircuit.circuits.classical import (
    CONVENTION,
    CRITERIA,
    ClassicalShunt,
    classical_shunts,
    mode_capacitance,
    mode_shunts,
    resistive_optimum,
    resonant_equal_peak,
    resonant_optimum,
)
from shuntcircuit.circuits.gic import GIC
from shuntcircuit.circuits.oneport import L as Inductor
from shuntcircuit.circuits.oneport import R as Resistor

F0, C0 = 120.0, 50e-9
W0 = 2 * math.pi * F0


def loop_poles(modes, C_inf, oneport):
    """Roots of ``Y(s) Z(s) + 1`` times every denominator, ``Y`` the modal admittance (lossless dielectric)."""
    num_z, den_z = oneport.polynomials(reduce=False)
    dens = [np.array([1.0, 2 * z * 2 * math.pi * f, (2 * math.pi * f) ** 2]) for f, z, _ in modes]
    # Y = s C_inf (prod D_j + sum_i k2_i w_i^2 prod_{j != i} D_j) / prod D_j
    prod = np.array([1.0])
    for d in dens:
        prod = np.polymul(prod, d)
    num_y = prod.copy()
    for i, (f, _, k2) in enumerate(modes):
        term = np.array([k2 * (2 * math.pi * f) ** 2])
        for j, d in enumerate(dens):
            if j != i:
                term = np.polymul(term, d)
        num_y = np.polyadd(num_y, term)
    num_y = np.polymul(C_inf * np.array([1.0, 0.0]), num_y)
    return np.roots(np.polyadd(np.polymul(num_y, num_z), np.polymul(prod, den_z)))


def damping(poles, near=None):
    """Damping ratios of the complex poles (upper half), those within 40 % of ``near`` rad/s if given."""
    c = poles[poles.imag > 1e-9 * np.abs(poles)]
    if near is not None:
        c = c[np.abs(np.abs(c) - near) < 0.4 * near]
    return -c.real / np.abs(c)


def min_damping(k2, R, L=None, zeta=0.0):
    sh = Resistor(R) if L is None else Resistor(R) + Inductor(L)
    return damping(loop_poles([(F0, zeta, k2)], C0, sh)).min()


@pytest.mark.parametrize("k2", [0.01, 0.1, 0.5])
def test_resistive_optimum_is_the_poles_maximum(k2):
    R, zeta = resistive_optimum(F0, k2, C0)
    assert min_damping(k2, float(R)) == pytest.approx(float(zeta), rel=1e-9)
    # an independent numerical maximisation of the pole damping over R finds the same optimum
    res = minimize_scalar(lambda x: -min_damping(k2, math.exp(x)), bounds=(math.log(R) - 1, math.log(R) + 1),
                          method="bounded", options={"xatol": 1e-10})  # fmt: skip
    assert math.exp(res.x) == pytest.approx(float(R), rel=1e-3)
    assert -res.fun == pytest.approx(float(zeta), rel=1e-7)
    for detune in (0.8, 0.95, 1.05, 1.25):
        assert min_damping(k2, float(R) * detune) < float(zeta)


@pytest.mark.parametrize("k2", [0.01, 0.1, 0.5])
def test_resonant_optimum_coalesces_the_poles_at_k_over_2(k2):
    R, L, zeta = (float(a) for a in resonant_optimum(F0, k2, C0))
    assert zeta == pytest.approx(math.sqrt(k2) / 2, rel=1e-12)
    poles = loop_poles([(F0, 0.0, k2)], C0, Resistor(R) + Inductor(L))
    z = damping(poles)
    assert z.size == 2 and z == pytest.approx([zeta, zeta], rel=1e-4)  # a double pair: roots to ~sqrt(eps)
    # both pairs at the open-circuit frequency
    assert np.abs(poles) == pytest.approx(W0 * math.sqrt(1 + k2), rel=1e-4)
    for dr, dl in [(0.9, 1), (1.1, 1), (1, 0.97), (1, 1.03), (0.95, 1.02), (1.05, 0.98)]:
        assert min_damping(k2, R * dr, L * dl) < zeta


def test_small_coupling_limits():
    """k2 -> 0: R C w -> 1 and zeta -> k2 / 4; the R-L tuned to w_oc with R C w_oc -> 2 k and zeta = k / 2."""
    k2 = 1e-6
    R, zeta = resistive_optimum(F0, k2, C0)
    assert R * C0 * W0 == pytest.approx(1.0, rel=1e-5) and zeta == pytest.approx(k2 / 4, rel=1e-5)
    R, L, zeta = resonant_optimum(F0, k2, C0)
    w_oc = W0 * math.sqrt(1 + k2)
    assert 1 / math.sqrt(L * C0) == pytest.approx(w_oc, rel=1e-5)
    assert R * C0 * w_oc == pytest.approx(2e-3, rel=1e-5)


def test_vectorised_over_modes():
    f = np.array([50.0, 120.0, 900.0])
    k2 = np.array([0.02, 0.05, 0.01])
    R, L, zeta = resonant_optimum(f, k2, C0)
    assert R.shape == L.shape == zeta.shape == (3,)
    for i in range(3):
        Ri, Li, _ = resonant_optimum(f[i], k2[i], C0)
        assert (R[i], L[i]) == (pytest.approx(float(Ri)), pytest.approx(float(Li)))


def test_mode_own_damping_adds_about_zeta_or_half_of_it():
    """The mode's own zeta: +zeta on the resistive shunt's mode, about +zeta/2 on each coalesced R-L pair."""
    k2, zm = 0.05, 0.002
    R, zeta = resistive_optimum(F0, k2, C0)
    assert damping(loop_poles([(F0, zm, k2)], C0, Resistor(float(R)))).min() == pytest.approx(zeta + zm, rel=0.02)
    R, L, zeta = resonant_optimum(F0, k2, C0)
    z = damping(loop_poles([(F0, zm, k2)], C0, Resistor(float(R)) + Inductor(float(L))))
    assert z.mean() == pytest.approx(zeta + zm / 2, rel=0.02)


def test_other_modes_folded_into_the_capacitance():
    """Two modes: the R-L shunt tuned with the folded capacitance reaches the predicted damping on the full
    two-mode closed loop, and closer than one tuned with C_inf alone."""
    modes = [(100.0, 0.0, 0.04), (260.0, 0.0, 0.06)]
    C_inf = 30e-9
    for i, (f, _, k2) in enumerate(modes):
        C_i, k2_i = mode_capacitance(C_inf, modes, i)
        assert C_i * k2_i == pytest.approx(C_inf * k2)  # the mode's own share is unchanged
        R, L, zeta = (float(a) for a in resonant_optimum(f, k2_i, C_i))
        z = damping(loop_poles(modes, C_inf, Resistor(R) + Inductor(L)), near=2 * math.pi * f * 1.03)
        assert z.min() == pytest.approx(zeta, rel=0.1)
        Rn, Ln, zn = (float(a) for a in resonant_optimum(f, k2, C_inf))
        zn_loop = damping(loop_poles(modes, C_inf, Resistor(Rn) + Inductor(Ln)), near=2 * math.pi * f * 1.03)
        assert abs(z.min() - zeta) < abs(zn_loop.min() - zeta)


def test_classical_shunts_records_and_oneports():
    (res, rl), = classical_shunts(C0, [(F0, 0.001, 0.05)])  # fmt: skip
    assert res.kind == "resistive" and res.L == 0 and res.oneport().impedance(F0) == pytest.approx(res.R)
    assert rl.kind == "series_RL" and rl.f_electrical_Hz == pytest.approx(F0 * 1.05)
    f = np.array([30.0, 300.0])
    assert rl.oneport().impedance(f) == pytest.approx(rl.R + 2j * np.pi * f * rl.L)
    assert rl.L > 10 and rl.synthetic_inductor  # 50 nF at 120 Hz needs about 30 H
    gic = rl.oneport()
    assert isinstance(gic.parts[-1], GIC)  # grounded: the GIC is last in the chain
    assert not any(isinstance(p, GIC) for p in rl.oneport(synthetic=False).parts)
    d = rl.as_dict()
    assert d["R_ohm"] == rl.R and d["zeta_added"] == rl.zeta_add and "maximum damping" in d["criterion"]
    assert "k2 = (w_oc^2 - w^2) / w^2" in CONVENTION


# --- equal-peak tuning ------------------------------------------------------------------------------------
def receptance(f, k2, C, Z):
    """``x K_sc / F`` of one undamped mode (``m = 1``, ``K_sc = w0^2``, ``theta^2 = k2 C K_sc``) with the
    patch loaded by the impedance ``Z`` (ohm, at ``f``): the two equations of the mode and the patch,
    ``(K_sc - m w^2) x - theta V = F`` and ``theta s x + (s C + 1 / Z) V = 0`` (the current ``s (theta x + C V)``
    into the patch comes from the shunt), solved by Cramer's rule."""
    s = 2j * np.pi * np.asarray(f)
    K = W0**2
    theta2 = k2 * C * K
    y_e = s * C + 1.0 / Z
    return K * y_e / ((K + s**2) * y_e + theta2 * s)


def peaks(k2, R, L, n=20001):
    """The two local maxima of ``abs(receptance)`` of the R-L shunt, each polished by a bounded search."""
    k = math.sqrt(k2)
    f = F0 * np.linspace(1 - 3 * k, 1 + k2 + 3 * k, n)
    h = np.abs(receptance(f, k2, C0, R + 2j * np.pi * f * L))
    i = np.flatnonzero((h[1:-1] > h[:-2]) & (h[1:-1] >= h[2:])) + 1
    out = []
    for j in i:
        res = minimize_scalar(
            lambda x: -abs(receptance(x, k2, C0, R + 2j * np.pi * x * L)),
            bounds=(f[j - 1], f[j + 1]),
            method="bounded",
            options={"xatol": 1e-9 * F0},
        )
        out.append(-res.fun)
    return np.array(out)


@pytest.mark.parametrize("k2", [0.01, 0.05, 0.1])
def test_equal_peak_fixed_points(k2):
    """The closed form against the response itself: at the two frequencies where ``x K_sc / F`` does not
    depend on R (``(w / w0)^2 = 1 + k2 +/- sqrt(k2 (1 + k2) / 2)``, the fixed points) its value is the same for any
    R and equals the stated peak, and only ``L = 1 / (C w_oc^2)`` makes the two heights equal."""
    R, L, peak = (float(a) for a in resonant_equal_peak(F0, k2, C0))
    d = math.sqrt(k2 * (1 + k2) / 2)
    f_fix = F0 * np.sqrt([1 + k2 - d, 1 + k2 + d])
    for r in (1e-3 * R, 0.3 * R, R, 3 * R, 1e3 * R):
        h = np.abs(receptance(f_fix, k2, C0, r + 2j * np.pi * f_fix * L))
        np.testing.assert_allclose(h, peak, rtol=1e-9)
    # a detuned inductor moves the fixed points and unbalances them (their frequencies found numerically)
    for dl in (0.98, 1.02):
        fg = F0 * np.linspace(1 - 3 * math.sqrt(k2), 1 + k2 + 3 * math.sqrt(k2), 4001)
        h1 = np.abs(receptance(fg, k2, C0, 1e-3 * R + 2j * np.pi * fg * L * dl))
        h2 = np.abs(receptance(fg, k2, C0, 1e3 * R + 2j * np.pi * fg * L * dl))
        cross = np.flatnonzero(np.diff(np.sign(h1 - h2)))
        assert cross.size == 2
        hf = h2[cross]
        assert abs(hf[0] / hf[1] - 1) > 0.01
    # small coupling: R C w_oc -> sqrt(3 / 2) k, the electrical frequency is the open-circuit one
    R0, L0, _ = (float(a) for a in resonant_equal_peak(F0, 1e-8, C0))
    w_oc = W0 * math.sqrt(1 + 1e-8)
    assert R0 * C0 * w_oc == pytest.approx(math.sqrt(1.5e-8), rel=1e-6)
    assert L * C0 * (W0**2 * (1 + k2)) == pytest.approx(1.0, rel=1e-12)


@pytest.mark.parametrize("k2", [0.01, 0.05, 0.1])
def test_equal_peak_gives_two_equal_peaks_near_the_best_peak(k2):
    """The second method: the computed response has two peaks of equal height at the stated value, and a
    numerical minimisation of the higher peak over R and L (the H-infinity optimum) moves R by under
    2.5 %, L by under 0.3 % and lowers the peak by under 0.1 %."""
    R, L, peak = (float(a) for a in resonant_equal_peak(F0, k2, C0))
    p = peaks(k2, R, L)
    assert p.size == 2
    assert abs(p[0] / p[1] - 1) < 5e-4
    assert p.max() / peak - 1 == pytest.approx(0.0, abs=0.2 * k2)
    assert p.max() >= peak * (1 - 1e-9)  # never below the fixed points
    for dr, dl in [(0.8, 1), (1.25, 1), (1, 0.98), (1, 1.02)]:
        assert peaks(k2, R * dr, L * dl).max() > p.max()

    def worst(x):
        return peaks(k2, R * math.exp(x[0]), L * math.exp(x[1]), n=2001).max()

    res = minimize(worst, [0.0, 0.0], method="Nelder-Mead", options={"xatol": 1e-5, "fatol": 1e-9 * peak})
    assert abs(res.x[0]) < 0.025 and abs(res.x[1]) < 0.003
    assert res.fun > p.max() * (1 - 1e-3)


def test_equal_peak_records():
    modes = [(F0, 0.001, 0.05)]
    res, rl = mode_shunts(C0, modes, 0, criterion="equal_peak")
    R, L, peak = (float(a) for a in resonant_equal_peak(F0, 0.05, C0))
    assert res.criterion == CRITERIA["maximum_damping"] and res.peak_amplification is None
    assert (rl.R, rl.L, rl.peak_amplification) == (R, L, peak)
    assert rl.zeta_add == pytest.approx(1 / (2 * peak)) and "equal peak" in rl.as_dict()["criterion"]
    assert rl.f_electrical_Hz == pytest.approx(F0 * math.sqrt(1.05))
    (_, rl2), = classical_shunts(C0, modes, "equal_peak")  # fmt: skip
    assert rl2.R == R
    _, md = mode_shunts(C0, modes, 0)
    assert md.peak_amplification is None and md.as_dict()["peak_amplification"] is None
    with pytest.raises(ValueError, match="criterion must be one of"):
        mode_shunts(C0, modes, 0, criterion="H2")


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: resistive_optimum(F0, 0.0, C0), "k2 must be"),
        (lambda: resonant_optimum(F0, 0.1, -1e-9), "capacitance must be"),
        (lambda: resonant_optimum(-1.0, 0.1, C0), "f_Hz must be"),
        (lambda: mode_capacitance(1e-9, [(100.0, 0, 0.1), (100.0, 0, 0.1)], 0), "share the frequency"),
        (lambda: mode_capacitance(1e-9, [(100.0, 0, 0.1), (99.0, 0, 5.0)], 0), "must be > 0"),
        (lambda: ClassicalShunt("parallel", 0, F0, 0.1, C0, 1.0, 0.0, 0.1, 0.0, False), "kind must be"),
    ],
)
def test_bad_input_is_named(call, match):
    with pytest.raises(ValueError, match=match):
        call()
