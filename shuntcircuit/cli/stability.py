"""``shuntcircuit stability NETLIST --cp VALUE [--subckt NAME] [--json] [--no-spice] [--decay-margin RATE]``.

Reads the shunt subcircuit of a SPICE netlist (untrusted: whitelist-parsed, see
:mod:`shuntcircuit.spice.reader`), puts it on a blocked patch of capacitance ``--cp`` (F, SI or SPICE
notation such as ``90.86n``) and prints the stability verdict. Exit status: 0 stable, 1 unstable,
3 marginal or unconfirmed (never reported as stable), 2 bad input (refused netlist, bad value).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

EXIT = {"stable": 0, "unstable": 1, "marginal": 3, "unconfirmed": 3}


def add_parser(subparsers) -> None:
    """Register the ``stability`` sub-command (verdict of a shunt netlist) on ``subparsers``."""
    p = subparsers.add_parser(
        "stability",
        help="stability verdict of a shunt netlist on a blocked patch (exit 1 if unstable)",
        description=__doc__.split("\n\n")[1] if __doc__ else None,
    )
    p.add_argument("netlist", help="SPICE netlist file holding the shunt subcircuit (.subckt NAME a b)")
    p.add_argument("--cp", required=True, help="patch capacitance, F (SI or SPICE notation, e.g. 90.86n)")
    p.add_argument("--subckt", default=None, help="subcircuit name (default: the only SHUNT_* one)")
    p.add_argument("--decay-margin", default="0", help="required decay rate, 1/s (default 0)")
    p.add_argument("--json", action="store_true", help="print the verdict as JSON")
    p.add_argument("--no-spice", action="store_true", help="skip the ngspice .pz and transient checks")
    p.set_defaults(func=run)


def run(args) -> int:
    """Run ``shuntcircuit stability`` on the parsed ``args``; returns the exit status of :data:`EXIT`."""
    from shuntcircuit.spice.reader import NetlistError, parse_value
    from shuntcircuit.stability.assess import assess_netlist

    path = Path(args.netlist)
    if not path.is_file():
        raise FileNotFoundError(f"netlist {str(path)!r} not found")
    if path.stat().st_size > 2_000_000:
        raise ValueError(f"netlist {str(path)!r} is larger than 2 MB: refused")
    try:
        cp = parse_value(args.cp, what="--cp")
        margin = parse_value(args.decay_margin, what="--decay-margin")
    except NetlistError as exc:
        raise ValueError(str(exc)) from None
    if not cp > 0:
        raise ValueError(f"--cp must be > 0 F; got {args.cp!r}")
    text = path.read_text(encoding="utf-8", errors="strict")
    try:
        verdict = assess_netlist(text, cp, subckt=args.subckt, spice=not args.no_spice, decay_margin=margin)
    except NetlistError as exc:
        raise ValueError(f"{path}: {exc}") from None
    drift = _drift_range(text, cp, args.subckt) if verdict.status == "stable" else None
    if args.json:
        d = verdict.to_dict()
        d["netlist"] = str(path)
        d["cp"] = cp
        # JSON has no infinity: an unbounded side is null
        d["cp_drift_range"] = None if drift is None else [x if abs(x) < float("inf") else None for x in drift]
        print(json.dumps(d, indent=2))
    else:
        print(f"{path}: {verdict.summary}")
        for u in verdict.unstable:
            kind = f"{u.frequency:.6g} Hz" if u.frequency > 0 else "real pole"
            print(f"  unstable: {kind}, growth rate {u.growth_rate:.6g} 1/s (pole {u.pole:.6g})")
        if drift is not None:
            print(
                f"  blocked loop stays stable for every Cp drift in ({drift[0]:+.4%}, {drift[1]:+.4%}) "
                "(argument principle)"
            )
    sys.stdout.flush()
    return EXIT[verdict.status]


def _drift_range(text: str, cp: float, subckt):
    """Exact Cp-drift range of the blocked loop (shuntcircuit.stability.nyquist) for netlists that reduce to an R/L/C
    one-port; None for networks with op-amps or when the check does not resolve."""
    from shuntcircuit.spice.reader import NetlistError, read_oneport
    from shuntcircuit.stability.nyquist import capacitor_source, nyquist_check

    try:
        port = read_oneport(text, subckt)
        r = nyquist_check(capacitor_source(cp), port, 1e9, Cp=cp)
    except (NetlistError, ValueError):
        return None
    return r.drift_range if r.stable else None
