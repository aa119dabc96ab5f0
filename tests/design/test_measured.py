"""Measured capacitances in the config replace the model's, end to end (targets, search host, netlist header)."""

from __future__ import annotations

import copy
import tomllib

import numpy as np
import pytest

from shuntcircuit.config import ConfigError, benchmark_path, config_from_dict
from shuntcircuit.design.files import _cp_origin
from shuntcircuit.design.host import host_model
from shuntcircuit.design.targets import compute_targets


def _data():
    return tomllib.loads(benchmark_path().read_text())


def test_measured_values_equal_to_the_model_change_nothing():
    base = compute_targets(config_from_dict(_data()))
    em = base.electromechanics[0]
    d = _data()
    p = base.patches[0]
    d["patches"][0]["C_blocked"] = em.capacitance_blocked
    d["patches"][0]["C_lowfreq"] = em.static_capacitance(p.static_compliance(config_from_dict(d).plate))
    t = compute_targets(config_from_dict(d))
    assert t.electromechanics[0].capacitance_blocked == em.capacitance_blocked
    assert t.electromechanics[0].gamma == pytest.approx(em.gamma, rel=1e-12)
    np.testing.assert_allclose(t.Z_target[0], base.Z_target[0], rtol=1e-10)
    assert "measured C_blocked+C_lowfreq" in t.electromechanics[0].model


def test_measured_capacitances_are_used_everywhere():
    d = _data()
    cb, clf = 121.0e-9, 140.0e-9  # as an LCR meter might read them on the bench
    d["patches"][1]["C_blocked"] = cb
    d["patches"][1]["C_lowfreq"] = clf
    cfg = config_from_dict(d)
    t = compute_targets(cfg)
    em = t.electromechanics[1]
    G = t.patches[1].static_compliance(cfg.plate)
    assert em.capacitance_blocked == cb
    # closed form: C_LF = C_b + gamma^2 G / (1 + K G) holds with the calibrated gamma
    assert cb + em.gamma**2 * G / (1 + em.stiffness * G) == pytest.approx(clf, rel=1e-12)
    # the other patches keep the model
    assert t.electromechanics[0].capacitance_blocked != cb and "measured" not in t.electromechanics[0].model
    vals = t.patch_values()
    assert vals["Cp"][1] == cb and vals["gamma"][1] == em.gamma
    host = host_model(cfg.plate, t.patches[1], n_patches=6, Cp=cb, gamma=em.gamma, stiffness=em.stiffness)
    assert host.C_LF == pytest.approx(clf, rel=1e-12)
    assert _cp_origin(cfg, "P2") == "measured" and _cp_origin(cfg, "P1") == "model"


@pytest.mark.parametrize(
    "extra, match",
    [
        ({"C_blocked": -1e-9}, "C_blocked must be a measured capacitance"),
        ({"C_lowfreq": 2.0}, "C_lowfreq must be a measured capacitance"),
        ({"C_blocked": 130e-9, "C_lowfreq": 120e-9}, "C_lowfreq must exceed C_blocked"),
    ],
)
def test_bad_measured_values_are_refused_with_the_key(extra, match):
    d = copy.deepcopy(_data())
    d["patches"][0].update(extra)
    with pytest.raises(ConfigError, match=match):
        config_from_dict(d)


def test_cp_uncertainty_widens_the_drift_every_check_covers():
    from shuntcircuit.config import StabilityOptions

    assert StabilityOptions(drift=0.05).required_drift == 0.05
    # the true value within +/-2 % of the given one, then +/-5 % drift: (1.05)(1.02) - 1 on the upper side
    assert StabilityOptions(drift=0.05, cp_uncertainty=0.02).required_drift == pytest.approx(0.071, rel=1e-12)
    d = _data()
    assert config_from_dict(d).stability.cp_uncertainty == 0.0  # model values: the variants carry the spread
    d.setdefault("uncertainty", {})["capacitance"] = 0.02
    cfg = config_from_dict(d)
    assert cfg.stability.cp_uncertainty == 0.02
    from shuntcircuit.design.verify import _as_built_options

    assert _as_built_options(cfg)["drift"] == pytest.approx(0.071, rel=1e-12)
    d["uncertainty"]["capacitance"] = 0.5
    with pytest.raises(ConfigError, match=r"uncertainty.capacitance .* must lie in \[0, 0.3\)"):
        config_from_dict(d)
    # unset with a measured blocked capacitance: its stated accuracy; stated: what is stated
    from shuntcircuit.config import MEASURED_CB_ACCURACY

    del d["uncertainty"]["capacitance"]
    d["patches"][0]["C_blocked"] = 121.0e-9
    assert config_from_dict(d).stability.cp_uncertainty == MEASURED_CB_ACCURACY == 0.02
    d["uncertainty"]["capacitance"] = 0.005
    assert config_from_dict(d).stability.cp_uncertainty == 0.005
    # the old place is refused with where the key lives now
    d["stability"]["cp_uncertainty"] = 0.01
    with pytest.raises(ConfigError, match=r"stability.cp_uncertainty has moved: write it as uncertainty.capacitance"):
        config_from_dict(d)


