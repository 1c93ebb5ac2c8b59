"""Inline pair helpers the loops share: minimum image, pair geometry, kernel values, dissipation, signal speeds."""

import math

import numpy as np
from numba import njit

from lmcb.engine.jitopts import FASTMATH
from lmcb.engine.kernels import erf_self_weight
from lmcb.engine.physics.dissipation import av_eta, m97_pi, m97_signal

from .config import (AV, AV_ALPHA, AV_SCALED, CONSTANT_H, DIM, DISSIPATION, EOS_APPROACH, EOS_DAMPING, KERNEL_MEAN,
                     KERNEL_NORM, MONAGHAN97, NEEDS_W, OWN_H, PAIR_KERNEL, PERIODIC, SELF_TERM, kernel_df, kernel_f)


@njit(cache=True, fastmath=FASTMATH, error_model="numpy", inline="always")
def _wrap(d, box, inv_box):
    """Minimum-image separation along one axis (compiled away when not periodic)."""
    if PERIODIC:
        return d - box * math.floor(d * inv_box + 0.5)
    return d


@njit(cache=True, inline="always")
def _inverse_box(box):
    """1/L per axis, 0 for an axis without period (so the wrap leaves it alone)."""
    return (1.0 / box[0] if box[0] > 0.0 else 0.0, 1.0 / box[1] if box[1] > 0.0 else 0.0,
            1.0 / box[2] if box[2] > 0.0 else 0.0)


@njit(cache=True, fastmath=FASTMATH, error_model="numpy", inline="always")
def _kernel_mean(r, hi, hj, qmin):
    """C.8: ((dW/dr)/r, W) of W_ij = (W(r, h_i) + W(r, h_j))/2, off the hot loops' spelled-out path."""
    ai = 1.0 / hi
    aj = 1.0 / hj
    qi = max(r * ai, qmin)
    qj = max(r * aj, qmin)
    dw = 0.5 * KERNEL_NORM * (kernel_df(qi) * ai ** (DIM + 1) + kernel_df(qj) * aj ** (DIM + 1)) / max(r, 1e-300)
    w = 0.5 * KERNEL_NORM * (kernel_f(qi) * ai**DIM + kernel_f(qj) * aj**DIM)
    return dw, w


@njit(cache=True, fastmath=FASTMATH, error_model="numpy", inline="always")
def _separation(xi, yi, zi, j, pos, bx, by, bz, ibx, iby, ibz):
    """r_i - r_j by the minimum image (``_wrap``): where every pair loop starts."""
    return _wrap(xi - pos[j, 0], bx, ibx), _wrap(yi - pos[j, 1], by, iby), _wrap(zi - pos[j, 2], bz, ibz)


@njit(cache=True, fastmath=FASTMATH, error_model="numpy", inline="always")
def _pair_geometry(xi, yi, zi, hi, j, pos, h, bx, by, bz, ibx, iby, ibz, qmin):
    """r_ij (minimum image), r^2, r, h_ij (C.7; h_i for constant h), 1/h_ij, q floored at q_min, and 1/r
    (coincident particles, r = 0, get no force, not 0/0): what every force-loop pair starts from."""
    dx, dy, dz = _separation(xi, yi, zi, j, pos, bx, by, bz, ibx, iby, ibz)
    r2 = dx * dx + dy * dy + dz * dz
    r = math.sqrt(r2)
    hij = hi if CONSTANT_H else 0.5 * (hi + h[j])
    hinv = 1.0 / hij
    return dx, dy, dz, r2, r, hij, hinv, max(r * hinv, qmin), 1.0 / max(r, 1e-300)


