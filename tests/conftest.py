"""Shared test set-up: a project-local numba cache and the non-interactive matplotlib backend."""
import os
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
# A serial build (LMCB_SERIAL_JIT=1, ``make test``) must not share the runs' cache: numba's does not key on it.
os.environ.setdefault("NUMBA_CACHE_DIR", str(ROOT / (".numba_cache_serial" if os.environ.get("LMCB_SERIAL_JIT") == "1"
                                                     else ".numba_cache")))
os.environ.setdefault("MPLBACKEND", "Agg")
EXPERIMENTS = ROOT / "experiments"
SCENES = EXPERIMENTS / "scenes"
GRID_FILE = EXPERIMENTS / "grid.yaml"
#: What a fixture of this session produced that another test module may reuse instead of
#: computing it again (name -> path): the smoke pipeline's results (tests/test_pipeline.py),
#: whose stability suite tests/test_stability.py then judges instead of running its own.
SESSION_OUTPUTS = {}


def make_particles(physics, pos, vel=None, h=0.05, rho=1.0, eint=1.0, mass=None):
    """Particles at ``pos`` carrying ``physics``'s per-particle fields, predictors set (a first
    evaluation without a step); mass ``rho / n`` unless given."""
    import numpy as np

    from lmcb.engine.particles import Particles

    n = pos.shape[0]
    p = Particles(n, effects=physics.effects())
    p.add(pos, np.zeros((n, 3)) if vel is None else vel, (rho / n) if mass is None else mass, h, rho, eint)
    p.vpred[:n] = p.vel[:n]
    p.epred[:n] = p.eint[:n]
    return p


#: Modules whose tests must share one pytest-xdist worker (``make test`` runs two): the stability
#: suite judges the smoke pipeline's run through SESSION_OUTPUTS, which lives in one process.
SHARED_WORKER = {"test_pipeline": "pipeline", "test_stability": "pipeline", "test_cf": "pipeline", "test_report": "pipeline"}


def pytest_collection_modifyitems(config, items):
    """Under xdist (``--dist loadgroup``) each module is one group, so that a module's fixtures run
    once, and the pipeline's group (the longest, ~11 min) comes first, so that it does not start
    last and leave the other worker idle at the end. Without xdist nothing changes."""
    import pytest

    if not (hasattr(config, "workerinput") or config.getoption("numprocesses", default=None)):
        return
    for item in items:
        module = item.module.__name__.rsplit(".", 1)[-1]
        item.add_marker(pytest.mark.xdist_group(SHARED_WORKER.get(module, module)))
    # The pipeline's module first of its group: the others read its results (SESSION_OUTPUTS).
    items.sort(key=lambda item: (item.module.__name__.rsplit(".", 1)[-1] not in SHARED_WORKER,
                                 item.module.__name__.rsplit(".", 1)[-1] != "test_pipeline"))
