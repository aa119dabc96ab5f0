"""SPICE (ngspice) netlists of one-port shunt circuits: pure text generation, no simulator.

Every netlist file defines one top-level two-terminal subcircuit ``.subckt SHUNT_<name> a b`` plus the
op-amp subcircuits it needs (named ``SHUNT_<name>_OA<k>``, so that several shunt files can be
``.include``-d into one deck without name clashes). Series chains run from terminal ``a`` to ``b``.

Forms
-----
``passive``
    Every R, L, C written directly, negative values included (ngspice accepts them in AC analysis).
    A :class:`~shuntcircuit.circuits.nic.NIC` node is written as its ideal equivalent ``-Zn R1/R2``
    (each element of ``Zn`` scaled: R, L by ``-R1/R2``, C by ``-R2/R1``).
``nic``
    Only positive R, L, C and op-amp subcircuit instances: negative groups are replaced by NICs
    (:func:`shuntcircuit.circuits.realise.realise`, whose default ``orientation="auto"`` picks each NIC's port
    orientation by Linvill's rule); a tree that already holds NIC nodes is used as is. An ``ocs`` NIC (port at
    the op-amp - input) is written with the op-amp pins swapped (``X<U> <U>_m p <U>_o n``) and a comment line.

Op-amp models (pins ``inp inn out ref``; the output voltage is referenced to ``ref``, which each NIC ties
to its terminal ``n``, see :mod:`shuntcircuit.circuits.nic`)
---------------------------------------------------------------------------------------------------
``ideal``
    VCVS ``out-ref = G (inp - inn)`` with ``G = 1e9`` (:data:`IDEAL_GAIN`). A NIC then deviates from
    ``-Zn R1/R2`` by ``(R1 + R2)^2 / (R1 R2 G)`` relative (``4/G = 4e-9`` for R1 = R2; Table 1: 4.7e-9).
    The finite gain is not the only error: ngspice's default threshold pivoting (``pivrel = 1e-3``) loses
    about ``1e3 G eps`` relative (2.6e-7 at G = 1e9, 2e-4 at G = 1e12); with ``.options pivrel=1`` (full
    partial pivoting, set by our testbench) the solve keeps ~5e-13 at any gain. 1e9 keeps a deck without that
    option within 3e-7.
``single-pole``
    ``A(s) = A0 / (1 + s A0 / (2 pi GBW))``: a transconductance of 1 S into ``R = A0`` ohm parallel
    ``C = 1/(2 pi GBW)`` F, buffered by a unity VCVS. Exactly the numeric model of ``nic.py``.
    Optional, for transient saturation studies (issue 5): ``rails=(vneg, vpos)`` clips the output voltage with a
    behavioural source ``V = max(min(v, vpos), vneg)``; ``ilim`` (A) limits the output current with a
    ``tanh`` current source behind ``rout`` (ohm, default 1): ``I = ilim tanh((v_int - v_out)/(rout ilim))``.
    The rails are relative to the ``ref`` pin (the NIC's ``n`` terminal), not to a global ground.

Safety
------
ngspice ``.control`` blocks can run shell commands, so nothing user-supplied reaches a netlist unchecked:
names must be safe identifiers (:func:`shuntcircuit.circuits.oneport.check_name`) and not an ngspice keyword,
values are finite floats written by :func:`format_value` (digits, sign, '.', 'e', a suffix), comments are
single printable lines. :func:`check_netlist_text` screens netlists read from disk before they are simulated.
SI units throughout: ohm, H, F, Hz, V, A.
"""

from __future__ import annotations

import math
import os
import re
import tempfile
from decimal import Decimal
from pathlib import Path

from shuntcircuit import __version__
from shuntcircuit import _validation as v
from shuntcircuit.circuits.gic import GIC
from shuntcircuit.circuits.nic import NIC
from shuntcircuit.circuits.oneport import Element, OnePort, Parallel, Series, check_name
from shuntcircuit.circuits.topologies import PAPER_TABLE1

IDEAL_GAIN = 1e9
"""Open-loop gain of the ``ideal`` op-amp VCVS (dimensionless)."""

R_LEAK = 1e12
"""Testbench DC leak from terminal ``a`` to ground, ohm (removed exactly from the result)."""

