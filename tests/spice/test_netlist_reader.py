"""Netlist reader: round trips through the project's writer, SPICE values, and refusal of unsafe input."""

import json
import re
import subprocess

import numpy as np
import pytest
from _helpers import CN, CP, TABLE1

from shuntcircuit.circuits import C, R, eq38
from shuntcircuit.circuits.nic import NIC
from shuntcircuit.cli import main
from shuntcircuit.spice import reader as nr
from shuntcircuit.stability import assess as sa
from shuntcircuit.stability import loop as st

P1 = (*TABLE1["P1"], CN)
F = np.geomspace(10, 1e5, 50)


def _writer():
    from shuntcircuit.spice.writer import netlist_text

    return netlist_text


@pytest.mark.parametrize(
    "text, value",
    [
        ("90.86n", 90.86e-9),
        ("2.755k", 2755.0),
        ("1meg", 1e6),
        ("1M", 1e-3),
        ("10uF", 10e-6),
        ("-164.5m", -0.1645),
        ("1e-9", 1e-9),
        ("3.3pF", 3.3e-12),
        ("2mil", 50.8e-6),
    ],
)
def test_parse_value(text, value):
    assert nr.parse_value(text) == pytest.approx(value, rel=1e-15)


@pytest.mark.parametrize("bad", ["1k*2", "sqrt(2)", "{2*pi}", "", "1e999", "abc"])
def test_parse_value_rejects(bad):
    with pytest.raises(nr.NetlistError):
        nr.parse_value(bad)


# --- the one value grammar (SPICE: suffix case-insensitive, M = milli; only unit names may follow) ------------
@pytest.mark.parametrize(
    "text, value",
    [
        ("2.755M", 2.755e-3),
        ("2.755m", 2.755e-3),
        ("2.755meg", 2.755e6),
        ("2.755MEG", 2.755e6),
        ("10uF", 1e-5),
        ("1mil", 25.4e-6),
        ("1kohm", 1e3),
        ("3.215H", 3.215),
        ("1e-9f", 1e-24),
        ("100Hz", 100.0),
        ("1megHz", 1e6),
        ("5V", 5.0),
        ("2mA", 2e-3),
        ("1us", 1e-6),
        ("1F", 1e-15),
    ],
)
def test_parse_value_spice_grammar(text, value):
    assert nr.parse_value(text) == pytest.approx(value, rel=1e-15)


@pytest.mark.parametrize("bad", ["1zz", "10kx", "1kohms", "1meg2", "2.7k5", "1 k", "1e", "--1"])
def test_parse_value_refuses_letters_that_are_no_unit(bad):
    # ngspice would read "1zz" as 1 (it ignores any trailing letters); we refuse and name the text
    with pytest.raises(nr.NetlistError, match=re.escape(repr(bad))) as err:
        nr.parse_value(bad, "--cp")
    assert str(err.value).startswith("--cp")


def test_parse_value_is_exact_for_written_values():
    from shuntcircuit.spice.writer import format_value

    for x in (2755.0, -98.02e-9, -0.1645, 1e6, 0.1 + 0.2, 123456789.123456789e-12, 5e-324 * 1e300):
        assert nr.parse_value(format_value(x)) == x


def test_one_whitelist_for_both_readers(tmp_path):
    # the reader and the AC runner's screen (read_netlist_checked) are the same function and the same set
    import inspect

    from shuntcircuit.spice import runner, writer

    text = ".subckt SHUNT_A a b\nR1 a b 1k\n.ends\n.control\nshell touch x\n.endc\n"
    path = tmp_path / "evil.cir"
    path.write_text(text)
    with pytest.raises(nr.NetlistError, match="refused") as e1:
        nr.parse_netlist(text)
    with pytest.raises(nr.NetlistError, match="refused") as e2:
        runner.read_netlist_checked(path, "SHUNT_A")
    assert "'.control'" in str(e1.value) and "'.control'" in str(e2.value)
    assert runner.read_netlist_checked is nr.read_netlist_checked
    assert not hasattr(writer, "check_netlist_text") and not hasattr(writer, "parse_value")
    assert "_screen(" in inspect.getsource(nr.parse_netlist)
    assert "_screen(" in inspect.getsource(nr.check_netlist_text)
    # what one accepts, the other accepts: a deck of the writer, with .end and .title
    ok = "* c\n.title t\n.param r = 1k\n.subckt SHUNT_A a b\nR1 a b {r}\n.ends\n.end\n"
    assert nr.check_netlist_text(ok) == {"shunt_a": ["a", "b"]}
    assert nr.read_oneport(ok).impedance(1.0) == pytest.approx(1e3)
    for card in (".model D1 D", ".func f(x) = {x}", ".ic v(a)=0", ".global g", ".include x.cir"):
        bad = ".subckt SHUNT_A a b\nR1 a b 1k\n.ends\n" + card + "\n"
        for reader in (nr.check_netlist_text, nr.parse_netlist):
            with pytest.raises(nr.NetlistError, match="refused"):
                reader(bad)


