"""Independent stability checks in ngspice: ``.pz`` of the shunt + Cp testbench and a transient kick.

ngspice never flags instability (an unstable run grows to 1e17 V and exits 0) and its ``pz`` is fragile
(see /work/shared/notes/dependencies.md), so:

* ``.pz`` poles are compared with an independent root computation; disagreement -> "unconfirmed";
* the transient is judged from the waveform: the peak-to-peak range of ``v(a)`` in successive time
  windows, a log-linear fit of it (growth rate, 1/s), and a runaway test (|v| > 1e6 V, non-finite values
  or an aborted run).

Decks are generated here (batch mode, ``ngspice -b``) with our own ``.control`` block; the subcircuit text
comes from :func:`shuntcircuit.netlist.netlist_text` when available, else from :func:`subckt_text` below.
Testbench: ``Cp`` from node ``a`` to ground, the shunt ``X1 a 0 SHUNT_<name>``. SI units throughout.
"""

from __future__ import annotations

import math
import os
import re
import shutil
import subprocess
import tempfile

import numpy as np

from shuntcircuit import _validation as v
from shuntcircuit.circuits.oneport import Element, OnePort, Parallel, Series, check_name

RUNAWAY_V = 1e6
_POLE_RE = re.compile(r"^\s*pole\(\s*\d+\s*\)\s*=\s*([-+0-9.eE]+)\s*,\s*([-+0-9.eE]+)", re.M)
_ALL_RE = re.compile(r"^\s*all\s*=\s*([-+0-9.eE]+)\s*,\s*([-+0-9.eE]+)", re.M)


def ngspice_path() -> str | None:
    """Path of the ``ngspice`` binary, or None."""
    return shutil.which("ngspice")


# ---------------------------------------------------------------------------------------------------------
# deck text
# ---------------------------------------------------------------------------------------------------------
def _num(x: float) -> str:
    return repr(float(x))


def subckt_text(shunt: OnePort, name: str = "DUT") -> str:
    """Flat SPICE subcircuit ``.subckt SHUNT_<name> a b`` of a one-port tree (negative values written as is).

    A :class:`~shuntcircuit.circuits.nic.NIC` is written with its op-amp as a VCVS: gain A0 (1e9 when
    ideal), and with GBW a single pole (VCCS into R || C, then a unity buffer).
    """
    from shuntcircuit.circuits.nic import NIC

    check_name(name, "subcircuit name")
    lines = [f".subckt SHUNT_{name} a b"]
    count = {"n": 0, "R": 0, "L": 0, "C": 0, "X": 0}

    def node():
        count["n"] += 1
        return f"n{count['n']}"

    def emit(port, a, b):
        if isinstance(port, Element):
            count[port.kind] += 1
            lines.append(f"{port.kind}{count[port.kind]} {a} {b} {_num(port.value)}")
        elif isinstance(port, Series):
            prev = a
            for i, p in enumerate(port.parts):
                nxt = b if i == len(port.parts) - 1 else node()
                emit(p, prev, nxt)
                prev = nxt
        elif isinstance(port, Parallel):
            for p in port.parts:
                emit(p, a, b)
        elif isinstance(port, NIC):
            count["X"] += 1
            k = count["X"]
            o, m = node(), node()
            emit(port.Zn, o, a)
            lines.append(f"Rnic{k}b {o} {m} {_num(port.R2)}")
            lines.append(f"Rnic{k}a {m} {b} {_num(port.R1)}")
            a0 = 1e9 if port.A0 is None else port.A0
            ins = f"{a} {m}" if getattr(port, "orientation", "scs") == "scs" else f"{m} {a}"  # v+ v-
            if port.GBW is None:
                lines.append(f"Eop{k} {o} {b} {ins} {_num(a0)}")
            else:
                tau = port.A0 / (2 * math.pi * port.GBW)
                p = node()
                lines.append(f"Gop{k} {b} {p} {ins} {_num(a0)}")  # A0 (v+ - v-) into 1 ohm || tau F
                lines.append(f"Rop{k} {p} {b} 1")
                lines.append(f"Cop{k} {p} {b} {_num(tau)}")
                lines.append(f"Eop{k} {o} {b} {p} {b} 1")
        elif getattr(port, "active_kind", None) == "GIC":
            count["X"] += 1
            k = count["X"]
            n2, n3, n4, n5 = node(), node(), node(), node()
            for j, (p_, q_, val) in enumerate(((a, n2, port.R), (n2, n3, port.R), (n3, n4, port.R),
                                               (n5, b, port.R)), start=1):
                lines.append(f"Rgic{k}_{j} {p_} {q_} {_num(val)}")
            lines.append(f"Cgic{k} {n4} {n5} {_num(port.C)}")
            for tag, (inp, inn, out) in (("A", (n5, n3, n2)), ("B", (a, n3, n4))):
                a0 = 1e9 if port.A0 is None else port.A0
                if port.GBW is None:
                    lines.append(f"Egic{k}{tag} {out} {b} {inp} {inn} {_num(a0)}")
                else:
                    tau = port.A0 / (2 * math.pi * port.GBW)
                    p = node()
                    lines.append(f"Ggic{k}{tag} {b} {p} {inp} {inn} {_num(a0)}")
                    lines.append(f"Rgicp{k}{tag} {p} {b} 1")
                    lines.append(f"Cgicp{k}{tag} {p} {b} {_num(tau)}")
                    lines.append(f"Egic{k}{tag} {out} {b} {p} {b} 1")
        else:
            raise TypeError(f"shunt: cannot write {type(port).__name__} as SPICE")

    emit(shunt, "a", "b")
    lines.append(f".ends SHUNT_{name}")
    return "\n".join(lines) + "\n"


