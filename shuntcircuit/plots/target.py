"""Fig. 3 analogue: energy ratio E0/Ec of Eq. (6) for N optimal controllers against frequency."""

from __future__ import annotations

import numpy as np

from shuntcircuit.plots._common import frequency_axis
from shuntcircuit.transducer.sea import energy_ratio_bound, energy_ratio_db


def plot_energy_ratio(
    plate,
    f=None,
    N=(1, 2, 4, 6),
    *,
    ax=None,
    db: bool = True,
    mof_line: float = 2.0,
    title: str | None = "Fig. 3 analogue: Eq. (6), N optimal controllers",
):
    """Plot ``E0 / Ec = 1 + N / (2 pi MOF)`` (Eq. 6) against frequency (Hz) for each ``N``.

    Parameters
    ----------
    plate : Plate
        Host plate (its modal overlap factor, Eq. 1, sets the curve).
    f : array_like, optional
        Frequencies, Hz; default 200 log-spaced points from ``f(MOF = 0.5)`` to ``f(MOF = 20)``.
    N : sequence of int
        Numbers of controllers (default 1, 2, 4, 6 as in the paper).
    ax : matplotlib Axes, optional
        Where to draw; default a new figure.
    db : bool
        ``10 log10(E0/Ec)`` in dB (default) or the plain ratio.
    mof_line : float or None
        Draw a dashed vertical line at this MOF (default 2, where the non-deterministic range starts).
    title : str or None
        Axes title (None: no title).

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    if f is None:
        f = np.geomspace(plate.frequency_at_mof(0.5), plate.frequency_at_mof(20.0), 200)
    f = np.asarray(f, dtype=float)
    if ax is None:
        fig, ax = plt.subplots(figsize=(6.4, 4.2), constrained_layout=True)
    fig = ax.figure
    for n in N:
        r = energy_ratio_bound(plate, f, n)
        ax.plot(f, energy_ratio_db(r) if db else r, lw=1.6, label=f"N = {n}")
    frequency_axis(ax, "E0 / Ec (dB)" if db else "E0 / Ec")
    if mof_line is not None:
        fm = plate.frequency_at_mof(mof_line)
        if f.min() <= fm <= f.max():
            ax.axvline(fm, ls="--", color="0.5", lw=1.0, label=f"MOF = {mof_line:g} ({fm:.0f} Hz)")
    mof_per_hz = plate.modal_overlap(1.0)
    top = ax.secondary_xaxis("top", functions=(lambda x: x * mof_per_hz, lambda m: m / mof_per_hz))
    top.set_xlabel("modal overlap factor MOF")
    ax.legend()
    if title:
        ax.set_title(title, fontsize=10)
    return fig