def test_model_variants_are_calibrated_to_measured_capacitances():
    from shuntcircuit.transducer.piezo import MODEL_VARIANTS

    base = compute_targets(config_from_dict(_data()))
    assert [n for n, _ in base.variants] == [n for n, _ in MODEL_VARIANTS[1:]]
    # unmeasured: the variants' blocked capacitances are the model's (the clamped one without the membrane term)
    p = base.patches[0]
    cb = {n: ems[0].capacitance_blocked for n, ems in base.variants}
    assert cb["surface arm, no membrane"] == pytest.approx(p.capacitance_blocked, rel=1e-12)
    assert cb["surface arm, membrane"] == pytest.approx(base.electromechanics[0].capacitance_blocked, rel=1e-12)
    # fully measured: every variant has the measured blocked and low-frequency capacitances
    d = _data()
    d["patches"][0]["C_blocked"], d["patches"][0]["C_lowfreq"] = 121.0e-9, 140.0e-9
    t = compute_targets(config_from_dict(d))
    G = p.static_compliance(t_plate := config_from_dict(d).plate)
    for _, ems in t.variants:
        assert ems[0].capacitance_blocked == 121.0e-9
        assert ems[0].static_capacitance(G) == pytest.approx(140.0e-9, rel=1e-12)
    assert t_plate.h == 1.5e-3
    # switched off: no variants; a non-boolean is refused, naming the key
    d.setdefault("uncertainty", {})["model_variants"] = False
    assert compute_targets(config_from_dict(d)).variants == ()
    d["uncertainty"]["model_variants"] = "yes"
    with pytest.raises(ConfigError, match=r"uncertainty.model_variants .* must be true or false; got 'yes'"):
        config_from_dict(d)


def test_built_modal_variants_switch_is_validated():
    d = _data()
    assert config_from_dict(d).hardware.built_modal_variants is False  # default: the one-patch check only
    d.setdefault("hardware", {})["built_modal_variants"] = True
    assert config_from_dict(d).hardware.built_modal_variants is True
    d["hardware"]["built_modal_variants"] = 1
    with pytest.raises(ConfigError, match=r"hardware.built_modal_variants must be true or false; got 1"):
        config_from_dict(d)


def test_compensation_table_is_read_and_validated():
    d = _data()
    c = config_from_dict(d).compensation
    assert (c.option, c.states, c.sensor_error, c.steps) == ("scheduled", 6, 0.25, 256)  # the benchmark's table
    assert c.sensor.startswith("TI TMP117")
    del d["compensation"]
    assert config_from_dict(d).compensation.option == "fixed"  # no table: no compensation
    for option in ("adaptive", "tracking"):  # the tracking references are a study (benchmarks/), not an option
        d["compensation"] = {"option": option}
        with pytest.raises(ConfigError, match=r"compensation: option must be one of 'fixed', 'scheduled'"):
            config_from_dict(d)
    d["compensation"] = {"option": "scheduled", "state_choices": [2, 4]}
    assert config_from_dict(d).compensation.state_choices == (2, 4)
    assert c.modal_variants is False  # the benchmark's: the states under the variants on one patch only
    assert c.cp_uncertainty == 0.0  # from [uncertainty] capacitance, unset on the benchmark
    d2 = _data()
    d2.setdefault("uncertainty", {})["capacitance"] = 0.01
    assert config_from_dict(d2).compensation.cp_uncertainty == 0.01
    d2["compensation"]["cp_uncertainty"] = 0.01
    with pytest.raises(ConfigError, match="not a \\[compensation\\] key: write it as uncertainty.capacitance"):
        config_from_dict(d2)
    d["compensation"] = {"modal_variants": "yes"}
    with pytest.raises(ConfigError, match="modal_variants must be true or false"):
        config_from_dict(d)
    d["compensation"] = {"sensor": "\u00b10.1 K"}
    with pytest.raises(ConfigError, match="sensor must be printable ASCII text"):
        config_from_dict(d)
    d["compensation"] = {"sensor_error": -1.0}
    with pytest.raises(ConfigError, match="sensor_error"):
        config_from_dict(d)
    d["compensation"] = {"unknown": 1}
    with pytest.raises(ConfigError, match=r"compensation.unknown"):
        config_from_dict(d)
