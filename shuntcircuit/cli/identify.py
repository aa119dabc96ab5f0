"""``shuntcircuit identify``: a measured admittance fitted by the modal model and, for a configured patch, the
plate model; ``DIR/identified.json`` and ``DIR/identified.png``."""

from __future__ import annotations

import argparse

#: which fit each top-level number of identified.json comes from, written into it
SOURCES = (
    "C_inf, tan_delta, modes, chi2_reduced, rms_relative_residual (and their _stderr): the model-free modal fit "
    "(all of it under modal_fit); C_b, gamma, K (and their _stderr), variant_chi2, closest_variant: the plate-model "
    "fit (all of it, with its own tan_delta, chi2_reduced and rms_relative_residual, under plate_model)"
)
CONVENTIONS = (
    "Y = I / V in S, exp(j w t), s = j w, SI units (F, N/V, N/m, Hz); modal fit: Y = s C_inf (1 - j tan_delta) + "
    "sum_i s C_inf k2_i w_i^2 / (s^2 + 2 zeta_i w_i s + w_i^2); plate model: Y = j w C_b (1 - j tan_delta) + "
    "gamma^2 Y_L / (1 + K Y_L / (j w)), Y_L the infinite-plate line-moment mobility of the patch footprint; "
    "stderr: one standard uncertainty (docs/identification.md)"
)
#: where the classical shunts' netlists go, under --out
CLASSICAL_DIR = "classical"


def add_parser(subparsers) -> None:
    """Register the ``identify`` sub-command (fit a measured admittance) on ``subparsers``."""
    p = subparsers.add_parser(
        "identify",
        help="identify a measured admittance: modal fit (C_inf, tan_delta, modes) and, with --config/--patch, "
        "the plate model (C_b, gamma, K); writes identified.json, identified.png and the classical R and R-L shunts' "
        "netlists",
        description="Read a measured admittance (Touchstone, CSV, Keysight E4990A, HP 4294A, Zurich Instruments "
        "MFIA CSV or .mat, OMICRON Bode 100 CSV), de-embed the fixture, keep "
        "the band, and fit the model-free modal model; with --config and --patch also the plate model of that "
        "patch on the configured plate, with each model variant's chi^2 (docs/identification.md). For each mode, "
        "the optimal resistive and series R-L shunts (maximum damping; and the equal-peak R-L) (docs/classical.md) "
        "with their netlists under DIR/classical/. "
        "Values in SI or SPICE notation (100p, 3k).",
    )
    p.add_argument("measurement", help="the measured admittance file")
    p.add_argument(
        "--format",
        default=None,
        help="a reader of docs/measurement.md: touchstone, csv, e4990a, 4294a, mfia, mfia_mat or bode100 "
        "(default: detected)",
    )
    p.add_argument("--band", nargs=2, metavar=("F_LO", "F_HI"), help="keep F_LO <= f <= F_HI, Hz (default: all)")
    p.add_argument("--modes", type=int, default=None, help="modes of the modal fit, 0..20 (default: chosen, BIC)")
    p.add_argument("--config", help="design TOML holding the plate and the patch (with --patch)")
    p.add_argument("--patch", help="name of the measured patch in --config: adds the plate-model fit")
    p.add_argument("--open", help="open-fixture measurement (with --short): open/short compensation")
    p.add_argument("--short", help="shorted-fixture measurement (with --open)")
    p.add_argument("--c-parallel", help="known parallel capacitance to remove (cable, fixture), F")
    p.add_argument("--out", default="build/identify", help="output directory (default build/identify)")
    p.set_defaults(func=run)


def _check_args(args: argparse.Namespace):
    """Every argument checked before anything is read or fitted: ``(band, c_parallel, patch index, config)``."""
    from shuntcircuit import _validation as v
    from shuntcircuit.cli._checks import band, in_range, input_file, output_dir
    from shuntcircuit.measurement.readers import FORMATS
    from shuntcircuit.spice.reader import parse_value

    if args.format is not None and args.format not in FORMATS:
        raise ValueError(f"--format must be one of {sorted(FORMATS)}; got {args.format!r}")
    f_band = band(args.band) if args.band else None
    if args.modes is not None:
        in_range(args.modes, "--modes", 0, 20)
    if (args.open is None) != (args.short is None):
        given, missing = ("--open", "--short") if args.open is not None else ("--short", "--open")
        raise ValueError(f"{given} needs {missing} (the open and the shorted fixture go together)")
    c_par = None
    if args.c_parallel is not None:
        if args.open is not None:
            raise ValueError("--c-parallel and --open/--short exclude each other (the open already holds it)")
        c_par = v.nonnegative("--c-parallel", parse_value(args.c_parallel, "--c-parallel"), "F")
    if (args.config is None) != (args.patch is None):
        raise ValueError(
            "--config needs --patch NAME (the measured patch)"
            if args.config is not None
            else "--patch needs --config CONFIG (the design TOML holding the plate and the patch)"
        )
    input_file(args.measurement, "measurement")
    for opt in ("open", "short"):
        if getattr(args, opt) is not None:
            input_file(getattr(args, opt), f"--{opt}")
    config = k = None
    if args.config is not None:
        from shuntcircuit.config import load_config

        input_file(args.config, "--config")
        config = load_config(args.config)
        names = [p.name for p in config.patches]
        if args.patch not in names:
            raise ValueError(f"--patch must be one of the patches of {args.config} {names}; got {args.patch!r}")
        k = names.index(args.patch)
    output_dir(args.out, "--out")
    return f_band, c_par, k, config


