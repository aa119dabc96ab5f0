"""Drift compensation (shuntcircuit.design.compensation, .drift_host, .schedule): closed forms on capacitor and BVD
sources, NIC gain scaling against the NIC formula, the schedule plan by hand, the temperature-model host, the
benchmark study's tracking references, bad input.

No ``robust_design`` search runs here (benchmarks/bench_compensation.py runs the frontier).
"""

import importlib.util
import math
import os
from pathlib import Path
from unittest import mock

import numpy as np
import pytest

from shuntcircuit.circuits import realise
from shuntcircuit.circuits.nic import NIC
from shuntcircuit.circuits.oneport import C, R
from shuntcircuit.circuits.topologies import eq38
from shuntcircuit.config import CompensationOptions, benchmark_config
from shuntcircuit.design import compensation as cm
from shuntcircuit.design import drift_host as dhost
from shuntcircuit.design import schedule as sch
from shuntcircuit.design.host import as_built_check
from shuntcircuit.stability.nyquist import capacitor_source
from shuntcircuit.transducer.temperature import TEMPERATURE_MODELS

CP = 100e-9
F = np.geomspace(10.0, 1e5, 7)
IDEAL = ((None, None),)

#: the Eq. (38) design the benchmark job recommended with C_b drift alone and no loss floor below the band (what
#: docs/averaging.md and docs/results.md sections 3-5 describe; `[stability] drift_model = "cb"` and
#: `[uncertainty] plate_loss_factor = 0.04` reproduce it): F, ohm, H
FORMER_P1 = dict(
    Cn=-108.83440614003614e-9,
    Rn=-333.3333333333333e3,
    Ro=2.809939734236448e3,
    Lo1=2.879062407454339,
    Co=-42.22009283881082e-9,
    Lo2=109.93713590504203e-3,
)


def _nics(tree):
    if isinstance(tree, NIC):
        return [tree]
    return [n for p in getattr(tree, "parts", ()) for n in _nics(p)]


# ------------------------------------------------------------------------------------------ NIC gains


def test_scaled_nic_gain_converts_the_scaled_capacitance_and_resistance():
    # ideal NIC: Z_in = -Zn R1 / R2; R2 x 1.03 -> C x 1.03, R / 1.03
    tree = dhost.scale_nic_gains(realise(C(-100e-9) | R(-3.3e6)), 1.03)
    s = 2j * np.pi * F
    assert np.allclose(tree.admittance(F), s * (-103e-9) - 1.03 / 3.3e6, rtol=1e-12, atol=0)
    # and equals the ideal-valued state shunt of the module
    sh = eq38(Ro=2e3, Lo1=2.0, Co=-40e-9, Lo2=0.1, Cn=-108e-9, Rn=-3.33e6)
    want = eq38(Ro=2e3, Lo1=2.0, Co=-40e-9 * 1.03, Lo2=0.1, Cn=-108e-9 * 1.03, Rn=-3.33e6 / 1.03)
    got = dhost.realised_state(sh, (None, None), 1.03)
    assert np.allclose(got.admittance(F), want.admittance(F), rtol=1e-10, atol=0)
    assert np.allclose(sch.ideal_state(sh, 1.03).admittance(F), want.admittance(F), rtol=1e-12, atol=0)


def test_scaled_nic_gain_with_a_single_pole_op_amp_follows_the_nic_formula():
    # Z_in = Zn (R1 + R2 + A R1) / (R1 + R2 - A R2) ("scs"), (R1 + R2 - A R1) / (R1 + R2 + A R2) ("ocs"),
    # A = A0 / (1 + s A0 / (2 pi GBW)) (circuits/nic.py), with R2 -> 0.97 R2
    A0, GBW, R1, R2, g = 1e5, 1e6, 10e3, 10e3, 0.97
    tree = dhost.realised_state(C(-100e-9), (A0, GBW), g, R1=R1, R2=R2)
    (nic,) = _nics(tree)
    s = 2j * np.pi * F
    A = A0 / (1 + s * A0 / (2 * np.pi * GBW))
    Zn = 1.0 / (s * 100e-9)
    r2 = g * R2
    if nic.orientation == "scs":
        Z = Zn * (R1 + r2 + A * R1) / (R1 + r2 - A * r2)
    else:
        Z = Zn * (R1 + r2 - A * R1) / (R1 + r2 + A * r2)
    assert np.allclose(tree.impedance(F), Z, rtol=1e-9, atol=0)
    assert np.allclose(tree.admittance(F[:2]), s[:2] * (-97e-9), rtol=1e-3)  # -g x 100 nF well below GBW


