"""The whole system in ngspice (shuntcircuit.spice.system) against the Python modal model.

Expected values come from the Python model on the same modal basis: the closed form of one mode and one
patch, :func:`shuntcircuit.stability.nyquist_matrix.plate_source_matrix`, and a dense solve of the coupled
equations with the shunt admittances from the MNA of the same netlist cards (stability.loop/mna).
"""

import math
import re
from pathlib import Path

import numpy as np
import pytest

from shuntcircuit.config import benchmark_config
from shuntcircuit.experiment.cosim import forced_voltages, netlist_admittance
from shuntcircuit.mechanics.modal_basis import ModalBasis
from shuntcircuit.mechanics.plate import PatchGeometry
from shuntcircuit.spice import system as S
from shuntcircuit.spice.reader import NetlistError
from shuntcircuit.stability.nyquist_matrix import plate_source_matrix

pytestmark = pytest.mark.ngspice

BENCH = "netlists/benchmark"
COMPENSATED = "netlists/compensated/benchmark"  # `shuntcircuit compensate`: the scheduled design's files
TABLE1 = "netlists/paper_table1"


@pytest.fixture(scope="module")
def bench():
    cfg = benchmark_config()
    return cfg.plate, cfg.piezo_patches()


def _port_shunts(shunt, f, n=6):
    """Shunt admittance (S) of each of ``n`` ports, shape (f.size, n): the open ports' leak (as the deck has it) or
    the netlist's, on every port."""
    if shunt == S.OPEN:
        return np.full((np.size(f), n), 1.0 / S.OPEN_LEAK, complex)
    return np.stack([netlist_admittance(shunt, f)] * n, axis=1)


def _rel(a, b):
    """Largest relative difference per frequency (vector norm over the last axes)."""
    a, b = np.asarray(a), np.asarray(b)
    ax = tuple(range(1, a.ndim))
    return float(np.max(np.sqrt(np.sum(np.abs(a - b) ** 2, axis=ax) / np.sum(np.abs(b) ** 2, axis=ax))))


def test_one_mode_one_patch_closed_form(bench):
    plate, _ = bench
    geo = PatchGeometry(x=0.3, y=0.33, a=0.05, b=0.05)
    M, Om, psi = 1.215, 2 * math.pi * 150.0, -2.7
    basis = ModalBasis(
        plate=plate, m=np.array([1]), n=np.array([1]), omega=np.array([Om]), psi=np.array([[psi]]),
        mass=M, n_plate=1, n_residual=0, f_cut=150.0,
    )  # fmt: skip
    Cp, g, K, zeta = 120e-9, 0.011, 1955.0, 0.02
    sd = S.build_system(plate, [geo], basis=basis, Cp=Cp, gamma=g, stiffness=K, zeta=zeta)
    f = np.geomspace(20.0, 2000.0, 23)
    Y = S.ac_admittance_matrix(sd, f)[:, 0, 0]
    w = 2 * np.pi * f
    # Y = j w Cp + j w gamma^2 psi^2 / (M (Omega^2 - w^2 + 2 j zeta Omega w) + K psi^2)
    closed = 1j * w * Cp + 1j * w * g**2 * psi**2 / (M * (Om**2 - w**2 + 2j * zeta * Om * w) + K * psi**2)
    assert np.max(np.abs(Y / closed - 1)) < 1e-6
    Yp = plate_source_matrix(plate, [geo], basis=basis, Cp=Cp, gamma=g, stiffness=K, zeta=zeta)(f)[:, 0, 0]
    assert np.max(np.abs(closed / Yp - 1)) < 1e-12


@pytest.mark.slow
def test_benchmark_admittance_matrix(bench):
    plate, patches = bench
    Ys = plate_source_matrix(plate, patches, f_cut=2000.0)
    sd = S.build_system(plate, patches, basis=Ys.basis)
    assert sd.basis.n_plate > 400 and sd.basis.n_residual == 6
    f = np.geomspace(20.0, 3000.0, 20)
    Y = S.ac_admittance_matrix(sd, f)
    Yp = Ys(f)
    assert _rel(Y, Yp) < 1e-6
    # elementwise too: the off-diagonal coupling through the plate is what the deck adds
    assert np.max(np.abs(Y - Yp) / np.abs(Yp)) < 1e-6
    assert np.max(np.abs(Y - np.swapaxes(Y, 1, 2))) < 1e-9 * np.max(np.abs(Y))  # reciprocity


def _forced_energies(Ys, phi, V, f):
    """Python kinetic and strain energies (J) of the retained and residual modes for patch voltages ``V``."""
    b = Ys.basis
    u = []
    for si, Vi in zip(2j * np.pi * f, V, strict=True):
        D = np.diag(b.mass * (si**2 + 2 * Ys.zeta * b.omega * si + b.omega**2)) + (b.psi * Ys.stiffness) @ b.psi.T
        u.append(si * np.linalg.solve(D, phi - b.psi @ (Ys.gamma * Vi)))
    e = 0.25 * b.mass * np.abs(np.array(u)) ** 2
    pot = e * b.omega**2 / (2 * np.pi * f[:, None]) ** 2  # strain energy M Omega^2 |q|^2 / 4
    n = b.n_plate
    return e[:, :n].sum(1), pot[:, :n].sum(1), e[:, n:].sum(1), pot[:, n:].sum(1)


