"""Drift-compensation frontier on the benchmark (patch P1): fixed, tracking and scheduled designs side by side.

A study beside the design job (which checks its recommended fixed shunt over the drift and designs the configured
scheduled compensation): on the built-in benchmark with the design job's as-built options (single-pole op-amps
A0 1e5, GBW 1 MHz x/ 2 and ideal, leak 1e7 ohm .. inf, DC path 3.33 Mohm, margin 0.002) it designs

* a **fixed** reference: ``robust_design`` at the full drift (times ``C_LF / C_b``), verified over it;
* **tracking** references: the NICs' reference capacitors (``Cn``, ``Co``) are pieces of the patch's ceramic at the
  patch's temperature, trimmed at assembly; they follow ``(1 + tau delta)(1 + mu)`` with a static residual ``mu``
  (``--mismatch``) and a temperature-coefficient ratio ``tau = 1 +/- tc_mismatch`` (``--tc-mismatch``); residual
  ``mismatch + tc_mismatch drift``;
* **scheduled** trim states, one row per ``K`` (``--states``;
  :func:`shuntcircuit.design.compensation.scheduled_design`),

and prints each row's evidence, the table (docs/compensation.md) and the timings. Each row runs one
``robust_design`` (differential evolution, ``--popsize``/``--maxiter``). Run with one BLAS thread::

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/bench_compensation.py
    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/bench_compensation.py --modal --sensor-error 0.25

``--modal``: every row designed with all six patches on the modal plate in its search (the design job's way,
``AsBuiltSettings.modal_source``), and each scheduled row's states checked there (``modal_state_checks``).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import time
from collections.abc import Callable, Sequence

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from shuntcircuit import _validation as v  # noqa: E402
from shuntcircuit.config import CompensationOptions  # noqa: E402
from shuntcircuit.design import compensation as cm  # noqa: E402
from shuntcircuit.design import drift_host as dhost  # noqa: E402
from shuntcircuit.stability import codrift  # noqa: E402


def _range_text(rng) -> str:
    return "none" if rng is None else f"{100 * rng[0]:+.2f} % .. {100 * rng[1]:+.2f} %"


def fixed_design(dh, options: CompensationOptions, settings) -> cm.CompensationResult:
    """The fixed reference: ``robust_design`` at the full drift (times ``C_LF / C_b``), verified over it by
    :func:`~shuntcircuit.design.compensation.evaluate_fixed` (exact source-scaled range, fractions)."""
    dd = cm.design_drift(dh, options.drift)
    sh, t_design = cm.robust_shunt(dh.host(0.0), dd, settings)
    res = cm.evaluate_fixed(dh, sh, options, settings)
    return dataclasses.replace(res, design_drift=float(dd), design_seconds=float(t_design))


def tracking_residual(options: CompensationOptions, mismatch: float, tc_mismatch: float) -> float:
    """The residual drift of the tracking references: ``mismatch + tc_mismatch drift + (1 + drift) cp_uncertainty``
    (dimensionless; ``mismatch`` the static residual ``mu`` after the trim, ``tc_mismatch`` the drift-coefficient
    mismatch)."""
    return mismatch + tc_mismatch * options.drift + (1.0 + options.drift) * options.cp_uncertainty


def tracking_shunt(tree, delta: float, mu: float, tau: float):
    """A realised tree whose reference (and negative) capacitors are ``(1 + mu)(1 + tau delta)`` times nominal."""
    return codrift.codrifting_shunt(codrift.codrifting_shunt(tree, mu, 1.0), delta, tau)


def _codrift_scan(dh, trees: dict, corners, st, need: float, scan_step: float) -> tuple:
    """At every drift ``d`` of a grid of step ``scan_step`` over ``+/-need``, each corner's shunt frozen at ``d``:
    its exact source-scaled interval (every op-amp model and leak) must hold ``d`` with ``margin`` either side.
    Returns ``(checks, failures, ok, least room, grid size)``."""
    n = int(math.ceil(need / scan_step))
    grid = np.round(np.linspace(-need, need, 2 * n + 1), 12)
    checks, ev, ok, least = [], [], True, math.inf
    for m_, tau in corners:
        for d in grid:
            res = dhost.exact_checks(
                dh, lambda mm, d=d, m_=m_, tau=tau: tracking_shunt(trees[mm], d, m_, tau), st, centre=d
            )
            checks.extend(res)
            rng = dhost.common_range(res)
            room = -math.inf if rng is None else min(d - rng[0], rng[1] - d)
            least = min(least, room)
            if not room > st.margin:
                ok = False
                ev.append(f"FAILS at mu {m_:+.3f}, tau {tau:.2f}, drift {100 * d:+.2f} %: stable {_range_text(rng)}")
    return checks, ev, ok, least, grid.size


def tracking_design(
    dh, options: CompensationOptions, settings, mismatch: float = 0.01, tc_mismatch: float = 0.1, scan_step=0.01
) -> cm.CompensationResult:
    """NIC references of the patch's ceramic: ``robust_design`` at the residual (times ``C_LF / C_b``), verified
    by a co-drift scan with the exact criterion at every point (sampled in the co-drift, exact in the patch's
    drift), for the four corners ``mu = +/- mismatch``, ``tau = 1 +/- tc_mismatch``. Fractions: every corner on
    ``2 n_eval + 1`` drifts; the worst corner at each."""
    scan_step = v.positive("scan_step", scan_step)
    st, D, mu, tm = settings, options.drift, mismatch, tc_mismatch
    r = tracking_residual(options, mu, tm)
    host0 = dh.host(0.0)
    dd = cm.design_drift(dh, r)
    sh, t_design = cm.robust_shunt(host0, dd, st)
    t = time.perf_counter()
    corners = [(m, tau) for m in sorted({-mu, mu}) for tau in sorted({1.0 - tm, 1.0 + tm})]
    trees = {m: dhost.realised_state(sh, m, R1=st.R1, R2=st.R2) for m in st.models}
    checks, ev, ok, least, size = _codrift_scan(dh, trees, corners, st, D + st.margin, scan_step)
    ev.append(
        f"co-drift scan ({size} drifts over +/-{100 * (D + st.margin):.2f} %, 4 corners mu = +/-{mu:g}, tau = 1 +/- "
        f"{tm:g}, every op-amp model and leak; exact source-scaled interval at each): least room {100 * least:.2f} % "
        f"(needs > {100 * st.margin:g} %)"
    )
    ev.append(dhost.scaling_note(dh, D))
    pts = tuple(
        (float(d), tuple(tracking_shunt(trees[st.nominal], d, m_, tau) for m_, tau in corners))
        for d in dhost.drift_grid(-D, D, 2 * options.n_eval + 1)
    )
    fr = cm.least_fractions(dh, pts)
    i = int(np.argmin([x[1] for x in fr]))
    needs = (
        f"reference capacitors of Cn and Co cut from the patch's ceramic lot, at the patch's temperature, trimmed "
        f"at assembly to +/-{100 * mu:g} % of the patch; drift coefficient within +/-{100 * tm:g} % of the patch's "
        f"(residual +/-{100 * r:.2f} %)"
    )
    return cm.CompensationResult(
        name="tracking",
        option="tracking",
        nominal=float(dhost.fraction_of_eq6(host0, trees[st.nominal])),
        worst=float(fr[i][1]),
        worst_drift=float(fr[i][0]),
        design_drift=float(dd),
        stable=bool(ok),
        needs=needs,
        shunts=(sh,),
        gains=(1.0,),
        fractions=tuple(fr),
        evidence=tuple(ev),
        checks=tuple(checks),
        design_seconds=float(t_design),
        check_seconds=time.perf_counter() - t,
        nominal_shunt=sh,
        points=pts,
    )


def frontier(
    dh,
    options: CompensationOptions,
    settings,
    *,
    states: Sequence[int] | None = None,
    mismatch: float = 0.01,
    tc_mismatch: float = 0.1,
    say: Callable[[str], None] | None = None,
) -> tuple:
    """Fixed, tracking and scheduled designs side by side (the frontier table's rows): fixed, tracking, then one
    scheduled row per ``K`` of ``states`` (default ``options.state_choices``)."""
    say = say or (lambda s: None)
    so = dataclasses.replace(options, option="scheduled", states=None)
    designs = [lambda: fixed_design(dh, options, settings)]
    designs.append(lambda: tracking_design(dh, options, settings, mismatch, tc_mismatch))
    designs += [
        lambda K=K: cm.scheduled_design(dh, so, settings, K)
        for K in (options.state_choices if states is None else states)
    ]
    rows = []
    for design in designs:
        rows.append(design())
        r = rows[-1]
        say(f"{r.name}: worst {100 * r.worst:.1f} %, nominal {100 * r.nominal:.1f} %, stable {r.stable}")
    return tuple(rows)


def format_frontier(rows, goal: float = 0.9) -> str:
    """The frontier as a Markdown table: option, worst case and nominal (% of Eq. 6), residual, stable, needs."""
    out = [
        "| option | worst case over +/-drift | nominal | robust_design drift | stable | goal | needs |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        out.append(
            f"| {r.name} | {100 * r.worst:.1f} % (at {100 * r.worst_drift:+.2f} %) | {100 * r.nominal:.1f} % | "
            f"+/-{100 * r.design_drift:.2f} % | {'yes' if r.stable else 'no'} | "
            f"{'met' if r.stable and r.worst >= goal else 'not met'} | {r.needs} |"
        )
    return "\n".join(out)


def _modal_rows(rows, dh, opts, st, src, patches) -> list:
    """Each scheduled row with its states checked with all six patches on the modal plate, over their cells."""
    from shuntcircuit.design.schedule import modal_state_checks

    checked = []
    for r in rows:
        if r.option == "scheduled":
            so = dataclasses.replace(opts, option="scheduled", states=len(r.gains))
            bad = [k for k, _, c in modal_state_checks(r, dh, so, st, src, patches) if not c.stable]
            line = "six patches on the modal plate, every state: " + ("stable" if not bad else f"NOT {bad}")
            r = dataclasses.replace(r, stable=r.stable and not bad, evidence=(line, *r.evidence))
        checked.append(r)
    return checked


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--popsize", type=int, default=8, help="differential-evolution population multiplier")
    ap.add_argument("--maxiter", type=int, default=40, help="differential-evolution generations")
    ap.add_argument("--states", type=int, nargs="+", default=[2, 3, 4, 6, 8, 12], help="K of the scheduled rows")
    ap.add_argument("--sensor-error", type=float, default=1.0, help="temperature sensor error, K")
    ap.add_argument("--mismatch", type=float, default=0.01, help="tracking: static residual after the trim")
    ap.add_argument("--tc-mismatch", type=float, default=0.1, help="tracking: drift-coefficient mismatch")
    ap.add_argument("--modal", action="store_true", help="all six patches on the modal plate in every search")
    args = ap.parse_args()

    from shuntcircuit.config import benchmark_config
    from shuntcircuit.design.targets import compute_targets

    t0, c0 = time.perf_counter(), time.process_time()
    config = benchmark_config()
    tg = compute_targets(config)
    dh = dhost.DriftingHost.from_targets(config, tg)
    src = None
    if args.modal:
        from shuntcircuit.stability.as_built import modal_cutoff
        from shuntcircuit.stability.nyquist_matrix import plate_source_matrix

        f_cut = modal_cutoff(config.opamp.GBW * config.stability.gbw_spread)
        src = plate_source_matrix(config.plate, list(tg.patches), f_cut=f_cut, **tg.patch_values())
    st = dhost.AsBuiltSettings.from_config(config, popsize=args.popsize, maxiter=args.maxiter, modal_source=src)
    opts = CompensationOptions(sensor_error=args.sensor_error, state_choices=tuple(sorted(args.states)))
    print(f"settings: {st}")
    print(f"options: {opts}; tracking mismatch {args.mismatch:g}, drift-coefficient mismatch {args.tc_mismatch:g}")
    slope = dh.drift_at(dh.T0 + 0.5) - dh.drift_at(dh.T0 - 0.5)  # central difference over +/-0.5 K
    print(
        f"drift slope {slope:.4g} 1/K; +/-{100 * opts.drift:g} % is {dh.temperature_at(-opts.drift):.2f} .. "
        f"{dh.temperature_at(opts.drift):.2f} degC; C_LF / C_b = {dh.host().C_LF / dh.host().Cp:.4f}"
    )
    rows = frontier(dh, opts, st, mismatch=args.mismatch, tc_mismatch=args.tc_mismatch, say=print)
    if src is not None:  # the scheduled states with all six patches on the modal plate, over their cells
        rows = _modal_rows(rows, dh, opts, st, src, tg.patches)
    for r in rows:
        print(
            f"\n== {r.name}: worst {100 * r.worst:.1f} % at {100 * r.worst_drift:+.2f} %, nominal "
            f"{100 * r.nominal:.1f} %, design drift {100 * r.design_drift:.2f} %, stable {r.stable}; "
            f"robust_design {r.design_seconds:.1f} s, checks {r.check_seconds:.1f} s"
        )
        for line in r.evidence:
            print("   ", line)
        print("    values:", {k: f"{x:.4g}" for k, x in r.values()[len(r.values()) // 2].items()})
    print()
    print(format_frontier(rows, opts.goal))
    ok = [r for r in rows if r.option == "scheduled" and r.stable and r.worst >= opts.goal]
    print("\nsmallest K reaching the goal:", ok[0].name if ok else "none of " + str(args.states))
    print(f"total: wall {time.perf_counter() - t0:.1f} s, CPU {time.process_time() - c0:.1f} s")


if __name__ == "__main__":
    main()