# ------------------------------------------------------------------------------------------ the plan


def test_schedule_plan_by_hand_with_a_coarse_potentiometer():
    # K = 4 over +/-5 %: cells of 2.5 %, centres -3.75, -1.25, +1.25, +3.75 %; a 5-position potentiometer over
    # gains 0.9625 .. 1.0375 has steps of 0.01875: 0.9625, 0.98125, 1.0, 1.01875, 1.0375 -> the inner centres
    # 0.9875 and 1.0125 round to 0.98125 and 1.01875. Residual: state 1, (1 + 0 + 0.0044) / 0.98125 - 1.
    p = sch.schedule_plan(4, 0.05, 0.0044, steps=5)
    assert p.centres == pytest.approx((-0.0375, -0.0125, 0.0125, 0.0375), abs=1e-15)
    sel = np.array(p.selections)
    assert np.allclose(sel, [(-0.05, -0.025), (-0.025, 0.0), (0.0, 0.025), (0.025, 0.05)], rtol=0, atol=1e-15)
    assert p.gains == pytest.approx((0.9625, 0.98125, 1.01875, 1.0375), abs=1e-15)
    assert p.resolution == pytest.approx(0.01875, abs=1e-15)
    assert p.residual == pytest.approx(0.02315 / 0.98125, rel=1e-12)
    # fine potentiometer: gains 1 + c, residual (h + step) / (1 + c_0), h = D / K
    q = sch.schedule_plan(3, 0.05, 0.004, steps=3)
    assert q.gains == pytest.approx((1 - 1 / 30, 1.0, 1 + 1 / 30), abs=1e-15)
    assert q.residual == pytest.approx((1 / 60 + 0.004) / (1 - 1 / 30), rel=1e-12)
    one = sch.schedule_plan(1, 0.05, 0.004)
    assert one.gains == (1.0,) and one.residual == pytest.approx(0.054, rel=1e-12)


# ------------------------------------------------------------------------------ exact intervals, closed forms


def test_state_intervals_of_eq38_on_a_capacitor_shift_with_the_gain():
    # Eq. (38) on a capacitor C: stable iff C + Cn > 0, Co < -(C + Cn), Lo2 > 0 (docs/stable_designs.md). With
    # C = Cp (1 + d) and Cn, Co times the gain g: (1 + d) in (0.9 g, 1.2 g) for Cn = -0.9 Cp, Co = -0.3 Cp
    sh = eq38(Ro=1e3, Lo1=0.1, Co=-0.3 * CP, Lo2=0.01, Cn=-0.9 * CP)
    plan = sch.schedule_plan(3, 0.05, 0.0, steps=3)
    checks, sched = sch.state_checks(capacitor_source(CP), CP, sh, plan, models=IDEAL)
    for g, st, res in zip(plan.gains, sched.states, checks, strict=True):
        assert st.stable == pytest.approx((0.9 * g - 1, 1.2 * g - 1), rel=1e-7)
        assert res[0].method == "source-scaled"
    assert sched.safe  # every state covers its selection: 0.9 g - 1 < a and 1.2 g - 1 > b
    lo1 = sched.states[1].stable
    for g, st in zip(plan.gains, sched.states, strict=True):  # the interval moves by exactly the gain
        assert 1 + st.stable[0] == pytest.approx(g * (1 + lo1[0]), rel=1e-7)
        assert 1 + st.stable[1] == pytest.approx(g * (1 + lo1[1]), rel=1e-7)