@pytest.mark.slow
def test_recommended_shunts_patch_voltages(bench):
    plate, patches = bench
    Ys = plate_source_matrix(plate, patches, f_cut=500.0)
    files = [f"{BENCH}/P{k}.cir" for k in range(1, 7)]
    # noopac: ngspice pivots on the AC matrix (with the DC order the 1e9-gain NICs lose more)
    sd = S.build_system(plate, patches, files, basis=Ys.basis, forces=[(0.37, 0.61)], noopac=True)
    assert ".options noopac" in sd.text
    f = np.geomspace(20.0, 3000.0, 20)
    r = S.ac_response(sd, f)
    Ysh = np.stack([netlist_admittance(p, f) for p in files], axis=1)
    V = forced_voltages(Ys, sd.mode_shapes()[:, 0], Ysh, f)
    # the ideal op-amps are 1e9-gain VCVSs: ngspice's pivoting loses ~1e3 G eps in each shunt and the
    # near-cancelling design amplifies it (2.5e-5 at worst here); the passive forms below agree to 1e-14
    assert _rel(r.voltages, V) < 1e-4
    kin = _forced_energies(Ys, sd.mode_shapes()[:, 0], V, f)[0]
    assert np.max(np.abs(r.kinetic / kin - 1)) < 1e-4


@pytest.mark.slow
def test_passive_shunts_patch_voltages_and_energies(bench):
    plate, patches = bench
    Ys = plate_source_matrix(plate, patches, f_cut=1000.0)
    files = [f"{BENCH}/P{k}_passive.cir" for k in range(1, 7)]
    sd = S.build_system(plate, patches, files, basis=Ys.basis, forces=[(0.37, 0.61)])
    assert "noopac" not in sd.text
    f = np.geomspace(20.0, 3000.0, 20)
    r = S.ac_response(sd, f)
    Ysh = np.stack([netlist_admittance(p, f) for p in files], axis=1)
    phi = sd.mode_shapes()[:, 0]
    V = forced_voltages(Ys, phi, Ysh, f)
    assert _rel(r.voltages, V) < 1e-6
    # the plate's energies from the modal velocities, against the same solve: kinetic and strain energy of the
    # retained modes and of the residual modes
    got = (r.kinetic, r.potential, r.residual_kinetic, r.residual_potential)
    for name, a, b in zip(
        ("kinetic", "strain", "residual kinetic", "residual strain"), got, _forced_energies(Ys, phi, V, f), strict=True
    ):
        assert np.max(np.abs(a / b - 1)) < 1e-6, name
    # bookkeeping: per residual mode kinetic / strain = (omega / Omega_r)^2 and every Omega_r >= the cut-off
    assert np.all(r.residual_kinetic <= (f / Ys.basis.f_cut) ** 2 * r.residual_potential * (1 + 1e-9))


def test_duplicate_subckt_names_are_renamed(bench):
    plate, patches = bench
    # P1.cir, P1_passive.cir and the paper's P1.cir all define SHUNT_P1 (and two define SHUNT_P1_OA1)
    files = [f"{BENCH}/P1.cir", f"{BENCH}/P1_passive.cir", f"{TABLE1}/P1.cir", None, None, None]
    sd = S.build_system(plate, patches, files, f_cut=200.0)
    names = [ln.split()[1].upper() for ln in sd.text.splitlines() if ln.lower().startswith(".subckt")]
    assert len(names) == len(set(names))
    assert len(set(sd.shunts[:3])) == 3 and sd.shunts[3:] == (None, None, None)
    for k, name in enumerate(sd.shunts[:3]):
        assert f"XS{k + 1} p{k + 1} 0 {name}" in sd.text


def test_unsafe_netlist_is_refused(bench, tmp_path):
    plate, patches = bench
    bad = tmp_path / "bad.cir"
    bad.write_text(".subckt SHUNT_X a b\nR1 a b 1k\n.ends\n.control\nshell echo hi\n.endc\n", encoding="ascii")
    with pytest.raises(NetlistError, match="refused"):
        S.build_system(plate, patches[:1], [bad], f_cut=200.0)


def test_bad_inputs_name_the_parameter(bench):
    plate, patches = bench
    with pytest.raises(ValueError, match="f_cut"):
        S.build_system(plate, patches)
    with pytest.raises(ValueError, match=r"forces\[0\]"):
        S.build_system(plate, patches, f_cut=200.0, forces=[(5.0, 0.1)])
    with pytest.raises(ValueError, match="shunts"):
        S.build_system(plate, patches, [f"{BENCH}/P1.cir"] * 2, f_cut=200.0)
    with pytest.raises(ValueError, match="force_signals"):
        S.build_system(plate, patches, f_cut=200.0, forces=[(0.3, 0.4)], force_signals=([0.0, 1e-3], [[0.0]]))


@pytest.mark.slow
def test_transient_table1_grows_build_stays_bounded(bench):
    plate, patches = bench
    T, dt = 0.03, 2e-5
    pts = [(0.37, 0.61), (0.85, 0.22)]
    t, w = S.random_forces(len(pts), T, dt, 1.0, seed=0)
    sd_t1 = S.build_system(
        plate, patches, [f"{TABLE1}/P{k}.cir" for k in range(1, 7)], f_cut=300.0, forces=pts, force_signals=(t, w)
    )
    r1 = S.transient(sd_t1, T, dt)
    assert r1.growing and r1.max_abs_voltage > 1e6
    sd_b = S.build_system(
        plate, patches, [f"{BENCH}/P{k}_build.cir" for k in range(1, 7)], f_cut=300.0, forces=pts, force_signals=(t, w)
    )
    n_amps = [len(re.findall(r"^XU\d+ ", Path(f"{BENCH}/P{k}_build.cir").read_text(), re.M)) for k in range(1, 7)]
    assert [len(r) for r in sd_b.opamp_rails] == n_amps and min(n_amps) >= 1
    assert all(x == pytest.approx(13.5) for r in sd_b.opamp_rails for x in r)
    rb = S.transient(sd_b, T, dt)
    assert rb.ngspice_ok and not rb.growing and not rb.latched
    assert rb.max_abs_voltage < 13.5
    assert all(c == 0.0 for cl in rb.clipping for c in cl)
    assert rb.t[-1] == pytest.approx(T)
    # rain on the roof (independent modal forces): Table 1 grows here too
    tq, wq = S.random_forces(sd_t1.basis.n_plate, T, dt, 0.3, seed=0)
    sd_q = S.build_system(
        plate, patches, [f"{TABLE1}/P{k}.cir" for k in range(1, 7)], f_cut=300.0, modal_signals=(tq, wq)
    )
    rq = S.transient(sd_q, T, dt)
    assert rq.growing and rq.max_abs_voltage > 1e6


