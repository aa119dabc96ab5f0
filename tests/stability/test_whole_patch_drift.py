"""Whole-patch drift (C_b and gamma^2 by 1 + delta, so Y_s -> (1 + delta) Y_s) in the one- and N-patch drift
ranges, and the plate's per-mode damping (the low-frequency loss floor).

Expected values come from independent routes: the closed-form zeros of a patch-like source (a series R-L-C motional
branch) with a negative capacitor across it, the eigenvalues of the state space ``coupled.LoopModel`` with the
drifted patch values, and the plain modal sum over every mode. Limit case: a floor at or above the band's loss
factor gives the former source exactly.
"""

from __future__ import annotations

import numpy as np
import pytest
from _helpers import diagonal_source_matrix

from shuntcircuit.circuits import realise
from shuntcircuit.circuits.oneport import C, R
from shuntcircuit.circuits.topologies import eq38
from shuntcircuit.stability import coupled
from shuntcircuit.stability.nyquist import nyquist_check
from shuntcircuit.stability.nyquist_matrix import modal_zetas, nyquist_check_multi, plate_source_matrix

CP = 100e-9
BVD = dict(Cm=12e-9, Lm=2.0, Rm=30.0)
EQ38_856 = dict(
    Ro=5332.859150079084,
    Lo1=4.14016767377089,
    Co=-2.4097488222754274e-08,
    Lo2=0.30675706732785596,
    Cn=-1.1828197065582645e-07,
)
F_CUT = 400.0


def _bvd(Cp, Cm, Lm, Rm):
    def src(f):
        s = 2j * np.pi * np.asarray(f, dtype=float)
        return s * Cp + s * Cm / (Lm * Cm * s**2 + Rm * Cm * s + 1)

    return src


@pytest.mark.parametrize("a", [1.2])
def test_overcompensating_nc_on_a_patch_like_source_closed_form(a):
    # zeros of (1 + d) Y_s + s Cn: s = 0 and Cnet' Lm Cm s^2 + Cnet' Rm Cm s + (Cnet' + Cm') with Cnet' = Cp (1 + d)
    # + Cn, Cm' = Cm (1 + d) (the motional branch scales as a whole); from Cnet' + Cm' < 0 at d = 0 the run ends
    # where (1 + d)(Cp + Cm) = a Cp (through s = 0). With C_b alone: Cp (1 + d) - a Cp + Cm = 0.
    Cm = BVD["Cm"]
    src = _bvd(CP, **BVD)
    sh = C(-a * CP)
    whole = nyquist_check(src, sh, 1e6, Cp=CP, drift_model="whole")
    cb = nyquist_check(src, sh, 1e6, Cp=CP)
    both = nyquist_check(src, sh, 1e6, Cp=CP, drift_model="both")
    d_whole = a * CP / (CP + Cm) - 1.0
    d_cb = a - 1.0 - Cm / CP
    assert whole.stable and cb.stable and both.stable
    assert whole.drift_range[1] == pytest.approx(d_whole, rel=1e-9)
    assert cb.drift_range[1] == pytest.approx(d_cb, rel=1e-9)
    assert both.drift_range[1] == pytest.approx(min(d_whole, d_cb), rel=1e-9)
    assert whole.drift_frequencies[1] == 0.0
    # a second route: the roots of the characteristic polynomial just inside and outside the whole-patch bound
    Lm, Rm = BVD["Lm"], BVD["Rm"]
    for d, stable in ((d_whole - 1e-4, True), (d_whole + 1e-4, False)):
        cnet, cm = CP * (1 + d) - a * CP, Cm * (1 + d)
        roots = np.roots([cnet * Lm * Cm, cnet * Rm * Cm, cnet + cm])
        assert (np.max(roots.real) < 0) == stable
    # N decoupled patches: the N-patch check gives the one-patch bound under each model
    multi = diagonal_source_matrix([src, src], CP, C_static=[CP + Cm] * 2)
    for model, d in (("whole", d_whole), ("cb", d_cb), ("both", min(d_whole, d_cb))):
        r = nyquist_check_multi(multi, [sh, sh], 1e6, drift_model=model)
        assert r.stable and r.drift_range[1] == pytest.approx(d, rel=1e-7), model