def run(args: argparse.Namespace) -> int:
    """Run ``shuntcircuit identify`` on the parsed ``args``; returns the exit status."""
    from pathlib import Path

    from shuntcircuit._io import write_json_atomic
    from shuntcircuit.circuits.classical import CONVENTION as CLASSICAL_CONVENTION
    from shuntcircuit.measurement.identify import fit_modal, identify_patch
    from shuntcircuit.measurement.preprocess import preprocess
    from shuntcircuit.measurement.readers import read_measurement

    f_band, c_par, k, config = _check_args(args)
    out = Path(args.out)
    meas = read_measurement(args.measurement, args.format)
    fixture = {}
    if args.open is not None:
        fixture = {"open": read_measurement(args.open, args.format), "short": read_measurement(args.short, args.format)}
    meas = preprocess(meas, band=f_band, c_parallel=c_par, **fixture)
    modal = fit_modal(meas, args.modes, warn=False)
    plate = None
    if config is not None:
        plate = identify_patch(meas, config.plate, config.piezo_patches()[k], seed=0)

    md = modal.as_dict()
    per_mode, classical_files = _classical(modal, out / CLASSICAL_DIR)
    result: dict = {
        "conventions": CONVENTIONS,
        "sources": SOURCES,
        "measurement": {
            "file": str(args.measurement),
            "source": meas.source,
            "n_points": int(meas.f.size),
            "band_Hz": [float(meas.f[0]), float(meas.f[-1])],
            "temperature_degC": meas.temperature,
            "preprocessing": list(meas.metadata.get("preprocessing", ())),
        },
        "dropped_points": int(meas.dropped),
        **{key: md[key] for key in ("C_inf", "C_inf_stderr", "tan_delta", "tan_delta_stderr")},
        "modes": [{**m, "classical_shunts": c} for m, c in zip(md["modes"], per_mode, strict=True)],
        "classical_shunts_conventions": CLASSICAL_CONVENTION,
        "chi2_reduced": md["chi2_reduced"],
        "rms_relative_residual": md["rms_relative_residual"],
        "modal_fit": md,
    }
    if plate is not None:
        pd = plate.as_dict()
        for name in ("C_b", "gamma", "K"):
            result[name] = pd[name]
            result[f"{name}_stderr"] = pd[f"{name}_stderr"]
        result["variant_chi2"] = pd["variant_chi2"]
        result["closest_variant"] = pd["closest_variant"]
        result["plate_model"] = {
            "config": str(args.config),
            "patch": args.patch,
            "mobility": "infinite plate",
            "bootstrap_seed": 0,
            **pd,
        }

    fits = {"modal fit": modal.Y_model}
    if plate is not None:
        fits["plate model"] = plate.Y_model
    png = _figure(out / "identified.png", meas, fits, Path(args.measurement).name)
    js = write_json_atomic(out / "identified.json", result)
    for line in _summary(result, modal, plate):
        print(line)
    print(
        f"wrote {js} and {png}"
        + (f", and {len(classical_files)} netlist(s) in {out / CLASSICAL_DIR}" if classical_files else "")
    )
    return 0


def _classical(modal, folder):
    """Per mode the optimal R, series R-L and equal-peak series R-L shunts (a list of dicts, empty with a
    reason where a mode cannot be shunted) and their netlists in ``folder``; netlists of an earlier run that this
    one does not write are removed, so none is stale."""
    from shuntcircuit.circuits.classical import mode_shunts
    from shuntcircuit.spice.writer import write_netlist

    per_mode, written = [], []
    for i in range(len(modal.modes)):
        try:
            res, rl = mode_shunts(modal.C_inf, modal.modes, i)
            _, rl_ep = mode_shunts(modal.C_inf, modal.modes, i, criterion="equal_peak")
        except ValueError as exc:
            per_mode.append([{"kind": "none", "mode": i, "reason": str(exc)}])
            continue
        entries = []
        for sh, tag in ((res, "R"), (rl, "RL"), (rl_ep, "RL_equal_peak")):
            name = f"mode{i + 1}_{tag}"
            what = (
                f"peak amplification {sh.peak_amplification:.4g} (equivalent damping ratio {sh.zeta_add:.4g})"
                if sh.peak_amplification is not None
                else f"predicted added damping ratio {sh.zeta_add:.4g}"
            )
            note = (
                f"classical {sh.kind} shunt of mode {i + 1} at {sh.f_Hz:.6g} Hz (k2 {sh.k2:.4g}, "
                f"C {sh.capacitance:.4g} F): {what}, {sh.criterion} tuning (docs/classical.md)"
            )
            files = [
                write_netlist(sh.oneport(synthetic=False), folder / f"{name}.cir", name, form="passive", note=note)
            ]
            if sh.synthetic_inductor:
                files.append(
                    write_netlist(
                        sh.oneport(synthetic=True), folder / f"{name}_gic.cir", f"{name}_gic", form="nic", note=note
                    )
                )
            written += files
            entries.append({**sh.as_dict(), "netlists": [str(p) for p in files]})
        per_mode.append(entries)
    keep = {p.name for p in written}
    if folder.is_dir():
        for old in folder.glob("mode*_R*.cir"):
            if old.name not in keep:
                old.unlink()
    return per_mode, written


