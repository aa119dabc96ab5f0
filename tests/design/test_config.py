"""Design configuration: the built-in benchmark and clear errors for bad files."""

import math
import tomllib
from pathlib import Path

import pytest

from shuntcircuit.config import ConfigError, benchmark_config, benchmark_path, config_from_dict, load_config

ROOT = Path(__file__).resolve().parents[2]


def _bench_dict():
    return tomllib.loads(benchmark_path().read_text())


def test_examples_benchmark_is_the_builtin_one():
    assert (ROOT / "examples" / "benchmark.toml").read_text() == benchmark_path().read_text()


def test_benchmark_values_match_the_issue():
    cfg = benchmark_config()
    p = cfg.plate
    assert (p.Lx, p.Ly, p.h, p.E, p.nu, p.rho, p.eta) == (1.2, 1.0, 1.5e-3, 70e9, 0.33, 2700.0, 0.04)
    centres = sorted((s.geometry.x, s.geometry.y) for s in cfg.patches)
    assert centres == sorted((x, y) for x in (0.3, 0.6, 0.9) for y in (0.33, 0.67))
    assert all(s.geometry.a == s.geometry.b == 0.05 and s.thickness == 0.2e-3 for s in cfg.patches)
    # Eq. (1) by hand: MOF = 2 near 195 Hz
    D = 70e9 * 1.5e-3**3 / (12 * (1 - 0.33**2))
    n = 1.2 / (4 * math.pi) * math.sqrt(2700 * 1.5e-3 / D)
    f2 = 2 / (2 * math.pi * 0.04 * n)
    assert f2 == pytest.approx(195, abs=1)
    assert p.frequency_at_mof(2) == pytest.approx(f2, rel=1e-12)  # the loaded plate, not just the hand value
    assert cfg.band.f_max == 3000.0


def test_load_config_roundtrip(tmp_path):
    f = tmp_path / "c.toml"
    f.write_text(benchmark_path().read_text())
    assert load_config(f).patches == benchmark_config().patches


@pytest.mark.parametrize(
    ("mutate", "message"),
    [
        (lambda d: d.pop("plate"), r"missing table \[plate\]"),
        (lambda d: d["plate"].pop("h"), "plate.h"),
        (lambda d: d["plate"].update(h=-1.0), "h must be > 0"),
        (lambda d: d["plate"].update(nu=0.7), "nu must lie in"),
        (lambda d: d["plate"].update(thickness=1.0), r"plate.thickness"),
        (lambda d: d["patches"][2].update(x=1.19), r"patches\[2\]"),
        (lambda d: d["patches"][1].update(x=0.32), "overlap"),
        (lambda d: d["patches"][0].update(name="P1;.control"), "name"),
        (lambda d: d["band"].update(f_max=10.0), "f_min < f_max"),
        (lambda d: d["band"].update(fit_from="low"), "band.fit_from"),
        (lambda d: d["fit"].update(target="finite"), "fit.target"),
        (lambda d: d["opamp"].update(model="lm741"), "opamp.model"),
        (lambda d: d["ensemble"].update(n=0), "ensemble.n"),
        (lambda d: d["stability"].update(drift=0.7), r"stability.drift must lie in \[0, 0.5\).*0.7"),
        (lambda d: d["stability"].update(gbw_spread=0.5), r"stability.gbw_spread must lie in \[1, 100\]"),
        (lambda d: d["stability"].update(margin=0.1), r"stability.margin must lie in \[0, 0.1\)"),
        (lambda d: d["stability"].update(tolerance=0.1), "stability.tolerance"),
        (lambda d: d["stability"].update(drift_model="temperature"), r"stability.drift_model must be one of"),
        (lambda d: d.update(uncertainty={"plate_loss_factor": 0.0}), r"uncertainty.plate_loss_factor .*must lie in"),
        (lambda d: d.update(uncertainty={"plate_loss_factor": "low"}), r"uncertainty.plate_loss_factor"),
        (lambda d: d["material"].update(preset="PZT-XYZ"), "material.preset"),
        (lambda d: d["material"].update(colour=1.0), "material: unknown key"),
        (lambda d: d.update(extra={}), "unknown key"),
        (lambda d: d["plate"].update(E="70GPa"), "plate.E must be a finite number"),
        (lambda d: d.update(search={"include": ["eq38-robust", "lc-ladder"]}), r"search.include .*lc-ladder"),
        (lambda d: d.update(search={"seed": -1}), r"search.seed must be an integer >= 0; got -1"),
        (lambda d: d.update(search={"clearance_steps": [0.004, 0.002]}), "search.clearance_steps must be increasing"),
        (lambda d: d.update(search={"budget": 3}), "unknown key.*search.budget"),
    ],
)
def test_bad_config_names_the_key(mutate, message):
    d = _bench_dict()
    mutate(d)
    with pytest.raises(ConfigError, match=message):
        config_from_dict(d)


