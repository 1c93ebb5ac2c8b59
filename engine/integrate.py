"""Time integration: kick-drift-kick leapfrog with a predicted velocity, and the time step.

One step of length dt (SPEC §3; the scheme of Phantom, Price et al. 2018, §2.3.1):

    v^1/2 = v^0 + dt/2 a^0,           eps^1/2 = eps^0 + dt/2 (deps/dt)^0   (kick)
    r^1   = r^0 + dt v^1/2                                                 (drift)
    v*    = v^1/2 + dt/2 a^0,          eps* likewise                        (predict)
    a^1   = a(r^1, v*, eps*)                                               (forces)
    v^1   = v^1/2 + dt/2 a^1,          eps^1 likewise                       (kick)

It is second order and, for velocity-independent forces, time reversible. The density of
continuity-density runs is advanced the same way but in logarithmic form,
rho <- rho exp(-dt/2 div v) with div v = -(1/rho) drho/dt (A.9), which keeps it positive
whatever the step: a Werf close pair separating can have |div v| dt >> 1, and a linear
update would then give a negative density.
"""
import math

import numpy as np
from numba import njit, prange

from lmcb.engine.jitopts import PRANGE


@njit(cache=True, **PRANGE)
def kick_drift_predict(pos, vel, vpred, acc, eint, epred, deint, rho, rhopred, divv, n, dt,
                       continuity, periodic, box_lo, box, xsph, xsph_eps, xsph_dv):
    """First kick, drift and prediction, in one pass over the particles.

    With XSPH the drift uses dr/dt = v + eps_x dv_xsph (A.18), dv_xsph from the last evaluation.
    """
    half = 0.5 * dt
    for i in prange(n):
        for d in range(3):
            vh = vel[i, d] + half * acc[i, d]
            vel[i, d] = vh
            vpred[i, d] = vh + half * acc[i, d]
            drift = vh + xsph_eps * xsph_dv[i, d] if xsph else vh
            x = pos[i, d] + dt * drift
            if periodic and box[d] > 0.0:
                x = box_lo[d] + (x - box_lo[d]) % box[d]
            pos[i, d] = x
        eh = eint[i] + half * deint[i]
        eint[i] = eh
        epred[i] = eh + half * deint[i]
        if continuity:
            growth = math.exp(-half * divv[i])
            rho[i] *= growth
            rhopred[i] = rho[i] * growth


@njit(cache=True, **PRANGE)
def final_kick(vel, acc, eint, deint, rho, divv, n, dt, continuity):
    """Second kick with the new derivatives."""
    half = 0.5 * dt
    for i in prange(n):
        kick_row(i, vel, acc, eint, deint, rho, divv, half, continuity)


@njit(cache=True, inline="always")
def kick_row(i, vel, acc, eint, deint, rho, divv, half, continuity):
    """One particle's half kick: v += half a, eps += half deps/dt (rho *= exp(-half div v))."""
    for d in range(3):
        vel[i, d] += half * acc[i, d]
    eint[i] += half * deint[i]
    if continuity:
        rho[i] *= math.exp(-half * divv[i])


@njit(cache=True, **PRANGE)
def final_kick_rotating(vel, acc, eint, deint, rho, divv, n, dt, continuity, omega):
    """Second kick in a frame rotating at Omega about z, the Coriolis term implicit.

    Solves v^1 = v^1/2 + dt/2 (a^1 - 2 Omega x v^1) exactly for v^1. With the explicit
    Coriolis term of the first kick (``lmcb.engine.physics.external.add_coriolis`` before
    ``kick_drift_predict``) this is the trapezoidal rule for the rotation, a Cayley
    transform that preserves |v| exactly: the Coriolis force does no work and the step
    stays time-reversible, so the Jacobi constant does not drift (tests/test_binary.py).
    """
    k = dt * omega
    inv = 1.0 / (1.0 + k * k)
    for i in prange(n):
        rotating_kick_row(i, vel, acc, eint, deint, rho, divv, 0.5 * dt, k, inv, continuity)


@njit(cache=True, inline="always")
def rotating_kick_row(i, vel, acc, eint, deint, rho, divv, half, k, inv, continuity):
    """One particle's closing half kick with the implicit Coriolis term, k = dt Omega, inv = 1/(1 + k^2)."""
    bx = vel[i, 0] + half * acc[i, 0]
    by = vel[i, 1] + half * acc[i, 1]
    vel[i, 0] = (bx + k * by) * inv
    vel[i, 1] = (by - k * bx) * inv
    vel[i, 2] += half * acc[i, 2]
    eint[i] += half * deint[i]
    if continuity:
        rho[i] *= math.exp(-half * divv[i])


@njit(cache=True, inline="always")
def _limits(i, h, vsig, acc, divv, eint, deint, vrate, c_cfl, c_force, c_visc):
    """Particle i's Courant and force steps (``timestep_limits``)."""
    dtc = c_cfl * h[i] / vsig[i] if vsig[i] > 0.0 else math.inf
    if divv[i] != 0.0:
        dtc = min(dtc, c_cfl / abs(divv[i]))
    if deint[i] < 0.0:
        dtc = min(dtc, -c_cfl * eint[i] / deint[i])
    if vrate.shape[0] > 0 and vrate[i] > 0.0:
        dtc = min(dtc, c_visc / vrate[i])  # viscous limit (SPEC §3, on the pairs' rate: velocity_gradient)
    a = math.sqrt(acc[i, 0] ** 2 + acc[i, 1] ** 2 + acc[i, 2] ** 2)
    return dtc, (c_force * math.sqrt(h[i] / a) if a > 0.0 else math.inf)


@njit(cache=True, **PRANGE)
def particle_timesteps(h, vsig, acc, divv, eint, deint, vrate, rows, c_cfl, c_force, c_visc, out):
    """out[a] = min(Courant, force) step of particle rows[a] (``timestep_limits``, one by one)."""
    for a in prange(rows.shape[0]):
        dtc, dtf = _limits(rows[a], h, vsig, acc, divv, eint, deint, vrate, c_cfl, c_force, c_visc)
        out[a] = min(dtc, dtf)


@njit(cache=True, **PRANGE)
def timestep_limits(h, vsig, acc, divv, eint, deint, vrate, n, c_cfl, c_force, c_visc, dtc, dtf):
    """Smallest Courant step C_cfl h_i / v_sig,i and force step C_f sqrt(h_i / |a_i|) (SPEC §3).

    ``h`` is the particles' time-step length (``hdt``: h, or a closer Werf neighbour's distance).
    The Courant step is also capped by C_cfl / |div v_i|, so that no density changes by more
    than a fraction C_cfl in one step: with Werf, a close pair's continuity rate can exceed
    v_sig / h by orders of magnitude. Likewise a cooling particle may lose at most a
    fraction C_cfl of eps per step (C_cfl eps / |deps/dt|), so that a linear update cannot
    step eps through zero in a violent expansion. A viscous particle's Courant step is also
    capped by C_v / vrate_i, the rate of its pairs' viscous terms (``velocity_gradient``).

    ``dtc`` and ``dtf`` are scratch rows (kept by the caller: the step allocates nothing).
    Returns (dt_courant, dt_force, index of the limiting particle of the smaller one).
    """
    for i in prange(n):
        dtc[i], dtf[i] = _limits(i, h, vsig, acc, divv, eint, deint, vrate, c_cfl, c_force, c_visc)
    ic = np.argmin(dtc[:n])
    jf = np.argmin(dtf[:n])
    if dtc[ic] <= dtf[jf]:
        return dtc[ic], dtf[jf], ic
    return dtc[ic], dtf[jf], jf
