"""Fig. 8 analogue: line-moment mobility of randomised finite plates vs the infinite-plate estimate.

Benchmark plate (aluminium 1.2 x 1.0 x 0.0015 m, eta = 0.04, MOF = 2 near 195 Hz), 50 mm patch P1 at
(0.3, 0.33) m by default, 400 log-spaced frequencies 50 Hz - 3 kHz, 50 members. Prints the agreement statistic
(band f >= f(MOF = 2)) and writes ``fig8_mobility.png`` (atomically) to ``--out``.

Usage::

    python examples/fig8_mobility.py [--out build/examples] [--patch P1] [--n 50] [--seed 0]
                                     [--randomisation perturbation|masses]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from shuntcircuit.config import benchmark_config
from shuntcircuit.mechanics.mobility import line_moment_mobility_ensemble


def main(argv=None) -> int:
    cfg = benchmark_config()
    names = [p.name for p in cfg.patches]
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("build/examples"), help="output directory")
    ap.add_argument("--patch", default=names[0], choices=names, help="benchmark patch")
    ap.add_argument("--n", type=int, default=cfg.ensemble.n, help="ensemble size")
    ap.add_argument("--seed", type=int, default=cfg.ensemble.seed)
    ap.add_argument("--randomisation", default=cfg.ensemble.randomisation, choices=("perturbation", "masses"))
    args = ap.parse_args(argv)

    plate = cfg.plate
    patch = next(p for p in cfg.patches if p.name == args.patch).geometry
    f = np.geomspace(cfg.band.f_min, cfg.band.f_max, cfg.band.points)
    ens = line_moment_mobility_ensemble(plate, patch, f, n=args.n, seed=args.seed, randomisation=args.randomisation)
    a = ens.agreement
    print(f"{args.patch} at ({patch.x}, {patch.y}) m, {patch.a * 1e3:.0f} mm, {args.randomisation}, n = {ens.n}")
    print(
        f"band {a.f_lo:.1f} - {a.f_hi:.0f} Hz ({a.n_freq} points): mean |relative difference| "
        f"Re {a.rel_re:.3f}, Im {a.rel_im:.3f}; bias of band means Re {a.bias_re:+.3f}, Im {a.bias_im:+.3f}"
    )

    from shuntcircuit.plots.mobility import plot_fig8, save_figure

    fig = plot_fig8(
        ens, title=f"Benchmark plate, patch {args.patch}: line-moment mobility ({args.randomisation}, n = {ens.n})"
    )
    out = save_figure(fig, args.out / "fig8_mobility.png")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
