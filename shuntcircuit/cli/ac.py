"""``shuntcircuit ac``: ngspice AC sweep of a netlisted shunt; prints or writes Z(f) as CSV."""

from __future__ import annotations

import argparse

# most frequencies of one sweep (the sweep time grows with the count: 2e6 points took over a minute)
MAX_POINTS = 200_000


def add_parser(subparsers) -> None:
    """Register the ``ac`` sub-command (ngspice AC impedance sweep) on ``subparsers``."""
    p = subparsers.add_parser(
        "ac",
        help="AC impedance Z(f) of a two-terminal subcircuit with ngspice (CSV: f_Hz, re_ohm, im_ohm)",
        description="Run an ngspice AC sweep of a two-terminal subcircuit (1 A AC current into terminal a, "
        "b grounded) and print Z(f) = V/I as CSV. Values in SI or SPICE notation.",
    )
    p.add_argument("netlist", help="netlist file defining .subckt NAME a b (e.g. from 'shuntcircuit netlist')")
    p.add_argument("--subckt", help="subcircuit name (default: the only SHUNT_* subcircuit in the file)")
    p.add_argument("--fmin", default="10", help="lowest frequency, Hz (default 10)")
    p.add_argument("--fmax", default="10k", help="highest frequency, Hz (default 10k)")
    p.add_argument("--points", type=int, default=301, help=f"number of frequencies, 2..{MAX_POINTS} (default 301)")
    p.add_argument("--spacing", choices=("log", "lin"), default="log")
    p.add_argument("--runner", choices=("pyspice", "batch"), default="pyspice")
    p.add_argument("--csv", metavar="PATH", help="write the CSV here (atomically) instead of stdout")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``shuntcircuit ac`` on the parsed ``args``; returns the exit status (ValueError on bad input)."""
    import io

    import numpy as np

    from shuntcircuit import _validation as v
    from shuntcircuit._io import write_text_atomic
    from shuntcircuit.cli._checks import in_range, input_file, output_file
    from shuntcircuit.spice.reader import parse_value, read_netlist_checked
    from shuntcircuit.spice.runner import ac_impedance

    fmin = v.positive("--fmin", parse_value(args.fmin, "--fmin"), "Hz")
    fmax = v.positive("--fmax", parse_value(args.fmax, "--fmax"), "Hz")
    if not fmin < fmax:
        raise ValueError(f"need --fmin < --fmax (Hz); got --fmin {fmin!r}, --fmax {fmax!r}")
    in_range(args.points, "--points", 2, MAX_POINTS, "one ngspice sweep; split a longer one")
    input_file(args.netlist, "netlist")
    if args.csv:
        output_file(args.csv, "--csv")
    subckt = args.subckt
    if subckt is None:
        subs = read_netlist_checked(args.netlist)
        cands = [name for name, pins in subs.items() if name.startswith("shunt_") and len(pins) == 2]
        if len(cands) != 1:
            raise ValueError(
                f"{args.netlist}: cannot guess the subcircuit (candidates: {cands or 'none'}); pass --subckt NAME"
            )
        subckt = cands[0].upper()
    f = np.geomspace(fmin, fmax, args.points) if args.spacing == "log" else np.linspace(fmin, fmax, args.points)
    z = ac_impedance(args.netlist, subckt, f, runner=args.runner)
    buf = io.StringIO()
    buf.write("f_Hz,re_ohm,im_ohm\n")
    for fi, zi in zip(f, z, strict=True):
        buf.write(f"{float(fi)!r},{float(zi.real)!r},{float(zi.imag)!r}\n")
    if args.csv:
        print(write_text_atomic(args.csv, buf.getvalue()))
    else:
        print(buf.getvalue(), end="")
    return 0
