"""Bill of materials, rounded trees, trims, the tolerance Monte Carlo of their parts, and the trim-plan study
(examples/trim_plan.py).

Designators and nodes are checked against the netlist text the writer prints for the same tree; rounded
values against E-series values typed here by hand (with the log-midpoint reasoning in a comment); yields
against closed-form probabilities within binomial error.
"""

import csv
import importlib.util
import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from shuntcircuit.circuits import GIC, NIC, C, L, R, eq38
from shuntcircuit.design.bom import COLUMNS, BomLine, bill_of_materials, bom_to_dict, read_bom_csv, write_bom_csv
from shuntcircuit.design.hardware import InductorSpec
from shuntcircuit.design.parts import BomOptions, inductor_construction, part_requirement, tempco_budget
from shuntcircuit.design.trims import Trim, part_draws, rounded_tree, trim_for
from shuntcircuit.spice.reader import parse_value
from shuntcircuit.spice.writer import netlist_text
from shuntcircuit.stability.tolerance import PartDraws, tolerance_monte_carlo

# the benchmark P1 design (netlists/benchmark/P1.cir), SI
P1 = dict(Ro=3.2690758999731347e3, Lo1=3.304513027646516, Co=-29.46232738418947e-9, Lo2=0.13464279904265058,
          Cn=-113.46649911208914e-9)  # fmt: skip
# its values rounded by hand: E96 for R, E24 for C, E12 for L (boundaries are geometric means)
P1_ROUNDED = {
    "Ro": 3.24e3,  # E96 3.24k | 3.32k: boundary sqrt(3.24 * 3.32) = 3.2797k > 3.269k
    "Lo1": 3.3,  # E12 3.3 | 3.9: 3.3045 sits just above 3.3
    "Lo2": 0.15,  # E12 0.12 | 0.15: boundary 0.13416 < 0.13464
    "Co": 30e-9,  # E24 27n | 30n | 33n: boundaries 28.46n, 31.46n
    "Cn": 110e-9,  # E24 110n | 120n: boundary 114.89n > 113.47n
    "R1_U1": 10e3,
    "R2_U1": 10e3,
    "R1_U2": 10e3,
    "R2_U2": 10e3,
}


def small_nic():
    """A hand-built realised tree: a resistor in series with a NIC (non-standard gain resistors) around C."""
    return R(1.234e3, "Rs") + NIC(C(47.3e-9, "Cx") + R(150.0, "Rx"), R1=10e3, R2=12.34e3, name="U1")


def netlist_cards(tree, name):
    """(instance, nodes, value text) of every card in the SHUNT_<name> body of the writer's netlist."""
    lines = netlist_text(tree, name).splitlines()
    i = lines.index(f".subckt SHUNT_{name} a b")
    j = lines.index(f".ends SHUNT_{name}")
    out = []
    for ln in lines[i + 1 : j]:
        if ln.startswith("*") or not ln.strip():
            continue
        tok = ln.split()
        if tok[0][0].upper() == "X":
            out.append((tok[0], tuple(tok[1:5]), None))
        else:
            out.append((tok[0], tuple(tok[1:3]), tok[3]))
    return out


def values_by_designator(tree, name="T"):
    """Designator -> value of the realised tree, read from its netlist text."""
    return {inst: parse_value(val) for inst, _, val in netlist_cards(tree, name) if val is not None}


# --- designators, kinds, values ----------------------------------------------------------------------------
@pytest.mark.parametrize("tree, name", [(small_nic(), "S"), (eq38(**P1), "P1"), (R(100.0, "Rs") + GIC(1.0), "G")])
def test_bom_designators_nodes_and_values_are_the_netlists(tree, name):
    cards = netlist_cards(tree, name)
    lines = bill_of_materials(tree, name)
    assert [ln.instance for ln in lines] == [c[0] for c in cards]
    assert [ln.nodes for ln in lines] == [c[1] for c in cards]
    kind = {"R": "resistor", "C": "capacitor", "L": "inductor", "X": "op-amp"}
    for ln, (inst, _, val) in zip(lines, cards, strict=True):
        assert ln.kind == kind[inst[0].upper()]
        assert ln.circuit == name
        if ln.kind == "op-amp":
            assert ln.designator == inst[1:] and ln.value is None and ln.rounded is None
        else:
            assert ln.designator == inst
            assert ln.value == parse_value(val)


