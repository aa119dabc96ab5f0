"""Band averaging (transducer.bands): IEC 61260-1 third-octave bands, the linear- and log-frequency means
against closed-form integrals, the Eq. (6) ratio, and the benchmark's headline against the pipeline's.

Expected values: band edges typed by hand from the IEC base-10 formula; means of analytic integrands in
closed form (``Int ln(1 + a/f) df = f ln(1 + a/f) + a ln(f + a)``, ``Int ln(1 + a/f) dln f = Li2(-a/f)``);
the mode count by a brute-force double loop; the headline by ``pipeline._choice`` itself.
"""

import json
import math

import numpy as np
import pytest
from scipy.special import spence

from shuntcircuit.circuits.topologies import eq38
from shuntcircuit.config import benchmark_config
from shuntcircuit.mechanics.plate import Plate
from shuntcircuit.transducer import bands

PLATE = Plate(1.2, 1.0, 1.5e-3, 70e9, 0.33, 2700.0, 0.04)


def band_means(f, values, lo, hi):
    """Reference route for the band values: ``band_mean`` of ``values`` (e.g. dB) over each third-octave band
    (linear) and over the whole band (both conventions)."""
    b = bands.third_octave_bands(lo, hi)
    per_band = np.array([bands.band_mean(f, values, a, c) for a, c in zip(b.lo, b.hi, strict=True)])
    return per_band, {c: bands.band_mean(f, values, lo, hi, c) for c in ("linear", "log")}


def test_third_octave_edges_are_the_iec_base10_formula():
    b = bands.third_octave_bands(180.0, 350.0)
    np.testing.assert_array_equal(b.nominal, [200.0, 250.0, 315.0])
    # by hand: exact centres 1000 * 10^(k/10), k = -7, -6, -5; edges centre * 10^(-/+ 1/20)
    centres = [1000 * 10 ** (-0.7), 1000 * 10 ** (-0.6), 1000 * 10 ** (-0.5)]
    np.testing.assert_allclose(b.centre, centres, rtol=1e-14)
    np.testing.assert_allclose(b.lower, [c * 10 ** (-0.05) for c in centres], rtol=1e-14)
    np.testing.assert_allclose(b.upper, [c * 10**0.05 for c in centres], rtol=1e-14)
    np.testing.assert_allclose(b.lower, [177.8279, 223.8721, 281.8383], rtol=1e-6)
    np.testing.assert_allclose(b.upper, [223.8721, 281.8383, 354.8134], rtol=1e-6)
    # contiguous; the ends clipped to the fit band and marked
    np.testing.assert_allclose(b.upper[:-1], b.lower[1:], rtol=1e-14)
    assert b.lo[0] == 180.0 and b.hi[-1] == 350.0
    np.testing.assert_array_equal(b.partial, [True, False, True])
    # a fit band on exact edges has no partial band
    exact = bands.third_octave_bands(1000 * 10 ** (-0.75), 1000 * 10 ** (-0.45))
    assert exact.size == 3 and not np.any(exact.partial)
    # nominal labels over several decades (IEC 61260-1 R10 series)
    np.testing.assert_array_equal(
        bands.nominal_centre([-20, -19, -10, -1, 0, 1, 5, 8, 13]), [10, 12.5, 100, 800, 1000, 1250, 3150, 6300, 20000]
    )
    bench = bands.third_octave_bands(194.636, 3000.0)
    assert bench.nominal[0] == 200 and bench.nominal[-1] == 3150 and bench.size == 13
    np.testing.assert_array_equal(bench.partial, [True] + [False] * 11 + [True])


def test_band_mean_operator_on_exact_integrands():
    f = np.linspace(100.0, 1000.0, 37)
    lo, hi = 150.0, 800.0
    # y = f: linear mean (lo + hi)/2, log mean (hi - lo)/ln(hi/lo); the trapezoidal rule is exact for both
    assert bands.band_mean(f, f, lo, hi, "linear") == pytest.approx((lo + hi) / 2, rel=1e-13)
    assert bands.band_mean(f, f, lo, hi, "log") == pytest.approx((hi - lo) / math.log(hi / lo), rel=1e-13)
    with pytest.raises(ValueError, match="convention"):
        bands.band_mean(f, f, lo, hi, "octave")
    with pytest.raises(ValueError, match="within the grid"):
        bands.band_mean(f, f, 50.0, hi)


def _li2(x):
    return spence(1.0 - x)


def _closed_form_eq6_db(plate, N, eff, lo, hi):
    """Linear and log means of 10 log10(1 + a/f), a = eff N / (2 pi * 2 pi n eta), in closed form."""
    a = eff * N / (4 * math.pi**2 * plate.modal_density() * plate.eta)

    def prim(f):
        return f * math.log1p(a / f) + a * math.log(f + a)

    lin = (prim(hi) - prim(lo)) / (hi - lo) * 10 / math.log(10)
    log = (_li2(-a / hi) - _li2(-a / lo)) / math.log(hi / lo) * 10 / math.log(10)
    return lin, log


