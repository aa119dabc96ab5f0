"""The co-simulation's Python side: the shunts' small-signal admittance from their netlists, the patch voltages
under a point force and the rain-on-the-roof energies of the modal plate (the twins of the ngspice deck of
:mod:`shuntcircuit.spice.system`), and the statistics of a transient's band kinetic energy (batch means).
SI units. See ``docs/system.md``.
"""

from __future__ import annotations

#: batches of the transient statistics
N_SEGMENTS = 8


def netlist_admittance(path, f):
    """Small-signal admittance (S) of a shunt netlist from the MNA of its parsed cards."""
    from shuntcircuit.spice.reader import flatten, parse_netlist, pick_subckt
    from shuntcircuit.stability import mna
    from shuntcircuit.stability.loop import netlist_branches

    with open(path, encoding="ascii") as fh:
        subs = parse_netlist(fh.read())
    br, n = netlist_branches(flatten(subs, pick_subckt(subs)))
    G, C, b, _, src = mna._assemble(br, n, 0.0)
    return mna.mna_solve(G, C, b, f)[:, src]


def forced_voltages(Ys, phi, Ysh, f):
    """Python patch voltages: ``(Y_s + diag Y_sh) V = s Gamma Psi^T (Delta + Psi K Psi^T)^-1 phi`` (1 N)."""
    import numpy as np

    b = Ys.basis
    out = []
    for si, Y, y in zip(2j * np.pi * f, Ys(f), Ysh, strict=True):
        D = np.diag(b.mass * (si**2 + 2 * Ys.zeta * b.omega * si + b.omega**2)) + (b.psi * Ys.stiffness) @ b.psi.T
        rhs = si * Ys.gamma * (b.psi.T @ np.linalg.solve(D, phi))
        out.append(np.linalg.solve(Y + np.diag(y), rhs))
    return np.array(out)


def rain_energies(basis, f, Cp, gamma, Kp, Ysh_list, drive: bool = False):
    """Rain-on-the-roof energies of the Python model on ``basis`` (viscous damping), per unit rain intensity.

    Without ``drive``: :func:`shuntcircuit.stability.coupled.responses_on_basis` (its residual modes are not
    driven). With ``drive`` (a :class:`~shuntcircuit.spice.system.ReducedBasis`): the twin of a deck built with
    ``drive_residual=True``, the same plus the response to the residual modes' generalised forces
    ``force_map F_lumped``, of covariance ``(Lx Ly / 4) T T^T`` (white pressure drives the lumped modes
    independently of each other and of the retained ones), by the same Woodbury solve.

    Parameters
    ----------
    basis : ModalBasis
        The basis.
    f : ndarray
        Frequencies, Hz.
    Cp, gamma, Kp : ndarray, shape (N,)
        Patch parameters (F, N/V, N/m).
    Ysh_list : sequence of ndarray, shape (f.size, N)
        Shunt admittances of each case, S.
    drive : bool
        Drive the residual modes.

    Returns
    -------
    list of dict
        Per case: ``kinetic``, ``potential``, ``residual_kinetic``, ``residual_potential``, ``total`` (J) and
        ``voltage_power`` (V^2, shape (f.size, N)).
    """
    import numpy as np

    from shuntcircuit.stability.coupled import responses_on_basis

    names = ("kinetic", "potential", "residual_kinetic", "residual_potential", "voltage_power")
    base = responses_on_basis(basis, f, Cp, gamma, Kp, Ysh_list, damping="viscous")
    out = [{k: np.array(getattr(b, k)) for k in names} for b in base]
    if drive:
        pl, M, Om, n, P = basis.plate, basis.mass, basis.omega, basis.n_plate, basis.psi
        T = basis.force_map
        e, Q = np.linalg.eigh(pl.Lx * pl.Ly / 4.0 * T @ T.T)
        pos = e > 0
        Fc = np.zeros((basis.n_modes, int(np.count_nonzero(pos))))
        Fc[n:] = Q[:, pos] * np.sqrt(e[pos])[None, :]  # force columns: covariance sum col col^T
        w = 2 * np.pi * f
        s = 1j * w
        A = 1.0 / (M * (s[:, None] ** 2 + 2 * (pl.eta / 2.0) * Om[None, :] * s[:, None] + Om[None, :] ** 2))
        Smat = np.einsum("ik,fi,il->fkl", P, A, P)
        AF = A[:, :, None] * Fc[None]
        x = np.einsum("ik,fic->fkc", P, AF)
        for Ysh, r in zip(Ysh_list, out, strict=True):
            E = s[:, None] * Cp[None, :] + Ysh
            G = Kp[None, :] + s[:, None] * gamma[None, :] ** 2 / E
            W = np.linalg.inv(np.eye(P.shape[1])[None] / G[:, :, None] + Smat)
            q = AF - A[:, :, None] * np.einsum("ik,fkc->fic", P, W @ x)  # H = A - A Psi W Psi^T A
            q2 = np.sum(np.abs(q) ** 2, axis=2)
            kin, pot = 0.25 * M * w[:, None] ** 2 * q2, 0.25 * M * Om[None, :] ** 2 * q2
            th = np.einsum("ik,fic->fkc", P, q)
            r["kinetic"] = r["kinetic"] + kin[:, :n].sum(1)
            r["potential"] = r["potential"] + pot[:, :n].sum(1)
            r["residual_kinetic"] = r["residual_kinetic"] + kin[:, n:].sum(1)
            r["residual_potential"] = r["residual_potential"] + pot[:, n:].sum(1)
            r["voltage_power"] = r["voltage_power"] + np.sum(
                np.abs(s[:, None, None] * gamma[None, :, None] * th / E[:, :, None]) ** 2, axis=2
            )
    for r in out:
        r["total"] = r["kinetic"] + r["potential"] + r["residual_kinetic"] + r["residual_potential"]
    return out