def shunt_subckt(shunt: OnePort, name: str = "DUT", writer: str = "auto") -> tuple[str, str]:
    """(subcircuit text, writer used). ``writer``: "auto" (H2's netlist writer if importable), "own"."""
    if writer not in ("auto", "own"):
        raise ValueError(f"writer must be 'auto' or 'own'; got {writer!r}")
    # the passive form replaces op-amps by their ideal equivalents: never use it for finite-gain models
    finite = any(getattr(x, "A0", None) is not None for x in shunt.actives())
    if writer == "auto" and not finite:
        try:
            from shuntcircuit.spice.writer import netlist_text
        except ImportError:
            pass
        else:
            try:
                return netlist_text(shunt, name, form="passive"), "shuntcircuit.netlist.netlist_text(passive)"
            except Exception:  # noqa: BLE001 - any failure of the other writer: fall back to ours
                pass
    return subckt_text(shunt, name), "shuntcircuit.spice_checks.subckt_text"


def testbench(sub: str, name: str, Cp: float, analysis: str) -> str:
    """Deck: the subcircuit ``sub`` (defining ``SHUNT_<name> a b``), Cp on node a, and an analysis block."""
    return (f"* shuntcircuit stability testbench\n{sub}\nCp a 0 {_num(Cp)}\nX1 a 0 SHUNT_{name}\n"
            f"{analysis}\n.end\n")


def run_deck(deck: str, timeout: float = 60.0) -> tuple[str, dict[str, str]]:
    """Run ``ngspice -b`` on ``deck`` in a fresh temporary directory; return (stdout+stderr, output files)."""
    exe = ngspice_path()
    if exe is None:
        raise RuntimeError("ngspice binary not found on PATH")
    with tempfile.TemporaryDirectory(prefix="sc_stab_") as tmp:
        path = os.path.join(tmp, "deck.cir")
        with open(path, "w") as fh:
            fh.write(deck)
        proc = subprocess.run([exe, "-b", path], cwd=tmp, capture_output=True, text=True, timeout=timeout,
                              check=False)
        files = {}
        for fn in os.listdir(tmp):
            if fn != "deck.cir":
                with open(os.path.join(tmp, fn)) as fh:
                    files[fn] = fh.read()
    return proc.stdout + proc.stderr, files


# ---------------------------------------------------------------------------------------------------------
# .pz
# ---------------------------------------------------------------------------------------------------------
def pz_poles_subckt(sub: str, name: str, Cp: float) -> dict:
    """ngspice ``pz a 0 a 0 cur pol`` on the testbench: poles of the input impedance at node a (1/s)."""
    Cp = v.positive("Cp", Cp, "F")
    deck = testbench(sub, name, Cp, ".control\nset numdgt=15\npz a 0 a 0 cur pol\nprint all\n.endc")
    out, _ = run_deck(deck)
    found = _POLE_RE.findall(out) or _ALL_RE.findall(out)  # a single vector prints as "all = re,im"
    poles = np.array([complex(float(a), float(b)) for a, b in found], dtype=complex)
    warnings = list(dict.fromkeys(ln.strip() for ln in out.splitlines()
                                  if re.search(r"warning|error|iteration limit", ln, re.I)))[:8]
    return {"poles": np.sort_complex(poles), "warnings": warnings, "found": bool(poles.size)}


