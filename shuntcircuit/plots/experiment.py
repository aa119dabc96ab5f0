"""Fig. 15 analogue: E0/Ec of the virtual experiment (ensemble members grey, mean black, Eq. 6 dashed)."""

from __future__ import annotations

import numpy as np

from shuntcircuit.plots._common import frequency_axis, save_figure


def plot_experiment(
    results,
    *,
    ax=None,
    db: bool = True,
    mof_line: float = 2.0,
    xscale: str = "log",
    title: str | None = None,
    show_members: bool = True,
):
    """Plot one or more :class:`shuntcircuit.experiment.virtual.ExperimentResult` against frequency (Hz).

    The first result's members are drawn grey (thin), every result's ensemble mean solid (black for the
    first), Eq. (6) dashed, and a vertical dotted line where MOF = ``mof_line`` (default 2), as in Fig. 15.

    Parameters
    ----------
    results : ExperimentResult or sequence of them
        E.g. the ideal conjugate shunt and realisable shunts on the same ensemble.
    ax : matplotlib Axes, optional
        Where to draw; default a new figure.
    db : bool
        Ratio in dB (default) or linear.
    mof_line : float or None
        Modal overlap factor at which to draw the vertical line (dimensionless); None draws none.
    xscale : str
        Scale of the frequency axis ("log" or "linear").
    title : str, optional
        Axes title; default a description of the ensemble.
    show_members : bool
        Draw the first result's ensemble members.

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    ValueError
        When ``results`` is empty.
    """
    import matplotlib.pyplot as plt

    results = list(results) if isinstance(results, list | tuple) else [results]
    if not results:
        raise ValueError("results must contain at least one ExperimentResult")
    if ax is None:
        fig, ax = plt.subplots(figsize=(7.5, 4.5))
    else:
        fig = ax.figure

    def tr(x):
        return 10.0 * np.log10(x) if db else x

    first = results[0]
    if show_members:
        for k, m in enumerate(first.members):
            ax.plot(
                first.f, tr(m), color="0.75", lw=0.5, label=f"members ({first.members.shape[0]})" if k == 0 else None
            )
    colors = ["k", "tab:blue", "tab:red", "tab:green", "tab:purple"]
    for i, r in enumerate(results):
        lab = r.label or "shunted"
        ax.plot(r.f, tr(r.mean), color=colors[i % len(colors)], lw=1.5, label=f"ensemble mean: {lab}")
    ax.plot(first.f, tr(first.eq6), "k--", lw=1.2, label="Eq. (6)")
    if mof_line is not None:
        f_line = float(np.interp(mof_line, first.mof, first.f))
        if first.mof.min() <= mof_line <= first.mof.max():
            ax.axvline(f_line, color="0.3", ls=":", lw=1.0, label=f"MOF = {mof_line:g} ({f_line:.0f} Hz)")
    frequency_axis(ax, "E0 / Ec (dB)" if db else "E0 / Ec", xscale)
    ax.set_title(
        title or f"Virtual experiment: {first.members.shape[0]} randomised plates, {_n_patches(first)} shunted patches"
    )
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def _n_patches(r) -> int:
    # Eq. (6): E0/Ec - 1 = N / (2 pi MOF)
    return int(round(float(np.median((r.eq6 - 1.0) * 2.0 * np.pi * r.mof))))


__all__ = ["plot_experiment", "save_figure"]
