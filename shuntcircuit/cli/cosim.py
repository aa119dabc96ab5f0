"""``shuntcircuit cosim``: the whole system (modal plate, patches, shunt netlists) in ngspice, against Python."""

from __future__ import annotations

import argparse

from shuntcircuit.config import COSIM_VARIANTS
from shuntcircuit.experiment import cosim

# bounds checked before anything runs (the AC time grows with modes x sweeps, the transient with its length)
MAX_POINTS = 2000
MAX_F_CUT = 20_000.0
MAX_TRANSIENT = 10.0
MAX_MEMBERS = 20
#: rain on the roof is one sweep per modal force (per grid force with --drive-residual); lower --f-cut for fewer
MAX_RAIN_FORCES = 400
#: force samples of a transient (sources x samples): 2e7 doubles are 160 MB, their tables ~400 MB of text, and
#: the ngspice run would take hours (about a minute per 1.2e6 on the 500 Hz deck)
MAX_FORCE_SAMPLES = 20_000_000
#: transient excitations (--excitation)
EXCITATIONS = ("rain", "point")
VARIANTS = COSIM_VARIANTS  # one table: the config's [cosim] variant uses it too


def add_parser(subparsers) -> None:
    """Register the ``cosim`` sub-command (ngspice co-simulation of plate and shunts) on ``subparsers``."""
    p = subparsers.add_parser(
        "cosim",
        help="the modal plate, its patches and shunt netlists as one ngspice deck; AC against the Python model",
        description="Write the whole system (modal plate, N patches, shunt netlists) as one ngspice deck "
        "(system.cir) and run it. --ac: without --shunts the patch short-circuit admittance matrix, with "
        "--shunts the patch voltages under a 1 N point force, each beside the Python modal model on the same "
        "basis (cosim.json). --transient T: T seconds with the shunts under seeded rain on the roof (independent "
        "random modal forces on every retained plate mode; --excitation point: one random point force) "
        "(growth, op-amp clipping; with the ports open too, side by side, and the band kinetic energy of both "
        "runs with a batch-means error against the prediction). --rain: the virtual experiment's ensemble E0/Ec from "
        "ngspice AC (uncorrelated point forces on a grid that is exact rain on the roof for the retained "
        "modes) against the Python kernel. Figures: band_energy.png, opamp_rails.png. Shunts are read from "
        "DIR/<patch name><suffix>.cir and screened first.",
    )
    p.add_argument("config", nargs="?", help="design TOML (default: the built-in benchmark)")
    p.add_argument("--shunts", metavar="DIR", help="directory of the shunt netlists (e.g. netlists/benchmark)")
    p.add_argument(
        "--variant",
        choices=tuple(VARIANTS),
        default="recommended",
        help="which netlist of each patch: <name>.cir (recommended, ideal op-amps), <name>_build.cir "
        "(catalogue op-amps as built) or <name>_passive.cir (default recommended)",
    )
    p.add_argument("--out", default="build/cosim", help="output directory (default build/cosim)")
    p.add_argument("--ac", action="store_true", help="run the AC comparison (the default without --transient)")
    p.add_argument("--transient", type=float, default=None, metavar="SECONDS", help="simulated time, s")
    p.add_argument("--seed", type=int, default=0, help="seed of the random forces, >= 0 (default 0)")
    p.add_argument("--f-cut", type=float, default=None, help="modal cut-off, Hz (default: the band top)")
    p.add_argument("--points", type=int, default=40, help=f"AC frequencies, 2..{MAX_POINTS} (default 40)")
    p.add_argument("--force", type=float, nargs=2, default=None, metavar=("X", "Y"), help="force point, m")
    p.add_argument(
        "--force-rms",
        type=float,
        default=None,
        help="rms of each transient force sample (modal force under rain, point force with --excitation point), "
        "N (default: the level at which the bare plate has the config's [excitation] velocity_rms over the "
        "MOF > 2 band, spice.system.modal_rms_for_velocity / force_rms_for_velocity)",
    )
    p.add_argument(
        "--excitation",
        choices=EXCITATIONS,
        default="rain",
        help="transient excitation: rain (rain on the roof: independent seeded white modal forces of equal rms on "
        "every retained plate mode, exact for them; default) or point (one random force at --force)",
    )
    p.add_argument(
        "--noopac",
        action="store_true",
        help="AC without operating point (ngspice orders the AC matrix: accurate with 1e9-gain ideal op-amps, "
        "but the ordering time grows ~modes^3)",
    )
    p.add_argument(
        "--white",
        action="store_true",
        help="transient forces white up to the sample rate (default: band-passed to the excitation band, "
        "f(MOF=2) .. band.f_max, over which [excitation] velocity_rms is defined)",
    )
    p.add_argument(
        "--dt",
        type=float,
        default=None,
        help="transient force sample step and largest time step, s (default: spice.system.sample_step, 1/20 of "
        "the period of the deck's highest retained plate mode, rounded down to 1, 2 or 5 x 10^k)",
    )
    p.add_argument(
        "--rain",
        action="store_true",
        help="ensemble E0/Ec (open vs shunted) under rain on the roof, ngspice AC against Python (needs --shunts; "
        "one sweep per grid force: keep --f-cut low, e.g. 300 Hz)",
    )
    p.add_argument("--members", type=int, default=2, help=f"--rain: randomised plates, 1..{MAX_MEMBERS} (default 2)")
    p.add_argument(
        "--reduce",
        type=float,
        nargs=2,
        default=None,
        metavar=("F_LO", "F_HI"),
        help="keep only the plate modes in [F_LO, F_HI] Hz in the deck, the others lumped into residual modes "
        "(spice.system.reduce_basis; accuracy in docs/system.md); the Python values are on the full basis",
    )
    p.add_argument(
        "--drive-residual",
        action="store_true",
        help="with --reduce: the point forces also drive the residual modes through the lumped modes' couplings "
        "(build_system(drive_residual=True); docs/system.md); with --rain the grid then covers the lumped modes",
    )
    p.add_argument(
        "--band",
        type=float,
        nargs=2,
        default=None,
        metavar=("F_MIN", "F_MAX"),
        help="AC and rain frequencies and the transient statistics' band, Hz (default: the config's [band] "
        "f_min..f_max)",
    )
    p.set_defaults(func=run)


