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


__all__ = [
    "shunt_subckt",
    "testbench",
    "pz_poles_subckt",
    "transient_subckt",
    "growth_from_waveform",
    "time_window",
    "RUNAWAY_V",
]