def test_missing_file_and_bad_toml(tmp_path):
    with pytest.raises(FileNotFoundError, match="nope.toml"):
        load_config(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[plate\nLx = 1")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_config(bad)


def test_stability_table_defaults_and_values():
    assert benchmark_config().stability.drift == 0.05 and benchmark_config().stability.gbw_spread == 2.0
    d = _bench_dict()
    d.pop("stability")
    assert config_from_dict(d).stability.drift == 0.05  # optional table, documented defaults
    d["stability"] = {"drift": 0.03}
    cfg = config_from_dict(d)
    assert cfg.stability.drift == 0.03 and cfg.stability.gbw_spread == 2.0


def test_drift_model_and_loss_floor_defaults_and_values():
    cfg = benchmark_config()
    assert cfg.stability.drift_model == "both" and cfg.stability.plate_loss_floor == 0.005
    assert cfg.modal_source_options() == {"loss_floor": 0.005, "f_floor": cfg.band.f_min, "drift_model": "both"}
    d = _bench_dict()
    d["stability"] = {"drift_model": "whole"}
    d["uncertainty"] = {"plate_loss_factor": 0.002}
    cfg = config_from_dict(d)
    assert cfg.stability.drift_model == "whole" and cfg.stability.plate_loss_floor == 0.002


def test_options_validate_where_they_are_made():
    # a bad value fails when the options object is made, not deep inside a search
    from shuntcircuit.config import OpampOptions, SearchOptions, StabilityOptions

    with pytest.raises(ConfigError, match=r"stability.drift must lie in \[0, 0.5\).*0.6"):
        StabilityOptions(drift=0.6)
    with pytest.raises(ConfigError, match="opamp: need A0 > 1"):
        OpampOptions(A0=0.5)
    with pytest.raises(ConfigError, match="search.verify_f_cut must be > 0 Hz"):
        SearchOptions(verify_f_cut=0.0)
    d = _bench_dict()
    d["search"] = {"include": ["parallel-nc", "series-nc"], "seed": 3}
    cfg = config_from_dict(d)
    assert cfg.search.include == ("parallel-nc", "series-nc") and cfg.search.seed == 3
    assert benchmark_config().search == SearchOptions()  # the optional table has the documented defaults


@pytest.mark.parametrize(
    ("key", "value", "match"),
    [
        ("variant", "fast", r"cosim.variant must be one of 'recommended', 'build', 'passive'; got 'fast'"),
        ("points", 1, r"cosim.points must be an integer in \[2, 2000\]; got 1"),
        ("transient", 11.0, r"cosim.transient must lie in \[0, 10\] s"),
        ("after_design", "yes", r"cosim.after_design must be true or false; got 'yes'"),
        ("speed", 1, r"unknown key\(s\) \['cosim.speed'\]"),
    ],
)
def test_cosim_table_is_validated(key, value, match):
    import tomllib

    from shuntcircuit.cli.cosim import VARIANTS
    from shuntcircuit.config import COSIM_VARIANTS, benchmark_path, config_from_dict

    assert VARIANTS is COSIM_VARIANTS  # the CLI and the config read the same table
    d = tomllib.loads(benchmark_path().read_text())
    d.setdefault("cosim", {})[key] = value
    with pytest.raises(ConfigError, match=match):
        config_from_dict(d)