def test_p1_bom_rounded_values_typed_by_hand():
    lines = bill_of_materials(eq38(**P1), "P1")
    passive = {ln.designator: ln for ln in lines if ln.kind != "op-amp"}
    assert {d: ln.rounded for d, ln in passive.items()} == P1_ROUNDED
    assert [ln.designator for ln in lines if ln.kind == "op-amp"] == ["U1", "U2"]
    assert {(ln.series, ln.tolerance) for ln in passive.values() if ln.kind == "resistor"} == {("E96", 0.01)}
    assert {(ln.series, ln.tolerance) for ln in passive.values() if ln.kind == "capacitor"} == {("E24", 0.05)}
    assert {(ln.series, ln.tolerance) for ln in passive.values() if ln.kind == "inductor"} == {("E12", 0.10)}
    assert not any(ln.trimmed for ln in lines)
    # each NIC contributes its op-amp, R1, R2 and its converted network
    assert "NIC U2" in passive["Cn"].note and "NIC U1" in passive["Co"].note


def test_gic_parts_and_rounding():
    tree = R(100.0, "Rs") + GIC(1.2345, R=10e3, name="G1")
    lines = {ln.designator: ln for ln in bill_of_materials(tree, "G")}
    assert set(lines) == {"Rs", "R1_G1", "R2_G1", "R3_G1", "C4_G1", "R5_G1", "G1A", "G1B"}
    assert math.isclose(lines["C4_G1"].value, 1.2345 / 10e3**2, rel_tol=1e-15)
    assert lines["C4_G1"].rounded == 12e-9  # E24 12n | 13n: boundary 12.49n > 12.345n
    g = rounded_tree(tree).gics()[0]
    assert math.isclose(g.L, 12e-9 * 10e3**2, rel_tol=1e-12)  # L = C4 R^2 of the rounded parts
    assert g.R == 10e3 and g.name == "G1"


def test_ratings_are_carried_and_checked():
    tree = small_nic()
    rat = {"Rs": {"voltage": 5.0, "current": 2e-3, "power": 1e-2}, "U1": {"voltage": 12.0}}
    lines = {ln.designator: ln for ln in bill_of_materials(tree, "S", ratings=rat)}
    assert (lines["Rs"].voltage, lines["Rs"].current, lines["Rs"].power) == (5.0, 2e-3, 1e-2)
    assert lines["U1"].voltage == 12.0 and lines["U1"].current is None
    assert lines["Cx"].voltage is None
    for bad, words in (
        ({"Nope": {"voltage": 1.0}}, ["ratings", "'Nope'", "Rs"]),
        ({"Rs": {"volts": 1.0}}, ["ratings['Rs']", "volts", "voltage"]),
        ({"Rs": {"power": -1.0}}, ["ratings['Rs']['power']", ">= 0", "W"]),
    ):
        with pytest.raises(ValueError) as info:
            bill_of_materials(tree, "S", ratings=bad)
        assert all(w in str(info.value) for w in words)


# --- rounded tree -------------------------------------------------------------------------------------------
def test_rounded_tree_changes_only_the_values():
    tree = eq38(**P1)
    rt = rounded_tree(tree)
    assert values_by_designator(rt) == P1_ROUNDED
    # structure, names, op-amp models and orientations as in the netlist of the exact tree
    ex, ro = netlist_cards(tree, "T"), netlist_cards(rt, "T")
    assert [(c[0], c[1]) for c in ex] == [(c[0], c[1]) for c in ro]
    assert [(n.name, n.orientation, n.A0, n.GBW) for n in rt.nics()] == [
        ("U1", "ocs", None, None),
        ("U2", "scs", None, None),
    ]
    # impedance equals the closed form of Eq. 38 with the rounded values (ideal NICs: -C behind each)
    f = np.array([50.0, 200.0, 1e3])
    jw = 2j * np.pi * f
    Ro, Lo1, Lo2, Co, Cn = (P1_ROUNDED[k] for k in ("Ro", "Lo1", "Lo2", "Co", "Cn"))
    branch = jw * Ro * Lo1 / (jw * Lo1 + Ro) + jw * Lo2 + 1 / (jw * -Co)
    z = 1 / (1 / branch + jw * -Cn)
    assert np.allclose(rt.impedance(f), z, rtol=1e-12)


