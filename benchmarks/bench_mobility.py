"""Infinite-plate line-moment mobility vs the finite-plate Monte Carlo, timed side by side in one run.

Benchmark plate (aluminium 1.2 x 1.0 x 0.0015 m, eta = 0.04), patch P1 (50 mm at (0.3, 0.33) m), the same
400 log-spaced frequencies 50 Hz - 3 kHz for every method:

* ``line_moment_mobility_infinite`` (the paper's estimate, Eq. 27);
* ``line_moment_mobility_ensemble(n=50, randomisation="perturbation")`` (modal sums with static residual,
  converged to 1e-3, vectorised over frequency);
* the same with ``randomisation="masses"`` (the paper's Eq. 12, exact modal reanalysis per member).

Goals: infinite <= 10 ms; perturbation Monte Carlo <= 2 s; ratio (Monte Carlo / infinite) >= 100 (the paper
reports ~40 against its own Monte Carlo). Best of ``--repeat`` runs (default 3; masses: 1 run).

Run: python benchmarks/bench_mobility.py [--repeat N] [--no-masses]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from shuntcircuit.mechanics.mobility import line_moment_mobility_ensemble, line_moment_mobility_infinite
from shuntcircuit.mechanics.plate import PatchGeometry, Plate

PLATE = Plate(Lx=1.2, Ly=1.0, h=1.5e-3, E=70e9, nu=0.33, rho=2700.0, eta=0.04)
PATCH = PatchGeometry(x=0.3, y=0.33, a=0.05)
F = np.geomspace(50.0, 3000.0, 400)


def best(fn, repeat: int):
    """Best wall time of ``repeat`` runs (the machine may be shared), and the last result."""
    times, out = [], None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return min(times), out


def _load() -> str:
    try:
        import os

        return " ".join(f"{x:.1f}" for x in os.getloadavg())
    except (AttributeError, OSError):  # pragma: no cover - not on every platform
        return "n/a"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--no-masses", action="store_true", help="skip the (slower) mass-loaded ensemble")
    args = ap.parse_args(argv)

    # first call for a new patch size builds the patch's distance moments (cached): time it separately
    t_cold = time.perf_counter()
    line_moment_mobility_infinite(PLATE, PATCH, F)
    t_cold = time.perf_counter() - t_cold
    t_inf, _ = best(lambda: line_moment_mobility_infinite(PLATE, PATCH, F), max(args.repeat, 10))

    def mc(randomisation):
        return line_moment_mobility_ensemble(
            PLATE, PATCH, F, n=50, seed=0, randomisation=randomisation, compare_infinite=False
        )

    t_mc, ens = best(lambda: mc("perturbation"), args.repeat)
    y_inf = line_moment_mobility_infinite(PLATE, PATCH, F)
    from shuntcircuit.mechanics.mobility.ensemble import agreement

    agr = agreement(F, ens.mean, y_inf, PLATE.frequency_at_mof(2.0))
    print(
        f"benchmark plate, patch 50 mm at (0.3, 0.33) m, {F.size} frequencies 50 Hz - 3 kHz "
        f"(best wall time of {args.repeat} runs; load average {_load()})"
    )
    print(
        f"infinite plate Y_L           : {t_inf * 1e3:8.2f} ms   (goal <= 10 ms; first call for this patch "
        f"size, imports included: {t_cold * 1e3:.1f} ms)"
    )
    print(f"Monte Carlo, perturbation x50: {t_mc * 1e3:8.1f} ms   (goal <= 2000 ms)")
    print(f"ratio Monte Carlo / infinite : {t_mc / t_inf:8.1f}      (goal >= 100; paper ~40)")
    print(
        f"agreement f >= {agr.f_lo:.1f} Hz      : mean |rel. diff.| Re {agr.rel_re:.3f}, Im {agr.rel_im:.3f}; "
        f"bias Re {agr.bias_re:+.4f}, Im {agr.bias_im:+.4f}"
    )
    if not args.no_masses:
        t_m, ens_m = best(lambda: mc("masses"), 1)
        agr_m = agreement(F, ens_m.mean, y_inf, PLATE.frequency_at_mof(2.0))
        print(f"Monte Carlo, masses x50      : {t_m * 1e3:8.1f} ms   (ratio to infinite {t_m / t_inf:.0f})")
        print(
            f"agreement (masses)           : mean |rel. diff.| Re {agr_m.rel_re:.3f}, Im {agr_m.rel_im:.3f}; "
            f"bias Re {agr_m.bias_re:+.4f}, Im {agr_m.bias_im:+.4f}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
