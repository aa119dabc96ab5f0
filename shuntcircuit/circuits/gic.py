"""Grounded synthetic inductor: Antoniou's generalised impedance converter (GIC) with two op-amps.

Topology (terminal a = node 1, terminal b = ground node 0; all five impedances in one chain)::

    node:   1 ──Z1── 2 ──Z2── 3 ──Z3── 4 ──Z4── 5 ──Z5── 0 (= b)
            Z1 = Z2 = Z3 = Z5 = R (resistors),  Z4 = C (capacitor, C = L / R**2)

    op-amp OA1 (instance ``<name>A``): output -> node 2, + input -> node 5, - input -> node 3
    op-amp OA2 (instance ``<name>B``): output -> node 4, + input -> node 1, - input -> node 3

    both op-amp outputs are referenced to ground (b).

Ideal op-amps force V1 = V3 = V5, which gives ``Z_in = Z1 Z3 Z5 / (Z2 Z4) = s C R**2 = s L``.
With finite gains A1 (OA1) and A2 (OA2), solved by lcapy (:func:`gic_generic`) and checked by hand nodal
analysis in tests/test_gic.py::

    Z_in = Z1 [A1 A2 Z3 Z5 + A1 Z3 (Z4 + Z5) + A2 Z2 (Z4 + Z5) + (Z2 + Z3)(Z4 + Z5)]
           / [A1 A2 Z2 Z4 + A1 Z3 (Z4 + Z5) + A2 Z2 (Z4 + Z5) + (Z2 + Z3)(Z4 + Z5)]

For equal resistors and A1 = A2 = A::

    Z_in = R [A**2 R C s + 2 (A + 1)(1 + s R C)] / [A**2 + 2 (A + 1)(1 + s R C)]

(DC: ``Z_in ~ 2 R / A``, a small series resistance). This choice of op-amp inputs (both inverting inputs
at node 3) was checked to be stable with identical single-pole op-amps when the port is open, shorted or
loaded by R + C (tests/test_gic.py); other input assignments with the same ideal Z_in are not. SI units:
H, ohm, F, Hz; ``s`` in rad/s.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from shuntcircuit import _validation as v
from shuntcircuit._poly import padd, pmul_all
from shuntcircuit.circuits.nic import _gain_params, opamp_gain_s, opamp_symbol_values
from shuntcircuit.circuits.oneport import OnePort, check_name


@functools.lru_cache(maxsize=1)
def gic_generic():
    """lcapy's solution of the GIC circuit with symbolic impedances Z1..Z5 and op-amp gains A1, A2.

    Cached. Imports lcapy lazily.

    Returns
    -------
    Z : sympy.Expr
        Input impedance in the symbols ``Z1`` .. ``Z5``, ``A1``, ``A2``.
    symbols : dict of str to sympy.Symbol
        The symbols by name.
    """
    import lcapy
    import sympy

    cct = lcapy.Circuit("""
