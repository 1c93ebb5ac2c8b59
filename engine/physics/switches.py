"""Per-particle AV switches: Balsara's shear limiter and Morris & Monaghan's alpha (paper App. B).

Both use the velocity divergence and curl of the previous force evaluation (lagged by one
step, as in codes that evaluate the switch before the force loop).
"""
import math

import numpy as np
from numba import njit, prange

from lmcb.engine.jitopts import PRANGE
from lmcb.engine.physics.terms import Dissipation, Evolved, Param, register


@njit(cache=True, **PRANGE)
def balsara_switch(divv, curlv, cs, h, n, f):
    """f_i = |div v| / (|div v| + |curl v| + 1e-4 c_i / h_i)  (B.6): 1 in compression, 0 in shear."""
    for i in prange(n):
        d = abs(divv[i])
        c = math.sqrt(curlv[i, 0] ** 2 + curlv[i, 1] ** 2 + curlv[i, 2] ** 2)
        f[i] = d / (d + c + 1e-4 * cs[i] / h[i])


@njit(cache=True, **PRANGE)
def mm_alpha_rate(rows, alpha, divv, cs, h, alpha0, c_decay, dalpha):
    """d alpha_i/dt = -(alpha_i - alpha0)/tau_i + max(-div v_i, 0), tau_i = h_i / (C c_i)  (B.7-B.9),
    for i in ``rows`` (the particles just evaluated)."""
    for a in prange(rows.shape[0]):
        i = rows[a]
        tau_inv = c_decay * cs[i] / h[i]
        dalpha[i] = -(alpha[i] - alpha0) * tau_inv + max(-divv[i], 0.0)


def _balsara_prepare(scheme, p, rho):
    balsara_switch(p.divv, p.curlv, p.cs, p.h, p.n, p.balsara)  # from the previous evaluation
    return p.cs, p.balsara


def _mm_check(scene):
    mm = scene["physics"]["av_mm"]
    if mm["alpha0"] > mm["alpha_max"]:
        return f"physics.av_mm.alpha0: {mm['alpha0']!r} exceeds physics.av_mm.alpha_max ({mm['alpha_max']!r})"
    return None


def _mm_rate(scheme, p):
    ph = scheme.physics
    mm_alpha_rate(scheme.rows, p.alphapred, p.divv, p.cs, p.h, ph.mm_alpha0, ph.mm_c, p.dalpha)


register(Dissipation(
    "av_balsara", "AV_SCALED", "with Balsara's switch (B.5-B.6)",
    fields={"balsara": (np.float64, 1, "Balsara switch f_i (av_balsara only)")},
    curl=True, block_steps=True, prepare=_balsara_prepare))
register(Dissipation(
    "av_mm", "AV_ALPHA", "with Morris-Monaghan alpha (B.7-B.9)",
    block="av_mm", block_description="Morris-Monaghan switch (B.7-B.9).",
    params=(Param("mm_alpha0", "alpha0", 0.1, {"type": "number", "minimum": 0.0, "description": "Floor alpha0."}),
            Param("mm_alpha_max", "alpha_max", 1.0, {"type": "number", "exclusiveMinimum": 0.0,
                                                     "description": "Cap alpha_max."}),
            Param("mm_c", "c", 0.2, {"type": "number", "exclusiveMinimum": 0.0,
                                     "description": "Decay constant C of tau = h / (C c)."})),
    fields={"alpha": (np.float64, 1, "Morris-Monaghan AV coefficient alpha_i (av_mm only)"),
            "alphapred": (np.float64, 1, "predicted alpha_i used by the force evaluation (av_mm only)"),
            "dalpha": (np.float64, 1, "d alpha_i / dt (av_mm only) [1/t0]")},
    initial={"alpha": 1.0, "alphapred": 1.0},
    check=_mm_check,
    prepare=lambda scheme, p, rho: (p.cs, p.alphapred),
    rate=_mm_rate,
    evolved=Evolved("alpha", "alphapred", "dalpha", "mm_alpha_max"),
    block_steps=True,
    snapshot={"Alpha": "alpha"}))
