"""The ``shuntcircuit`` command: a thin dispatcher over the library.

Each sub-command lives in its own module in this package and provides ``add_parser(subparsers)``
(which registers it and sets ``func``). Heavy imports happen inside the commands, not here.
"""

from __future__ import annotations

import argparse
import importlib
import sys

# sub-command modules, in the order they appear in --help
COMMANDS = ("design", "netlist", "ac", "stability", "experiment")


def build_parser() -> argparse.ArgumentParser:
    """The ``shuntcircuit`` argument parser with every sub-command of :data:`COMMANDS` registered.

    Returns
    -------
    argparse.ArgumentParser
    """
    parser = argparse.ArgumentParser(
        prog="shuntcircuit",
        description="Design, netlist and verify piezoelectric shunt circuits for non-deterministic plates.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(f"{__name__}.{name}").add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the ``shuntcircuit`` command line.

    Parameters
    ----------
    argv : list of str, optional
        Arguments without the program name; default ``sys.argv[1:]``.

    Returns
    -------
    int
        Exit status: the sub-command's status, or 2 for no sub-command or a bad input (ValueError, TypeError,
        FileNotFoundError, RuntimeError are reported on stderr, not raised).
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except (ValueError, TypeError, FileNotFoundError, RuntimeError) as exc:
        print(f"shuntcircuit {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
