# The one software environment of every rule (snakemake --software-deployment-method conda).
# Conda gives the interpreter; the packages are the exact, hash-checked versions of requirements.lock
# (exported from uv.lock by `make lock`), installed with the project by lmcb.post-deploy.sh, so that
# the conda environment and `make venv`'s .venv hold the same versions.
# requirements.lock sha256: 15d15eff3ea029b248b1fa453b1a0a23f70af26016d9e46c363996bf407332f2
# (`make lock` rewrites this line, so that Snakemake, which keys an environment by this file's
# content, builds a new environment when the lock changes; tests/test_environment.py checks it.)
channels:
  - conda-forge
  - nodefaults
dependencies:
  - python=3.11
  - pip