@pytest.mark.parametrize("eff", [1.0, 0.6])
def test_means_of_a_constant_efficiency_are_the_closed_form_integrals(eff):
    lo, hi = 195.0, 3000.0
    lin, log = _closed_form_eq6_db(PLATE, 6, eff, lo, hi)
    lin6, log6 = _closed_form_eq6_db(PLATE, 6, 1.0, lo, hi)
    # callable (Gauss-Legendre per band) and constant
    for e in (eff, lambda f: np.full(np.shape(f), eff)):
        r = bands.band_averages(PLATE, 6, e, (lo, hi))
        m = r.means
        assert m["linear"]["asymptotic"].shunt_db == pytest.approx(lin, rel=1e-11)
        assert m["log"]["asymptotic"].shunt_db == pytest.approx(log, rel=1e-11)
        assert m["linear"]["asymptotic"].eq6_db == pytest.approx(lin6, rel=1e-11)
        assert m["log"]["asymptotic"].eq6_db == pytest.approx(log6, rel=1e-11)
        assert r.fraction("linear") == pytest.approx(lin / lin6, rel=1e-11)
        assert r.fraction("log") == pytest.approx(log / log6, rel=1e-11)
    # values on a uniform grid (trapezoidal rule, edges interpolated): O(h^2), h = 0.94 Hz
    f = np.linspace(lo, hi, 3001)
    g = bands.band_averages(PLATE, 6, np.full(f.size, eff), (lo, hi), f=f)
    assert g.means["linear"]["asymptotic"].shunt_db == pytest.approx(lin, rel=1e-6)
    assert g.means["log"]["asymptotic"].shunt_db == pytest.approx(log, rel=1e-5)
    # the same operator as band_means on the dB values themselves
    x = 6 / (2 * math.pi * PLATE.modal_overlap(f))
    per_band, mean = band_means(f, 10 * np.log10(1 + eff * x), lo, hi)
    assert mean["linear"] == pytest.approx(lin, rel=1e-6) and mean["log"] == pytest.approx(log, rel=1e-5)
    # (band_means interpolates the dB values at the band edges, band_averages the efficiency)
    np.testing.assert_allclose(per_band, g.shunt_db["asymptotic"], rtol=1e-7)


def test_efficiency_linear_in_f_matches_quadrature_of_the_integrand():
    """eff = f / f_hi (linear in f): eff(f) x(f) = N / (4 pi^2 n eta f_hi) is constant, so every band value and
    both means are exactly that constant's dB."""
    lo, hi = 200.0, 2500.0
    r = bands.band_averages(PLATE, 6, lambda f: f / hi, (lo, hi))
    const = 10 * math.log10(1 + 6 / (4 * math.pi**2 * PLATE.modal_density() * PLATE.eta * hi))
    assert r.means["linear"]["asymptotic"].shunt_db == pytest.approx(const, rel=1e-12)
    assert r.means["log"]["asymptotic"].shunt_db == pytest.approx(const, rel=1e-12)
    np.testing.assert_allclose(r.shunt_db["asymptotic"], const, rtol=1e-12)


def test_ideal_efficiency_gives_exactly_one_in_both_conventions_and_every_density():
    r = bands.band_averages(PLATE, 6, 1.0)
    for c in bands.CONVENTIONS:
        for d in bands.MODAL_DENSITIES:
            assert r.fraction(c, d) == 1.0
    for d in bands.MODAL_DENSITIES:
        assert np.all(r.ratio[d] == 1.0)
    assert r.headline == "linear" and r.headline_fraction == 1.0
    assert r.headline_text.startswith(bands.HEADLINE_TEXT)


@pytest.mark.slow
def test_counted_modal_density_is_a_brute_force_mode_count():
    b = bands.third_octave_bands(195.0, 3000.0)
    n, count = bands.counted_modal_density(PLATE, b.lower, b.upper)
    c = math.sqrt(PLATE.D / PLATE.mass_per_area) / (2 * math.pi)
    brute = []
    for lo, hi in zip(b.lower, b.upper, strict=True):
        k = 0
        for m in range(1, 200):
            for q in range(1, 200):
                fm = c * ((m * math.pi / PLATE.Lx) ** 2 + (q * math.pi / PLATE.Ly) ** 2)
                k += lo <= fm < hi
        brute.append(k)
    np.testing.assert_array_equal(count, brute)
    np.testing.assert_allclose(n, np.array(brute) / (2 * math.pi * (b.upper - b.lower)), rtol=1e-14)
    # on average close to the asymptotic density, a little below it (edge correction)
    ratio = count.sum() / (PLATE.modal_density() * 2 * math.pi * (b.upper[-1] - b.lower[0]))
    assert 0.9 < ratio < 1.0


