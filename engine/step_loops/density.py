"""Density loops: summation (A.8, A.37) and the grad-h density with its h-derivative (C.11-C.12)."""

import math

from numba import njit, prange

from lmcb.engine.jitopts import FASTMATH, PARALLEL

from .config import CONSTANT_H, DIM, KERNEL_MEAN, KERNEL_NORM, PAIR_KERNEL, SELF_TERM, SHEPARD, kernel_df, kernel_f
from .pair import _inverse_box, _separation


@njit(parallel=PARALLEL, cache=True, fastmath=FASTMATH, error_model="numpy")
def density_summation(pos, mass, h, nbr, nnb, rows, box, qmin, rho_old, rho):
    """Density by summation, rho_i = sum_j m_j W(r_ij, h_ij) (A.8), self term included
    when the kernel has a finite one (SPEC §2).

    With SHEPARD (refinements, or Werf's summation option) the sum is normalised by
    sum_j (m_j / rho_j) W_ij (A.37) with the previous densities ``rho_old`` (a separate
    array: every i reads its neighbours' old values while others are being written). It is
    exact for a uniform density and, for Werf, free of the missing self term (SPEC §2).

    With PAIR_KERNEL == KERNEL_MEAN, W_ij = (W(r_ij, h_i) + W(r_ij, h_j))/2 (C.8); the self term
    is W(0, h_i) either way.
    """
    bx, by, bz = box[0], box[1], box[2]
    ibx, iby, ibz = _inverse_box(box)
    for a in prange(rows.shape[0]):
        i = rows[a]
        xi, yi, zi = pos[i, 0], pos[i, 1], pos[i, 2]
        hi = h[i]
        acc = 0.0
        norm = 0.0
        if SELF_TERM:
            w0 = kernel_f(0.0) / hi**DIM
            acc = mass[i] * w0
            if SHEPARD:
                norm = mass[i] / rho_old[i] * w0
        for k in range(nnb[i]):
            j = nbr[i, k]
            dx, dy, dz = _separation(xi, yi, zi, j, pos, bx, by, bz, ibx, iby, ibz)
            r = math.sqrt(dx * dx + dy * dy + dz * dz)
            if PAIR_KERNEL == KERNEL_MEAN:
                hinv_i = 1.0 / hi
                hinv_j = 1.0 / h[j]
                w = 0.5 * (kernel_f(max(r * hinv_i, qmin)) * hinv_i**DIM
                           + kernel_f(max(r * hinv_j, qmin)) * hinv_j**DIM)
            else:
                if CONSTANT_H:
                    hinv = 1.0 / hi
                else:
                    hinv = 2.0 / (hi + h[j])
                q = max(r * hinv, qmin)
                w = kernel_f(q) * hinv**DIM
            acc += mass[j] * w
            if SHEPARD:
                norm += mass[j] / rho_old[j] * w
        if SHEPARD:
            rho[i] = acc / norm if norm > 0.0 else rho_old[i]
        else:
            rho[i] = KERNEL_NORM * acc


@njit(parallel=PARALLEL, cache=True, fastmath=FASTMATH, error_model="numpy")
def gradh_density(pos, mass, h, nbr, nnb, rows, box, rho, drhodh):
    """Density with each particle's own h and its h-derivative, for the grad-h form (C.11-C.12).

        rho_i = sum_j m_j W(r_ij, h_i)                                       (A.8 with h_i)
        d rho_i / d h_i = sum_j m_j dW(r_ij, h_i)/dh_i                       (C.12)
        dW(r, h)/dh = -(C_d / h^(d+1)) (d F(q) + q F'(q)),   W = C_d F(q) / h^d, q = r/h,

    self term included (j = i: q = 0). The h of each particle is the root of
    h_i = eta (m_i / rho_i(h_i))^(1/d) (``lmcb.engine.physics.smoothing.gradh_newton_step``); the
    neighbour list must hold every j within support * h_i (the PAIR_H_MAX neighbour variant).
    Compact kernels only (q_min plays no part: there is no divergence to floor).
    """
    bx, by, bz = box[0], box[1], box[2]
    ibx, iby, ibz = _inverse_box(box)
    f0 = kernel_f(0.0)
    for a in prange(rows.shape[0]):
        i = rows[a]
        xi, yi, zi = pos[i, 0], pos[i, 1], pos[i, 2]
        hinv = 1.0 / h[i]
        acc = mass[i] * f0
        dacc = -DIM * mass[i] * f0
        for k in range(nnb[i]):
            j = nbr[i, k]
            dx, dy, dz = _separation(xi, yi, zi, j, pos, bx, by, bz, ibx, iby, ibz)
            q = math.sqrt(dx * dx + dy * dy + dz * dz) * hinv
            fq = kernel_f(q)
            acc += mass[j] * fq
            dacc -= mass[j] * (DIM * fq + q * kernel_df(q))
        rho[i] = KERNEL_NORM * acc * hinv**DIM
        drhodh[i] = KERNEL_NORM * dacc * hinv ** (DIM + 1)
