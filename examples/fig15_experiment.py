"""Fig. 15 analogue: the virtual experiment that replaces the paper's COMSOL model.

Twenty randomised simply supported plates (the benchmark's aspect ratio scattered by +/-10 % at constant area)
carry the six benchmark PZT-5A patches; rain-on-the-roof excitation; time-averaged plate energy open circuit
(E0) and with the ideal conjugate shunts (Ec). The ensemble mean of E0/Ec is compared with Eq. (6). The ideal
shunt is the exact per-frequency target: non-causal, no circuit builds it (see docs/coupled.md).

Usage::

    python examples/fig15_experiment.py [--out build/examples] [--n-members 20] [--seed 0]

Writes ``fig15_experiment.png`` (atomically) to ``--out``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from shuntcircuit.config import ExperimentOptions
from shuntcircuit.experiment.virtual import energy_ratio_experiment
from shuntcircuit.mechanics.plate import PatchGeometry, Plate
from shuntcircuit.transducer import piezo


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("build/examples"), help="output directory")
    ap.add_argument("--n-members", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)

    plate = Plate(Lx=1.2, Ly=1.0, h=1.5e-3, E=70e9, nu=0.33, rho=2700.0, eta=0.04)
    patches = [
        piezo.Patch(geometry=PatchGeometry(x, y, 0.05), material=piezo.PZT5A, thickness=0.2e-3)
        for y in (0.33, 0.67)
        for x in (0.3, 0.6, 0.9)
    ]
    f = np.arange(10.0, 3000.0 + 1.0, 2.0)
    res = energy_ratio_experiment(
        plate, patches, "optimal", f, options=ExperimentOptions(n_members=args.n_members, seed=args.seed)
    )
    print(f"MOF = 2 at {plate.frequency_at_mof(2.0):.1f} Hz; band averages over MOF > 2:")
    print(f"  ensemble mean E0/Ec      {res.band_average_db():.3f} dB")
    print(
        f"  Eq. (6), as printed      {res.band_average_db('eq6'):.3f} dB (mean / Eq. 6 = {res.fraction_of_eq6():.3f})"
    )
    print(
        f"  Eq. (6), SS modal density {res.band_average_db('eq6_ss'):.3f} dB "
        f"(mean / Eq. 6 = {res.fraction_of_eq6(reference='eq6_ss'):.3f})"
    )

    from shuntcircuit.plots.experiment import plot_experiment, save_figure

    out = save_figure(plot_experiment(res), args.out / "fig15_experiment.png")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
