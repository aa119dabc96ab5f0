"""The scheduled drift compensation of the benchmark, verified where it counts: all six patches on the modal plate
and the virtual experiment, at the two ends and the middle of the +/-5 % drift range.

At each drift ``delta`` the patch drifts as a whole (temperature model: ``C_b`` and ``gamma^2`` by ``1 + delta``)
and the state the schedule selects there carries every patch:

* modal plate (modes to ``search.modal_cutoff``, every op-amp model of the job and both leak ends): the exact range
  of a further common drift of the blocked capacitances about that point, which must cover the schedule's residual;
* virtual experiment (randomised plates, rain on the roof, the state realised with the nominal single-pole
  op-amps): the ensemble-mean E0/Ec as a fraction of the printed Eq. (6), beside the job's fixed shunt.

Usage::

    python examples/compensation_check.py [--n-members 8] [--seed 0] [--modal] [--states K] [--sensor-error K]
    python examples/compensation_check.py --modal --states 12 --sensor-error 1 --design-only

Prints one line per drift (takes about two minutes on two cores). ``--design-only``: the design (with
``--modal``: all patches on the modal plate in its search) and every state's check with all patches on the
modal plate, as the design job makes them, without the virtual experiment (about a minute): the rows of the
sensor/states table in docs/compensation.md.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from shuntcircuit.circuits import realise
from shuntcircuit.circuits.topologies import eq38
from shuntcircuit.config import ExperimentOptions, benchmark_config
from shuntcircuit.design import compensation as cm
from shuntcircuit.design import drift_host as dhost
from shuntcircuit.design import schedule as sch
from shuntcircuit.design.targets import compute_targets
from shuntcircuit.experiment.virtual import energy_ratio_experiment
from shuntcircuit.spice.reader import parse_value
from shuntcircuit.stability.as_built import modal_as_built_check, modal_cutoff
from shuntcircuit.stability.nyquist import format_drift_range
from shuntcircuit.stability.nyquist_matrix import plate_source_matrix


def _recommended(path="netlists/benchmark/P1.cir"):
    """The job's recommended fixed shunt, from the committed netlist's header."""
    import re

    text = open(path, encoding="ascii").read()
    line = re.search(r"^\* element values \(SI: ohm, H, F\): (.*)$", text, re.M).group(1)
    return eq38(**{a.strip(): parse_value(b.strip()) for a, b in (p.split("=") for p in line.split(","))})


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n-members", type=int, default=8, help="randomised plates of the experiment (>= 1)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the plate ensemble (>= 0)")
    ap.add_argument("--modal", action="store_true", help="design with all patches on the modal plate in the search")
    ap.add_argument("--states", type=int, default=None, help="trim states (default: the config's)")
    ap.add_argument("--sensor-error", type=float, default=None, help="sensor error at the patch, K (default: config)")
    ap.add_argument("--design-only", action="store_true", help="the design and its modal state checks only")
    args = ap.parse_args(argv)
    if args.n_members < 1 or args.seed < 0:
        ap.error(f"--n-members must be >= 1 and --seed >= 0; got {args.n_members}, {args.seed}")
    if args.states is not None and args.states < 1:
        ap.error(f"--states must be >= 1; got {args.states}")
    if args.sensor_error is not None and not args.sensor_error >= 0:
        ap.error(f"--sensor-error must be >= 0 K; got {args.sensor_error}")

    import dataclasses

    cfg = benchmark_config()
    change = {k: val for k, val in (("states", args.states), ("sensor_error", args.sensor_error)) if val is not None}
    cfg = dataclasses.replace(cfg, compensation=dataclasses.replace(cfg.compensation, **change))
    tg = compute_targets(cfg)
    dh = dhost.DriftingHost.from_targets(cfg, tg, 0)
    f_cut = modal_cutoff(cfg.opamp.GBW * cfg.stability.gbw_spread)
    src0 = plate_source_matrix(cfg.plate, list(tg.patches), f_cut=f_cut, **tg.patch_values())
    st = dhost.AsBuiltSettings.from_config(cfg, modal_source=src0 if args.modal else None)
    t0 = time.perf_counter()
    res = cm.compensate(dh, cfg.compensation, st)
    plan = sch.schedule_plan(len(res.shunts), cfg.compensation.drift, 0.0, cfg.compensation.steps)
    print(
        f"{res.name}, sensor +/-{cfg.compensation.sensor_error:g} K: worst {res.worst:.2%} "
        f"(at {res.worst_drift:+.2%}), nominal {res.nominal:.2%}, residual {res.design_drift:.2%} "
        f"({time.perf_counter() - t0:.0f} s)"
    )
    if args.design_only:
        checks = sch.modal_state_checks(res, dh, cfg.compensation, st, src0, tg.patches)
        bad = [k for k, _, c in checks if not c.stable]
        print(
            f"every state with all {len(tg.patches)} patches on the modal plate over its cell: "
            + ("stable" if not bad else f"NOT stable (states {bad})")
            + f"; schedule {'safe' if res.stable else 'NOT safe'}"
        )
        return 0
    fixed = _recommended()
    n = len(tg.patches)
    f = np.arange(10.0, cfg.band.f_max + 1.0, 2.0)
    opts = ExperimentOptions(n_members=args.n_members, seed=args.seed)
    for delta in (-cfg.compensation.drift, 0.0, cfg.compensation.drift):
        k = next(i for i, (a, b) in enumerate(plan.selections) if a - 1e-12 <= delta <= b + 1e-12)
        em = dh.electromechanics_at(delta)
        vals = {"Cp": [em.capacitance_blocked] * n, "gamma": [em.gamma] * n, "stiffness": [em.stiffness] * n}
        t = time.perf_counter()
        src = plate_source_matrix(cfg.plate, list(tg.patches), f_cut=None, basis=src0.basis, **vals)
        chk = modal_as_built_check(
            cfg.plate,
            None,
            res.shunts[k],
            drift=res.design_drift,
            margin=st.margin,
            A0=st.A0,
            GBW=st.GBW,
            spread=st.spread,
            source=src,
            leak=st.leak,
        )
        t_modal = time.perf_counter() - t
        fr = {}
        for label, sh in (("state", res.shunts[k]), ("fixed", fixed)):
            r = energy_ratio_experiment(
                cfg.plate, list(tg.patches), realise(sh, A0=st.A0, GBW=st.GBW), f, options=opts, **vals
            )
            fr[label] = r.fraction_of_eq6()
        print(
            f"drift {delta:+.1%} (state {k}, gain {res.gains[k]:.4f}): six patches on the modal plate "
            f"(modes to {f_cut:g} Hz) {chk.status}, further drift {format_drift_range(chk.drift_range)} "
            f"(needs +/-{res.design_drift + st.margin:.2%}; {t_modal:.0f} s); virtual experiment "
            f"({args.n_members} plates): {fr['state']:.1%} of Eq. (6) compensated, {fr['fixed']:.1%} fixed"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
