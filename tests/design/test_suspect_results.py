"""Suspect results are flagged, not silent: a patch near a plate edge, a degenerate fit, rejected lines that
name their patch(es), the all-patches check that says what failed, and a low fraction of the Eq. (6) reduction.

Expected values are computed here independently of the code under test (the bending wavelength from D, rho
and h by hand; the patch footprint from the configuration's numbers)."""

import logging
import math
import tomllib
import warnings

import pytest

from shuntcircuit.config import benchmark_path, config_from_dict
from shuntcircuit.design.job import design
from shuntcircuit.design.remarks import fit_remarks, low_fraction_remark
from shuntcircuit.design.results import SuspectResultWarning


def _config(patches):
    data = tomllib.loads(benchmark_path().read_text())
    data["patches"] = patches
    return config_from_dict(data)


class _Lines(logging.Handler):
    def __init__(self):
        super().__init__(logging.INFO)
        self.lines = []

    def emit(self, record):
        self.lines.append(record.getMessage())


def _run(cfg):
    handler, logger = _Lines(), logging.getLogger("shuntcircuit.design")
    logger.addHandler(handler)
    level = logger.level
    logger.setLevel(logging.INFO)
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            res = design(cfg, spice=False, recommend=False)
    finally:
        logger.removeHandler(handler)
        logger.setLevel(level)
    return res, [w for w in caught if issubclass(w.category, SuspectResultWarning)], handler.lines


def _wavelength(plate_data, f):
    """Bending wavelength, m, by hand: k = (rho h w^2 / D)^(1/4), D = E h^3 / (12 (1 - nu^2))."""
    E, nu, rho, h = (plate_data[k] for k in ("E", "nu", "rho", "h"))
    D = E * h**3 / (12 * (1 - nu**2))
    w = 2 * math.pi * f
    return 2 * math.pi / (rho * h * w**2 / D) ** 0.25


@pytest.mark.slow
def test_patch_near_edge_warns_with_distance_in_mm_and_wavelengths():
    data = tomllib.loads(benchmark_path().read_text())
    a = data["patch_defaults"]["a"]
    x = 0.005 + a / 2  # footprint 5 mm from the edge x = 0
    res, caught, lines = _run(_config([{"name": "EDGE", "x": x, "y": 0.5}]))
    lam = _wavelength(data["plate"], res.fit_band[0])
    assert 0.005 < lam  # the case is one: 5 mm is well inside a wavelength at the band start
    assert len(caught) == 1
    text = str(caught[0].message)
    assert "EDGE" in text and "5.0 mm" in text
    assert f"{0.005 / lam:.2f} bending wavelengths" in text
    assert "infinite-plate target is poor" in text and "ensemble" in text
    (remark,) = [r for r in res.remarks if r.kind == "near an edge"]
    assert remark.text == text and remark.kind == "near an edge" and remark.value == pytest.approx(0.005 / lam)
    assert any(text in line for line in lines)  # printed through say() too


@pytest.mark.slow
def test_centred_patch_does_not_warn():
    data = tomllib.loads(benchmark_path().read_text())
    Lx, Ly = data["plate"]["Lx"], data["plate"]["Ly"]
    res, caught, _ = _run(_config([{"name": "MID", "x": Lx / 2, "y": Ly / 2}]))
    assert min(Lx, Ly) / 2 - data["patch_defaults"]["a"] / 2 > _wavelength(data["plate"], res.fit_band[0])
    assert caught == []
    assert not any(r.kind == "near an edge" for r in res.remarks)


def test_benchmark_undetermined_element_is_remarked(benchmark_design):
    fit = benchmark_design.patches[0].fit
    assert "Lo1" in fit.undetermined  # the benchmark's degenerate element
    value = fit.values["Lo1"]
    (first,) = [r for r in benchmark_design.remarks if r.kind == "degenerate fit"]
    # one remark per distinct fit: the identical patches grouped
    assert first.patches == tuple(p.name for p in benchmark_design.patches)
    assert f"Lo1 = {value:.3g} H" in first.detail


