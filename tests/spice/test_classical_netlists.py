"""The classical shunts' netlists, as ``shuntcircuit identify`` writes them, simulated in ngspice.

Each netlist's AC impedance from ngspice (shared library and ``ngspice -b``) against the closed forms written
here: ``R``; ``R + j w L`` for the passive inductor; for the grounded synthetic inductor (Antoniou GIC, four
equal resistors ``Rg`` and ``C = L / Rg^2``, op-amps of gain ``A``) ``R + Rg (A^2 Rg C s + 2 (A + 1)(1 + s Rg C))
/ (A^2 + 2 (A + 1)(1 + s Rg C))``, which tends to ``R + s L`` as ``A -> oo``.
"""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from shuntcircuit.cli.identify import _classical
from shuntcircuit.measurement.identify import Mode
from shuntcircuit.spice.runner import ac_impedance
from shuntcircuit.spice.writer import IDEAL_GAIN

pytestmark = pytest.mark.ngspice
F = np.array([3.0, 20.0, 81.0, 95.0, 400.0, 2500.0])  # around both modes and well off them, Hz
RG = 10e3  # the GIC's resistors, ohm (ClassicalShunt.oneport's default)


@pytest.fixture(scope="module")
def netlists(tmp_path_factory):
    # 10 nF: mode 1 (80 Hz) needs tens of henries (a synthetic inductor too), mode 2 (900 Hz) well under 10 H
    modal = SimpleNamespace(C_inf=10e-9, modes=(Mode(80.0, 0.01, 0.05), Mode(900.0, 0.01, 0.02)))
    folder = tmp_path_factory.mktemp("classical")
    per_mode, files = _classical(modal, folder)
    return per_mode, {p.stem: p for p in files}


def gic(L, f, A=IDEAL_GAIN):
    s = 2j * np.pi * f
    c = L / RG**2
    return RG * (A**2 * RG * c * s + 2 * (A + 1) * (1 + s * RG * c)) / (A**2 + 2 * (A + 1) * (1 + s * RG * c))


@pytest.mark.parametrize("runner", ["pyspice", "batch"])
def test_classical_netlists_in_ngspice(netlists, runner):
    per_mode, files = netlists
    seen = set()
    for entries in per_mode:
        for sh in entries:
            for path in map(str, sh["netlists"]):
                stem = path.rsplit("/", 1)[-1][: -len(".cir")]
                z = ac_impedance(files[stem], f"SHUNT_{stem}", F, runner=runner)
                if sh["kind"] == "resistive":
                    np.testing.assert_allclose(z, sh["R_ohm"], rtol=1e-9, atol=0, err_msg=stem)
                elif stem.endswith("_gic"):
                    np.testing.assert_allclose(z, sh["R_ohm"] + gic(sh["L_H"], F), rtol=1e-9, err_msg=stem)
                    # and the ideal inductor, to the op-amps' gain: the finite gain adds a resistance of about
                    # 2 Rg (1 + (w Rg C)^2) / A, ~1.1e-6 of abs(Z) at the highest frequency here
                    ideal = sh["R_ohm"] + 2j * math.pi * F * sh["L_H"]
                    np.testing.assert_allclose(z, ideal, rtol=1e-5, err_msg=stem)
                else:
                    ideal = sh["R_ohm"] + 2j * math.pi * F * sh["L_H"]
                    np.testing.assert_allclose(z, ideal, rtol=1e-9, err_msg=stem)
                seen.add(stem)
    # every kind was simulated: R, the passive R-L of both criteria, and the synthetic inductor of mode 1
    assert {"mode1_R", "mode1_RL", "mode1_RL_gic", "mode1_RL_equal_peak_gic", "mode2_RL_equal_peak"} <= seen
    assert not any(s.startswith("mode2") and s.endswith("_gic") for s in seen)
