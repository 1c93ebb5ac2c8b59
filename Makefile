# Two entry points (README): `make reproduce` runs the main job, `make test` the tests.
# Each creates and fills .venv itself when it is missing or older than pyproject.toml.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
export NUMBA_CACHE_DIR ?= $(CURDIR)/.numba_cache
# Snakemake rules call `lmcb`, so the venv's bin goes first on PATH.
export PATH := $(CURDIR)/$(BIN):$(PATH)
CORES ?= 2

.PHONY: venv reproduce test test-slow bench clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

venv: $(STAMP)

reproduce: $(STAMP)
	$(BIN)/snakemake reproduce_all --cores $(CORES)
	@echo "figures and tables: results/kernels/ (Table A.1, Figs. A.40/A.41), results/verification/ (Sod, Sedov, summary.md)"

test: $(STAMP)
	$(BIN)/python -m pytest -q

test-slow: $(STAMP)
	$(BIN)/python -m pytest -q -m slow || test $$? -eq 5  # exit 5: no test is marked slow yet

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_step.py
	$(BIN)/python benchmarks/bench_effects.py

clean:
	rm -rf $(VENV) .numba_cache results
