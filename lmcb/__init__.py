"""lmcb: SPH accretion discs in semi-detached low-mass close binaries (Lanzafame 2024).

One import name, four layers; each imports only the layers below it (tests/test_layers.py):

    lmcb.cli        the ``lmcb`` command line (argparse adapters, nothing else)
    lmcb.analysis   reductions, figures, tables, claims, the results database (folder analysis/)
    lmcb.engine     the numba SPH engine: scenes, physics, runs, snapshots (folder engine/)

``lmcb.engine`` and ``lmcb.analysis`` are the folders ``engine/`` and ``analysis/`` of the
checkout, mapped to these names by ``pyproject.toml``; they are importable under these names only.
"""
