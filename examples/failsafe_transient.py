"""The scheduled design's fail-safe in the time domain: a trim state off, the growth it starts, the trip, and the
passive state the shunt ends in (ngspice).

Two cases, each with the netlist for building of the scheduled design (``P1_scheduled_build.cir``: TL072
macro-model, latch supervisor, input clamps and the fail-safe as the design job writes them) with both NIC gain
resistors at a trim state's values (the code table ``P1_schedule.csv``; ``compensation_transient.state_netlist_text``):

* **slow** (plate modes): the six patches on the modal plate (plate modes to ``--reduce`` Hz kept, the others lumped
  into residual modes), drifted as a whole by ``--drift`` (C_b and gamma^2 by 1 + drift), each with the state
  one below the one selected there (the sensor beyond its error), kicked by a half-sine force pulse of ``--impulse``
  N s over 1 ms; the low plate modes grow at about 1 1/s until the fail-safes trip;
* **fast** (the blocked loop): one blocked patch at ``--fast-drift`` with the state of gain ``--fast-state``, far
  above its cell, started from a 1 uV patch voltage: it grows at about 7e3 1/s near 15 kHz into a limit cycle
  below the rails (which the latch supervisor does not see), until the fail-safe trips.

Usage::

    python examples/failsafe_transient.py [--netlists DIR] [--seconds 3] [--fast-seconds 0.5]

Prints the detection threshold, the growth (rate, frequency), the first crossing of the threshold, the trip, and
the state at the end. Costs: about 15 s for 3 s of the slow case at 250 us steps, about a minute for 0.5 s of the
fast case at 4 us steps (docs/hardware.md, the fail-safe).
"""

from __future__ import annotations

import argparse
import math
import tempfile
from pathlib import Path

import numpy as np
from compensation_transient import read_schedule, state_at, state_netlist_text

from shuntcircuit.config import benchmark_config
from shuntcircuit.design.targets import compute_targets
from shuntcircuit.spice import checks as sc
from shuntcircuit.spice import system as S
from shuntcircuit.stability.nyquist_matrix import plate_source_matrix


