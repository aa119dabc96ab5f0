"""Fig. 8 analogue: finite-plate ensemble members, their mean and the infinite-plate estimate of ``Y_L``.

Only this plotting package imports matplotlib; the computation (:mod:`shuntcircuit.mechanics.mobility`) never
imports it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from shuntcircuit.plots import _common
from shuntcircuit.plots._common import frequency_axis


def plot_fig8(ensemble, *, title: str | None = None, fig=None, re_scale: str = "log", im_scale: str = "linear"):
    """Real (left) and imaginary (right) parts of the line-moment mobility ``Y_L`` (m/(N s)) vs frequency (Hz).

    Grey: ensemble members; solid black: ensemble mean (the paper's Eq. 29 averaged); dashed black: infinite-
    plate estimate (Eq. 27), if the ensemble carries one; dotted vertical line: f(MOF = 2).

    Parameters
    ----------
    ensemble : shuntcircuit.mechanics.mobility.ensemble.MobilityEnsemble
    title : str, optional
        Figure title.
    fig : matplotlib.figure.Figure, optional
        Figure to draw into (two axes are added); a new 10 x 4 in figure by default.
    re_scale, im_scale : str
        y-axis scales of the two panels ("log" or "linear"); the x axis is logarithmic.

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    if fig is None:
        fig = plt.figure(figsize=(10, 4), layout="constrained")
    ax_re, ax_im = fig.subplots(1, 2)
    f = ensemble.f
    for ax, part, scale, label in ((ax_re, np.real, re_scale, "Re"), (ax_im, np.imag, im_scale, "Im")):
        members = part(ensemble.members)
        ax.plot(f, members.T, color="0.75", lw=0.5)
        ax.plot(f, part(ensemble.mean), color="k", lw=1.6, label=f"ensemble mean (n = {ensemble.n})")
        if ensemble.infinite is not None:
            ax.plot(f, part(ensemble.infinite), color="k", ls="--", lw=1.4, label="infinite plate")
        if np.isfinite(ensemble.f_mof2) and f.min() <= ensemble.f_mof2 <= f.max():
            ax.axvline(ensemble.f_mof2, color="k", ls=":", lw=1.0, label="MOF = 2")
        if scale == "log" and np.all(members > 0):
            ax.set_yscale("log")
        frequency_axis(ax, f"{label}($Y_L$) (m/(N s))")
    ax_re.legend(loc="best", fontsize="small")
    if title:
        fig.suptitle(title)
    return fig


def save_figure(fig, path, dpi: int = 150) -> Path:
    """Write ``fig`` to ``path`` atomically (:func:`shuntcircuit.plots._common.save_figure`; default 150 dpi).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure to save.
    path : str or pathlib.Path
        Destination file; the format follows its suffix.
    dpi : int
        Resolution, dots per inch.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    return _common.save_figure(fig, path, dpi=dpi)