FORMS = ("nic", "passive")
OPAMP_MODELS = ("ideal", "single-pole")

# Names that ngspice gives a meaning of its own: refused even though they are safe identifiers.
RESERVED_NAMES = frozenset(
    "control endc shell exec system source include inc lib end ends subckt param func option options save "
    "write run quit exit set unset alter alterparam let define echo print plot wrdata load cd eval".split()
)

_SUFFIX = {-15: "f", -12: "p", -9: "n", -6: "u", -3: "m", 0: "", 3: "k", 6: "meg", 9: "g", 12: "t"}
_SUFFIX_PARSE = {"f": -15, "p": -12, "n": -9, "u": -6, "m": -3, "k": 3, "meg": 6, "g": 9, "t": 12}
_NUM_RE = re.compile(r"^\s*([+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)(meg|[fpnumkgt])?\s*$", re.IGNORECASE)


# ---------------------------------------------------------------------------------------------------------
# values and names
def format_value(x, name: str = "value") -> str:
    """A finite float in SPICE notation with an engineering suffix, exact to the last bit.

    The mantissa is the shortest decimal that round-trips the double (Python's ``repr``), shifted by a
    multiple of three decimal places without any floating-point arithmetic, e.g. ``2755.0 -> '2.755k'``,
    ``-9.268e-08 -> '-92.68n'``, ``1e6 -> '1meg'`` (SPICE's ``m`` is milli).
    """
    x = v.finite(name, x)
    if x == 0:
        return "0"
    d = Decimal(repr(x))
    exp3 = 3 * math.floor(d.adjusted() / 3)
    if exp3 not in _SUFFIX:
        return repr(x).replace("+", "")  # outside f..t: plain exponent notation
    mant = d.scaleb(-exp3).normalize()
    text = format(mant, "f")
    return text + _SUFFIX[exp3]


def parse_value(text: str, name: str = "value") -> float:
    """Parse a number in SI or SPICE notation (``'90.86n'``, ``'1meg'``, ``'2.755e3'``) to a float.

    Units after the suffix are not accepted (``'10kohm'`` is an error); ``m`` is milli, ``meg`` is 1e6.
    """
    if isinstance(text, int | float) and not isinstance(text, bool):
        return v.finite(name, text)
    if not isinstance(text, str):
        raise TypeError(f"{name} must be a number or a string in SPICE notation; got {text!r}")
    m = _NUM_RE.match(text)
    if not m:
        raise ValueError(f"{name} must be a number in SI or SPICE notation (e.g. 90.86n, 2.755k, 1meg, 1e-9); "
                         f"got {text!r}")
    d = Decimal(m.group(1))
    if m.group(2):
        d = d.scaleb(_SUFFIX_PARSE[m.group(2).lower()])
    return v.finite(name, float(d))


def check_identifier(name, what: str = "name") -> str:
    """A safe identifier (see :func:`~shuntcircuit.circuits.oneport.check_name`) that is no ngspice keyword."""
    check_name(name, what)
    if name.lower() in RESERVED_NAMES:
        raise ValueError(f"{what} {name!r} is an ngspice keyword; choose another name "
                         f"(reserved: {', '.join(sorted(RESERVED_NAMES))})")
    return name


def check_comment(text, what: str = "comment") -> str:
    """A single line of printable ASCII (it becomes a ``*`` comment line; a newline would start a card)."""
    if not isinstance(text, str):
        raise TypeError(f"{what} must be a string; got {type(text).__name__}")
    if len(text) > 400 or not all(32 <= ord(ch) < 127 for ch in text):
        raise ValueError(f"{what} must be one line of printable ASCII (<= 400 characters, no newline or "
                         f"control character); got {text!r}")
    return text


def _check_choice(name, value, choices):
    if value not in choices:
        raise ValueError(f"{name} must be one of {', '.join(map(repr, choices))}; got {value!r}")
    return value


# ---------------------------------------------------------------------------------------------------------
# structure helpers
def structure(op: OnePort) -> str:
    """Human-readable structure of a (named) one-port, e.g. ``Cn | ((Ro | Lo1) + Co + Lo2)``."""

    def rec(node, top):
        if isinstance(node, Element):
            return node.name or node.kind
        if isinstance(node, NIC):
            return f"NIC_{node.name}[{rec(node.Zn, True)}]"
        if isinstance(node, GIC):
            return f"GIC_{node.name}[L = {format_value(node.L)}]"
        sep = " + " if isinstance(node, Series) else " | "
        s = sep.join(rec(p, False) for p in node.parts)
        return s if top else f"({s})"

    return rec(op, True)


