"""lmcb's SPH engine: the names scenes, analysis and users may import.

    from engine import Physics, Particles, Simulation, load_scene, run_scene

Everything else is internal to the engine's modules (docs/design.md). The names load on first
use (PEP 562), so a process that needs one small module (``engine.atomic``, ``engine.scene``)
does not import numba and the whole engine with it: the pipeline starts ~100 such processes.
"""
import importlib

_WHERE = {"KERNELS": "engine.kernels", "get_kernel": "engine.kernels", "Particles": "engine.particles",
          "run_scene": "engine.run", "SceneError": "engine.scene", "load_scene": "engine.scene",
          "Physics": "engine.scheme", "Simulation": "engine.simulation", "UnitSystem": "engine.units",
          "PAPER_UNITS": "engine.units"}

__all__ = list(_WHERE)


def __getattr__(name):
    if name not in _WHERE:
        raise AttributeError(f"module 'engine' has no attribute {name!r}")
    return getattr(importlib.import_module(_WHERE[name]), name)


def __dir__():
    return sorted(list(globals()) + __all__)