def test_band_passed_forces():
    """Band-passed samples: their variance is the white samples' times the band's share of 0 .. 1/(2 dt) (white
    samples have a flat discrete spectrum), nothing outside the band, and the in-band spectrum unchanged."""
    dt, T, rms = 1e-4, 2.0, 0.5
    t, w = S.random_forces(4, T, dt, rms, seed=3, band=(200.0, 700.0))
    _, w0 = S.random_forces(4, T, dt, rms, seed=3)
    share = (700.0 - 200.0) / (0.5 / dt)
    assert np.var(w) == pytest.approx(rms**2 * share, rel=0.03)  # 4 x 20 000 samples: ~1 % statistical error
    f = np.fft.rfftfreq(t.size, dt)
    W, W0 = np.fft.rfft(w, axis=1), np.fft.rfft(w0, axis=1)
    out = (f < 190.0) | (f > 710.0)
    inside = (f > 210.0) & (f < 690.0)
    # the first sample set to 0 after the filter (start at rest) leaks its value, a few rms, into every bin
    assert np.max(np.abs(W[:, out])) < 5 * rms
    assert np.max(np.abs(W[:, inside] - W0[:, inside])) < 5 * rms
    assert np.sqrt(np.mean(np.abs(W0[:, inside]) ** 2)) > 50 * rms  # against the bins' size, ~rms sqrt(n_t / 2)
    with pytest.raises(ValueError, match="band"):
        S.random_forces(1, 0.1, 1e-3, 1.0, seed=0, band=(300.0, 100.0))


def test_random_forces_are_seeded():
    t, w = S.random_forces(3, 0.01, 1e-4, 2.0, seed=7)
    t2, w2 = S.random_forces(3, 0.01, 1e-4, 2.0, seed=7)
    assert np.array_equal(w, w2) and w.shape == (3, t.size) and np.all(w[:, 0] == 0)
    with pytest.raises(ValueError, match="seed"):
        S.random_forces(3, 0.01, 1e-4, 2.0, seed=-1)


@pytest.mark.slow
def test_cli_cosim_writes_deck_and_json(tmp_path, capsys):
    import json

    from shuntcircuit.cli import main

    out = tmp_path / "cs"
    assert main(["cosim", "--f-cut", "300", "--points", "5", "--out", str(out)]) == 0
    data = json.loads((out / "cosim.json").read_text())
    assert (out / "system.cir").read_text().rstrip().endswith(".end")
    assert len(data["frequencies_Hz"]) == 5 and data["ac"]["max_relative_difference"] < 1e-6
    assert np.array(data["ac"]["ngspice"]).shape == (5, 6, 6, 2)
    capsys.readouterr()
    assert main(["cosim", "--transient", "0.01", "--out", str(out)]) == 2
    assert "--shunts" in capsys.readouterr().err
    assert main(["cosim", "--points", "1", "--out", str(out)]) == 2
    assert "--points" in capsys.readouterr().err
    assert main(["cosim", "--drive-residual", "--out", str(out)]) == 2
    assert "--reduce" in capsys.readouterr().err
    assert main(["cosim", "--band", "300", "100", "--out", str(out)]) == 2
    assert "--band" in capsys.readouterr().err


@pytest.mark.slow
def test_cli_cosim_rain_transient(tmp_path, capsys):
    """The CLI's transient under rain on the roof: Table 1 grows and is reported so; bad combinations refused."""
    import json

    from shuntcircuit.cli import main

    out = tmp_path / "tr"
    args = ["cosim", "--shunts", TABLE1, "--transient", "0.02", "--f-cut", "600", "--reduce", "0", "300"]
    assert main(args + ["--out", str(out)]) == 0
    tr = json.loads((out / "cosim.json").read_text())["transient"]
    assert tr["growing"] and tr["excitation"].startswith("rain on the roof")
    assert tr["band_kinetic_energy"]["computed"] is False and tr["wall_time_open_s"] is None
    # the default sample step: 1/20 of the period of the deck's top mode (below 300 Hz) or less
    assert tr["dt_from"].startswith("spice.system.sample_step") and tr["dt_s"] * 20 * 300.0 <= 1.0
    assert tr["excitation_level"]["velocity_rms_m_s"] == pytest.approx(1e-3)
    assert "GROWING" in capsys.readouterr().out
    assert main(args + ["--drive-residual", "--out", str(out)]) == 2
    assert "--excitation point" in capsys.readouterr().err
    # the full 3 kHz basis for 10 s: refused before anything runs (hundreds of millions of samples)
    assert main(["cosim", "--shunts", TABLE1, "--transient", "10", "--out", str(out)]) == 2
    assert "force samples" in capsys.readouterr().err


def test_rain_points_are_white_for_the_retained_modes(bench):
    plate, patches = bench
    b = S.build_system(plate, patches, f_cut=100.0).basis
    pts, w = S.rain_points(b)
    phi = S.point_mode_shapes(b, pts)[: b.n_plate]
    # modal force covariance of uncorrelated point forces of variance w: Lx Ly / 4 on the diagonal, 0 off it
    assert np.allclose(w * phi @ phi.T, plate.Lx * plate.Ly / 4 * np.eye(b.n_plate), rtol=0, atol=1e-12)


