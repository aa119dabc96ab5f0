"""``shuntcircuit design [CONFIG.toml] [--out DIR]``: the whole chain, plate to verified netlists."""

from __future__ import annotations

import logging
import sys


def add_parser(sub) -> None:
    """Register the ``design`` sub-command (the whole design chain) on ``sub``."""
    p = sub.add_parser(
        "design",
        help="design, fit, netlist and verify the shunts of every patch (default: the built-in benchmark)",
        description="Plate and MOF band -> line-moment mobility -> Eq. (22) targets -> Eq. (38) fits -> stability "
        "verdicts (and stable alternatives) -> netlists -> ngspice AC check -> summary and figures.",
    )
    add_arguments(p)
    p.set_defaults(func=run)


def add_arguments(p, default_out: str = "build/design", default_netlists: str = "netlists") -> None:
    """The arguments ``design`` and ``compensate`` share."""
    p.add_argument("config", nargs="?", help="design TOML (default: the built-in benchmark, examples/benchmark.toml)")
    p.add_argument(
        "--out", default=default_out, help=f"directory for summary.txt/json and figures (default: {default_out})"
    )
    p.add_argument(
        "--netlists",
        default=default_netlists,
        help=f"netlists are written to NETLISTS/<design name>/ (default: {default_netlists})",
    )
    p.add_argument("--no-spice", action="store_true", help="skip the ngspice AC verification")
    p.add_argument(
        "--cosim",
        action="store_true",
        help="then run the whole system in ngspice on the written netlists ([cosim] options; docs/system.md)",
    )
    p.add_argument(
        "--fit-only",
        action="store_true",
        help="targets, the Eq. (38) fit, its verdicts and netlists only: no search (seconds)",
    )
    p.add_argument("--no-figures", action="store_true", help="do not draw the PNG figures")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.add_argument(
        "--verbose", action="store_true", help="debug messages, and the wall and CPU time of every stage (stderr)"
    )


def run(args, compensate: bool = False) -> int:
    """Run ``shuntcircuit design`` on the parsed ``args``; returns 0, or 1 when a patch has no stable design.

    The config and every output directory are checked before the design starts. The run's outputs are one
    set: ``summary.json`` lists them (``manifest``), and after the run succeeded the files of the previous run
    in the same folders that it did not write again (and any shuntcircuit-written ``*.cir`` in
    ``NETLISTS/<design name>/`` it did not write) are removed; files shuntcircuit did not write are kept.
    """
    from dataclasses import replace
    from pathlib import Path

    from shuntcircuit.cli import configure_logging
    from shuntcircuit.cli._checks import input_file, output_dir
    from shuntcircuit.config import benchmark_config, load_config
    from shuntcircuit.design.job import design
    from shuntcircuit.design.report import (
        read_manifest,
        remove_stale_outputs,
        summary_text,
        timing_table,
        write_figures,
        write_summary,
    )

    cfg = load_config(input_file(args.config, "config")) if args.config else benchmark_config()
    if compensate:
        if cfg.compensation.option == "fixed":
            raise ValueError(
                "compensation.option is 'fixed': nothing to compensate; set [compensation] option = \"scheduled\""
            )
        cfg = replace(cfg, compensation=replace(cfg.compensation, enabled=True))
    output_dir(args.out, "--out")
    output_dir(args.netlists, "--netlists")
    output_dir(Path(args.netlists) / cfg.name, "--netlists")
    configure_logging(args)
    progress = logging.getLogger("shuntcircuit.design").info
    previous = read_manifest(args.out)  # the set of files the last run in --out wrote, before anything changes
    result = design(cfg, netlist_dir=args.netlists, spice=not args.no_spice, recommend=not args.fit_only)
    figures = {}
    if not args.no_figures:
        progress("[design] drawing figures")
        figures = write_figures(result, args.out)
    cosim_files, cosim_line = _cosim(cfg, args, result, progress)
    # summary.json last, with the manifest
    paths = write_summary(result, args.out, files=[*figures.values(), *cosim_files])
    paths.update(figures)
    paths.update({f"cosim/{p.name}": p for p in cosim_files})
    # the run succeeded: the outputs of the previous run it did not write again go, so the folders hold one set
    removed = remove_stale_outputs(previous, read_manifest(args.out))
    print(summary_text(result))
    if cosim_line:
        print(cosim_line)
    if compensate:
        print(f"compensation stage: {result.timings.get('compensation', 0.0):.1f} s wall")
    if args.verbose:
        print("\nstage timings:\n" + timing_table(result), file=sys.stderr)
    print(f"\nwritten: {result.netlist_dir}/ (netlists), " + ", ".join(str(p) for p in paths.values()))
    if removed:
        print("removed (outputs of an earlier run, not written by this one): " + ", ".join(str(p) for p in removed))
    unstable = [] if args.fit_only else [d.name for d in result.patches if d.recommended is None]
    if unstable:
        print(f"\nNO STABLE DESIGN for: {', '.join(unstable)}", file=sys.stderr)
        return 1
    return 0


def _cosim(cfg, args, result, progress) -> tuple[list, str]:
    """``[cosim] after_design``: the whole system in ngspice on the netlists this run wrote (``--out``/cosim);
    returns the files written and a line for the summary (nothing when switched off or not possible)."""
    import json
    from pathlib import Path

    opts = cfg.cosim
    if not (opts.after_design or args.cosim):
        return [], ""
    why = None
    if args.no_spice:
        why = "--no-spice"
    elif any(d.recommended is None for d in result.patches):
        why = "a patch has no recommended design"
    if why is not None:
        return [], f"co-simulation: not run ({why})"
    from shuntcircuit.cli.cosim import after_design

    if progress:
        progress(f"[design] co-simulation: the whole system in ngspice ({opts.variant} netlists)")
    files = after_design(args.config, result.netlist_dir, Path(args.out) / "cosim", opts)
    jsons = [p for p in files if p.name == "cosim.json"]
    data = json.loads(jsons[0].read_text())  # the AC run's (the transient's, if any, is the second)
    ac = data.get("ac", {})
    line = (
        f"co-simulation ([cosim], {opts.variant} netlists, modes to {data['f_cut_Hz']:g} Hz, {opts.points} AC "
        f"frequencies): patch voltages under a 1 N point force, ngspice vs Python, largest relative difference "
        f"{ac.get('max_relative_difference', float('nan')):.3g} (median {ac.get('median_relative_difference', 0):.3g})"
    )
    if len(jsons) > 1:
        td = json.loads(jsons[1].read_text())
        tr = td["transient"]
        verdict = "GROWING" if tr["growing"] else ("LATCHED" if tr["latched"] else "bounded")
        line += (
            f"; transient {tr['seconds']:g} s of rain on the roof at the [excitation] level, plate modes to "
            f"{td['reduced_modes']['f_hi_Hz']:g} Hz: {verdict}"
        )
        st = tr.get("band_kinetic_energy", {})
        if st.get("computed"):
            line += (
                f", energy reduction {st['reduction_db']:.3f} +/- {st['reduction_db_stderr']:.3f} dB against "
                f"{st['reduction_db_ac']:.3f} dB predicted ({st['open']['band_Hz'][0]:.4g}-"
                f"{st['open']['band_Hz'][1]:.4g} Hz)"
            )
    return files, line
