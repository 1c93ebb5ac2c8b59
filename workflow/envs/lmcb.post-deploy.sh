#!/usr/bin/env bash
# Snakemake runs this once, in the new environment, from the workflow's working directory (the
# checkout) after creating workflow/envs/lmcb.yaml (--software-deployment-method conda): the exact
# versions of requirements.lock (hash-checked, the lock `make venv` installs), then the project itself,
# editable, so that the rules' `lmcb` is the checkout's code.
set -euo pipefail
test -f requirements.lock && test -f pyproject.toml || {
  echo "lmcb.post-deploy.sh: run snakemake from the lmcb checkout (requirements.lock, pyproject.toml)" >&2; exit 1; }
python -m pip install --quiet --require-hashes -r requirements.lock
python -m pip install --quiet --no-deps -e .
