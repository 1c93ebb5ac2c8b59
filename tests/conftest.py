"""Shared test set-up: a project-local numba cache and the non-interactive matplotlib backend."""
import os
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
os.environ.setdefault("NUMBA_CACHE_DIR", str(ROOT / ".numba_cache"))
os.environ.setdefault("MPLBACKEND", "Agg")
SCENES = ROOT / "experiments" / "scenes"
#: What a fixture of this session produced that another test module may reuse instead of
#: computing it again (name -> path): the smoke pipeline's results (tests/test_pipeline.py),
#: whose stability suite tests/test_stability.py then judges instead of running its own.
SESSION_OUTPUTS = {}


def make_particles(physics, pos, vel=None, h=0.05, rho=1.0, eint=1.0, mass=None):
    """Particles at ``pos`` carrying ``physics``'s per-particle fields, predictors set (a first
    evaluation without a step); mass ``rho / n`` unless given."""
    import numpy as np

    from engine.particles import Particles

    n = pos.shape[0]
    p = Particles(n, effects=physics.effects())
    p.add(pos, np.zeros((n, 3)) if vel is None else vel, (rho / n) if mass is None else mass, h, rho, eint)
    p.vpred[:n] = p.vel[:n]
    p.epred[:n] = p.eint[:n]
    return p