def test_unknown_drift_model_is_refused():
    with pytest.raises(ValueError, match="drift_model must be one of"):
        nyquist_check(_bvd(CP, **BVD), C(-0.9 * CP), 1e6, Cp=CP, drift_model="temperature")


@pytest.fixture(scope="module")
def three():
    from shuntcircuit.config import benchmark_config

    cfg = benchmark_config()
    plate, patches = cfg.plate, cfg.piezo_patches()[:3]
    ems = [p.electromechanics(plate, arm="surface") for p in patches]
    vals = {
        "Cp": [e.capacitance_blocked for e in ems],
        "gamma": [e.gamma for e in ems],
        "stiffness": [e.stiffness for e in ems],
    }
    model = coupled.LoopModel(plate, patches, f_cut=F_CUT, **vals)
    return plate, patches, vals, model


def _growing(model, shunts):
    """Poles with Re > 0 of the state space, the conserved-charge zero poles excluded (one per shunt with
    Y_sh(0) = 0, the smallest ones)."""
    P = model.poles(shunts)
    n_neutral = sum(int(s.admittance_polynomials()[0][-1] == 0.0) for s in shunts)
    keep = np.ones(P.size, dtype=bool)
    keep[np.argsort(np.abs(P))[:n_neutral]] = False
    return int(np.sum(P[keep].real > 0))


def _drifted(plate, patches, vals, d, zeta=None):
    return coupled.LoopModel(
        plate,
        patches,
        f_cut=F_CUT,
        Cp=[c * (1 + d) for c in vals["Cp"]],
        gamma=[g * np.sqrt(1 + d) for g in vals["gamma"]],
        stiffness=vals["stiffness"],
        zeta=zeta,
    )


@pytest.mark.parametrize("case", ["built", "mixed"])
def test_whole_patch_range_on_the_modal_plate_against_state_space(three, case):
    # the loop with every patch's C_b and gamma^2 scaled by 1 + d just inside the reported whole-patch range has no
    # growing pole in the state space, just outside some; the bound is a finite-frequency crossing for the built
    # circuit (kHz) and the high-frequency limit and an eigenvalue crossing for the mixed set
    plate, patches, vals, model = three
    Ys = plate_source_matrix(plate, patches, basis=model.basis, **vals)
    Cb = float(Ys.Cp[0])
    c_lf = patches[0].capacitance_bonded(plate)
    if case == "built":
        shunts = [realise(eq38(**EQ38_856), A0=1e5, GBW=1e6)] * 3
    else:
        shunts = [C(-0.9 * Cb) | R(1e4), R(100.0) + C(-1.05 * c_lf), C(-0.9 * Cb) | R(1e4)]
    whole = nyquist_check_multi(Ys, shunts, 1e8, drift_model="whole")
    cb = nyquist_check_multi(Ys, shunts, 1e8)
    both = nyquist_check_multi(Ys, shunts, 1e8, drift_model="both")
    assert whole.stable and not whole.notes
    lo, hi = whole.drift_range
    assert both.drift_range == (max(lo, cb.drift_range[0]), min(hi, cb.drift_range[1]))
    assert hi < cb.drift_range[1]  # the bonded capacitance drifts too: the upper side comes sooner
    for d in (lo, hi):
        if not np.isfinite(d):
            continue
        for k, expect in ((1 - 1e-3, 0), (1 + 1e-3, None)):
            n = _growing(_drifted(plate, patches, vals, d * k), shunts)
            assert (n == 0) if expect == 0 else (n > 0), (d, k, n)
    # the source's own drift model is the default
    Ys.drift_model = "whole"
    assert nyquist_check_multi(Ys, shunts, 1e8).drift_range == whole.drift_range


