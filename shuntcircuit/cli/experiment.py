"""``shuntcircuit experiment``: the Fig. 15 virtual experiment on the benchmark (or a config)."""

from __future__ import annotations

import argparse


def add_parser(subparsers) -> None:
    p = subparsers.add_parser(
        "experiment",
        help="virtual experiment (Fig. 15): E0/Ec of randomised plates with shunted patches vs Eq. (6)",
        description="Monte Carlo over randomised simply supported plates (aspect ratio at constant area) "
                    "with the config's patches under rain-on-the-roof excitation: ensemble E0/Ec with the "
                    "ideal (non-causal) conjugate shunts and, with --designs, the stable realisable designs; "
                    "compared with Eq. (6). Writes fig15_experiment.png and experiment.json to --out.",
    )
    p.add_argument("config", nargs="?", help="design TOML (default: the built-in benchmark)")
    p.add_argument("--n-members", type=int, default=20, help="ensemble size (default 20, as Fig. 15)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--out", default="build/experiment", help="output directory (default build/experiment)")
    p.add_argument("--fmax", type=float, default=None, help="highest frequency, Hz (default: the config band)")
    p.add_argument("--df", type=float, default=2.0, help="frequency step, Hz (default 2)")
    p.add_argument("--designs", action="store_true",
                   help="also run the recommended stable design and the unconstrained Eq. (38) fit")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import json
    import os
    import tempfile
    from pathlib import Path

    import numpy as np

    from ..config import benchmark_config, load_config
    from ..experiment import energy_ratio_experiment

    if args.n_members < 1:
        raise ValueError(f"--n-members must be >= 1; got {args.n_members}")
    if not args.df > 0:
        raise ValueError(f"--df must be > 0 Hz; got {args.df}")
    cfg = load_config(args.config) if args.config else benchmark_config()
    plate = cfg.plate
    patches = cfg.piezo_patches()
    fmax = float(args.fmax or cfg.band.f_max)
    f = np.arange(max(10.0, args.df), fmax + 0.5 * args.df, args.df)
    print(f"{cfg.name}: {len(patches)} patches, MOF = 2 at {plate.frequency_at_mof(2.0):.1f} Hz, "
          f"{args.n_members} members, {f.size} frequencies up to {fmax:g} Hz")
    results = [energy_ratio_experiment(plate, patches, "optimal", f, n_members=args.n_members,
                                       seed=args.seed, label="ideal conjugate (non-causal)")]
    summary = {"config": cfg.source, "n_members": args.n_members, "seed": args.seed,
               "f_mof2_hz": plate.frequency_at_mof(2.0), "eq6_db": results[0].band_average_db("eq6"),
               "eq6_simply_supported_db": results[0].band_average_db("eq6_ss"), "runs": []}
    if args.designs:
        from shuntcircuit.design import search as designs
        from shuntcircuit.stability.nyquist_matrix import plate_source_matrix

        # as the design job: one design for every patch, searched and accepted with all of them on the plate
        Ys = plate_source_matrix(plate, patches, f_cut=designs.MODAL_FCUT)
        opamp = {"A0": cfg.opamp.A0, "GBW": cfg.opamp.GBW, "spread": cfg.stability.gbw_spread,
                 "drift": cfg.stability.drift, "margin": cfg.stability.drift_margin}
        rep = designs.recommend_design(
            plate, patches[0], (plate.frequency_at_mof(2.0), fmax), n_patches=len(patches), eq38_continuation=1,
            modal_source=Ys, accept=lambda sh: designs.modal_as_built_check(plate, None, sh, source=Ys,
                                                                            **opamp).stable, **opamp)
        print(rep.summary())
        summary["designs"] = rep.to_dict()
        paper = next((c for c in rep.candidates if c.name.startswith("eq38 fit")), None)
        from ..circuits import realise

        for cand in (rep.recommended, paper):
            if cand is not None and cand.shunt is not None:
                shunt = cand.shunt
                if cand is rep.recommended:  # what is built: NICs on the config's single-pole op-amps
                    shunt = realise(cand.shunt, A0=cfg.opamp.A0, GBW=cfg.opamp.GBW)
                    tag = f"recommended, stable, as built (A0 {cfg.opamp.A0:g}, GBW {cfg.opamp.GBW:g} Hz)"
                else:
                    tag = "stable" if cand.stable else "UNSTABLE: AC only, no steady state"
                results.append(energy_ratio_experiment(
                    plate, patches, shunt, f, n_members=args.n_members, seed=args.seed,
                    label=f"{cand.name} [{tag}]"))
    for r in results:
        row = {"label": r.label, "band_average_db": r.band_average_db(),
               "fraction_of_eq6": r.fraction_of_eq6(), "fraction_of_eq6_ss": r.fraction_of_eq6(reference="eq6_ss")}
        summary["runs"].append(row)
        print(f"  {r.label}: band-averaged E0/Ec over MOF > 2 = {row['band_average_db']:.3f} dB "
              f"({100 * row['fraction_of_eq6']:.1f} % of Eq. (6) {summary['eq6_db']:.3f} dB)")

    from ..plots.experiment import plot_experiment, save_figure

    out = Path(args.out)
    png = save_figure(plot_experiment(results), out / "fig15_experiment.png")
    fd, tmp = tempfile.mkstemp(prefix=".experiment-", suffix=".json", dir=out)
    with os.fdopen(fd, "w") as fh:
        json.dump(summary, fh, indent=2, default=float)
    os.replace(tmp, out / "experiment.json")
    print(f"wrote {png} and {out / 'experiment.json'}")
    return 0
