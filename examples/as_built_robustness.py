"""How robust is the recommended benchmark shunt as built? Plate scatter and component tolerances.

The design job accepts a shunt when, realised with NICs on ideal and single-pole op-amps (GBW 0.5-2 MHz), it
stays stable for every Cp drift in +/-5.2 % on the infinite plate and with all six patches on the
benchmark's modal plate. This script asks what that leaves for what the job does not model:

1. plate scatter: the same six shunts on randomised simply supported plates (aspect ratio scattered at
   constant area, as the virtual experiment; modes to 48 kHz), the exact drift range of each member;
2. component tolerances: every network element (Ro, Lo1, Lo2, |Co|, |Cn|) and both NIC gain resistors drawn
   uniformly within +/-tol, one patch on the infinite plate, the fraction of draws that still cover +/-5 %
   and the spread of the drift bounds.

Reproducible (``--seed``). Prints a table; writes nothing. Usage::

    python examples/as_built_robustness.py [--members 8] [--draws 200] [--tol 0.001 0.003 0.01] [--seed 0]
                                          [--netlists netlists/benchmark]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from shuntcircuit.config import OpampOptions, StabilityOptions, benchmark_config
from shuntcircuit.design.host import host_model
from shuntcircuit.design.robust import _eq38_as_built
from shuntcircuit.design.targets import compute_targets
from shuntcircuit.design.verify import recommend_shunts
from shuntcircuit.mechanics.plate import randomised_plates
from shuntcircuit.spice.reader import read_oneport
from shuntcircuit.stability.as_built import MODAL_FCUT, modal_as_built_check
from shuntcircuit.stability.nyquist import nyquist_check


def recommended(cfg, netlists=None):
    """The design job's recommendation for patch P1 and its host model: read from the netlists the job wrote
    (``netlists``: the folder with ``P1_passive.cir``), or found by running the job's search and verification
    stages (:func:`shuntcircuit.design.verify.recommend_shunts`)."""
    patches = cfg.piezo_patches()
    if netlists is not None:
        path = Path(netlists) / "P1_passive.cir"
        shunt = read_oneport(path.read_text(encoding="ascii"), "SHUNT_P1")
        host = host_model(
            cfg.plate, patches[0], (cfg.plate.frequency_at_mof(2.0), cfg.band.f_max), n_patches=len(patches)
        )
        return host, shunt
    rec = recommend_shunts(cfg, compute_targets(cfg))
    if rec.recommended[0] is None:
        raise SystemExit("the design job found no stable design for P1")
    return rec.reports[0].host, rec.recommended[0].oneport


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--members", type=int, default=8, help="randomised plates (default 8)")
    ap.add_argument("--draws", type=int, default=200, help="component-tolerance draws (default 200)")
    ap.add_argument(
        "--tol",
        type=float,
        nargs="+",
        default=[0.001, 0.003, 0.01],
        help="relative component tolerances (default 0.001 0.003 0.01)",
    )
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument(
        "--netlists",
        default=None,
        metavar="DIR",
        help="read the recommended P1 design from DIR/P1_passive.cir (the design job's netlists, e.g. "
        "netlists/benchmark) instead of running the design search",
    )
    args = ap.parse_args(argv)
    if args.members < 0 or args.draws < 0 or not all(0 <= t < 0.5 for t in args.tol):
        raise SystemExit("--members and --draws must be >= 0 and 0 <= --tol < 0.5")
    cfg = benchmark_config()
    host, sh = recommended(cfg, args.netlists)
    print("recommended:", {k: float(f"{x:.5g}") for k, x in sh.values().items()})

    print(
        f"\n1. plate scatter: {args.members} randomised plates, six patches, modes to {MODAL_FCUT:g} Hz, "
        "single-pole op-amps GBW 0.5, 1, 2 MHz"
    )
    patches = cfg.piezo_patches()
    lows, highs = [], []
    for i, pl in enumerate(randomised_plates(cfg.plate, args.members, seed=args.seed)):
        chk = modal_as_built_check(pl, patches, sh)
        lo, hi = chk.drift_range if chk.drift_range is not None else (np.nan, np.nan)  # nan: no stable range
        lows.append(lo)
        highs.append(hi)
        print(
            f"  member {i:2d}: Lx {pl.Lx:.4f} m, Ly {pl.Ly:.4f} m: drift {lo:+.4f} .. {hi:+.4f}"
            f"{'' if chk.stable else '  (does not cover +/-5.2 %)'}"
        )
    if lows:
        lows, highs = np.array(lows), np.array(highs)
        print(
            f"  lower bound: mean {np.nanmean(lows):+.4f}, worst {np.nanmax(lows):+.4f}; upper bound: worst "
            f"{np.nanmin(highs):+.4f}; cover +/-5 %: {int(np.sum((lows < -0.05) & (highs > 0.05)))} of {lows.size}"
        )

    print(
        "\n2. component tolerances (uniform; Ro, Lo1, Lo2, |Co|, |Cn|, NIC R1 and R2), one patch, infinite "
        "plate, single-pole op-amps GBW 0.5 and 1 MHz"
    )
    rng = np.random.default_rng(args.seed)
    src = host.nyquist_source()
    vals = sh.values()
    if not {"Ro", "Lo1", "Co", "Lo2", "Cn"} <= set(vals):
        print(f"  skipped: the study perturbs the elements of an Eq. (38) design; the recommended one is {sh}")
        return 0
    for tol in args.tol:
        lo_all, hi_all = [], []
        for _ in range(args.draws):
            v = {k: x * (1 + rng.uniform(-tol, tol)) for k, x in vals.items()}
            r1, r2 = 10e3 * (1 + rng.uniform(-tol, tol, 2))
            lo, hi = -np.inf, np.inf
            for gbw in (OpampOptions.GBW / StabilityOptions.gbw_spread, OpampOptions.GBW):
                t = _eq38_as_built(v, A0=OpampOptions.A0, GBW=gbw, R1=r1, R2=r2)
                res = nyquist_check(src, t, 1e9, Cp=host.Cp)
                a, b = res.drift_range if res.stable else (0.0, 0.0)
                lo, hi = max(lo, a), min(hi, b)
            lo_all.append(lo)
            hi_all.append(hi)
        if args.draws:
            lo_all, hi_all = np.array(lo_all), np.array(hi_all)
            ok = int(np.sum((lo_all < -0.05) & (hi_all > 0.05)))
            print(
                f"  +/-{tol:.2%}: {ok} of {args.draws} draws stable for every Cp drift in +/-5 %; drift bounds "
                f"5th-95th percentile: lower {np.percentile(lo_all, 95):+.4f} .. {np.percentile(lo_all, 5):+.4f}, "
                f"upper {np.percentile(hi_all, 5):+.4f} .. {np.percentile(hi_all, 95):+.4f}"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