def _rl_shunt(path, R=1.0e4, L=56.0):
    """A series R-L shunt netlist (tuned near 60 Hz on the benchmark's Cp), written here so that the test does
    not depend on the design job's netlists; returns the path and the OnePort."""
    from shuntcircuit.circuits.oneport import L as Lx
    from shuntcircuit.circuits.oneport import R as Rx
    from shuntcircuit.spice.writer import write_netlist

    z = Rx(R) + Lx(L)
    return write_netlist(z, path, "RL", form="passive"), z


@pytest.mark.slow
def test_rain_on_the_roof_ensemble_energy_ratio(bench, tmp_path):
    """E0/Ec of the virtual experiment's ensemble from ngspice AC (one sweep per point force, powers summed)
    against the experiment's Python kernel (responses_on_basis, viscous damping) on each member's basis."""
    from shuntcircuit.mechanics.modal_basis import modal_basis, patch_geometries
    from shuntcircuit.mechanics.plate import randomised_plates
    from shuntcircuit.stability.coupled import responses_on_basis
    from shuntcircuit.transducer.piezo import patch_parameters

    plate, patches = bench
    geoms = patch_geometries(plate, patches)
    Cp, g, K = patch_parameters(plate, patches)  # nominal plate's, on every member (as the experiment)
    path, z = _rl_shunt(tmp_path / "RL.cir")
    files = [path] * len(patches)
    f = np.geomspace(30.0, 100.0, 6)
    Ysh = np.repeat((1.0 / z.impedance(f))[:, None], len(patches), axis=1)
    ratios, ratios_py = [], []
    for member in randomised_plates(plate, 2, seed=3, spread=0.1):
        basis = modal_basis(member, geoms, 100.0)
        pts, w = S.rain_points(basis)
        kw = dict(basis=basis, Cp=Cp, gamma=g, stiffness=K, forces=pts)
        sd0 = S.build_system(member, geoms, S.OPEN, **kw)
        r0 = S.ac_rain(sd0, f, w)
        r1 = S.ac_rain(S.build_system(member, geoms, files, **kw), f, w)
        Y0 = np.full(Ysh.shape, 1.0 / sd0.open_leak + 0j)  # the open ports' leak, in both models
        p0, p1 = responses_on_basis(basis, f, Cp, g, K, [Y0, Ysh], damping="viscous")
        for r, p in ((r0, p0), (r1, p1)):
            for name in ("kinetic", "potential", "residual_kinetic", "residual_potential", "voltage_power"):
                assert np.max(np.abs(getattr(r, name) / getattr(p, name) - 1)) < 1e-6, name
        ratios.append(r0.total / r1.total)
        ratios_py.append(p0.total / p1.total)
    ratios, ratios_py = np.array(ratios), np.array(ratios_py)
    assert np.max(np.abs(ratios / ratios_py - 1)) < 1e-6
    db = np.mean(10 * np.log10(ratios.mean(axis=0)))
    assert db == pytest.approx(np.mean(10 * np.log10(ratios_py.mean(axis=0))), abs=1e-6)
    # not trivially 1 = 1: the shunt changes the energy, and differently on the two members
    assert np.max(np.abs(ratios - 1)) > 0.03 and np.max(np.abs(ratios[0] / ratios[1] - 1)) > 0.03
    # through the experiment's own API with viscous damping (its open ports have no leak: 4e-8 at 30 Hz)
    from shuntcircuit.config import ConfigError, ExperimentOptions
    from shuntcircuit.experiment.virtual import energy_ratio_experiment

    ex = energy_ratio_experiment(
        plate,
        geoms,
        z,
        f,
        options=ExperimentOptions(f_cut=100.0, damping="viscous"),
        members=randomised_plates(plate, 2, seed=3, spread=0.1),
        Cp=Cp,
        gamma=g,
        stiffness=K,
    )
    assert np.max(np.abs(ex.members / ratios - 1)) < 1e-6
    hyst = energy_ratio_experiment(
        plate,
        geoms,
        z,
        f,
        options=ExperimentOptions(f_cut=100.0),
        members=randomised_plates(plate, 2, seed=3, spread=0.1),
        Cp=Cp,
        gamma=g,
        stiffness=K,
    )
    assert np.max(np.abs(hyst.members / ratios - 1)) > 1e-4  # the paper's hysteretic loss is another model
    with pytest.raises(ConfigError, match="experiment.damping"):
        ExperimentOptions(damping="coulomb")


