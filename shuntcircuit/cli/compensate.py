"""``shuntcircuit compensate [CONFIG.toml]``: the design job with its drift compensation designed and built."""

from __future__ import annotations


def add_parser(sub) -> None:
    """Register the ``compensate`` sub-command on ``sub``: ``design`` with ``[compensation] enabled``."""
    from shuntcircuit.cli.design import add_arguments

    p = sub.add_parser(
        "compensate",
        help="the design job plus the drift compensation of [compensation] option (e.g. a trim schedule)",
        description="Run the design job and design, check and build the [compensation] option beside the fixed "
        "shunt (docs/compensation.md); its stage time is reported on its own.",
    )
    add_arguments(p, default_out="build/compensate", default_netlists="netlists/compensated")
    p.set_defaults(func=run)


def run(args) -> int:
    """Run ``shuntcircuit compensate`` on the parsed ``args`` (see :func:`shuntcircuit.cli.design.run`)."""
    from shuntcircuit.cli.design import run as run_job

    return run_job(args, compensate=True)
