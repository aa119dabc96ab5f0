"""Helpers shared by the figure modules: atomic figure saving and the frequency-axis styling."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path


def save_figure(fig, path, dpi: int = 120) -> Path:
    """Save ``fig`` to ``path`` atomically (temp file in the same directory, then ``os.replace``).

    Missing parent directories are created. The file gets ordinary permissions (``0666`` less the umask),
    not the ``0600`` of :func:`tempfile.mkstemp`. Returns ``path`` as a :class:`~pathlib.Path`.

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

    Raises
    ------
    OSError
        When the file cannot be written (the temporary file is removed first).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}-", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        fig.savefig(tmp, dpi=dpi)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def frequency_axis(ax, ylabel: str, xscale: str = "log") -> None:
    """Style ``ax`` as a plot against frequency: x scale, "frequency (Hz)", ``ylabel``, light grid.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        The axes to style.
    ylabel : str
        Label of the y axis.
    xscale : str
        Scale of the frequency axis ("log" or "linear").

    Returns
    -------
    None
    """
    ax.set_xscale(xscale)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel(ylabel)
    ax.grid(True, which="both", alpha=0.3)