def statistics_band(cfg, T: float, dt: float, basis, band=None, force_band=None) -> dict:
    """The band of the transient statistics (``band``, else the config's) and whether the run is long enough;
    inside ``force_band`` (the forces' band) by two bins of the segments, clear of the filter's edges."""
    t_settle = 0.2 * T
    seg = (T - t_settle) / N_SEGMENTS
    lo, hi = (float(cfg.band.f_min), float(cfg.band.f_max)) if band is None else (float(band[0]), float(band[1]))
    f_lo = max(lo, 4.0 / seg)
    # the deck's own modes bound the band (with --reduce they stop at F_HI: above it nothing resonates)
    f_hi = min(hi, float(basis.f_cut), 0.25 / dt)
    if force_band is not None:
        f_lo, f_hi = max(f_lo, force_band[0] + 2.0 / seg), min(f_hi, force_band[1] - 2.0 / seg)
    # fewer than ~5 frequency bins of the segments in the band: the window's edges dominate the estimate
    ok = bool(f_hi - f_lo >= 5.0 / seg)
    why = None if ok else f"the run is too short for 5 bins of {1 / seg:.3g} Hz in the band"
    return {"ok": ok, "why": why, "t_settle": t_settle, "segment": seg, "f_lo": f_lo, "f_hi": f_hi}


def transient_statistics(S, plate, basis, tr, tr_open, band, predict, files, rms, dt, force_band=None):
    """Band kinetic energy of the shunted run and of the open one, each with its batch-means error and the
    prediction; the reduction E_open / E_shunted paired over the segments."""
    import math

    import numpy as np

    f_lo, f_hi, t_settle, seg = band["f_lo"], band["f_hi"], band["t_settle"], band["segment"]
    # batch means need segments longer than the band's modal decay time 1/(zeta omega) (largest at f_lo): shorter
    # segments are correlated and the standard errors come out too small (seen: two seeds 4.5 sigma apart at 20 ms
    # segments against a 45 ms decay time)
    tau = 1.0 / (plate.eta / 2.0 * 2.0 * math.pi * f_lo)
    out = {
        "computed": True,
        "t_settle_s": t_settle,
        "segments": N_SEGMENTS,
        "segment_s": seg,
        "decay_time_at_band_start_s": tau,
        "errors_trustworthy": bool(seg >= 3.0 * tau),
    }
    bands = {}
    for name, run, shunts in (("open", tr_open, S.OPEN), ("shunted", tr, files)):
        n = basis.n_plate
        bp = S.band_power(run.t, run.velocities[:, :n], f_lo, f_hi, dt=dt, t_settle=t_settle, n_segments=N_SEGMENTS)
        ff = np.linspace(bp.f_lo, bp.f_hi, 800)
        psd = S.pwl_force_psd(ff, dt, rms)
        if force_band is not None:  # the forces' spectrum ends at their band (the bins' half-widths may cross it)
            psd = psd * ((ff >= force_band[0]) & (ff <= force_band[1]))
        pred = float(np.trapezoid(psd * 2.0 * predict(shunts, ff), ff))
        bands[name] = bp
        out[name] = {
            "band_Hz": [bp.f_lo, bp.f_hi],
            "kinetic_energy_J": 0.5 * basis.mass * bp.mean,
            "stderr_J": 0.5 * basis.mass * bp.stderr,
            # spatial mean square velocity (1/A) int v^2 dA = sum_i <u_i^2> / 4 (int phi_i^2 dA = A/4)
            "spatial_rms_velocity_m_s": math.sqrt(bp.mean / 4.0),
            "ac_prediction_J": pred,
        }
    ratio = bands["open"].segments / bands["shunted"].segments
    out["reduction_db"] = float(10 * math.log10(ratio.mean()))
    out["reduction_db_stderr"] = float(10 / math.log(10) * ratio.std(ddof=1) / math.sqrt(ratio.size) / ratio.mean())
    out["reduction_db_ac"] = float(10 * math.log10(out["open"]["ac_prediction_J"] / out["shunted"]["ac_prediction_J"]))
    return out
