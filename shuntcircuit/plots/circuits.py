"""Impedance sweeps of circuits: Re and Im of Z(f) for several sources (symbolic model, ngspice runs ...)."""

from __future__ import annotations

import numpy as np

from shuntcircuit.plots._common import frequency_axis, save_figure


def plot_impedance(f, curves, *, reference: str | None = None, title: str | None = None, xscale: str = "log", ax=None):
    """Real (left) and imaginary (right) part of impedances (ohm) against frequency (Hz).

    Parameters
    ----------
    f : array_like
        Frequencies, Hz (shared by every curve).
    curves : dict
        ``label -> Z`` (complex array like ``f``, ohm), drawn in order: the first as a solid line, the others as
        markers, so that coinciding curves stay visible.
    reference : str, optional
        Label of the curve against which a third panel shows ``|Z / Z_ref - 1|`` of every other curve.
    title : str, optional
        Figure title.
    xscale : {'log', 'linear'}
        Frequency axis.
    ax : sequence of matplotlib Axes, optional
        Two (three with ``reference``) axes to draw into; default a new figure.

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    ValueError
        When ``curves`` is empty, a curve's shape differs from that of ``f``, or ``reference`` is not a label of
        ``curves``.
    """
    import matplotlib.pyplot as plt

    f = np.asarray(f, dtype=float)
    items = [(k, np.asarray(z, dtype=complex)) for k, z in curves.items()]
    if not items:
        raise ValueError("curves must hold at least one label -> Z entry")
    for k, z in items:
        if z.shape != f.shape:
            raise ValueError(f"curve {k!r} has shape {z.shape}, f has {f.shape}")
    if reference is not None and reference not in curves:
        raise ValueError(f"reference {reference!r} is not one of the curves {list(curves)}")
    npanel = 3 if reference is not None else 2
    if ax is None:
        fig, ax = plt.subplots(1, npanel, figsize=(5 * npanel, 4), constrained_layout=True)
    fig = ax[0].figure
    markers = ["o", "x", "+", "s", "^"]
    for i, (label, z) in enumerate(items):
        for k, part in enumerate((np.real, np.imag)):
            if i == 0:
                ax[k].plot(f, part(z), "-", color="k", lw=1.4, label=label)
            else:
                step = max(1, f.size // 40)
                ax[k].plot(f[::step], part(z)[::step], markers[(i - 1) % len(markers)], ms=5, mfc="none", label=label)
    for k, name in enumerate(("Re", "Im")):
        frequency_axis(ax[k], f"{name} Z (ohm)", xscale)
    ax[0].legend(fontsize="small")
    if reference is not None:
        zr = np.asarray(curves[reference], dtype=complex)
        for label, z in items:
            if label == reference:
                continue
            err = np.abs(z / zr - 1)
            ax[2].semilogy(f, np.maximum(err, 1e-17), lw=1.2, label=label)
        frequency_axis(ax[2], f"|Z / Z({reference}) - 1|", xscale)
        ax[2].legend(fontsize="small")
    if title:
        fig.suptitle(title)
    return fig


__all__ = ["plot_impedance", "save_figure"]
