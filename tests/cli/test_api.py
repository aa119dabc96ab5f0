"""The public API a user types (``import shuntcircuit as sc``) and the netlist-per-patch path without the search:
cheap to import, each name the library's own function, the README's example as printed, and the netlists of
``shuntcircuit netlist CONFIG`` against the closed-form Eq. (38) in ngspice."""

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from _helpers import eq38_closed_form

import shuntcircuit as sc

ROOT = Path(__file__).resolve().parents[2]


def test_import_is_cheap_and_every_name_resolves_lazily():
    code = (
        "import sys, shuntcircuit as sc\n"
        "assert 'numpy' not in sys.modules and 'shuntcircuit.design' not in sys.modules\n"
        "print(sorted(n for n in sc.__all__ if n != '__version__'))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    names = eval(out.stdout)  # noqa: S307 - our own subprocess' list of names
    assert names == sorted(["load_config", "benchmark_config", "design", "eq38", "write_netlist", "ac_impedance",
                            "assess_netlist"])  # fmt: skip
    from shuntcircuit.design.job import design
    from shuntcircuit.spice.runner import ac_impedance

    assert sc.ac_impedance is ac_impedance and callable(sc.design)
    assert sc.design is design or sc.design.__name__ == "shuntcircuit.design"
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        sc.nope  # noqa: B018


@pytest.mark.slow
def test_design_is_callable_even_after_the_design_package_was_imported():
    # Python binds the package to the name `design` once any design module is imported
    code = (
        "import shuntcircuit.design.report, shuntcircuit as sc, tomllib\n"
        "from shuntcircuit.config import benchmark_path, config_from_dict\n"
        "d = tomllib.loads(benchmark_path().read_text()); d['patches'] = d['patches'][:1]\n"
        "r = sc.design(config_from_dict(d), spice=False, recommend=False)\n"
        "print(type(r).__name__, len(r.patches))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["DesignResult", "1"]


@pytest.mark.slow
@pytest.mark.ngspice
def test_netlist_per_patch_without_the_search_matches_the_closed_form(tmp_path):
    from shuntcircuit.cli import main

    cfg = tmp_path / "two.toml"
    text = (ROOT / "examples" / "benchmark.toml").read_text()
    cut = text.index('[[patches]]\nname = "P3"')  # two patches are enough here
    cfg.write_text(text[:cut] + text[text.index("[band]") :])
    assert main(["netlist", str(cfg), "--out", str(tmp_path / "out")]) == 0
    files = sorted((tmp_path / "out").glob("*.cir"))
    assert [f.name for f in files] == ["P1_fit.cir", "P2_fit.cir"]
    from shuntcircuit.spice.reader import parse_value

    f = np.geomspace(200.0, 3000.0, 7)
    for path in files:
        body = path.read_text()
        assert "NOT STABLE" in body  # the benchmark's fit oscillates: the file says so
        line = re.search(r"^\* element values \(SI: ohm, H, F\): (.*)$", body, re.M).group(1)
        vals = {k: parse_value(x, k) for k, x in (item.split(" = ") for item in line.split(", "))}
        z = sc.ac_impedance(path, f"SHUNT_{path.stem}", f)  # the NIC realisation in ngspice
        expected = eq38_closed_form(f, **vals)
        assert np.max(np.abs(z - expected) / np.abs(expected)) < 1e-6


@pytest.mark.ngspice
def test_readme_example_runs_as_printed(benchmark_design, tmp_path, monkeypatch, capsys):
    # every line of the README's Python block, verbatim; only the design job itself is the session's (the same
    # call on the same config, computed once for the suite)
    block = re.search(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), re.S).group(1)
    assert "result = sc.design(cfg)" in block
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sc, "design", lambda cfg: benchmark_design)
    exec(compile(block, "README.md", "exec"), {})  # noqa: S102 - the repository's own README
    out = capsys.readouterr().out.splitlines()
    r = benchmark_design.patches[0].recommended
    assert out[0] == f"P1-P6 {r.label} {r.fraction:.0%} of the Eq. (6) reduction"  # one group: identical patches
    assert out[-1] == "stable"
    assert (tmp_path / "build" / "design" / "summary.json").exists()
    assert (tmp_path / "build" / "design" / "netlists" / "benchmark" / "P1_build.cir").exists()
