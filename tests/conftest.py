"""Shared test configuration, for every stage folder below (tests/mechanics, ..., tests/cli).

ngspice is a hard requirement of the test suite (``make test`` installs it); tests that need it carry
``@pytest.mark.ngspice`` for selection (``-m 'not ngspice'``), not for silent skipping.
"""

import logging
import os

import matplotlib

matplotlib.use("Agg")
os.environ.setdefault("MPLBACKEND", "Agg")


class _DropUnsupportedNgspice(logging.Filter):
    def filter(self, record):  # PySpice logs this on every start with ngspice 39; harmless
        return "Unsupported Ngspice version" not in record.getMessage()


for _name in ("PySpice", "PySpice.Spice.NgSpice.Shared"):
    logging.getLogger(_name).addFilter(_DropUnsupportedNgspice())

# property tests draw reproducibly too (the brief: every random draw is seeded); HYPOTHESIS_PROFILE=explore
# lifts it for a local bug hunt
from hypothesis import settings  # noqa: E402

settings.register_profile("seeded", derandomize=True, deadline=None)
settings.register_profile("explore", deadline=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "seeded"))


# ---------------------------------------------------------------------------------------------------------
# the expensive work, once per test session: the benchmark design job (search, netlists, ngspice)
import pytest  # noqa: E402


@pytest.fixture(scope="session")
def benchmark_design(tmp_path_factory):
    """The whole chain on the built-in benchmark with the stable-design search, netlists and ngspice
    (what ``make demo`` runs), computed once and shared by every test that needs it. Treat as read-only."""
    from shuntcircuit.config import benchmark_config
    from shuntcircuit.design.job import design

    out = tmp_path_factory.mktemp("benchmark-design")
    return design(benchmark_config(), netlist_dir=out)


@pytest.fixture(scope="session")
def benchmark_compensation(benchmark_design, tmp_path_factory):
    """The benchmark job's drift compensation (``shuntcircuit compensate``: the scheduled trim states), on the
    job's own targets and recommendation. Treat as read-only."""
    from shuntcircuit.design.job import compensate

    return compensate(benchmark_design, netlist_dir=tmp_path_factory.mktemp("benchmark-compensation"))


@pytest.fixture(scope="session")
def benchmark_figures(benchmark_design, tmp_path_factory):
    """The benchmark job's figures without the Monte Carlo ensemble (``write_figures(..., ensemble=False)``),
    drawn once for the tests that read them: file name -> path. Treat as read-only (copy a file to change it)."""
    from shuntcircuit.design.report import write_figures

    return write_figures(benchmark_design, tmp_path_factory.mktemp("benchmark-figures"), ensemble=False)


def pytest_collection_modifyitems(config, items):
    # under pytest-xdist (`make test` runs two workers), every test that needs the benchmark design runs on
    # one worker, so the search is computed once per session there too; and it is slow by definition (the
    # search alone takes minutes), so `make test-fast` (`-m "not slow"`) leaves it out
    for item in items:
        if {"benchmark_design", "benchmark_compensation", "benchmark_figures"} & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.xdist_group("benchmark-design"))
            item.add_marker(pytest.mark.slow)