P 1 0
Z1 1 2 Z1
Z2 2 3 Z2
Z3 3 4 Z3
Z4 4 5 Z4
Z5 5 0 Z5
E1 2 0 opamp 5 3 A1
E2 4 0 opamp 1 3 A2
""")
    z = sympy.cancel(cct.impedance(1, 0).sympy)
    return z, {sym.name: sym for sym in z.free_symbols}


@dataclass(frozen=True, repr=False)
class GIC(OnePort):
    """Grounded synthetic inductor ``Z_in = s L`` (ideal) built from an Antoniou GIC; see the module docstring
    for the exact topology (node numbers, op-amp inputs) used by the netlist writer.

    Parameters
    ----------
    L : float
        Simulated inductance, H (> 0).
    R : float
        The four equal resistors Z1, Z2, Z3, Z5, ohm (> 0). The capacitor Z4 is ``C = L / R**2`` (F).
    name : str
        Instance name (safe identifier); op-amps are ``<name>A`` (output node 2) and ``<name>B`` (node 4).
    A0, GBW : float or None
        Op-amp model of both op-amps: None = ideal; A0 = flat gain; A0 and GBW (Hz) = single pole.

    Terminal b must be ground (both op-amp outputs are referenced to it): put a GIC last in a series chain.

    Raises
    ------
    TypeError
        A numeric parameter is not a real number.
    ValueError
        ``L``, ``R``, ``A0`` or ``GBW`` not finite and > 0, ``GBW`` without ``A0``, or an unsafe ``name``.
    """

    L: float
    R: float = 10e3
    name: str = "G1"
    A0: float | None = None
    GBW: float | None = None

    active_kind = "GIC"

    def __post_init__(self):
        object.__setattr__(self, "L", v.positive("L", self.L, "H"))
        object.__setattr__(self, "R", v.positive("R", self.R, "ohm"))
        check_name(self.name, "GIC name")
        A0, GBW = _gain_params(self.A0, self.GBW)
        object.__setattr__(self, "A0", A0)
        object.__setattr__(self, "GBW", GBW)

    @property
    def C(self) -> float:
        """The GIC capacitor Z4, F: ``L / R**2``."""
        return self.L / self.R**2

    def impedance_s(self, s):
        """Input impedance (ohm) at complex ``s`` (rad/s); see :meth:`OnePort.impedance_s`."""
        s = np.asarray(s, dtype=complex)
        if self.A0 is None:
            return s * self.L
        A = opamp_gain_s(s, self.A0, self.GBW)
        r, c = self.R, self.C
        k = 2.0 * (A + 1.0) * (1.0 + s * r * c)
        return r * (A * A * r * c * s + k) / (A * A + k)

    def _poly(self):
        r, c = self.R, self.C
        if self.A0 is None:
            return np.array([self.L, 0.0]), np.ones(1)
        a0 = self.A0
        q = np.array([r * c, 1.0])  # 1 + s R C
        if self.GBW is None:
            k = 2.0 * (a0 + 1.0) * q
            return r * padd(np.array([a0 * a0 * r * c, 0.0]), k), padd(np.array([a0 * a0]), k)
        # A = a0 wp / (s + wp): multiply num and den by (s + wp)**2
        wp = 2.0 * np.pi * self.GBW / a0
        g = a0 * wp
        k = 2.0 * pmul_all(np.array([1.0, g + wp]), np.array([1.0, wp]), q)  # 2 (A + 1)(s + wp)^2 (1 + sRC)
        return r * padd(np.array([g * g * r * c, 0.0]), k), padd(np.array([g * g]), k)

    def elements(self):
        """No R/L/C leaves (the GIC is one active node); see :meth:`OnePort.elements`."""
        return []

    def actives(self):
        """``[self]``; see :meth:`OnePort.actives`."""
        return [self]

    def symbol_values(self) -> dict[str, float]:
        """Numeric values of this GIC's symbols in :attr:`expr_symbolic`.

        Returns
        -------
        dict of str to float
            ``L_<name>`` (H), ``R_<name>`` (ohm) and, where set, ``A0_<name>``, ``GBW_<name>`` (Hz).
        """
        return opamp_symbol_values(self, {f"L_{self.name}": self.L, f"R_{self.name}": self.R})

    def _named(self, counters, taken):
        return self

    def _lcapy(self):
        import lcapy

        g = self.name
        z = gic_impedance_symbolic(
            f"L_{g}", f"R_{g}", A0=None if self.A0 is None else f"A0_{g}", GBW=None if self.GBW is None else f"GBW_{g}"
        )
        return lcapy.Z(lcapy.expr(z))

    def __repr__(self):
        extra = "" if self.A0 is None else f", A0={self.A0!r}"
        extra += "" if self.GBW is None else f", GBW={self.GBW!r}"
        return f"GIC(L={self.L!r}, R={self.R!r}, name={self.name!r}{extra})"


def gic_impedance_symbolic(L="L", R="R", A0=None, GBW=None):
    """Symbolic input impedance (sympy, in lcapy's ``s``) of the equal-resistor GIC, from :func:`gic_generic`
    with ``Z1 = Z2 = Z3 = Z5 = R``, ``Z4 = 1 / (s C)``, ``C = L / R**2`` and both gains equal.

    Arguments as in :func:`~shuntcircuit.circuits.nic.nic_impedance_symbolic`: numbers, symbol names or sympy
    expressions. ``A0=None`` is the ideal limit (``A -> oo``), ``A0="A"`` keeps a symbolic gain.

    Parameters
    ----------
    L : str, number or sympy expression
        Simulated inductance (H).
    R : str, number or sympy expression
        The equal resistors (ohm).
    A0 : str, number, sympy expression or None
        Open-loop DC gain of both op-amps; None for ideal op-amps.
    GBW : str, number, sympy expression or None
        Gain-bandwidth product (Hz); needs ``A0``.

    Returns
    -------
    sympy.Expr
        ``Z_in`` as a rational function of lcapy's ``s`` (rad/s).

    Raises
    ------
    TypeError
        A numeric argument is not a real number.
    ValueError
        ``GBW`` without ``A0``, an invalid symbol name or a non-finite number.
    """
    import lcapy
    import sympy

    from shuntcircuit.circuits.nic import _to_sympy

    if GBW is not None and A0 is None:
        raise ValueError(f"GBW needs A0; got GBW={GBW!r} with A0=None")
    s = lcapy.s.sympy
    ls, rs = _to_sympy(L, "L"), _to_sympy(R, "R")
    z, S = gic_generic()
    a = sympy.Symbol("A_gic_internal")
    zs = z.xreplace(
        {S["Z1"]: rs, S["Z2"]: rs, S["Z3"]: rs, S["Z5"]: rs, S["Z4"]: rs**2 / (s * ls), S["A1"]: a, S["A2"]: a}
    )
    if A0 is None:
        return sympy.limit(sympy.cancel(zs), a, sympy.oo)
    a0 = _to_sympy(A0, "A0")
    gain = a0 if GBW is None else a0 / (1 + s * a0 / (2 * sympy.pi * _to_sympy(GBW, "GBW")))
    return sympy.cancel(sympy.together(zs.xreplace({a: gain})))


__all__ = ["GIC", "gic_generic", "gic_impedance_symbolic"]