def _negated(node: OnePort, k: float) -> OnePort:
    """The network with impedance ``-k Z(node)`` (k > 0): R, L scaled by -k, C by -1/k."""
    if isinstance(node, Element):
        val = node.value / k if node.kind == "C" else node.value * k
        return Element(node.kind, -val, node.name)
    if isinstance(node, NIC):  # -k * (-Zn R1/R2)
        return _scaled(node.Zn, k * node.R1 / node.R2)
    if isinstance(node, GIC):  # ideal GIC: s L
        return Element("L", -node.L * k, node.name)
    return type(node)(tuple(_negated(p, k) for p in node.parts))


def _scaled(node: OnePort, k: float) -> OnePort:
    if isinstance(node, Element):
        val = node.value / k if node.kind == "C" else node.value * k
        return Element(node.kind, val, node.name)
    if isinstance(node, NIC):
        return _negated(node.Zn, k * node.R1 / node.R2)
    if isinstance(node, GIC):
        return Element("L", node.L * k, node.name)
    return type(node)(tuple(_scaled(p, k) for p in node.parts))


def passive_equivalent(op: OnePort) -> OnePort:
    """Replace every NIC node by its ideal-op-amp equivalent ``-Zn R1/R2`` (negative elements) and every GIC
    by its inductance (an ``L`` element named after the GIC)."""
    return _scaled(op, 1.0)


def _actives(node) -> list:
    """NIC and GIC nodes, depth first, left to right."""
    if isinstance(node, NIC):
        return [node, *_actives(node.Zn)]
    if isinstance(node, GIC):
        return [node]
    if isinstance(node, Series | Parallel):
        return [n for p in node.parts for n in _actives(p)]
    return []


def _negative_outside_nic(node) -> bool:
    if isinstance(node, Element):
        return node.value < 0
    if isinstance(node, NIC | GIC):
        return False
    if isinstance(node, Series | Parallel):
        return any(_negative_outside_nic(p) for p in node.parts)
    raise TypeError(f"cannot netlist a {type(node).__name__}; expected Element, Series, Parallel, NIC or GIC")


def realised(op: OnePort, R1=10e3, R2=10e3, A0=None, GBW=None) -> OnePort:
    """The ``nic``-form tree: ``op`` itself if it has no negative element outside NICs, else ``realise(op)``.

    Raises ValueError if any element (inside NICs included) is still negative afterwards.
    """
    tree = op
    if _negative_outside_nic(op):
        try:
            from shuntcircuit.circuits.realise import realise
        except ImportError as exc:  # pragma: no cover - realise.py is part of the package
            raise NotImplementedError("form='nic' needs shuntcircuit.circuits.realise to replace negative "
                                      "elements by NICs; pass a tree built with NIC(...) nodes") from exc
        tree = realise(op, R1=R1, R2=R2, A0=A0, GBW=GBW)
    bad = [e for e in tree.elements() if e.value < 0]
    if bad:
        raise ValueError(f"form='nic' needs only positive elements after realisation; negative: {bad!r}")
    return tree


# ---------------------------------------------------------------------------------------------------------
# op-amp subcircuits
def _opamp_params(model, nic, A0, GBW, rails, ilim, rout, ideal_gain):
    if model == "ideal":
        return ("ideal", ideal_gain)
    a0 = A0 if A0 is not None else nic.A0
    gbw = GBW if GBW is not None else nic.GBW
    if a0 is None or gbw is None:
        raise ValueError(f"opamp='single-pole' needs A0 and GBW (Hz): pass them to the writer or set them on "
                         f"every NIC/GIC; {type(nic).__name__} {nic.name!r} has A0={nic.A0!r}, GBW={nic.GBW!r}")
    return ("single-pole", v.positive("A0", a0), v.positive("GBW", gbw, "Hz"), rails, ilim, rout)


