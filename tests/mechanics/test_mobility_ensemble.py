"""Randomised finite plates: SEA limit, agreement with the infinite plate, reproducibility, bad input.

Expected values: the classical SEA / infinite-plate drive-point mobility ``1 / (8 sqrt(D rho h))``; the
infinite-plate line-moment mobility (independent module, Bessel/covariogram formulation); hand-computed band
statistics; sample statistics of the random draws.
"""

import dataclasses
import math

import numpy as np
import pytest

from shuntcircuit.mechanics.mobility import ensemble as E
from shuntcircuit.mechanics.mobility import line_moment_mobility_ensemble, line_moment_mobility_finite
from shuntcircuit.mechanics.mobility.infinite import line_moment_mobility_infinite
from shuntcircuit.mechanics.mobility.modal import point_force_mobility_finite
from shuntcircuit.mechanics.plate import PatchGeometry, Plate

PLATE = Plate(Lx=1.2, Ly=1.0, h=1.5e-3, E=70e9, nu=0.33, rho=2700.0, eta=0.04)
P1 = PatchGeometry(x=0.3, y=0.33, a=0.05)
P5 = PatchGeometry(x=0.6, y=0.67, a=0.05)
BAND = np.geomspace(50.0, 3000.0, 400)


def draw_plates(plate, n, seed):
    """Reference route for the perturbation draws: ``PerturbationModel().draw`` on child ``k`` of the seed."""
    return [E.PerturbationModel().draw(plate, g) for g in np.random.default_rng(seed).spawn(n)]


def draw_masses(plate, patch, n, seed, model):
    """Reference route for the mass draws: ``model.draw`` on child ``k`` of the seed."""
    return [model.draw(plate, patch, g) for g in np.random.default_rng(seed).spawn(n)]


def point_force_mobility_ensemble(plate, x, y, f, n, seed, randomisation="perturbation", model=None):
    """Members (n x F) of the drive-point force mobility at (x, y) on randomised plates: the SEA check's route
    (the ensemble's draws, each member's mobility by ``point_force_mobility_finite``)."""
    tiny = PatchGeometry(x, y, 1e-3 * min(plate.Lx, plate.Ly))  # the drive point as a footprint
    model = model or E.PerturbationModel()
    out = []
    for gen in np.random.default_rng(seed).spawn(n):
        if randomisation == "perturbation":
            pk = model.draw(plate, gen)
            gk = model.place(tiny, plate, pk)
            out.append(point_force_mobility_finite(pk, gk.x, gk.y, f))
        else:  # masses avoid the drive point by model.clearance
            out.append(point_force_mobility_finite(plate, x, y, f, masses=model.draw(plate, tiny, gen)))
    return np.array(out)


@pytest.fixture(scope="module")
def ens_p1():
    return line_moment_mobility_ensemble(PLATE, P1, BAND, n=50, seed=0)


# ------------------------------------------------------------------------------------------- SEA limit


@pytest.mark.slow
def test_point_force_mean_tends_to_infinite_plate_value_at_high_mof():
    # SEA: <Re Y_F> = pi n(omega) / (2 M_total) = 1 / (8 sqrt(D rho h)) (Cremer-Heckl; Lyon), MOF 5..31 here
    fb = np.linspace(500.0, 3000.0, 300)
    assert PLATE.modal_overlap(fb[0]) > 5
    y_inf = 1.0 / (8.0 * math.sqrt(PLATE.D * PLATE.mass_per_area))
    yf = point_force_mobility_ensemble(PLATE, 0.5, 0.4, fb, n=10, seed=1)
    assert yf.real.mean() == pytest.approx(y_inf, rel=0.03)
    # point masses kept 0.1 m (> half a wavelength at 500 Hz) from the drive point: at high frequency they act
    # like pins, which leave the asymptotic modal density, hence the SEA mean, unchanged
    model = E.MassModel(count=10, mass_fraction=0.1, clearance=0.1)
    ym = point_force_mobility_ensemble(PLATE, 0.5, 0.4, fb[::2], n=6, seed=2, randomisation="masses", model=model)
    assert ym.real.mean() == pytest.approx(y_inf, rel=0.03)


# ------------------------------------------------------------------------------ agreement with infinite


@pytest.mark.slow
def test_line_moment_ensemble_mean_agrees_with_infinite_plate_above_mof2(ens_p1):
    agr = ens_p1.agreement
    assert agr.f_lo == pytest.approx(PLATE.frequency_at_mof(2.0))
    assert 190 < agr.f_lo < 200
    assert agr.n_freq == int(np.sum(BAND >= agr.f_lo))
    assert agr.rel_re < 0.10 and agr.rel_im < 0.10
    assert abs(agr.bias_re) < 0.05 and abs(agr.bias_im) < 0.05
    np.testing.assert_allclose(ens_p1.infinite, line_moment_mobility_infinite(PLATE, P1, BAND), rtol=1e-13)
    # the statistic can fail: a 15 % error in the estimate is detected
    wrong = E.agreement(BAND, ens_p1.mean, 1.15 * ens_p1.infinite, agr.f_lo)
    assert wrong.rel_re > 0.10 and wrong.rel_im > 0.10


