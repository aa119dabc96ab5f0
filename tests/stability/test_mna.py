"""AC response of a realised one-port's nodes and op-amps (stability.mna) against the tree's own admittance,
hand-solved NICs and ngspice AC analyses of the writer's netlists (real ngspice, no mocks)."""

import numpy as np
import pytest

from shuntcircuit.circuits import GIC, C, L, R
from shuntcircuit.circuits.nic import NIC
from shuntcircuit.circuits.topologies import eq38
from shuntcircuit.spice.runner import run_batch
from shuntcircuit.spice.writer import netlist_text, realised
from shuntcircuit.stability.mna import oneport_labels, oneport_response

# the benchmark's recommended P1 shunt (values of the netlists/benchmark/P1.cir header)
P1 = {
    "Cn": -113.46649911208914e-9,
    "Ro": 3.2690758999731347e3,
    "Lo1": 3.304513027646516,
    "Co": -29.46232738418947e-9,
    "Lo2": 134.64279904265058e-3,
}
F = np.geomspace(10.0, 1e5, 301)


def trees():
    """Realised trees with ideal, flat-gain and single-pole op-amps, a GIC and a passive one."""
    op = eq38(**P1)
    return {
        "P1 ideal": realised(op),
        "P1 flat": realised(op, A0=1e4),
        "P1 single-pole": realised(op, A0=1e5, GBW=1e6),
        "series NC": R(2e3, "Rs") + NIC(C(80e-9, "Cs"), 10e3, 10e3, "U1", 2e5, 3e6, orientation="ocs"),
        "GIC": C(50e-9, "Cg") | (R(1e3, "Rg") + GIC(0.5, 10e3, "G1", A0=1e5, GBW=1e6)),
        "passive": R(1e3, "Ra") | (L(0.1, "La") + C(1e-6, "Ca")),
    }


@pytest.mark.parametrize("name", list(trees()))
def test_input_admittance_equals_tree(name):
    tree = trees()[name]
    r = oneport_response(tree, F)
    Y = tree.admittance(F)
    assert np.max(np.abs(r.admittance / Y - 1)) < 1e-9
    assert np.allclose(r.nodes["a"], 1, rtol=1e-14, atol=0)
    assert r.admittance.shape == F.shape


def test_shape_and_designators():
    r = oneport_response(trees()["P1 single-pole"], F.reshape(7, 43))
    assert r.opamps == ("U1", "U2")
    assert r.output_voltage["U2"].shape == (7, 43)
    assert set(r.nodes) == {"a", "n1", "n2", "U1_m", "U1_o", "U2_m", "U2_o"}
    assert oneport_response(trees()["GIC"], 1e3).opamps == ("G1A", "G1B")
    assert oneport_response(trees()["passive"], F).opamps == ()


@pytest.mark.parametrize("orientation", ["scs", "ocs"])
@pytest.mark.parametrize("A0", [None, 1e3])
def test_nic_closed_form(orientation, A0):
    """NIC on Zn = C: ideal op-amp, output = (1 + R2/R1) x input; finite gain A, beta = R1/(R1 + R2):
    scs v_o = A/(1 + A beta), ocs v_o = A/(A beta - 1) (hand-solved: v_o = +-A (v+ - v-), v_m = beta v_o)."""
    R1, R2, Cz = 4.7e3, 12e3, 68e-9
    tree = NIC(C(Cz, "Cz"), R1, R2, "U7", A0=A0, orientation=orientation)
    r = oneport_response(tree, F)
    jwc = 2j * np.pi * F * Cz
    if A0 is None:
        vo = 1 + R2 / R1
    else:
        beta = R1 / (R1 + R2)
        vo = A0 / (1 + A0 * beta) if orientation == "scs" else A0 / (A0 * beta - 1)
    vm = vo * R1 / (R1 + R2)
    io = vo / (R1 + R2) + (vo - 1) * jwc  # into R2 -> m -> R1, and through Zn to the port
    assert np.allclose(r.output_voltage["U7"], vo, rtol=1e-12)
    assert np.allclose(r.nodes["U7_o"], vo, rtol=1e-12)
    assert np.allclose(r.nodes["U7_m"], vm, rtol=1e-12)
    assert np.allclose(r.output_current["U7"], io, rtol=1e-10)
    assert np.allclose(r.admittance, -(vo - 1) * jwc, rtol=1e-10)  # the port takes the Zn current back
    if A0 is None:
        assert np.allclose(r.admittance, -jwc * R2 / R1, rtol=1e-12)  # Z_in = -Zn R1/R2