def opamp_subckt(sub: str, params: tuple) -> list[str]:
    """Lines of one op-amp subcircuit ``sub`` with pins ``inp inn out ref`` (see the module docstring)."""
    fv = format_value
    if params[0] == "ideal":
        gain = params[1]
        return [f"* ideal op-amp: VCVS, gain {fv(gain)}",
                f".subckt {sub} inp inn out ref",
                f"E1 out ref inp inn {fv(gain)}",
                f".ends {sub}"]
    _, a0, gbw, rails, ilim, rout = params
    cpole = 1.0 / (2.0 * math.pi * gbw)
    desc = f"* single-pole op-amp: A0 = {fv(a0)}, GBW = {fv(gbw)} Hz, pole at GBW/A0 = {fv(gbw / a0)} Hz"
    lines = [desc]
    if rails is not None:
        lines.append(f"* output rails {fv(rails[0])} V .. {fv(rails[1])} V relative to ref (hard clip)")
    if ilim is not None:
        lines.append(f"* output current limit {fv(ilim)} A (tanh) behind {fv(rout)} ohm")
    lines += [f".subckt {sub} inp inn out ref",
              "G1 ref x inp inn 1",
              f"R1 x ref {fv(a0)}",
              f"C1 x ref {fv(cpole)}"]
    node = "x"
    if rails is not None:
        # plain exponent notation inside expressions (suffix parsing differs between expression parsers)
        lines.append(f"B1 y ref V = max(min(V(x,ref), {rails[1]!r}), {rails[0]!r})")
        node = "y"
    if ilim is None:
        lines.append(f"E1 out ref {node} ref 1")
    else:
        lines.append(f"E1 z ref {node} ref 1")
        lines.append(f"B2 ref out I = {ilim!r}*tanh(V(z,out)/{rout * ilim!r})")
    lines.append(f".ends {sub}")
    return lines


# ---------------------------------------------------------------------------------------------------------
# the writer
class _Emitter:
    def __init__(self, name):
        self.lines: list[str] = []
        self.insts: dict[str, str] = {}  # lower-case instance name -> origin
        self.nodes = {"a", "b", "0", "gnd"}
        self.counter = 0
        self.name = name

    def inst(self, inst: str, origin: str) -> str:
        key = inst.lower()  # ngspice is case-insensitive
        if key in self.insts:
            raise ValueError(f"SPICE instance name {inst!r} ({origin}) clashes with {self.insts[key]}; "
                             f"element and NIC names must be unique (case-insensitive)")
        self.insts[key] = origin
        return inst

    def node(self, label: str | None = None) -> str:
        if label is None:
            while True:
                self.counter += 1
                label = f"n{self.counter}"
                if label.lower() not in self.nodes:
                    break
        if label.lower() in self.nodes:
            raise ValueError(f"internal node name {label!r} is already used; rename the NIC")
        self.nodes.add(label.lower())
        return label

    def emit(self, node, a, b, opamps):
        if isinstance(node, Element):
            nm = node.name
            inst = nm if nm[0].upper() == node.kind else f"{node.kind}{nm}"
            self.inst(inst, f"element {nm!r}")
            self.lines.append(f"{inst} {a} {b} {format_value(node.value, nm)}")
        elif isinstance(node, Series):
            nodes = [a] + [self.node() for _ in node.parts[:-1]] + [b]
            for part, n1, n2 in zip(node.parts, nodes[:-1], nodes[1:], strict=True):
                self.emit(part, n1, n2, opamps)
        elif isinstance(node, Parallel):
            for part in node.parts:
                self.emit(part, a, b, opamps)
        elif isinstance(node, NIC):
            u = node.name
            m, o = self.node(f"{u}_m"), self.node(f"{u}_o")
            self.lines.append(f"* NIC {u}: Z({a},{b}) = -Z({o},{a}) R1/R2, R1 = {format_value(node.R1)} ohm, "
                              f"R2 = {format_value(node.R2)} ohm")
            sub = opamps[u]
            pins = f"{a} {m}"  # op-amp inp inn
            if getattr(node, "orientation", "scs") == "ocs":
                self.lines.append(f"* NIC {u} orientation ocs (open-circuit stable): port {a} at the op-amp - input, "
                                  f"divider tap {m} at the + input")
                pins = f"{m} {a}"
            self.lines.append(f"{self.inst('X' + u, f'NIC {u!r}')} {pins} {o} {b} {sub}")
            self.lines.append(f"{self.inst('R1_' + u, f'NIC {u!r} R1')} {m} {b} {format_value(node.R1, 'R1')}")
            self.lines.append(f"{self.inst('R2_' + u, f'NIC {u!r} R2')} {o} {m} {format_value(node.R2, 'R2')}")
            self.emit(node.Zn, o, a, opamps)
        elif isinstance(node, GIC):
            # Antoniou GIC, node numbering of shuntcircuit.circuits.gic: a=1 -R- 2 -R- 3 -R- 4 -C- 5 -R- b
            g, sub = node.name, opamps[node.name]
            n2, n3, n4, n5 = (self.node(f"{g}_{k}") for k in (2, 3, 4, 5))
            fr, fc = format_value(node.R, "R"), format_value(node.C, "C")
            self.lines.append(f"* GIC {g}: Z({a},{b}) = s L, L = {format_value(node.L)} H, R = {fr} ohm, "
                              f"C = L/R^2 = {fc} F; op-amp outputs referenced to {b}")
            self.lines.append(f"{self.inst(f'R1_{g}', f'GIC {g!r}')} {a} {n2} {fr}")
            self.lines.append(f"{self.inst(f'R2_{g}', f'GIC {g!r}')} {n2} {n3} {fr}")
            self.lines.append(f"{self.inst(f'R3_{g}', f'GIC {g!r}')} {n3} {n4} {fr}")
            self.lines.append(f"{self.inst(f'C4_{g}', f'GIC {g!r}')} {n4} {n5} {fc}")
            self.lines.append(f"{self.inst(f'R5_{g}', f'GIC {g!r}')} {n5} {b} {fr}")
            self.lines.append(f"{self.inst(f'X{g}A', f'GIC {g!r} op-amp A')} {n5} {n3} {n2} {b} {sub}")
            self.lines.append(f"{self.inst(f'X{g}B', f'GIC {g!r} op-amp B')} {a} {n3} {n4} {b} {sub}")
        else:
            raise TypeError(f"cannot netlist a {type(node).__name__}; expected Element, Series, Parallel, NIC "
                            f"or GIC")