def _pairs(a):
    import numpy as np

    a = np.asarray(a)
    return np.stack([a.real, a.imag], axis=-1).tolist()


def run(args: argparse.Namespace) -> int:
    """Run ``shuntcircuit cosim`` on the parsed ``args``; returns the exit status (ValueError on bad input)."""
    _run(args)
    return 0


def after_design(config: str | None, shunts, out, options, stream=None) -> list:
    """The co-simulation ``shuntcircuit design`` runs on its own netlists (``[cosim] after_design``): the same
    run as ``shuntcircuit cosim CONFIG --shunts SHUNTS --out OUT --variant V --ac --points N`` and, with a
    transient, ``shuntcircuit cosim CONFIG --shunts SHUNTS --out OUT/transient --variant V --transient T --reduce 0
    F_HI --seed S`` (the AC on the full basis, the transient on the reduced deck it can afford).

    Parameters
    ----------
    config : str or None
        The design's config path (None: the built-in benchmark).
    shunts : path-like
        The directory the design wrote its netlists to.
    out : path-like
        Output directory of the co-simulation.
    options : shuntcircuit.config.CosimOptions
    stream : file-like, optional
        Where its report lines go (default: standard error, so the design's summary stays on standard output).

    Returns
    -------
    list of pathlib.Path
        The files it wrote.
    """
    import contextlib
    import sys
    from pathlib import Path

    parser = argparse.ArgumentParser(prog="shuntcircuit")
    add_parser(parser.add_subparsers())
    base = ["cosim", *([str(config)] if config else []), "--shunts", str(shunts), "--variant", options.variant]
    runs = [base + ["--out", str(out), "--ac", "--points", str(options.points)]]
    if options.transient:
        runs.append(
            base
            + ["--out", str(Path(out) / "transient"), "--transient", repr(float(options.transient))]
            + ["--reduce", "0", repr(float(options.transient_f_hi)), "--seed", str(options.seed)]
        )
    written = []
    with contextlib.redirect_stdout(stream or sys.stderr):
        for argv in runs:
            written += _run(parser.parse_args(argv))
    return written


