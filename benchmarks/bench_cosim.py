"""Cost of the whole-system ngspice deck (shuntcircuit.spice.system) against modes and patches.

For each case: modes in the deck (plate + residual), element cards, deck size, the time to write it, and the
ngspice AC run time at 401 log-spaced frequencies, 20 Hz .. 3 kHz (one ``ac`` command): one column of the short-circuit
admittance matrix (one sweep; the N x N matrix costs N sweeps), the same sweep with the benchmark's ideal
NIC shunts on every patch, with the operating point and with ``noopac`` (ngspice orders the AC matrix
itself; only up to NOOPAC_MAX_MODES modes), and a
transient of ``--tran`` seconds with the TL072 shunts as built (``--tran 0`` to skip).

Targets of the benchmark (6 patches, modes to 2x the band top = 6 kHz plus the residual): deck written < 1 s,
AC at 400 frequencies < 20 s, transient of 1 s < 2 min on 2 cores.
Run: python benchmarks/bench_cosim.py [--f-cut 500 1000 2000 6000] [--patches 1 3 6] [--tran 0.01]
     python benchmarks/bench_cosim.py --reduce 3000 3300 --f-lo 150 [--drive] [--no-spice]  (deck reduction)
     python benchmarks/bench_cosim.py --rain-tran 0.2 --f-hi 300 500 1000  (rain-on-the-roof transient cost)
     python benchmarks/bench_cosim.py --tables 5000 10000 20000  (sampled sources: PWL against filesource)
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from shuntcircuit.config import benchmark_config
from shuntcircuit.spice import system as S
from shuntcircuit.spice.runner import log_grid

#: largest deck (modes) whose noopac sweep is timed
NOOPAC_MAX_MODES = 250


def case(plate, patches, f_cut, tran, shunted=True):
    t0 = time.perf_counter()
    sd = S.build_system(plate, patches, f_cut=f_cut)
    t_write = time.perf_counter() - t0
    f = log_grid(20.0, 3000.0, 184)  # 401 log-spaced points, 20 Hz .. 3 kHz: one ngspice command
    # one column: one sweep (ngspice's cost per AC analysis of the deck)
    t0 = time.perf_counter()
    S._ac_runs(sd.text, f, [["alter @vp1[acmag]=1"]], ["i(vp1)"], 3600.0)
    t_ac = time.perf_counter() - t0
    names = [f"P{k + 1}" for k in range(len(patches))]
    t_sh = t_no = t_tr = float("nan")
    if shunted and len(patches) <= 6:
        files = [f"netlists/benchmark/{n}.cir" for n in names]
        for noopac in (False, True):
            if noopac and sd.basis.n_modes > NOOPAC_MAX_MODES:
                continue  # the AC ordering grows ~n^3: 19 s at 244 modes already
            sd_sh = S.build_system(plate, patches, files, basis=sd.basis, forces=[(0.37, 0.61)], noopac=noopac)
            t0 = time.perf_counter()
            S._ac_runs(sd_sh.text, f, [[]], ["v(p1)"], 3600.0)
            if noopac:
                t_no = time.perf_counter() - t0
            else:
                t_sh = time.perf_counter() - t0
        if tran > 0:
            dt = 2e-5  # one random force (the rain transient: --rain-tran)
            t, w = S.random_forces(1, tran, dt, 1.0, seed=0)
            files = [f"netlists/benchmark/{n}_build.cir" for n in names]
            sd_tr = S.build_system(plate, patches, files, basis=sd.basis, forces=[(0.37, 0.61)], force_signals=(t, w))
            t_tr = S.transient(sd_tr, tran, dt, timeout=3600.0).wall_time
    return sd, t_write, t_ac, t_sh, t_no, t_tr


# ------------------------------------------------------------------------------------------ rain transient


def rain_transient(plate, patches, f_his, T, timeout):
    """Wall time of a rain-on-the-roof transient (independent modal forces on every retained plate mode, the
    default sample step) with the TL072 shunts as built, on decks reduced to plate modes below each f_hi."""
    from shuntcircuit.stability.nyquist_matrix import plate_source_matrix

    full = plate_source_matrix(plate, patches, f_cut=3000.0).basis
    files = [f"netlists/benchmark/P{k + 1}_build.cir" for k in range(len(patches))]
    print(f"\nrain transient {T:g} s, TL072 shunts, 6 patches, plate modes below f_hi (the rest lumped)")
    print(
        "| f_hi (Hz) | modes | sample step (s) | deck of 1 s written (s) | steps | wall (s) "
        "| wall per simulated s (s) |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for f_hi in f_his:
        b = S.reduce_basis(full, f_lo=0.0, f_hi=f_hi)
        dt = S.sample_step(b)
        t0 = time.perf_counter()  # the deck target is for 1 s of forces: draw, filter and write them
        t1, w1 = S.random_forces(b.n_plate, 1.0, dt, 0.2, seed=0, band=(194.6, 3000.0))
        S.build_system(plate, patches, files, basis=b, modal_signals=(t1, w1))
        t_write = time.perf_counter() - t0
        t, w = S.random_forces(b.n_plate, T, dt, 0.2, seed=0, band=(194.6, 3000.0))
        sd = S.build_system(plate, patches, files, basis=b, modal_signals=(t, w))
        tr = S.transient(sd, T, dt, timeout=timeout)
        print(
            f"| {f_hi:g} | {b.n_plate}+{b.n_residual} | {dt:g} | {t_write:.2f} | {tr.n_steps} | {tr.wall_time:.1f} | "
            f"{tr.wall_time / T:.0f} |",
            flush=True,
        )


def sampled_sources(ns, k=20, dt=1e-4, timeout=600.0):
    """ngspice run time of ``k`` sampled sources of n samples each driving RC loads: PWL sources (searched
    from the start of their table at every evaluation) against the XSPICE filesource tables the system deck
    uses, side by side in one run."""
    from shuntcircuit.spice.runner import run_batch
    from shuntcircuit.spice.writer import format_samples

    print(f"\n{k} sampled sources into RC loads, sample step {dt:g} s")
    print("| samples | PWL (s) | filesource (s) | ratio |")
    print("| --- | --- | --- | --- |")
    for n in ns:
        t = np.arange(n) * dt
        w = np.random.default_rng(0).normal(size=(k, n))
        loads = [ln for j in range(k) for ln in (f"R{j} a{j} b{j} 1k", f"C{j} b{j} 0 1u")]
        pwl = ["pwl sources"]
        for j in range(k):
            pairs = [f"{a} {b}" for a, b in zip(format_samples(t), format_samples(w[j]), strict=True)]
            pwl += [f"V{j} a{j} 0 dc 0 pwl("] + ["+ " + " ".join(pairs[i : i + 8]) for i in range(0, n, 8)] + ["+ )"]
        lines, tables = S._signal_sources(t, [(f"a{j}", w[j]) for j in range(k)])
        cmd = [f"tran {dt} {(n - 1) * dt} 0 {dt} uic"]
        times = []
        for deck, files in ((pwl + loads, None), (["filesource tables"] + lines + loads, dict(tables))):
            t0 = time.perf_counter()
            run_batch("\n".join(deck) + "\n.end\n", cmd, ["v(a0)"], timeout=timeout, files=files)
            times.append(time.perf_counter() - t0)
        print(f"| {n} | {times[0]:.2f} | {times[1]:.2f} | {times[0] / times[1]:.0f} |", flush=True)


# ------------------------------------------------------------------------------------------ deck reduction


def _python_voltages(Ys, phi, Ysh, f):
    """Patch voltages under a 1 N point force (Python): ``(Y_s + diag Y_sh) V = s Gamma (I + S K)^-1 Psi^T A phi``
    with ``A = Delta^-1`` and ``S = Psi^T A Psi`` (Woodbury: no n_modes x n_modes solve)."""
    b = Ys.basis
    s = 2j * np.pi * f
    A = 1.0 / (b.mass * (s[:, None] ** 2 + 2 * Ys.zeta * b.omega[None, :] * s[:, None] + b.omega[None, :] ** 2))
    S_ = np.einsum("ik,fi,il->fkl", b.psi, A, b.psi)
    x = np.einsum("ik,fi->fk", b.psi, A * phi[None, :])
    N = b.n_patches
    PtHphi = np.linalg.solve(np.eye(N)[None] + S_ * Ys.stiffness[None, None, :], x[..., None])[..., 0]
    rhs = s[:, None] * Ys.gamma[None, :] * PtHphi
    return np.linalg.solve(Ys(f) + Ysh[:, :, None] * np.eye(N)[None], rhs[..., None])[..., 0]


def _rel_per_f(a, b):
    ax = tuple(range(1, a.ndim))
    return np.sqrt(np.sum(np.abs(a - b) ** 2, axis=ax) / np.sum(np.abs(b) ** 2, axis=ax))


def reduction(plate, patches, cfg, f_full, cases, timeout, spice=True, drive=(False,)):
    """Accuracy lost (Python on the reduced basis against Python on the full basis, in the band) and the ngspice
    time gained, for each ``(f_lo, f_hi)`` of ``cases``; with the residual modes driven by the forces or not
    (``drive``; the driven case's Python side is ``shuntcircuit.experiment.cosim.rain_energies`` and the point-force
    solve with the residual rows of ``point_mode_shapes(..., residual=True)``)."""
    from shuntcircuit.experiment.cosim import rain_energies
    from shuntcircuit.spice.reader import flatten, parse_netlist, pick_subckt
    from shuntcircuit.spice.runner import SpiceError
    from shuntcircuit.stability import mna
    from shuntcircuit.stability.coupled import responses_on_basis
    from shuntcircuit.stability.loop import netlist_branches
    from shuntcircuit.stability.nyquist_matrix import plate_source_matrix

    f_mof2 = 2.0 / float(plate.modal_overlap(1.0))  # the MOF grows linearly with frequency
    f = np.geomspace(max(f_mof2, float(cfg.band.f_min)), float(cfg.band.f_max), 400)
    files = [f"netlists/benchmark/P{k + 1}_passive.cir" for k in range(len(patches))]
    Ysh = []
    for p in files:
        with open(p, encoding="ascii") as fh:
            subs = parse_netlist(fh.read())
        br, n = netlist_branches(flatten(subs, pick_subckt(subs)))
        G, C, bb, _, src = mna._assemble(br, n, 0.0)
        Ysh.append(mna.mna_solve(G, C, bb, f)[:, src])
    Ysh = np.stack(Ysh, axis=1)
    force = (0.37 * plate.Lx, 0.61 * plate.Ly)
    full = plate_source_matrix(plate, patches, f_cut=f_full)
    Yf = full(f)
    phi_f = S.point_mode_shapes(full.basis, [force])[:, 0]
    Vf = _python_voltages(full, phi_f, Ysh, f)
    Cp, g, K = full.Cp, full.gamma, full.stiffness
    rain_f = responses_on_basis(full.basis, f, Cp, g, K, [np.zeros_like(Ysh), Ysh], damping="viscous")
    db_f = 10 * np.log10(rain_f[0].total / rain_f[1].total)
    print(
        f"\nfull basis: {full.basis.n_plate}+{full.basis.n_residual} modes to {f_full:g} Hz; band "
        f"{f[0]:.4g}..{f[-1]:g} Hz, 400 log points; E0/Ec band mean {np.mean(db_f):.3f} dB (viscous, passive shunts)"
    )
    print(
        "\n| f_lo (Hz) | f_hi (Hz) | residual driven | modes | elements | Y_s max rel | V max (median) rel "
        "| E0 max (median) rel | Ec max rel "
        "| E0/Ec dB max abs | band mean dB diff | ngspice Y_s, 6 sweeps (s) | ngspice V, 1 sweep (s) "
        "| ngspice vs Python |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for f_lo, f_hi in cases:
        red = S.reduce_basis(full.basis, f_lo=f_lo, f_hi=f_hi)
        Yr = plate_source_matrix(plate, patches, basis=red)
        for dr in drive:
            phi_r = S.point_mode_shapes(red, [force], residual=dr)[:, 0]
            Vr = _python_voltages(Yr, phi_r, Ysh, f)
            rain_r = rain_energies(red, f, Cp, g, K, [np.zeros_like(Ysh), Ysh], drive=dr)
            t0r, t1r = rain_r[0]["total"], rain_r[1]["total"]
            db_r = 10 * np.log10(t0r / t1r)
            e0 = np.max(np.abs(t0r / rain_f[0].total - 1))
            ec = np.max(np.abs(t1r / rain_f[1].total - 1))
            sd = S.build_system(plate, patches, basis=red)
            t_y = t_v = math.nan
            agree = math.nan
            try:
                if not spice:
                    raise SpiceError("not run (--no-spice)")
                t0 = time.perf_counter()
                Yn = S.ac_admittance_matrix(sd, f, timeout=timeout)
                t_y = time.perf_counter() - t0
                sd_v = S.build_system(plate, patches, files, basis=red, forces=[force], drive_residual=dr)
                t0 = time.perf_counter()
                Vn = S.ac_response(sd_v, f, timeout=timeout).voltages
                t_v = time.perf_counter() - t0
                agree = max(float(np.max(_rel_per_f(Yn, Yr(f)))), float(np.max(_rel_per_f(Vn, Vr))))
            except SpiceError as exc:
                if spice:
                    print(f"  ngspice: {str(exc).splitlines()[0]}")
            print(
                f"| {f_lo if f_lo is not None else '-'} | {f_hi:g} | {'yes' if dr else 'no'} | "
                f"{red.n_plate}+{red.n_residual} | {sd.n_elements} | "
                f"{np.max(_rel_per_f(Yr(f), Yf)):.2e} | {np.max(_rel_per_f(Vr, Vf)):.2e} "
                f"({np.median(_rel_per_f(Vr, Vf)):.1e}) | {e0:.2e} "
                f"({np.median(np.abs(t0r / rain_f[0].total - 1)):.1e}) | {ec:.2e} | "
                f"{np.max(np.abs(db_r - db_f)):.3f} | {np.mean(db_r) - np.mean(db_f):+.4f} | {t_y:.1f} | {t_v:.1f} | "
                f"{agree:.1e} |",
                flush=True,
            )


# ------------------------------------------------------------------------------------------ transient options


def transient_options(plate, patches, f_cut, T, timeout):
    """Wall time, steps and the patch-voltage error against a tight reference (reltol 1e-5) of ngspice
    transient options, TL072 shunts as built, one random force sampled at 20 us."""
    from shuntcircuit.mechanics.modal_basis import modal_basis

    dt = 2e-5
    names = [f"P{k + 1}" for k in range(len(patches))]
    files = [f"netlists/benchmark/{n}_build.cir" for n in names]
    force = [(0.37 * plate.Lx, 0.61 * plate.Ly)]
    t, w = S.random_forces(1, T, dt, 1.0, seed=0)
    full = modal_basis(plate, patches, f_cut)
    cases = [
        ("reference: reltol 1e-5", full, dt, dt, {"reltol": 1e-5}),
        ("default (trap, reltol 1e-3, trtol 7)", full, dt, dt, None),
        ("reltol 1e-2", full, dt, dt, {"reltol": 1e-2}),
        ("trtol 50", full, dt, dt, {"trtol": 50}),
        ("method gear", full, dt, dt, {"method": "gear"}),
        ("gear, reltol 1e-2, trtol 50", full, dt, dt, {"method": "gear", "reltol": 1e-2, "trtol": 50}),
        ("max step 10 x sample step", full, dt, 10 * dt, None),
        ("no residual modes", modal_basis(plate, patches, f_cut, residual=False), dt, dt, None),
    ]
    print(f"\ntransient {T:g} s, TL072 shunts, modes to {f_cut:g} Hz, force sampled at {dt:g} s")
    print("\n| case | modes | steps | wall (s) | ms / step | patch-voltage error vs reference (rms rel) |")
    print("| --- | --- | --- | --- | --- | --- |")
    ref = None
    tu = np.arange(0.0, T, dt)
    for label, basis, step, tmax, opts in cases:
        sd = S.build_system(plate, patches, files, basis=basis, forces=force, force_signals=(t, w))
        tr = S.transient(sd, T, step, timeout=timeout, max_step=tmax, options=opts)
        V = np.stack([np.interp(tu, tr.t, tr.voltages[:, k]) for k in range(len(patches))], axis=1)
        if ref is None:
            ref = V
        err = float(np.sqrt(np.mean((V - ref) ** 2) / np.mean(ref**2)))
        print(
            f"| {label} | {basis.n_plate}+{basis.n_residual} | {tr.n_steps} | {tr.wall_time:.2f} | "
            f"{1e3 * tr.wall_time / tr.n_steps:.2f} | {err:.1e} |",
            flush=True,
        )


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--f-cut", type=float, nargs="+", default=[500.0, 1000.0, 2000.0])
    ap.add_argument("--patches", type=int, nargs="+", default=[1, 3, 6])
    ap.add_argument("--tran", type=float, default=0.01, help="simulated seconds of the transient (0: skip)")
    ap.add_argument(
        "--reduce",
        type=float,
        nargs="*",
        default=None,
        metavar="F_HI",
        help="deck reduction: the full basis to --full Hz against reduced ones keeping modes to each F_HI (Hz)",
    )
    ap.add_argument("--f-lo", type=float, nargs="*", default=[], help="with --reduce: also these f_lo (Hz)")
    ap.add_argument("--full", type=float, default=6000.0, help="with --reduce: the full basis's cut-off, Hz")
    ap.add_argument("--timeout", type=float, default=300.0, help="seconds allowed per ngspice run")
    ap.add_argument("--no-spice", action="store_true", help="with --reduce: the accuracy only (Python)")
    ap.add_argument(
        "--drive",
        action="store_true",
        help="with --reduce: each case also with the residual modes driven by the forces (drive_residual)",
    )
    ap.add_argument(
        "--tran-options", type=float, default=None, metavar="SECONDS", help="time ngspice transient options"
    )
    ap.add_argument("--rain-tran", type=float, default=None, metavar="SECONDS", help="time rain-on-the-roof transients")
    ap.add_argument("--f-hi", type=float, nargs="+", default=[300.0, 500.0, 1000.0], help="with --rain-tran, Hz")
    ap.add_argument("--tables", type=int, nargs="+", default=None, metavar="N", help="time PWL against filesource")
    args = ap.parse_args()
    cfg = benchmark_config()
    plate, patches = cfg.plate, cfg.piezo_patches()
    if args.tables is not None:
        sampled_sources(args.tables, timeout=args.timeout)
        return
    if args.rain_tran is not None:
        rain_transient(plate, patches, args.f_hi, args.rain_tran, args.timeout)
        return
    if args.tran_options is not None:
        transient_options(plate, patches, max(args.f_cut), args.tran_options, args.timeout)
        return
    if args.reduce is not None:
        hi = args.reduce or [3300.0, 4000.0]
        cases = [(None, h) for h in hi] + [(lo, hi[0]) for lo in args.f_lo]
        drive = (False, True) if args.drive else (False,)
        reduction(plate, patches, cfg, args.full, cases, args.timeout, spice=not args.no_spice, drive=drive)
        return
    print(
        "| patches | f_cut (Hz) | modes | elements | deck (kB) | write (s) | AC 401 f, 1 sweep (s) "
        f"| AC with NIC shunts (s) | same, noopac (s) | transient {args.tran:g} s (s) |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    runs = [(6, fc) for fc in args.f_cut] + [(n, max(args.f_cut)) for n in args.patches if n != 6]
    for n, fc in runs:
        sd, tw, ta, ts, tn, tt = case(plate, patches[:n], fc, args.tran)
        b = sd.basis
        print(
            f"| {n} | {fc:g} | {b.n_plate}+{b.n_residual} | {sd.n_elements} | {len(sd.text) / 1e3:.0f} | "
            f"{tw:.3f} | {ta:.2f} | {ts:.2f} | {tn:.2f} | {tt:.1f} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
