"""ngspice evidence for the stability checks: ``.pz`` of the shunt + Cp testbench and a transient kick.

Raw evidence only, no verdicts: the ``.pz`` poles with ngspice's warnings, and the kicked waveform with its
growth fit (:func:`growth_from_waveform`: the peak-to-peak range of ``v(a)`` in successive time windows, a
log-linear fit of it as a growth rate in 1/s, and a runaway test: |v| > :data:`RUNAWAY_V`, non-finite values
or an aborted run). ngspice never flags instability itself and its ``pz`` is fragile (docs/stability.md);
comparing this evidence with the Python poles and turning it into statuses is the job of
:mod:`shuntcircuit.stability.assess`.

Decks: the subcircuit text comes from :mod:`shuntcircuit.spice.writer` (:func:`shunt_subckt`), the
testbench puts ``Cp`` from node ``a`` to ground and the shunt ``X1 a 0 SHUNT_<name>``, with our own
``.control`` block; :func:`shuntcircuit.spice.runner.run_deck` runs it. SI units throughout.
"""

from __future__ import annotations

import dataclasses
import math
import re

import numpy as np

from shuntcircuit import _validation as v
from shuntcircuit.circuits.gic import GIC
from shuntcircuit.circuits.nic import NIC
from shuntcircuit.circuits.oneport import Element, OnePort, Parallel, Series
from shuntcircuit.spice.reader import parse_netlist
from shuntcircuit.spice.runner import run_deck
from shuntcircuit.spice.writer import netlist_text

RUNAWAY_V = 1e6
"""A kicked response above this many volts is a runaway (the kick puts about 1 V on Cp)."""

_POLE_RE = re.compile(r"^\s*pole\(\s*\d+\s*\)\s*=\s*([-+0-9.eE]+)\s*,\s*([-+0-9.eE]+)", re.M)
_ALL_RE = re.compile(r"^\s*all\s*=\s*([-+0-9.eE]+)\s*,\s*([-+0-9.eE]+)", re.M)
_DECK_TIMEOUT = 60.0  # s per ngspice run


# ---------------------------------------------------------------------------------------------------------
# deck text
# ---------------------------------------------------------------------------------------------------------
def _num(x: float) -> str:
    return repr(float(x))


def _deck_copy(node: OnePort, count: dict) -> OnePort:
    """The same circuit with the writer's own names: unnamed elements, NICs U1.., GICs G1.. (the user's
    names may clash as SPICE instances, e.g. ``Z | Z``; the deck is internal)."""
    if isinstance(node, Element):
        return Element(node.kind, node.value)
    if isinstance(node, Series | Parallel):
        return type(node)(tuple(_deck_copy(p, count) for p in node.parts))
    if isinstance(node, NIC):
        count["U"] += 1
        name = f"U{count['U']}"
        return dataclasses.replace(node, Zn=_deck_copy(node.Zn, count), name=name)
    if isinstance(node, GIC):
        count["G"] += 1
        return dataclasses.replace(node, name=f"G{count['G']}")
    return node  # the writer names what it cannot write


def shunt_subckt(shunt: OnePort, name: str = "DUT") -> tuple[str, str]:
    """The subcircuit ``SHUNT_<name> a b`` of a one-port, written by :func:`shuntcircuit.spice.writer.netlist_text`.

    A tree without finite-gain op-amps is written in the ``passive`` form (every NIC/GIC by its ideal
    equivalent, negative elements directly: the most accurate deck for an ideal model); a tree with a
    finite-gain NIC or GIC in the ``tree`` form with each op-amp's own model (``opamp="own"``: flat gain
    or single pole as the numeric model has it), negative elements written directly.

    Parameters
    ----------
    shunt : OnePort
        The shunt (R, L, C, Series, Parallel, NIC, GIC); SI values.
    name : str
        Safe identifier of the subcircuit.

    Returns
    -------
    text : str
        The subcircuit text.
    writer : str
        The writer call that produced it, for the evidence.

    Raises
    ------
    TypeError, ValueError
        If the writer cannot write the tree (unknown node type, bad name).
    """
    if not isinstance(shunt, OnePort):
        raise TypeError(f"shunt must be a OnePort; got {type(shunt).__name__}")
    finite = any(getattr(x, "A0", None) is not None for x in shunt.actives())
    form, opamp = ("tree", "own") if finite else ("passive", "ideal")
    text = netlist_text(_deck_copy(shunt, {"U": 0, "G": 0}), name, form=form, opamp=opamp)
    return text, f"shuntcircuit.spice.writer.netlist_text(form={form!r}, opamp={opamp!r})"


def testbench(sub: str, name: str, Cp: float, analysis: str) -> str:
    """Deck: the subcircuit ``sub`` (defining ``SHUNT_<name> a b``), ``Cp`` on node a, an analysis block.

    Parameters
    ----------
    sub : str
        Subcircuit text.
    name : str
        Its name suffix.
    Cp : float
        Capacitance from node a to ground, F.
    analysis : str
        Cards and/or a ``.control`` block placed before ``.end``.

    Returns
    -------
    str
        The deck, ending with ``.end``.
    """
    return f"* shuntcircuit stability testbench\n{sub}\nCp a 0 {_num(Cp)}\nX1 a 0 SHUNT_{name}\n{analysis}\n.end\n"


