"""lmcb's SPH engine: the names scenes, analysis and users may import.

    from engine import Physics, Particles, Simulation, load_scene, run_scene

Everything else is internal to the engine's modules (docs/design.md).
"""
from engine.kernels import KERNELS, get_kernel
from engine.particles import Particles
from engine.run import run_scene
from engine.scene import SceneError, load_scene
from engine.scheme import Physics
from engine.simulation import Simulation
from engine.units import PAPER_UNITS, UnitSystem

__all__ = ["KERNELS", "get_kernel", "Particles", "Physics", "Simulation", "load_scene", "run_scene", "SceneError",
           "UnitSystem", "PAPER_UNITS"]
