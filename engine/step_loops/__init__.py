"""The pair loops of one SPH step, written once and specialised per scene at compile time.

This file is a template: ``lmcb.engine.variants`` copies it into a module of its own for each
combination of effects a scene asks for, replacing only the block between the
``variant-header`` markers with that scene's constants. numba freezes module globals as
compile-time constants, so ``if DISSIPATION == AV:`` is decided by the compiler and an
effect that is off leaves no code behind; each generated module is an ordinary file, so
``cache=True`` works across processes (closures and function arguments do not cache,
docs/design.md). The header below is the default variant (3D cubic, summation density,
``av``) and keeps this file importable and testable as it stands.

Every pair loop runs over the particles ``rows`` (int64 indices) and writes only their rows:
all of them for the global step, those whose step ends for block steps (``lmcb.engine.blocksteps``),
whose other particles keep what their last evaluation wrote.

Sign conventions (SPEC §3): r_ij = r_i - r_j, v_ij = v_i - v_j,
grad_i W_ij = (dW/dr)(r_ij, h_ij) r_ij / r_ij, h_ij = (h_i + h_j)/2 (C.7).

Two ASPH options change the pair kernel (``lmcb.engine.physics.smoothing``, docs/physics.md):
PAIR_KERNEL == KERNEL_MEAN averages the kernels instead of the h's (C.8),
W_ij = (W(r_ij, h_i) + W(r_ij, h_j))/2 and likewise grad W; GRAD_H is the conservative
grad-h form (C.11-C.13), whose reversible terms use each particle's own kernel W(r_ij, h_i)
and whose density is ``gradh_density``. Both need the neighbour variant that pairs within
support * max(h_i, h_j) (``lmcb.engine.neighbours``); a kernel is zero beyond its support, so the
extra pairs contribute nothing to a C.7 term.

References
----------
Lanzafame (2024), Eqs. A.8-A.10, B.1-B.4; SPEC §3-4.
"""

from .config import *  # noqa: F401,F403  (the variant's constants: DISSIPATION, REFINE, ...)
from .density import density_summation, gradh_density  # noqa: F401
from .divergence import velocity_divergence  # noqa: F401
from .forces import forces  # noqa: F401
from .forces_once import ONCE_FIELDS, ONCE_SLICES, ONCE_SUPPORTED, forces_once  # noqa: F401
from .shepard import shepard_sums  # noqa: F401
from .viscosity import mixing_length_gradients, turbulent_viscosity, velocity_gradient  # noqa: F401
