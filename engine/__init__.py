"""lmcb's SPH engine: the names scenes, analysis and users may import.

    from lmcb.engine import Physics, Particles, Simulation, load_scene, run_scene

Everything else is internal to the engine's modules (docs/design.md). The names load on first
use (PEP 562), so a process that needs one small module (``lmcb.engine.atomic``, ``lmcb.engine.scene``)
does not import numba and the whole engine with it: the pipeline starts ~100 such processes.
"""
import importlib

if __name__ != "lmcb.engine":
    # The folder engine/ is the package lmcb.engine (pyproject.toml). Imported under a second name
    # (``import engine`` from the checkout's root), every module would exist twice, with two numba
    # caches and two copies of every registry: refused here rather than found out later.
    raise ImportError(f"the SPH engine is lmcb.engine; it cannot be imported as {__name__!r}")

_WHERE = {"KERNELS": "lmcb.engine.kernels", "get_kernel": "lmcb.engine.kernels", "Particles": "lmcb.engine.particles",
          "run_scene": "lmcb.engine.run", "SceneError": "lmcb.engine.scene", "load_scene": "lmcb.engine.scene",
          "Physics": "lmcb.engine.scheme", "Simulation": "lmcb.engine.simulation", "UnitSystem": "lmcb.engine.units",
          "PAPER_UNITS": "lmcb.engine.units"}

__all__ = list(_WHERE)


def __getattr__(name):
    if name not in _WHERE:
        raise AttributeError(f"module 'lmcb.engine' has no attribute {name!r}")
    return getattr(importlib.import_module(_WHERE[name]), name)


def __dir__():
    return sorted(list(globals()) + __all__)
