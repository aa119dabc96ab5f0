"""Netlist writer: values, structure, determinism, validation and injection (text only, no simulator)."""

import math
import os
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from shuntcircuit.circuits import C, L, R, eq38
from shuntcircuit.circuits.nic import NIC
from shuntcircuit.cli import main
from shuntcircuit.spice.reader import check_netlist_text, parse_value, read_netlist_checked
from shuntcircuit.spice.writer import (
    IDEAL_GAIN,
    PAPER_TABLE1,
    ac_testbench,
    format_value,
    netlist_text,
    passive_equivalent,
    write_netlist,
)

P1 = PAPER_TABLE1["P1"]


def cards(text):
    """Non-comment, non-blank lines."""
    return [ln for ln in text.splitlines() if ln.strip() and not ln.startswith("*")]


def subckt_body(text, name):
    lines = text.splitlines()
    i = lines.index(next(ln for ln in lines if ln.lower().startswith(f".subckt {name.lower()} ")))
    j = lines.index(f".ends {name}")
    return [ln for ln in lines[i + 1 : j] if not ln.startswith("*")]


# --- values ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "x, text",
    [
        (2755.0, "2.755k"),
        (-98.02e-9, "-98.02n"),
        (-0.1645, "-164.5m"),
        (1e6, "1meg"),
        (1e9, "1g"),
        (3.215, "3.215"),
        (1e-15, "1f"),
        (47e-12, "47p"),
        (2.2e-6, "2.2u"),
        (0.0, "0"),
        (1e-18, "1e-18"),
        (1e16, "1e16"),
    ],
)
def test_format_value_known(x, text):
    assert format_value(x) == text


@settings(max_examples=300, deadline=None)
@given(st.floats(allow_nan=False, allow_infinity=False, min_value=-1e30, max_value=1e30))
def test_format_value_round_trips_exactly(x):
    s = format_value(x)
    assert re.fullmatch(r"-?[0-9.]+(e-?[0-9]+)?(meg|[fpnumkgt])?", s), s
    assert parse_value(s) == x
    assert float(
        s.replace("meg", "e6")
        .replace("f", "e-15")
        .replace("p", "e-12")
        .replace("n", "e-9")
        .replace("u", "e-6")
        .replace("m", "e-3")
        .replace("k", "e3")
        .replace("g", "e9")
        .replace("t", "e12")
    ) == pytest.approx(x, rel=1e-15, abs=0)


@pytest.mark.parametrize(
    "text, x",
    [
        ("90.86n", 90.86e-9),
        ("1meg", 1e6),
        ("1M", 1e-3),
        ("2.755K", 2755.0),
        ("1e-9", 1e-9),
        (" -3.5u ", -3.5e-6),
        (".5", 0.5),
        (12, 12.0),
    ],
)
def test_parse_value(text, x):
    assert parse_value(text) == x


@pytest.mark.parametrize("bad", ["10kx", "", "nan", "inf", "1e999", "1,5", "5 k", "k", True, None])
def test_parse_value_rejects(bad):
    with pytest.raises((ValueError, TypeError), match="cp"):
        parse_value(bad, "cp")


def test_format_value_rejects_nonfinite():
    for bad in (math.nan, math.inf, -math.inf):
        with pytest.raises(ValueError, match="finite"):
            format_value(bad)


# --- structure ---------------------------------------------------------------------------------------------
def test_passive_eq38_cards_by_hand():
    # expected cards written from Eq. (38) and Table 1 (P1): Cn | ((Ro | Lo1) + Co + Lo2), chain a -> b
    text = netlist_text(eq38(**P1), "P1", form="passive")
    assert subckt_body(text, "SHUNT_P1") == [
        "Cn a b -92.68n",
        "Ro a n1 2.755k",
        "Lo1 a n1 3.215",
        "Co n1 n2 -98.02n",
        "Lo2 n2 b -164.5m",
    ]
    assert ".subckt SHUNT_P1 a b" in text.splitlines()
    assert ".end" not in [ln.strip().lower() for ln in text.splitlines()]