def test_trim_schedule_of_parallel_nc_states_is_safe_up_to_the_closed_form_step():
    # -0.95 Cp g | R on Cp (1 + d): stable iff d > 0.95 g - 1. Gains of the coarse plan above; coverage
    # 0.95 g_k - 1 < a_k - step is tightest for state 2 (g 1.01875, a 0): step < 1 - 0.95 x 1.01875 = 0.0321875
    sh = C(-0.95 * CP) | R(1e3)
    for step, safe in ((0.0320, True), (0.0324, False)):
        plan = sch.schedule_plan(4, 0.05, step, steps=5)
        _, sched = sch.state_checks(capacitor_source(CP), CP, sh, plan, models=IDEAL)
        assert sched.safe is safe
        for g, st in zip(plan.gains, sched.states, strict=True):
            assert st.stable[0] == pytest.approx(0.95 * g - 1, rel=1e-7) and st.stable[1] == math.inf


def _bvd(Cp, Cm, Lm, Rm):
    def Ys(f):
        s = 2j * np.pi * np.asarray(f, float)
        return s * Cp + s * Cm / (Lm * Cm * s**2 + Rm * Cm * s + 1)

    return Ys


def test_source_scaled_bound_of_a_series_nc_is_the_bonded_capacitance():
    # series NC R + (-b) on a BVD patch (Cp | Rm-Lm-Cm) scaled as a whole by (1 + d): the bonded (DC)
    # capacitance (Cp + Cm)(1 + d) must stay below b: d < b / (Cp + Cm) - 1 (the fixed-coupling criterion says
    # (b - Cp - Cm) / Cp, larger). Second method: numpy.roots of
    # (1 + d) [Cp P + Cm] (s R Cs + 1) + Cs P, P = Lm Cm s^2 + Rm Cm s + 1, Cs = -b.
    Cm, Lm, Rm, Rs = 12e-9, 2.0, 30.0, 200.0
    b = 1.05 * (CP + Cm)
    res = dhost.source_scaling_check(_bvd(CP, Cm, Lm, Rm), R(Rs) + C(-b), 1e8, Cp=CP)
    assert res.stable
    assert res.drift_range[1] == pytest.approx(b / (CP + Cm) - 1, rel=1e-6)
    assert res.drift_range[1] < (b - CP - Cm) / CP
    P = np.array([Lm * Cm, Rm * Cm, 1.0])
    for d in np.linspace(-0.6, 0.2, 33) + 0.003:
        lhs = np.polymul((1 + d) * np.polyadd(CP * P, [Cm]), [Rs * -b, 1.0])
        roots = np.roots(np.polyadd(lhs, -b * P))
        inside = res.drift_range[0] < d < res.drift_range[1]
        assert (np.max(roots.real) < 0) == inside
    # about a centre: the same run of stable drifts
    again = dhost.source_scaling_check(_bvd(CP, Cm, Lm, Rm), R(Rs) + C(-b), 1e8, Cp=CP, centre=0.03)
    assert again.drift_range == pytest.approx(res.drift_range, rel=1e-6)
    assert dhost.source_scaling_check(_bvd(CP, Cm, Lm, Rm), R(Rs) + C(-b), 1e8, Cp=CP, centre=0.06).drift_range is None


# --------------------------------------------------------------------------------- the drifting host


@pytest.fixture(scope="module")
def drifting():
    cfg = benchmark_config()
    plate, patch = cfg.plate, cfg.piezo_patches()[0]
    return dhost.DriftingHost(plate, patch, (200.0, 3000.0), patch.electromechanics(plate), TEMPERATURE_MODELS["PZT5A"])