def test_round_trip_passive_eq38():
    sh = eq38(*P1)
    back = nr.read_oneport(_writer()(sh, "P1", form="passive"))
    np.testing.assert_allclose(back.impedance(F), sh.impedance(F), rtol=1e-12)


def test_hand_written_deck_with_params_and_continuation():
    text = """my shunt deck
.param rval = 2.755k
* a comment .control inside a comment is harmless (never passed on)
.subckt SHUNT_X a b
R1 a n1 {rval}
L1 a n1 3.215H
Cx n1 n2 -98.02nF ; inline comment
L2 n2 b
+ -164.5m
Cn a b -92.68n
.ends SHUNT_X
.end
"""
    back = nr.read_oneport(text)
    np.testing.assert_allclose(back.impedance(F), eq38(*P1).impedance(F), rtol=1e-12)


def test_bridge_is_not_reducible_but_assessed_by_mna():
    # Wheatstone bridge of resistors with a capacitor in the middle: not series/parallel
    text = """.subckt SHUNT_B a b
R1 a x 1k
R2 a y 2k
R3 x b 2k
R4 y b 1k
C5 x y 10n
.ends
"""
    with pytest.raises(nr.NotReducible):
        nr.read_oneport(text)
    v = sa.assess_netlist(text, CP, spice=False)
    assert v.stable  # passive network: must be stable
    assert v.evidence["netlist"]["reduced_to"] is None


def test_nic_form_assessed_through_mna_matches_python():
    sh = NIC(C(0.8 * CP), 1e3, 1e3, A0=1e5, GBW=1e6) | R(1e4)
    text = _writer()(sh, "S", form="nic", opamp="single-pole")
    v = sa.assess_netlist(text, CP, spice=False)
    np.testing.assert_allclose(np.sort_complex(v.poles), np.sort_complex(st.loop_poles(sh, CP)), rtol=1e-7)
    assert v.stable


MALICIOUS = {
    "control": ".subckt SHUNT_A a b\nR1 a b 1k\n.ends\n.control\nshell touch /tmp/pwned\n.endc\n",
    "control_upper": ".subckt SHUNT_A a b\nR1 a b 1k\n.ends\n.CONTROL\nquit\n.ENDC\n",
    "endc_only": ".subckt SHUNT_A a b\nR1 a b 1k\n.endc\n.ends\n",
    "include": ".include /etc/passwd\n.subckt SHUNT_A a b\nR1 a b 1k\n.ends\n",
    "lib": ".lib models.lib tt\n.subckt SHUNT_A a b\nR1 a b 1k\n.ends\n",
    "exec": ".subckt SHUNT_A a b\nR1 a b 1k\n.ends\n.exec shell ls\n",
    "shell_word": ".subckt SHUNT_A a b\nR1 a b 1k\n.ends\nshell rm -rf /\n",
    "option": ".option rshunt=1e12\n.subckt SHUNT_A a b\nR1 a b 1k\n.ends\n",
    "model": ".model D1 D\n.subckt SHUNT_A a b\nR1 a b 1k\n.ends\n",
    "analysis": ".subckt SHUNT_A a b\nR1 a b 1k\n.ends\n.tran 1u 1m\n",
    "param_expr": ".param x = {2*pi}\n.subckt SHUNT_A a b\nR1 a b {x}\n.ends\n",
    "value_expr": ".subckt SHUNT_A a b\nR1 a b {1k*2}\n.ends\n",
    "bsource_exp": ".subckt SHUNT_A a b\nR1 a b 1k\nB1 a b I = exp(V(a))\n.ends\n",
    "bsource_system": '.subckt SHUNT_A a b\nB1 a b V = system("ls")\n.ends\n',
    "extra_param": ".subckt SHUNT_A a b\nR1 a b 1k m=2\n.ends\n",
    "continuation_smuggle": ".subckt SHUNT_A a b\nR1 a b 1k\n+ .control\n.ends\n",
    "undefined_sub": ".subckt SHUNT_A a b\nX1 a b EVIL\n.ends\n",
    "recursive": ".subckt SHUNT_A a b\nX1 a b SHUNT_A\n.ends\n",
    "bad_node": ".subckt SHUNT_A a b\nR1 a b/../x 1k\n.ends\n",
    "global_ground": ".subckt SHUNT_A a b\nR1 a 0 1k\nR2 a b 1k\n.ends\n",
    "unknown_element": ".subckt SHUNT_A a b\nQ1 a b c npn\n.ends\n",
    "ac_source": ".subckt SHUNT_A a b\nR1 a b 1k\nV1 a b sin(0 1 1k)\n.ends\n",
    "func": ".func f(x) = {x}\n.subckt SHUNT_A a b\nR1 a b 1k\n.ends\n",
}


