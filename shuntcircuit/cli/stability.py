"""``shuntcircuit stability NETLIST --cp VALUE [--leak R ...] [--drift LO HI] [--subckt NAME] [--json] [--no-spice]
[--decay-margin RATE]``.

Reads the shunt subcircuit of a SPICE netlist (untrusted: whitelist-parsed, see
:mod:`shuntcircuit.spice.reader`), puts it on a blocked patch of capacitance ``--cp`` (F, SI or SPICE
notation such as ``90.86n``) with each leak resistance ``--leak`` across it (ohm, ``inf``: none; e.g. ``1meg``
for a scope input) and at drifts of ``Cp`` over ``--drift LO HI`` (relative, e.g. ``-0.05 0.05``), and prints
the stability verdict of every case. Exit status: 0 stable in every case, 1 unstable in one, 3 marginal or
unconfirmed (never reported as stable), 2 bad input (refused netlist, bad value).
"""

from __future__ import annotations

import json
import math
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
    p.add_argument(
        "--cp",
        default=None,
        help="patch capacitance, F (SI or SPICE notation, e.g. 90.86n; default with --config: the patch's)",
    )
    p.add_argument("--subckt", default=None, help="subcircuit name (default: the only SHUNT_* one)")
    p.add_argument("--decay-margin", default="0", help="required decay rate, 1/s (default 0)")
    p.add_argument(
        "--leak",
        nargs="+",
        default=["inf"],
        metavar="R",
        help="resistance(s) across the patch, ohm (SPICE notation; inf: none; e.g. 1meg for a scope input)",
    )
    p.add_argument(
        "--drift",
        nargs=2,
        default=None,
        metavar=("LO", "HI"),
        help="relative Cp drift range to check, e.g. -0.05 0.05 (5 points and 0; exact range for R/L/C netlists)",
    )
    p.add_argument(
        "--config",
        default=None,
        help="design TOML: check the netlist on patch --patch with all the config's patches on the modal plate",
    )
    p.add_argument("--patch", default=None, help="the patch of --config that carries the netlist")
    p.add_argument(
        "--others",
        choices=("same", "open"),
        default="same",
        help="with --config: the other patches carry the same netlist (default) or are left open",
    )
    p.add_argument("--json", action="store_true", help="print the verdict as JSON")
    p.add_argument("--no-spice", action="store_true", help="skip the ngspice .pz and transient checks")
    p.set_defaults(func=run)


def _values(args):
    """``(cp, margin, leaks, drifts)`` of the parsed arguments, each checked (ValueError naming the option)."""
    import numpy as np

    from shuntcircuit.spice.reader import NetlistError, parse_value

    if (args.config is None) != (args.patch is None):
        raise ValueError("--config and --patch go together (the patch of the config that carries the netlist)")
    if args.cp is None and args.config is None:
        raise ValueError("give --cp (the blocked patch capacitance, F) or --config CONFIG --patch NAME")
    try:
        cp = None if args.cp is None else parse_value(args.cp, what="--cp")
        margin = parse_value(args.decay_margin, what="--decay-margin")
        leaks = [math.inf if x.strip().lower() in ("inf", "none") else parse_value(x, what="--leak") for x in args.leak]
        drift = None if args.drift is None else [parse_value(x, what="--drift") for x in args.drift]
    except NetlistError as exc:
        raise ValueError(str(exc)) from None
    if cp is not None and not cp > 0:
        raise ValueError(f"--cp must be > 0 F; got {args.cp!r}")
    bad = [x for x in leaks if not x > 0]
    if bad:
        raise ValueError(f"--leak must be > 0 ohm (inf: none); got {bad[0]!r}")
    drifts = [0.0]
    if drift is not None:
        lo, hi = drift
        if not -0.5 < lo <= hi < 0.5:
            raise ValueError(f"--drift must be LO <= HI within (-0.5, 0.5) (relative Cp drift); got {lo!r} {hi!r}")
        drifts = sorted({0.0, *(float(x) for x in np.linspace(lo, hi, 5))})
    return cp, margin, leaks, drifts


def _worst(statuses) -> str:
    for s in ("unstable", "unconfirmed", "marginal"):
        if s in statuses:
            return s
    return "stable"