def test_reduced_basis_keeps_static_compliance_and_deck_equals_python(bench):
    plate, patches = bench
    full = plate_source_matrix(plate, patches, f_cut=400.0)
    red = S.reduce_basis(full.basis, f_lo=40.0, f_hi=200.0)
    fp = red.omega[: red.n_plate] / (2 * np.pi)
    assert red.n_residual == 12 and fp.min() >= 40.0 and fp.max() <= 200.0
    # the high lump keeps the exact static compliance diag(A_p)/D of the whole plate (Parseval), the low lump
    # its inverse-mass moment
    low = red.omega[red.n_plate + 6 :]
    hi_psi = red.psi[: red.n_plate + 6]
    K = red.mass * red.omega[: red.n_plate + 6] ** 2
    areas = np.array([p.geometry.area for p in patches])
    b = full.basis
    f_all = b.omega[: b.n_plate] / (2 * np.pi)
    below = b.psi[: b.n_plate][f_all < 40.0]
    static_low = below.T @ below / b.mass
    lam_below = b.omega[: b.n_plate][f_all < 40.0] ** 2
    tail = np.diag(areas / plate.D) - (below / (b.mass * lam_below)[:, None]).T @ below
    lowpsi = red.psi[red.n_plate + 6 :]
    assert np.allclose((hi_psi / K[:, None]).T @ hi_psi, tail, rtol=1e-10, atol=1e-12 * tail.max())
    assert np.allclose(lowpsi.T @ lowpsi / red.mass, static_low, rtol=1e-10, atol=1e-12 * np.abs(static_low).max())
    assert np.all(low <= 2 * np.pi * 40.0 * (1 + 1e-12))
    # driven residual modes: their cross term between a point force and the patch rotations is the lumped
    # modes' (static above f_hi, mass-like below f_lo), summed here over the full basis's plate modes
    pts = [(0.37, 0.61), (0.85, 0.22)]
    phi_full = S.point_mode_shapes(b, pts)[: b.n_plate]
    phi_r = S.point_mode_shapes(red, pts, residual=True)[red.n_plate :]
    above, below_ = f_all > 200.0, f_all < 40.0
    ph, pr = b.psi[: b.n_plate], red.psi[red.n_plate :]
    K_hi = b.mass * b.omega[: b.n_plate][above] ** 2
    K_r = red.mass * red.omega[red.n_plate : red.n_plate + 6] ** 2
    cross_hi = (ph[above] / K_hi[:, None]).T @ phi_full[above]
    assert np.allclose((pr[:6] / K_r[:, None]).T @ phi_r[:6], cross_hi, rtol=1e-9, atol=1e-9 * np.abs(cross_hi).max())
    cross_lo = ph[below_].T @ phi_full[below_] / b.mass
    assert np.allclose(pr[6:].T @ phi_r[6:] / red.mass, cross_lo, rtol=1e-9, atol=1e-9 * np.abs(cross_lo).max())
    # the deck (open ports, one force, residual modes driven) against the dense solve on the reduced basis:
    # V = Y_s^-1 rhs also checks the reduced deck's Y_s
    sd = S.build_system(plate, patches, S.OPEN, basis=red, forces=pts[:1], drive_residual=True)
    f = np.geomspace(60.0, 180.0, 8)
    Yr = plate_source_matrix(plate, patches, basis=red)
    Yleak = np.full((f.size, 6), 1.0 / sd.open_leak + 0j)
    V_red = forced_voltages(Yr, sd.mode_shapes()[:, 0], Yleak, f)
    assert _rel(S.ac_response(sd, f).voltages, V_red) < 1e-6
    # what the reduction costs in the band, on this small case (measured on the benchmark in bench_cosim.py),
    # and what driving the residual modes gains in the voltages under the force
    assert 1e-6 < _rel(Yr(f), full(f)) < 0.05
    V_full = forced_voltages(full, S.point_mode_shapes(b, pts[:1])[:, 0], Yleak, f)
    V_undriven = forced_voltages(Yr, S.point_mode_shapes(red, pts[:1])[:, 0], Yleak, f)
    assert _rel(V_red, V_full) < 0.5 * _rel(V_undriven, V_full)
    with pytest.raises(ValueError, match="reduce_basis"):
        S.build_system(plate, patches, basis=b, forces=pts, drive_residual=True)


@pytest.mark.slow
def test_transient_band_energy_and_reduction_match_ac(bench, tmp_path):
    """Rain on the roof in the time domain: the plate's kinetic energy in 60-150 Hz from the modal velocities of
    a transient under seeded random forces, open and with an R-L shunt on every patch, against the AC
    prediction int G(f) 2 E_kin(f) df with the forces' PSD G (ngspice AC, one sweep per force)."""
    plate, patches = bench
    path, _ = _rl_shunt(tmp_path / "RL80.cir", R=2.0e3, L=31.7)  # tuned near 80 Hz
    basis = S.build_system(plate, patches, f_cut=150.0, residual=False).basis  # fastest branch 150 Hz
    pts = [(0.37, 0.61), (0.85, 0.22), (0.2, 0.8)]
    T, dt = 0.5, 2e-4
    t, w = S.random_forces(len(pts), T, dt, 1.0, seed=2)
    bands, pred = [], []
    for sh in (S.OPEN, path):
        sd = S.build_system(plate, patches, sh, basis=basis, forces=pts, force_signals=(t, w))
        tr = S.transient(sd, T, dt, velocities=True)
        assert tr.ngspice_ok and not tr.growing and tr.velocities.shape == (tr.t.size, basis.n_modes)
        bp = S.band_power(tr.t, tr.velocities, 60.0, 150.0, dt=dt, t_settle=0.1, n_segments=8)
        ff = np.linspace(bp.f_lo, bp.f_hi, 200)  # 0.5 Hz steps: resonances of half-power width >= 2.4 Hz
        r = S.ac_rain(S.build_system(plate, patches, sh, basis=basis, forces=pts), ff, 1.0)
        # mean kinetic energy (M/2) sum <u_i^2> = int G(f) (M/2) sum |U_i(f)|^2 df, and r.kinetic = M/4 sum |U|^2
        pred.append(np.trapezoid(S.pwl_force_psd(ff, dt, 1.0) * 2.0 * r.kinetic, ff))
        e, de = 0.5 * basis.mass * bp.mean, 0.5 * basis.mass * bp.stderr
        assert abs(e - pred[-1]) < 3.0 * de and de < 0.15 * e
        bands.append(bp)
        if sh == S.OPEN:
            # the force level of a band-rms plate velocity (closed-form modal sum of the bare plate) against the
            # spatial rms velocity sqrt(sum <u_i^2> / 4) this run measured at 1 N: the open patches stiffen the
            # plate a little, within the statistical error (seen +1.6 %, 0.6 sigma)
            sigma = S.force_rms_for_velocity(plate, pts, 1.0, (bp.f_lo, bp.f_hi), dt, f_cut=150.0, df=0.25)
            rel_err = 0.5 * bp.stderr / bp.mean  # of the rms
            assert abs(sigma * math.sqrt(bp.mean / 4.0) - 1.0) < 3.0 * rel_err
    # the reduction E_open / E_shunted, paired over the same segments (the same forces in both runs)
    ratio = bands[0].segments / bands[1].segments
    r_mean, r_err = ratio.mean(), ratio.std(ddof=1) / math.sqrt(ratio.size)
    assert abs(r_mean - pred[0] / pred[1]) < 3.0 * r_err
    assert pred[0] / pred[1] - 1.0 > 3.0 * r_err  # the shunt's effect is resolved, not noise


