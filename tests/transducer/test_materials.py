"""Material library: PZT-5A, PZT-5H, PZT-4 by name, in the config, with hand-computed capacitances and couplings."""

import dataclasses
import math
import tomllib

import pytest

from shuntcircuit.config import ConfigError, benchmark_path, config_from_dict
from shuntcircuit.mechanics.plate import PatchGeometry
from shuntcircuit.transducer.piezo import MATERIALS, PZT4, PZT5A, PZT5H, Patch, PiezoMaterial, material_by_name

EPS0 = 8.8541878128e-12  # F/m, CODATA 2018, typed in independently of the module's constant

# Independent copies of the tabulated constants (SI): d31, s11E, s12E, eps33T / eps0, density
TABLE = {
    "PZT5A": (-171e-12, 16.4e-12, -5.74e-12, 1700.0, 7750.0),
    "PZT5H": (-274e-12, 16.5e-12, -4.78e-12, 3400.0, 7500.0),
    "PZT4": (-123e-12, 12.3e-12, -4.05e-12, 1300.0, 7500.0),
}
# Literature planar couplings (data sheets, two digits)
KP_LITERATURE = {"PZT5A": 0.60, "PZT5H": 0.65, "PZT4": 0.58}
A, T = 0.05 * 0.05, 0.2e-3  # 50 x 50 x 0.2 mm patch


def _patch(material):
    return Patch(geometry=PatchGeometry(0.3, 0.3, 0.05), thickness=T, material=material)


def _bench_dict():
    return tomllib.loads(benchmark_path().read_text())


def test_library_names_and_objects():
    assert set(MATERIALS) == {"PZT5A", "PZT5H", "PZT4"}
    assert MATERIALS["PZT5A"] is PZT5A and MATERIALS["PZT5H"] is PZT5H and MATERIALS["PZT4"] is PZT4
    for key, m in MATERIALS.items():
        assert material_by_name(key) is m
        assert isinstance(m, PiezoMaterial)
        assert m.source and m.name != "custom"


@pytest.mark.parametrize("key", sorted(TABLE))
def test_constants_match_the_table(key):
    d31, s11, s12, er, rho = TABLE[key]
    m = MATERIALS[key]
    assert (m.d31, m.s11E, m.s12E, m.density) == (d31, s11, s12, rho)
    assert m.eps33T == pytest.approx(er * EPS0, rel=1e-12)


def test_pzt5a_unchanged():
    # bit-identical to the values before the library existed
    assert PZT5A == PiezoMaterial(
        d31=-171e-12, s11E=16.4e-12, s12E=-5.74e-12, eps33T=1700 * EPS0, density=7750.0, eps33S=830 * EPS0
    )
    assert PZT5A.name == "PZT-5A"
    assert "Erturk" in PZT5A.source


@pytest.mark.parametrize("key", sorted(TABLE))
def test_free_capacitance_by_hand(key):
    _, _, _, er, _ = TABLE[key]
    c_hand = er * EPS0 * A / T
    assert _patch(MATERIALS[key]).capacitance_free == pytest.approx(c_hand, rel=1e-12)


@pytest.mark.parametrize("key", sorted(TABLE))
def test_planar_coupling_and_blocked_capacitance_by_hand(key):
    d31, s11, s12, er, _ = TABLE[key]
    eps_t = er * EPS0
    kp2 = 2 * d31**2 / (eps_t * (s11 + s12))
    m = MATERIALS[key]
    assert m.kp == pytest.approx(math.sqrt(kp2), rel=1e-12)
    assert m.k31 == pytest.approx(abs(d31) / math.sqrt(s11 * eps_t), rel=1e-12)
    assert _patch(m).capacitance_blocked == pytest.approx(eps_t * (1 - kp2) * A / T, rel=1e-12)


@pytest.mark.parametrize("key", sorted(TABLE))
def test_planar_coupling_within_literature_range(key):
    assert MATERIALS[key].kp == pytest.approx(KP_LITERATURE[key], abs=0.05)


def test_softer_ceramic_couples_more():
    # the "soft" PZT-5H couples more than PZT-5A, the "hard" PZT-4 less
    assert PZT5H.kp > PZT5A.kp > PZT4.kp


def test_material_by_name_unknown_lists_valid_names():
    with pytest.raises(ValueError, match=r"PZT-XYZ.*\['PZT4', 'PZT5A', 'PZT5H'\]"):
        material_by_name("PZT-XYZ")
    with pytest.raises(ValueError, match="valid names"):
        material_by_name(None)


@pytest.mark.parametrize("key", sorted(TABLE))
def test_config_preset_selects_material(key):
    d = _bench_dict()
    d["material"] = {"preset": key}
    cfg = config_from_dict(d)
    assert cfg.material is MATERIALS[key]
    assert all(p.material is MATERIALS[key] for p in cfg.piezo_patches())


def test_config_default_preset_is_pzt5a():
    d = _bench_dict()
    d["material"] = {}
    assert config_from_dict(d).material is PZT5A


def test_config_unknown_preset_names_valid_ones():
    d = _bench_dict()
    d["material"] = {"preset": "PZT8"}
    with pytest.raises(ConfigError, match=r"material.preset must be one of \['PZT4', 'PZT5A', 'PZT5H'\]; got 'PZT8'"):
        config_from_dict(d)


def test_config_override_marks_the_name():
    d = _bench_dict()
    d["material"] = {"preset": "PZT5H", "d31": -250e-12}
    m = config_from_dict(d).material
    assert m == dataclasses.replace(PZT5H, d31=-250e-12)
    assert m.d31 == -250e-12 and m.s11E == PZT5H.s11E
    assert m.name == "PZT-5H (modified: d31)"
    assert "modified in the config: d31" in m.source and "Berlincourt" in m.source


def test_config_override_with_explicit_name():
    d = _bench_dict()
    d["material"] = {"preset": "PZT5A", "density": 7800.0, "name": "my batch"}
    m = config_from_dict(d).material
    assert m.name == "my batch" and m.density == 7800.0


@pytest.mark.parametrize(
    ("table", "message"),
    [
        ({"d31": "-171e-12"}, "material.d31 must be a number"),
        ({"name": 3.0}, "material.name must be a string"),
        ({"s12E": 20e-12}, "material: s12E must satisfy"),
    ],
)
def test_config_bad_override(table, message):
    d = _bench_dict()
    d["material"] = {"preset": "PZT4", **table}
    with pytest.raises(ConfigError, match=message):
        config_from_dict(d)


def test_to_dict_records_name_and_source():
    rec = PZT5H.to_dict()
    assert rec["name"] == "PZT-5H" and rec["source"] == PZT5H.source
    assert rec["eps33T_rel"] == pytest.approx(3400.0, rel=1e-12)
    assert rec["kp"] == PZT5H.kp


def test_labels_must_be_strings():
    with pytest.raises(TypeError, match="name must be a str"):
        dataclasses.replace(PZT5A, name=None)