#: the Eq. (38) design the benchmark job recommended with C_b drift alone and no loss floor below the band (what
#: docs/averaging.md and docs/results.md sections 3-5 describe; `[stability] drift_model = "cb"` and
#: `[uncertainty] plate_loss_factor = 0.04` reproduce it): F, ohm, H
FORMER_P1 = dict(
    Cn=-108.83440614003614e-9,
    Rn=-333.3333333333333e3,
    Ro=2.809939734236448e3,
    Lo1=2.879062407454339,
    Co=-42.22009283881082e-9,
    Lo2=109.93713590504203e-3,
)


def _p1_recommended():
    return eq38(**FORMER_P1)


def test_benchmark_headline_is_the_linear_mean_and_the_log_mean_is_lower():
    from shuntcircuit.design.targets import BAND_POINTS, _choice, compute_targets

    cfg = benchmark_config()
    targets = compute_targets(cfg)
    shunt = _p1_recommended()
    patch = targets.patches[0]
    choice = _choice("recommended", shunt, None, cfg, targets, patch, targets.Z_target[0])
    eff = bands.shunt_efficiency(cfg.plate, patch, shunt, targets.electromechanics[0])
    r = bands.band_averages(cfg.plate, len(targets.patches), eff, targets.band, label="P1")
    # the pipeline's np.mean over 600 points weights the two band ends by 1/600 each instead of 1/1198: a
    # bias of about -2e-3 here (it converges to the integral as the grid is refined)
    assert r.headline_fraction == pytest.approx(choice.fraction, abs=3e-3)
    # the same formula as an integral on the pipeline's own grid: to 1e-4
    f = np.linspace(targets.band[0], targets.band[1], BAND_POINTS)
    e = eff(f)
    x = len(targets.patches) / (2 * np.pi * cfg.plate.modal_overlap(f))
    trap = np.trapezoid(10 * np.log10(np.maximum(1 + e * x, 1e-6)), f) / np.trapezoid(10 * np.log10(1 + x), f)
    assert r.headline_fraction == pytest.approx(trap, abs=1e-4)
    g = bands.band_averages(cfg.plate, len(targets.patches), e, targets.band, f=f)
    assert g.headline_fraction == pytest.approx(trap, abs=1e-4)
    # benchmark numbers (docs/averaging.md): 71.1 % linear, 56.5 % log (printed Eq. 6)
    assert r.headline_fraction == pytest.approx(0.711, abs=2e-3)
    assert r.fraction("log") == pytest.approx(0.565, abs=2e-3)
    assert r.fraction("log") < r.fraction("linear") - 0.1
    assert r.fraction("linear", "counted") == pytest.approx(r.headline_fraction, abs=5e-3)
    # the low bands, where Eq. (6) promises most, are where the shunt does least
    assert r.ratio["asymptotic"][0] < 0.3 and r.ratio["asymptotic"][-3] > 0.8
    # serialisable, and the table names the convention
    d = json.loads(json.dumps(r.to_dict()))
    assert d["headline"]["convention"] == "linear" and len(d["eq6_db"]["counted"]) == r.bands.size
    text = r.table()
    assert bands.HEADLINE_TEXT in text and "log-frequency mean" in text and "3150*" in text
    assert text.isascii()


def test_bad_inputs_name_the_parameter():
    with pytest.raises(ValueError, match="f_lo < f_hi"):
        bands.third_octave_bands(300.0, 200.0)
    with pytest.raises(ValueError, match="f_lo"):
        bands.third_octave_bands(-1.0, 200.0)
    with pytest.raises(ValueError, match="n_patches"):
        bands.band_averages(PLATE, 0, 1.0)
    with pytest.raises(ValueError, match="efficiency must be finite and <= 1"):
        bands.band_averages(PLATE, 6, 1.5)
    with pytest.raises(ValueError, match="needs its grid"):
        bands.band_averages(PLATE, 6, np.ones(10))
    f = np.linspace(300.0, 3000.0, 50)
    with pytest.raises(ValueError, match="within the grid"):
        bands.band_averages(PLATE, 6, np.ones(50), (195.0, 3000.0), f=f)
    with pytest.raises(ValueError, match="shape of f"):
        bands.band_averages(PLATE, 6, np.ones(49), (300.0, 3000.0), f=f)
    with pytest.raises(TypeError, match="Plate"):
        bands.band_averages("plate", 6, 1.0)
    with pytest.raises(ValueError, match="eta must be > 0"):
        bands.band_averages(Plate(1.2, 1.0, 1.5e-3, 70e9, 0.33, 2700.0, 0.0), 6, 1.0, (200.0, 3000.0))