def test_signal_tables_reach_ngspice_exactly():
    """The XSPICE filesource tables against numpy's linear interpolation of the same samples, at ngspice's own
    time points: 40 waveforms (three tables: rows longer than ~500 characters came back as garbage) to the
    run's end (the code model drops to 0 over a table's last interval)."""
    from shuntcircuit.spice.runner import run_batch

    n, dt, K = 300, 1e-4, 40
    t = np.arange(n) * dt
    w = np.random.default_rng(3).normal(size=(K, n))
    lines, tables = S._signal_sources(t, [(f"a{k}", w[k]) for k in range(K)])
    assert len(tables) == math.ceil(K / S.TABLE_COLUMNS)
    assert max(len(r) for _, tab in tables for r in tab.splitlines()) < 400
    deck = ["filesource tables"] + lines
    for k in range(K):
        deck += [f"R{k} a{k} b{k} 1k", f"C{k} b{k} 0 1u"]
    deck.append(".end")
    pl = run_batch(
        "\n".join(deck) + "\n",
        [f"tran {dt} {(n - 1) * dt} 0 {dt} uic"],
        ["time"] + [f"v(a{k})" for k in range(K)],
        files=dict(tables),
    )[0]
    tt = np.real(pl.vectors["time"])
    assert tt[-1] == pytest.approx((n - 1) * dt)
    err = max(float(np.max(np.abs(np.real(pl.vectors[f"v(a{k})"]) - np.interp(tt, t, w[k])))) for k in range(K))
    assert err < 1e-9  # 12 significant digits
    with pytest.raises(ValueError, match="plain data file name"):
        run_batch("x\n.end\n", ["op"], ["v(a)"], files={"../x.txt": ""})


@pytest.mark.slow
def test_modal_drive_is_rain_on_the_roof(bench, tmp_path):
    """Independent modal forces of variance Lx Ly / 4 against the grid of uncorrelated point forces (two decks,
    two ngspice routes) and the Python kernel, open and with an R-L shunt on every patch."""
    from shuntcircuit.experiment.cosim import rain_energies

    plate, patches = bench
    path, _ = _rl_shunt(tmp_path / "RL.cir")
    basis = S.build_system(plate, patches, f_cut=120.0).basis
    f = np.linspace(40.0, 120.0, 9)
    pts, wgt = S.rain_points(basis)
    for sh in (S.OPEN, path):
        sd_q = S.build_system(plate, patches, sh, basis=basis, modal_drive=True)
        assert sd_q.modal_drive and sd_q.text.count("\nVQ") == basis.n_plate
        rq = S.ac_rain(sd_q, f, plate.Lx * plate.Ly / 4.0)
        rg = S.ac_rain(S.build_system(plate, patches, sh, basis=basis, forces=pts), f, wgt)
        Y = _port_shunts(sh, f)
        py = rain_energies(basis, f, sd_q.Cp, sd_q.gamma, sd_q.stiffness, [Y])[0]
        for name in ("kinetic", "potential", "voltage_power"):
            a, b, c = getattr(rq, name), getattr(rg, name), py[name]
            assert np.max(np.abs(a / b - 1)) < 1e-6, name
            assert np.max(np.abs(a / c - 1)) < 1e-6, name
    with pytest.raises(ValueError, match="drive_residual"):
        S.build_system(plate, patches, basis=S.reduce_basis(basis, f_hi=80.0), modal_drive=True, drive_residual=True)
    with pytest.raises(ValueError, match="modal_signals"):
        S.build_system(plate, patches, basis=basis, modal_signals=([0.0, 1e-3], np.zeros((2, 2))))


def test_modal_level_against_the_rain_grid(bench):
    """The modal force level of a band-rms velocity against the point-force level on the rain grid: the grid's
    sum_j phi_i(x_j)^2 is (P_x + 1)(P_y + 1) / 4 for every mode it resolves (discrete orthogonality), so the two
    sample levels differ by exactly that factor's square root."""
    from shuntcircuit.mechanics.modal_basis import mode_indices

    plate, _ = bench
    fc = 150.0
    m, n = mode_indices(plate, fc)
    px, py = int(m.max()), int(n.max())
    x = np.arange(1, px + 1) * plate.Lx / (px + 1)
    y = np.arange(1, py + 1) * plate.Ly / (py + 1)
    grid = np.stack(np.meshgrid(x, y, indexing="ij"), axis=-1).reshape(-1, 2)
    s_q = S.modal_rms_for_velocity(plate, 1e-3, (50.0, 120.0), 2e-4, f_cut=fc)
    s_f = S.force_rms_for_velocity(plate, grid, 1e-3, (50.0, 120.0), 2e-4, f_cut=fc)
    assert s_q / s_f == pytest.approx(math.sqrt((px + 1) * (py + 1) / 4.0), rel=1e-12)
    # the default sample step: the largest 1, 2 or 5 x 10^k at or below 1/20 of the top mode's period
    b = S.build_system(plate, bench[1], f_cut=fc).basis
    raw = 2 * math.pi / (20.0 * float(b.omega[: b.n_plate].max()))
    dt = S.sample_step(b)
    k = math.floor(math.log10(dt))
    lead = round(dt / 10.0**k, 9)
    assert lead in (1.0, 2.0, 5.0) and dt <= raw
    assert {1.0: 2.0, 2.0: 5.0, 5.0: 10.0}[lead] * 10.0**k > raw


