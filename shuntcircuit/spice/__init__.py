"""Stage 4, SPICE: one-ports as ngspice netlists, netlists back as one-ports, and ngspice runs.

* :mod:`.writer` -- the only emitter of SPICE text (subcircuits, op-amp models, testbenches);
* :mod:`.reader` -- the netlist reader: one whitelist, one value grammar (:func:`~.reader.parse_value`);
* :mod:`.runner` -- the only place that starts ngspice (PySpice's shared library, or ``ngspice -b``);
* :mod:`.checks` -- ``.pz`` and transient runs returning raw evidence (poles, waveforms), no verdicts.

The daily-use names are re-exported here::

    from shuntcircuit.spice import write_netlist, ac_impedance
"""

from shuntcircuit.spice.reader import parse_value
from shuntcircuit.spice.runner import SpiceError, ac_impedance, run_batch
from shuntcircuit.spice.writer import netlist_text, write_netlist, write_table1

__all__ = ["SpiceError", "ac_impedance", "netlist_text", "parse_value", "run_batch", "write_netlist", "write_table1"]
