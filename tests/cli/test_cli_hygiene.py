"""Command-line hygiene: bad inputs and output locations are refused up front, with one line naming the
option, its value and what is valid; no traceback for a user error. No test here runs a design."""

from __future__ import annotations

import dataclasses
import shutil

import pytest

from shuntcircuit.cli import main
from shuntcircuit.config import benchmark_config, benchmark_path, load_config

ELEMENTS = ["--Ro", "2.755k", "--Lo1", "1.2", "--Co=-98.02n", "--Lo2", "0.5", "--Cn", "90n"]


def _err(capsys) -> str:
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return err


@pytest.fixture
def no_design(monkeypatch):
    """Fail the test if the design chain starts: every check must come before it."""
    import shuntcircuit.design.job as pipeline

    def boom(*a, **k):
        raise AssertionError("the design started before the inputs were checked")

    monkeypatch.setattr(pipeline, "design", boom)


# output locations, checked before computing
def test_design_out_that_is_a_file_is_refused_first(tmp_path, capsys, no_design):
    f = tmp_path / "file"
    f.write_text("x")
    assert main(["design", "--out", str(f), "--netlists", str(tmp_path / "n")]) == 2
    err = _err(capsys)
    assert "--out" in err and str(f) in err and "existing file" in err


def test_design_netlists_that_is_a_file_is_refused_first(tmp_path, capsys, no_design):
    f = tmp_path / "file"
    f.write_text("x")
    assert main(["design", "--out", str(tmp_path / "o"), "--netlists", str(f)]) == 2
    err = _err(capsys)
    assert "--netlists" in err and str(f) in err


def test_design_unwritable_out_is_refused_first(tmp_path, capsys, no_design):
    assert main(["design", "--out", "/sys/shuntcircuit-x", "--netlists", str(tmp_path / "n")]) == 2
    err = _err(capsys)
    assert "--out" in err and "/sys/shuntcircuit-x" in err and "cannot create or write" in err


def test_output_dir_leaves_no_probe(tmp_path):
    from shuntcircuit.cli._checks import output_dir

    out = output_dir(tmp_path / "a" / "b", "--out")
    assert out.is_dir() and list(out.iterdir()) == []


def test_ac_csv_that_is_a_directory_is_refused_before_the_sweep(tmp_path, capsys):
    net = tmp_path / "x.cir"
    net.write_text("* nothing\n")
    assert main(["ac", str(net), "--csv", str(tmp_path)]) == 2
    assert "--csv" in _err(capsys)


def test_netlist_out_that_is_a_directory_is_refused(tmp_path, capsys):
    assert main(["netlist", *ELEMENTS, "--out", str(tmp_path)]) == 2
    err = _err(capsys)
    assert "--out" in err and "is a directory" in err


# non-ASCII config paths
def test_config_in_a_non_ascii_directory_loads_and_names_itself_in_ascii(tmp_path):
    from shuntcircuit.design.files import netlist_generator
    from shuntcircuit.spice.writer import check_comment

    d = tmp_path / "konfiguration-\u00fc\u00df-\u8a2d\u8a08"
    d.mkdir()
    path = shutil.copy(benchmark_path(), d / "pl\u00e4tte.toml")
    cfg = load_config(path)
    assert cfg.source == str(path)
    gen = check_comment(netlist_generator(cfg), "generator")
    assert "\\u8a2d" in gen and "\\xe4" in gen
    long = dataclasses.replace(cfg, source="x\n" + "\u00e9" * 500)
    check_comment(netlist_generator(long), "generator")


# OSError and Ctrl-C: one line, no traceback
def test_config_that_is_a_directory(tmp_path, capsys, no_design):
    assert main(["design", str(tmp_path), "--out", str(tmp_path / "o")]) == 2
    err = _err(capsys)
    assert "config" in err and str(tmp_path) in err and "directory" in err


def test_os_error_is_one_line(monkeypatch, tmp_path, capsys):
    import shuntcircuit.cli.design as design

    def denied(args):
        raise PermissionError(13, "Permission denied", str(tmp_path / "z"))

    monkeypatch.setattr(design, "run", denied)
    assert main(["design"]) == 2
    err = _err(capsys)
    assert err.count("\n") == 1 and "Permission denied" in err and str(tmp_path / "z") in err