def test_rounded_tree_keep_leaves_the_trimmed_parts_exact():
    tree = eq38(**P1)
    vals = values_by_designator(rounded_tree(tree, keep=("Ro", "Cn")))
    assert vals["Ro"] == P1["Ro"] and vals["Cn"] == -P1["Cn"]
    assert {d: x for d, x in vals.items() if d not in ("Ro", "Cn")} == {
        d: x for d, x in P1_ROUNDED.items() if d not in ("Ro", "Cn")
    }
    opts = BomOptions(resistor_series="E12", capacitor_series="E6")
    vals = values_by_designator(rounded_tree(tree, opts))
    assert vals["Ro"] == 3.3e3 and vals["Cn"] == 100e-9  # E12 2.7k | 3.3k; E6 100n | 150n (boundary 122.5n)
    with pytest.raises(ValueError, match=r"keep names \['Rq'\].*valid: Ro"):
        rounded_tree(tree, keep=("Rq",))


# --- trims -------------------------------------------------------------------------------------------------
def within(tree, designator, exact, rel):
    return abs(values_by_designator(tree)[designator] / exact - 1) <= rel


def _trim_plan():
    """The trim-plan study (examples/trim_plan.py) as a module."""
    path = Path(__file__).resolve().parents[2] / "examples" / "trim_plan.py"
    spec = importlib.util.spec_from_file_location("examples_trim_plan", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # its dataclass needs its module registered
    spec.loader.exec_module(mod)
    return mod


plan_trims = _trim_plan().plan_trims


def test_trim_chosen_by_a_synthetic_check_is_that_part_only():
    tree = small_nic()
    plan = plan_trims(tree, lambda t: within(t, "R2_U1", 12.34e3, 0.002))
    assert plan.designators == ("R2_U1",) and plan.passes and not plan.rounded_passes and plan.exact_passes
    # the same with an element: Rs = 1.234k rounds to 1.24k (E96 1.21k | 1.24k), 0.49 % off
    plan = plan_trims(tree, lambda t: within(t, "Rs", 1.234e3, 0.002))
    assert plan.designators == ("Rs",)
    # a check that the rounded tree passes needs no trim
    plan = plan_trims(tree, lambda t: True)
    assert plan.trims == () and plan.passes and plan.ranking == ()


def test_trim_ranking_by_margin_and_pruning():
    tree = small_nic()

    def err(t, d, x):
        return abs(values_by_designator(t)[d] / x - 1)

    # the margin weighs Rx ten times Rs; the check needs both exact-ish, Rx tighter
    def margin(t):
        return 0.01 - 10 * err(t, "Rx", 150.0) - err(t, "Rs", 1.234e3)

    def check(t):
        return err(t, "Rx", 150.0) < 1e-3 and err(t, "Rs", 1.234e3) < 1e-3

    plan = plan_trims(tree, check, score=margin, margin=margin)
    # importance = largest margin change over x (1 +/- h), h = tolerance + rounding error:
    # Rx = 150 ohm is an E96 value (h = 1 %): 10 * 0.01; Rs rounds to 1.24k (h = 1 % + 6/1234)
    imp = dict(plan.ranking)
    assert math.isclose(imp["Rx"], 0.1, rel_tol=1e-9)
    assert math.isclose(imp["Rs"], 0.01 + 6 / 1234, rel_tol=1e-9)
    assert [d for d, _ in plan.ranking][:2] == ["Rx", "Rs"]
    # Rx is tried first but, exact in E96 already, is pruned: only Rs is trimmed
    assert plan.designators == ("Rs",) and plan.passes
    # a check no trim can satisfy
    plan = plan_trims(tree, lambda t: False)
    assert not plan.passes and not plan.exact_passes and "no trim set passes" in plan.note


def test_trim_record_range_fixed_part_and_trimmer():
    tree = small_nic()
    t = trim_for(tree, "R2_U1")
    # hand computation: 12.34k rounds to 12.4k in E96 (12.1k | 12.4k, boundary 12.249k)
    w = 0.01 + (12.4e3 - 12.34e3) / 12.34e3
    lo, hi = 12.34e3 * (1 - w), 12.34e3 * (1 + w)
    assert math.isclose(t.trim_min, lo, rel_tol=1e-12) and math.isclose(t.trim_max, hi, rel_tol=1e-12)
    assert t.fixed == 11.8e3  # largest E96 value with 1.01 x <= lo = 12156.6: 11.8k (12.1k * 1.01 > lo)
    assert t.trimmer_value == 1e3  # (hi - 0.99 * 11.8k) / 0.9 = 934.9 ohm -> 1k in 1-2-5
    assert t.trimmer == "R2_U1_T" and t.connection == "series" and t.kind == "R"
    assert t.nodes == ("U1_o", "U1_m")
    for word in ("R2_U1", "R2_U1_T", "ohmmeter", "12.34 kohm", "+/- 12.3 ohm", "gain R2/R1 of NIC U1", "1.234"):
        assert word in t.procedure, word
    # a capacitor trim is a parallel trimmer, measured with an LCR meter
    tc = trim_for(tree, "Cx")
    assert tc.connection == "parallel" and "LCR meter" in tc.measure and tc.kind == "C"
    with pytest.raises(ValueError, match="trim_max"):
        Trim(**{**{f: getattr(t, f) for f in t.__dataclass_fields__}, "trimmer_value": 100.0})


def test_bom_lists_a_trimmed_part_and_its_trimmer():
    tree = small_nic()
    plan = plan_trims(tree, lambda t: within(t, "R2_U1", 12.34e3, 0.002), verify_frequency=1e3)
    lines = bill_of_materials(tree, "S", trims=plan.trims, ratings={"R2_U1": {"current": 1e-3, "power": 1e-2}})
    names = [ln.designator for ln in lines]
    i = names.index("R2_U1")
    fixed, trimmer = lines[i], lines[i + 1]
    assert fixed.trimmed and fixed.rounded == 11.8e3 and fixed.value == 12.34e3
    assert trimmer.kind == "trimmer" and trimmer.designator == "R2_U1_T" and trimmer.fixed_part == "R2_U1"
    assert trimmer.rounded == 1e3 and math.isclose(trimmer.value, 12.34e3 - 11.8e3) and trimmer.instance == ""
    assert trimmer.current == 1e-3 and trimmer.power < 1e-2
    assert sum(ln.trimmed for ln in lines) == 2
    # a designator gives the same lines as the Trim record
    assert bill_of_materials(tree, "S", trims=["R2_U1"], ratings={"R2_U1": {"current": 1e-3, "power": 1e-2}}) == lines
    text = plan.procedure_text()
    assert text.startswith("1. R2_U1: measure") and "2. Verify the assembled shunt" in text and "1 kHz" in text
    with pytest.raises(ValueError, match="made for another tree"):
        bill_of_materials(R(1.234e3, "Rs") + NIC(C(47.3e-9, "Cx"), 10e3, 12.0e3, "U1"), "S", trims=plan.trims)


# --- Monte Carlo -------------------------------------------------------------------------------------------
def element(tree, name):
    """Value of the element ``name`` of a tree (faster than reading the netlist, for the many draws)."""
    return next(e.value for e in tree.elements() if e.name == name)


def binomial_ok(y, p, n):
    return abs(y - p) <= 4 * math.sqrt(p * (1 - p) / n)


@pytest.mark.parametrize("draw", ["uniform", "normal"])
def test_monte_carlo_yield_of_a_symmetric_check(draw):
    tree = small_nic()
    opts = BomOptions(draw=draw)
    nominal = 1.24e3  # Rs rounded (E96)

    def below(t):
        return element(t, "Rs") < nominal

    n = 400
    draws = part_draws(tree, opts)
    res = tolerance_monte_carlo(draws, below, None, n=n, rng=7)
    assert binomial_ok(res.yield_fraction, 0.5, n)
    # a quarter of the band below nominal: uniform 1/4; normal with 3 sigma = tol: Phi(-1.5)
    p = 0.25 if draw == "uniform" else 0.5 * (1 + math.erf(-1.5 / math.sqrt(2)))
    res = tolerance_monte_carlo(draws, lambda t: element(t, "Rs") < nominal * (1 - 0.005), None, n=n, rng=7)
    assert binomial_ok(res.yield_fraction, p, n)
    assert res.draw == draw and res.seed == 7 and res.n == n


def test_monte_carlo_is_reproducible_and_reports_the_spread():
    tree = small_nic()

    def rs(t):
        return element(t, "Rs")

    draws = part_draws(tree)
    a = tolerance_monte_carlo(draws, lambda t: rs(t) < 1.24e3, rs, n=300, rng=11)
    b = tolerance_monte_carlo(draws, lambda t: rs(t) < 1.24e3, rs, n=300, rng=11)
    assert np.array_equal(a.passes, b.passes) and np.array_equal(a.scores, b.scores)
    c = tolerance_monte_carlo(draws, lambda t: rs(t) < 1.24e3, rs, n=300, rng=12)
    assert not np.array_equal(a.scores, c.scores)
    # uniform on 1.24k (1 +/- 1 %): mean 1.24k, std 1.24k * 0.01 / sqrt(3), all draws inside the band
    assert abs(a.score_mean - 1.24e3) < 4 * 1.24e3 * 0.01 / math.sqrt(3) / math.sqrt(300)
    assert math.isclose(a.score_std, 1.24e3 * 0.01 / math.sqrt(3), rel_tol=0.15)
    assert a.scores.min() >= 1.24e3 * 0.99 and a.scores.max() <= 1.24e3 * 1.01
    assert a.score_p5 < a.score_p50 < a.score_p95
    assert a.worst_score == a.scores.min() and a.worst_values["Rs"] == a.worst_score and a.worst_passes
    # a Generator: the recorded state replays the same draws
    gen = np.random.default_rng(5)
    d = tolerance_monte_carlo(draws, lambda t: True, rs, n=50, rng=gen)
    replay = np.random.Generator(np.random.PCG64())
    replay.bit_generator.state = dict(d.rng_state)
    e = tolerance_monte_carlo(draws, lambda t: True, rs, n=50, rng=replay)
    assert d.seed is None and np.array_equal(d.scores, e.scores)
    json.dumps(a.to_dict(), allow_nan=False)


def test_monte_carlo_trimmed_part_stays_within_the_resolution():
    tree = small_nic()
    draws = part_draws(tree, trims=("R2_U1",))
    res = tolerance_monte_carlo(draws, lambda t: within(t, "R2_U1", 12.34e3, 0.001 * (1 + 1e-12)), None, n=100, rng=3)
    assert res.yield_fraction == 1.0 and res.trims == ("R2_U1",)
    assert res.nominal[res.designators.index("R2_U1")] == 12.34e3
    res = tolerance_monte_carlo(part_draws(tree), lambda t: within(t, "R2_U1", 12.34e3, 0.001), None, n=100, rng=3)
    # untrimmed: uniform on 12.4k (1 +/- 1 %); the band 12.34k (1 +/- 0.1 %) lies inside it
    p = (12.34e3 * 0.002) / (12.4e3 * 0.02)
    assert binomial_ok(res.yield_fraction, p, 100)


# --- files -------------------------------------------------------------------------------------------------
def test_csv_round_trip_and_json(tmp_path):
    tree = small_nic()
    lines = bill_of_materials(tree, "S", trims=("R2_U1",), ratings={"U1": {"voltage": 12.0}})
    path = write_bom_csv(lines, tmp_path / "sub" / "bom.csv")
    assert read_bom_csv(path) == lines
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == list(COLUMNS.values())
    # the construction column (text with commas and "+/-") reads back
    wound = bill_of_materials(eq38(**P1), "P1")
    assert read_bom_csv(write_bom_csv(wound, tmp_path / "wound.csv")) == wound
    assert next(ln for ln in wound if ln.designator == "Lo1").construction.startswith("wound gapped ferrite pot")
    assert [r["designator"] for r in rows] == [ln.designator for ln in lines]
    rs = next(r for r in rows if r["designator"] == "Rs")
    assert float(rs["value"]) == 1.234e3 and float(rs["rounded"]) == 1.24e3 and rs["unit"] == "ohm"
    assert next(r for r in rows if r["designator"] == "U1")["voltage_V"] == "12.0"
    data = bom_to_dict(lines)
    json.dumps(data, allow_nan=False)
    assert data["columns"] == list(COLUMNS.values()) and len(data["lines"]) == len(lines)
    assert data["lines"][0]["designator"] == "Rs" and data["lines"][0]["power_W"] is None


# --- dielectric and tempco from the drift budget -----------------------------------------------------------
# budget b = share x margin / span, ppm/K, typed by hand:
#   0.25 x 0.002 / 25 K = 2.0e-5 /K = 20 ppm/K: C0G (30 ppm/K) does not fit; thin film: 25 > 20 >= 15 -> 15
#   0.5  x 0.002 / 25 K = 4.0e-5 /K = 40 ppm/K: C0G fits;                     thin film: 50 > 40 >= 25 -> 25
#   1.0  x 0.002 / 25 K = 80 ppm/K: resistors 50;  0.25 x 0.002 / 100 K = 5 ppm/K: resistors 5, exactly
#   0.1  x 0.002 / 50 K = 4 ppm/K: below the 5 ppm/K class, not met
@pytest.mark.parametrize(
    "margin, share, span, budget, cap, cap_tc, res_tc, res_met",
    [
        (0.002, 0.25, 25.0, 20.0, "unmet", 20.0, 15.0, True),
        (0.002, 0.5, 25.0, 40.0, "C0G/NP0", 30.0, 25.0, True),
        (0.002, 1.0, 25.0, 80.0, "C0G/NP0", 30.0, 50.0, True),
        (0.002, 0.25, 100.0, 5.0, "unmet", 5.0, 5.0, True),
        (0.002, 0.1, 50.0, 4.0, "unmet", 4.0, 4.0, False),
        (0.0, 0.25, 25.0, 0.0, "unmet", 0.0, 0.0, False),
    ],
)
def test_part_requirement_from_the_drift_budget(margin, share, span, budget, cap, cap_tc, res_tc, res_met):
    opts = BomOptions(drift_margin=margin, tempco_share=share, temperature_span=span)
    assert tempco_budget(margin, span, share) == pytest.approx(budget, rel=1e-12, abs=1e-12)
    assert opts.tempco_budget == pytest.approx(budget, rel=1e-12, abs=1e-12)
    c = part_requirement("C", 100e-9, opts)
    assert (c.dielectric, c.met) == (cap, cap != "unmet")
    assert c.tempco_ppm_per_K == pytest.approx(cap_tc, abs=1e-12)
    if cap == "unmet":
        assert "CANNOT BE MET" in c.text
    r = part_requirement("R", 10e3, opts)
    assert r.dielectric == "" and r.met is res_met
    assert r.tempco_ppm_per_K == pytest.approx(res_tc, abs=1e-12)
    lo = part_requirement("L", 1.8, opts)
    assert math.isnan(lo.tempco_ppm_per_K) and lo.dielectric == "" and "pot core" in lo.construction


def test_inductor_construction_switches_at_10_mH():
    assert inductor_construction(10e-3).startswith("catalogue signal inductor")
    assert inductor_construction(1e-3).startswith("catalogue signal inductor")
    assert inductor_construction(10.1e-3).startswith("wound gapped ferrite pot core: P 26/16 N48 pot core")
    spec = InductorSpec("Lo1", 1.8, math.nan, math.nan, 685.0, 1.14e3, 0.01)
    assert spec.construction == inductor_construction(1.8, 685.0, 1.14e3)
    assert "meets ESR <= 685 ohm and SRF >= 1.14 kHz" in spec.construction
    assert "construction: wound gapped ferrite pot core" in spec.text()
    assert spec.to_dict()["construction"] == spec.construction
    assert InductorSpec("L9", 1e-3, 0.0, 0.0, 1.0, 1.0, 0.01).construction.startswith("catalogue")


def test_bom_lines_carry_dielectric_and_tempco():
    # small_nic: Rs, NIC U1 around Cx + Rx; gain resistors R1_U1, R2_U1
    lines = {ln.designator: ln for ln in bill_of_materials(small_nic(), "S", trims=("R2_U1",))}
    assert lines["Cx"].dielectric == "unmet" and lines["Cx"].tempco_ppm_per_K == 20.0
    assert "CANNOT BE MET" in lines["Cx"].note and "C0G/NP0 is +/-30 ppm/K" in lines["Cx"].note
    for d in ("Rs", "Rx", "R1_U1", "R2_U1"):
        assert lines[d].dielectric == "" and lines[d].tempco_ppm_per_K == 15.0, d
        assert "thin film <= 15 ppm/K" in lines[d].note
    for d in ("U1", "R2_U1_T"):
        assert lines[d].dielectric == "" and math.isnan(lines[d].tempco_ppm_per_K), d
    wide = {ln.designator: ln for ln in bill_of_materials(small_nic(), "S", BomOptions(tempco_share=0.5))}
    assert wide["Cx"].dielectric == "C0G/NP0" and wide["Cx"].tempco_ppm_per_K == 30.0
    assert wide["R2_U1"].tempco_ppm_per_K == 25.0
    ind = {ln.designator: ln for ln in bill_of_materials(eq38(**P1), "P1")}
    assert ind["Lo1"].construction.startswith("wound gapped ferrite pot core: ")
    assert "construction" not in ind["Lo1"].note
    assert math.isnan(ind["Lo1"].tempco_ppm_per_K) and ind["Lo1"].dielectric == ""


def test_csv_carries_dielectric_and_tempco_and_reads_old_files(tmp_path):
    lines = bill_of_materials(small_nic(), "S", trims=("R2_U1",))
    path = write_bom_csv(lines, tmp_path / "bom.csv")
    with open(path, newline="") as fh:
        rows = {r["designator"]: r for r in csv.DictReader(fh)}
    assert rows["Cx"]["dielectric"] == "unmet" and rows["Cx"]["tempco_ppm_per_K"] == "20.0"
    assert rows["Rs"]["dielectric"] == "" and rows["Rs"]["tempco_ppm_per_K"] == "15.0"
    assert rows["U1"]["tempco_ppm_per_K"] == ""  # NaN: not applicable
    assert read_bom_csv(path) == lines
    data = bom_to_dict(lines)
    by = {row["designator"]: row for row in data["lines"]}
    assert by["Cx"]["dielectric"] == "unmet" and by["Cx"]["tempco_ppm_per_K"] == 20.0
    assert data["units"]["tempco_ppm_per_K"] == "ppm/K"
    # a file of the former format: the columns without dielectric and tempco_ppm_per_K
    old = tmp_path / "old_bom.csv"
    old.write_text(
        "circuit,designator,instance,kind,value,rounded,unit,series,tolerance,voltage_V,current_A,power_W,trimmed,"
        "trim_min,trim_max,fixed_part,nodes,note\n"
        "P1,Ro,Ro,resistor,2320.0,2320.0,ohm,E96,0.01,0.6887,0.000297,1.278e-05,no,,,,a n1,\n"
        "P1,Cn,Cn,capacitor,1.1e-07,1.1e-07,F,E24,0.05,,,,no,,,,n2 b,\n",
        encoding="ascii",
    )
    got = read_bom_csv(old)
    assert [ln.designator for ln in got] == ["Ro", "Cn"]
    assert all(ln.dielectric == "" and math.isnan(ln.tempco_ppm_per_K) for ln in got)
    assert got[0].value == 2320.0 and got[0].voltage == 0.6887 and got[1].rounded == 1.1e-7
    # a file of the format before the construction column
    pre = tmp_path / "pre_bom.csv"
    pre.write_text(
        "circuit,designator,instance,kind,value,rounded,unit,series,tolerance,dielectric,tempco_ppm_per_K,voltage_V,"
        "current_A,power_W,trimmed,trim_min,trim_max,fixed_part,nodes,note\n"
        "P1,Lo1,Lo1,inductor,2.7,2.7,H,E12,0.1,,,,,,no,,,,a n1,construction: wound\n",
        encoding="ascii",
    )
    (lo,) = read_bom_csv(pre)
    assert lo.construction == "" and lo.note == "construction: wound" and lo.value == 2.7
    with pytest.raises(ValueError, match="not a bill of materials"):
        bad = tmp_path / "bad.csv"
        bad.write_text("circuit,designator\nP1,Ro\n", encoding="ascii")
        read_bom_csv(bad)


def test_nan_tempco_lines_compare_and_hash_equal():
    a = BomLine(circuit="S", designator="U1", kind="op-amp")
    b = BomLine(circuit="S", designator="U1", kind="op-amp", tempco_ppm_per_K=float("nan"))
    assert a == b and hash(a) == hash(b)
    assert a != BomLine(circuit="S", designator="U1", kind="op-amp", tempco_ppm_per_K=1.0)


# --- bad inputs --------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "kwargs, words",
    [
        ({"resistor_series": "E97"}, ["resistor_series", "'E97'", "'E96'"]),
        ({"capacitor_tolerance": 1.5}, ["capacitor_tolerance", "(0.0, 1.0)", "1.5"]),
        ({"trim_resolution": 0.0}, ["trim_resolution", "0.0"]),
        ({"draw": "triangular"}, ["draw", "'uniform'", "'triangular'"]),
        ({"temperature_span": 0.0}, ["temperature_span", "(0, 200] K", "0.0"]),
        ({"temperature_span": 250.0}, ["temperature_span", "(0, 200] K", "250.0"]),
        ({"tempco_share": 0.0}, ["tempco_share", "(0, 1]", "0.0"]),
        ({"tempco_share": 1.5}, ["tempco_share", "(0, 1]", "1.5"]),
        ({"drift_margin": -0.001}, ["drift_margin", "[0, 0.1)", "-0.001"]),
        ({"drift_margin": 0.1}, ["drift_margin", "[0, 0.1)", "0.1"]),
        ({"drift_margin": math.nan}, ["drift_margin", "finite", "nan"]),
    ],
)
def test_bad_options(kwargs, words):
    with pytest.raises(ValueError) as info:
        BomOptions(**kwargs)
    assert all(w in str(info.value) for w in words)