@pytest.mark.slow
def test_rain_transient_band_energy_and_reduction(bench, tmp_path):
    """Rain on the roof in the time domain by independent modal forces: the band kinetic energy, open and with
    an R-L shunt on every patch, against the Python kernel's rain on the same basis (int G(f) 2 E_kin(f) df),
    and the paired reduction against the predicted one."""
    from shuntcircuit.experiment.cosim import rain_energies

    plate, patches = bench
    path, _ = _rl_shunt(tmp_path / "RL80.cir", R=2.0e3, L=31.7)  # tuned near 80 Hz
    basis = S.build_system(plate, patches, f_cut=150.0, residual=False).basis
    T, dt = 1.0, 2e-4
    t, w = S.random_forces(basis.n_plate, T, dt, 1.0, seed=5)
    bands, pred = [], []
    for sh in (S.OPEN, path):
        sd = S.build_system(plate, patches, sh, basis=basis, modal_signals=(t, w))
        # the deck names the feature it needs beyond SPICE3 and carries its tables
        assert "XSPICE filesource" in "\n".join(ln for ln in sd.text.splitlines() if ln.startswith("* features"))
        assert len(sd.files) == math.ceil(basis.n_plate / S.TABLE_COLUMNS) and sd.text.count("\nEQ") == basis.n_plate
        tr = S.transient(sd, T, dt, velocities=True)
        assert tr.ngspice_ok and not tr.growing
        bp = S.band_power(tr.t, tr.velocities, 60.0, 120.0, dt=dt, t_settle=0.2, n_segments=8)
        ff = np.linspace(bp.f_lo, bp.f_hi, 200)
        Y = _port_shunts(sh, ff)
        kin = rain_energies(basis, ff, sd.Cp, sd.gamma, sd.stiffness, [Y])[0]["kinetic"] / (plate.Lx * plate.Ly / 4)
        pred.append(np.trapezoid(S.pwl_force_psd(ff, dt, 1.0) * 2.0 * kin, ff))
        e, de = 0.5 * basis.mass * bp.mean, 0.5 * basis.mass * bp.stderr
        assert abs(e - pred[-1]) < 3.0 * de and de < 0.15 * e
        bands.append(bp)
    ratio = bands[0].segments / bands[1].segments
    r_mean, r_err = ratio.mean(), ratio.std(ddof=1) / math.sqrt(ratio.size)
    assert abs(r_mean - pred[0] / pred[1]) < 3.0 * r_err
    assert pred[0] / pred[1] - 1.0 > 3.0 * r_err


def test_transient_options_and_pwl_psd(bench):
    # the PSD of linearly joined white samples integrates to the time-averaged variance 2/3 rms^2
    f = np.linspace(0.0, 200.0 / 1e-3, 400001)
    assert np.trapezoid(S.pwl_force_psd(f, 1e-3, 2.0), f) == pytest.approx(2.0 / 3.0 * 4.0, rel=1e-3)
    plate, patches = bench
    t, w = S.random_forces(1, 0.01, 1e-4, 1.0, seed=0)
    sd = S.build_system(plate, patches[:1], S.OPEN, f_cut=20.0, forces=[(0.3, 0.4)], force_signals=(t, w))
    for bad, match in (({"method": "euler"}, "method"), ({"trtol": -1}, "trtol"), ({"gmin": 1e-12}, "not one of")):
        with pytest.raises(ValueError, match=match):
            S.transient(sd, 0.01, 1e-4, options=bad)
    tr = S.transient(sd, 0.01, 1e-4, max_step=1e-5, options={"method": "gear", "reltol": 1e-4})
    assert tr.ngspice_ok and tr.options == (("method", "gear"), ("reltol", "100u"))
    # gear and trap integrate the same equations: the patch voltage agrees to the truncation tolerance. The
    # table source sets no breakpoints, so on this one-mode deck the default steps (~2 per sample) cross the
    # samples' corners: 2.5 % from a tight reference with the sample step as largest step, 0.2 % with 1/10 of it
    ref = S.transient(sd, 0.01, 1e-4, max_step=1e-5)
    v_ref = np.interp(tr.t, ref.t, ref.voltages[:, 0])
    assert np.sqrt(np.mean((tr.voltages[:, 0] - v_ref) ** 2) / np.mean(v_ref**2)) < 0.01  # seen ~2e-3


@pytest.mark.slow
def test_cli_cosim_rain_ensemble(tmp_path, capsys):
    import json

    from shuntcircuit.cli import main

    shunts = tmp_path / "sh"
    for k in range(1, 7):
        _rl_shunt(shunts / f"P{k}.cir")
    out = tmp_path / "cs"
    args = ["cosim", "--shunts", str(shunts), "--f-cut", "40", "--points", "3", "--rain", "--members", "1"]
    assert main(args + ["--out", str(out)]) == 0
    e = json.loads((out / "cosim.json").read_text())["ensemble"]
    assert e["max_relative_difference"] < 1e-6 and np.array(e["E0_ngspice"]).shape == (1, 3)
    assert (out / "band_energy.png").stat().st_size > 0
    capsys.readouterr()
    assert main(["cosim", "--rain", "--out", str(out)]) == 2
    assert "--shunts" in capsys.readouterr().err
    assert main(["cosim", "--members", "0", "--out", str(out)]) == 2
    assert "--members" in capsys.readouterr().err


