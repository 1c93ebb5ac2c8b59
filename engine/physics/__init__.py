"""Physics terms as small numba functions: one module per concept, called by the pair loops.

The dissipation modules register their terms (``lmcb.engine.physics.terms``) when imported; the
order of these imports is the order of the scene's ``physics.dissipation`` values.
"""
from lmcb.engine.physics import dissipation  # noqa: F401  (none, av, monaghan97)
from lmcb.engine.physics import switches  # noqa: F401  (av_balsara, av_mm)
from lmcb.engine.physics import eos_damping  # noqa: F401  (eos_damping)