def test_bad_arguments_name_the_parameter():
    tree = small_nic()
    with pytest.raises(ValueError, match="name"):
        bill_of_materials(tree, "bad name")
    with pytest.raises(TypeError, match="tree"):
        bill_of_materials("R1", "S")
    with pytest.raises(ValueError, match=r"trims names \['Nope'\]"):
        bill_of_materials(tree, "S", trims=("Nope",))
    with pytest.raises(ValueError, match="n must be an integer >= 1; got 0"):
        tolerance_monte_carlo(part_draws(tree), lambda t: True, None, n=0)
    with pytest.raises(TypeError, match="rng"):
        tolerance_monte_carlo(part_draws(tree), lambda t: True, None, rng="seed")
    with pytest.raises(ValueError, match="trims names"):
        part_draws(tree, trims=("Nope",))
    with pytest.raises(TypeError, match="draws"):
        tolerance_monte_carlo(tree, lambda t: True)  # a tree is not a PartDraws
    with pytest.raises(ValueError, match="one entry per part"):
        PartDraws(("Rs", "Rx"), (1.0,), (0.01,), lambda vals: tree)
    with pytest.raises(ValueError, match="kinds"):
        plan_trims(tree, lambda t: True, kinds=("X",))
    with pytest.raises(TypeError, match="check"):
        plan_trims(tree, None)
    with pytest.raises(ValueError, match="verify_frequency"):
        plan_trims(tree, lambda t: True, verify_frequency=-1.0)
    with pytest.raises(ValueError, match="kind"):
        BomLine(circuit="S", designator="R1", kind="thyristor")
    with pytest.raises(ValueError, match="note"):
        BomLine(circuit="S", designator="R1", kind="resistor", note="two\nlines")
    with pytest.raises(ValueError, match="dielectric is for capacitors only"):
        BomLine(circuit="S", designator="R1", kind="resistor", dielectric="C0G/NP0")
    with pytest.raises(ValueError, match=r"tempco_ppm_per_K must be >= 0.*got -1.0"):
        BomLine(circuit="S", designator="R1", kind="resistor", tempco_ppm_per_K=-1.0)
    with pytest.raises(ValueError, match="kind must be one of 'R', 'C', 'L'; got 'X'"):
        part_requirement("X", 1.0)
    with pytest.raises(ValueError, match="value must be > 0"):
        part_requirement("C", -1e-9)
    with pytest.raises(ValueError, match=r"inductance must be > 0"):
        inductor_construction(0.0)
    with pytest.raises(ValueError, match=r"tempco_share must lie in \(0, 1\]; got 2.0"):
        tempco_budget(0.002, 25.0, 2.0)
    with pytest.raises(ValueError, match="designator"):
        trim_for(tree, "U1")  # an op-amp is not a passive part
    # L is a valid kind too
    assert plan_trims(L(1.0, "Lq") + R(1.0, "Rq"), lambda t: True, kinds=("L",)).passes
