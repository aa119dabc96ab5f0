"""``shuntcircuit netlist``: write ngspice netlists of the Eq. (38) shunt (values on the command line or Table 1)."""

from __future__ import annotations

import argparse

# options besides the element values; the last ones set the NIC realisation, the op-amp ones its op-amps
OPAMP_SETTINGS = ("A0", "GBW", "rails", "ilim")
SETTINGS = ("name", "out", "form", "opamp", "R1", "R2", *OPAMP_SETTINGS)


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
    p.add_argument(
        "config",
        nargs="?",
        help="a design TOML: write the Eq. (38) fit of every patch, one <name>_fit.cir each in --out DIR (no "
        "search; the file says whether the fit is stable)",
    )
    p.add_argument("--table1", metavar="DIR", help="write P1..P6.cir (nic, ideal op-amps) and P<k>_passive.cir")
    for key, unit in (("Ro", "ohm"), ("Lo1", "H"), ("Co", "F"), ("Lo2", "H"), ("Cn", "F")):
        p.add_argument(f"--{key}", metavar="VALUE", help=f"{key} in {unit}")
    p.add_argument("--name", default=None, help="subcircuit name suffix: .subckt SHUNT_<name> (default SHUNT1)")
    p.add_argument(
        "--out",
        metavar="PATH",
        help="output netlist file (with --form both: the nic file; the passive one gets a _passive suffix)",
    )
    p.add_argument("--form", choices=("nic", "passive", "both"), default=None, help="default nic")
    p.add_argument("--opamp", choices=("ideal", "single-pole"), default=None, help="NIC op-amps (default ideal)")
    p.add_argument("--A0", metavar="VALUE", help="single-pole op-amp DC gain")
    p.add_argument("--GBW", metavar="VALUE", help="single-pole op-amp gain-bandwidth product, Hz")
    p.add_argument("--R1", metavar="VALUE", default=None, help="NIC resistor R1, ohm (default 10k)")
    p.add_argument("--R2", metavar="VALUE", default=None, help="NIC resistor R2, ohm (default 10k)")
    p.add_argument("--rails", nargs=2, metavar=("VNEG", "VPOS"), help="op-amp output rails, V (single-pole)")
    p.add_argument("--ilim", metavar="VALUE", help="op-amp output current limit, A (single-pole)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``shuntcircuit netlist`` on the parsed ``args``; returns the exit status (ValueError on bad input)."""
    from pathlib import Path

    from shuntcircuit.circuits import eq38
    from shuntcircuit.cli._checks import output_dir, output_file
    from shuntcircuit.spice.reader import parse_value
    from shuntcircuit.spice.writer import write_netlist, write_table1

    keys = ("Ro", "Lo1", "Co", "Lo2", "Cn")
    given = {k: getattr(args, k) for k in keys if getattr(args, k) is not None}
    if args.config:
        return _per_patch(args, [f"--{k}" for k in (*keys, *SETTINGS[2:], "table1") if getattr(args, k) is not None])
    if args.table1:
        extra = [f"--{k}" for k in (*keys, *SETTINGS) if getattr(args, k) is not None]
        if extra:
            raise ValueError(
                f"--table1 writes the paper's six circuits as they are; it takes none of {', '.join(extra)}"
            )
        output_dir(args.table1, "--table1")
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
    form, opamp, name = args.form or "nic", args.opamp or "ideal", args.name or "SHUNT1"
    _refuse_ignored(args, form, opamp)
    output_file(args.out, "--out")
    op = eq38(**{k: parse_value(given[k], k) for k in keys})
    kw = dict(R1=parse_value(args.R1 or "10k", "R1"), R2=parse_value(args.R2 or "10k", "R2"))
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
    if form in ("nic", "both"):
        print(write_netlist(op, out, name, form="nic", opamp=opamp, generator=generator, **kw))
    if form in ("passive", "both"):
        ppath = out if form == "passive" else out.with_name(out.stem + "_passive" + out.suffix)
        pname = name if form == "passive" else f"{name}_passive"
        print(write_netlist(op, ppath, pname, form="passive", generator=generator))
    return 0


def _per_patch(args: argparse.Namespace, extra: list[str]) -> int:
    """``shuntcircuit netlist CONFIG --out DIR``: the targets and Eq. (38) fits of the config, one netlist per
    patch (NIC form, the config's op-amp model), without the search."""
    from pathlib import Path

    from shuntcircuit._io import write_text_atomic
    from shuntcircuit.cli._checks import input_file, output_dir
    from shuntcircuit.config import load_config
    from shuntcircuit.design.job import design

    if extra:
        raise ValueError(f"CONFIG writes each patch's fitted netlist; it takes none of {', '.join(extra)}")
    if not args.out:
        raise ValueError("--out DIR is required with CONFIG")
    cfg = load_config(input_file(args.config, "config"))
    out = output_dir(args.out, "--out")
    result = design(cfg, spice=False, recommend=False)
    for p in result.patches:
        print(write_text_atomic(Path(out) / f"{p.name}_fit.cir", p.netlist_text("fit")))
    return 0


def _refuse_ignored(args: argparse.Namespace, form: str, opamp: str) -> None:
    """Refuse options that would be silently ignored: op-amp settings with ideal op-amps, NIC settings with the
    passive form.

    Raises
    ------
    ValueError
        Naming the ignored options and what they need.
    """
    if form == "passive":
        extra = [f"--{k}" for k in SETTINGS[3:] if getattr(args, k) is not None]
        if extra:
            raise ValueError(
                f"{', '.join(extra)} set the NIC realisation; --form passive has none (use --form nic or both)"
            )
    elif opamp == "ideal":
        extra = [f"--{k}" for k in OPAMP_SETTINGS if getattr(args, k) is not None]
        if extra:
            raise ValueError(f"{', '.join(extra)} apply only with --opamp single-pole (the op-amps are ideal)")
