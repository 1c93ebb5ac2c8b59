"""div v for the damped EoS of the same evaluation."""

import math

from numba import njit, prange

from lmcb.engine.jitopts import FASTMATH, PARALLEL

from .config import CONSTANT_H, DIM, KERNEL_MEAN, KERNEL_NORM, PAIR_KERNEL, REFINE, REFINE_CONSERVATIVE, kernel_df, kernel_f
from .pair import _inverse_box, _kernel_mean, _self_weight, _separation


@njit(parallel=PARALLEL, cache=True, fastmath=FASTMATH, error_model="numpy")
def velocity_divergence(pos, vel, mass, h, rho, shep, nbr, nnb, rows, box, qmin, divv):
    """div v of every particle, as ``forces`` computes it, for the damped EoS of the same evaluation.

    -(1/rho_i) sum_j m_j v_ij . grad_i W_ij, or with REFINE -D_i / S_i (A.37, S_i with its j = i
    term; with REFINE_CONSERVATIVE the S_i of ``shep``, as the force loop's). B.41's p* is a function of the current compression: with the div v of the previous
    evaluation (a one-step lag) the stiff excess (up to (1 + K|x|)^2 ~ 1e6 p at K = 2e3) answered
    each step's compression in the next one, when the pair had already rebounded, and the
    alternation grew (binary, quick profile, t = 15.024: x alternating in sign with growing
    amplitude, eps from 3.7 to 5e11 in 14 steps).
    """
    bx, by, bz = box[0], box[1], box[2]
    ibx, iby, ibz = _inverse_box(box)
    for a in prange(rows.shape[0]):
        i = rows[a]
        xi, yi, zi = pos[i, 0], pos[i, 1], pos[i, 2]
        vxi, vyi, vzi = vel[i, 0], vel[i, 1], vel[i, 2]
        hi = h[i]
        rhoi = rho[i]
        dv = 0.0
        dvol = 0.0
        ssum = _self_weight(mass[i], rhoi, hi) if REFINE else 0.0  # S_i with its j = i term (A.37)
        for k in range(nnb[i]):
            j = nbr[i, k]
            dx, dy, dz = _separation(xi, yi, zi, j, pos, bx, by, bz, ibx, iby, ibz)
            r = math.sqrt(dx * dx + dy * dy + dz * dz)
            if PAIR_KERNEL == KERNEL_MEAN:
                dwdr_r, wij = _kernel_mean(r, hi, h[j], qmin)
            else:
                hinv = 1.0 / hi if CONSTANT_H else 2.0 / (hi + h[j])
                q = max(r * hinv, qmin)
                dwdr_r = KERNEL_NORM * kernel_df(q) * hinv ** (DIM + 1) / max(r, 1e-300)
            vr = (vxi - vel[j, 0]) * dx + (vyi - vel[j, 1]) * dy + (vzi - vel[j, 2]) * dz
            if REFINE:
                vj = mass[j] / rho[j]
                if not REFINE_CONSERVATIVE:  # (its S_i came before, in ``shep``)
                    if PAIR_KERNEL == KERNEL_MEAN:
                        ssum += vj * wij
                    else:
                        ssum += vj * KERNEL_NORM * kernel_f(q) * hinv**DIM
                dvol += vj * vr * dwdr_r
            else:
                dv += mass[j] * vr * dwdr_r
        if REFINE:
            divv[i] = -dvol / (shep[i] if REFINE_CONSERVATIVE else max(ssum, 1e-300))
        else:
            divv[i] = -dv / rhoi