def test_per_mode_damping_sum_equals_the_plain_sum_and_the_floor_limit_is_exact(three):
    plate, patches, vals, model = three
    b = model.basis
    zs = modal_zetas(b, plate.eta / 2, 0.005, 50.0)
    assert np.sum(zs < plate.eta / 2) == np.sum(b.omega < 2 * np.pi * 50.0) > 0
    Ys = plate_source_matrix(plate, patches, basis=b, loss_floor=0.005, f_floor=50.0, **vals)
    s = np.concatenate([2j * np.pi * np.geomspace(1e-3, 1e9, 300), -0.05 + 2j * np.pi * np.geomspace(0.1, 1e6, 60)])
    a = 1.0 / (s[:, None] ** 2 + 2.0 * zs[None, :] * b.omega[None, :] * s[:, None] + b.omega[None, :] ** 2)
    ref = np.einsum("fi,ij,ik->fjk", a, b.psi, b.psi) / b.mass
    S = Ys._compliance(s)
    assert (np.abs(S - ref).max(axis=(1, 2)) / np.abs(ref).max(axis=(1, 2))).max() < 1e-12
    assert Ys.slowest_decay == pytest.approx(float(np.min(zs * b.omega)), rel=1e-12)
    # a floor at or above the band's loss factor: the former source, bit for bit
    f = np.geomspace(1.0, 1e5, 200)
    plain = plate_source_matrix(plate, patches, basis=b, **vals)
    for floor in (plate.eta, 2 * plate.eta):
        same = plate_source_matrix(plate, patches, basis=b, loss_floor=floor, f_floor=50.0, **vals)
        np.testing.assert_array_equal(same(f), plain(f))
    with pytest.raises(ValueError, match="go together"):
        plate_source_matrix(plate, patches, basis=b, loss_floor=0.005, **vals)


def test_loss_floor_verdict_against_state_space(three):
    # a parallel NC with a negative DC conductance (the DC path of a Cn | Rn NIC) across each patch: the lowest
    # modes are driven by -G; they hold on the band's damping and grow once the modes below 50 Hz are damped at the
    # floor, in the argument principle and in the state space with the same per-mode damping
    plate, patches, vals, model = three
    b = model.basis
    Cb = float(vals["Cp"][0])
    c_lf = patches[0].capacitance_bonded(plate)
    sh = C(-(c_lf + 0.02 * Cb)) | R(-2e6)  # C_dc < 0 and G_dc < 0: the DC root is stable
    verdicts = {}
    for floor in (None, 0.002):
        kw = {} if floor is None else {"loss_floor": floor, "f_floor": 50.0}
        Ys = plate_source_matrix(plate, patches, basis=b, **vals, **kw)
        r = nyquist_check_multi(Ys, [sh] * 3, 1e8, drift=False)
        zeta = None if floor is None else modal_zetas(b, plate.eta / 2, floor, 50.0)
        lm = coupled.LoopModel(plate, patches, f_cut=F_CUT, zeta=zeta, **vals)
        n = _growing(lm, [sh] * 3)
        assert r.n_rhp_zeros == n, (floor, r.status, n)
        verdicts[floor] = r.stable
    assert verdicts == {None: True, 0.002: False}


def test_the_former_benchmark_design_leans_on_the_plates_low_frequency_damping():
    # the Eq. (38) design the benchmark job recommended before the loss floor (ideal values, its DC path Rn), on all
    # six benchmark patches: with the band's damping on every mode it holds on the modal plate; with the modes below
    # 50 Hz at a loss factor of 0.005 its negative DC conductance (with a 1 Mohm leak still 1/Rn + 1 uS < 0) drives
    # them: growing zeros, as many as the state space's growing poles with the same per-mode damping
    from shuntcircuit.circuits.topologies import with_leak
    from shuntcircuit.config import benchmark_config

    cfg = benchmark_config()
    plate, patches = cfg.plate, cfg.piezo_patches()
    b = coupled.LoopModel(plate, patches, f_cut=F_CUT).basis
    former = eq38(Cn=-1.088e-07, Ro=2810.0, Lo1=2.879, Co=-4.222e-08, Lo2=0.1099, Rn=-3.333e5)
    counts = {}
    for floor in (None, 0.005):
        kw = {} if floor is None else {"loss_floor": floor, "f_floor": 50.0}
        Ys = plate_source_matrix(plate, patches, basis=b, **kw)
        zeta = None if floor is None else modal_zetas(b, plate.eta / 2, floor, 50.0)
        lm = coupled.LoopModel(plate, patches, f_cut=F_CUT, zeta=zeta)
        for leak in (1e6, np.inf):
            sh = [with_leak(former, leak)] * 6
            r = nyquist_check_multi(Ys, sh, 1e8, drift=False)
            assert r.n_rhp_zeros == _growing(lm, sh), (floor, leak)
            counts[floor, leak] = r.n_rhp_zeros
    assert counts[None, 1e6] == counts[None, np.inf] == 0
    assert counts[0.005, 1e6] > 0 and counts[0.005, np.inf] > 0