@pytest.mark.slow
def test_design_job_runs_the_cosim_on_its_netlists_and_removes_it_when_switched_off(tmp_path):
    # `shuntcircuit design` with [cosim] after_design: the job's netlists for building (here the committed ones)
    # in one deck; ngspice agrees with Python; the files join the run's manifest, so a later run without the
    # switch removes them (no stale output beside new output)
    import argparse
    import dataclasses
    import json
    import types

    from shuntcircuit.cli.design import _cosim
    from shuntcircuit.config import CosimOptions
    from shuntcircuit.design.report import make_manifest, remove_stale_outputs

    cfg = benchmark_config()
    assert not cfg.cosim.after_design or cfg.cosim.variant == "build"
    cfg = dataclasses.replace(cfg, cosim=CosimOptions(after_design=True, variant="build", points=4))
    result = types.SimpleNamespace(
        netlist_dir=BENCH, patches=[types.SimpleNamespace(recommended=object()) for _ in cfg.patches]
    )
    args = argparse.Namespace(no_spice=False, cosim=False, config=None, out=str(tmp_path))
    files, line = _cosim(cfg, args, result, None)
    assert sorted(p.name for p in files) == ["cosim.json", "system.cir"]
    data = json.loads((tmp_path / "cosim" / "cosim.json").read_text())
    assert data["shunts"] == [f"{BENCH}/{p.name}_build.cir" for p in cfg.patches]
    assert data["ac"]["max_relative_difference"] < 1e-6 and "largest relative difference" in line
    first = make_manifest(tmp_path, [*files, "summary.txt"])
    assert "cosim/cosim.json" in first["out"]
    # switched off, or not possible: nothing runs, and the next run's manifest drops the files
    assert _cosim(dataclasses.replace(cfg, cosim=CosimOptions()), args, result, None) == ([], "")
    no_spice = argparse.Namespace(no_spice=True, cosim=False, config=None, out=str(tmp_path))
    assert "not run (--no-spice)" in _cosim(cfg, no_spice, result, None)[1]
    removed = remove_stale_outputs(first, make_manifest(tmp_path, ["summary.txt"]))
    assert sorted(p.name for p in removed) == ["cosim.json", "system.cir"]
    assert not (tmp_path / "cosim" / "cosim.json").exists()
    # with a transient: a second command on the reduced deck, into cosim/transient/, reported on the same line
    cfg_t = dataclasses.replace(
        cfg, cosim=CosimOptions(after_design=True, points=2, transient=0.02, transient_f_hi=300)
    )
    files, line = _cosim(cfg_t, args, result, None)
    assert sorted(str(p.relative_to(tmp_path)) for p in files) == [
        "cosim/cosim.json",
        "cosim/system.cir",
        "cosim/transient/cosim.json",
        "cosim/transient/opamp_rails.png",
        "cosim/transient/system.cir",
    ]
    tr = json.loads((tmp_path / "cosim" / "transient" / "cosim.json").read_text())
    assert tr["reduced_modes"]["f_hi_Hz"] == 300 and tr["transient"]["excitation"].startswith("rain on the roof")
    assert "transient 0.02 s of rain on the roof" in line and "plate modes to 300 Hz" in line
    with pytest.raises(Exception, match="transient_f_hi"):
        CosimOptions(transient_f_hi=0.0)


@pytest.mark.slow
def test_scheduled_states_as_built_in_the_time_domain():
    # the drift compensation's states as the controller sets them (netlists for building, TL072 macro-model, the
    # code table's R2), all six patches at +5 % drift in one deck: the state selected there stays bounded, the
    # coldest state (its gain matched to -4.5 %) latches its op-amps against the rails, as its exact one-patch
    # range (about -5.7 .. -3.4 % as built) says it must
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "examples" / "compensation_transient.py"
    spec = importlib.util.spec_from_file_location("compensation_transient", path)
    ex = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(ex)
    from shuntcircuit.design.targets import compute_targets

    cfg = benchmark_config()
    tg = compute_targets(cfg)
    # a schedule the job designed before the plate's loss floor ruled schedules out on the benchmark
    data = Path(__file__).resolve().parent / "data"
    rows = ex.read_schedule(data / "former_compensated" / "P1_schedule.csv")
    assert len(rows) == 10 and ex.state_at(rows, 0.05) is rows[-1]  # that schedule's ten states
    text = (data / "former_P1_build.cir").read_text()
    out = ex.state_netlist_text(text, rows[0], "P1_build")
    from shuntcircuit.spice.reader import parse_value

    cards = {ln.split()[0]: ln.split()[3] for ln in out.splitlines() if ln.startswith("R2_U")}
    assert {k: parse_value(x) for k, x in cards.items()} == pytest.approx(rows[0].R2, rel=1e-12)
    assert ".subckt SHUNT_P1_build_S0 a b" in out and ".subckt SHUNT_P1_build a b" not in out
    with pytest.raises(ValueError, match="no subcircuit 'SHUNT_P2_build'"):
        ex.state_netlist_text(text, rows[0], "P2_build")
    runs = {}
    for label, pick in (("selected", ex.state_at), ("coldest", lambda r, _d: r[0])):
        with __import__("tempfile").TemporaryDirectory() as work:
            runs[label] = ex.run(cfg, tg, data / "former_compensated", 0.05, pick, 0.03, 250.0, 0, Path(work))
    (st_sel, tr_sel), (st_cold, tr_cold) = runs["selected"], runs["coldest"]
    assert set(st_sel) == {rows[-1].state} and set(st_cold) == {0}
    assert tr_sel.ngspice_ok and not tr_sel.growing and not tr_sel.latched and tr_sel.max_abs_voltage < 13.0
    assert tr_cold.growing or tr_cold.latched
