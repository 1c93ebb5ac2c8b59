"""Adaptive smoothing lengths, ASPH (C.5, SPEC §5), and the h-rho iteration of the grad-h form (C.11-C.13).

h_i is set every step from the previous number density n_i = rho_i / m_i so that a
sphere (disc, segment) of radius l h_i holds N_p particles, l = support / h of the kernel:

    3D: h = (3 N_p / (4 pi n))^(1/3) / l,   2D: h = (N_p / (pi n))^(1/2) / l,   1D: h = N_p / (2 n l),

capped at h_max (0.1 in the paper): where the gas is too thin, h stops growing and the
particle has fewer than N_p neighbours.

n_i includes the particle's own contribution, as the summation density does: for the
glass-like order of SPH flows that is the right count (a jittered lattice gets 40 ± 15 %);
for Poisson-random points the self term biases n up by W(0)/n ~ 27 % (cubic, 40
neighbours) and the count settles near 32 instead.
"""
import math

from numba import njit, prange

from lmcb.engine.jitopts import PRANGE


@njit(cache=True)
def asph_h_of_number_density(nd, dim, support, n_p, h_max):
    """C.5: the h whose support sphere (disc, segment) holds n_p particles at number density nd."""
    if dim == 3:
        radius = (3.0 * n_p / (4.0 * math.pi * nd)) ** (1.0 / 3.0)
    elif dim == 2:
        radius = math.sqrt(n_p / (math.pi * nd))
    else:
        radius = n_p / (2.0 * nd)
    return min(radius / support, h_max)


@njit(cache=True, **PRANGE)
def asph_smoothing_length(rho, mass, n, dim, support, n_p, h_max, h):
    """h_i of C.5 from rho_i / m_i, capped at h_max."""
    for i in prange(n):
        h[i] = asph_h_of_number_density(rho[i] / mass[i], dim, support, n_p, h_max)


def asph_eta(dim, support, n_p):
    """eta of h = eta (m / rho)^(1/d), the C.5 relation written with the particle's volume m / rho.

    3D: (3 N_p / (4 pi))^(1/3) / l,   2D: (N_p / pi)^(1/2) / l,   1D: N_p / (2 l)   (l = support / h),
    so that ``asph_h_of_number_density(rho / m, ...)`` = eta (m / rho)^(1/d) below the cap.
    """
    if dim == 3:
        return (3.0 * n_p / (4.0 * math.pi)) ** (1.0 / 3.0) / support
    if dim == 2:
        return math.sqrt(n_p / math.pi) / support
    return n_p / (2.0 * support)


@njit(cache=True, **PRANGE)
def gradh_newton_step(h, rho, drhodh, mass, n, dim, eta, h_max, tol, hlo, hhi, fgradh):
    """One Newton-Raphson update of every h_i towards the grad-h constraint; returns the worst residual.

    The constraint (C.5 written as Springel & Hernquist 2002 and Price 2012 do) is

        h_i = min(eta (m_i / rho_i(h_i))^(1/d), h_max),     rho_i(h) = sum_j m_j W(r_ij, h)   (A.8 with h_i)

    i.e. the root of F(h) = rho_i(h) - m_i (eta / h)^d, F'(h) = d rho_i/dh + d m_i (eta/h)^d / h, from
    ``rho`` = rho_i(h_i) and ``drhodh`` = d rho_i / d h_i (C.12) at the current h. The residual of
    particle i is |h_i - eta (m_i / rho_i)^(1/d)| / h_i; a particle whose residual is below ``tol``
    keeps its h (its rho_i then belongs to it exactly: rho_i depends on h_i alone, not on the
    neighbours' h). Otherwise h_i takes the Newton step, or, when that leaves the bracket of the
    root known so far (``hlo``, ``hhi``: F < 0 below the root, > 0 above), the bisection of the
    bracket (a step by 1.25 or 0.8 while one end is unknown). A particle whose constraint asks for
    more than h_max keeps h_max (F(h_max) <= 0): its h no longer depends on rho.

    ``fgradh`` receives the grad-h factor f_i = 1 / Omega_i of C.11 (the paper's f_i),

        Omega_i = 1 - (d h_i / d rho_i) sum_j m_j dW(r_ij, h_i)/dh_i = 1 + (h_i / (d rho_i)) d rho_i/dh_i
                                                                                           (C.12)

    with d h_i / d rho_i = -h_i / (d rho_i) from the constraint; 1 for a capped particle.
    """
    worst = 0.0
    for i in prange(n):
        hi = h[i]
        target = eta * (mass[i] / rho[i]) ** (1.0 / dim)
        if hi >= h_max and target >= h_max:
            h[i] = h_max
            fgradh[i] = 1.0
            continue
        fgradh[i] = 1.0 / (1.0 + hi / (dim * rho[i]) * drhodh[i])
        resid = abs(hi - target) / hi
        worst = max(worst, resid)
        if resid < tol:
            continue
        rho_t = mass[i] * (eta / hi) ** dim
        f = rho[i] - rho_t
        if f > 0.0:
            hhi[i] = min(hhi[i], hi)
        else:
            hlo[i] = max(hlo[i], hi)
        df = drhodh[i] + dim * rho_t / hi
        hn = hi - f / df if df > 0.0 else -1.0
        if not (hlo[i] < hn < hhi[i]):
            if hlo[i] > 0.0 and hhi[i] < math.inf:
                hn = 0.5 * (hlo[i] + hhi[i])
            else:
                hn = hi * (1.25 if f < 0.0 else 0.8)
        h[i] = min(hn, h_max)
    return worst