def test_nic_form_only_positive_and_opamps():
    text = netlist_text(eq38(**P1), "P1", form="nic")
    body = subckt_body(text, "SHUNT_P1")
    kinds = {ln[0].upper() for ln in body}
    assert kinds <= {"R", "L", "C", "X"}
    for ln in body:
        if ln[0] in "RLC":
            assert parse_value(ln.split()[3]) > 0, ln
    xs = [ln for ln in body if ln.startswith("X")]
    assert len(xs) == 2  # U1 (Co + Lo2) and U2 (Cn): Fig. 13
    for x in xs:
        assert x.split()[-1] == "SHUNT_P1_OA1"
    assert ".subckt SHUNT_P1_OA1 inp inn out ref" in text
    assert f"E1 out ref inp inn {format_value(IDEAL_GAIN)}" in text
    # Eqs. (42)-(43): U1 realises the series group Co + Lo2, U2 the capacitor Cn
    assert "XU1 n1 U1_m U1_o b SHUNT_P1_OA1" in body
    assert "XU2 a U2_m U2_o b SHUNT_P1_OA1" in body
    assert "Co U1_o n2 98.02n" in body and "Lo2 n2 n1 164.5m" in body
    assert "Cn U2_o a 92.68n" in body


def test_header_says_what_and_how():
    text = netlist_text(eq38(**P1), "P1", form="nic", generator="make netlists")
    head = [ln for ln in text.splitlines() if ln.startswith("*")][:12]
    joined = "\n".join(head)
    for needle in (
        "SHUNT_P1",
        "shuntcircuit",
        "command: make netlists",
        "Cn | ((Ro | Lo1) + Co + Lo2)",
        "Ro = 2.755k",
        "Co = -98.02n",
        "form: nic",
        "op-amp model: ideal",
    ):
        assert needle in joined
    assert not re.search(r"20\d\d|:\d\d:\d\d", text)  # no dates or times: reproducible bytes


def test_deterministic_bytes():
    a = netlist_text(eq38(**P1), "P1")
    b = netlist_text(eq38(**dict(P1)), "P1")
    assert a == b
    assert a.endswith("\n") and "\r" not in a


def test_single_pole_model_text():
    text = netlist_text(eq38(**P1), "P1", opamp="single-pole", A0=1e5, GBW=1e6)
    body = subckt_body(text, "SHUNT_P1_OA1")
    assert body == [
        "G1 ref x inp inn 1",
        "R1 x ref 100k",
        f"C1 x ref {format_value(1 / (2 * math.pi * 1e6))}",
        "E1 out ref x ref 1",
    ]


def test_single_pole_from_nic_attributes_and_distinct_models():
    t = NIC(C(1e-7, "Ca"), 1e4, 1e4, "U1", A0=1e5, GBW=1e6) + NIC(C(2e-7, "Cb"), 1e4, 1e4, "U2", A0=2e5, GBW=1e6)
    text = netlist_text(t, "T", opamp="single-pole")
    assert ".subckt SHUNT_T_OA1 inp inn out ref" in text and ".subckt SHUNT_T_OA2 inp inn out ref" in text
    same = NIC(C(1e-7, "Ca"), 1e4, 1e4, "U1") + NIC(C(2e-7, "Cb"), 1e4, 1e4, "U2")
    assert "SHUNT_T_OA2" not in netlist_text(same, "T", opamp="single-pole", A0=1e5, GBW=1e6)
    with pytest.raises(ValueError, match="A0 and GBW"):
        netlist_text(same, "T", opamp="single-pole")


def test_rails_and_current_limit_text():
    text = netlist_text(eq38(**P1), "P1", opamp="single-pole", A0=1e5, GBW=1e6, rails=(-12, 15), ilim=0.02)
    assert "B1 y ref V = max(min(V(x,ref), 15.0), -12.0)" in text
    assert "B2 ref out I = 0.02*tanh(V(z,out)/0.02)" in text


