"""The drift criterion seen in the complex plane: ``Phi = (Y_s + Y_sh) / (j omega Cp)`` and the forbidden segment.

A loop zero reaches the ``j omega`` axis at Cp drift ``delta`` exactly where ``Phi = -delta``; a curve that keeps
off the real segment ``[-drift, drift]`` is stable for every drift in it (docs/stable_designs.md).
"""

from __future__ import annotations

import numpy as np


def plot_drift_criterion(curves, drift: float, *, ax=None, title: str | None = None, window: float = 0.2):
    """Plot ``Phi`` curves (e.g. one per op-amp model) around the forbidden segment ``[-drift, drift]``.

    Parameters
    ----------
    curves : sequence of (label, ndarray)
        Complex ``Phi`` samples along increasing frequency (:func:`shuntcircuit.stability.nyquist.drift_curve`).
    drift : float
        Relative Cp drift the design must survive (the segment's half length).
    ax : matplotlib Axes, optional
        Where to draw; default a new figure.
    title : str, optional
        Axes title.
    window : float
        Half width of the square view around the origin (``Phi`` is dimensionless).

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    ValueError
        When ``curves`` is empty or ``drift`` lies outside ``[0, window)``.
    """
    import matplotlib.pyplot as plt

    curves = list(curves)
    if not curves:
        raise ValueError("curves must hold at least one (label, Phi) pair")
    drift = float(drift)
    if not 0 <= drift < window:
        raise ValueError(f"drift must lie in [0, window) = [0, {window}); got {drift!r}")
    if ax is None:
        fig, ax = plt.subplots(figsize=(6.0, 5.5))
    else:
        fig = ax.figure
    for label, phi in curves:
        phi = np.asarray(phi, dtype=complex)
        ax.plot(phi.real, phi.imag, lw=1.2, label=label)
    ax.plot(
        [-drift, drift],
        [0.0, 0.0],
        color="red",
        lw=4,
        solid_capstyle="butt",
        label=f"forbidden: Phi = -delta, |delta| <= {drift:g}",
    )
    ax.axhline(0.0, color="0.6", lw=0.6)
    ax.axvline(0.0, color="0.6", lw=0.6)
    ax.set_xlim(-window, window)
    ax.set_ylim(-window, window)
    ax.set_aspect("equal")
    ax.set_xlabel("Re Phi")
    ax.set_ylabel("Im Phi")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="upper left")
    ax.set_title(title or "drift criterion: (Y_s + Y_sh) / (j omega Cp)")
    return fig
