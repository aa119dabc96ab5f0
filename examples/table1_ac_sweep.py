"""From Table 1 to an ngspice AC sweep: build Eq. (38) for patch P1, print its symbolic impedance, write its
netlists (nic and passive forms), run ngspice (shared library and batch) and plot Re/Im of Z against the
symbolic curve.

    python examples/table1_ac_sweep.py [--patch P1] [--out build/examples]

Writes <out>/<patch>.cir, <out>/<patch>_passive.cir and <out>/<patch>_ac_sweep.png. SI units (ohm, H, F, Hz).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np


def plot_impedance(f, curves, reference: str):
    """Re (left) and Im (middle) of impedances (ohm, ``curves``: label -> Z) against frequency (Hz), the first as a
    line, the others as markers, and ``|Z / Z_ref - 1|`` of the others (right)."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 3, figsize=(15, 4), constrained_layout=True)
    step = max(1, f.size // 40)
    for i, (label, z) in enumerate(curves.items()):
        for k, part in enumerate((np.real, np.imag)):
            if i == 0:
                ax[k].plot(f, part(z), "-", color="k", lw=1.4, label=label)
            else:
                ax[k].plot(f[::step], part(z)[::step], "ox+"[(i - 1) % 3], ms=5, mfc="none", label=label)
        if label != reference:
            ax[2].semilogy(f, np.maximum(np.abs(z / curves[reference] - 1), 1e-17), lw=1.2, label=label)
    for a, ylabel in zip(ax, ("Re Z (ohm)", "Im Z (ohm)", f"|Z / Z({reference}) - 1|"), strict=True):
        a.set_xscale("log")
        a.set_xlabel("frequency (Hz)")
        a.set_ylabel(ylabel)
        a.grid(True, which="both", alpha=0.3)
    ax[0].legend(fontsize="small")
    ax[2].legend(fontsize="small")
    return fig


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--patch", default="P1", help="Table 1 column (P1..P6)")
    ap.add_argument("--out", default="build/examples", help="output directory (default build/examples)")
    ap.add_argument("--points-per-decade", type=int, default=100)
    args = ap.parse_args(argv)

    import sympy

    from shuntcircuit.circuits import eq38
    from shuntcircuit.plots.fitting import save_figure
    from shuntcircuit.spice.runner import ac_impedance, log_grid
    from shuntcircuit.spice.writer import PAPER_TABLE1, write_netlist

    if args.patch not in PAPER_TABLE1:
        raise SystemExit(f"--patch must be one of {', '.join(PAPER_TABLE1)}; got {args.patch!r}")
    vals = PAPER_TABLE1[args.patch]
    shunt = eq38(**vals)
    print(f"{args.patch}: Eq. (38) with " + ", ".join(f"{k} = {v:g}" for k, v in vals.items()))
    print("Z(s) symbolic:", shunt.expr_symbolic)
    print("Z(s) with the values:", shunt.expr)

    out = Path(args.out)
    nic = write_netlist(
        shunt, out / f"{args.patch}.cir", args.patch, form="nic", generator="python examples/table1_ac_sweep.py"
    )
    passive = write_netlist(
        shunt,
        out / f"{args.patch}_passive.cir",
        f"{args.patch}_passive",
        form="passive",
        generator="python examples/table1_ac_sweep.py",
    )
    print(f"wrote {nic} and {passive}")

    f = log_grid(10.0, 10e3, args.points_per_decade)  # a grid ngspice sweeps in one 'ac dec'
    z_sym = sympy.lambdify(shunt.s, shunt.expr, "numpy")(2j * np.pi * f)
    z_nic = ac_impedance(nic, f"SHUNT_{args.patch}", f, runner="pyspice")
    z_pas = ac_impedance(passive, f"SHUNT_{args.patch}_passive", f, runner="batch")
    for label, z in (("ngspice nic form (PySpice)", z_nic), ("ngspice passive form (ngspice -b)", z_pas)):
        print(f"max |Z/Z_symbolic - 1| 10 Hz..10 kHz, {label}: {np.max(np.abs(z / z_sym - 1)):.2e}")

    fig = plot_impedance(
        f,
        {"symbolic Eq. (38)": z_sym, "ngspice, nic form (ideal op-amps)": z_nic, "ngspice, passive form": z_pas},
        reference="symbolic Eq. (38)",
    )
    fig.suptitle(f"Table 1 {args.patch}: shunt impedance, symbolic vs ngspice AC")
    png = save_figure(fig, out / f"{args.patch}_ac_sweep.png")
    print(f"wrote {png}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