def _run(args: argparse.Namespace) -> list:
    """The co-simulation of ``args``; returns the paths it wrote."""
    from pathlib import Path

    import numpy as np

    from shuntcircuit import _validation as v
    from shuntcircuit._io import write_json_atomic, write_text_atomic
    from shuntcircuit.cli._checks import in_range, input_file, output_dir
    from shuntcircuit.config import benchmark_config, load_config
    from shuntcircuit.spice import system as S
    from shuntcircuit.stability.nyquist_matrix import plate_source_matrix

    in_range(args.points, "--points", 2, MAX_POINTS, "AC run time grows with the frequencies")
    in_range(args.seed, "--seed", 0, 2**63 - 1)
    in_range(args.members, "--members", 1, MAX_MEMBERS, "one ngspice run per member and case")
    if args.rain and args.shunts is None:
        raise ValueError("--rain needs --shunts DIR (E0/Ec compares open ports with the shunts)")
    if args.f_cut is not None and not 0 < v.positive("--f-cut", args.f_cut, "Hz") <= MAX_F_CUT:
        raise ValueError(f"--f-cut must be in (0, {MAX_F_CUT:g}] Hz (deck size grows with the modes); got {args.f_cut}")
    if args.transient is not None:
        T = v.positive("--transient", args.transient, "s")
        if T > MAX_TRANSIENT:
            raise ValueError(f"--transient must be in (0, {MAX_TRANSIENT:g}] s; got {T!r}")
        if args.shunts is None:
            raise ValueError("--transient needs --shunts DIR (the shunts are what the transient tests)")
        if args.dt is not None:
            dt = v.positive("--dt", args.dt, "s")
            if not dt < T:
                raise ValueError(f"--dt must be below --transient {T!r} s; got {dt!r} s")
    if args.force_rms is not None:
        v.positive("--force-rms", args.force_rms, "N")
    if args.drive_residual and args.reduce is None:
        raise ValueError("--drive-residual needs --reduce F_LO F_HI (only a reduced basis knows its lumped modes)")
    if args.band is not None:
        b_lo, b_hi = (v.positive("--band", x, "Hz") for x in args.band)
        if not b_lo < b_hi:
            raise ValueError(f"--band F_MIN F_MAX needs F_MIN < F_MAX; got {args.band[0]!r} {args.band[1]!r} Hz")
    do_ac = args.ac or (args.transient is None and not args.rain)
    out = output_dir(args.out, "--out")
    cfg = load_config(input_file(args.config, "config")) if args.config else benchmark_config()
    plate, patches = cfg.plate, cfg.piezo_patches()
    files = None
    if args.shunts is not None:
        d = Path(args.shunts)
        if not d.is_dir():
            raise ValueError(f"--shunts {args.shunts!r} is not a directory")
        files = [d / f"{p.name}{VARIANTS[args.variant]}.cir" for p in cfg.patches]
        missing = [str(f) for f in files if not f.is_file()]
        if missing:
            raise ValueError(f"--shunts {args.shunts!r}: missing netlists {', '.join(missing)}")
    f_cut = float(cfg.band.f_max if args.f_cut is None else args.f_cut)
    force = tuple(args.force) if args.force is not None else (0.37 * plate.Lx, 0.61 * plate.Ly)
    force_rms, level = args.force_rms, None
    f_mof2 = 2.0 / float(plate.modal_overlap(1.0))  # the modal overlap grows linearly with frequency
    if args.transient is not None and force_rms is None and not f_mof2 < float(cfg.band.f_max):
        raise ValueError(
            f"--transient without --force-rms: f(MOF=2) = {f_mof2:.4g} Hz is not below band.f_max = "
            f"{cfg.band.f_max:g} Hz, so the config's excitation band is empty; give --force-rms N"
        )
    Ys = plate_source_matrix(plate, patches, f_cut=f_cut)
    f_band = (float(cfg.band.f_min), float(cfg.band.f_max)) if args.band is None else (b_lo, b_hi)
    f = np.geomspace(*f_band, args.points)
    result: dict = {
        "config": cfg.source,
        "f_cut_Hz": f_cut,
        "modes": {"plate": Ys.basis.n_plate, "residual": Ys.basis.n_residual},
        "zeta": Ys.zeta,
        "damping": "viscous (zeta = eta/2 per mode; the hysteretic loss factor has no exact time-domain form)",
        "patches": [p.name for p in cfg.patches],
        "shunts": None if files is None else [str(x) for x in files],
        "force_point_m": list(force),
    }
    deck_basis = Ys.basis
    drive = bool(args.drive_residual)
    if args.reduce is not None:
        deck_basis = S.reduce_basis(Ys.basis, f_lo=args.reduce[0], f_hi=args.reduce[1])
        result["reduced_modes"] = {
            "f_lo_Hz": args.reduce[0],
            "f_hi_Hz": args.reduce[1],
            "plate": deck_basis.n_plate,
            "residual": deck_basis.n_residual,
            "residual_driven_by_forces": drive,
        }
    rain_t = args.excitation == "rain"
    if args.transient is not None:
        if rain_t and drive:
            raise ValueError(
                "--drive-residual with --transient needs --excitation point (the modal rain drives the retained "
                "plate modes only, as the Python model)"
            )
        if args.dt is None:
            dt = S.sample_step(deck_basis)
            if not dt < T:
                raise ValueError(f"--transient {T!r} s is not above the sample step {dt!r} s; give --dt")
        n_samples = (deck_basis.n_plate if rain_t else 1) * (int(T / dt) + 1)
        if n_samples > MAX_FORCE_SAMPLES:
            raise ValueError(
                f"--transient {T:g} s at a {dt:g} s sample step on {deck_basis.n_plate} plate modes needs "
                f"{n_samples:.3g} force samples (at most {MAX_FORCE_SAMPLES:.0e}); shorten --transient or keep fewer "
                "modes in the deck (--reduce 0 500: ~1 min per simulated second)"
            )
        if force_rms is None:
            vel, band = float(cfg.excitation.velocity_rms), (f_mof2, float(cfg.band.f_max))
            force_rms = (
                S.modal_rms_for_velocity(plate, vel, band, dt)
                if rain_t
                else S.force_rms_for_velocity(plate, [force], vel, band, dt)
            )
            level = {"velocity_rms_m_s": vel, "band_Hz": list(band), "bare_plate": True}
    if args.rain:
        # one sweep per grid force: refuse a grid that is too large before anything runs (nominal plate's grid)
        n_grid = _rain_sources(S, deck_basis, drive)
        if n_grid > MAX_RAIN_FORCES:
            raise ValueError(_too_many_forces(n_grid, f_cut, args.reduce))
    sd = S.build_system(
        plate, patches, files, basis=deck_basis, forces=[force], noopac=args.noopac, drive_residual=drive
    )
    write_text_atomic(out / "system.cir", sd.text)
    written = [out / "system.cir"]
    print(f"{cfg.name}: {len(patches)} patches, {Ys.basis.n_plate}+{Ys.basis.n_residual} modes to {f_cut:g} Hz")
    if do_ac:
        result["frequencies_Hz"] = f.tolist()
        if files is None:
            Y = S.ac_admittance_matrix(sd, f)
            Yp = Ys(f)
            rel = float(np.max(np.abs(Y - Yp)) / np.max(np.abs(Yp)))
            result["ac"] = {
                "quantity": "patch short-circuit admittance matrix Y_s (S), [f][k][l] as [re, im]",
                "ngspice": _pairs(Y),
                "python": _pairs(Yp),
                "max_relative_difference": rel,
            }
        else:
            r = S.ac_response(sd, f)
            Ysh = np.stack([cosim.netlist_admittance(p, f) for p in files], axis=1)
            V = cosim.forced_voltages(Ys, S.point_mode_shapes(Ys.basis, [force])[:, 0], Ysh, f)  # on the full basis
            rel_f = np.linalg.norm(r.voltages - V, axis=1) / np.linalg.norm(V, axis=1)
            rel = float(np.max(rel_f))
            result["ac"] = {
                "quantity": "patch voltages (V) under a 1 N point force, [f][k] as [re, im]; Python with the "
                "small-signal admittance of the same netlist cards",
                "ngspice": _pairs(r.voltages),
                "python": _pairs(V),
                "kinetic_energy_J": r.kinetic.tolist(),
                "max_relative_difference": rel,
                "median_relative_difference": float(np.median(rel_f)),
            }
        med = result["ac"].get("median_relative_difference")
        print(
            f"AC at {f.size} frequencies: largest relative difference ngspice vs Python {rel:.3g}"
            + ("" if med is None else f" (median {med:.3g})")
            + ("" if args.reduce is None else "; Python on the full basis: the reduction's error")
        )
    if args.transient is not None:
        result["transient"] = _transient(S, cfg, plate, patches, files, deck_basis, force, T, dt, force_rms, args)
        tr, sd_t = result["transient"].pop("_run")
        if level is not None:
            result["transient"]["excitation_level"] = level
        written += _rails_figure(out / "opamp_rails.png", tr, sd_t, result)
        verdict = "GROWING" if tr.growing else ("LATCHED" if tr.latched else "bounded")
        what = f"{deck_basis.n_plate} modal forces" if rain_t else "point force"
        print(
            f"transient {T:g} s (dt {dt:g} s), {what} of rms {force_rms:.4g} N"
            + ("" if level is None else f" (bare plate {1e3 * level['velocity_rms_m_s']:.4g} mm/s rms)")
            + f": {verdict} (growth ratio {tr.growth_ratio:.3g}, max |v| {tr.max_abs_voltage:.3g} V, "
            f"{tr.wall_time:.1f} s)"
        )
        st = result["transient"]["band_kinetic_energy"]
        if st["computed"]:
            print(
                f"band {st['open']['band_Hz'][0]:.4g}-{st['open']['band_Hz'][1]:.4g} Hz: energy reduction "
                f"{st['reduction_db']:.3f} +/- {st['reduction_db_stderr']:.3f} dB from the time series, "
                f"{st['reduction_db_ac']:.3f} dB predicted ({st['prediction']})"
            )
    if args.rain:
        result["ensemble"] = _ensemble(S, plate, patches, files, f, f_cut, args.members, args.reduce, drive)
        e = result["ensemble"]
        print(
            f"rain on the roof, {args.members} members: E0/Ec band mean {e['ratio_db_mean_ngspice']:.4f} dB "
            f"(ngspice) vs {e['ratio_db_mean_python']:.4f} dB (Python); largest relative energy difference "
            f"{e['max_relative_difference']:.3g}"
            + (
                " (the reduction's; ngspice vs Python on the deck's basis "
                f"{e['max_relative_difference_same_basis']:.3g})"
                if args.reduce is not None
                else ""
            )
        )
        written += _energy_figure(out / "band_energy.png", f, e, result)
    written.append(write_json_atomic(out / "cosim.json", result))
    print(written[-1])
    print(out / "system.cir")
    return written