def test_drifting_host_follows_the_constant_k31_closed_form(drifting):
    # PZT-5A 4e-3/K, constant k31 and compliance: C_b (1 + d), gamma sqrt(1 + d), K constant, d = 4e-3 (T - 25)
    em0 = drifting.electromechanics
    em = drifting.electromechanics_at(0.03)
    assert em.capacitance_blocked == pytest.approx(1.03 * em0.capacitance_blocked, rel=1e-12)
    assert em.gamma == pytest.approx(math.sqrt(1.03) * em0.gamma, rel=1e-9)
    assert em.stiffness == pytest.approx(em0.stiffness, rel=1e-12)
    assert drifting.temperature_at(0.05) == pytest.approx(37.5, abs=1e-6)
    assert drifting.temperature_at(-0.05) == pytest.approx(12.5, abs=1e-6)
    assert drifting.drift_at(26.0) - drifting.drift_at(24.0) == pytest.approx(2 * 4e-3, rel=1e-9)  # 4e-3 / K
    assert drifting.drift_after(0.02, 1.0) == pytest.approx(0.024, abs=1e-9)
    assert drifting.scaling_error((-0.05, 0.05)) < 1e-12  # the whole source scales: the criterion is exact


def test_fraction_agrees_with_the_as_built_check(drifting):
    host = drifting.host(0.0)
    sh = eq38(Cn=-108.2e-9, Rn=-3.33e6, Ro=2.32e3, Lo1=1.84, Co=-40.4e-9, Lo2=0.102)
    chk = as_built_check(host, sh, A0=1e5, GBW=1e6, spread=1.0)
    assert dhost.fraction_of_eq6(host, dhost.realised_state(sh, (1e5, 1e6))) == pytest.approx(chk.fraction, rel=1e-12)


# ------------------------------------------------------------------------------------------ bad input


@pytest.mark.parametrize(
    ("kwargs", "word"),
    [
        ({"option": "adaptive"}, "option"),
        ({"option": "tracking"}, "option"),  # the tracking references are the benchmark study's
        ({"drift": 0.6}, "drift"),
        ({"states": 0}, "states"),
        ({"steps": 1}, "steps"),
        ({"states": 8, "steps": 4}, "steps"),
        ({"sensor_error": -1.0}, "sensor_error"),
        ({"goal": 1.5}, "goal"),
        ({"state_choices": (3, 2)}, "state_choices"),
        ({"n_eval": 1}, "n_eval"),
    ],
)
def test_bad_options_name_the_parameter(kwargs, word):
    with pytest.raises(ValueError, match=word):
        CompensationOptions(**kwargs)


@pytest.mark.parametrize(
    ("kwargs", "word"),
    [({"spread": 0.5}, "spread"), ({"leak": ()}, "leak"), ({"margin": -0.1}, "margin"), ({"popsize": 0}, "popsize")],
)
def test_bad_settings_name_the_parameter(kwargs, word):
    with pytest.raises(ValueError, match=word):
        dhost.AsBuiltSettings(**kwargs)


def test_bad_calls_raise(drifting):
    with pytest.raises(ValueError, match="factor"):
        dhost.scale_nic_gains(realise(C(-1e-9)), 0.0)
    with pytest.raises(ValueError, match="not reached"):
        drifting.temperature_at(0.9)  # beyond the model's -20 .. 125 degC
    with pytest.raises(ValueError, match="steps"):
        sch.schedule_plan(4, 0.05, 0.0, steps=3)
    with pytest.raises(ValueError, match="centre"):
        dhost.source_scaling_check(capacitor_source(CP), C(-0.5 * CP), 1e8, Cp=CP, centre=-1.0)
    with pytest.raises(ValueError, match="states"):
        cm.scheduled_design(drifting, CompensationOptions(), dhost.AsBuiltSettings())
    with pytest.raises(ValueError, match="evaluate_fixed"):
        cm.compensate(drifting, CompensationOptions(option="fixed"))