def test_passive_equivalent_of_nic_tree():
    # ideal NIC: -Zn R1/R2; with R1/R2 = 2 a capacitor C becomes -C/2, an inductor L becomes -2L
    t = R(100.0, "Ra") + NIC(C(1e-6, "Cx") + L(0.5, "Lx"), 2e3, 1e3, "U1")
    p = passive_equivalent(t)
    vals = {e.name: e.value for e in p.elements()}
    assert vals == {"Ra": 100.0, "Cx": -0.5e-6, "Lx": -1.0}
    f = np.array([10.0, 100.0, 1e3])
    np.testing.assert_allclose(p.impedance(f), t.impedance(f), rtol=1e-14)
    body = subckt_body(netlist_text(t, "T", form="passive"), "SHUNT_T")
    assert body == ["Ra a n1 100", "Cx n1 n2 -500n", "Lx n2 b -1"]


def test_instance_names_prefixed_and_unique():
    t = R(1.0, "foo") | R(2.0, "bar")
    body = subckt_body(netlist_text(t, "T", form="passive"), "SHUNT_T")
    assert body == ["Rfoo a b 1", "Rbar a b 2"]
    with pytest.raises(ValueError, match="clashes"):
        netlist_text(R(1.0, "Rx") + R(1.0, "Rx"), "T", form="passive")
    with pytest.raises(ValueError, match="clashes"):  # ngspice is case-insensitive
        netlist_text(R(1.0, "Rx") + R(2.0, "RX"), "T", form="passive")


# --- validation and injection --------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "name",
    [
        "P1\n.control",
        "P1.x",
        "P1;",
        "P 1",
        ".control",
        "shell",
        "SHELL",
        "*P1",
        "P1\r",
        "",
        "1P",
        "P1$",
        "a" * 40,
        "control",
        "endc",
    ],
)
def test_bad_netlist_names_rejected(name):
    with pytest.raises(ValueError, match="netlist name"):
        netlist_text(eq38(**P1), name)


@pytest.mark.parametrize("name", ["Ro\nshell rm -rf ~", "Ro.x", "Ro;x", "R o", "shell", "end"])
def test_bad_element_names_rejected_even_if_smuggled(name):
    e = R(100.0, "Ro")
    object.__setattr__(e, "name", name)  # bypass the constructor's check: the writer checks again
    with pytest.raises(ValueError, match="element name"):
        netlist_text(e + C(1e-6, "Cx"), "T", form="passive")


def test_smuggled_values_rejected():
    e = R(100.0, "Ro")
    for bad in (math.nan, math.inf, "1k\n.control"):
        object.__setattr__(e, "value", bad)
        with pytest.raises((ValueError, TypeError)):
            netlist_text(e + C(1e-6, "Cx"), "T", form="passive")


def test_bad_nic_name_smuggled():
    n = NIC(C(1e-6, "Cx"), 1e4, 1e4, "U1")
    object.__setattr__(n, "name", "U1 a b 0\n.control")
    with pytest.raises(ValueError, match="NIC name"):
        netlist_text(n, "T")


@pytest.mark.parametrize("gen", ["line\n.control", "x\rshell ls", "tab\there", "\x00", "x" * 401, "\u00e9"])
def test_generator_and_note_single_line(gen):
    with pytest.raises(ValueError, match="generator"):
        netlist_text(eq38(**P1), "P1", generator=gen)
    with pytest.raises(ValueError, match="note"):
        netlist_text(eq38(**P1), "P1", note=gen)


def test_note_in_header():
    text = netlist_text(eq38(**P1), "P1", note="NOT STABLE - for study only")
    assert "* note: NOT STABLE - for study only" in text.splitlines()


@pytest.mark.parametrize(
    "kw, match",
    [
        (dict(form="spice"), "form"),
        (dict(opamp="real"), "opamp"),
        (dict(R1=0.0), "R1"),
        (dict(R2=-1.0), "R2"),
        (dict(R1=math.nan), "R1"),
        (dict(opamp="single-pole", A0=-1.0, GBW=1e6), "A0"),
        (dict(opamp="single-pole", A0=1e5, GBW=0.0), "GBW"),
        (dict(rails=(1.0, 2.0), opamp="single-pole", A0=1e5, GBW=1e6), "rails"),
        (dict(rails=(-1.0,), opamp="single-pole", A0=1e5, GBW=1e6), "rails"),
        (dict(rails=(-1.0, 1.0)), "single-pole"),
        (dict(ilim=0.01), "single-pole"),
        (dict(ilim=-0.01, opamp="single-pole", A0=1e5, GBW=1e6), "ilim"),
        (dict(form="passive", opamp="single-pole", A0=1e5, GBW=1e6), "passive"),
        (dict(ideal_gain=math.inf), "ideal_gain"),
    ],
)
def test_bad_options(kw, match):
    with pytest.raises(ValueError, match=match):
        netlist_text(eq38(**P1), "P1", **kw)