def _too_many_forces(n: int, f_cut: float, reduce) -> str:
    where = f"--f-cut {f_cut:g} Hz" if reduce is None else f"--reduce {reduce[0]:g} {reduce[1]:g} Hz"
    return f"--rain with {where} needs {n} rain sources (one sweep each; at most {MAX_RAIN_FORCES}); lower " + (
        "--f-cut, or keep fewer modes in the deck with --reduce" if reduce is None else "F_HI"
    )


def _rain_sources(S, basis, drive: bool) -> int:
    """Sweeps of an AC rain run: one per retained plate mode, or per grid force when the residual is driven."""
    return int(S.rain_points(basis, residual=True)[0].shape[0]) if drive else int(basis.n_plate)


def _ensemble(S, plate, patches, files, f, f_cut, n_members, reduce=None, drive=False):
    """E0/Ec of ``n_members`` randomised plates (the virtual experiment's ensemble) from ngspice AC and Python.

    With ``reduce`` the deck of each member keeps only its plate modes in ``[f_lo, f_hi]`` (``reduce_basis`` of
    the member's basis to ``f_cut``); Python runs on the member's full basis (the reduction's error) and on the
    deck's basis (the implementation's agreement)."""
    import numpy as np

    from shuntcircuit.config import ExperimentOptions
    from shuntcircuit.mechanics.modal_basis import modal_basis, patch_geometries
    from shuntcircuit.mechanics.plate import randomised_plates
    from shuntcircuit.transducer.piezo import patch_parameters

    geoms = patch_geometries(plate, patches)
    Cp, g, K = patch_parameters(plate, patches)  # the nominal plate's, on every member (as the experiment)
    Ysh = np.stack([cosim.netlist_admittance(p, f) for p in files], axis=1)
    ex = ExperimentOptions()  # the virtual experiment's default ensemble (seed, spread)
    members = randomised_plates(plate, n_members, ex.seed, ex.spread)
    ng, py, py_same, n_forces = [], [], [], []
    for m in members:
        basis = modal_basis(m, geoms, f_cut)
        deck_basis = basis if reduce is None else S.reduce_basis(basis, f_lo=reduce[0], f_hi=reduce[1])
        n_src = _rain_sources(S, deck_basis, drive)
        if n_src > MAX_RAIN_FORCES:
            raise ValueError(_too_many_forces(n_src, f_cut, reduce))
        kw = dict(basis=deck_basis, Cp=Cp, gamma=g, stiffness=K)
        if drive:
            # the residual modes' generalised forces come from the lumped modes' points: the grid
            pts, wgt = S.rain_points(deck_basis, residual=True)
            kw.update(forces=pts, drive_residual=True)
        else:
            # independent modal forces: the same rain for the retained modes, one source per mode, no couplings
            wgt = m.Lx * m.Ly / 4.0
            kw.update(modal_drive=True)
        sd0 = S.build_system(m, geoms, S.OPEN, **kw)
        r0 = S.ac_rain(sd0, f, wgt)
        r1 = S.ac_rain(S.build_system(m, geoms, files, **kw), f, wgt)
        Y0 = np.full(Ysh.shape, 1.0 / sd0.open_leak + 0j)  # the open ports' leak, in both models
        p0, p1 = cosim.rain_energies(basis, f, Cp, g, K, [Y0, Ysh])
        ng.append((r0.total, r1.total))
        py.append((p0["total"], p1["total"]))
        if reduce is not None:
            q0, q1 = cosim.rain_energies(deck_basis, f, Cp, g, K, [Y0, Ysh], drive)
            py_same.append((q0["total"], q1["total"]))
        n_forces.append(n_src)
    ng, py = np.array(ng), np.array(py)
    rel = float(np.max(np.abs(ng / py - 1)))

    def band_db(e):
        return float(np.mean(10 * np.log10(np.mean(e[:, 0] / e[:, 1], axis=0))))

    out = {
        "quantity": "total plate energy (kinetic + strain, retained and residual modes), J per unit rain intensity; "
        "E0 open ports (leak only), Ec shunted; viscous damping (zeta = eta/2) in both models",
        "members": n_members,
        "ensemble_seed": ex.seed,
        "ensemble_spread": ex.spread,
        "rain_sources": "point forces on the grid of rain_points (drive_residual)"
        if drive
        else "independent modal forces of variance Lx Ly / 4, one per retained plate mode",
        "sources_per_member": n_forces,
        "E0_ngspice": ng[:, 0],
        "Ec_ngspice": ng[:, 1],
        "E0_python": py[:, 0],
        "Ec_python": py[:, 1],
        "ratio_db_mean_ngspice": band_db(ng),
        "ratio_db_mean_python": band_db(py),
        "max_relative_difference": rel,
    }
    if reduce is not None:
        ps = np.array(py_same)
        out["python_basis"] = f"each member's full basis to {f_cut:g} Hz (the deck: reduced, see reduced_modes)"
        out["ratio_db_mean_python_same_basis"] = band_db(ps)
        out["max_relative_difference_same_basis"] = float(np.max(np.abs(ng / ps - 1)))
    return out