def slow_case(cfg, tg, netlists: Path, drift: float, impulse: float, seconds: float, reduce_hz: float, work: Path):
    """The six patches with the state one below the selected one, kicked; returns (state, TransientResult)."""
    files = []
    for p in cfg.patches:
        rows = read_schedule(netlists / f"{p.name}_schedule.csv")
        row = rows[max(0, state_at(rows, drift).state - 1)]
        text = state_netlist_text((netlists / f"{p.name}_scheduled_build.cir").read_text(encoding="ascii"), row,
                                  f"{p.name}_scheduled_build")  # fmt: skip
        path = work / f"{p.name}_state{row.state}.cir"
        path.write_text(text, encoding="ascii")
        files.append(str(path))
    vals = tg.patch_values()
    q = 1.0 + drift
    Cp, gamma = [c * q for c in vals["Cp"]], [g * math.sqrt(q) for g in vals["gamma"]]
    src = plate_source_matrix(cfg.plate, list(tg.patches), f_cut=cfg.band.f_max, Cp=Cp, gamma=gamma,
                              stiffness=vals["stiffness"])  # fmt: skip
    basis = S.reduce_basis(src.basis, f_lo=0.0, f_hi=reduce_hz)
    pt = (0.3 * cfg.plate.Lx, 0.37 * cfg.plate.Ly)
    sd = S.build_system(cfg.plate, list(tg.patches), files, basis=basis, Cp=Cp, gamma=gamma,
                        stiffness=vals["stiffness"], forces=[pt], impacts=[(impulse, 1e-3)])  # fmt: skip
    probes = [f"xs{k + 1}.sv_fsq" for k in range(len(files))]
    for opts in (None, {"method": "gear", "trtol": 1}):  # as spice.system.impact_transient, when ngspice stops
        tr = S.transient(sd, seconds, 2.5e-4, probes=probes, options=opts)
        if tr.ngspice_ok:
            break
    return row.state, tr


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--netlists", default="netlists/compensated/benchmark", help="shuntcircuit compensate's netlists")
    ap.add_argument("--drift", type=float, default=0.05, help="patch drift of the slow case (relative)")
    ap.add_argument("--impulse", type=float, default=1e-3, help="kick of the slow case, N s")
    ap.add_argument("--seconds", type=float, default=3.0, help="simulated time of the slow case, s")
    ap.add_argument("--reduce", type=float, default=100.0, help="plate modes kept up to this, Hz")
    ap.add_argument("--fast-drift", type=float, default=-0.051, help="blocked patch drift of the fast case")
    ap.add_argument("--fast-state", type=int, default=4, help="trim state of the fast case")
    ap.add_argument("--fast-seconds", type=float, default=0.5, help="simulated time of the fast case, s (0: skip)")
    args = ap.parse_args(argv)
    netlists = Path(args.netlists)
    if not (netlists / "P1_scheduled_build.cir").is_file():
        ap.error(f"--netlists {args.netlists!r} holds no P1_scheduled_build.cir (run `shuntcircuit compensate`)")
    build = (netlists / "P1_scheduled_build.cir").read_text(encoding="ascii")
    if "BSV_FSst" not in build:
        ap.error("the netlist has no fail-safe: regenerate it with `shuntcircuit compensate`")
    cfg = benchmark_config()
    tg = compute_targets(cfg)
    with tempfile.TemporaryDirectory() as work:
        state, tr = slow_case(cfg, tg, netlists, args.drift, args.impulse, args.seconds, args.reduce, Path(work))
        t = tr.t
        out = np.max(np.abs(np.hstack(tr.opamp_out)), axis=1)
        q = np.stack(list(tr.probes.values()), axis=1)
        v_th = sc.failsafe_threshold(build)
        tc, pk = sc.window_peaks(t, out, 0.05)
        after = tc > 0.3  # past the kick's own transient
        high = after & (pk > 0.8 * v_th)
        t_high = float(tc[high][0]) if high.any() else math.inf
        sel = after & (tc < t_high) & (pk > 0.1 * v_th)
        rate = float(np.polyfit(tc[sel], np.log(pk[sel]), 1)[0]) if sel.sum() >= 3 else math.nan
        over = (t > 0.3) & (out > v_th)
        t_cross = float(t[over][0]) if over.any() else math.nan

        trips = [float(t[c > 0.5][0]) if (c > 0.5).any() else None for c in q.T]
        late = t > 0.9 * t[-1]
        print(
            f"slow: drift {args.drift:+.1%}, state {state} (one below the selected), kick {args.impulse:g} N s; "
            f"threshold {v_th:g} V; envelope growth {rate:.3g} 1/s (after 0.3 s, below 0.8 x threshold); "
            f"outputs past the threshold from {t_cross:.3f} s; "
            f"fail-safes tripped at "
            + ", ".join("never" if x is None else f"{x:.3f} s" for x in trips)
            + f"; at the end: patches within {np.abs(tr.voltages[late]).max():.3g} V, op-amps {out[late].max():.3g} V"
            + ("" if tr.ngspice_ok else f" (ngspice stopped at {t[-1]:.3f} s)")
            + f" ({tr.wall_time:.0f} s)"
        )
    if args.fast_seconds > 0:
        rows = read_schedule(netlists / "P1_schedule.csv")
        text = state_netlist_text(build, rows[args.fast_state], "P1_scheduled_build")
        sub = f"SHUNT_P1_scheduled_build_S{args.fast_state}"
        cp = float(tg.Cp[0]) * (1.0 + args.fast_drift)
        r = sc.failsafe_transient(text, sub, cp, args.fast_seconds, v0=1e-6, max_step=4e-6)
        print(
            f"fast: blocked patch at {args.fast_drift:+.1%} ({cp * 1e9:.2f} nF), state {args.fast_state}; threshold "
            f"{r.v_threshold:g} V; growth {r.growth_rate:.3g} 1/s at {r.growth_frequency:.4g} Hz; limit cycle "
            f"{r.peak_output:.3g} V peak at the outputs, {r.peak_patch:.3g} V at the patch; crossed at "
            f"{r.t_cross:.4g} s, tripped at {r.t_trip} s (time to the safe state {r.time_to_safe}); at the end: "
            f"{'SAFE (latched, settled)' if r.safe else 'not safe'}, outputs {r.final_output:.3g} V"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