# ---------------------------------------------------------------------------------------------------------
# .pz
# ---------------------------------------------------------------------------------------------------------
def pz_poles_subckt(sub: str, name: str, Cp: float) -> dict:
    """ngspice ``pz a 0 a 0 cur pol`` on the testbench: poles of the input impedance at node a.

    Parameters
    ----------
    sub : str
        Subcircuit text defining ``SHUNT_<name> a b``.
    name : str
        Its name suffix.
    Cp : float
        Capacitance from a to ground, F.

    Returns
    -------
    dict
        ``poles`` (sorted, 1/s), ``warnings`` (ngspice's warning/error lines, at most 8), ``found`` (bool).

    Raises
    ------
    TypeError, ValueError
        ``Cp`` (or a time) is not finite and > 0.
    SpiceError
        ngspice is missing, cannot be started or times out.
    """
    Cp = v.positive("Cp", Cp, "F")
    deck = testbench(sub, name, Cp, ".control\nset numdgt=15\npz a 0 a 0 cur pol\nprint all\n.endc")
    out, _ = run_deck(deck, timeout=_DECK_TIMEOUT)
    found = _POLE_RE.findall(out) or _ALL_RE.findall(out)  # a single vector prints as "all = re,im"
    poles = np.array([complex(float(a), float(b)) for a, b in found], dtype=complex)
    warnings = list(
        dict.fromkeys(ln.strip() for ln in out.splitlines() if re.search(r"warning|error|iteration limit", ln, re.I))
    )[:8]
    return {"poles": np.sort_complex(poles), "warnings": warnings, "found": bool(poles.size)}


# ---------------------------------------------------------------------------------------------------------
# transient kick with growth detection
# ---------------------------------------------------------------------------------------------------------
def time_window(poles, n_decay: float = 12.0, per_period: int = 40, max_steps: int = 100_000) -> tuple[float, float]:
    """(tstop, tstep) in s for a transient kick.

    ``tstop`` spans ``n_decay`` time constants of the slowest non-zero pole (and six periods of the slowest
    oscillation); ``tstep`` resolves, with ``per_period`` points, every pole decaying less than 50 times
    faster than the slowest one (faster, heavily damped modes are left to ngspice's adaptive step).
    Capped at ``max_steps`` output points.

    Parameters
    ----------
    poles : array_like of complex
        Loop poles, 1/s (exact zeros are ignored).
    n_decay : float
        Time constants of the slowest pole to simulate.
    per_period : int
        Output points per period of the fastest relevant pole.
    max_steps : int
        Cap on ``tstop / tstep``.

    Returns
    -------
    tstop, tstep : float
        Simulated time and output step, s (1 ms and 1 us without poles).
    """
    p = np.asarray(poles, dtype=complex)
    scale = float(np.max(np.abs(p))) if p.size else 0.0
    p = p[np.abs(p) > 1e-6 * scale] if scale > 0 else p
    if p.size == 0:
        return 1e-3, 1e-6
    rates = np.abs(p.real)
    rates = rates[rates > 0]
    slow = float(np.min(rates)) if rates.size else float(np.min(np.abs(p))) / 1000
    tstop = max(n_decay / slow, 6 * 2 * math.pi / float(np.min(np.abs(p))))
    relevant = p[(p.real >= 0) | (np.abs(p.real) * tstop < 50 * n_decay)]
    fastest = float(np.max(np.abs(relevant))) if relevant.size else float(np.max(np.abs(p)))
    tstep = 2 * math.pi / fastest / per_period
    tstop = min(tstop, max_steps * tstep)
    return tstop, tstep


