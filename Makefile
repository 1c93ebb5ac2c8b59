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
# auto: restore the runs shipped in results-of-record/ (the quick and paper profiles); false: rerun them.
FROM_RECORD ?= auto

.PHONY: venv lock reproduce smoke test test-slow test-cluster lint report bench clean

# The environment is pinned: requirements.lock (exported from uv.lock by `make lock`) holds the exact
# version and hashes of every package, and the venv is built from it, then the project is installed
# over it without dependencies; pyproject.toml keeps ranges for library users (`pip install .`).
# uv installs the same packages as pip in half the time (a minute of every CI run); pip does it
# when uv cannot be had. --compile-bytecode as pip does: this machine sets PYTHONDONTWRITEBYTECODE,
# so without .pyc files every process recompiles pandas, xarray, matplotlib... (2.4 s of imports
# became 9 s, and the smoke pipeline's ~100 processes 6 min slower).
UV_VERSION ?= 0.13.15
$(STAMP): pyproject.toml requirements.lock
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	( $(BIN)/python -m pip install --quiet --disable-pip-version-check uv==$(UV_VERSION) \
	  && $(BIN)/uv pip install --quiet --compile-bytecode --python $(BIN)/python --require-hashes -r requirements.lock \
	  && $(BIN)/uv pip install --quiet --compile-bytecode --python $(BIN)/python --no-deps -e . ) \
	|| ( $(BIN)/python -m pip install --quiet --require-hashes -r requirements.lock \
	  && $(BIN)/python -m pip install --quiet --no-deps -e . )
	touch $(STAMP)

# Re-resolve the pins after editing pyproject.toml's ranges (network): uv.lock, its pip-readable
# export requirements.lock, and the lock's hash in workflow/envs/lmcb.yaml (the conda environment).
lock: $(STAMP)
	$(BIN)/uv lock
	$(BIN)/uv export --frozen --extra test --extra slurm --no-emit-project --no-header --format requirements-txt \
	  --quiet -o requirements.lock
	sed -i "s/^# requirements.lock sha256: .*/# requirements.lock sha256: $$(sha256sum requirements.lock | cut -d' ' -f1)/" \
	  workflow/envs/lmcb.yaml

venv: $(STAMP)

# The main job: the paper's grid at the default (quick) profile of workflow/config.yaml.
reproduce: $(STAMP)
	$(BIN)/snakemake reproduce-all --cores $(CORES) --config from_record=$(FROM_RECORD)
	@echo "results/quick/: figures/ (Figs. 1-39), tables/rates.md, claims/claims.md, reports/*.html, profiles.nc;"
	@echo "results/kernels/ (Table A.1, Figs. A.40/A.41), results/verification/, results/lmcb.sqlite"

# The whole pipeline at the smoke profile (minutes; what tests/test_pipeline.py runs).
smoke: $(STAMP)
	$(BIN)/snakemake reproduce-all --cores $(CORES) --config profile=smoke

# Two workers with one numba thread each (two threads each oversubscribed the two cores and ran
# slower than one process); whole modules per worker, the smoke pipeline's first (tests/conftest.py).
# One thread needs no parallel build: LMCB_SERIAL_JIT=1 compiles ~40 % faster (engine/jitopts.py),
# in a cache of its own; tests/test_variants.py checks the parallel build against it.
test: $(STAMP)
	NUMBA_NUM_THREADS=1 LMCB_SERIAL_JIT=1 NUMBA_CACHE_DIR=$(CURDIR)/.numba_cache_serial \
	  $(BIN)/python -m pytest -q -n 2 --dist loadgroup --no-loadscope-reorder --durations=30

test-slow: $(STAMP)
	$(BIN)/python -m pytest -q -m slow || test $$? -eq 5  # exit 5: nothing selected

# The cluster path for real (tests/cluster/run.sh): a one-node SLURM on this machine (Debian's
# slurm-wlm and munge, apt-get installed when missing and root), three smoke cases through
# snakemake-executor-plugin-slurm with profiles/slurm, outputs and requested resources checked, the
# daemons stopped. ~3-5 min with the packages installed (+~3 min to install them). TIME_LIMIT=1 adds
# a case stopped by a 1-minute time limit and resumed by the next attempt.
test-cluster: $(STAMP)
	BIN=$(CURDIR)/$(BIN) bash tests/cluster/run.sh

# snakemake --lint (clean) and a dry run of the whole grid at every profile.
lint: $(STAMP)
	$(BIN)/snakemake --lint
	for p in smoke quick paper; do $(BIN)/snakemake -n reproduce-all --config profile=$$p --quiet all && echo "dry run, profile $$p: ok" || exit 1; done

# The results as one self-contained HTML page, after `make reproduce` (or `make smoke`: PROFILE=smoke).
PROFILE ?= quick
report: $(STAMP)
	$(BIN)/snakemake reproduce-all --config profile=$(PROFILE) --report results/report.html

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_step.py
	$(BIN)/python benchmarks/bench_effects.py
	$(BIN)/python benchmarks/bench_skin.py
	$(BIN)/python benchmarks/bench_scaling.py
	$(BIN)/python benchmarks/bench_pair_once.py

clean:
	rm -rf $(VENV) .numba_cache .numba_cache_serial results
