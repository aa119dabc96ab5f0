"""Values and reference formulas shared by several test modules (``from _helpers import ...``).

``pythonpath`` in pyproject.toml puts this directory on ``sys.path`` (no ``__init__.py``, default import mode), so
the modules in every stage folder import it by its bare name. Nothing here comes from the package under test.
"""

import numpy as np

# Table 1 of the paper, transcribed independently of the package's PAPER_TABLE1: (Ro ohm, Lo1 H, Co F, Lo2 H)
# per patch; Cn = -92.68 nF = -1.02 Cp for all
TABLE1 = {
    "P1": (2755.0, 3.215, -98.02e-9, -0.1645),
    "P2": (4512.0, 4.784, -61.11e-9, -0.2695),
    "P3": (2795.0, 3.122, -97.39e-9, -0.1669),
    "P4": (4584.0, 4.490, -60.69e-9, -0.2752),
    "P5": (2755.0, 3.225, -97.96e-9, -0.1645),
    "P6": (4419.0, 4.902, -60.69e-9, -0.2645),
}
CN = -92.68e-9
CP = 90.86e-9  # the patch capacitance behind Table 1 (Cn = -1.02 Cp), F


def eq38_closed_form(f, Ro, Lo1, Co, Lo2, Cn):
    """Eq. (38) written out by hand with j omega (independent of the one-port tree code); f in Hz, Z in ohm."""
    jw = 2j * np.pi * np.asarray(f)
    branch = jw * Ro * Lo1 / (jw * Lo1 + Ro) + 1 / (jw * Co) + jw * Lo2
    zc = 1 / (jw * Cn)
    return zc * branch / (zc + branch)


def rel(a, b):
    """Largest relative difference ``max |a - b| / |b|``."""
    return np.max(np.abs(np.asarray(a) - np.asarray(b)) / np.abs(np.asarray(b)))