def test_not_a_oneport():
    with pytest.raises(TypeError, match="oneport"):
        netlist_text("R1 a b 1k", "P1")


# --- atomic writing ------------------------------------------------------------------------------------------
def test_write_netlist_atomic(tmp_path):
    path = tmp_path / "sub" / "P1.cir"
    out = write_netlist(eq38(**P1), path, "P1")
    assert out == path and path.read_text() == netlist_text(eq38(**P1), "P1")
    assert sorted(os.listdir(path.parent)) == ["P1.cir"]  # no temp file left behind
    path.write_text("old")
    with pytest.raises(ValueError):
        write_netlist(eq38(**P1), path, "bad name")
    assert path.read_text() == "old"  # a failed generation leaves the old file untouched
    assert sorted(os.listdir(path.parent)) == ["P1.cir"]


# --- testbench and screening -------------------------------------------------------------------------------
def test_testbench_text(tmp_path):
    path = write_netlist(eq38(**P1), tmp_path / "P1.cir", "P1")
    tb = ac_testbench(path, "SHUNT_P1")
    lines = tb.splitlines()
    assert f'.include "{path.resolve()}"' in lines
    assert "X1 a 0 SHUNT_P1" in lines and "I1 0 a DC 0 AC 1" in lines and "Rleak a 0 1t" in lines
    assert lines[-1] == ".end"
    with pytest.raises(ValueError, match="subckt"):
        ac_testbench(path, "SHUNT_P1\n.control")
    with pytest.raises(ValueError, match="path"):
        ac_testbench(tmp_path / 'x".cir', "SHUNT_P1")
    with pytest.raises(ValueError, match="r_leak"):
        ac_testbench(path, "SHUNT_P1", r_leak=0.0)


def test_tree_form_writes_the_circuit_as_given():
    # negative elements kept, every NIC/GIC with its own op-amp model (single pole, flat gain, ideal); read back,
    # its MNA pencil has the poles of the rational model of the tree (independent arithmetic)
    from shuntcircuit.circuits.gic import GIC
    from shuntcircuit.spice import reader
    from shuntcircuit.stability.loop import loop_poles, mna_poles, netlist_branches

    cp = 1e-7
    sh = (
        (NIC(C(50e-9), 2e3, 1e3, "U1", A0=1e5, GBW=1e6) + R(1e3))
        | (L(0.2) + C(-40e-9))
        | (R(2.7e3) + GIC(3.0, 10e3, "G1", A0=1e5))
        | NIC(R(5e3), 1e3, 1e3, "U2")
    )
    text = netlist_text(sh, "T", form="tree", opamp="own")
    body = subckt_body(text, "SHUNT_T")
    assert "C2 n2 b -40n" in body and "* form: tree" in text
    assert "* flat-gain op-amp: VCVS, gain A0 = 100k" in text and "* single-pole op-amp: A0 = 100k" in text
    assert f"E1 out ref inp inn {format_value(IDEAL_GAIN)}" in text
    subs = reader.parse_netlist(text)
    br, n = netlist_branches(reader.flatten(subs, reader.pick_subckt(subs, "T")), cp)
    got, want = mna_poles(br, n), loop_poles(sh, cp)
    assert got.size == want.size
    for x in want:
        assert np.min(np.abs(got - x)) <= 1e-6 * abs(x)
    with pytest.raises(ValueError, match="passive"):
        netlist_text(sh, "T", form="passive", opamp="own")


def test_check_netlist_accepts_ours():
    for form in ("nic", "passive"):
        subs = check_netlist_text(netlist_text(eq38(**P1), "P1", form=form))
        assert subs["shunt_p1"] == ["a", "b"]
    subs = check_netlist_text(
        netlist_text(eq38(**P1), "P1", opamp="single-pole", A0=1e5, GBW=1e6, rails=(-15, 15), ilim=0.02)
    )
    assert subs["shunt_p1_oa1"] == ["inp", "inn", "out", "ref"]


