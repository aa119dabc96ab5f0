"""The paper's Table 1: six Eq. (38) shunts (Cn = -92.68 nF for all), their NIC realisation and netlists.

    python examples/paper_table1.py                    # print the table and the NIC realisation
    python examples/paper_table1.py --write-netlists   # (re)write netlists/paper_table1/P1.cir ... P6_passive.cir

The committed netlists are exactly what ``--write-netlists`` (or ``shuntcircuit netlist --table1 DIR``) writes;
tests/design/test_paper_table1.py regenerates them and compares the bytes. Values SI (ohm, H, F).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from shuntcircuit.circuits import eq38
from shuntcircuit.circuits.realise import realise
from shuntcircuit.spice.writer import PAPER_TABLE1, format_value, structure, write_table1

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_DIR = ROOT / "netlists" / "paper_table1"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument(
        "--write-netlists",
        nargs="?",
        const=str(DEFAULT_DIR),
        metavar="DIR",
        help=f"write the netlists (default {DEFAULT_DIR.relative_to(ROOT)})",
    )
    args = ap.parse_args(argv)

    keys = ("Ro", "Lo1", "Co", "Lo2", "Cn")
    print("Table 1 (SI):  " + "  ".join(f"{k:>10s}" for k in keys))
    for name, vals in PAPER_TABLE1.items():
        print(f"  {name:12s}" + "  ".join(f"{format_value(vals[k]):>10s}" for k in keys))
    op = eq38(**PAPER_TABLE1["P1"])
    print(f"\nP1 one-port: {structure(op.named())}")
    print(f"P1 NIC realisation (Fig. 13, Eqs. 42-43): {structure(realise(op))}")
    if args.write_netlists:
        for path in write_table1(args.write_netlists):
            print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