@pytest.mark.parametrize("key", sorted(MALICIOUS))
def test_malicious_netlists_refused_before_running(key, monkeypatch, tmp_path):
    def boom(*a, **k):  # nothing may run for a refused netlist
        raise AssertionError("subprocess started for a refused netlist")

    monkeypatch.setattr(subprocess, "run", boom)
    marker = tmp_path / "pwned"  # the payload's target, moved here so that the check below can see it
    text = MALICIOUS[key].replace("/tmp/pwned", str(marker))
    with pytest.raises(nr.NetlistError):
        sa.assess_netlist(text, CP)
    path = tmp_path / "evil.cir"
    path.write_text(text)
    assert main(["stability", str(path), "--cp", "90.86n"]) == 2
    assert not marker.exists()


# --- CLI --------------------------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.ngspice
@pytest.mark.parametrize("form", ["passive", "nic"])
def test_cli_table1_unstable_both_forms(form, tmp_path, capsys):
    path = tmp_path / f"p1_{form}.cir"
    path.write_text(_writer()(eq38(*P1), "P1", form=form))
    assert main(["stability", str(path), "--cp", "90.86n"]) == 1
    out = capsys.readouterr().out
    assert "UNSTABLE" in out and "Hz" in out
    assert main(["stability", str(path), "--cp", "90.86e-9", "--json"]) == 1
    d = json.loads(capsys.readouterr().out)
    assert d["status"] == "unstable"
    # closed-form estimate of the growth rate Ro / (2 |Lo2|)
    assert d["unstable"][0]["growth_rate"] == pytest.approx(P1[0] / (2 * abs(P1[3])), rel=0.01)
    assert d["evidence"]["ngspice_transient"]["verdict"] == "growing"


@pytest.mark.ngspice
@pytest.mark.parametrize("form", ["passive", "nic"])
def test_cli_stable_parallel_nc(form, tmp_path, capsys):
    path = tmp_path / "nc.cir"
    path.write_text(_writer()(C(-0.8 * CP) | R(10e3), "NC", form=form))
    assert main(["stability", str(path), "--cp", "90.86n", "--subckt", "NC"]) == 0
    assert "stable" in capsys.readouterr().out


def test_cli_reports_the_blocked_loop_drift_range_in_closed_form(tmp_path, capsys):
    # parallel NC -0.8 Cp | R on the blocked patch: stable while Cp (1 + delta) > 0.8 Cp, i.e. delta > -0.2
    path = tmp_path / "nc.cir"
    path.write_text(_writer()(C(-0.8 * CP) | R(10e3), "NC", form="passive"))
    assert main(["stability", str(path), "--cp", "90.86n", "--subckt", "NC", "--no-spice", "--json"]) == 0
    lo, hi = json.loads(capsys.readouterr().out)["cp_drift_range"]
    assert lo == pytest.approx(-0.2, rel=1e-9) and hi is None  # +inf: no upper bound (JSON null)


def test_cli_bad_cp_and_missing_file(tmp_path, capsys):
    path = tmp_path / "r.cir"
    path.write_text(".subckt SHUNT_R a b\nR1 a b 1k\n.ends\n")
    assert main(["stability", str(path), "--cp", "abc"]) == 2
    assert "--cp" in capsys.readouterr().err
    assert main(["stability", str(path), "--cp=-1n"]) == 2
    assert main(["stability", str(path), "--cp", "0"]) == 2
    assert main(["stability", str(tmp_path / "nope.cir"), "--cp", "1n"]) == 2


def test_cli_lossless_is_not_stable(tmp_path):
    path = tmp_path / "l.cir"
    path.write_text(".subckt SHUNT_L a b\nL1 a b 0.1\n.ends\n")
    assert main(["stability", str(path), "--cp", "90.86n", "--no-spice"]) == 3


@pytest.mark.slow
@pytest.mark.ngspice
def test_cli_on_committed_table1_netlists(capsys):
    from pathlib import Path

    root = Path(__file__).resolve().parents[2] / "netlists" / "paper_table1"
    files = sorted(root.glob("P*.cir"))
    assert len(files) == 12  # committed with the repository (test_paper_table1): absent is a failure
    for path in files:
        assert main(["stability", str(path), "--cp", "90.86n"]) == 1, path
        assert "UNSTABLE" in capsys.readouterr().out
