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
``tree``
    The tree exactly as given: every R, L, C with its value (negative ones included), every NIC and GIC as
    its op-amp circuit; nothing is realised or replaced. For simulating a model as it is (the stability
    checks of :mod:`shuntcircuit.spice.checks`), not for building.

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
    Optional, for transient saturation studies: ``rails=(vneg, vpos)`` clips the output voltage with a
    behavioural source ``V = max(min(v, vpos), vneg)``; ``ilim`` (A) limits the output current with a
    ``tanh`` current source behind ``rout`` (ohm, default 1): ``I = ilim tanh((v_int - v_out)/(rout ilim))``.
    The rails are relative to the ``ref`` pin (the NIC's ``n`` terminal), not to a global ground.
``own``
    Each NIC's and GIC's own model, as the numeric tree computes it: ``ideal`` when its ``A0`` is None, a
    flat gain (VCVS of gain ``A0``) when only ``GBW`` is None, else ``single-pole`` with its ``A0``, ``GBW``.
``catalogue``
    The macro-model of a real part (``part=``, an :class:`~shuntcircuit.circuits.opamps.OpAmp` or a
    catalogue part number, at ``supply=`` V): input offset and bias currents, two poles, slew-rate limit,
    soft rails at ``ref +/- swing``, current limit behind ``r_out`` (:func:`macromodel_subckt`,
    docs/opamps.md). Plain SPICE elements and B-sources, no ``.model`` cards.
``vendor``
    A vendor macro-model (``part=`` a :class:`~shuntcircuit.spice.reader.VendorOpAmp` from
    :func:`~shuntcircuit.spice.reader.read_opamp_library`) wrapped to these pins with DC supplies
    ``ref +/- supply`` (:func:`vendor_wrapper_subckt`); the vendor library must be included separately.

The node map of NICs and GICs (which node each resistor, capacitor and op-amp pin sits on) is walked once,
by :func:`circuit_parts`; the netlist text and the MNA pencil of :mod:`shuntcircuit.stability.loop` are
both built from that walk.

Safety
------
ngspice ``.control`` blocks can run shell commands, so nothing user-supplied reaches a netlist unchecked:
names must be safe identifiers (:func:`shuntcircuit.circuits.oneport.check_name`) and not an ngspice keyword,
values are finite floats written by :func:`format_value` (digits, sign, '.', 'e', a suffix), comments are
single printable lines. Netlists read from disk are screened by
:func:`shuntcircuit.spice.reader.check_netlist_text` (the one whitelist) before they are simulated; values are
read back by :func:`shuntcircuit.spice.reader.parse_value` (the one value grammar).
SI units throughout: ohm, H, F, Hz, V, A.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from decimal import Decimal
from pathlib import Path

import numpy as np

from shuntcircuit import __version__
from shuntcircuit import _validation as v
from shuntcircuit._io import write_text_atomic
from shuntcircuit.circuits.gic import GIC
from shuntcircuit.circuits.nic import NIC
from shuntcircuit.circuits.oneport import Element, OnePort, Parallel, Series
from shuntcircuit.circuits.opamps import OpAmp, opamp_by_name
from shuntcircuit.circuits.realise import realise
from shuntcircuit.circuits.topologies import PAPER_TABLE1
from shuntcircuit.spice.reader import VendorOpAmp, check_identifier

IDEAL_GAIN = 1e9
"""Open-loop gain of the ``ideal`` op-amp VCVS (dimensionless)."""

R_LEAK = 1e12
"""Testbench DC leak from terminal ``a`` to ground, ohm (removed exactly from the result)."""

FORMS = ("nic", "passive", "tree")
OPAMP_MODELS = ("ideal", "single-pole", "own", "catalogue", "vendor")

_SUFFIX = {-15: "f", -12: "p", -9: "n", -6: "u", -3: "m", 0: "", 3: "k", 6: "meg", 9: "g", 12: "t"}


# ---------------------------------------------------------------------------------------------------------
# values and names
def format_value(x, name: str = "value") -> str:
    """A finite float in SPICE notation with an engineering suffix, exact to the last bit.

    The mantissa is the shortest decimal that round-trips the double (Python's ``repr``), shifted by a
    multiple of three decimal places without any floating-point arithmetic, e.g. ``2755.0 -> '2.755k'``,
    ``-9.268e-08 -> '-92.68n'``, ``1e6 -> '1meg'`` (SPICE's ``m`` is milli). Outside 1e-15 .. 1e15 the plain
    exponent form is used.

    Parameters
    ----------
    x : float
        The value (finite), in whatever SI unit the card expects.
    name : str
        Name of the value in the error message.

    Returns
    -------
    str
        The value in SPICE notation, read back exactly by :func:`shuntcircuit.spice.reader.parse_value`.

    Raises
    ------
    TypeError
        ``x`` is not a real number.
    ValueError
        ``x`` is not finite.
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


#: significant digits of sampled waveforms (:func:`format_samples`): 1e-12 relative, far below any sample's meaning
SAMPLE_DIGITS = 12


def format_samples(x, name: str = "samples") -> list[str]:
    """Many finite floats in plain exponent notation to :data:`SAMPLE_DIGITS` significant digits.

    For sampled waveforms (PWL tables of ~1e6 values), where :func:`format_value`'s exact suffix form costs
    ~3 us per value; read back by :func:`shuntcircuit.spice.reader.parse_value` to 1e-12 relative.

    Parameters
    ----------
    x : array_like
        The values (finite).
    name : str
        Name of the values in the error message.

    Returns
    -------
    list of str

    Raises
    ------
    ValueError
        A value is not finite.
    """
    a = np.asarray(x, dtype=float).ravel()
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite; got {a[~np.isfinite(a)][0]!r}")
    return [f"{u:.{SAMPLE_DIGITS}g}" for u in a.tolist()]


def check_comment(text, what: str = "comment") -> str:
    """Check a comment: a single line of printable ASCII (a newline would start a card).

    Parameters
    ----------
    text : str
        The comment (it becomes a ``*`` comment line), at most 400 characters.
    what : str
        Name of the comment in the error message.

    Returns
    -------
    str
        ``text`` unchanged.

    Raises
    ------
    TypeError
        ``text`` is not a string.
    ValueError
        ``text`` is too long or holds a newline, a control or a non-ASCII character.
    """
    if not isinstance(text, str):
        raise TypeError(f"{what} must be a string; got {type(text).__name__}")
    if len(text) > 400 or not all(32 <= ord(ch) < 127 for ch in text):
        raise ValueError(
            f"{what} must be one line of printable ASCII (<= 400 characters, no newline or "
            f"control character); got {text!r}"
        )
    return text


def _check_choice(name, value, choices):
    if value not in choices:
        raise ValueError(f"{name} must be one of {', '.join(map(repr, choices))}; got {value!r}")
    return value


# ---------------------------------------------------------------------------------------------------------
# structure helpers
def structure(op: OnePort) -> str:
    """Human-readable structure of a (named) one-port, e.g. ``Cn | ((Ro | Lo1) + Co + Lo2)``.

    Parameters
    ----------
    op : OnePort
        The tree (unnamed elements are shown by their kind).

    Returns
    -------
    str
        ``+`` for series, ``|`` for parallel, ``NIC_<name>[...]`` and ``GIC_<name>[L = ...]`` for active nodes.
    """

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
    by its inductance (an ``L`` element named after the GIC).

    Parameters
    ----------
    op : OnePort
        Tree of R, L, C, Series, Parallel, NIC and GIC nodes.

    Returns
    -------
    OnePort
        A tree of R, L, C elements only (values in ohm, H, F, negative ones included) with the ideal
        impedance of ``op``.
    """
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

    Parameters
    ----------
    op : OnePort
        The circuit.
    R1, R2 : float
        NIC gain resistors, ohm (> 0), for :func:`~shuntcircuit.circuits.realise.realise`.
    A0, GBW : float, optional
        Op-amp model of the new NICs (``GBW`` in Hz); None for ideal op-amps.

    Returns
    -------
    OnePort
        A tree whose elements (inside NICs included) are all positive.

    Raises
    ------
    TypeError
        A node type the writer does not know.
    ValueError
        An element (inside NICs included) is still negative afterwards, or as
        :func:`~shuntcircuit.circuits.realise.realise`.
    """
    tree = op
    if _negative_outside_nic(op):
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
    if model == "own":
        if nic.A0 is None:
            return ("ideal", ideal_gain)
        if nic.GBW is None:
            return ("flat", nic.A0)
        return ("single-pole", nic.A0, nic.GBW, rails, ilim, rout)
    a0 = A0 if A0 is not None else nic.A0
    gbw = GBW if GBW is not None else nic.GBW
    if a0 is None or gbw is None:
        raise ValueError(
            f"opamp='single-pole' needs A0 and GBW (Hz): pass them to the writer or set them on "
            f"every NIC/GIC; {type(nic).__name__} {nic.name!r} has A0={nic.A0!r}, GBW={nic.GBW!r}"
        )
    return ("single-pole", v.positive("A0", a0), v.positive("GBW", gbw, "Hz"), rails, ilim, rout)


def opamp_subckt(sub: str, params: tuple) -> list[str]:
    """Lines of one op-amp subcircuit ``sub`` with pins ``inp inn out ref`` (see the module docstring).

    Parameters
    ----------
    sub : str
        Subcircuit name (already checked).
    params : tuple
        ``("ideal", gain)``, ``("flat", A0)`` or ``("single-pole", A0, GBW, rails, ilim, rout)`` with ``GBW``
        in Hz, ``rails`` ``(vneg, vpos)`` in V or None, ``ilim`` in A or None, ``rout`` in ohm;
        ``("catalogue", part, supply, dc_errors)`` (:func:`macromodel_subckt`) or
        ``("vendor", model, supply, pins)`` (:func:`vendor_wrapper_subckt`).

    Returns
    -------
    list of str
        Comment lines, ``.subckt``, the cards and ``.ends``.
    """
    fv = format_value
    if params[0] == "catalogue":
        return macromodel_subckt(sub, params[1], params[2], dc_errors=params[3])
    if params[0] == "vendor":
        return vendor_wrapper_subckt(sub, params[1], params[2], pins=params[3])
    if params[0] == "ideal":
        gain = params[1]
        return [
            f"* ideal op-amp: VCVS, gain {fv(gain)}",
            f".subckt {sub} inp inn out ref",
            f"E1 out ref inp inn {fv(gain)}",
            f".ends {sub}",
        ]
    if params[0] == "flat":
        gain = params[1]
        return [
            f"* flat-gain op-amp: VCVS, gain A0 = {fv(gain)}",
            f".subckt {sub} inp inn out ref",
            f"E1 out ref inp inn {fv(gain)}",
            f".ends {sub}",
        ]
    _, a0, gbw, rails, ilim, rout = params
    cpole = 1.0 / (2.0 * math.pi * gbw)
    desc = f"* single-pole op-amp: A0 = {fv(a0)}, GBW = {fv(gbw)} Hz, pole at GBW/A0 = {fv(gbw / a0)} Hz"
    lines = [desc]
    if rails is not None:
        lines.append(f"* output rails {fv(rails[0])} V .. {fv(rails[1])} V relative to ref (hard clip)")
    if ilim is not None:
        lines.append(f"* output current limit {fv(ilim)} A (tanh) behind {fv(rout)} ohm")
    lines += [f".subckt {sub} inp inn out ref", "G1 ref x inp inn 1", f"R1 x ref {fv(a0)}", f"C1 x ref {fv(cpole)}"]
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
# catalogue macro-model (circuits.opamps) and vendor-model wrapper
def resolve_part(part) -> OpAmp:
    """An :class:`~shuntcircuit.circuits.opamps.OpAmp` record, or the catalogue part of that name.

    Parameters
    ----------
    part : OpAmp or str
        A record, or a part number of :data:`~shuntcircuit.circuits.opamps.CATALOGUE` (case-insensitive).

    Returns
    -------
    OpAmp

    Raises
    ------
    TypeError
        ``part`` is neither.
    ValueError
        An unknown part number (the message lists the catalogue).
    """
    if isinstance(part, OpAmp):
        return part
    if isinstance(part, str):
        return opamp_by_name(part)
    raise TypeError(f"part must be an OpAmp record or a catalogue part number; got {type(part).__name__}")


def _soft_limit(node: str, lo: float, hi: float, vt: float) -> str:
    """Expression of a current that is ~0 inside (lo, hi) and grows with slope 1/vt (per unit of the caller's
    gain) outside: vt * (softplus((V - hi)/vt) - softplus((lo - V)/vt)), softplus written without overflow."""
    up = f"(V({node},ref)-({hi!r}))/{vt!r}"
    dn = f"(({lo!r})-V({node},ref))/{vt!r}"

    def softplus(u):
        return f"(max({u},0)+ln(1+exp(-abs({u}))))"

    return f"{vt!r}*({softplus(up)}-{softplus(dn)})"


def macromodel_subckt(sub: str, part, supply: float | None = None, dc_errors: bool = True) -> list[str]:
    """Lines of the macro-model subcircuit of a catalogue op-amp, pins ``inp inn out ref``.

    The output voltage is referenced to ``ref`` (a NIC's grounded terminal ``n``); the rails are
    ``ref +/- part.swing_at(supply)``. Stages (node voltages relative to ``ref``)::

        Vos   inx = inp + vos                     input offset, in series with the + input
        Ibp   I_B+ = ib + ios/2 from inp to ref    bias currents into the inputs
        Ibn   I_B- = ib - ios/2 from inn to ref
        B1    i1 = I1 tanh((V(inx) - V(inn)) / I1) into x1      transconductance 1 S, saturating at I1
        R1 C1 x1: R1 = A0 ohm, C1 = 1/(2 pi GBW) F              dominant pole GBW/A0, DC gain A0
        B2    soft clamp of x1 at +/- swing                      output rails, no wind-up past them
        G1 R2 C2  x2 = x1 / (1 + s/(2 pi f_p2))                  second pole
        B3    i_out = i_limit tanh((V(x2) - V(out)) / (r_out i_limit))  r_out and current limit

    Slew rate: the dominant-pole capacitor is charged by at most ``I1``, so ``dV/dt <= I1/C1``; with
    ``I1 = slew C1 = slew / (2 pi GBW)`` the output slews at ``slew``. The input stage is linear for
    ``|vd| << I1 / 1 S = slew / (2 pi GBW)`` (0.6 V for a TL072), as in a real Miller-compensated stage.
    Small signal at ``vd = 0``: ``A(s) = A0 / ((1 + s/(2 pi f_p1)) (1 + s/(2 pi f_p2)))`` behind ``r_out``.
    The clamp conducts ``g_c`` = 1000 I1 / swing (so the rail overshoots by ~0.1 % while slewing into it) with
    a knee of width 0.1 % of the swing; every limiter is smooth (tanh, softplus), no ``.model`` cards.

    Parameters
    ----------
    sub : str
        Subcircuit name (already checked).
    part : OpAmp or str
        The op-amp record or catalogue part number (:func:`resolve_part`).
    supply : float, optional
        Symmetric supply, V (default ``part.supply``), within ``part.supply_range``.
    dc_errors : bool
        Include the input offset and bias currents (default). Without them the operating point of a NIC
        whose input has no DC path (the AC testbench's 1e12 ohm leak) stays at zero.

    Returns
    -------
    list of str
        Comment lines, ``.subckt``, the cards and ``.ends``.

    Raises
    ------
    TypeError, ValueError
        As :func:`resolve_part`; ``supply`` outside the part's range; ``dc_errors`` not a bool.
    """
    part = resolve_part(part)
    s = part.supply if supply is None else part.check_supply(supply)
    if not isinstance(dc_errors, bool):
        raise TypeError(f"dc_errors must be True or False; got {dc_errors!r}")
    fv = format_value
    swing = part.swing_at(s)
    c1 = 1.0 / (2.0 * math.pi * part.GBW)
    i1 = part.slew * c1
    c2 = 1.0 / (2.0 * math.pi * part.f_p2)
    gc = 1e3 * i1 / swing
    vt = 1e-3 * swing
    lines = [
        f"* {part.name} macro-model (shuntcircuit): A0 = {fv(part.A0)}, GBW = {fv(part.GBW)} Hz, "
        f"f_p2 = {fv(part.f_p2)} Hz, slew = {fv(part.slew)} V/s",
        f"* supply +/-{fv(s)} V: output rails ref +/- {fv(swing)} V (soft), current limit {fv(part.i_limit)} A "
        f"behind r_out = {fv(part.r_out)} ohm",
        (
            f"* DC errors: vos = {fv(part.vos)} V at the + input, ib = {fv(part.ib)} A, ios = {fv(part.ios)} A"
            if dc_errors
            else "* DC errors (vos, ib, ios) left out"
        ),
        f"* datasheet: {part.datasheet}",
        f".subckt {sub} inp inn out ref",
    ]
    pin = "inp"
    if dc_errors:
        # I_B+ - I_B- = ios, mean ib; in decimal so that the printed values are the exact halves
        ib, half = Decimal(repr(part.ib)), Decimal(repr(part.ios)) / 2
        lines += [
            f"Vos inx inp {fv(part.vos)}",
            f"Ibp inp ref {fv(float(ib + half))}",
            f"Ibn inn ref {fv(float(ib - half))}",
        ]
        pin = "inx"
    # plain exponent notation inside expressions (suffix parsing differs between expression parsers)
    lines += [
        f"B1 ref x1 I = {i1!r}*tanh(V({pin},inn)/{i1!r})",
        f"R1 x1 ref {fv(part.A0)}",
        f"C1 x1 ref {fv(c1)}",
        f"B2 x1 ref I = {gc!r}*{_soft_limit('x1', -swing, swing, vt)}",
        "G1 ref x2 x1 ref 1",
        "R2 x2 ref 1",
        f"C2 x2 ref {fv(c2)}",
        f"B3 ref out I = {part.i_limit!r}*tanh(V(x2,out)/{part.r_out * part.i_limit!r})",
        f".ends {sub}",
    ]
    return lines


#: roles of the pins of a vendor op-amp subcircuit: + input, - input, output, positive and negative supply
VENDOR_PIN_ROLES = ("inp", "inn", "out", "vp", "vn")
#: the usual order of a 5-pin vendor op-amp model: in+ in- V+ V- out
VENDOR_DEFAULT_PINS = ("inp", "inn", "vp", "vn", "out")


def vendor_wrapper_subckt(sub: str, model: VendorOpAmp, supply: float, pins=None) -> list[str]:
    """Lines of a subcircuit ``sub`` with pins ``inp inn out ref`` around a vendor op-amp model.

    Two DC sources make the supplies ``ref +/- supply`` (``Vpos vp ref``, ``Vneg ref vn``) and ``XU``
    instantiates the vendor subcircuit with its pins in the vendor's order. The vendor library itself is not
    part of the lines: ``.include`` it (or put ``model.text``) before them.

    Parameters
    ----------
    sub : str
        Subcircuit name (already checked).
    model : VendorOpAmp
        The screened library and subcircuit (:func:`shuntcircuit.spice.reader.read_opamp_library`).
    supply : float
        Symmetric supply, V (> 0).
    pins : sequence of str, optional
        The role of each vendor pin, in the vendor's order, a permutation of :data:`VENDOR_PIN_ROLES`
        (``inp inn out vp vn``); default :data:`VENDOR_DEFAULT_PINS` (``in+ in- V+ V- out``).

    Returns
    -------
    list of str
        Comment lines, ``.subckt``, the cards and ``.ends``.

    Raises
    ------
    TypeError
        ``model`` is not a VendorOpAmp, or ``supply`` not a real number.
    ValueError
        ``supply`` not finite and > 0, or ``pins`` not a permutation of the five roles matching the vendor
        subcircuit's pin count.
    """
    if not isinstance(model, VendorOpAmp):
        raise TypeError(f"model must be a VendorOpAmp (spice.reader.read_opamp_library); got {type(model).__name__}")
    supply = v.positive("supply", supply, "V")
    roles = tuple(VENDOR_DEFAULT_PINS if pins is None else pins)
    if sorted(roles) != sorted(VENDOR_PIN_ROLES) or len(roles) != len(model.pins):
        raise ValueError(
            f"pins must give the role of each of the {len(model.pins)} pins of {model.subckt} "
            f"({' '.join(model.pins)}) as a permutation of {' '.join(VENDOR_PIN_ROLES)}; got {pins!r}"
        )
    node = {"inp": "inp", "inn": "inn", "out": "out", "vp": "vp", "vn": "vn"}
    mapping = ", ".join(f"{p}={r}" for p, r in zip(model.pins, roles, strict=True))
    lines = [
        check_comment(f"* vendor op-amp {model.subckt} ({mapping}) with supplies ref +/- {format_value(supply)} V"),
        check_comment(f"* needs the vendor library defining {model.subckt}, included before this subcircuit"),
        f".subckt {sub} inp inn out ref",
        f"Vpos vp ref {format_value(supply)}",
        f"Vneg ref vn {format_value(supply)}",
        f"XU {' '.join(node[r] for r in roles)} {model.subckt}",
        f".ends {sub}",
    ]
    return lines


# ---------------------------------------------------------------------------------------------------------
# the one walk of a one-port tree into circuit parts (node map of NICs and GICs)
@dataclass(frozen=True)
class CircuitPart:
    """One record of :func:`circuit_parts`.

    Attributes
    ----------
    kind : str
        ``"R"``, ``"L"``, ``"C"`` (an element), ``"OPAMP"`` (an op-amp, its model is the ``owner``'s ``A0``,
        ``GBW``), or ``"NIC"`` / ``"GIC"`` (the start of an active block: no element, its internal nodes).
    owner : OnePort
        The :class:`~shuntcircuit.circuits.oneport.Element` itself, or the NIC/GIC the part belongs to.
    role : str
        ``""`` for an element; in a NIC ``"begin"``, ``"opamp"``, ``"R1"``, ``"R2"``; in a GIC ``"begin"``,
        ``"R1"``, ``"R2"``, ``"R3"``, ``"C4"``, ``"R5"``, ``"opampA"``, ``"opampB"`` (chain of
        :mod:`shuntcircuit.circuits.gic`).
    nodes : tuple
        Element: ``(n1, n2)``; op-amp: ``(in+, in-, out, ref)``, the output voltage referenced to ``ref``;
        NIC start: ``(p, n, m, o)`` (port, reference, divider tap, op-amp output); GIC start:
        ``(a, b, n2, n3, n4, n5)``.
    value : float
        Element value in ohm, H or F (0 for op-amps and block starts).
    """

    kind: str
    owner: OnePort
    role: str
    nodes: tuple
    value: float = 0.0


def circuit_parts(tree: OnePort, a, b, node: Callable) -> Iterator[CircuitPart]:
    """Walk a one-port tree between nodes ``a`` and ``b``: its elements and op-amps, in netlist order.

    Series chains run from ``a`` to ``b`` in the order of their parts. A NIC (circuits/nic.py) gets the
    nodes ``m`` (divider tap) and ``o`` (op-amp output): op-amp ``(p, m)`` ("scs") or ``(m, p)`` ("ocs")
    as (+, -) inputs, output ``o`` referenced to ``n``; ``R1`` m-n, ``R2`` o-m, ``Zn`` from ``o`` to
    ``p``. A GIC (circuits/gic.py) gets ``n2 .. n5``: ``a -R- n2 -R- n3 -R- n4 -C- n5 -R- b``, op-amp A
    (+ n5, - n3, out n2), op-amp B (+ a, - n3, out n4), both referenced to ``b``.

    Parameters
    ----------
    tree : OnePort
        Element, Series, Parallel, NIC or GIC tree (values as they are, negative included).
    a, b : hashable
        The terminal nodes.
    node : callable
        ``node(label)`` returns a new node; ``label`` is the writer's name for it (``"<U>_m"``, ``"<U>_o"``,
        ``"<G>_2"`` ...) or None for a series junction. Node labels are only hints: a caller may number
        nodes instead.

    Yields
    ------
    CircuitPart
        In the order the netlist writer prints them.

    Raises
    ------
    TypeError
        For a node type that is none of the five.
    """
    if isinstance(tree, Element):
        yield CircuitPart(tree.kind, tree, "", (a, b), tree.value)
    elif isinstance(tree, Series):
        nodes = [a] + [node(None) for _ in tree.parts[:-1]] + [b]
        for part, n1, n2 in zip(tree.parts, nodes[:-1], nodes[1:], strict=True):
            yield from circuit_parts(part, n1, n2, node)
    elif isinstance(tree, Parallel):
        for part in tree.parts:
            yield from circuit_parts(part, a, b, node)
    elif isinstance(tree, NIC):
        u = tree.name
        m, o = node(f"{u}_m"), node(f"{u}_o")
        yield CircuitPart("NIC", tree, "begin", (a, b, m, o))
        ins = (m, a) if getattr(tree, "orientation", "scs") == "ocs" else (a, m)
        yield CircuitPart("OPAMP", tree, "opamp", (*ins, o, b))
        yield CircuitPart("R", tree, "R1", (m, b), tree.R1)
        yield CircuitPart("R", tree, "R2", (o, m), tree.R2)
        yield from circuit_parts(tree.Zn, o, a, node)
    elif isinstance(tree, GIC):
        g = tree.name
        n2, n3, n4, n5 = (node(f"{g}_{k}") for k in (2, 3, 4, 5))
        yield CircuitPart("GIC", tree, "begin", (a, b, n2, n3, n4, n5))
        for role, p_, q_ in (("R1", a, n2), ("R2", n2, n3), ("R3", n3, n4)):
            yield CircuitPart("R", tree, role, (p_, q_), tree.R)
        yield CircuitPart("C", tree, "C4", (n4, n5), tree.C)
        yield CircuitPart("R", tree, "R5", (n5, b), tree.R)
        yield CircuitPart("OPAMP", tree, "opampA", (n5, n3, n2, b))
        yield CircuitPart("OPAMP", tree, "opampB", (a, n3, n4, b))
    else:
        raise TypeError(f"cannot netlist a {type(tree).__name__}; expected Element, Series, Parallel, NIC or GIC")


# ---------------------------------------------------------------------------------------------------------
# the latch supervisor
SV_TRIP = 0.65
"""The supervisor's Schmitt trigger trips when its RC node passes this fraction of the detector's step."""
SV_RELEASE = 0.15
"""... and releases when the RC node falls below this fraction again."""


@dataclass(frozen=True)
class Supervisor:
    """A latch supervisor for the netlist for building: it resets the NICs after an op-amp sat at its rail.

    Window comparators flag any NIC op-amp output beyond ``+/- v_detect`` (against its reference); the flag
    charges an RC; a Schmitt trigger trips when the RC node passes :data:`SV_TRIP` of the flag, that is after
    ``t_detect`` on the rail, and releases when the node falls below :data:`SV_RELEASE` (at least
    ``t_reset`` after the outputs left the rails). While tripped, analog switches (``r_on`` each) hold every
    NIC in a state with negative feedback: a NIC with its port at the op-amp + input has the port tied to its
    reference through ``r_discharge`` (for the shunt's own NIC across the terminals, this discharges the patch);
    a NIC with its port at the - input has its reference impedance shorted through ``r_reference`` (its output
    then follows its port). Written as behavioural B sources (flag and trigger normalised to 1 V) and
    voltage-controlled conductances ``I = V x V(ctrl)^4/r_on`` (the fourth power: a trigger just below its
    threshold leaks 1e-3 of its swing, which as a 35 kohm switch found a half-on equilibrium in ngspice; a real
    switch is on or off), zero at rest: an open switch, no small-signal effect (the reader drops the
    supervisor: :func:`shuntcircuit.spice.reader.parse_netlist`).
    SI units (V, s, ohm).

    Attributes
    ----------
    v_detect : float
        Detection level of the window comparators, V (> 0; about 1 V inside the op-amp's swing).
    t_detect : float
        Time on a rail before the reset, s.
    r_on : float
        On-resistance of each switch, ohm (DG411/DG412 at +/-15 V: 35 ohm max).
    r_discharge, r_reference : float
        Series resistors of the port and reference switches, ohm (they limit the discharge currents). While
        tripped, an ``ocs`` NIC sees its port pulled towards its output through ``r_reference`` and towards
        ground through ``r_discharge`` (the shunt's DC path joins the two ports): it is in negative feedback only
        if ``(r_discharge + r_on) / (r_discharge + r_reference + 2 r_on)`` exceeds its ``R1 / (R1 + R2)``, else the
        reset itself holds it at a rail (0.76 against 0.66 on the benchmark; docs/hardware.md).
    """

    v_detect: float
    t_detect: float = 20e-3
    r_on: float = 35.0
    r_discharge: float = 3.3e3
    r_reference: float = 1e3
    c_timer: float = 1e-6

    def __post_init__(self):
        for name, unit in (("v_detect", "V"), ("t_detect", "s"), ("r_on", "ohm"), ("r_discharge", "ohm"),
                           ("r_reference", "ohm"), ("c_timer", "F")):  # fmt: skip
            object.__setattr__(self, name, v.positive(name, getattr(self, name), unit))

    @property
    def tau(self) -> float:
        """Time constant of the detection RC, s: the trigger trips ``t_detect`` after the flag rises."""
        return self.t_detect / math.log(1.0 / (1.0 - SV_TRIP))

    @property
    def r_timer(self) -> float:
        """Resistor of the detection RC, ohm."""
        return self.tau / self.c_timer

    @property
    def t_reset(self) -> float:
        """Shortest reset, s: the RC falling from :data:`SV_TRIP` to :data:`SV_RELEASE` with the flag off."""
        return self.tau * math.log(SV_TRIP / SV_RELEASE)


def _trigger_constants(w: float, trip: float = SV_TRIP, release: float = SV_RELEASE) -> tuple[float, float]:
    """Centre ``c`` and feedback ``h`` of the smooth trigger ``q = g(f - c + h q)``, ``g(x) = (1 + tanh(x/w))/2``,
    whose folds (where it jumps: ``h g'(x) = 1``, at ``x = -/+ x0``) lie at ``f = trip`` and ``release``."""

    def x0(h):
        return w * math.acosh(math.sqrt(h / (2 * w)))

    lo, hi = 2 * w * 1.0001, 10.0
    for _ in range(80):  # the fold gap h tanh(x0/w) - 2 x0 grows with h
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if mid * math.tanh(x0(mid) / w) - 2 * x0(mid) < trip - release else (lo, mid)
    h = 0.5 * (lo + hi)
    return trip + x0(h) + h * 0.5 * (1 - math.tanh(x0(h) / w)), h


def _largest_output(nics: list[tuple]) -> str:
    """The B-source expression of the largest ``abs(V(output, ref))`` of the NICs (nested ``max``)."""
    flags = [f"abs(V({o},{r}))" for _, _, _, o, r in nics]
    arg = flags[-1]
    for f_ in reversed(flags[:-1]):
        arg = f"max({f_},{arg})"
    return arg


def _supervisor_lines(em, sup: Supervisor, nics: list[tuple]) -> list[str]:
    """Cards of the supervisor inside the shunt subcircuit; ``nics``: (name, orientation, port, output, ref)."""
    fv = format_value
    arg = _largest_output(nics)
    det, rc, st, q = (em.node(x) for x in ("SV_det", "SV_f", "SV_st", "SV_q"))
    w_det, w_st = 0.2, 0.04  # smooth steps (V): ngspice keeps its time step, a real comparator is sharper
    c, h = _trigger_constants(w_st)
    out = [
        f"* latch supervisor: window comparators |V(out,ref)| > {fv(sup.v_detect)} V on every NIC op-amp, "
        f"for {fv(sup.t_detect)} s (RC {fv(sup.r_timer)} ohm, {fv(sup.c_timer)} F, Schmitt trigger at "
        f"{SV_TRIP:g}/{SV_RELEASE:g}), then analog switches ({fv(sup.r_on)} ohm) hold the NICs for >= "
        f"{fv(sup.t_reset)} s; behavioural, open at rest",
        f"{em.inst('BSV_det', 'supervisor')} {det} b V = 0.5*(1+tanh(({arg}-{fv(sup.v_detect)})/{w_det:g}))",
        f"{em.inst('RSV_t', 'supervisor')} {det} {rc} {fv(sup.r_timer)}",
        f"{em.inst('CSV_t', 'supervisor')} {rc} b {fv(sup.c_timer)}",
        f"{em.inst('BSV_st', 'supervisor')} {st} b V = 0.5*(1+tanh((V({rc},b)-{c:.6g}+{h:.6g}*V({q},b))/{w_st:g}))",
        f"{em.inst('RSV_q', 'supervisor')} {st} {q} 1k",
        f"{em.inst('CSV_q', 'supervisor')} {q} b 10n",
    ]
    for u, orient, port, o, ref in nics:
        x = em.node(f"SV_{u}")
        if orient == "ocs":  # port at the - input: short the reference impedance, the output follows the port
            p, n, r = o, port, sup.r_reference
        else:  # port at the + input: tie it to the reference
            p, n, r = port, ref, sup.r_discharge
        out += [
            f"{em.inst(f'BSV_{u}', 'supervisor')} {p} {x} I = V({p},{x})*pow(V({q},b),4)/{fv(sup.r_on)}",
            f"{em.inst(f'RSV_{u}', 'supervisor')} {x} {n} {fv(r)}",
        ]
    return out


# ---------------------------------------------------------------------------------------------------------
# the fail-safe: growth detected, the shunt latched into a passive state
FS_TRIP = 0.1
"""The fail-safe's trigger trips when its RC node passes this fraction of the detector's 1 V flag."""
FS_RELEASE = 0.05
"""... and would release below this fraction; once tripped the latch resistor holds the node at
``1 / (1 + FS_LATCH)`` (0.25), far above it: latched until the shunt's supply is cycled (or a reset button)."""
FS_LATCH = 3.0
"""Latch resistor of the fail-safe's RC node (to the trigger's output) in units of the timer resistor: before a
trip the node settles at ``FS_LATCH / (1 + FS_LATCH)`` = 3/4 of the flag's duty, after it at 1/4 with no flag."""


@dataclass(frozen=True)
class FailSafe:
    """A fail-safe for a shunt that may be unstable (e.g. a scheduled trim state off by one): it detects growth
    and latches the shunt into a passive state until reset.

    Detection: window comparators flag any NIC op-amp output beyond ``+/- v_threshold`` (against its reference,
    the same outputs as :class:`Supervisor`'s, but a lower level: well above the swing at the stated vibration
    level, below the rails). The flag (1 V) charges an RC through ``r_timer``; a latch resistor
    ``FS_LATCH r_timer`` from the trigger's output to the RC node makes it a set-reset latch. Before a trip the
    node settles at 3/4 of the flag's duty cycle ``d`` (the fraction of time some output is beyond the threshold),
    with time constant ``tau = 3/4 r_timer c_timer``; the Schmitt trigger trips at :data:`FS_TRIP` (0.1): after
    ``t_hold`` with the flag on throughout, later for a duty ``d`` below 1, never for ``d`` below
    ``FS_TRIP (1 + FS_LATCH) / FS_LATCH`` = 0.133 (the time average: ngspice's unequal steps crowd the flag's
    edges). A sinusoid of amplitude ``A`` has ``d = 1 - (2/pi) asin(v_threshold / A)``: it trips from ``A = 1.022
    v_threshold``. A single burst of the flag shorter than ``t_hold`` does not trip it (a hot plug: the outputs on
    the rails for about 20 ms until :class:`Supervisor` resets them).

    Safe state (latched, switches of ``r_on`` each, closed only while tripped): every NIC's op-amp holds its
    output at its reference in negative feedback, so that no NIC converts anything. A NIC with its port at the +
    input (``scs``) has that input's pin (behind the :class:`InputClamp` resistor, which the fail-safe needs) tied
    to the reference: a non-inverting amplifier of 0 V, and its reference impedance ``Zn`` is a passive ``Zn`` from
    the port to (AC) ground, in parallel with the clamp resistor. A NIC with its port at the - input (``ocs``) has
    ``R1`` and ``Zn`` shorted: a follower of its reference that holds its port there (a short, of impedance
    ``(r_on + r_out) / (1 + A(s))``, an R || L). And ``r_safe`` is switched across the terminals. What remains is
    the shunt's positive R, L, C with each NIC replaced by its ``Zn`` to ground or a short: a passive one-port, so
    patch, plate and shunt are stable. (A unity follower with ``Zn`` from its output back to the port would not do:
    it bootstraps ``Zn`` into ``Zn (1 + A(s))``, a negative resistance ``-omega_t / (omega^2 C)`` at high
    frequency.) Written as the supervisor's behavioural forms
    (smooth flag and trigger, switches ``I = V x V(ctrl)^4 / r_on``), open at rest: no small-signal effect, dropped
    by the reader like the supervisor (:func:`shuntcircuit.spice.reader.parse_netlist`). SI units (V, s, ohm, F).

    Attributes
    ----------
    v_threshold : float
        Detection level of the window comparators, V (>= 2.8 V: the flag's level/width of 14 keeps it below
        1e-12 at rest).
    t_hold : float
        Time the flag must be on without a break before the trip, s.
    r_safe : float
        Resistor across the terminals in the safe state, ohm.
    r_on : float
        On-resistance of each switch, ohm (DG412 at +/-15 V: 35 ohm max).
    c_timer : float
        Capacitor of the detection RC, F (10 uF keeps the RC resistors below 0.3 Mohm at 0.1 s, so that a
        bipolar comparator's 25 nA bias moves the 0.1 V trip level by less than 3 %).
    """

    v_threshold: float
    t_hold: float = 0.1
    r_safe: float = 10e3
    r_on: float = 35.0
    c_timer: float = 10e-6

    def __post_init__(self):
        for name, unit in (("v_threshold", "V"), ("t_hold", "s"), ("r_safe", "ohm"), ("r_on", "ohm"),
                           ("c_timer", "F")):  # fmt: skip
            object.__setattr__(self, name, v.positive(name, getattr(self, name), unit))
        if self.v_threshold < 2.8:
            raise ValueError(
                f"v_threshold must be >= 2.8 V (the flag's smooth step of 0.2 V must be off at rest); "
                f"got {self.v_threshold!r} V"
            )

    @property
    def hold_fraction(self) -> float:
        """Level the RC node settles at per unit of the flag's duty before a trip: ``FS_LATCH / (1 + FS_LATCH)``."""
        return FS_LATCH / (1.0 + FS_LATCH)

    @property
    def tau(self) -> float:
        """Time constant of the detection RC before a trip, s (``t_hold = tau ln(k / (k - FS_TRIP))``, k = 3/4)."""
        k = self.hold_fraction
        return self.t_hold / math.log(k / (k - FS_TRIP))

    @property
    def r_timer(self) -> float:
        """Resistor from the flag to the RC node, ohm."""
        return self.tau / (self.hold_fraction * self.c_timer)

    @property
    def r_latch(self) -> float:
        """Resistor from the trigger's output to the RC node, ohm (``FS_LATCH r_timer``)."""
        return FS_LATCH * self.r_timer

    @property
    def min_duty(self) -> float:
        """Smallest duty cycle of the flag that trips the fail-safe (held long enough): ``FS_TRIP / hold_fraction``."""
        return FS_TRIP / self.hold_fraction

    @property
    def min_amplitude(self) -> float:
        """Smallest amplitude of a steady sinusoid at an op-amp output that trips it, V:
        ``v_threshold / sin(pi/2 (1 - min_duty))``."""
        return self.v_threshold / math.sin(0.5 * math.pi * (1.0 - self.min_duty))


def _failsafe_lines(em, fs: FailSafe, nics: list[tuple]) -> list[str]:
    """Cards of the fail-safe inside the shunt subcircuit; ``nics``: (name, orientation, port, output, ref)."""
    fv = format_value
    arg = _largest_output(nics)
    det, rc, st, q = (em.node(x) for x in ("SV_FSdet", "SV_FSf", "SV_FSst", "SV_FSq"))
    w_det, w_st = 0.2, 0.005  # a trigger at 0.1 needs the narrower step to be off at rest (level/width >= 14)
    c, h = _trigger_constants(w_st, FS_TRIP, FS_RELEASE)
    inst = em.inst
    out = [
        f"* fail-safe: window comparators |V(out,ref)| > {fv(fs.v_threshold)} V on every NIC op-amp; RC "
        f"{fv(fs.r_timer)} ohm, {fv(fs.c_timer)} F with a {fv(fs.r_latch)} ohm latch from the trigger (trips at "
        f"{FS_TRIP:g}: after {fv(fs.t_hold)} s on the threshold, or a duty above {fs.min_duty:.3g}); latched: every "
        f"NIC output held at its ref (scs: + pin to ref; ocs: R1 and Zn shorted) and {fv(fs.r_safe)} ohm across a-b",
        f"{inst('BSV_FSdet', 'fail-safe')} {det} b V = 0.5*(1+tanh(({arg}-{fv(fs.v_threshold)})/{w_det:g}))",
        f"{inst('RSV_FSt', 'fail-safe')} {det} {rc} {fv(fs.r_timer)}",
        f"{inst('CSV_FSt', 'fail-safe')} {rc} b {fv(fs.c_timer)}",
        f"{inst('BSV_FSst', 'fail-safe')} {st} b V = 0.5*(1+tanh((V({rc},b)-{c:.6g}+{h:.6g}*V({q},b))/{w_st:g}))",
        f"{inst('RSV_FSq', 'fail-safe')} {st} {q} 1k",
        f"{inst('CSV_FSq', 'fail-safe')} {q} b 10n",
        f"{inst('RSV_FSl', 'fail-safe')} {q} {rc} {fv(fs.r_latch)}",
    ]

    def switch(tag, p, n, r):
        x = em.node(f"SV_FS{tag}")
        return [
            f"{inst(f'BSV_FS{tag}', 'fail-safe')} {p} {x} I = V({p},{x})*pow(V({q},b),4)/{fv(fs.r_on)}",
            f"{inst(f'RSV_FS{tag}', 'fail-safe')} {x} {n} {fv(r)}",
        ]

    for u, orient, port, o, ref in nics:
        if orient == "ocs":  # a follower of its reference: + input (tap) to ref, output to the port (- input)
            out += switch(f"{u}m", em.taps[u], ref, 1.0) + switch(f"{u}z", o, port, 1.0)
        else:  # + input pin (behind the clamp's resistor) to ref: the output held at ref, Zn from the port to it
            out += switch(u, em.pins[u], ref, 1.0)
    out += switch("a", "a", "b", fs.r_safe)
    return out


# ---------------------------------------------------------------------------------------------------------
# op-amp input protection: a series resistor and clamps at the port-side input of every NIC op-amp
@dataclass(frozen=True)
class InputClamp:
    """Protection of the op-amp input that sees the patch (the port-side input of every NIC): a series resistor
    ``r_series`` from the port to the pin and a Schottky pair (e.g. BAT54S) from the pin to the supplies.

    In the netlist the pin node ``<U>_ip`` carries the op-amp input; the clamp is a behavioural soft limit (the
    form of the macro-model's rail clamp, :func:`macromodel_subckt`) of conductance ``1 / r_diode`` outside
    ``ref +/- (supply + v_knee)`` with a knee of width ``v_width``: at rest it conducts ~e^(-supply/v_width)
    (nothing), so the small-signal circuit is the unprotected one (the series resistor carries only the input
    bias current). A charge of ``V`` volts on the patch drives at most ``(V - supply) / r_series`` into the
    clamp. SI units (ohm, V).

    Attributes
    ----------
    supply : float
        The op-amps' symmetric supply, V (the clamps go to the supply pins).
    r_series : float
        Series resistor, ohm.
    v_knee : float
        Clamp conduction beyond the supply, V (a BAT54 at 0.1-1 mA: 0.15-0.25 V; the soft knee conducts
        ``v_width ln 2 / r_diode`` = 1.7 mA at ``supply + v_knee``).
    r_diode : float
        Clamp conductance's inverse beyond the knee, ohm (BAT54: about 20 ohm at a few mA).
    v_width : float
        Width of the knee, V (a sharper one costs ngspice its initial timepoint at a 100 V plug).
    """

    supply: float
    r_series: float = 22e3
    v_knee: float = 0.1
    r_diode: float = 20.0
    v_width: float = 0.05

    def __post_init__(self):
        for name, unit in (("supply", "V"), ("r_series", "ohm"), ("v_knee", "V"), ("r_diode", "ohm"),
                           ("v_width", "V")):  # fmt: skip
            object.__setattr__(self, name, v.positive(name, getattr(self, name), unit))

    @property
    def v_clamp(self) -> float:
        """Where the clamp starts to conduct, V against the reference (``supply + v_knee``)."""
        return self.supply + self.v_knee


def _clamp_lines(em, cl: InputClamp, u: str, port: str, pin: str, ref: str) -> list[str]:
    """The series resistor and the clamp of NIC ``u``'s port-side op-amp input (``pin``)."""
    hi, w, g = cl.v_clamp, cl.v_width, 1.0 / cl.r_diode
    up = f"(V({pin},{ref})-({hi!r}))/{w!r}"
    dn = f"((-{hi!r})-V({pin},{ref}))/{w!r}"

    def softplus(x):
        return f"(max({x},0)+ln(1+exp(-abs({x}))))"

    return [
        f"{em.inst(f'RIN_{u}', f'NIC {u!r} input resistor')} {port} {pin} {format_value(cl.r_series)}",
        f"{em.inst(f'BIN_{u}', f'NIC {u!r} input clamp')} {pin} {ref} I = {g!r}*{w!r}*({softplus(up)}-{softplus(dn)})",
    ]


# ---------------------------------------------------------------------------------------------------------
# the writer
class _Emitter:
    def __init__(self, name):
        self.lines: list[str] = []
        self.insts: dict[str, str] = {}  # lower-case instance name -> origin
        self.nodes = {"a", "b", "0", "gnd"}
        self.counter = 0
        self.name = name
        self.nics: list[tuple] = []  # (name, orientation, port, output, ref) of every NIC op-amp
        self.taps: dict[str, str] = {}  # NIC name -> its divider tap (the op-amp input that is not the port)
        self.clamp: InputClamp | None = None  # input protection of the port-side op-amp inputs
        self.pins: dict[str, str] = {}  # NIC name -> its port-side op-amp input pin (behind the clamp's resistor)

    def inst(self, inst: str, origin: str) -> str:
        key = inst.lower()  # ngspice is case-insensitive
        if key in self.insts:
            raise ValueError(
                f"SPICE instance name {inst!r} ({origin}) clashes with {self.insts[key]}; "
                f"element and NIC names must be unique (case-insensitive)"
            )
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

    def emit(self, tree, a, b, opamps):
        for part in circuit_parts(tree, a, b, self.node):
            self.lines.extend(self.card(part, opamps))

    def card(self, part: CircuitPart, opamps) -> list[str]:
        node = part.owner
        if isinstance(node, Element):
            nm = node.name
            inst = nm if nm[0].upper() == node.kind else f"{node.kind}{nm}"
            self.inst(inst, f"element {nm!r}")
            return [f"{inst} {part.nodes[0]} {part.nodes[1]} {format_value(node.value, nm)}"]
        if isinstance(node, NIC):
            u = node.name
            if part.role == "begin":
                a, b, m, o = part.nodes
                out = [
                    f"* NIC {u}: Z({a},{b}) = -Z({o},{a}) R1/R2, R1 = {format_value(node.R1)} ohm, "
                    f"R2 = {format_value(node.R2)} ohm"
                ]
                if getattr(node, "orientation", "scs") == "ocs":
                    out.append(
                        f"* NIC {u} orientation ocs (open-circuit stable): port {a} at the op-amp - input, "
                        f"divider tap {m} at the + input"
                    )
                return out
            if part.role == "opamp":
                inp, inn, o, b = part.nodes
                orient = getattr(node, "orientation", "scs")
                port = inn if orient == "ocs" else inp
                self.nics.append((u, orient, port, o, b))
                self.taps[u] = inp if orient == "ocs" else inn
                if self.clamp is None:
                    return [f"{self.inst('X' + u, f'NIC {u!r}')} {inp} {inn} {o} {b} {opamps[u]}"]
                pin = self.node(f"{u}_ip")
                self.pins[u] = pin
                pins = (inp, pin) if orient == "ocs" else (pin, inn)
                return [
                    f"{self.inst('X' + u, f'NIC {u!r}')} {pins[0]} {pins[1]} {o} {b} {opamps[u]}",
                    *_clamp_lines(self, self.clamp, u, port, pin, b),
                ]
            n1, n2 = part.nodes
            return [
                f"{self.inst(f'{part.role}_{u}', f'NIC {u!r} {part.role}')} {n1} {n2} "
                f"{format_value(part.value, part.role)}"
            ]
        # GIC: Antoniou chain, node numbering of shuntcircuit.circuits.gic
        g = node.name
        if part.role == "begin":
            b = part.nodes[1]
            return [
                f"* GIC {g}: Z({part.nodes[0]},{b}) = s L, L = {format_value(node.L)} H, "
                f"R = {format_value(node.R, 'R')} ohm, C = L/R^2 = {format_value(node.C, 'C')} F; "
                f"op-amp outputs referenced to {b}"
            ]
        if part.kind == "OPAMP":
            side = part.role[-1]
            return [f"{self.inst(f'X{g}{side}', f'GIC {g!r} op-amp {side}')} {' '.join(part.nodes)} {opamps[g]}"]
        n1, n2 = part.nodes
        return [f"{self.inst(f'{part.role}_{g}', f'GIC {g!r}')} {n1} {n2} {format_value(part.value, part.role[0])}"]


def netlist_text(
    oneport: OnePort,
    name: str,
    form: str = "nic",
    opamp: str = "ideal",
    *,
    R1: float = 10e3,
    R2: float = 10e3,
    A0: float | None = None,
    GBW: float | None = None,
    rails: tuple[float, float] | None = None,
    ilim: float | None = None,
    rout: float = 1.0,
    ideal_gain: float = IDEAL_GAIN,
    generator: str | None = None,
    note: str | None = None,
    check: str | None = None,
    part=None,
    supply: float | None = None,
    dc_errors: bool = True,
    vendor_pins=None,
    supervisor: Supervisor | None = None,
    failsafe: FailSafe | None = None,
    input_clamp: InputClamp | None = None,
) -> str:
    """SPICE text of ``.subckt SHUNT_<name> a b`` realising ``oneport`` (deterministic: same input, same bytes).

    Parameters
    ----------
    oneport : OnePort
        The circuit (R, L, C, Series, Parallel, NIC, GIC); values SI (ohm, H, F).
    name : str
        Safe identifier; the subcircuit is ``SHUNT_<name>``.
    form : {'nic', 'passive', 'tree'}
        ``nic``: positive elements and op-amps only; ``passive``: negative elements written directly, NICs
        and GICs replaced by their ideal equivalents; ``tree``: the tree as given (module docstring).
    opamp : {'ideal', 'single-pole', 'own', 'catalogue', 'vendor'}
        Op-amp model of every NIC/GIC in the ``nic`` and ``tree`` forms (see the module docstring); it
        decides, so ``'ideal'`` ignores any A0/GBW set on the NICs and ``'own'`` uses each one's.
        ``'catalogue'``: the macro-model of ``part`` (:func:`macromodel_subckt`); ``'vendor'``: a vendor
        subcircuit ``part`` wrapped with supplies (:func:`vendor_wrapper_subckt`). ``passive`` accepts only
        ``'ideal'`` (no op-amps).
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
    check : str, optional
        One line saying how to check the file (a ``* check:`` header line), e.g. the ``shuntcircuit
        stability`` command with the patch capacitance it was designed for.
    rout : float
        Output resistance of the current limiter, ohm (> 0).
    part : OpAmp, str or VendorOpAmp, optional
        With ``opamp='catalogue'``: an :class:`~shuntcircuit.circuits.opamps.OpAmp` record or a catalogue
        part number; with ``opamp='vendor'``: a :class:`~shuntcircuit.spice.reader.VendorOpAmp` (the vendor
        library is not embedded: include it before the netlist).
    supply : float, optional
        Symmetric supply of the catalogue or vendor op-amps, V (catalogue default: the part's nominal one;
        required for ``'vendor'``).
    dc_errors : bool
        ``'catalogue'`` only: include input offset and bias currents (default True).
    vendor_pins : sequence of str, optional
        ``'vendor'`` only: the role of each vendor pin (see :func:`vendor_wrapper_subckt`).
    supervisor : Supervisor, optional
        ``'catalogue'``/``'vendor'`` only, with at least one NIC: the latch supervisor written into the shunt
        subcircuit (:class:`Supervisor`).
    failsafe : FailSafe, optional
        ``'catalogue'``/``'vendor'`` only, with NICs and no GIC: the fail-safe written into the shunt subcircuit
        (:class:`FailSafe`: growth detected, the shunt latched passive).
    input_clamp : InputClamp, optional
        ``'catalogue'``/``'vendor'`` only: a series resistor and clamps at the port-side input of every NIC
        op-amp (:class:`InputClamp`).

    Returns
    -------
    str
        The netlist, lines ending with ``\\n``, no ``.end`` (it is meant to be ``.include``-d).

    Raises
    ------
    TypeError
        ``oneport`` is not a OnePort, a numeric option is not a real number, or ``generator``/``note`` is not
        a string.
    ValueError
        An unsafe or reserved name (netlist, element, NIC/GIC), duplicate NIC/GIC names, an unknown ``form``
        or ``opamp``, a non-positive or non-finite ``R1``, ``R2``, ``A0``, ``GBW``, ``ideal_gain``, ``ilim``
        or ``rout``, bad ``rails``, rails or ``ilim`` without ``opamp='single-pole'``, ``form='passive'``
        with op-amps, ``'single-pole'`` without ``A0``/``GBW``, a negative element left after realisation,
        or a comment line that is not one line of printable ASCII; ``'catalogue'``/``'vendor'`` without
        ``part`` or with ``A0``/``GBW``, ``part``/``supply``/``dc_errors``/``vendor_pins`` with another model,
        a supply outside the part's range.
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
            raise ValueError(f"rails must satisfy vneg < 0 < vpos (V, relative to the op-amp ref pin); got {rails!r}")
        rails = (lo, hi)
    if ilim is not None:
        ilim = v.positive("ilim", ilim, "A")
    if (rails is not None or ilim is not None) and opamp != "single-pole":
        raise ValueError(
            "rails and ilim need opamp='single-pole' (a saturating ideal op-amp has no finite "
            f"transient); got opamp={opamp!r}"
        )
    part, supply = _check_part_options(opamp, part, supply, dc_errors, vendor_pins, A0, GBW)
    if supervisor is not None:
        if not isinstance(supervisor, Supervisor):
            raise TypeError(f"supervisor must be a Supervisor; got {type(supervisor).__name__}")
        if opamp not in ("catalogue", "vendor"):
            raise ValueError(f"supervisor needs op-amps with rails (opamp 'catalogue' or 'vendor'); got {opamp!r}")
    for what, obj, kind in (("failsafe", failsafe, FailSafe), ("input_clamp", input_clamp, InputClamp)):
        if obj is not None:
            if not isinstance(obj, kind):
                raise TypeError(f"{what} must be a {kind.__name__}; got {type(obj).__name__}")
            if opamp not in ("catalogue", "vendor"):
                raise ValueError(f"{what} needs op-amps with rails (opamp 'catalogue' or 'vendor'); got {opamp!r}")
    if generator is not None:
        check_comment(generator, "generator")
    if note is not None:
        check_comment(note, "note")
    if check is not None:
        check_comment(check, "check")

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
    elif form == "tree":
        tree = source
    else:
        own_model = opamp in ("single-pole", "own")
        tree = realised(source, R1=R1, R2=R2, A0=A0 if own_model else None, GBW=GBW if own_model else None)
        tree = tree.named()
    if form != "passive":
        from shuntcircuit.circuits.realise import floating_nics

        gics = {g.name for g in _actives(tree) if isinstance(g, GIC)}
        floating = [n for n in floating_nics(tree) if n in gics]
        if floating:
            # the Antoniou GIC is a grounded inductor: its op-amps are referenced to its terminal b; floating
            # (op-amps on a node that moves) it is another circuit, with a right-half-plane pole on real op-amps
            raise ValueError(
                f"GIC {', '.join(map(repr, floating))} is not grounded (not at terminal b): a floating synthetic "
                "inductor is not implemented or verified; put the GIC last in its series chain (at terminal b), "
                "or use a passive inductor"
            )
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
        if opamp == "catalogue":
            params = ("catalogue", part, supply, dc_errors)
        elif opamp == "vendor":
            params = ("vendor", part, supply, None if vendor_pins is None else tuple(vendor_pins))
        else:
            params = _opamp_params(opamp, act, A0, GBW, rails, ilim, rout, ideal_gain)
        if params not in models:
            models[params] = f"{sub}_OA{len(models) + 1}"
        opamps[act.name] = models[params]

    em = _Emitter(name)
    em.clamp = input_clamp
    em.emit(tree, "a", "b", opamps)
    if supervisor is not None:
        if not em.nics:
            raise ValueError("supervisor: the circuit has no NIC to supervise")
        em.lines += _supervisor_lines(em, supervisor, em.nics)
    if failsafe is not None:
        if not em.nics:
            raise ValueError("failsafe: the circuit has no NIC")
        gics = [x.name for x in actives if isinstance(x, GIC)]
        if gics:
            raise ValueError(f"failsafe: GIC {', '.join(gics)} has no passive state here; only NICs are made passive")
        if input_clamp is None:
            raise ValueError("failsafe needs input_clamp: its safe state grounds the op-amp pin behind the resistor")
        em.lines += _failsafe_lines(em, failsafe, em.nics)

    hdr = [
        f"* {sub}: two-terminal shunt subcircuit (terminals a, b) for ngspice",
        f"* generated by shuntcircuit {__version__} (shuntcircuit.spice.writer.netlist_text); do not edit by hand",
    ]
    if generator:
        hdr.append(f"* command: {generator}")
    if note:
        hdr.append(f"* note: {note}")
    if check:
        hdr.append(f"* check: {check}")
    hdr.append(f"* circuit: {structure(source)}")
    if source.elements():
        hdr.append(
            "* element values (SI: ohm, H, F): "
            + ", ".join(f"{e.name} = {format_value(e.value)}" for e in _unique(source.elements()))
        )
    if form == "passive":
        hdr.append("* form: passive (negative R/L/C written directly; for comparison, not buildable)")
    elif form == "tree":
        hdr.append(
            "* form: tree (the circuit as given: R/L/C with their values, negative ones included, and "
            "op-amp circuits; for simulation, not necessarily buildable)"
        )
        if actives:
            hdr.append(
                f"* op-amp model: {opamp}"
                + (f" (VCVS gain {format_value(ideal_gain)})" if opamp == "ideal" else "")
                + (" (each NIC/GIC's own A0, GBW)" if opamp == "own" else "")
            )
            hdr += _part_header(opamp, part, supply, dc_errors)
    else:
        n_nic = sum(isinstance(x, NIC) for x in actives)
        n_gic = len(actives) - n_nic
        what = ([f"{n_nic} NIC(s), Z_in = -Zn R1/R2 each"] if n_nic else []) + (
            [f"{n_gic} GIC synthetic inductor(s), Z_in = s L each"] if n_gic else []
        )
        hdr.append("* form: nic (positive R, L, C" + (" and op-amps: " + "; ".join(what) if what else "") + ")")
        if actives:
            hdr.append(
                f"* op-amp model: {opamp}"
                + (f" (VCVS gain {format_value(ideal_gain)})" if opamp == "ideal" else "")
                + (" (each NIC/GIC's own A0, GBW)" if opamp == "own" else "")
            )
            hdr += _part_header(opamp, part, supply, dc_errors)
    hdr.append(
        "* series chains run from terminal a to terminal b; NIC op-amp outputs are referenced to their n terminal"
    )
    ocs = [x.name for x in actives if isinstance(x, NIC) and getattr(x, "orientation", "scs") == "ocs"]
    if ocs:
        hdr.append(
            "* NIC orientation: scs = port at the op-amp + input (short-circuit stable, Fig. 12); ocs = port at "
            "the - input, R2/R1 divider on the + input (open-circuit stable); ocs: " + ", ".join(ocs)
        )
    hdr.append(f"* usage: .include this file, then  X1 <node_a> <node_b> {sub}")
    if any(params[0] == "ideal" for params in models):
        hdr.append("* accuracy: add '.options pivrel=1' to the deck (default pivoting loses ~1e3*gain*eps in AC)")
    body = []
    for params, osub in models.items():
        body += opamp_subckt(osub, params)
        body.append("")
    body += [f".subckt {sub} a b", *em.lines, f".ends {sub}"]
    return "\n".join(hdr + [""] + body) + "\n"


def _check_part_options(opamp, part, supply, dc_errors, vendor_pins, A0, GBW):
    """Validate the catalogue/vendor options; return ``(part, supply)`` resolved (None, None otherwise)."""
    if not isinstance(dc_errors, bool):
        raise TypeError(f"dc_errors must be True or False; got {dc_errors!r}")
    if opamp not in ("catalogue", "vendor"):
        given = [n for n, x in (("part", part), ("supply", supply), ("vendor_pins", vendor_pins)) if x is not None]
        if not dc_errors:
            given.append("dc_errors")
        if given:
            raise ValueError(
                f"{', '.join(given)} need opamp='catalogue' or opamp='vendor' (a real op-amp); got opamp={opamp!r}"
            )
        return None, None
    if part is None:
        raise ValueError(f"opamp={opamp!r} needs part= (a catalogue part or a vendor model); got part=None")
    if A0 is not None or GBW is not None:
        raise ValueError(f"A0 and GBW come from the part with opamp={opamp!r}; got A0={A0!r}, GBW={GBW!r}")
    if opamp == "catalogue":
        if vendor_pins is not None:
            raise ValueError(f"vendor_pins needs opamp='vendor'; got vendor_pins={vendor_pins!r}")
        part = resolve_part(part)
        return part, part.supply if supply is None else part.check_supply(supply)
    if not isinstance(part, VendorOpAmp):
        raise TypeError(
            f"opamp='vendor' needs part= a VendorOpAmp (spice.reader.read_opamp_library); got {type(part).__name__}"
        )
    if not dc_errors:
        raise ValueError("dc_errors=False needs opamp='catalogue' (a vendor model keeps its own DC errors)")
    if supply is None:
        raise ValueError("opamp='vendor' needs supply= (the symmetric supply in V); got supply=None")
    supply = v.positive("supply", supply, "V")
    vendor_wrapper_subckt("CHECK", part, supply, vendor_pins)  # pin roles checked once, here
    return part, supply


def _part_header(opamp, part, supply, dc_errors) -> list[str]:
    if opamp == "catalogue":
        return [
            check_comment(
                f"* op-amp part: {part.name} at +/-{format_value(supply)} V (output rails +/-"
                f"{format_value(part.swing_at(supply))} V relative to ref, current limit "
                f"{format_value(part.i_limit)} A, r_out {format_value(part.r_out)} ohm; DC errors "
                + ("included" if dc_errors else "left out")
                + ")"
            ),
            check_comment(f"* op-amp datasheet: {part.datasheet}"),
        ]
    if opamp == "vendor":
        return [
            check_comment(
                f"* op-amp part: vendor subcircuit {part.subckt} (pins {' '.join(part.pins)}) with supplies "
                f"+/-{format_value(supply)} V relative to ref; include its library before this file"
            )
        ]
    return []


def _unique(elements):
    out, seen = [], set()
    for e in elements:
        if e.name not in seen:
            seen.add(e.name)
            out.append(e)
    return out


def write_netlist(oneport: OnePort, path, name: str, form: str = "nic", opamp: str = "ideal", **kwargs) -> Path:
    """Write :func:`netlist_text` to ``path`` atomically and return the path.

    Parameters
    ----------
    oneport : OnePort
        The circuit (values SI: ohm, H, F).
    path : path-like
        Destination file; missing parent directories are created.
    name : str
        Safe identifier; the subcircuit is ``SHUNT_<name>``.
    form : {'nic', 'passive', 'tree'}
        See :func:`netlist_text`.
    opamp : {'ideal', 'single-pole', 'own', 'catalogue', 'vendor'}
        See :func:`netlist_text`.
    **kwargs
        The keyword options of :func:`netlist_text` (``R1``, ``R2``, ``A0``, ``GBW``, ``rails``, ``ilim``,
        ``rout``, ``ideal_gain``, ``generator``, ``note``, ``check``, ``part``, ``supply``, ``dc_errors``,
        ``vendor_pins``).

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    TypeError, ValueError
        As :func:`netlist_text` (nothing is written).
    OSError
        The file cannot be written.
    """
    return write_text_atomic(path, netlist_text(oneport, name, form=form, opamp=opamp, **kwargs))


# ---------------------------------------------------------------------------------------------------------
# testbench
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

    Parameters
    ----------
    netlist_path : path-like
        The netlist file to ``.include`` (its absolute path is written, quoted).
    subckt : str
        Name of the two-terminal subcircuit to test.
    r_leak : float
        DC leak from ``a`` to ground, ohm (> 0).
    title : str, optional
        Title line (one line of printable ASCII).

    Returns
    -------
    str
        The deck, ending with ``.end``.

    Raises
    ------
    TypeError
        ``r_leak`` is not a real number or ``title`` not a string.
    ValueError
        An unsafe or reserved ``subckt``, ``r_leak`` not finite and > 0, a path with quotes, tabs or
        newlines, or a bad title.
    """
    check_identifier(subckt, "subckt")
    r_leak = v.positive("r_leak", r_leak, "ohm")
    inc = _check_path_for_deck(netlist_path)
    title = check_comment(title or f"shuntcircuit AC impedance testbench for {subckt}", "title")
    return (
        "\n".join(
            [
                title,
                f'.include "{inc}"',
                f"X1 a 0 {subckt}",
                f"Rleak a 0 {format_value(r_leak)}",
                "I1 0 a DC 0 AC 1",
                ".options noopac pivrel=1",
                ".end",
            ]
        )
        + "\n"
    )


def regenerated_subckt(cards, name: str = "DUT") -> str:
    """Sanitised SPICE text ``.subckt SHUNT_<name> a b`` of a flat network read back by the reader.

    ``cards`` are :class:`shuntcircuit.spice.reader.Card` records of :func:`~shuntcircuit.spice.reader.flatten`
    (R, L, C, V, I, E, G; B sources already linearised to E/G). Instance and node names are ours and the
    numbers are written with ``repr``: no text of the user's file passes through. V sources become 0 V
    shorts, I sources (opens for small signals) are left out.

    Parameters
    ----------
    cards : sequence of Card
        The flat network between the nodes ``a`` and ``b``; values in ohm, H, F, V/V (E) or S (G).
    name : str
        Safe identifier; the subcircuit is ``SHUNT_<name>``.

    Returns
    -------
    str
        The subcircuit text, lines ending with ``\\n``.

    Raises
    ------
    ValueError
        ``name`` is unsafe or reserved.
    """
    check_identifier(name, "subcircuit name")
    nodes = {"a": "a", "b": "b"}

    def nd(n):
        if n not in nodes:
            nodes[n] = f"n{len(nodes) - 1}"
        return nodes[n]

    lines = [f".subckt SHUNT_{name} a b"]
    for i, c in enumerate(cards, start=1):
        if c.kind in "RLC":
            lines.append(f"{c.kind}{i} {nd(c.nodes[0])} {nd(c.nodes[1])} {float(c.value)!r}")
        elif c.kind == "V":
            lines.append(f"V{i} {nd(c.nodes[0])} {nd(c.nodes[1])} 0")
        elif c.kind in "EG":
            lines.append(
                f"{c.kind}{i} {nd(c.nodes[0])} {nd(c.nodes[1])} {nd(c.extra[0])} {nd(c.extra[1])} {float(c.value)!r}"
            )
    lines.append(f".ends SHUNT_{name}")
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------------------------------------
# the paper's Table 1: PAPER_TABLE1 (imported above from circuits.topologies, the one copy)
TABLE1_COMMAND = "python examples/paper_table1.py --write-netlists  (or: shuntcircuit netlist --table1 DIR)"


def write_table1(outdir, generator: str = TABLE1_COMMAND) -> list[Path]:
    """Write ``P1.cir`` ... ``P6.cir`` (nic form, ideal op-amps) and ``P<k>_passive.cir`` into ``outdir``.

    The netlists of the paper's Table 1 (:data:`PAPER_TABLE1`), as committed in ``netlists/paper_table1``.

    Parameters
    ----------
    outdir : path-like
        Output directory (created if missing).
    generator : str
        The ``* command:`` header line.

    Returns
    -------
    list of pathlib.Path
        The twelve files written, in patch order (nic form, then passive).

    Raises
    ------
    ValueError
        ``generator`` is not one line of printable ASCII.
    OSError
        A file cannot be written.
    """
    from shuntcircuit.circuits import eq38

    out = []
    for pname, vals in PAPER_TABLE1.items():
        op = eq38(**vals)
        out.append(
            write_netlist(op, Path(outdir) / f"{pname}.cir", pname, form="nic", opamp="ideal", generator=generator)
        )
        out.append(
            write_netlist(
                op, Path(outdir) / f"{pname}_passive.cir", f"{pname}_passive", form="passive", generator=generator
            )
        )
    return out


__all__ = [
    "format_samples",
    "SAMPLE_DIGITS",
    "IDEAL_GAIN",
    "R_LEAK",
    "PAPER_TABLE1",
    "FORMS",
    "OPAMP_MODELS",
    "format_value",
    "check_comment",
    "netlist_text",
    "write_netlist",
    "ac_testbench",
    "passive_equivalent",
    "realised",
    "structure",
    "opamp_subckt",
    "macromodel_subckt",
    "vendor_wrapper_subckt",
    "resolve_part",
    "VENDOR_PIN_ROLES",
    "VENDOR_DEFAULT_PINS",
    "write_table1",
    "circuit_parts",
    "CircuitPart",
    "regenerated_subckt",
    "Supervisor",
    "SV_TRIP",
    "SV_RELEASE",
    "FailSafe",
    "FS_TRIP",
    "FS_RELEASE",
    "FS_LATCH",
    "InputClamp",
]