def _figure(path, meas, fits, name):
    import matplotlib

    matplotlib.use("Agg")  # files only, no display
    import matplotlib.pyplot as plt

    from shuntcircuit.plots.measurement import plot_identification, save_figure

    fig = plot_identification(meas.f, meas.Y, fits, title=f"{name}: measured and fitted admittance")
    try:
        return save_figure(fig, path, dpi=100)
    finally:
        plt.close(fig)


def _summary(result: dict, modal, plate) -> list[str]:
    m = result["measurement"]
    lines = [
        f"measurement: {m['n_points']} points, {m['band_Hz'][0]:.6g} to {m['band_Hz'][1]:.6g} Hz, "
        f"{result['dropped_points']} invalid points dropped"
        + (f"; {'; '.join(m['preprocessing'])}" if m["preprocessing"] else ""),
        f"modal fit: C_inf {modal.C_inf:.6g} +/- {modal.C_inf_stderr:.2g} F, tan_delta {modal.tan_delta:.4g}, "
        f"{len(modal.modes)} mode(s); chi2_reduced {modal.chi2_reduced:.3g}, "
        f"rms relative residual {modal.rms_relative_residual:.3g}",
    ]
    for md, entry in zip(modal.modes, result["modes"], strict=True):
        flag = " (peak-picking would misstate k2)" if md.peak_picking_misleading else ""
        lines.append(
            f"  mode {md.f_Hz:.6g} +/- {md.f_Hz_stderr:.2g} Hz: zeta {md.zeta:.4g} +/- {md.zeta_stderr:.2g}, "
            f"k2 {md.k2:.4g} +/- {md.k2_stderr:.2g}{flag}"
        )
        for sh in entry["classical_shunts"]:
            if sh["kind"] == "resistive":
                lines.append(
                    f"    resistive shunt: R {sh['R_ohm']:.4g} ohm, added damping ratio {sh['zeta_added']:.3g}"
                )
            elif sh["kind"] == "series_RL":
                syn = " (above 10 H: grounded synthetic inductor, *_gic.cir)" if sh["synthetic_inductor"] else ""
                if sh["peak_amplification"] is None:
                    lines.append(
                        f"    series R-L shunt, maximum damping: R {sh['R_ohm']:.4g} ohm, L {sh['L_H']:.4g} H{syn}, "
                        f"added damping ratio {sh['zeta_added']:.3g}"
                    )
                else:
                    lines.append(
                        f"    series R-L shunt, equal peaks: R {sh['R_ohm']:.4g} ohm, L {sh['L_H']:.4g} H{syn}, "
                        f"peak amplification {sh['peak_amplification']:.3g} (equivalent damping ratio "
                        f"{sh['zeta_added']:.3g})"
                    )
            else:
                lines.append(f"    no classical shunt: {sh['reason']}")
    if modal.modes:
        lines.append(
            "  classical shunts: maximum-damping tuning (added damping ratio of the undamped mode) and the "
            "equal-peak R-L (peak of x K_sc / F), k2 = (f_oc^2 - f^2) / f^2 (classical_shunts_conventions in the "
            "json, docs/classical.md)"
        )
    if plate is not None:
        lines.append(
            f"plate model ({result['plate_model']['patch']}, infinite-plate mobility): "
            f"C_b {plate.capacitance_blocked:.6g} +/- {plate.stderr[0]:.2g} F, "
            f"gamma {plate.gamma:.6g} +/- {plate.stderr[2]:.2g} N/V, K {plate.stiffness:.4g} +/- {plate.stderr[3]:.2g} "
            f"N/m, tan_delta {plate.tan_delta:.4g}; chi2_reduced {plate.chi2_reduced:.3g}, "
            f"rms relative residual {plate.rms_relative_residual:.3g}"
        )
        lines.append(f"  closest variant: {plate.closest_variant} (reduced chi2 per variant in identified.json)")
    if modal.chi2_reduced > 2.0 or (plate is not None and plate.chi2_reduced > 2.0):
        lines.append("  chi2_reduced > 2: model error dominates the noise; see the uncertainty notes in the json")
    return lines
