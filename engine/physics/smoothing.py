"""Adaptive smoothing lengths, ASPH (C.5, SPEC §5).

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


@njit(parallel=True, cache=True)
def asph_smoothing_length(rho, mass, n, dim, support, n_p, h_max, h):
    """h_i of C.5 from rho_i / m_i, capped at h_max."""
    for i in prange(n):
        h[i] = asph_h_of_number_density(rho[i] / mass[i], dim, support, n_p, h_max)