@pytest.mark.slow
def test_modal_state_checks_under_given_patch_values_scale_them_as_the_drifting_host():
    # a state's modal check at the values of another model scales them as the temperature model scales the
    # default one: given the default's own values it is the same check; given the strain-clamped variant's
    # (blocked capacitance 4 % lower) the range moves
    from shuntcircuit.design.targets import compute_targets
    from shuntcircuit.stability.as_built import modal_cutoff
    from shuntcircuit.stability.nyquist_matrix import plate_source_matrix

    cfg = benchmark_config()
    tg = compute_targets(cfg)
    dh = dhost.DriftingHost.from_targets(cfg, tg, 0)
    sh = eq38(**FORMER_P1)  # an Eq. (38) state (the job's former recommendation)
    gain = 1.02  # one state, its gain matched to +2 %
    res = cm.CompensationResult("one state", "scheduled", 0.0, 0.0, 0.0, 0.0, True, "", (sh,), (gain,), (), ())
    opts = CompensationOptions(option="scheduled", states=1, drift=0.01, sensor_error=0.0, temperature_step=0.0)
    st = dhost.AsBuiltSettings.from_config(cfg)
    src = plate_source_matrix(cfg.plate, list(tg.patches), f_cut=modal_cutoff(2e6), **tg.patch_values())
    ((_, need, a),) = sch.modal_state_checks(res, dh, opts, st, src, tg.patches)
    ((_, _, b),) = sch.modal_state_checks(res, dh, opts, st, src, tg.patches, values=tg.patch_values())
    assert need == pytest.approx(1 - 0.99 / 1.02, rel=1e-12)  # the cell [-1 %, +1 %] about the gain's +2 %
    assert a.drift_range == pytest.approx(b.drift_range, rel=1e-9, abs=1e-12)
    vals = dict(tg.variant_values())["mid-plane arm, no membrane"]
    ((_, _, c),) = sch.modal_state_checks(res, dh, opts, st, src, tg.patches, values=vals)
    assert abs(c.drift_range[0] - a.drift_range[0]) > 1e-3


def test_capacitance_uncertainty_widens_every_residual(drifting):
    # an uncertain blocked capacitance (config [uncertainty] capacitance) moves the point a state's gain matches:
    # the schedule's step and the benchmark's tracking residual grow by closed forms
    base = CompensationOptions(option="scheduled", states=8)
    unc = CompensationOptions(option="scheduled", states=8, cp_uncertainty=0.01)
    assert sch.schedule_step(drifting, unc) - sch.schedule_step(drifting, base) == pytest.approx(1.05 * 0.01)
    plan0 = sch.schedule_plan(8, 0.05, sch.schedule_step(drifting, base))
    plan1 = sch.schedule_plan(8, 0.05, sch.schedule_step(drifting, unc))
    # residual = max_k ((1 + b_k + step) / g_k - 1, 1 - (1 + a_k - step) / g_k): the step enters divided by a gain
    assert 1.05 * 0.01 / max(plan1.gains) - 1e-12 <= plan1.residual - plan0.residual <= 1.05 * 0.01 / min(plan1.gains)
    bench = _bench()
    assert bench.tracking_residual(unc, 0.01, 0.1) - bench.tracking_residual(base, 0.01, 0.1) == pytest.approx(0.0105)
    with pytest.raises(ValueError, match=r"cp_uncertainty must be in \[0, 0.3\)"):
        CompensationOptions(cp_uncertainty=0.3)


def _bench():
    """The benchmark study (benchmarks/bench_compensation.py) as a module (its thread settings not kept)."""
    path = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_compensation.py"
    spec = importlib.util.spec_from_file_location("bench_compensation", path)
    mod = importlib.util.module_from_spec(spec)
    with mock.patch.dict(os.environ):
        spec.loader.exec_module(mod)
    return mod


def test_tracking_references_follow_the_patch_with_their_mismatch():
    # the study's tracking shunt: the NIC's reference capacitor (so the converted -C) is (1 + mu)(1 + tau delta)
    # times nominal; ideal NIC: Y = s (-100 nF) (1 + mu)(1 + tau delta) - 1 / 3.3 Mohm (the resistor does not track)
    bench = _bench()
    tree = realise(C(-100e-9) | R(-3.3e6))
    s = 2j * np.pi * F
    for delta, mu, tau in ((0.02, 0.01, 1.1), (-0.05, -0.01, 0.9)):
        got = bench.tracking_shunt(tree, delta, mu, tau)
        want = s * (-100e-9) * (1 + mu) * (1 + tau * delta) - 1 / 3.3e6
        assert np.allclose(got.admittance(F), want, rtol=1e-12, atol=0)