def test_fit_remarks_on_a_stub():
    class Stub:
        undetermined = ("Lo1", "Ro")
        tidied = ("Lo1",)
        values = {"Lo1": 1.6e13, "Ro": 50.0, "Co": 1e-9}

    class Clean:
        undetermined = ()
        tidied = ()
        values = {"Lo1": 1e-3}

    (r,) = fit_remarks(["P7", "P8"], [Stub(), Clean()])
    assert r.patches == ("P7",) and "Lo1 = 1.6e+13 H (tidied" in r.detail and "Ro = 50 ohm" in r.detail
    assert "Co" not in r.detail
    # identical degenerate fits (identical patches) give one remark naming them all
    (r,) = fit_remarks(["P1", "P2", "P3"], [Stub(), Stub(), Stub()])
    assert r.patches == ("P1", "P2", "P3") and r.text.startswith("P1-P3: degenerate")


def test_benchmark_rejected_entries_name_their_patches(benchmark_design):
    from shuntcircuit.design.results import REJECTION_CHECKS

    names = [p.name for p in benchmark_design.patches]
    assert benchmark_design.rejected
    span = f"{names[0]}-{names[-1]}"  # the six identical patches share one search
    for entry in benchmark_design.rejected:
        assert set(entry.patches) <= set(names) and entry.check in REJECTION_CHECKS, entry
    # the shared search's families: the series NC fails with ideal op-amps on the coupled plate
    series = [r for r in benchmark_design.rejected if r.design == "series NC + R"]
    assert [(r.who, r.check) for r in series] == [(span, "ideal op-amps")]


@pytest.mark.parametrize(
    ("fraction", "band", "f_mof2", "expect"),
    [
        (0.8, (195.0, 3000.0), 195.0, None),  # above half: nothing to say
        (0.5, (195.0, 3000.0), 195.0, None),  # exactly half: not below
        (0.15, (100.0, 400.0), 320.0, "top third"),  # (320 - 100) / 300 = 0.73
        (0.15, (100.0, 400.0), 500.0, "top third"),  # the whole band below MOF = 2
        (0.15, (195.0, 300.0), 195.0, "narrow"),  # 300 / 195 < 2
        (0.15, (195.0, 3000.0), 195.0, "below half of the Eq. (6) reduction"),
        (0.15, (100.0, 400.0), 290.0, "below half of the Eq. (6) reduction"),  # (290 - 100) / 300 = 0.63
    ],
)
def test_low_fraction_rule(fraction, band, f_mof2, expect):
    text = low_fraction_remark(fraction, band, f_mof2, "P1 design")
    if expect is None:
        assert text is None
        return
    assert text.startswith("P1 design reaches 15%, below half of the Eq. (6) reduction")
    assert expect in text
    if expect == "below half of the Eq. (6) reduction":  # no cause claimed when none applies
        assert "top third" not in text and "narrow" not in text


def test_benchmark_low_fraction_remark(benchmark_design):
    low = [r for r in benchmark_design.remarks if r.kind == "low fraction"]
    for p in benchmark_design.patches:
        choice = p.recommended or p.fitted
        named = [r for r in low if p.name in r.patches]
        assert bool(named) == (choice.fraction < 0.5), (p.name, choice.fraction, low)


def test_modal_failure_names_the_failing_drift_bound():
    from types import SimpleNamespace

    from shuntcircuit.design.verify import _modal_failure

    host = "modal plate, 6 patches, modes to 20000 Hz"
    lo_bad = SimpleNamespace(drift=0.05, margin=0.002, drift_range=(-0.0315, 0.08), status="stable", undecided=())
    text = _modal_failure(SimpleNamespace(**vars(lo_bad), host=host))
    assert host in text and "lower drift bound -3.15% does not reach -5.20%" in text and "upper" not in text
    none = SimpleNamespace(drift=0.05, margin=0.002, drift_range=None, status="unconfirmed", host=host)
    text = _modal_failure(SimpleNamespace(**vars(none), undecided=("op-amp ideal: winding not an integer",)))
    assert "unconfirmed" in text and "winding not an integer" in text


def test_a_candidate_that_was_not_built_is_named_once_with_its_reason(benchmark_design):
    from types import SimpleNamespace

    from shuntcircuit.design.candidates import _failed
    from shuntcircuit.design.results import Rejection
    from shuntcircuit.design.verify import _rejected_as_built

    host = benchmark_design.patches[0].report.host
    failed = _failed(host, "eq38 robust as built", "no Eq. (38) design is stable as built")
    lines = _rejected_as_built(benchmark_design.config, [SimpleNamespace(candidates=(failed,))], names=["P1"])
    assert lines == [Rejection(("P1",), "eq38 robust as built", "not built", "no Eq. (38) design is stable as built")]