def test_labels_follow_the_writer():
    tree = trees()["P1 single-pole"]
    names, amps = oneport_labels(tree)
    text = netlist_text(tree, "T", form="tree", opamp="own")
    for desig, (inp, inn, o, ref) in amps:
        card = next(ln for ln in text.splitlines() if ln.startswith(f"X{desig} "))
        assert card.split()[1:5] == [names[k] for k in (inp, inn, o, ref)]


def test_validation():
    with pytest.raises(TypeError, match="shunt_realised"):
        oneport_response("R", F)
    with pytest.raises(ValueError, match="r_out"):
        oneport_response(trees()["P1 flat"], F, r_out=-1.0)
    with pytest.raises(ValueError, match="f must be > 0"):
        oneport_response(trees()["P1 flat"], [0.0, 10.0])


# --- against ngspice AC --------------------------------------------------------------------------------------
def _ngspice_ac(tree, opamp, **kwargs):
    """ngspice AC of ``netlist_text(tree)`` driven by V1 = 1 V AC across (a, 0): frequencies, vectors."""
    text = netlist_text(tree, "T", form="tree", opamp=opamp, **kwargs)
    deck = "\n".join(["mna check", text, "X1 a 0 SHUNT_T", "V1 a 0 DC 0 AC 1", ".options pivrel=1", ".end"]) + "\n"
    names, amps = oneport_labels(tree)
    nodes = [names[k] for k in sorted(names) if k > 1]
    branch = [f"i(e.x1.x{d.lower()}.e1)" for d, _ in amps]
    vecs = ["frequency", *(f"v(x1.{n.lower()})" for n in nodes), "i(v1)", *branch]
    plot = run_batch(deck, ["ac dec 20 10 100k"], vecs)[0]
    return np.real(plot.vectors["frequency"]), nodes, plot.vectors


def _rel(a, b):
    return float(np.max(np.abs(a - b) / np.abs(b)))


@pytest.mark.ngspice
@pytest.mark.parametrize(
    "name, opamp, kwargs",
    [
        ("P1 ideal", "ideal", {}),
        ("P1 single-pole", "own", {}),
        ("P1 flat", "own", {}),
        ("GIC", "own", {}),
        ("series NC", "own", {}),
    ],
)
def test_nodes_match_ngspice_ac(name, opamp, kwargs):
    tree = trees()[name]
    f, nodes, vec = _ngspice_ac(tree, opamp, **kwargs)
    r = oneport_response(tree, f)
    for n in nodes:
        assert _rel(r.nodes[n], vec[f"v(x1.{n.lower()})"]) < 1e-6, n
    # ngspice's source current flows from + through the source: the current into terminal a is -i(V1)
    assert _rel(r.admittance, -vec["i(v1)"]) < 1e-6
    # every op-amp model's output stage is an E1 card between out and ref: its current is the output current
    # (the ideal one: a 1e9 VCVS against the nullor, ~2e-7 here)
    for d in r.opamps:
        assert _rel(r.output_current[d], -vec[f"i(e.x1.x{d.lower()}.e1)"]) < 1e-6, d


@pytest.mark.ngspice
def test_output_resistance_matches_current_limited_model():
    """The writer's rails/ilim op-amp is, for small signals, a single-pole op-amp behind rout (1 ohm here)."""
    tree = trees()["P1 single-pole"]
    text = netlist_text(tree, "T", form="tree", opamp="single-pole", rails=(-13.5, 13.5), ilim=0.02)
    deck = "\n".join(["rout check", text, "X1 a 0 SHUNT_T", "V1 a 0 DC 0 AC 1", ".options pivrel=1", ".end"]) + "\n"
    vecs = ["frequency", "v(x1.u1_o)", "v(x1.u2_o)", "i(v1)"]
    plot = run_batch(deck, ["ac dec 20 10 100k"], vecs)[0]
    f = np.real(plot.vectors["frequency"])
    r1 = oneport_response(tree, f, r_out=1.0)
    r0 = oneport_response(tree, f)
    for d in ("U1", "U2"):
        assert _rel(r1.output_voltage[d], plot.vectors[f"v(x1.{d.lower()}_o)"]) < 1e-6
    assert _rel(r1.admittance, -plot.vectors["i(v1)"]) < 1e-6
    assert _rel(r0.admittance, -plot.vectors["i(v1)"]) > 1e-6  # the 1 ohm is visible at this accuracy