@njit(cache=True, fastmath=FASTMATH, error_model="numpy", inline="always")
def _pair_eta(vr, r2, hij, cij, alpha, beta, xi_frac, dcoef, i, j):
    """Dissipative factor eta_ij of the scene's AV form (0 for `none`, `eos_damping`, `monaghan97`).

    AV: B.3-B.4; AV_SCALED (av_balsara): mu scaled by (f_i + f_j)/2 (B.5, SPEC §4); AV_ALPHA (av_mm):
    the pair's alpha_ij = (alpha_i + alpha_j)/2 and beta_ij = 2 alpha_ij (B.7-B.9). ``dcoef`` holds
    f_i (Balsara) or alpha_i (Morris-Monaghan).
    """
    if DISSIPATION == AV:
        return av_eta(vr, r2, hij, cij, alpha, beta, xi_frac, 1.0)
    if DISSIPATION == AV_SCALED:
        return av_eta(vr, r2, hij, cij, alpha, beta, xi_frac, 0.5 * (dcoef[i] + dcoef[j]))
    if DISSIPATION == AV_ALPHA:
        a = 0.5 * (dcoef[i] + dcoef[j])
        return av_eta(vr, r2, hij, cij, a, 2.0 * a, xi_frac, 1.0)
    return 0.0


# Integer signal-speed accumulation: resolution and cap in units of the particle's scale.
SIGNAL_RESOLUTION = 1048576.0  # 2^20
SIGNAL_CAP = 1.0e12


@njit(cache=True, fastmath=FASTMATH, error_model="numpy", inline="always")
def _pair_signal(cij, eta, vr, rinv, b97):
    """Signal speed of a pair: c_ij (1 + eta/2) plus the approach speed.

    monaghan97: the pair's v_sig itself (B.16), c_i + c_j = 2 c_ij plus b97 times the approach speed.
    """
    if DISSIPATION == MONAGHAN97:
        return m97_signal(cij, cij, vr, rinv, b97)
    approach = -vr * rinv if vr < 0.0 else 0.0
    return cij * (1.0 + 0.5 * eta) + approach


@njit(cache=True, fastmath=FASTMATH, error_model="numpy", inline="always")
def _signal_units(v, inv_scale):
    """v in integer units of 2^-20 scale, rounded up (so max never underestimates)."""
    return np.int64(min(v * inv_scale, SIGNAL_CAP) * SIGNAL_RESOLUTION) + 1


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def _exact_signal(i, pos, vel, h, cs, nbr, nnb, box, alpha, beta, xi_frac, dcoef, b97):
    """Plain max over the neighbours: the fallback when the integer scale saturates."""
    bx, by, bz = box[0], box[1], box[2]
    ibx, iby, ibz = _inverse_box(box)
    ci = cs[i]
    vmax = ci
    for k in range(nnb[i]):
        j = nbr[i, k]
        dx, dy, dz = _separation(pos[i, 0], pos[i, 1], pos[i, 2], j, pos, bx, by, bz, ibx, iby, ibz)
        r2 = dx * dx + dy * dy + dz * dz
        rinv = 1.0 / max(math.sqrt(r2), 1e-300)
        vr = ((vel[i, 0] - vel[j, 0]) * dx + (vel[i, 1] - vel[j, 1]) * dy + (vel[i, 2] - vel[j, 2]) * dz)
        hij = h[i] if CONSTANT_H else 0.5 * (h[i] + h[j])
        cij = 0.5 * (ci + cs[j])
        eta = _pair_eta(vr, r2, hij, cij, alpha, beta, xi_frac, dcoef, i, j)
        vmax = max(vmax, _pair_signal(cij, eta, vr, rinv, b97))
    return vmax


@njit(cache=True, fastmath=FASTMATH, error_model="numpy", inline="always")
def _self_weight(m, rho, h):
    """The particle's own term of a Shepard sum (A.37, j = i): V_i W(0) for a kernel with a finite self
    term; for Werf, whose W(0) diverges, its weight inside the particle's own volume V_i = m_i/rho_i,
    erf(a_i/h) (``lmcb.engine.kernels.erf_self_weight``)."""
    if SELF_TERM:
        return m / rho * KERNEL_NORM * kernel_f(0.0) / h**DIM
    return erf_self_weight(m / rho, h, DIM)