def netlist_text(oneport: OnePort, name: str, form: str = "nic", opamp: str = "ideal", *,
                 R1: float = 10e3, R2: float = 10e3, A0: float | None = None, GBW: float | None = None,
                 rails: tuple[float, float] | None = None, ilim: float | None = None, rout: float = 1.0,
                 ideal_gain: float = IDEAL_GAIN, generator: str | None = None, note: str | None = None) -> str:
    """SPICE text of ``.subckt SHUNT_<name> a b`` realising ``oneport`` (deterministic: same input, same bytes).

    Parameters
    ----------
    oneport : OnePort
        The circuit (R, L, C, Series, Parallel, NIC); values SI (ohm, H, F).
    name : str
        Safe identifier; the subcircuit is ``SHUNT_<name>``.
    form : {'nic', 'passive'}
        ``nic``: positive elements and op-amps only; ``passive``: negative elements written directly.
    opamp : {'ideal', 'single-pole'}
        Op-amp model of every NIC/GIC in the ``nic`` form (see the module docstring); it decides, so
        ``'ideal'`` ignores any A0/GBW set on the NICs. ``passive`` accepts only ``'ideal'`` (no op-amps).
    R1, R2 : float
        NIC gain resistors (ohm, > 0) used when negative groups must be realised.
    A0, GBW : float, optional
        Single-pole op-amp DC gain and gain-bandwidth product (Hz); default: each NIC's own.
    rails : (float, float), optional
        Output voltage limits (V) relative to the op-amp's ref pin, ``vneg < 0 < vpos`` (single-pole only).
    ilim : float, optional
        Output current limit (A, > 0; single-pole only); ``rout`` (ohm, > 0) sets the limiter's small-signal
        output resistance.
    ideal_gain : float
        Gain of the ideal VCVS (default :data:`IDEAL_GAIN`).
    generator : str, optional
        One line saying how the file was generated (e.g. the command), written into the header.
    note : str, optional
        One more header line (e.g. a stability verdict: "NOT STABLE - for study only").

    Returns
    -------
    str
        The netlist, lines ending with ``\\n``, no ``.end`` (it is meant to be ``.include``-d).
    """
    if not isinstance(oneport, OnePort):
        raise TypeError(f"oneport must be a OnePort (R, L, C, +, |, NIC); got {type(oneport).__name__}")
    check_identifier(name, "netlist name")
    _check_choice("form", form, FORMS)
    _check_choice("opamp", opamp, OPAMP_MODELS)
    R1 = v.positive("R1", R1, "ohm")
    R2 = v.positive("R2", R2, "ohm")
    ideal_gain = v.positive("ideal_gain", ideal_gain)
    if A0 is not None:
        A0 = v.positive("A0", A0)
    if GBW is not None:
        GBW = v.positive("GBW", GBW, "Hz")
    rout = v.positive("rout", rout, "ohm")
    if rails is not None:
        if not isinstance(rails, tuple | list) or len(rails) != 2:
            raise ValueError(f"rails must be a pair (vneg, vpos) in V; got {rails!r}")
        lo, hi = v.finite("rails[0] (vneg)", rails[0], "V"), v.finite("rails[1] (vpos)", rails[1], "V")
        if not lo < 0 < hi:
            raise ValueError(f"rails must satisfy vneg < 0 < vpos (V, relative to the op-amp ref pin); "
                             f"got {rails!r}")
        rails = (lo, hi)
    if ilim is not None:
        ilim = v.positive("ilim", ilim, "A")
    if (rails is not None or ilim is not None) and opamp != "single-pole":
        raise ValueError("rails and ilim need opamp='single-pole' (a saturating ideal op-amp has no finite "
                         f"transient); got opamp={opamp!r}")
    if generator is not None:
        check_comment(generator, "generator")
    if note is not None:
        check_comment(note, "note")

    source = oneport.named()
    for e in source.elements():
        check_identifier(e.name, "element name")
    for act in _actives(source):
        check_identifier(act.name, f"{type(act).__name__} name")

    sub = f"SHUNT_{name}"
    if form == "passive":
        if opamp != "ideal":
            raise ValueError(f"form='passive' has no op-amps; opamp must be 'ideal'; got {opamp!r}")
        tree = passive_equivalent(source)
    else:
        tree = realised(source, R1=R1, R2=R2,
                        A0=A0 if opamp == "single-pole" else None, GBW=GBW if opamp == "single-pole" else None)
        tree = tree.named()
    actives = _actives(tree)
    seen = set()
    for act in actives:
        kind = type(act).__name__
        check_identifier(act.name, f"{kind} name")
        if act.name.lower() in seen:
            raise ValueError(f"{kind} name {act.name!r} is used twice; NIC/GIC names must be unique")
        seen.add(act.name.lower())

    # one op-amp subcircuit per distinct parameter set, numbered in order of first use
    models: dict[tuple, str] = {}
    opamps: dict[str, str] = {}
    for act in actives:
        params = _opamp_params(opamp, act, A0, GBW, rails, ilim, rout, ideal_gain)
        if params not in models:
            models[params] = f"{sub}_OA{len(models) + 1}"
        opamps[act.name] = models[params]

    em = _Emitter(name)
    em.emit(tree, "a", "b", opamps)

    hdr = [f"* {sub}: two-terminal shunt subcircuit (terminals a, b) for ngspice",
           f"* generated by shuntcircuit {__version__} (shuntcircuit.netlist.netlist_text); do not edit by hand",
           ]
    if generator:
        hdr.append(f"* command: {generator}")
    if note:
        hdr.append(f"* note: {note}")
    hdr.append(f"* circuit: {structure(source)}")
    if source.elements():
        hdr.append("* element values (SI: ohm, H, F): "
                   + ", ".join(f"{e.name} = {format_value(e.value)}" for e in _unique(source.elements())))
    if form == "passive":
        hdr.append("* form: passive (negative R/L/C written directly; for comparison, not buildable)")
    else:
        n_nic = sum(isinstance(x, NIC) for x in actives)
        n_gic = len(actives) - n_nic
        what = ([f"{n_nic} NIC(s), Z_in = -Zn R1/R2 each"] if n_nic else []) \
            + ([f"{n_gic} GIC synthetic inductor(s), Z_in = s L each"] if n_gic else [])
        hdr.append("* form: nic (positive R, L, C" + (" and op-amps: " + "; ".join(what) if what else "") + ")")
        if actives:
            hdr.append(f"* op-amp model: {opamp}"
                       + (f" (VCVS gain {format_value(ideal_gain)})" if opamp == "ideal" else ""))
    hdr.append("* series chains run from terminal a to terminal b; NIC op-amp outputs are referenced to their "
               "n terminal")
    ocs = [x.name for x in actives if isinstance(x, NIC) and getattr(x, "orientation", "scs") == "ocs"]
    if ocs:
        hdr.append("* NIC orientation: scs = port at the op-amp + input (short-circuit stable, Fig. 12); ocs = port at "
                   "the - input, R2/R1 divider on the + input (open-circuit stable); ocs: " + ", ".join(ocs))
    hdr.append(f"* usage: .include this file, then  X1 <node_a> <node_b> {sub}")
    if actives and opamp == "ideal":
        hdr.append("* accuracy: add '.options pivrel=1' to the deck (default pivoting loses ~1e3*gain*eps in AC)")
    body = []
    for params, osub in models.items():
        body += opamp_subckt(osub, params)
        body.append("")
    body += [f".subckt {sub} a b", *em.lines, f".ends {sub}"]
    return "\n".join(hdr + [""] + body) + "\n"


