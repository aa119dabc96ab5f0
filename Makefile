# Two entry points for a fresh Debian machine: `make demo` and `make test` (the whole suite).
# `make test-fast` is the edit loop: lint and every test not marked slow (no benchmark design job), ~20 s.
# Each installs what is missing (ngspice from Debian, a .venv with the package and its dev extras);
# re-running them is fast once everything is in place.
PYTHON ?= python3
VENV   ?= .venv
BIN     = $(VENV)/bin
STAMP   = $(VENV)/.shuntcircuit-installed

.PHONY: demo test test-fast lint bench deps sysdeps netlists clean

deps: sysdeps $(STAMP)

sysdeps:
	@bash scripts/ensure-ngspice.sh

$(STAMP): pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	@touch $(STAMP)

demo: deps
	$(BIN)/shuntcircuit design --out build/demo

test: deps
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 $(BIN)/python -m pytest -n 2 --dist loadgroup --durations=15

# tests marked slow (more than about a second, or the benchmark design job: tests/conftest.py) are left out;
# one process: two xdist workers each collect every module (~5 s of imports), which costs more than it saves here
test-fast: deps
	$(BIN)/ruff check .
	OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 $(BIN)/python -m pytest -m "not slow" -q --durations=5

lint: deps
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

bench: deps
	@for b in benchmarks/bench_*.py; do echo "== $$b"; $(BIN)/python $$b || exit 1; done

netlists: deps
	$(BIN)/python examples/paper_table1.py --write-netlists

clean:
	rm -rf build .pytest_cache .ruff_cache