def growth_from_waveform(t, y, n_windows: int = 10) -> dict:
    """Growth evidence of a kicked response: window ranges, log-linear growth fit, runaway.

    Parameters
    ----------
    t : array_like
        Time points, s (ascending).
    y : array_like
        Voltage ``v(a)``, V.
    n_windows : int
        Number of equal time windows.

    Returns
    -------
    dict
        ``verdict`` ("growing", "decaying", "flat": what the waveform does, not a stability status),
        ``growth_rate`` (1/s, fitted slope of log range), ``ratio`` (last / first window range),
        ``max_abs`` (V), ``runaway`` (bool), ``window_ranges`` (V).
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    finite = np.isfinite(y)
    max_abs = float(np.max(np.abs(y[finite]))) if finite.any() else math.inf
    runaway = (not finite.all()) or max_abs > RUNAWAY_V
    edges = np.linspace(t[0], t[-1], n_windows + 1)
    ranges, centres = [], []
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        sel = (t >= lo) & (t <= hi) & finite
        if sel.sum() >= 2:
            ranges.append(float(np.ptp(y[sel])))
            centres.append(0.5 * (lo + hi))
    ranges = np.array(ranges)
    centres = np.array(centres)
    ratio = float(ranges[-1] / ranges[0]) if ranges.size >= 2 and ranges[0] > 0 else math.nan
    good = ranges > 1e-9 * (ranges.max() if ranges.size else 0.0)
    if good.sum() >= 2:
        growth = float(np.polyfit(centres[good], np.log(ranges[good]), 1)[0])
    else:
        growth = math.nan
    if runaway or ratio > 3.0:
        verdict = "growing"
    elif ratio < 1.0 / 3.0:
        verdict = "decaying"
    else:
        verdict = "flat"
    return {
        "verdict": verdict,
        "growth_rate": growth,
        "ratio": ratio,
        "max_abs": max_abs,
        "runaway": bool(runaway),
        "window_ranges": ranges,
    }


def transient_subckt(sub: str, name: str, Cp: float, tstop: float, tstep: float) -> dict:
    """Kick the testbench with a short current pulse into node a (about 1 V on Cp); growth evidence.

    Parameters
    ----------
    sub : str
        Subcircuit text defining ``SHUNT_<name> a b``.
    name : str
        Its name suffix.
    Cp : float
        Capacitance from a to ground, F.
    tstop, tstep : float
        Simulated time and output step, s.

    Returns
    -------
    dict
        ``ran``; when it ran, :func:`growth_from_waveform` of ``v(a)`` after the kick plus ``tstop``,
        ``tstep``, ``t_end`` (s), ``aborted`` (the run stopped early: counted as growing), ``n_points``;
        otherwise ``reason`` and the tail of ngspice's output.

    Raises
    ------
    TypeError, ValueError
        ``Cp`` (or a time) is not finite and > 0.
    SpiceError
        ngspice is missing, cannot be started or times out.
    """
    Cp = v.positive("Cp", Cp, "F")
    tstop = v.positive("tstop", tstop, "s")
    tstep = v.positive("tstep", tstep, "s")
    tw = tstep  # pulse width: one output step, shorter than the fastest period / 40
    i0 = Cp / tw
    analysis = (
        f"Ik 0 a pwl(0 0 {_num(tw / 2)} {_num(i0)} {_num(tw)} {_num(i0)} {_num(1.5 * tw)} 0)\n"
        # full pivoting: an ideal-VCVS deck otherwise drifts numerically (1e9 gain x default pivrel 1e-3)
        f".options method=trap pivrel=1\n.control\ntran {_num(tstep)} {_num(tstop)} uic\n"
        f"wrdata tran.txt v(a)\n.endc"
    )
    out, files = run_deck(testbench(sub, name, Cp, analysis), timeout=_DECK_TIMEOUT)
    txt = files.get("tran.txt", "")
    data = []
    for ln in txt.splitlines():
        parts = ln.split()
        if len(parts) >= 2:
            try:
                data.append((float(parts[0]), float(parts[1])))
            except ValueError:
                data.append((math.nan, math.nan))
    if len(data) < 10:
        return {"ran": False, "reason": "ngspice produced no usable transient data", "log_tail": out[-500:]}
    arr = np.array(data)
    arr = arr[np.isfinite(arr[:, 0])]
    t, y = arr[:, 0], arr[:, 1]
    keep = t >= 2 * tw  # judge after the kick
    res = growth_from_waveform(t[keep], y[keep])
    aborted = t[-1] < 0.99 * tstop
    if aborted:
        res["runaway"] = True
        res["verdict"] = "growing"
    res.update(
        {
            "ran": True,
            "tstop": tstop,
            "tstep": tstep,
            "t_end": float(t[-1]),
            "aborted": bool(aborted),
            "n_points": int(t.size),
        }
    )
    return res


# ---------------------------------------------------------------------------------------------------------
# hot plug: a charged patch onto the discharged shunt, and the latched state
# ---------------------------------------------------------------------------------------------------------
RAIL_MARGIN = 0.5
"""An op-amp output within this many volts of its rail is "on the rail" (V)."""

_RAILS_RE = re.compile(r"output rails ref \+/- ([-+0-9.eE]+) V", re.I)


@dataclasses.dataclass(frozen=True)
class HotPlug:
    """One hot-plug transient (:func:`hot_plug_transient`). SI units.

    Attributes
    ----------
    v0 : float
        Patch voltage at the plug, V.
    leak : float or None
        Leak resistance across the patch, ohm (None: none).
    state : str
        ``"recovered"``: no op-amp output on its rail in the last quarter of the run; ``"latched"``: some
        output on its rail through the whole last quarter; ``"undecided"``: neither (still switching);
        ``"held"``: a latch supervisor's switches are still on in the last quarter (rails or not);
        ``"aborted"``: ngspice stopped before ``tstop`` (e.g. "timestep too small").
    time_on_rail : float
        Total time with at least one op-amp output on its rail, s.
    last_on_rail : float
        The last instant any output was on its rail, s (0 if never; ``t_end`` if latched).
    settled : float
        The last instant any op-amp output was beyond 1 V (well inside the linear range), s.
    reset_time : float or None
        With a latch supervisor (:class:`shuntcircuit.spice.writer.Supervisor`) in the shunt: total time its
        switches were on (control above half), s; None without one.
    released : float or None
        ... and the last instant they were on, s (0 if never).
    method : str
        The integration that ran to the end: ``"trap"``, ``"gear"`` or ``"trap, 10 us"`` (see
        :func:`hot_plug_transient`).
    v_final : dict
        Node -> its voltage at the end of the run, V (``a`` and each op-amp output against its reference).
    t_end : float
        Simulated time reached, s.
    input_peak : float
        Largest ``|V(pin) - V(ref)|`` over the run of any op-amp input pin (+ or -) against its reference, V (to
        compare with the part's input rating: the supply, or the supply plus a clamp's 0.3 V).
    """

    v0: float
    leak: float | None
    state: str
    time_on_rail: float
    last_on_rail: float
    settled: float
    v_final: dict
    t_end: float
    reset_time: float | None = None
    released: float | None = None
    method: str = "trap"
    input_peak: float = math.nan


def _opamp_outputs(netlist_text: str, subckt: str, inputs: bool = False):
    """(output, reference) node names, in the testbench's naming, of every op-amp instance in ``subckt``
    (the writer's op-amp subcircuits have the pins ``inp inn out ref``), and whether it holds the writer's
    latch supervisor; with ``inputs`` also the (+, -) input pins of each and whether it holds the fail-safe."""
    subs = parse_netlist(netlist_text)
    key = subckt.upper()
    if key not in subs:
        raise ValueError(f"subckt: no subcircuit {subckt!r} in netlist_text; it defines: {', '.join(subs)}")
    top = subs[key]
    pins = {top.ports[0]: "a", top.ports[1]: "0"}

    def name(n):
        return pins.get(n, f"X1.{n}")

    outs = [
        (name(c.nodes[2]), name(c.nodes[3]))
        for c in top.cards
        if c.kind == "X" and c.extra[0] in subs and subs[c.extra[0]].ports[2:3] == ("out",)
    ]
    if not outs:
        raise ValueError(f"subckt: {subckt!r} holds no op-amp instance (pins inp inn out ref): nothing can latch")
    supervised = any(n.lower() == "bsv_st" for n in top.supervisor)
    if not inputs:
        return outs, supervised
    pins = [
        (name(c.nodes[0]), name(c.nodes[1]))
        for c in top.cards
        if c.kind == "X" and c.extra[0] in subs and subs[c.extra[0]].ports[2:3] == ("out",)
    ]
    return outs, supervised, pins, any(n.lower() == "bsv_fsst" for n in top.supervisor)


def _blocked_patch_run(
    what: str, netlist_text: str, subckt: str, Cp, leak, v0, extra: str, options: str, tran: str, probes
) -> tuple[np.ndarray, np.ndarray, str]:
    """One ngspice transient of ``subckt`` on a blocked patch ``Cp`` (F) charged to ``v0`` (V) at t = 0, with an
    optional leak (ohm) and ``extra`` cards: ``(t, columns of probes, ngspice output)``.

    Raises
    ------
    RuntimeError
        ngspice wrote no data, or too few or non-finite points.
    """
    deck = "\n".join(
        [
            f"* shuntcircuit {what}: the shunt on its blocked patch",
            netlist_text,
            f"Cp a 0 {_num(Cp)}",
            "" if leak is None else f"Rleak a 0 {_num(leak)}",
            f"X1 a 0 {subckt}",
            extra,
            f".options {options}",
            f".ic V(a)={_num(v0)}",
            ".control",
            tran,
            f"wrdata tran.txt {' '.join(probes)}",
            ".endc",
            ".end",
            "",
        ]
    )
    out, files = run_deck(deck, timeout=300)
    try:
        d = np.loadtxt(files["tran.txt"].splitlines(), ndmin=2)
    except (KeyError, ValueError) as exc:
        raise RuntimeError(f"ngspice gave no {what} transient: {out[-400:]}") from exc
    t, cols = d[:, 0], d[:, 1::2]  # wrdata writes a time column before every vector
    if t.size < 10 or not np.isfinite(cols).all():
        raise RuntimeError(f"{what} transient unusable ({t.size} points or non-finite): {out[-400:]}")
    return t, cols, out


def hot_plug_transient(
    netlist_text: str,
    subckt: str,
    Cp: float,
    v0: float,
    leak: float | None = None,
    tstop: float = 2.0,
    v_rail: float | None = None,
    extra: str = "",
) -> HotPlug:
    """Hot plug: the patch (``Cp`` charged to ``v0``) onto the discharged shunt at t = 0, in ngspice.

    Deck: the netlist text, ``Cp a 0``, an optional leak ``Rleak a 0``, ``X1 a 0 <subckt>``,
    ``.options pivrel=1 reltol=1e-5``, ``.ic V(a)=v0`` and ``tran 1e-4 tstop 0 1e-3 uic`` (every other node
    starts at 0 V: the shunt discharged); if ngspice stops early, again with ``method=gear``, then with a
    ``1e-5`` output step (``HotPlug.method`` says which one ran). ``reltol`` 1e-5 because near the latch
    threshold the outcome is sensitive to the step: with 1e-4 the benchmark's circuit latched at 1.25 and 2.5 V
    but recovered at 1.75 and 3 V, where 1e-5, 1e-6 and a 10 us or 100 us maximum step all agree (recovered up
    to 3.19 V).
    An op-amp output is on its rail when it is within :data:`RAIL_MARGIN` of ``v_rail`` (against its reference
    pin). The final state is judged on the last
    quarter of the run (see :class:`HotPlug`): choose ``tstop`` at least four times the longest recovery
    expected.

    Parameters
    ----------
    netlist_text : str
        A netlist with op-amp macro-models (e.g. the netlist for building); screened by the reader's
        whitelist before it is run.
    subckt : str
        The two-terminal shunt subcircuit, e.g. ``"SHUNT_P1_build"``.
    Cp : float
        Patch (blocked) capacitance, F.
    v0 : float
        Patch voltage at the plug, V (either sign).
    leak : float or None
        Leak resistance across the patch, ohm; None for none.
    tstop : float
        Simulated time, s.
    v_rail : float or None
        Output swing of the op-amps against their reference, V; None: read from the macro-model's header
        (``output rails ref +/- X V``).
    extra : str
        Further cards for the testbench (e.g. a source on the plate), placed before the analysis.

    Returns
    -------
    HotPlug

    Raises
    ------
    TypeError, ValueError
        Bad values (named), a netlist outside the whitelist, no op-amp in ``subckt``, no rail in the header.
    SpiceError
        ngspice is missing, cannot be started or times out.
    """
    Cp = v.positive("Cp", Cp, "F")
    v0 = v.finite("v0", v0, "V")
    tstop = v.positive("tstop", tstop, "s")
    if leak is not None:
        leak = v.positive("leak", leak, "ohm")
    if not isinstance(subckt, str):
        raise TypeError(f"subckt must be a string; got {type(subckt).__name__}")
    outs, supervised, pins, _ = _opamp_outputs(netlist_text, subckt, inputs=True)
    if v_rail is None:
        m = _RAILS_RE.search(netlist_text)
        if not m:
            raise ValueError("v_rail: not given and no 'output rails ref +/- X V' line in netlist_text")
        v_rail = float(m.group(1))
    v_rail = v.positive("v_rail", v_rail, "V")
    probes = ["V(a)"] + [f"V({o})" if r == "0" else f"V({o},{r})" for o, r in outs]
    n_out = len(probes)
    for (ip, im), (_, r) in zip(pins, outs, strict=True):
        probes += [f"V({ip})" if r == "0" else f"V({ip},{r})", f"V({im})" if r == "0" else f"V({im},{r})"]
    if supervised:
        probes.append("V(X1.SV_q)")  # the supervisor's switch control (spice.writer.Supervisor)
    # ngspice may stop with "timestep too small" where a supervisor's switch closes (seen at a few plug
    # voltages, not at their neighbours): run again with Gear integration, then with a 10 us output step
    for method, tstep in (("trap", 1e-4), ("gear", 1e-4), ("trap", 1e-5)):
        t, cols, out = _blocked_patch_run(
            "hot-plug", netlist_text, subckt, Cp, leak, v0, extra, f"pivrel=1 reltol=1e-5 method={method}",
            f"tran {_num(tstep)} {_num(tstop)} 0 1e-3 uic", probes,
        )  # fmt: skip
        if t[-1] >= 0.99 * tstop:
            break
    sv = None
    if supervised:
        on = cols[:, -1] > 0.5
        cols = cols[:, :-1]
        sv = (float(np.sum(np.diff(t)[on[:-1]])), float(t[on].max()) if on.any() else 0.0)
    input_peak = float(np.abs(cols[:, n_out:]).max())
    cols = cols[:, :n_out]
    rail = (np.abs(cols[:, 1:]) > v_rail - RAIL_MARGIN).any(axis=1)
    dt = np.diff(t)
    time_on_rail = float(np.sum(dt[rail[:-1]]))
    last = float(t[rail].max()) if rail.any() else 0.0
    big = (np.abs(cols[:, 1:]) > 1.0).any(axis=1)
    settled = float(t[big].max()) if big.any() else 0.0
    tail = t >= t[0] + 0.75 * (t[-1] - t[0])
    state = "latched" if rail[tail].all() else "recovered" if not rail[tail].any() else "undecided"
    if sv is not None and sv[1] >= t[tail][0]:
        state = "held"  # the supervisor's switches are still on: the shunt is not in normal operation
    if t[-1] < 0.99 * tstop:
        state = "aborted"
    names = ["a"] + [o.split(".")[-1] for o, _ in outs]
    return HotPlug(
        v0=v0,
        leak=leak,
        state=state,
        time_on_rail=time_on_rail,
        last_on_rail=last,
        settled=settled,
        v_final={n: float(x) for n, x in zip(names, cols[-1], strict=True)},
        t_end=float(t[-1]),
        reset_time=None if sv is None else sv[0],
        released=None if sv is None else sv[1],
        method=method if tstep == 1e-4 else f"{method}, 10 us",
        input_peak=input_peak,
    )


def latch_threshold(
    netlist_text: str,
    subckt: str,
    Cp: float,
    leak: float | None = None,
    v_lo: float = 1.0,
    v_hi: float = 20.0,
    tol: float = 0.05,
    tstop: float = 2.0,
    v_rail: float | None = None,
) -> dict:
    """The smallest hot-plug voltage that latches the shunt, by bisection of :func:`hot_plug_transient`.

    Assumes one threshold in ``[v_lo, v_hi]`` (recovered below, latched above), for a positive charge.

    Parameters
    ----------
    netlist_text, subckt, Cp, leak, tstop, v_rail
        As for :func:`hot_plug_transient`.
    v_lo, v_hi : float
        Bracket, V (0 < v_lo < v_hi).
    tol : float
        Width of the final bracket, V (> 0).

    Returns
    -------
    dict
        ``threshold`` (V: the bracket's upper end, the smallest voltage seen to latch; ``inf`` if ``v_hi``
        recovers, ``v_lo`` if it latches already there), ``bracket`` (recovered, latched voltages; None for
        a side not seen), ``runs`` (the :class:`HotPlug` records, in order).

    Raises
    ------
    TypeError, ValueError
        Bad values (named); as for :func:`hot_plug_transient`.
    RuntimeError
        A run neither recovered nor latched (``undecided``: give a longer ``tstop``; ``held``, ``aborted``).
    """
    v_lo = v.positive("v_lo", v_lo, "V")
    v_hi = v.positive("v_hi", v_hi, "V")
    tol = v.positive("tol", tol, "V")
    if not v_lo < v_hi:
        raise ValueError(f"v_lo must be < v_hi; got v_lo = {v_lo} V, v_hi = {v_hi} V")
    runs: list[HotPlug] = []

    def latched(x):
        r = hot_plug_transient(netlist_text, subckt, Cp, x, leak=leak, tstop=tstop, v_rail=v_rail)
        runs.append(r)
        if r.state not in ("recovered", "latched"):
            raise RuntimeError(f"hot plug at {x} V: {r.state} (t_end {r.t_end:.4g} s of {tstop} s)")
        return r.state == "latched"

    if not latched(v_hi):
        return {"threshold": math.inf, "bracket": (v_hi, None), "runs": runs}
    if latched(v_lo):
        return {"threshold": v_lo, "bracket": (None, v_lo), "runs": runs}
    lo, hi = v_lo, v_hi
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if latched(mid) else (mid, hi)
    return {"threshold": hi, "bracket": (lo, hi), "runs": runs}


# ---------------------------------------------------------------------------------------------------------
# the fail-safe: growth caught, the shunt latched passive
@dataclasses.dataclass(frozen=True)
class FailSafeRun:
    """One transient of a shunt with the writer's fail-safe (:func:`failsafe_transient`). SI units.

    Attributes
    ----------
    tripped : bool
        The fail-safe's switches closed (its switch control above half) at some time.
    t_trip : float or None
        The first instant they were closed, s.
    t_cross : float or None
        The first instant any op-amp output passed the fail-safe's threshold ``v_threshold``, s.
    v_threshold : float
        The fail-safe's detection level, V (read from the netlist).
    growth_rate : float
        Growth rate of the op-amp outputs' envelope before the crossing, 1/s (a least-squares line through the log
        of the envelope's peaks per window from 1 % to half the threshold, below the limiters; NaN when the
        envelope does not get there in three windows).
    growth_frequency : float
        Frequency of the growing oscillation, Hz (from the zero crossings of the largest output over the same
        span; NaN as above).
    peak_output, peak_patch : float
        Largest ``|V(out) - V(ref)|`` of any op-amp, and largest ``|V(a)|``, over the run, V.
    final_output, final_patch : float
        The same over the last tenth of the run, V.
    decaying : bool
        The envelope of the patch voltage and the outputs over the last tenth is at most 1 % above that over the
        tenth before it, or below 50 mV (the op-amps' DC offsets): bounded and settling, not growing.
    latched : bool
        The switches are still closed at the end.
    t_end : float
        Simulated time reached, s.
    """

    tripped: bool
    t_trip: float | None
    t_cross: float | None
    v_threshold: float
    growth_rate: float
    growth_frequency: float
    peak_output: float
    peak_patch: float
    final_output: float
    final_patch: float
    decaying: bool
    latched: bool
    t_end: float

    @property
    def time_to_safe(self) -> float | None:
        """Time from the first crossing of the threshold to the trip, s (None if either is missing)."""
        if self.t_trip is None or self.t_cross is None:
            return None
        return self.t_trip - self.t_cross

    @property
    def safe(self) -> bool:
        """Tripped, latched at the end, and settling (the passive state reached)."""
        return self.tripped and self.latched and self.decaying


_FS_LEVEL_RE = re.compile(r"^BSV_FSdet \S+ \S+ V = 0\.5\*\(1\+tanh\(\(.*\)-([0-9.eE+-]+[a-z]*)\)/", re.M | re.I)


def failsafe_threshold(netlist_text: str) -> float:
    """The detection level (V) of the writer's fail-safe in a netlist (its ``BSV_FSdet`` line).

    Raises
    ------
    ValueError
        The netlist has no fail-safe detector in the writer's form.
    """
    from shuntcircuit.spice.reader import parse_value

    m = _FS_LEVEL_RE.search(netlist_text)
    if m is None:
        raise ValueError("netlist_text: no fail-safe detector line (BSV_FSdet) in the writer's form")
    return parse_value(m.group(1), "fail-safe threshold")


def window_peaks(t: np.ndarray, x: np.ndarray, width: float) -> tuple[np.ndarray, np.ndarray]:
    """Peak of ``|x|`` per window of ``width`` s: (window centres, peaks), s and the unit of ``x``."""
    k = np.floor((t - t[0]) / width).astype(int)
    n = int(k.max()) + 1
    peaks = np.zeros(n)
    np.maximum.at(peaks, k, np.abs(x))
    return t[0] + (np.arange(n) + 0.5) * width, peaks


def failsafe_transient(
    netlist_text: str,
    subckt: str,
    Cp: float,
    tstop: float,
    *,
    v0: float = 0.0,
    drive: tuple[float, float] | None = None,
    leak: float | None = None,
    max_step: float = 2e-6,
    window: float | None = None,
) -> FailSafeRun:
    """A shunt with the writer's fail-safe (:class:`shuntcircuit.spice.writer.FailSafe`) on a blocked patch, in
    ngspice: does it catch a growth, latch, and end in its passive state; does it stay out at a steady level?

    Deck: the netlist text, ``Cp a 0``, an optional leak, ``X1 a 0 <subckt>``, an optional sinusoidal current
    ``drive = (amplitude A, frequency Hz)`` into ``a`` (a cosine from t = 0: the patch's charge source at a
    vibration level),
    ``.options pivrel=1 reltol=1e-5``, ``.ic V(a)=v0`` (a kick that starts a growth), ``tran`` with ``uic`` (the
    rest of the shunt discharged) and largest step ``max_step``. For a growth of the plate's modes (the patch on the
    plate), see :func:`shuntcircuit.spice.system.transient` with ``probes``.

    Parameters
    ----------
    netlist_text : str
        A netlist with the fail-safe (screened by the reader's whitelist).
    subckt : str
        The two-terminal shunt subcircuit.
    Cp : float
        Patch (blocked) capacitance, F.
    tstop : float
        Simulated time, s.
    v0 : float
        Patch voltage at t = 0, V.
    drive : (float, float), optional
        Amplitude (A) and frequency (Hz) of a sinusoidal current into the patch node.
    leak : float, optional
        Leak resistance across the patch, ohm.
    max_step : float
        Largest time step (and output step), s.
    window : float, optional
        Window of the envelope's peaks, s (default: 20 steps).

    Returns
    -------
    FailSafeRun

    Raises
    ------
    TypeError, ValueError
        Bad values (named), a netlist outside the whitelist, no fail-safe in ``subckt``.
    RuntimeError
        ngspice gave no usable transient.
    SpiceError
        ngspice is missing, cannot be started or times out.
    """
    Cp = v.positive("Cp", Cp, "F")
    tstop = v.positive("tstop", tstop, "s")
    v0 = v.finite("v0", v0, "V")
    max_step = v.positive("max_step", max_step, "s")
    if leak is not None:
        leak = v.positive("leak", leak, "ohm")
    if drive is not None:
        if not isinstance(drive, tuple | list) or len(drive) != 2:
            raise ValueError(f"drive must be (amplitude A, frequency Hz); got {drive!r}")
        drive = (v.finite("drive amplitude", drive[0], "A"), v.positive("drive frequency", drive[1], "Hz"))
    window = 20 * max_step if window is None else v.positive("window", window, "s")
    outs, _, _, has_fs = _opamp_outputs(netlist_text, subckt, inputs=True)
    if not has_fs:
        raise ValueError(f"subckt: {subckt!r} holds no fail-safe (spice.writer.FailSafe)")
    v_th = failsafe_threshold(netlist_text)
    probes = ["V(a)"] + [f"V({o})" if r == "0" else f"V({o},{r})" for o, r in outs] + ["V(X1.SV_FSq)"]
    # a cosine drive: its charge, a sine, has no DC part for the shunt's slow DC pole to carry
    drive_card = "" if drive is None else f"Idrive 0 a SIN(0 {_num(drive[0])} {_num(drive[1])} 0 0 90)"
    t, cols, out = _blocked_patch_run(
        "fail-safe", netlist_text, subckt, Cp, leak, v0, drive_card, "pivrel=1 reltol=1e-5",
        f"tran {_num(max_step)} {_num(tstop)} 0 {_num(max_step)} uic", probes,
    )  # fmt: skip
    va, ops, q = cols[:, 0], cols[:, 1:-1], cols[:, -1]
    big = np.abs(ops).max(axis=1)
    on = q > 0.5
    t_trip = float(t[on][0]) if on.any() else None
    over = big > v_th
    t_cross = float(t[over][0]) if over.any() else None
    rate = freq = math.nan
    if t_cross is not None:
        tc, pk = window_peaks(t, big, window)
        # the small-signal growth: the envelope from 1 % to half the threshold (below the limiters)
        start, stop = np.nonzero(pk >= 0.01 * v_th)[0], np.nonzero(pk >= 0.5 * v_th)[0]
        sel = np.arange(start[0], stop[0]) if start.size and stop.size else np.array([], dtype=int)
        if sel.size >= 3:
            rate = float(np.polyfit(tc[sel], np.log(pk[sel]), 1)[0])
            i = int(np.argmax(np.abs(ops[np.searchsorted(t, t_cross)])))
            span = (t >= tc[sel[0]]) & (t <= tc[sel[-1]])
            x = ops[span, i]
            zc = np.nonzero(np.diff(np.signbit(x)))[0]
            if zc.size >= 3:
                freq = float((zc.size - 1) / (2.0 * (t[span][zc[-1]] - t[span][zc[0]])))
    T = t[-1]
    last = t >= t[0] + 0.9 * (T - t[0])
    prev = (t >= t[0] + 0.8 * (T - t[0])) & ~last
    env_last = max(float(np.abs(va[last]).max()), float(np.abs(ops[last]).max()))
    env_prev = max(float(np.abs(va[prev]).max()), float(np.abs(ops[prev]).max()))
    return FailSafeRun(
        tripped=t_trip is not None,
        t_trip=t_trip,
        t_cross=t_cross,
        v_threshold=float(v_th),
        growth_rate=rate,
        growth_frequency=freq,
        peak_output=float(big.max()),
        peak_patch=float(np.abs(va).max()),
        final_output=float(np.abs(ops[last]).max()),
        final_patch=float(np.abs(va[last]).max()),
        decaying=bool(env_last <= 1.01 * env_prev or env_last < 0.05),
        latched=bool(on[-1]),
        t_end=float(T),
    )


_FS_TRIGGER_RE = re.compile(r"^(BSV_FSst) (\S+) (\S+) V = .*$", re.M | re.I)


def failsafe_impedance(netlist_text: str, subckt: str, f) -> np.ndarray:
    """Impedance (ohm) of the shunt in its fail-safe's latched state, from ngspice AC about that operating point.

    The fail-safe's trigger (``BSV_FSst``) is replaced by a 1 V source, so the operating point is the latched
    state (every NIC a follower, ``r_safe`` across the terminals) with the op-amps' macro-models linearised
    there; a 1 A AC current into ``a`` (``b`` grounded) gives ``Z = V(a)``. A passive safe state has
    ``Re Z >= 0`` at every frequency.

    Parameters
    ----------
    netlist_text : str
        A netlist with the writer's fail-safe (screened by the reader's whitelist first).
    subckt : str
        The two-terminal shunt subcircuit.
    f : array_like
        Frequencies, Hz (> 0; evaluated as one ``ac lin`` per point).

    Returns
    -------
    ndarray of complex, the shape of ``f``

    Raises
    ------
    ValueError
        No fail-safe in the netlist, bad frequencies, a netlist outside the whitelist.
    SpiceError
        ngspice failed.
    """
    from shuntcircuit.spice.runner import run_batch

    _, _, _, has_fs = _opamp_outputs(netlist_text, subckt, inputs=True)
    if not has_fs:
        raise ValueError(f"subckt: {subckt!r} holds no fail-safe (spice.writer.FailSafe)")
    fa = np.asarray(f, dtype=float)
    if fa.size == 0 or not np.all(np.isfinite(fa)) or not np.all(fa > 0):
        raise ValueError("f must be finite frequencies > 0 (Hz)")
    forced = _FS_TRIGGER_RE.sub(lambda m: f"V{m.group(1)} {m.group(2)} {m.group(3)} DC 1", netlist_text)
    deck = "\n".join(
        [
            "* shuntcircuit: the shunt in its fail-safe's latched state",
            forced,
            f"X1 a 0 {subckt}",
            "I1 0 a DC 0 AC 1",
            ".options pivrel=1",
            ".end",
            "",
        ]
    )
    plots = run_batch(deck, [f"ac lin 1 {_num(x)} {_num(x)}" for x in fa.ravel()], ["frequency", "v(a)"])
    return np.array([complex(p.vectors["v(a)"][0]) for p in plots]).reshape(fa.shape)


__all__ = [
    "failsafe_threshold",
    "window_peaks",
    "failsafe_impedance",
    "FailSafeRun",
    "failsafe_transient",
    "HotPlug",
    "hot_plug_transient",
    "latch_threshold",
    "RAIL_MARGIN",
    "shunt_subckt",
    "testbench",
    "pz_poles_subckt",
    "transient_subckt",
    "growth_from_waveform",
    "time_window",
    "RUNAWAY_V",
]
