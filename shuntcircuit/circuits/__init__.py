"""Circuits: one-port algebra (R, L, C with ``+`` and ``|``), named topologies, NICs and realisation.

Numeric evaluation is pure numpy; symbolic forms come from lcapy, imported only when asked for.
"""

from shuntcircuit.circuits.gic import GIC, gic_impedance_symbolic
from shuntcircuit.circuits.nic import NIC, nic_impedance, nic_impedance_s, nic_impedance_symbolic
from shuntcircuit.circuits.oneport import C, Element, L, OnePort, Parallel, R, Series, normalise_rational
from shuntcircuit.circuits.realise import floating_nics, realise
from shuntcircuit.circuits.topologies import PAPER_TABLE1, eq38

__all__ = [
    "OnePort",
    "Element",
    "Series",
    "Parallel",
    "R",
    "L",
    "C",
    "eq38",
    "PAPER_TABLE1",
    "normalise_rational",
    "NIC",
    "nic_impedance",
    "nic_impedance_s",
    "nic_impedance_symbolic",
    "realise",
    "floating_nics",
    "GIC",
    "gic_impedance_symbolic",
]