def pz_poles(shunt: OnePort, Cp: float, writer: str = "auto") -> dict:
    """ngspice ``.pz`` poles (1/s) of ``shunt`` on ``Cp``; dict with poles, warnings, writer."""
    sub, used = shunt_subckt(shunt, "DUT", writer)
    res = pz_poles_subckt(sub, "DUT", Cp)
    res["writer"] = used
    return res


# ---------------------------------------------------------------------------------------------------------
# transient kick with growth detection
# ---------------------------------------------------------------------------------------------------------
def time_window(poles, n_decay: float = 12.0, per_period: int = 40, max_steps: int = 100_000
                ) -> tuple[float, float]:
    """(tstop, tstep) in s for a transient kick.

    ``tstop`` spans ``n_decay`` time constants of the slowest non-zero pole (and six periods of the slowest
    oscillation); ``tstep`` resolves, with ``per_period`` points, every pole decaying less than 50 times
    faster than the slowest one (faster, heavily damped modes are left to ngspice's adaptive step).
    Capped at ``max_steps`` output points.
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
    """Judge growth of a kicked response: window ranges, log-linear growth fit, runaway.

    Returns dict with ``verdict`` ("growing", "decaying", "flat"), ``growth_rate`` (1/s, fitted slope of
    log range), ``ratio`` (last / first window range), ``max_abs`` (V), ``runaway`` (bool).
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
    return {"verdict": verdict, "growth_rate": growth, "ratio": ratio, "max_abs": max_abs,
            "runaway": bool(runaway), "window_ranges": ranges}


def transient_subckt(sub: str, name: str, Cp: float, tstop: float, tstep: float) -> dict:
    """Kick the testbench with a short current pulse into node a (about 1 V on Cp) and judge growth."""
    Cp = v.positive("Cp", Cp, "F")
    tstop = v.positive("tstop", tstop, "s")
    tstep = v.positive("tstep", tstep, "s")
    tw = tstep  # pulse width: one output step, shorter than the fastest period / 40
    i0 = Cp / tw
    analysis = (f"Ik 0 a pwl(0 0 {_num(tw / 2)} {_num(i0)} {_num(tw)} {_num(i0)} {_num(1.5 * tw)} 0)\n"
                f".options method=trap\n.control\ntran {_num(tstep)} {_num(tstop)} uic\n"
                f"wrdata tran.txt v(a)\n.endc")
    out, files = run_deck(testbench(sub, name, Cp, analysis))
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
    res.update({"ran": True, "tstop": tstop, "tstep": tstep, "t_end": float(t[-1]), "aborted": bool(aborted),
                "n_points": int(t.size)})
    return res


def transient(shunt: OnePort, Cp: float, tstop: float | None = None, tstep: float | None = None,
              poles=None, writer: str = "auto") -> dict:
    """Transient kick of ``shunt`` on ``Cp``; the window comes from ``poles`` (1/s) unless given."""
    if tstop is None or tstep is None:
        if poles is None:
            from shuntcircuit.stability.loop import loop_poles

            poles = loop_poles(shunt, Cp)
        ts, dt = time_window(poles)
        tstop = tstop or ts
        tstep = tstep or dt
    sub, used = shunt_subckt(shunt, "DUT", writer)
    res = transient_subckt(sub, "DUT", Cp, tstop, tstep)
    res["writer"] = used
    return res