@pytest.mark.parametrize(
    "evil",
    [
        ".control\nshell touch /tmp/pwned\n.endc",
        "  .CONTROL\n.endc",
        ".endc",
        ".include /etc/passwd",
        ".lib x.lib tt",
        ".model D1 D",  # the one whitelist (spice.reader): .model/.func/.ic are refused too
        ".func f(x) = {x}",
        "R2 a b 1k\n+ .control",
        ".tran 1u 1m",
        ".exec shell ls",
        "R1 a b 1k\n.if (1)\n.endif",
        "R1 a b 1k \u00e9",
    ],
)
def test_check_netlist_refuses(evil):
    text = ".subckt S a b\nR1 a b 1k\n.ends S\n" + evil + "\n"
    with pytest.raises(ValueError, match="refused"):
        check_netlist_text(text)


def test_check_netlist_refuses_ng_script():
    with pytest.raises(ValueError, match="ng_script"):
        check_netlist_text("*ng_script\necho hi\n")


def test_read_netlist_checked(tmp_path):
    path = write_netlist(eq38(**P1), tmp_path / "P1.cir", "P1")
    assert "shunt_p1" in read_netlist_checked(path, "SHUNT_P1")
    with pytest.raises(ValueError, match="no subcircuit"):
        read_netlist_checked(path, "SHUNT_P2")
    with pytest.raises(ValueError, match="pins"):
        read_netlist_checked(path, "SHUNT_P1_OA1")
    with pytest.raises(FileNotFoundError):
        read_netlist_checked(tmp_path / "nope.cir", "SHUNT_P1")


# --- CLI ---------------------------------------------------------------------------------------------------
def test_cli_netlist_values(tmp_path, capsys):
    out = tmp_path / "my.cir"
    rc = main(
        [
            "netlist",
            "--Ro",
            "2.755k",
            "--Lo1",
            "3.215",
            "--Co=-98.02n",
            "--Lo2=-0.1645",
            "--Cn=-92.68e-9",
            "--name",
            "P1",
            "--out",
            str(out),
            "--form",
            "both",
        ]
    )
    assert rc == 0
    text = out.read_text()
    # same circuit as eq38(**P1) apart from the generator line
    strip = [ln for ln in text.splitlines() if not ln.startswith("* command:")]
    ref = [ln for ln in netlist_text(eq38(**P1), "P1").splitlines() if not ln.startswith("* command:")]
    assert strip == ref
    assert (tmp_path / "my_passive.cir").read_text().count(".subckt SHUNT_P1_passive a b") == 1
    assert str(out) in capsys.readouterr().out


def test_cli_netlist_errors(tmp_path, capsys):
    assert main(["netlist", "--Ro", "1k", "--out", str(tmp_path / "x.cir")]) == 2
    assert "--Lo1" in capsys.readouterr().err
    assert (
        main(
            [
                "netlist",
                "--Ro",
                "1kx",
                "--Lo1",
                "1",
                "--Co",
                "1n",
                "--Lo2",
                "1",
                "--Cn",
                "1n",
                "--out",
                str(tmp_path / "x.cir"),
            ]
        )
        == 2
    )
    assert "Ro" in capsys.readouterr().err
    assert main(["netlist", "--table1", str(tmp_path), "--Ro", "1k"]) == 2
    assert not (tmp_path / "x.cir").exists()


def test_cli_netlist_single_pole(tmp_path):
    out = tmp_path / "sp.cir"
    assert (
        main(
            [
                "netlist",
                "--Ro",
                "2.755k",
                "--Lo1",
                "3.215",
                "--Co=-98.02n",
                "--Lo2=-0.1645",
                "--Cn=-92.68n",
                "--out",
                str(out),
                "--opamp",
                "single-pole",
                "--A0",
                "1e5",
                "--GBW",
                "1meg",
                "--rails",
                "-15",
                "15",
                "--ilim",
                "20m",
            ]
        )
        == 0
    )
    text = out.read_text()
    assert "R1 x ref 100k" in text and "B2 ref out I = 0.02*" in text
