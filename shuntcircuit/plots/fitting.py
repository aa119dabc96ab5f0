"""Fig. 11 analogue: target shunt impedance (dashed) and fitted Eq. (38) circuit (solid), Re and Im panels."""

from __future__ import annotations

import numpy as np

from shuntcircuit.plots._common import frequency_axis, save_figure


def plot_fit(
    result,
    Z_target=None,
    Z_fit=None,
    *,
    band=None,
    f=None,
    ax=None,
    xscale: str = "log",
    title: str | None = None,
    label: str = "fitted circuit",
    target_label: str = "target, Eq. (22)",
):
    """Plot a fit: real part (left) and imaginary part (right) of the impedance (ohm) against frequency (Hz).

    Two call forms:

    * ``plot_fit(result)`` with a :class:`~shuntcircuit.circuits.fitting.FitResult` (or a list of them, e.g. one per
      patch, sharing the panels); keywords ``f`` (and ``Z_target`` on that grid) re-evaluate the fitted
      circuit on another grid, e.g. to show it outside its band;
    * ``plot_fit(f, Z_target, Z_fit, band=(fmin, fmax))`` with plain arrays (Hz, ohm, ohm).

    Target dashed, fitted circuit solid, as the paper's Fig. 11. The fitted band is shaded when more than
    the band is shown.

    Parameters
    ----------
    result : FitResult, sequence of FitResult, or array_like
        The fit(s), or the frequencies (Hz) of the array form.
    Z_target : array_like, optional
        Target impedance, ohm: required in the array form; with ``f``, the target on that grid.
    Z_fit : array_like, optional
        Fitted impedance, ohm (array form only).
    band : (float, float), optional
        Fitted band ``(fmin, fmax)``, Hz; default the fit's band (or the whole grid in the array form).
    f : array_like, optional
        Frequencies (Hz) at which to re-evaluate the fitted circuit(s).
    ax : pair of matplotlib Axes, optional
        Where to draw; default a new figure with two panels.
    xscale : str
        ``"log"`` (default) or ``"linear"`` frequency axis.
    title : str, optional
        Figure title.
    label : str
        Legend label of the fitted circuit.
    target_label : str
        Legend label of the target.

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    TypeError
        In the array form, when ``Z_target`` or ``Z_fit`` is missing.
    ValueError
        In the array form, when ``f``, ``Z_target`` and ``Z_fit`` differ in shape.
    """
    import matplotlib.pyplot as plt

    if isinstance(result, list | tuple) or hasattr(result, "oneport"):
        results = list(result) if isinstance(result, list | tuple) else [result]
        curves = []
        for res in results:
            ff = res.f if f is None else np.asarray(f, dtype=float)
            zt = res.Z_target if f is None else (None if Z_target is None else np.asarray(Z_target, complex))
            zf = res.Z_fit if f is None else res.oneport.impedance(ff)
            curves.append((ff, zt, zf, res.rms_relative_error))
        band = results[0].band if band is None else band
    else:
        ff = np.asarray(result, dtype=float)
        if Z_target is None or Z_fit is None:
            raise TypeError("plot_fit(f, Z_target, Z_fit): Z_target and Z_fit are needed with a frequency array")
        zt, zf = np.asarray(Z_target, complex), np.asarray(Z_fit, complex)
        if not zt.shape == zf.shape == ff.shape:
            raise ValueError(f"f, Z_target and Z_fit must have one shape; got {ff.shape}, {zt.shape}, {zf.shape}")
        sel = np.ones(ff.shape, bool) if band is None else (ff >= band[0]) & (ff <= band[1])
        rms = float(np.sqrt(np.mean(np.abs(zf[sel] - zt[sel]) ** 2 / np.abs(zt[sel]) ** 2)))
        curves = [(ff, zt, zf, rms)]
        band = (float(ff.min()), float(ff.max())) if band is None else band
    from matplotlib.ticker import LogLocator, NullFormatter, ScalarFormatter

    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    lo, hi = np.inf, -np.inf
    if ax is None:
        fig, ax = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True)
    fig = ax[0].figure
    for i, (ff, zt, zf, rms) in enumerate(curves):
        order = np.argsort(ff)  # lines need increasing frequency
        ff, zf = ff[order], zf[order]
        zt = None if zt is None else zt[order]
        c = colors[i % len(colors)]
        tc = "k" if len(curves) == 1 else c
        lo, hi = min(lo, float(np.min(ff))), max(hi, float(np.max(ff)))
        suffix = f" {i + 1}" if len(curves) > 1 else ""
        for k, part in enumerate((np.real, np.imag)):
            ax[k].plot(ff, part(zf), "-", color=c, lw=1.6, label=f"{label}{suffix} (RMS rel. err. {100 * rms:.2g} %)")
            if zt is not None:  # dashed on top, so that a perfect fit still shows both
                ax[k].plot(ff, part(zt), "--", color=tc, lw=1.2, label=target_label + suffix, zorder=3)
    for k, name in enumerate(("Re", "Im")):
        frequency_axis(ax[k], f"{name} Z_sh (ohm)", xscale)
        if xscale == "log":
            ax[k].xaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
            ax[k].xaxis.set_major_formatter(ScalarFormatter())
            ax[k].xaxis.set_minor_formatter(NullFormatter())
        if lo < band[0] or hi > band[1]:  # shade the fitted band only when more is shown
            ax[k].axvspan(*band, color="0.92", zorder=0)
    ax[0].legend(fontsize="small")
    fig.suptitle(title or "Shunt impedance: target (dashed) and fitted Eq. (38) circuit (solid)")
    return fig


__all__ = ["plot_fit", "save_figure"]
