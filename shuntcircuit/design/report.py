"""Turn a :class:`shuntcircuit.design.pipeline.DesignResult` into a Table-1-like text table, a JSON summary and figures.

This is the one place (with the examples) where computation meets plotting: the figures come from
:mod:`shuntcircuit.plots`, imported only inside :func:`write_figures`.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from shuntcircuit._io import jsonable, write_text_atomic
from shuntcircuit.stability.nyquist import format_drift_range

_UNITS = {"Ro": ("kohm", 1e-3), "Lo1": ("H", 1.0), "Co": ("nF", 1e9), "Lo2": ("H", 1.0), "Cn": ("nF", 1e9)}


def component_table(result) -> str:
    """Table 1 analogue: Eq. (38) component values per patch, fit error and stability.

    Parameters
    ----------
    result : DesignResult
        From :func:`shuntcircuit.design.pipeline.run_design`.

    Returns
    -------
    str
        Plain-text table: Ro (kohm), Lo1 and Lo2 (H), Co and Cn (nF) per patch, the fit's RMS relative error,
        its blocked-loop verdict and the recommended design.
    """
    names = [d.name for d in result.patches]
    w = 11
    lines = [f"{'':<14}" + "".join(f"{n:>{w}}" for n in names)]
    for key, (unit, k) in _UNITS.items():
        row = [d.fit.values[key] * k for d in result.patches]
        lines.append(f"{key + ' (' + unit + ')':<14}" + "".join(f"{x:>{w}.4g}" for x in row))
    lines.append(f"{'fit RMS err':<14}" + "".join(f"{d.fit.rms_relative_error:>{w}.2%}" for d in result.patches))
    lines.append(f"{'fit verdict':<14}" + "".join(f"{d.fitted.verdict.status:>{w}}" for d in result.patches))
    lines.append(
        f"{'recommended':<14}"
        + "".join(
            f"{(d.recommended.label.split(' +')[0][: w - 1] if d.recommended else 'NONE'):>{w}}" for d in result.patches
        )
    )
    return "\n".join(lines)


def summary_text(result) -> str:
    """Human-readable summary of a design job: plate, band, the component table and, per patch, the fit's and the
    recommended design's figures of merit and stability evidence.

    Parameters
    ----------
    result : DesignResult
        From :func:`shuntcircuit.design.pipeline.run_design`.

    Returns
    -------
    str
    """
    cfg = result.config
    out = [
        f"shuntcircuit design '{cfg.name}' ({cfg.source})",
        f"plate {cfg.plate.Lx} x {cfg.plate.Ly} x {cfg.plate.h} m, eta {cfg.plate.eta}; "
        f"f(MOF=2) = {result.f_mof2:.1f} Hz; fit band {result.fit_band[0]:.1f}-{result.fit_band[1]:.0f} Hz",
        "",
        "Eq. (38) fit per patch (paper method, Table 1 analogue):",
        component_table(result),
        "",
    ]
    for d in result.patches:
        out.append(f"{d.name}: Cp = {d.Cp * 1e9:.3f} nF; fit, blocked loop: {d.fitted.verdict.summary}")
        out.append(
            f"    fit: efficiency {d.fitted.efficiency:.1%}, {d.fitted.fraction:.0%} of the Eq. (6) "
            "reduction (dB) -- only if it were stable"
        )
        if d.recommended is not None:
            r = d.recommended
            out.append(
                f"    recommended: {r.label} {_values(r.oneport)}: fit error {r.rms_relative_error:.1%}, "
                f"efficiency {r.efficiency:.1%}, {r.fraction:.0%} of the Eq. (6) reduction (dB)"
            )
            if r.realised_verdict is not None:
                out.append(
                    f"    built with NICs and single-pole op-amps: blocked loop {r.realised_verdict.status} "
                    f"(max Re(s) {r.realised_verdict.max_real:+.4g} 1/s)"
                )
            if r.as_built is not None:
                dr = format_drift_range(r.as_built.drift_range, percent=True)
                out.append(
                    f"    as built on the plate (argument principle; ideal and single-pole op-amps, GBW x/ "
                    f"{cfg.stability.gbw_spread:g}): "
                    f"{'stable' if r.as_built.stable else 'NOT stable'} for Cp drift {dr}; "
                    f"{r.as_built.fraction:.0%} of the Eq. (6) reduction with the nominal op-amps"
                )
        else:
            out.append("    recommended: NONE (no design passed every stability check) - nothing to build")
        if d.spice_vs_model:
            worst = max(d.spice_vs_model.values())
            out.append(
                f"    ngspice vs symbolic model, {len(d.spice_vs_model)} netlists: max rel. error {worst:.1e}; "
                "ngspice vs Eq. (22) target (RMS rel.): "
                + ", ".join(f"{k} {x:.1%}" for k, x in d.spice_vs_target.items())
            )
    v = result.coupled_fitted
    out.append(f"coupled plate, all patches with the fitted shunts: {v.status} (max Re(s) {v.max_real:+.4g} 1/s)")
    for d, v in zip(result.drifts, result.coupled_recommended, strict=False):
        out.append(
            f"coupled plate, all patches with the recommended shunts (ideal op-amps), Cp {d:+.0%}: "
            f"{v.status} (max Re(s) {v.max_real:+.4g} 1/s)"
        )
    m = getattr(result, "modal_recommended", None)
    if m is not None:
        out.append(
            f"{m.host}, the recommended shunts as built (single-pole op-amps, GBW x/ "
            f"{result.config.stability.gbw_spread:g}): "
            f"{'stable' if m.stable else 'NOT stable'} for every Cp drift in "
            f"{format_drift_range(m.drift_range, percent=True)}"
        )
    dm = getattr(result, "decay_recommended", None)
    if dm is not None:
        out.append(
            f"the same as built (nominal op-amps and Cp): every loop mode decays faster than {dm.sigma:g} 1/s: "
            f"{'yes' if dm.stable else 'NO'} (shifted argument principle)"
        )
    for why in result.rejected:
        out.append(f"rejected: {why}")
    out.append("")
    out.append("timings (s): " + ", ".join(f"{k} {v:.2f}" for k, v in result.timings.items()))
    return "\n".join(out)


def _values(oneport) -> str:
    return "(" + ", ".join(f"{k} = {x:.4g}" for k, x in oneport.values().items()) + ")"


def summary_dict(result) -> dict:
    """JSON-ready summary for scripts.

    Parameters
    ----------
    result : DesignResult
        From :func:`shuntcircuit.design.pipeline.run_design`.

    Returns
    -------
    dict
        Numbers in SI units (frequencies in Hz, capacitances in F, impedances in ohm).
    """

    def cand(c):
        if c is None:
            return None
        return {
            "label": c.label,
            "stable_blocked_loop": c.stable,
            "verdict_blocked_loop": c.verdict.to_dict(),
            "rms_relative_error": c.rms_relative_error,
            "efficiency": c.efficiency,
            "fraction_of_eq6_db": c.fraction,
            "values": c.oneport.values(),
            "realised_verdict_blocked_loop": (c.realised_verdict.to_dict() if c.realised_verdict is not None else None),
            "as_built": c.as_built.to_dict() if c.as_built is not None else None,
        }

    cfg = result.config
    return jsonable(
        {
            "design": cfg.name,
            "source": cfg.source,
            "f_mof2_hz": result.f_mof2,
            "fit_band_hz": list(result.fit_band),
            "patches": [
                {
                    "name": d.name,
                    "x": d.patch.geometry.x,
                    "y": d.patch.geometry.y,
                    "Cp": d.Cp,
                    "fit": {"values": d.fit.values, "rms_relative_error": d.fit.rms_relative_error},
                    "fitted": cand(d.fitted),
                    "recommended": cand(d.recommended),
                    "candidates": d.report.to_dict() if d.report is not None else None,
                    "netlists": {k: str(p) for k, p in d.netlists.items()},
                    "ngspice_vs_model_max_rel_error": d.spice_vs_model,
                    "ngspice_vs_target_rms_rel_error": d.spice_vs_target,
                }
                for d in result.patches
            ],
            "coupled_fitted": result.coupled_fitted.to_dict(),
            "decay_margin_recommended": (
                {
                    "sigma_per_s": result.decay_recommended.sigma,
                    "met": result.decay_recommended.stable,
                    "modes_slower": result.decay_recommended.n_zeros,
                }
                if getattr(result, "decay_recommended", None) is not None
                else None
            ),
            "modal_recommended": (
                result.modal_recommended.to_dict() if getattr(result, "modal_recommended", None) is not None else None
            ),
            "coupled_recommended": [
                {"cp_drift": d, "verdict": v.to_dict()}
                for d, v in zip(result.drifts, result.coupled_recommended, strict=False)
            ],
            "rejected": list(result.rejected),
            "timings_s": result.timings,
        }
    )


def write_summary(result, out_dir) -> dict[str, Path]:
    """Write ``summary.txt`` and ``summary.json`` into ``out_dir`` (atomically).

    Parameters
    ----------
    result : DesignResult
        From :func:`shuntcircuit.design.pipeline.run_design`.
    out_dir : str or pathlib.Path
        Output directory (created when missing).

    Returns
    -------
    dict of str to pathlib.Path
        File name -> written path.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {
        "summary.txt": write_text_atomic(out_dir / "summary.txt", summary_text(result) + "\n"),
        "summary.json": write_text_atomic(
            out_dir / "summary.json", json.dumps(summary_dict(result), indent=2, sort_keys=True) + "\n"
        ),
    }
    return paths


