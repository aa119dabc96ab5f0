"""Drift-compensation frontier on the benchmark (patch P1): fixed, tracking and scheduled designs side by side.

Runs :func:`shuntcircuit.design.compensation.frontier` on the built-in benchmark with the design job's as-built
options (single-pole op-amps A0 1e5, GBW 1 MHz x/ 2 and ideal, leak 1e7 ohm .. inf, DC path 3.33 Mohm, margin
0.002), prints each row's evidence, the table (docs/compensation.md) and the timings. Each row runs one
``robust_design`` (differential evolution, ``--popsize``/``--maxiter``). Run with one BLAS thread::

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/bench_compensation.py
    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/bench_compensation.py --modal --sensor-error 0.25

``--modal``: every row designed with all six patches on the modal plate in its search (the design job's way,
``AsBuiltSettings.modal_source``), and each scheduled row's states checked there (``modal_state_checks``).
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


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
    from shuntcircuit.design import compensation as cm
    from shuntcircuit.design.targets import compute_targets

    t0, c0 = time.perf_counter(), time.process_time()
    config = benchmark_config()
    tg = compute_targets(config)
    dh = cm.DriftingHost.from_targets(config, tg)
    src = None
    if args.modal:
        from shuntcircuit.stability.as_built import modal_cutoff
        from shuntcircuit.stability.nyquist_matrix import plate_source_matrix

        f_cut = modal_cutoff(config.opamp.GBW * config.stability.gbw_spread)
        src = plate_source_matrix(config.plate, list(tg.patches), f_cut=f_cut, **tg.patch_values())
    st = cm.AsBuiltSettings.from_config(config, popsize=args.popsize, maxiter=args.maxiter, modal_source=src)
    opts = cm.CompensationOptions(
        sensor_error=args.sensor_error,
        mismatch=args.mismatch,
        tc_mismatch=args.tc_mismatch,
        state_choices=tuple(sorted(args.states)),
    )
    print(f"settings: {st}")
    print(f"options: {opts}")
    print(
        f"drift slope {dh.slope:.4g} 1/K; +/-{100 * opts.drift:g} % is {dh.temperature_at(-opts.drift):.2f} .. "
        f"{dh.temperature_at(opts.drift):.2f} degC; C_LF / C_b = {dh.host().C_LF / dh.host().Cp:.4f}"
    )
    rows = cm.frontier(dh, opts, st, say=print)
    if src is not None:  # the scheduled states with all six patches on the modal plate, over their cells
        import dataclasses

        checked = []
        for r in rows:
            if r.option == "scheduled":
                so = dataclasses.replace(opts, option="scheduled", states=len(r.gains))
                bad = [k for k, _, c in cm.modal_state_checks(r, dh, so, st, src, tg.patches) if not c.stable]
                line = "six patches on the modal plate, every state: " + ("stable" if not bad else f"NOT {bad}")
                r = dataclasses.replace(r, stable=r.stable and not bad, evidence=(line, *r.evidence))
            checked.append(r)
        rows = checked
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
    print(cm.format_frontier(rows, opts.goal))
    ok = [r for r in rows if r.option == "scheduled" and r.stable and r.worst >= opts.goal]
    print("\nsmallest K reaching the goal:", ok[0].name if ok else "none of " + str(args.states))
    print(f"total: wall {time.perf_counter() - t0:.1f} s, CPU {time.process_time() - c0:.1f} s")


if __name__ == "__main__":
    main()