def _transient(S, cfg, plate, patches, files, basis, force, T, dt, rms, args) -> dict:
    """The transient with the shunts and, when the run is long enough for band statistics, the same forces with
    the ports open, side by side (two ngspice processes); returns the JSON entry, the shunted run under ``_run``."""
    import math
    from concurrent.futures import ThreadPoolExecutor

    import numpy as np

    rain = args.excitation == "rain"
    drive = bool(args.drive_residual)
    n_src = basis.n_plate if rain else 1
    # the excitation level is defined over the MOF > 2 band: the forces drive that band only (unless --white)
    f_band = None if args.white else (2.0 / float(plate.modal_overlap(1.0)), float(cfg.band.f_max))
    t, w = S.random_forces(n_src, T, dt, rms, args.seed, band=f_band)
    if rain:
        kw = dict(basis=basis, modal_signals=(t, w))
    else:
        kw = dict(basis=basis, forces=[force], force_signals=(t, w), drive_residual=drive)
    sd = S.build_system(plate, patches, files, **kw)
    band = cosim.statistics_band(cfg, T, dt, basis, args.band, f_band)
    with ThreadPoolExecutor(max_workers=2) as pool:
        job = pool.submit(S.transient, sd, T, dt, velocities=True)
        job_open = None
        if band["ok"]:
            job_open = pool.submit(S.transient, S.build_system(plate, patches, S.OPEN, **kw), T, dt, velocities=True)
        tr = job.result()
        tr_open = None if job_open is None else job_open.result()
    out = {
        "seconds": T,
        "dt_s": dt,
        "dt_from": "--dt" if args.dt is not None else "spice.system.sample_step (1/20 of the top mode's period)",
        "seed": args.seed,
        "excitation": "rain on the roof: independent white modal forces of equal sample rms on the "
        f"{basis.n_plate} retained plate modes (exact rain on the roof for them; residual modes not driven)"
        if rain
        else f"one random point force at {list(force)} m",
        "force_rms_N": rms,
        "force_band_Hz": None if f_band is None else list(f_band),
        "force_band": "white samples up to the sample rate (--white)"
        if f_band is None
        else "band-passed to the excitation band (ideal filter on the record's DFT; force_rms_N is the white "
        "samples' rms before it, so the in-band spectrum is pwl_force_psd)",
        "force_rms_is": "each modal force sample" if rain else "each point force sample",
        "force_rms_from": "--force-rms"
        if args.force_rms is not None
        else "excitation.velocity_rms: the bare plate's spatial band-rms velocity (no patches, plate modes to "
        "2 x the band top, viscous damping) under this excitation",
        "ngspice_finished": tr.ngspice_ok,
        "growth_ratio": tr.growth_ratio if math.isfinite(tr.growth_ratio) else None,
        "growing": tr.growing,
        "latched": tr.latched,
        "max_abs_voltage_V": tr.max_abs_voltage if math.isfinite(tr.max_abs_voltage) else None,
        "clipping_fraction": [list(c) for c in tr.clipping],
        "patch_voltage_rms_V": np.sqrt(np.mean(tr.voltages**2, axis=0)).tolist() if tr.growing is False else None,
        "wall_time_s": tr.wall_time,
        "wall_time_open_s": None if tr_open is None else tr_open.wall_time,
    }
    if tr.growing or not band["ok"]:
        why = "the run grows" if tr.growing else band["why"]
        out["band_kinetic_energy"] = {"computed": False, "reason": why}
    else:

        def predict(shunts, ff):
            """Band kinetic energy per unit force-sample variance (J/N^2 per Hz of the force PSD)."""
            if rain:
                # the Python model on the deck's basis (agrees with the deck's AC to ~1e-6, tests): rain of unit
                # intensity is modal force variance Lx Ly / 4
                Ysh = (
                    np.full((ff.size, len(patches)), 1.0 / S.OPEN_LEAK, complex)
                    if shunts == S.OPEN
                    else np.stack([cosim.netlist_admittance(x, ff) for x in shunts], axis=1)
                )
                r = cosim.rain_energies(basis, ff, sd.Cp, sd.gamma, sd.stiffness, [Ysh])[0]
                return r["kinetic"] / (plate.Lx * plate.Ly / 4.0)
            return S.ac_rain(S.build_system(plate, patches, shunts, **kw), ff, 1.0).kinetic

        out["band_kinetic_energy"] = cosim.transient_statistics(
            S, plate, basis, tr, tr_open, band, predict, files, rms, dt, f_band
        )
        out["band_kinetic_energy"]["prediction"] = (
            "Python modal model on the deck's basis, shunts as their netlists' small-signal admittance"
            if rain
            else "ngspice AC of the same deck"
        )
    out["_run"] = (tr, sd)
    return out


def _energy_figure(path, f, e, result):
    import matplotlib.pyplot as plt

    from shuntcircuit.plots.system import plot_band_energy, save_figure

    fig = plot_band_energy(f, e["E0_ngspice"], e["Ec_ngspice"], e["E0_python"], e["Ec_python"])
    saved = save_figure(fig, path, dpi=100)  # a small PNG (~100 kB)
    result.setdefault("figures", []).append(str(saved))
    plt.close(fig)
    return [saved]


def _rails_figure(path, tr, sd, result):
    outs, rails, labels = [], [], []
    for k, (o, r) in enumerate(zip(tr.opamp_out, sd.opamp_rails, strict=True)):
        for j in range(o.shape[1]):
            outs.append(o[:, j])
            rails.append(r[j])
            labels.append(f"patch {k + 1} op-amp {j + 1}")
    if not outs:
        return []
    import matplotlib.pyplot as plt

    from shuntcircuit.plots.system import plot_opamp_rails, save_figure

    fig = plot_opamp_rails(tr.t, outs, rails, labels)
    saved = save_figure(fig, path)
    result.setdefault("figures", []).append(str(saved))
    plt.close(fig)
    return [saved]