def write_figures(result, out_dir, ensemble: bool = True) -> dict[str, Path]:
    """Figures 3, 8 and 11 analogues as PNG in ``out_dir``, and the recommended shunt against the drift
    criterion (``drift_<patch>.png``).

    Parameters
    ----------
    result : DesignResult
        From :func:`shuntcircuit.design.pipeline.run_design`.
    out_dir : str or pathlib.Path
        Output directory (created when missing).
    ensemble : bool
        Also compute the Monte Carlo mobility ensemble and draw the Fig. 8 analogue.

    Returns
    -------
    dict of str to pathlib.Path
        File name -> written path.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from shuntcircuit.mechanics.mobility import line_moment_mobility_ensemble
    from shuntcircuit.plots import fitting as pfit
    from shuntcircuit.plots import mobility as pmob
    from shuntcircuit.plots import target as ptar

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    cfg = result.config
    paths = {}

    fig = ptar.plot_energy_ratio(cfg.plate, result.f, N=(1, 2, 4, 6))
    paths["fig3_energy_ratio.png"] = _save(fig, out_dir / "fig3_energy_ratio.png", plt)

    if ensemble:
        g = cfg.patches[0].geometry
        ens = line_moment_mobility_ensemble(
            cfg.plate, g, result.f, n=cfg.ensemble.n, seed=cfg.ensemble.seed, randomisation=cfg.ensemble.randomisation
        )
        fig = pmob.plot_fig8(ens, title=f"{cfg.patches[0].name}: effective line-moment mobility (Fig. 8)")
        paths["fig8_mobility.png"] = _save(fig, out_dir / "fig8_mobility.png", plt)

    for d in result.patches:
        fig = pfit.plot_fit(
            result.f,
            d.Z_target,
            d.fit.oneport.impedance(result.f),
            band=result.fit_band,
            title=f"{d.name}: Eq. (22) target vs Eq. (38) fit",
        )
        paths[f"fig11_fit_{d.name}.png"] = _save(fig, out_dir / f"fig11_fit_{d.name}.png", plt)

    d = next((d for d in result.patches if d.recommended is not None and d.report is not None), None)
    if d is not None:  # the recommended shunt as built against the drift criterion (first such patch)
        from shuntcircuit.circuits import realise
        from shuntcircuit.design.search import opamp_models
        from shuntcircuit.plots import stability as pstab
        from shuntcircuit.stability.nyquist import drift_curve

        host = d.report.host
        f = np.geomspace(1.0, 1e8, 6000)
        curves = []
        for A0, GBW in opamp_models(cfg.opamp.A0, cfg.opamp.GBW, cfg.stability.gbw_spread):
            built = realise(d.recommended.oneport) if A0 is None else realise(d.recommended.oneport, A0=A0, GBW=GBW)
            curves.append(
                (
                    "ideal op-amps" if A0 is None else f"GBW {GBW:.3g} Hz",
                    drift_curve(host.nyquist_source(), built, f, host.Cp),
                )
            )
        fig = pstab.plot_drift_criterion(
            curves, cfg.stability.drift, title=f"{d.name}: {d.recommended.label} (NICs), one patch, infinite plate"
        )
        paths[f"drift_{d.name}.png"] = _save(fig, out_dir / f"drift_{d.name}.png", plt)
    return paths


def _save(fig, path: Path, plt) -> Path:
    from shuntcircuit.plots._common import save_figure

    try:
        return save_figure(fig, path, dpi=110)
    finally:
        plt.close(fig)