def run(args) -> int:
    """Run ``shuntcircuit stability`` on the parsed ``args``; returns the exit status of :data:`EXIT`."""
    from shuntcircuit.spice.reader import NetlistError
    from shuntcircuit.stability.assess import assess_netlist

    path = Path(args.netlist)
    if not path.is_file():
        raise FileNotFoundError(f"netlist {str(path)!r} not found")
    if path.stat().st_size > 2_000_000:
        raise ValueError(f"netlist {str(path)!r} is larger than 2 MB: refused")
    cp, margin, leaks, drifts = _values(args)
    text = path.read_text(encoding="utf-8", errors="strict")
    if args.config is not None:
        return _on_plate(args, path, text, leaks)
    cases = []
    try:
        for r in leaks:
            for d in drifts:
                # ngspice confirms the nominal patch at each leak; the drifted cases are the Python checks
                ver = assess_netlist(
                    text, cp * (1 + d), subckt=args.subckt, spice=not args.no_spice and d == 0.0,
                    decay_margin=margin, leak=r,
                )  # fmt: skip
                cases.append((r, d, ver))
    except NetlistError as exc:
        raise ValueError(f"{path}: {exc}") from None
    verdict = cases[0][2] if len(cases) == 1 else next(c[2] for c in cases if c[1] == 0.0)
    status = _worst([c[2].status for c in cases])
    drift_ranges = {r: _drift_range(text, cp, args.subckt, r) for r in leaks} if status == "stable" else {}
    if args.json:
        d = verdict.to_dict()
        d["netlist"] = str(path)
        d["cp"] = cp
        d["status"] = status
        d["stable"] = status == "stable"
        # JSON has no infinity: an unbounded side, and no leak, are null
        d["cases"] = [
            {"leak_ohm": _json_num(r), "drift": dd, "status": v_.status, "max_real": v_.max_real} for r, dd, v_ in cases
        ]
        rng = drift_ranges.get(leaks[0])
        d["cp_drift_range"] = None if rng is None else [_json_num(x) for x in rng]
        print(json.dumps(d, indent=2))
    else:
        print(f"{path}: {verdict.summary}")
        for r, dd, v_ in cases:
            if len(cases) > 1:
                leak = "no leak" if r == math.inf else f"leak {r:.3g} ohm"
                print(f"  {leak}, Cp drift {dd:+.2%}: {v_.status} (max Re(s) {v_.max_real:+.4g} 1/s)")
            for u in v_.unstable:
                kind = f"{u.frequency:.6g} Hz" if u.frequency > 0 else "real pole"
                print(f"    unstable: {kind}, growth rate {u.growth_rate:.6g} 1/s (pole {u.pole:.6g})")
        for r, rng in drift_ranges.items():
            if rng is not None:
                leak = "" if r == math.inf else f" with a {r:.3g} ohm leak"
                print(
                    f"  blocked loop{leak} stays stable for every Cp drift in ({rng[0]:+.4%}, {rng[1]:+.4%}) "
                    "(argument principle)"
                )
        if len(cases) > 1:
            print(f"  verdict over {len(cases)} cases: {status}")
    sys.stdout.flush()
    return EXIT[status]


def _on_plate(args, path: Path, text: str, leaks) -> int:
    """The netlist on one patch of a config with all its patches on the modal plate (the others with the same
    netlist or open), at each leak: the matrix argument principle with the exact range of a common drift of the
    blocked capacitances (what a bench with every patch shunted sees)."""
    import numpy as np

    from shuntcircuit.config import load_config
    from shuntcircuit.design.targets import compute_targets
    from shuntcircuit.spice.reader import NetlistError, flatten, parse_netlist, pick_subckt
    from shuntcircuit.stability.as_built import modal_cutoff
    from shuntcircuit.stability.mna import netlist_polynomials
    from shuntcircuit.stability.nyquist_matrix import nyquist_check_multi, plate_source_matrix

    cfg = load_config(args.config)
    names = [p.name for p in cfg.patches]
    if args.patch not in names:
        raise ValueError(f"--patch {args.patch!r} is not a patch of {args.config}; its patches: {', '.join(names)}")
    try:
        subs = parse_netlist(text)
        num, den = netlist_polynomials(flatten(subs, pick_subckt(subs, args.subckt)))
    except NetlistError as exc:
        raise ValueError(f"{path}: {exc}") from None
    targets = compute_targets(cfg)
    f_cut = modal_cutoff(cfg.opamp.GBW * cfg.stability.gbw_spread)
    src = plate_source_matrix(
        cfg.plate, list(targets.patches), f_cut=f_cut, **targets.patch_values(), **cfg.modal_source_options()
    )
    k = names.index(args.patch)
    rows = []
    for r in leaks:
        # a leak across the patch adds 1/r to the shunt's admittance
        sh = (num, den) if math.isinf(r) else (np.polyadd(num, np.asarray(den) / r), den)
        shunts = [sh if (i == k or args.others == "same") else None for i in range(len(names))]
        res = nyquist_check_multi(src, shunts, 1e9)
        rows.append((r, res))
    status = _worst([res.status for _, res in rows])
    who = "every patch" if args.others == "same" else f"{args.patch} only (the others open)"
    if args.json:
        out = {
            "netlist": str(path),
            "config": str(args.config),
            "patch": args.patch,
            "shunted": who,
            "modes_to_hz": f_cut,
            "status": status,
            "stable": status == "stable",
            "cases": [
                {
                    "leak_ohm": _json_num(r),
                    "status": res.status,
                    "drift_range": None if res.drift_range is None else [_json_num(x) for x in res.drift_range],
                }
                for r, res in rows
            ],
        }
        print(json.dumps(out, indent=2))
    else:
        print(f"{path} on {args.patch} of {args.config}, {who} shunted, all patches on the modal plate (modes to "
              f"{f_cut:.3g} Hz):")  # fmt: skip
        for r, res in rows:
            leak = "no leak" if math.isinf(r) else f"leak {r:.3g} ohm"
            rng = "" if res.drift_range is None else " for Cp drift ({:+.2%}, {:+.2%})".format(*res.drift_range)
            print(f"  {leak}: {res.status}{rng}")
        print(f"  verdict: {status}")
    sys.stdout.flush()
    return EXIT[status]


def _json_num(x):
    return x if abs(x) < math.inf else None


def _drift_range(text: str, cp: float, subckt, leak: float = math.inf):
    """Exact Cp-drift range of the blocked loop (shuntcircuit.stability.nyquist) for netlists that reduce to an R/L/C
    one-port; None for networks with op-amps or when the check does not resolve."""
    from shuntcircuit.circuits.topologies import with_leak
    from shuntcircuit.spice.reader import NetlistError, read_oneport
    from shuntcircuit.stability.nyquist import capacitor_source, nyquist_check

    try:
        port = with_leak(read_oneport(text, subckt), leak)
        r = nyquist_check(capacitor_source(cp), port, 1e9, Cp=cp)
    except (NetlistError, ValueError):
        return None
    return r.drift_range if r.stable else None