@pytest.mark.slow
def test_agreement_for_the_central_patch_and_the_mass_randomisation():
    f = BAND[::2]
    ens = line_moment_mobility_ensemble(PLATE, P5, f, n=50, seed=3)
    assert ens.agreement.rel_re < 0.10 and ens.agreement.rel_im < 0.10
    ensm = line_moment_mobility_ensemble(PLATE, P1, f[::2], n=20, seed=4, randomisation="masses")
    assert ensm.agreement.rel_re < 0.10 and ensm.agreement.rel_im < 0.10
    assert np.all(ensm.members.real > 0)


def test_agreement_statistic_by_hand():
    f = np.array([100.0, 200.0, 300.0, 400.0])
    y_inf = np.array([1 + 2j, 2 + 2j, 2 + 4j, 4 + 4j])
    y_mean = np.array([5 + 5j, 2.2 + 1.8j, 1.6 + 4.4j, 4.4 + 4.0j])
    a = E.agreement(f, y_mean, y_inf, f_lo=150.0)
    assert (a.f_lo, a.f_hi, a.n_freq) == (150.0, 400.0, 3)
    assert a.rel_re == pytest.approx((0.2 + 0.4 + 0.4) / (2 + 2 + 4))
    assert a.rel_im == pytest.approx((0.2 + 0.4 + 0.0) / (2 + 4 + 4))
    assert a.bias_re == pytest.approx((2.2 + 1.6 + 4.4) / 8 - 1)
    assert a.bias_im == pytest.approx((1.8 + 4.4 + 4.0) / 10 - 1)
    assert E.agreement(f, y_mean, y_inf, f_lo=1000.0) is None


# --------------------------------------------------------------------------------------- ensemble object


@pytest.mark.slow
def test_members_positive_real_part_and_statistics(ens_p1):
    assert ens_p1.members.shape == (50, BAND.size)
    assert np.all(ens_p1.members.real > 0)
    np.testing.assert_allclose(ens_p1.mean, np.mean(ens_p1.members, axis=0), rtol=1e-14)
    np.testing.assert_allclose(ens_p1.std_re, np.std(ens_p1.members.real, axis=0, ddof=1), rtol=1e-14)
    np.testing.assert_allclose(ens_p1.std_im, np.std(ens_p1.members.imag, axis=0, ddof=1), rtol=1e-14)
    assert ens_p1.n == 50 and ens_p1.randomisation == "perturbation"
    with pytest.raises(dataclasses.FrozenInstanceError):
        ens_p1.n = 3
    with pytest.raises(ValueError):
        ens_p1.members[0, 0] = 0.0


def test_zero_scatter_members_equal_the_nominal_plate():
    f = BAND[::20]
    ens = line_moment_mobility_ensemble(
        PLATE, P1, f, n=3, model=E.PerturbationModel(0.0, 0.0, 0.0), compare_infinite=False
    )
    ref = line_moment_mobility_finite(PLATE, P1, f)
    for row in ens.members:
        np.testing.assert_allclose(row, ref, rtol=1e-14)
    assert ens.infinite is None and ens.agreement is None


def test_random_models_draw_what_they_document():
    plates = draw_plates(PLATE, 2000, seed=5)
    for attr, sigma in (("Lx", 0.03), ("Ly", 0.03), ("h", 0.02)):
        logs = np.log([getattr(p, attr) / getattr(PLATE, attr) for p in plates])
        assert abs(logs.mean()) < 4 * sigma / math.sqrt(2000)
        assert logs.std() == pytest.approx(sigma, rel=0.08)
    sets = draw_masses(PLATE, P1, 200, seed=6, model=E.MassModel(count=10, mass_fraction=0.1, clearance=0.01))
    for s in sets:
        assert len(s) == 10
        assert s.total == pytest.approx(0.1 * PLATE.rho * PLATE.h * PLATE.Lx * PLATE.Ly)
        inside = (s.x > P1.x1 - 0.01) & (s.x < P1.x2 + 0.01) & (s.y > P1.y1 - 0.01) & (s.y < P1.y2 + 0.01)
        assert not inside.any()
    xs = np.concatenate([s.x for s in sets])
    assert xs.mean() == pytest.approx(PLATE.Lx / 2, rel=0.05)  # uniform over the plate


# ------------------------------------------------------------------------------------- reproducibility


@pytest.mark.slow
@pytest.mark.parametrize("randomisation", ["perturbation", "masses"])
def test_reproducible_from_seed_and_generator(randomisation):
    f = BAND[::40]
    kw = dict(randomisation=randomisation, compare_infinite=False)
    a = line_moment_mobility_ensemble(PLATE, P1, f, n=4, seed=123, **kw)
    b = line_moment_mobility_ensemble(PLATE, P1, f, n=4, seed=123, **kw)
    c = line_moment_mobility_ensemble(PLATE, P1, f, n=4, seed=124, **kw)
    np.testing.assert_array_equal(a.members, b.members)
    assert not np.allclose(a.members, c.members)
    # members are prefix-stable: the first 2 of 4 are the 2 of a 2-member ensemble
    d = line_moment_mobility_ensemble(PLATE, P1, f, n=2, seed=123, **kw)
    np.testing.assert_array_equal(d.members, a.members[:2])
    g1 = line_moment_mobility_ensemble(PLATE, P1, f, n=3, seed=np.random.default_rng(9), **kw)
    g2 = line_moment_mobility_ensemble(PLATE, P1, f, n=3, seed=np.random.default_rng(9), **kw)
    np.testing.assert_array_equal(g1.members, g2.members)
    assert np.all(np.diff(a.members.real, axis=0) != 0)  # members differ from each other


