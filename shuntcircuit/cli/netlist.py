"""``shuntcircuit netlist``: write ngspice netlists of the Eq. (38) shunt (values on the command line or Table 1)."""

from __future__ import annotations

import argparse


def add_parser(subparsers) -> None:
    """Register the ``netlist`` sub-command (ngspice netlists of Eq. (38) shunts) on ``subparsers``."""
    p = subparsers.add_parser(
        "netlist",
        help="write ngspice netlists (.subckt SHUNT_<name> a b) of an Eq. (38) shunt or of the paper's Table 1",
        description="Write ngspice netlists of the paper's Eq. (38) shunt Cn | ((Ro | Lo1) + Co + Lo2). "
        "Values in SI or SPICE notation (e.g. 2.755k, -98.02n). Either --table1 DIR (the six "
        "circuits of Table 1, nic and passive forms) or all five values and --out. Write negative values "
        "with '=', e.g. --Co=-98.02n.",
    )
    p.add_argument("--table1", metavar="DIR", help="write P1..P6.cir (nic, ideal op-amps) and P<k>_passive.cir")
    for key, unit in (("Ro", "ohm"), ("Lo1", "H"), ("Co", "F"), ("Lo2", "H"), ("Cn", "F")):
        p.add_argument(f"--{key}", metavar="VALUE", help=f"{key} in {unit}")
    p.add_argument("--name", default="SHUNT1", help="subcircuit name suffix: .subckt SHUNT_<name> (default SHUNT1)")
    p.add_argument(
        "--out",
        metavar="PATH",
        help="output netlist file (with --form both: the nic file; the passive one gets a _passive suffix)",
    )
    p.add_argument("--form", choices=("nic", "passive", "both"), default="nic")
    p.add_argument("--opamp", choices=("ideal", "single-pole"), default="ideal")
    p.add_argument("--A0", metavar="VALUE", help="single-pole op-amp DC gain")
    p.add_argument("--GBW", metavar="VALUE", help="single-pole op-amp gain-bandwidth product, Hz")
    p.add_argument("--R1", metavar="VALUE", default="10k", help="NIC resistor R1, ohm (default 10k)")
    p.add_argument("--R2", metavar="VALUE", default="10k", help="NIC resistor R2, ohm (default 10k)")
    p.add_argument("--rails", nargs=2, metavar=("VNEG", "VPOS"), help="op-amp output rails, V (single-pole)")
    p.add_argument("--ilim", metavar="VALUE", help="op-amp output current limit, A (single-pole)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``shuntcircuit netlist`` on the parsed ``args``; returns the exit status (ValueError on bad input)."""
    from pathlib import Path

    from shuntcircuit.circuits import eq38
    from shuntcircuit.spice.reader import parse_value
    from shuntcircuit.spice.writer import write_netlist, write_table1

    keys = ("Ro", "Lo1", "Co", "Lo2", "Cn")
    given = {k: getattr(args, k) for k in keys if getattr(args, k) is not None}
    if args.table1:
        if given or args.out:
            raise ValueError("--table1 writes the paper's values; do not combine it with element values or --out")
        for path in write_table1(args.table1):
            print(path)
        return 0
    missing = [k for k in keys if k not in given]
    if missing:
        raise ValueError(
            f"give --table1 DIR, or all of --Ro --Lo1 --Co --Lo2 --Cn; missing: {', '.join('--' + k for k in missing)}"
        )
    if not args.out:
        raise ValueError("--out PATH is required with element values")
    op = eq38(**{k: parse_value(given[k], k) for k in keys})
    kw = dict(R1=parse_value(args.R1, "R1"), R2=parse_value(args.R2, "R2"))
    if args.A0 is not None:
        kw["A0"] = parse_value(args.A0, "A0")
    if args.GBW is not None:
        kw["GBW"] = parse_value(args.GBW, "GBW")
    if args.rails is not None:
        kw["rails"] = (parse_value(args.rails[0], "VNEG"), parse_value(args.rails[1], "VPOS"))
    if args.ilim is not None:
        kw["ilim"] = parse_value(args.ilim, "ilim")
    generator = "shuntcircuit netlist (command line values)"
    out = Path(args.out)
    if args.form in ("nic", "both"):
        print(write_netlist(op, out, args.name, form="nic", opamp=args.opamp, generator=generator, **kw))
    if args.form in ("passive", "both"):
        ppath = out if args.form == "passive" else out.with_name(out.stem + "_passive" + out.suffix)
        pname = args.name if args.form == "passive" else f"{args.name}_passive"
        print(write_netlist(op, ppath, pname, form="passive", generator=generator))
    return 0
