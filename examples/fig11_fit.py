"""Fig. 11 analogue: fit the paper's Eq. (38) circuit to the optimal shunt impedance of patch P1.

Default: the embedded benchmark (aluminium plate 1.2 x 1.0 x 0.0015 m, PZT-5A patch 50 x 50 x 0.2 mm at
(0.3, 0.33) m), target Eq. (22) over f(MOF = 2) .. 3 kHz, Cn = -1.02 Cb (``target.blocked_capacitance``).
With ``--paper`` (or when ``shuntcircuit.transducer.target`` is not available) the target is instead the paper's own
Table 1 P1 circuit over 190 Hz .. 3 kHz, which the fit must reproduce exactly.

Usage::

    python examples/fig11_fit.py [--out build/examples] [--paper] [--points 400]

Writes ``fig11_fit.png`` (atomically) to ``--out`` and prints the fitted values and errors.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from shuntcircuit.circuits import eq38
from shuntcircuit.circuits.fitting import PAPER_TABLE1_P1, default_cn, fit_eq38


def benchmark_p1_target(points: int):
    """Frequencies (Hz), Eq. (22) target (ohm) and Cn (F) of the benchmark's patch P1."""
    from shuntcircuit.mechanics.plate import PatchGeometry, Plate
    from shuntcircuit.transducer import piezo, target

    plate = Plate(Lx=1.2, Ly=1.0, h=1.5e-3, E=70e9, nu=0.33, rho=2700.0, eta=0.04)
    patch = piezo.Patch(geometry=PatchGeometry(0.3, 0.33, 0.05), material=piezo.PZT5A, thickness=0.2e-3)
    f = np.geomspace(plate.frequency_at_mof(2.0), 3000.0, points)
    Cn = default_cn(target.blocked_capacitance(plate, patch))
    return f, target.optimal_shunt_impedance(plate, patch, f), Cn


def paper_p1_target(points: int):
    """Frequencies (Hz), the Table 1 P1 Eq. (38) curve (ohm) and its Cn (F)."""
    f = np.geomspace(190.0, 3000.0, points)
    return f, eq38(**PAPER_TABLE1_P1).impedance(f), PAPER_TABLE1_P1["Cn"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("build/examples"), help="output directory")
    ap.add_argument("--paper", action="store_true", help="fit the paper's Table 1 P1 curve instead")
    ap.add_argument("--points", type=int, default=400, help="number of log-spaced frequencies")
    args = ap.parse_args(argv)

    use_paper = args.paper
    f, Z, Cn = paper_p1_target(args.points) if use_paper else benchmark_p1_target(args.points)
    what = "paper Table 1 P1 curve" if use_paper else "benchmark patch P1, Eq. (22) target"

    res = fit_eq38(f, Z, Cn)
    print(f"{what}:")
    print(res.summary())

    from shuntcircuit.plots.fitting import plot_fit, save_figure

    fig = plot_fit(
        res,
        title=f"Fig. 11 analogue: {what}",
        target_label="target (Table 1 P1 curve)" if use_paper else "target, Eq. (22)",
    )
    out = save_figure(fig, args.out / "fig11_fit.png")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
