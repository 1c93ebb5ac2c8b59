"""Per-particle AV switches: Balsara's shear limiter and Morris & Monaghan's alpha (paper App. B).

Both use the velocity divergence and curl of the previous force evaluation (lagged by one
step, as in codes that evaluate the switch before the force loop).
"""
import math

from numba import njit, prange

from lmcb.engine.jitopts import PRANGE


@njit(cache=True, **PRANGE)
def balsara_switch(divv, curlv, cs, h, n, f):
    """f_i = |div v| / (|div v| + |curl v| + 1e-4 c_i / h_i)  (B.6): 1 in compression, 0 in shear."""
    for i in prange(n):
        d = abs(divv[i])
        c = math.sqrt(curlv[i, 0] ** 2 + curlv[i, 1] ** 2 + curlv[i, 2] ** 2)
        f[i] = d / (d + c + 1e-4 * cs[i] / h[i])


@njit(cache=True, **PRANGE)
def mm_alpha_rate(alpha, divv, cs, h, n, alpha0, c_decay, dalpha):
    """d alpha_i/dt = -(alpha_i - alpha0)/tau_i + max(-div v_i, 0), tau_i = h_i / (C c_i)  (B.7-B.9)."""
    for i in prange(n):
        tau_inv = c_decay * cs[i] / h[i]
        dalpha[i] = -(alpha[i] - alpha0) * tau_inv + max(-divv[i], 0.0)


@njit(cache=True, **PRANGE)
def kick_predict_alpha(alpha, alphapred, dalpha, n, half, alpha_max):
    """First half kick of alpha and its full-step prediction (as for eps), within [0, alpha_max].

    The rate depends on alpha itself, so the force evaluation must see the predicted value,
    as it sees the predicted eps: a half-step value there makes the decay first order.
    """
    for i in prange(n):
        a = min(max(alpha[i] + half * dalpha[i], 0.0), alpha_max)
        alpha[i] = a
        alphapred[i] = min(max(a + half * dalpha[i], 0.0), alpha_max)


@njit(cache=True, **PRANGE)
def advance_alpha(alpha, dalpha, n, half, alpha_max):
    """Second half kick of alpha, kept within [0, alpha_max] (SPEC §4)."""
    for i in prange(n):
        alpha[i] = min(max(alpha[i] + half * dalpha[i], 0.0), alpha_max)
