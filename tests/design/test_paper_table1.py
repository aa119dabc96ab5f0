"""The paper's Table 1 shunts: symbolic (lcapy) vs numeric vs ngspice (both runners, both netlist forms),
and the committed netlists/paper_table1/*.cir are what the documented command writes."""

from pathlib import Path

import numpy as np
import pytest
from _helpers import eq38_closed_form

from shuntcircuit.circuits import eq38
from shuntcircuit.circuits.realise import realise
from shuntcircuit.cli import main
from shuntcircuit.spice.runner import ac_impedance, log_grid
from shuntcircuit.spice.writer import IDEAL_GAIN, PAPER_TABLE1, write_table1

ROOT = Path(__file__).resolve().parents[2]
COMMITTED = ROOT / "netlists" / "paper_table1"
F = log_grid(10.0, 10e3, 40)  # 10 Hz .. 10 kHz, 121 points
RTOL = 1e-6


def test_table1_values_as_printed():
    # Table 1 of the paper, in its printed units (kohm, H, nF, H, nF)
    printed = {
        "P1": (2.755, 3.215, -98.02, -0.1645),
        "P2": (4.512, 4.784, -61.11, -0.2695),
        "P3": (2.795, 3.122, -97.39, -0.1669),
        "P4": (4.584, 4.490, -60.69, -0.2752),
        "P5": (2.755, 3.225, -97.96, -0.1645),
        "P6": (4.419, 4.902, -60.69, -0.2645),
    }
    assert list(PAPER_TABLE1) == list(printed)
    for name, (ro, lo1, co, lo2) in printed.items():
        v = PAPER_TABLE1[name]
        assert (v["Ro"], v["Lo1"], v["Co"], v["Lo2"], v["Cn"]) == pytest.approx(
            (ro * 1e3, lo1, co * 1e-9, lo2, -92.68e-9), rel=1e-15
        )


@pytest.fixture(scope="module")
def netlists(tmp_path_factory):
    d = tmp_path_factory.mktemp("table1")
    write_table1(d)
    return d


@pytest.mark.slow
@pytest.mark.ngspice
@pytest.mark.parametrize("name", list(PAPER_TABLE1))
def test_symbolic_numeric_ngspice_agree(name, netlists):
    import sympy

    vals = PAPER_TABLE1[name]
    op = eq38(**vals)
    z_hand = eq38_closed_form(F, **vals)
    z_num = op.impedance(F)
    z_sym = sympy.lambdify(op.s, op.expr, "numpy")(2j * np.pi * F)
    np.testing.assert_allclose(z_num, z_hand, rtol=1e-12)
    np.testing.assert_allclose(z_sym, z_num, rtol=RTOL)
    real = realise(op)
    np.testing.assert_allclose(sympy.lambdify(real.s, real.expr, "numpy")(2j * np.pi * F), z_num, rtol=RTOL)
    # tighter, form by form: passive is exact to rounding; the nic form is the VCVS gain-1e9 NIC exactly
    tight = {f"{name}_passive.cir": (z_num, 1e-11), f"{name}.cir": (realise(op, A0=IDEAL_GAIN).impedance(F), 1e-10)}
    for fname, sub in ((f"{name}.cir", f"SHUNT_{name}"), (f"{name}_passive.cir", f"SHUNT_{name}_passive")):
        for runner in ("pyspice", "batch"):
            z_sp = ac_impedance(netlists / fname, sub, F, runner=runner)
            np.testing.assert_allclose(z_sp, z_num, rtol=RTOL, err_msg=f"{fname} {runner}")
            np.testing.assert_allclose(z_sp, z_sym, rtol=RTOL, err_msg=f"{fname} {runner}")
            ref, tol = tight[fname]
            np.testing.assert_allclose(z_sp, ref, rtol=tol, err_msg=f"{fname} {runner}")


@pytest.mark.ngspice
def test_nic_form_uses_two_nics_of_fig13(netlists):
    text = (netlists / "P1.cir").read_text()
    assert text.count("SHUNT_P1_OA1\n") == 3  # two instances (U1, U2) + the .ends line
    assert "-" not in "".join(
        ln.split()[-1] for ln in text.splitlines() if ln[:1] in ("R", "L", "C")
    )  # only positive R, L, C


def test_committed_netlists_are_current(netlists, tmp_path):
    expected = sorted([f"P{k}.cir" for k in range(1, 7)] + [f"P{k}_passive.cir" for k in range(1, 7)])
    assert sorted(p.name for p in COMMITTED.glob("*.cir")) == expected, (
        "run: python examples/paper_table1.py --write-netlists"
    )
    cli_dir = tmp_path / "cli"
    assert main(["netlist", "--table1", str(cli_dir)]) == 0
    for fname in expected:
        committed = (COMMITTED / fname).read_bytes()
        assert (netlists / fname).read_bytes() == committed, (
            f"{fname} is stale: run python examples/paper_table1.py --write-netlists"
        )
        assert (cli_dir / fname).read_bytes() == committed


@pytest.mark.slow
@pytest.mark.ngspice
def test_example_ac_sweep_runs(tmp_path, capsys):
    import importlib.util

    spec = importlib.util.spec_from_file_location("table1_ac_sweep", ROOT / "examples" / "table1_ac_sweep.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert mod.main(["--patch", "P2", "--out", str(tmp_path), "--points-per-decade", "10"]) == 0
    out = capsys.readouterr().out
    assert "Z(s) symbolic:" in out
    errs = [float(ln.rsplit(":", 1)[1]) for ln in out.splitlines() if ln.startswith("max |Z/Z_symbolic - 1|")]
    assert len(errs) == 2 and max(errs) < RTOL
    assert (tmp_path / "P2_ac_sweep.png").stat().st_size > 10_000
    assert (tmp_path / "P2.cir").exists() and (tmp_path / "P2_passive.cir").exists()
