"""Fig. 3 analogue: energy ratio E0/Ec of Eq. (6) for N = 1, 2, 4, 6 optimal controllers.

Plate: the embedded benchmark (aluminium 1.2 x 1.0 x 0.0015 m, eta = 0.04, MOF = 2 near 195 Hz). Also prints
the bound in dB at a few frequencies and, for patch P1 of the benchmark, the absorbed-power efficiency of the
ideal Eq. (22) target (1 by construction) next to a plain resistor matched to |Z_s| (for scale).

Usage::

    python examples/fig3_energy_ratio.py [--out build/examples]

Writes ``fig3_energy_ratio.png`` (atomically) to ``--out``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from shuntcircuit.mechanics.plate import PatchGeometry, Plate
from shuntcircuit.transducer import piezo, sea, target


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("build/examples"), help="output directory")
    args = ap.parse_args(argv)

    plate = Plate(Lx=1.2, Ly=1.0, h=1.5e-3, E=70e9, nu=0.33, rho=2700.0, eta=0.04)
    f_mof2 = plate.frequency_at_mof(2.0)
    print(f"benchmark plate: MOF = 2 at {f_mof2:.1f} Hz")
    fp = np.array([f_mof2, 500.0, 1000.0, 3000.0])
    print("   f (Hz)    MOF   " + "  ".join(f"N={n}: dB" for n in (1, 2, 4, 6)))
    for fi in fp:
        row = [10 * np.log10(sea.energy_ratio_bound(plate, fi, n)) for n in (1, 2, 4, 6)]
        print(f"{fi:9.1f} {float(plate.modal_overlap(fi)):6.2f}   " + "  ".join(f"{x:8.3f}" for x in row))

    patch = piezo.Patch(geometry=PatchGeometry(0.3, 0.33, 0.05), material=piezo.PZT5A, thickness=0.2e-3)
    f = np.geomspace(f_mof2, 3000.0, 200)
    Ys = target.source_admittance(plate, patch, f)
    eff_opt = target.absorbed_power_efficiency(Ys, 1 / target.optimal_shunt_impedance(plate, patch, f))
    eff_r = target.absorbed_power_efficiency(Ys, np.full(f.shape, np.mean(np.abs(Ys))))
    print(
        f"patch P1: efficiency of the Eq. (22) target = {eff_opt.min():.6f}..{eff_opt.max():.6f}; "
        f"of a plain resistor 1/mean|Y_s| = {np.mean(eff_r):.3g} (band mean)"
    )

    from shuntcircuit.plots.fitting import save_figure
    from shuntcircuit.plots.target import plot_energy_ratio

    fig = plot_energy_ratio(plate)
    out = save_figure(fig, args.out / "fig3_energy_ratio.png")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
