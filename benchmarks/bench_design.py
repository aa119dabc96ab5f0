"""Wall time of the whole ``shuntcircuit design`` job on the built-in benchmark, stage by stage.

Measured in one run, side by side:

* the full job (targets, Eq. 38 fits, stability, stable-design search and the set as built, netlists, ngspice
  AC check): the default ``shuntcircuit design``;
* the job as it ran by default before the drift compensation became its own step: the same plus
  :func:`~shuntcircuit.design.job.compensate` (``shuntcircuit compensate``), as a ratio to the default;
* the same job without the stable-design search (the paper's workflow plus our checks);
* one 50-member Monte Carlo of the finite plates (what the infinite-plate target saves per patch);
* the cost growth with the number of patches: the job on 1, 3, 6 and 12 identical patches of the benchmark
  (patches on a grid over the plate), with and without the search (``--patches`` to choose).

Goal: full job < 20 s on a 2-core machine, after installation.
Run: python benchmarks/bench_design.py [--patches 1 3 6 12]
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
import time

import numpy as np

from shuntcircuit.config import PatchSpec, benchmark_config
from shuntcircuit.design.job import compensate
from shuntcircuit.design.job import design as run_design
from shuntcircuit.mechanics.mobility import line_moment_mobility_ensemble, line_moment_mobility_infinite
from shuntcircuit.mechanics.plate import PatchGeometry

GOAL_S = 20.0


def grid_config(cfg, n: int):
    """The benchmark with ``n`` identical patches on a regular grid (rows of up to four)."""
    cols = min(n, 4)
    rows = -(-n // cols)
    spec = cfg.patches[0]
    pats = []
    for i in range(n):
        r, c = divmod(i, cols)
        g = PatchGeometry((c + 1) * cfg.plate.Lx / (cols + 1), (r + 1) * cfg.plate.Ly / (rows + 1), spec.geometry.a)
        pats.append(PatchSpec(f"P{i + 1}", g, spec.thickness))
    return dataclasses.replace(cfg, patches=tuple(pats))


def growth(cfg, counts) -> None:
    print(f"\n{'patches':>8}{'full job (s)':>14}{'no search (s)':>15}{'search (s)':>12}  recommended")
    for n in counts:
        c = grid_config(cfg, n)
        t = time.perf_counter()
        full = run_design(c, netlist_dir=None, spice=False)
        t_full = time.perf_counter() - t
        t = time.perf_counter()
        run_design(c, netlist_dir=None, spice=False, recommend=False)
        t_plain = time.perf_counter() - t
        ok = all(d.recommended is not None for d in full.patches)  # without it the later stages do not run
        print(f"{n:>8}{t_full:>14.2f}{t_plain:>15.2f}{full.timings['recommend']:>12.2f}  {'yes' if ok else 'NO'}")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--patches", type=int, nargs="*", default=[1, 3, 6, 12], help="patch counts of the growth table")
    args = ap.parse_args(argv)
    cfg = benchmark_config()
    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        full = run_design(cfg, netlist_dir=tmp)
        t_full = time.perf_counter() - t
        t = time.perf_counter()
        compensate(full)
        t_comp = time.perf_counter() - t
        t = time.perf_counter()
        plain = run_design(cfg, netlist_dir=tmp, recommend=False)
        t_plain = time.perf_counter() - t

    f = np.geomspace(cfg.band.f_min, cfg.band.f_max, cfg.band.points)
    g = cfg.patches[0].geometry
    t = time.perf_counter()
    line_moment_mobility_infinite(cfg.plate, g, f)
    t_inf = time.perf_counter() - t
    t = time.perf_counter()
    line_moment_mobility_ensemble(cfg.plate, g, f, n=cfg.ensemble.n, seed=0, compare_infinite=False)
    t_mc = time.perf_counter() - t

    print(f"benchmark design '{cfg.name}': {len(cfg.patches)} patches, {cfg.band.points} frequencies")
    print(f"{'stage':<12}{'full job (s)':>14}{'no search (s)':>15}")
    for k in full.timings:
        print(f"{k:<12}{full.timings[k]:>14.3f}{plain.timings.get(k, float('nan')):>15.3f}")
    print(
        f"wall time: full {t_full:.2f} s, without the stable-design search {t_plain:.2f} s "
        f"(ratio {t_full / t_plain:.1f}); goal {GOAL_S:.0f} s: {'met' if t_full < GOAL_S else 'NOT met'} "
        f"({t_full / GOAL_S:.2f} of the goal)"
    )
    print(
        f"with the drift compensation (the former default): {t_full + t_comp:.2f} s; the default job takes "
        f"{t_full / (t_full + t_comp):.2f} of it"
    )
    print(
        f"Y_L per patch: infinite plate {1e3 * t_inf:.2f} ms vs {cfg.ensemble.n}-member Monte Carlo "
        f"{1e3 * t_mc:.1f} ms (ratio {t_mc / t_inf:.0f})"
    )
    if args.patches:
        growth(cfg, args.patches)


if __name__ == "__main__":
    main()