# ------------------------------------------------------------------------------------------- bad input


def test_bad_input_errors():
    f = BAND[::40]
    with pytest.raises(ValueError, match=r"n \(ensemble size\) must be an integer >= 1; got 0"):
        line_moment_mobility_ensemble(PLATE, P1, f, n=0)
    with pytest.raises(ValueError, match="n \\(ensemble size\\)"):
        line_moment_mobility_ensemble(PLATE, P1, f, n=2.5)
    with pytest.raises(ValueError, match="randomisation must be one of"):
        line_moment_mobility_ensemble(PLATE, P1, f, n=2, randomisation="shake")
    with pytest.raises(ValueError, match="patch must lie inside the plate"):
        line_moment_mobility_ensemble(PLATE, PatchGeometry(x=0.01, y=0.5, a=0.05), f, n=2)
    with pytest.raises(ValueError, match="f must be > 0"):
        line_moment_mobility_ensemble(PLATE, P1, [0.0, 10.0], n=2)
    with pytest.raises(TypeError, match="model for randomisation='masses' must be a MassModel"):
        line_moment_mobility_ensemble(PLATE, P1, f, n=2, randomisation="masses", model=E.PerturbationModel())
    with pytest.raises(TypeError, match="seed must be an int"):
        line_moment_mobility_ensemble(PLATE, P1, f, n=2, seed="zero")
    with pytest.raises(ValueError, match="sigma_h must be >= 0"):
        E.PerturbationModel(sigma_h=-0.1)
    with pytest.raises(ValueError, match=r"sigma_Lx must lie in \[0, 0.5\)"):
        E.PerturbationModel(sigma_Lx=0.7)
    with pytest.raises(ValueError, match="count must be an integer >= 1"):
        E.MassModel(count=0)
    with pytest.raises(ValueError, match="mass_fraction must be > 0"):
        E.MassModel(mass_fraction=0.0)
    # a patch close to an edge that falls off a perturbed member
    near = PatchGeometry(x=1.17, y=0.5, a=0.05)
    with pytest.raises(ValueError, match="perturbed plate member"):
        line_moment_mobility_ensemble(PLATE, near, f, n=20, model=E.PerturbationModel(0.05, 0.0, 0.0, "absolute"))
    with pytest.raises(ValueError, match="anchor must be 'relative' or 'absolute'"):
        E.PerturbationModel(anchor="corner")


def test_relative_anchor_scales_the_patch_position_with_the_plate():
    model = E.PerturbationModel()
    member = dataclasses.replace(PLATE, Lx=1.26, Ly=0.95)
    g = model.place(P1, PLATE, member)
    assert (g.x, g.y, g.a, g.b) == pytest.approx((0.3 * 1.05, 0.33 * 0.95, 0.05, 0.05))
    assert E.PerturbationModel(anchor="absolute").place(P1, PLATE, member) == P1


def test_accepts_a_piezo_patch_and_a_scalar_frequency():
    from shuntcircuit.transducer.piezo import PZT5A, Patch

    patch = Patch(geometry=P1, material=PZT5A, thickness=0.2e-3)
    ens = line_moment_mobility_ensemble(PLATE, patch, 1000.0, n=2, seed=0)
    ref = line_moment_mobility_ensemble(PLATE, P1, [1000.0], n=2, seed=0)
    np.testing.assert_array_equal(ens.members, ref.members)
    assert ens.members.shape == (2, 1)


@pytest.mark.slow
def test_fig8_plot_draws_members_mean_infinite_and_mof_line(tmp_path, ens_p1):
    import matplotlib.pyplot as plt

    from shuntcircuit.plots.mobility import plot_fig8, save_figure

    fig = plot_fig8(ens_p1, title="t")
    try:
        ax_re, ax_im = fig.axes
        for ax in (ax_re, ax_im):
            assert len(ax.lines) == ens_p1.n + 3  # members, mean, infinite, MOF = 2 line
        np.testing.assert_allclose(ax_re.lines[ens_p1.n].get_ydata(), ens_p1.mean.real)
        np.testing.assert_allclose(ax_im.lines[ens_p1.n + 1].get_ydata(), ens_p1.infinite.imag)
        assert ax_re.lines[ens_p1.n + 2].get_xdata()[0] == pytest.approx(ens_p1.f_mof2)
        assert ax_re.get_yscale() == "log" and ax_re.get_xscale() == "log"
        out = save_figure(fig, tmp_path / "sub" / "fig8.png")
        assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert [p.name for p in out.parent.iterdir()] == ["fig8.png"]  # no temporary left behind
    finally:
        plt.close(fig)
