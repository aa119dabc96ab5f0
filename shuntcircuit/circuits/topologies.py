"""Named circuit topologies and the paper's Table 1 values. Values in SI (ohm, H, F)."""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType

from shuntcircuit.circuits.oneport import C, L, OnePort, R


def eq38(Ro: float, Lo1: float, Co: float, Lo2: float, Cn: float) -> OnePort:
    """The paper's shunt topology, Eq. (38): ``Cn | ((Ro | Lo1) + Co + Lo2)``.

    ``Cn`` cancels the patch capacitance (negative, about -1.02 Cp); the series branch reproduces the
    conjugate of the plate's electrical-equivalent impedance.

    Parameters
    ----------
    Ro : float
        Resistance, ohm.
    Lo1, Lo2 : float
        Inductances, H (``Lo1`` in parallel with ``Ro``, ``Lo2`` in series).
    Co : float
        Series capacitance, F.
    Cn : float
        Capacitance across the terminals, F (negative in the paper's design).

    Each value must be finite and non-zero; negative values are allowed.

    Returns
    -------
    OnePort
        The tree ``Cn | ((Ro | Lo1) + Co + Lo2)`` with those element names.

    Raises
    ------
    TypeError
        A value is not a real number.
    ValueError
        A value is zero or non-finite.
    """
    return C(Cn, "Cn") | ((R(Ro, "Ro") | L(Lo1, "Lo1")) + C(Co, "Co") + L(Lo2, "Lo2"))


def _row(**values: float) -> Mapping[str, float]:
    return MappingProxyType(values)


# The one copy of the paper's Table 1 in the package (read-only). Decimal literals in SI, so that each value is
# the double nearest the printed one (kohm * 1e3 or nF * 1e-9 would be off by an ulp for some entries).
# Cn = -92.68 nF = -1.02 Cp (Cp = 90.86 nF) for all six patches.
PAPER_TABLE1: Mapping[str, Mapping[str, float]] = MappingProxyType(
    {
        "P1": _row(Ro=2.755e3, Lo1=3.215, Co=-98.02e-9, Lo2=-0.1645, Cn=-92.68e-9),
        "P2": _row(Ro=4.512e3, Lo1=4.784, Co=-61.11e-9, Lo2=-0.2695, Cn=-92.68e-9),
        "P3": _row(Ro=2.795e3, Lo1=3.122, Co=-97.39e-9, Lo2=-0.1669, Cn=-92.68e-9),
        "P4": _row(Ro=4.584e3, Lo1=4.490, Co=-60.69e-9, Lo2=-0.2752, Cn=-92.68e-9),
        "P5": _row(Ro=2.755e3, Lo1=3.225, Co=-97.96e-9, Lo2=-0.1645, Cn=-92.68e-9),
        "P6": _row(Ro=4.419e3, Lo1=4.902, Co=-60.69e-9, Lo2=-0.2645, Cn=-92.68e-9),
    }
)
"""Table 1 of the paper in SI (ohm, H, F): ``patch -> keyword arguments of`` :func:`eq38` (read-only)."""

__all__ = ["eq38", "PAPER_TABLE1"]