# ---------------------------------------------------------------------------------------------------------
# comparison with Python poles
# ---------------------------------------------------------------------------------------------------------
def compare_poles(python_poles, spice_poles, rtol: float = 1e-4) -> dict:
    """Match two pole sets one-to-one (neutral s = 0 poles ignored); agree iff all match within rtol."""
    from shuntcircuit.stability.loop import _match

    a = np.asarray(python_poles, dtype=complex)
    b = np.asarray(spice_poles, dtype=complex)
    scale = max(float(np.max(np.abs(a))) if a.size else 0.0, float(np.max(np.abs(b))) if b.size else 0.0, 1.0)
    a = a[np.abs(a) > 1e-6 * scale]
    b = b[np.abs(b) > 1e-6 * scale]
    pairs, ua, ub = _match(a, b, rtol, 1e-6 * scale)
    worst = max((abs(x - y) / max(abs(x), 1e-300) for x, y in pairs), default=0.0)
    return {"agree": bool(ua.size == 0 and ub.size == 0 and a.size == b.size), "matched": len(pairs),
            "unmatched_python": ua, "unmatched_spice": ub, "max_rel_diff": worst}


def confirm_subckt(sub: str, name: str, Cp: float, python_poles=None, pz: bool = True, tran: bool = True,
                   tstop: float | None = None, tstep: float | None = None, python_status: str | None = None
                   ) -> dict:
    """Run the ngspice checks on a subcircuit text and compare with ``python_poles`` (if given).

    Returns ``{"ngspice_pz": {...}, "ngspice_transient": {...}}``; each has ``ran`` and ``status``
    ("stable", "marginal", "unstable" or "unconfirmed"; "unconfirmed" when it disagrees with the
    Python poles or could not decide). ``python_status`` overrides the status derived from
    ``python_poles`` (pass the structural verdict when known).
    """
    from shuntcircuit.stability.loop import classify

    out: dict = {}
    if ngspice_path() is None:
        for key, flag in (("ngspice_pz", pz), ("ngspice_transient", tran)):
            if flag:
                out[key] = {"ran": False, "reason": "ngspice binary not found on PATH"}
        return out
    ref_status = python_status
    if ref_status is None and python_poles is not None:
        ref_status = classify(python_poles)["status"]
    pz_res = None
    if pz:
        pz_res = pz_poles_subckt(sub, name, Cp)
        if not pz_res["found"]:
            out["ngspice_pz"] = {"ran": False, "reason": "ngspice pz returned no poles",
                                 "warnings": pz_res["warnings"]}
        else:
            st = classify(pz_res["poles"])["status"]
            entry = {"ran": True, "poles": pz_res["poles"], "warnings": pz_res["warnings"], "pz_status": st,
                     "status": st}
            if python_poles is not None:
                cmp_ = compare_poles(python_poles, pz_res["poles"])
                entry["comparison"] = cmp_
                if not cmp_["agree"] or st != ref_status:
                    entry["status"] = "unconfirmed"
            out["ngspice_pz"] = entry
    if tran:
        poles_for_window = python_poles
        if poles_for_window is None and pz_res is not None and pz_res["found"]:
            poles_for_window = pz_res["poles"]
        if tstop is None or tstep is None:
            if poles_for_window is None:
                out["ngspice_transient"] = {"ran": False, "reason": "no poles to choose a time window; "
                                            "give tstop and tstep"}
                return out
            ts, dt = time_window(poles_for_window)
            tstop, tstep = tstop or ts, tstep or dt
        res = transient_subckt(sub, name, Cp, tstop, tstep)
        if res.get("ran"):
            tv = {"growing": "unstable", "decaying": "stable", "flat": "marginal"}[res["verdict"]]
            res["transient_status"] = tv
            ref = ref_status if ref_status is not None else (
                out.get("ngspice_pz", {}).get("pz_status"))
            # a decaying response slower than the window cannot be told from "flat": treat as unconfirmed
            res["status"] = tv if ref in (None, tv) else "unconfirmed"
        out["ngspice_transient"] = res
    return out


def confirm(shunt: OnePort, Cp: float, python_poles=None, writer: str = "auto", **kw) -> dict:
    """:func:`confirm_subckt` on the subcircuit of a one-port (writer recorded in the evidence)."""
    sub, used = shunt_subckt(shunt, "DUT", writer)
    out = confirm_subckt(sub, "DUT", Cp, python_poles=python_poles, **kw)
    for val in out.values():
        val["writer"] = used
    return out


__all__ = ["subckt_text", "shunt_subckt", "testbench", "run_deck", "pz_poles", "pz_poles_subckt",
           "transient", "transient_subckt", "growth_from_waveform", "time_window", "compare_poles",
           "confirm", "confirm_subckt", "ngspice_path", "RUNAWAY_V"]
