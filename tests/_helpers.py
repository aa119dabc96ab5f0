"""Values, reference formulas and test sources shared by several test modules (``from _helpers import ...``).

``pythonpath`` in pyproject.toml puts this directory on ``sys.path`` (no ``__init__.py``, default import mode), so
the modules in every stage folder import it by its bare name. The values, formulas and sources use numpy only;
:func:`ngspice_transient` drives ngspice through the package's netlist writer and testbench.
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


class FunctionSource:
    """A source matrix ``f -> (nf, N, N)`` (S) with its blocked capacitances ``Cp`` and, when given, its static
    capacitance matrix ``C_static`` (F): the attributes ``nyquist_check_multi`` reads."""

    def __init__(self, fn, Cp, C_static=None):
        self._fn = fn
        self.Cp = np.atleast_1d(np.asarray(Cp, dtype=float)).ravel()
        if C_static is not None:
            self.C_static = np.asarray(C_static, dtype=float)

    def __call__(self, f):
        return self._fn(np.atleast_1d(np.asarray(f, dtype=float)).ravel())


def capacitor_source_matrix(C):
    """``Y_s = s diag(C)``: N capacitors and no plate (loops whose poles have closed forms)."""
    C = np.atleast_1d(np.asarray(C, dtype=float)).ravel()
    N = C.size

    def fn(f):
        out = np.zeros((f.size, N, N), dtype=complex)
        out[:, np.arange(N), np.arange(N)] = 2j * np.pi * f[:, None] * C[None, :]
        return out

    return FunctionSource(fn, C, np.diag(C))


def diagonal_source_matrix(sources, Cp, C_static=None):
    """``Y_s = diag(Y_s,k)`` from single-patch sources ``f -> Y_s,k`` (decoupled patches: the N-patch check against
    the one-patch ones)."""
    N = len(sources)

    def fn(f):
        out = np.zeros((f.size, N, N), dtype=complex)
        for k, src in enumerate(sources):
            out[:, k, k] = np.asarray(src(f), dtype=complex).reshape(f.shape)
        return out

    Cp = np.broadcast_to(np.asarray(Cp, dtype=float), (N,))
    return FunctionSource(fn, Cp, None if C_static is None else np.diag(np.asarray(C_static, dtype=float)))


def ngspice_transient(shunt, Cp, tstop=None, tstep=None):
    """Kicked ngspice transient of ``shunt`` on ``Cp`` (F): the tests' ngspice route (the written subcircuit, then
    ``transient_subckt``), the window from the loop poles unless ``tstop`` and ``tstep`` (s) are given."""
    from shuntcircuit.spice import checks
    from shuntcircuit.stability.loop import loop_poles

    if tstop is None or tstep is None:
        tstop, tstep = checks.time_window(loop_poles(shunt, Cp))
    sub, _ = checks.shunt_subckt(shunt, "DUT")
    return checks.transient_subckt(sub, "DUT", Cp, tstop, tstep)