def _unique(elements):
    out, seen = [], set()
    for e in elements:
        if e.name not in seen:
            seen.add(e.name)
            out.append(e)
    return out


def write_text_atomic(path, text: str) -> Path:
    """Write ``text`` (ASCII, ``\\n`` line ends) to ``path`` atomically: temp file in the same dir, os.replace."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(text.encode("ascii"))
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path


def write_netlist(oneport: OnePort, path, name: str, form: str = "nic", opamp: str = "ideal", **kwargs) -> Path:
    """Write :func:`netlist_text` to ``path`` atomically and return the path. Same parameters."""
    return write_text_atomic(path, netlist_text(oneport, name, form=form, opamp=opamp, **kwargs))


# ---------------------------------------------------------------------------------------------------------
# testbench and screening of netlists read from disk
def _check_path_for_deck(path) -> str:
    p = str(Path(path).resolve())
    if any(ch in p for ch in '"\n\r\t') or not p.isprintable():
        raise ValueError(f"netlist path must not contain quotes, tabs or newlines; got {p!r}")
    return p


def ac_testbench(netlist_path, subckt: str, r_leak: float = R_LEAK, title: str | None = None) -> str:
    """AC impedance testbench deck (no analysis command; the runner adds it).

    ``I1`` injects an AC current of 1 A into terminal ``a`` of ``X1`` (``b`` grounded), so ``V(a)`` is the
    impedance in ohm. ``Rleak`` (``r_leak`` ohm from ``a`` to ground) gives node ``a`` a DC path (an NIC input
    or a capacitor-only node would make the operating-point matrix singular); remove it from the result with
    ``Z = 1 / (1/V(a) - 1/r_leak)``. ``noopac`` skips the (unneeded) operating point of linear decks, so
    capacitor-only nodes inside the subcircuit do no harm either; ``pivrel=1`` makes the sparse LU pivot fully
    (the ideal op-amps' large gain costs ~1e3 G eps of accuracy with the default 1e-3).
    """
    check_identifier(subckt, "subckt")
    r_leak = v.positive("r_leak", r_leak, "ohm")
    inc = _check_path_for_deck(netlist_path)
    title = check_comment(title or f"shuntcircuit AC impedance testbench for {subckt}", "title")
    return "\n".join([
        title,
        f'.include "{inc}"',
        f"X1 a 0 {subckt}",
        f"Rleak a 0 {format_value(r_leak)}",
        "I1 0 a DC 0 AC 1",
        ".options noopac pivrel=1",
        ".end",
    ]) + "\n"


_BAD_CHAR = re.compile(r"[^\t\n\r\x20-\x7e]")
_ALLOWED_DOT = {".subckt", ".ends", ".param", ".model", ".func", ".global", ".ic", ".nodeset"}


def check_netlist_text(text: str, source: str = "netlist") -> dict[str, list[str]]:
    """Refuse a netlist that would make ngspice execute commands; return its subcircuits ``{name: pins}``.

    Accepted: comments, element cards, continuation lines and the dot cards ``.subckt .ends .param .model
    .func .global .ic .nodeset``. Refused, with the line number: ``.control``/``.endc`` and every other dot
    card (``.include``, ``.lib``, ``.exec``, ``.end``, analyses ...), a ``*ng_script`` first line, non-ASCII
    or control characters. Names are lower-cased (ngspice is case-insensitive).
    """
    if not isinstance(text, str):
        raise TypeError(f"{source}: expected text; got {type(text).__name__}")
    subs: dict[str, list[str]] = {}
    lines = text.splitlines()
    if lines and lines[0].strip().lower().startswith("*ng_script"):
        raise ValueError(f"{source}: line 1 '*ng_script' makes ngspice run the file as a control script; refused")
    bad = _BAD_CHAR.search(text)
    if bad:
        i = text.count("\n", 0, bad.start()) + 1
        raise ValueError(f"{source}: line {i} has a non-printable or non-ASCII character; refused: "
                         f"{lines[i - 1] if i <= len(lines) else text[bad.start():][:40]!r}")
    for i, raw in enumerate(lines, 1):
        line = raw.strip()
        if not line or line[0] in "*;$+":
            continue
        low = line.lower()
        if low[0] == ".":
            card = low.split()[0]
            if card not in _ALLOWED_DOT:
                raise ValueError(f"{source}: line {i}: the card {card!r} is not allowed in a shunt netlist "
                                 f"(only {', '.join(sorted(_ALLOWED_DOT))}; .control blocks, includes and "
                                 f"analyses would be executed by ngspice); refused: {raw!r}")
            if card == ".subckt":
                toks = low.split()
                if len(toks) < 2:
                    raise ValueError(f"{source}: line {i}: .subckt without a name: {raw!r}")
                pins = []
                for t in toks[2:]:
                    if t.startswith("params:") or "=" in t:
                        break
                    pins.append(t)
                subs[toks[1]] = pins
    return subs


def read_netlist_checked(path, subckt: str | None = None, npins: int | None = 2) -> dict[str, list[str]]:
    """Read ``path``, screen it with :func:`check_netlist_text` and check ``subckt`` exists with ``npins`` pins."""
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"netlist file not found: {str(p)!r}")
    try:
        text = p.read_text(encoding="ascii")
    except UnicodeDecodeError as exc:
        raise ValueError(f"{p}: netlist must be ASCII text ({exc})") from None
    subs = check_netlist_text(text, source=str(p))
    if subckt is not None:
        check_identifier(subckt, "subckt")
        if subckt.lower() not in subs:
            raise ValueError(f"{p}: no subcircuit {subckt!r}; it defines: {', '.join(subs) or 'none'}")
        if npins is not None and len(subs[subckt.lower()]) != npins:
            raise ValueError(f"{p}: subcircuit {subckt!r} has pins {subs[subckt.lower()]}, expected {npins}")
    return subs


# ---------------------------------------------------------------------------------------------------------
# the paper's Table 1: PAPER_TABLE1 (imported above from circuits.topologies, the one copy)
TABLE1_COMMAND = "python examples/paper_table1.py --write-netlists  (or: shuntcircuit netlist --table1 DIR)"


def write_table1(outdir, generator: str = TABLE1_COMMAND) -> list[Path]:
    """Write ``P1.cir`` ... ``P6.cir`` (nic form, ideal op-amps) and ``P<k>_passive.cir`` into ``outdir``."""
    from shuntcircuit.circuits import eq38

    out = []
    for pname, vals in PAPER_TABLE1.items():
        op = eq38(**vals)
        out.append(write_netlist(op, Path(outdir) / f"{pname}.cir", pname, form="nic", opamp="ideal",
                                 generator=generator))
        out.append(write_netlist(op, Path(outdir) / f"{pname}_passive.cir", f"{pname}_passive",
                                 form="passive", generator=generator))
    return out


__all__ = ["IDEAL_GAIN", "R_LEAK", "PAPER_TABLE1", "format_value", "parse_value", "check_identifier",
           "check_comment", "netlist_text", "write_netlist", "write_text_atomic", "ac_testbench",
           "check_netlist_text", "read_netlist_checked", "passive_equivalent", "realised", "structure",
           "opamp_subckt", "write_table1"]
