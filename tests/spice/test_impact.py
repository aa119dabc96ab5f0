"""A knock on the plate in the whole-system deck (spice.system impacts): the half-sine pulse delivers its impulse
(impulse-momentum on the lowest mode, a closed form), and the open-circuit voltages it leaves on the patches are
linear in it."""

import math

import numpy as np
import pytest

from shuntcircuit.config import benchmark_config
from shuntcircuit.spice import system as S

pytestmark = pytest.mark.ngspice


@pytest.fixture(scope="module")
def bench():
    cfg = benchmark_config()
    return cfg.plate, list(cfg.piezo_patches())


def test_the_pulse_delivers_its_impulse(bench):
    plate, patches = bench
    pt = (0.3 * plate.Lx, 0.37 * plate.Ly)
    J, T = 0.01, 1e-3
    assert S.half_sine_amplitude(J, T) * 2 * T / math.pi == pytest.approx(J)  # int_0^T A sin(pi t/T) dt
    sd = S.build_system(plate, patches, [S.OPEN] * len(patches), f_cut=40.0, forces=[pt], impacts=[(J, T)])
    tr = S.transient(sd, 3 * T, T / 50, velocities=True)
    # the (1,1) mode of the simply supported plate, phi = sin(pi x/Lx) sin(pi y/Ly), modal mass rho h Lx Ly / 4:
    # after a pulse much shorter than its period (omega T = 0.04) its velocity is phi J / M
    assert (sd.basis.m[0], sd.basis.n[0]) == (1, 1)
    phi = math.sin(math.pi * pt[0] / plate.Lx) * math.sin(math.pi * pt[1] / plate.Ly)
    M = plate.rho * plate.h * plate.Lx * plate.Ly / 4
    u = np.interp(T, tr.t, tr.velocities[:, 0])
    assert u == pytest.approx(phi * J / M, rel=2e-3)
    # and nothing after the pulse: the second source cancels the first (the velocity only rings, no new push)
    assert np.interp(3 * T, tr.t, tr.velocities[:, 0]) == pytest.approx(
        u * math.cos(sd.basis.omega[0] * 2 * T), rel=5e-3
    )


def test_the_open_circuit_voltages_are_linear_in_the_impulse(bench):
    plate, patches = bench
    pt = (0.3 * plate.Lx, 0.37 * plate.Ly)
    kw = {"f_cut": 100.0, "max_step": 2e-5}  # fine steps: the peaks (of modes to 100 Hz) sampled to 1e-4
    v1 = S.open_circuit_voltages(plate, patches, 0.01, 1e-3, pt, 0.02, **kw)
    v2 = S.open_circuit_voltages(plate, patches, 0.02, 1e-3, pt, 0.02, **kw)
    assert np.all(v1 > 0.1)
    np.testing.assert_allclose(v2, 2 * v1, rtol=2e-3)
    with pytest.raises(ValueError, match="impacts"):
        S.build_system(plate, patches, f_cut=40.0, forces=[pt], impacts=[(0.01, 1e-3), (0.01, 1e-3)])