def test_ctrl_c_exits_130_with_one_line(monkeypatch, capsys):
    import shuntcircuit.cli.design as design

    def interrupted(args):
        raise KeyboardInterrupt

    monkeypatch.setattr(design, "run", interrupted)
    assert main(["design"]) == 130
    err = _err(capsys)
    assert err.strip().endswith("interrupted") and err.count("\n") == 1


# bounds and option values
@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["--n-members", "1000000000"], ["--n-members", "1000000000", "1000"]),
        (["--n-members", "0"], ["--n-members", "0"]),
        (["--fmax", "nan"], ["--fmax", "nan"]),
        (["--fmax=-5"], ["--fmax", "-5"]),
        (["--fmax", "5"], ["--fmax", "10 Hz"]),
        (["--df", "0"], ["--df", "0"]),
        (["--df", "inf"], ["--df", "inf"]),
        (["--df", "1e-4"], ["--df", "frequencies"]),
        (["--seed=-1"], ["--seed", "-1"]),
    ],
)
def test_experiment_refuses_bad_options(argv, words, tmp_path, capsys, monkeypatch):
    import shuntcircuit.experiment.virtual as experiment

    def boom(*a, **k):
        raise AssertionError("the experiment started")

    monkeypatch.setattr(experiment, "energy_ratio_experiment", boom)
    assert main(["experiment", *argv, "--out", str(tmp_path / "o")]) == 2
    err = _err(capsys)
    for w in words:
        assert w in err


def test_experiment_netlists_must_be_a_directory(tmp_path, capsys):
    assert main(["experiment", "--netlists", str(tmp_path / "missing"), "--out", str(tmp_path / "o")]) == 2
    assert "--netlists" in _err(capsys)


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["--points", "2000000"], ["--points", "2000000", "200000"]),
        (["--points", "1"], ["--points", "1"]),
        (["--fmax", "inf"], ["--fmax", "inf"]),
        (["--fmin", "nan"], ["--fmin", "nan"]),
    ],
)
def test_ac_refuses_bad_options(argv, words, tmp_path, capsys):
    net = tmp_path / "x.cir"
    net.write_text("* nothing\n")
    assert main(["ac", str(net), *argv]) == 2
    err = _err(capsys)
    for w in words:
        assert w in err


# ignored options are refused
@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["--A0", "1e5"], ["--A0", "single-pole"]),
        (["--GBW", "1e6", "--ilim", "20m"], ["--GBW", "--ilim", "single-pole"]),
        (["--form", "passive", "--R1", "1k"], ["--R1", "passive"]),
        (["--form", "passive", "--opamp", "single-pole"], ["--opamp", "passive"]),
    ],
)
def test_netlist_refuses_ignored_options(argv, words, tmp_path, capsys):
    out = tmp_path / "s.cir"
    assert main(["netlist", *ELEMENTS, "--out", str(out), *argv]) == 2
    err = _err(capsys)
    for w in words:
        assert w in err
    assert not out.exists()


def test_netlist_table1_refuses_other_options(tmp_path, capsys):
    assert main(["netlist", "--table1", str(tmp_path), "--opamp", "single-pole"]) == 2
    assert "--opamp" in _err(capsys)


def test_netlist_single_pole_options_still_work(tmp_path, capsys):
    out = tmp_path / "s.cir"
    argv = ["netlist", *ELEMENTS, "--out", str(out), "--opamp", "single-pole", "--A0", "1e5", "--GBW", "1e6"]
    assert main(argv) == 0
    assert out.is_file()


# an empty fit band is named with what to change
def test_fmof2_above_fmax_is_explained():
    from shuntcircuit.design.targets import compute_targets, fit_band_start

    cfg = benchmark_config()
    f_mof2 = cfg.plate.frequency_at_mof(2.0)
    low = dataclasses.replace(cfg, band=dataclasses.replace(cfg.band, f_max=0.5 * f_mof2))
    for fn in (fit_band_start, compute_targets):
        with pytest.raises(ValueError, match=r"f\(MOF=2\) = .* Hz is above band\.f_max = .*band\.fit_from"):
            fn(low)
