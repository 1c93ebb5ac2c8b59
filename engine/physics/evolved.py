"""Kicks and predictions of a term's evolved per-particle state (``terms.Evolved``: av_mm's alpha).

The state y is integrated like the specific energy, kick-drift-kick with the rate of the last
evaluation, and kept within [0, cap] after every kick (SPEC §4: alpha in [0, alpha_max]). The
rate depends on y itself (B.7), so the evaluation reads the prediction y* at its own time, as it
reads eps*: a half-step value there would make the decay first order.

The global step (``lmcb.engine.simulation``) kicks every particle by the same half step; block
steps (``lmcb.engine.blocksteps``) kick each particle by half its own step and predict everyone's
y* at every tick, y* = y^1/2 + (t - t_mid) dy/dt, as they predict v* and eps*.
"""
from numba import njit, prange

from lmcb.engine.jitopts import PRANGE


@njit(cache=True, inline="always")
def _bounded(y, cap):
    return min(max(y, 0.0), cap)


@njit(cache=True, **PRANGE)
def kick_predict(value, pred, rate, n, half, cap):
    """First half kick of every particle and the prediction at the step's end (global step)."""
    for i in prange(n):
        y = _bounded(value[i] + half * rate[i], cap)
        value[i] = y
        pred[i] = _bounded(y + half * rate[i], cap)


@njit(cache=True, **PRANGE)
def kick(value, rate, n, half, cap):
    """Second half kick of every particle (global step)."""
    for i in prange(n):
        value[i] = _bounded(value[i] + half * rate[i], cap)


@njit(cache=True, **PRANGE)
def kick_rows(idx, tick_start, tick_end, delta, value, rate, cap):
    """Half kick of the particles ``idx``, each by half its own step (block steps)."""
    for a in prange(idx.shape[0]):
        i = idx[a]
        value[i] = _bounded(value[i] + 0.5 * (tick_end[i] - tick_start[i]) * delta * rate[i], cap)


@njit(cache=True, **PRANGE)
def predict_at_tick(value, pred, rate, tick_start, tick_end, n, tick, delta, cap):
    """y* of every particle at ``tick``, about the middle of its own step (block steps)."""
    for i in prange(n):
        pred[i] = _bounded(value[i] + (tick - 0.5 * (tick_start[i] + tick_end[i])) * delta * rate[i], cap)
