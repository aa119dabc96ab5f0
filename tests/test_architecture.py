"""Architecture rules of the brief: computation never imports plotting; lcapy and PySpice are imported lazily."""

import subprocess
import sys

COMPUTATION = [
    "shuntcircuit", "shuntcircuit.plate", "shuntcircuit.mobility.infinite", "shuntcircuit.mobility.modal",
    "shuntcircuit.mobility.ensemble", "shuntcircuit.piezo", "shuntcircuit.target", "shuntcircuit.fitting",
    "shuntcircuit.circuits", "shuntcircuit.circuits.realise", "shuntcircuit.netlist", "shuntcircuit.spice",
    "shuntcircuit.stability", "shuntcircuit.coupled", "shuntcircuit.designs", "shuntcircuit.nyquist",
    "shuntcircuit.nyquist_multi", "shuntcircuit.design", "shuntcircuit.config", "shuntcircuit.cli",
]


def test_computation_imports_neither_plotting_nor_lcapy_nor_pyspice():
    code = (
        "import sys\n"
        + "".join(f"import {m}\n" for m in COMPUTATION)
        + "bad = sorted(m for m in sys.modules if m.split('.')[0] in ('matplotlib', 'lcapy', 'PySpice')"
        " or m.startswith('shuntcircuit.plots'))\n"
        "print(','.join(bad))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""