@njit(cache=True, fastmath=FASTMATH, error_model="numpy", inline="always")
def _pair_kernel(r, q, hinv, rinv, hinv_i, hj, qmin):
    """(dW/dr)/r of the pair and, with OWN_H, both particles' own-h gradients (dW_i, dW_j): C.8's
    average with PAIR_KERNEL == KERNEL_MEAN, else the kernel of h_ij."""
    dwi = 0.0
    dwj = 0.0
    if OWN_H:
        hinv_j = 1.0 / hj
        dwi = KERNEL_NORM * kernel_df(max(r * hinv_i, qmin)) * hinv_i ** (DIM + 1) * rinv
        dwj = KERNEL_NORM * kernel_df(max(r * hinv_j, qmin)) * hinv_j ** (DIM + 1) * rinv
    if PAIR_KERNEL == KERNEL_MEAN:
        return 0.5 * (dwi + dwj), dwi, dwj  # C.8
    return KERNEL_NORM * kernel_df(q) * hinv ** (DIM + 1) * rinv, dwi, dwj


# Called apart from ``_pair_kernel``, where the loops need W: evaluated beside the gradient, Werf's
# shared exp and erf round differently under FASTMATH's contractions (the loops' bits would move).
@njit(cache=True, fastmath=FASTMATH, error_model="numpy", inline="always")
def _pair_weight(r, q, hinv, hinv_i, hj, qmin):
    """W_ij where the scene needs it (NEEDS_W: the refinements' Shepard sums, XSPH), else 0."""
    if not NEEDS_W:
        return 0.0
    if PAIR_KERNEL == KERNEL_MEAN:
        hinv_j = 1.0 / hj
        return 0.5 * KERNEL_NORM * (kernel_f(max(r * hinv_i, qmin)) * hinv_i**DIM
                                    + kernel_f(max(r * hinv_j, qmin)) * hinv_j**DIM)
    return KERNEL_NORM * kernel_f(q) * hinv**DIM


@njit(cache=True, fastmath=FASTMATH, error_model="numpy", inline="always")
def _pair_dissipation(vr, r2, rinv, hij, ci, cj, rhoi, rhoj, pri, prj, exi, exj, alpha, beta, xi_frac, k97, b97,
                      dcoef, i, j):
    """c_ij, eta_ij and the pair's dissipative term Pi_ij: eta_ij (pr_i + pr_j) (B.3-B.9), Monaghan's
    (1997) Pi_ij (B.14), plus the damped EoS's excess xi_ij = ex_i + ex_j, which acts, like the AV,
    between approaching particles only (the pair's Riemann problem has a shock, B.37-B.38 -> B.41),
    with ``physics.eos_damping.approach`` > 0 in proportion to the approach speed up to that many c_ij."""
    cij = 0.5 * (ci + cj)
    eta = _pair_eta(vr, r2, hij, cij, alpha, beta, xi_frac, dcoef, i, j)
    diss = eta * (pri + prj)
    if DISSIPATION == MONAGHAN97:
        diss = m97_pi(vr, rinv, ci, cj, 0.5 * (rhoi + rhoj), k97, b97)
    if DISSIPATION == EOS_DAMPING and vr < 0.0:
        if EOS_APPROACH > 0.0:
            # Faded in over approach speeds 0 to EOS_APPROACH c_ij: the force is then continuous in v,
            # where the bare switch jumps as v_ij . r_ij changes sign (docs/physics.md).
            diss += (exi + exj) * min(1.0, -vr * rinv / (EOS_APPROACH * cij))
        else:
            diss += exi + exj
    return cij, eta, diss


@njit(cache=True, fastmath=FASTMATH, error_model="numpy", inline="always")
def _signal_speed(i, vunits, scale, pos, vel, h, cs, nbr, nnb, box, alpha, beta, xi_frac, dcoef, b97):
    """Particle i's signal speed from its maximum in ``_signal_units`` of ``scale``, or, when that
    saturated, the exact maximum over its neighbours (``_exact_signal``)."""
    if vunits > np.int64(SIGNAL_CAP * SIGNAL_RESOLUTION):
        return _exact_signal(i, pos, vel, h, cs, nbr, nnb, box, alpha, beta, xi_frac, dcoef, b97)
    return vunits * (scale / SIGNAL_RESOLUTION)
