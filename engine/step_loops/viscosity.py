"""Velocity gradients, the Navier-Stokes stress and the mixing-length turbulent viscosity (App. D)."""

import math

from numba import njit, prange

from lmcb.engine.jitopts import FASTMATH, PARALLEL

from .config import CONSTANT_H, DIM, KERNEL_MEAN, KERNEL_NORM, PAIR_KERNEL, kernel_df
from .pair import _inverse_box, _kernel_mean, _separation


@njit(cache=True, fastmath=FASTMATH, error_model="numpy", inline="always")
def _pair_gradient(i, j, xi, yi, zi, hi, pos, h, mass, box, inv_box, qmin):
    """r_ij = r_i - r_j (minimum image) and m_j (dW/dr)(r_ij, h_ij) / r_ij: grad_i W_ij = g r_ij.

    Shared by the loops off the hot path (viscosity, mixing length); the density and force loops
    spell it out so that their vectorisation stays under direct control.
    """
    dx, dy, dz = _separation(xi, yi, zi, j, pos, box[0], box[1], box[2], inv_box[0], inv_box[1], inv_box[2])
    r = math.sqrt(dx * dx + dy * dy + dz * dz)
    if PAIR_KERNEL == KERNEL_MEAN:
        return dx, dy, dz, mass[j] * _kernel_mean(r, hi, h[j], qmin)[0]
    hinv = 1.0 / hi if CONSTANT_H else 2.0 / (hi + h[j])
    q = max(r * hinv, qmin)
    g = mass[j] * KERNEL_NORM * kernel_df(q) * hinv ** (DIM + 1) / max(r, 1e-300)
    return dx, dy, dz, g


@njit(cache=True, inline="always")
def _stiffness(nu_shear, nu_bulk):
    """c nu of a pair's stiffest (longitudinal) mode: (2 - 2/d) nu_s + nu_b (``velocity_gradient``)."""
    return (2.0 - 2.0 / DIM) * nu_shear + nu_bulk


@njit(parallel=PARALLEL, cache=True, fastmath=FASTMATH, error_model="numpy")
def velocity_gradient(pos, vel, mass, h, rho, nbr, nnb, rows, box, qmin, nu_s, nu_b, tau, nu, vrate, vheat):
    """Navier-Stokes stress of every particle (A.14-A.17), kinematic viscosities ``nu_s``, ``nu_b``.

    V_i = (1/rho_i) sum_j m_j (v_j - v_i) (x) grad_i W_ij, the velocity gradient whose trace is
    the div v of SPEC §4 (**[decision]**: A.16 weighs by m_j / rho_j; rho_i makes the pair sums
    of momentum and heating match exactly), sigma = V + V^T - (2/3) tr V I, and

        tau_i / rho_i^2 = (nu_s sigma_i + nu_b tr V_i I) / rho_i,
        heating_i = nu_s sigma:sigma / 2 + nu_b (tr V_i)^2 >= 0,

    with eta = rho nu_s and zeta = rho nu_b. The momentum term of ``forces`` then removes
    exactly the kinetic energy this heating adds.

    ``vrate`` is the rate the viscous time step divides (**[decision]**, SPEC §3's C_v h^2/nu
    made to follow the pairs): vrate_i = 4 sum_j max(c_i nu_i, c_j nu_j) a_ij^2, a_ij =
    (m_j/rho_j) |grad_i W_ij|, c nu = (2 - 2/d) nu_s + nu_b. For one isolated pair it is the
    relative mode's decay rate exactly (v_j - v_i along r_ij decays at 4 c nu a^2: the pair's
    gradient V_i = V_j and both stresses act on it); on periodic lattices, regular and
    disordered, cubic and Werf, the stiffest mode of the viscous Jacobian measured 0.47-0.98 of
    max vrate (``tests/test_viscous_step.py``). h^2/nu knows neither how far the neighbours
    are nor how steep the kernel is between them: a close Werf pair (grad W ~ 1/q^3) is stiffer
    than any length squared the step could use, a sparse disc far softer.
    """
    inv_box = _inverse_box(box)
    for a in prange(rows.shape[0]):
        i = rows[a]
        xi, yi, zi = pos[i, 0], pos[i, 1], pos[i, 2]
        vxi, vyi, vzi = vel[i, 0], vel[i, 1], vel[i, 2]
        hi = h[i]
        stiff_i = _stiffness(nu_s[i], nu_b[i])
        rate = 0.0
        g00 = 0.0
        g01 = 0.0
        g02 = 0.0
        g10 = 0.0
        g11 = 0.0
        g12 = 0.0
        g20 = 0.0
        g21 = 0.0
        g22 = 0.0
        for k in range(nnb[i]):
            j = nbr[i, k]
            dx, dy, dz, g = _pair_gradient(i, j, xi, yi, zi, hi, pos, h, mass, box, inv_box, qmin)
            ux = vel[j, 0] - vxi
            uy = vel[j, 1] - vyi
            uz = vel[j, 2] - vzi
            # V_ab = sum (v_j - v_i)_a d_b W, d_b W = g r_ij,b
            g00 += ux * dx * g
            g01 += ux * dy * g
            g02 += ux * dz * g
            g10 += uy * dx * g
            g11 += uy * dy * g
            g12 += uy * dz * g
            g20 += uz * dx * g
            g21 += uz * dy * g
            g22 += uz * dz * g
            # a_ij = (m_j / rho_j) |grad_i W_ij| = |g| r_ij / rho_j
            a_ij = abs(g) * math.sqrt(dx * dx + dy * dy + dz * dz) / rho[j]
            rate += max(stiff_i, _stiffness(nu_s[j], nu_b[j])) * a_ij * a_ij
        vrate[i] = 4.0 * rate
        ri = 1.0 / rho[i]
        g00 *= ri
        g01 *= ri
        g02 *= ri
        g10 *= ri
        g11 *= ri
        g12 *= ri
        g20 *= ri
        g21 *= ri
        g22 *= ri
        trace = g00 + g11 + g22
        # Traceless in the scene's DIM dimensions (A.15's 2/3 is the 3D case); unused axes stay zero.
        s00 = 2.0 * g00 - 2.0 / DIM * trace
        s11 = 2.0 * g11 - 2.0 / DIM * trace if DIM > 1 else 0.0
        s22 = 2.0 * g22 - 2.0 / DIM * trace if DIM > 2 else 0.0
        s01 = g01 + g10
        s02 = g02 + g20
        s12 = g12 + g21
        nu_shear = nu_s[i]
        nu_bulk = nu_b[i]
        tau[i, 0] = (nu_shear * s00 + nu_bulk * trace) * ri
        tau[i, 1] = (nu_shear * s11 + nu_bulk * trace) * ri
        tau[i, 2] = (nu_shear * s22 + nu_bulk * trace) * ri
        tau[i, 3] = nu_shear * s01 * ri
        tau[i, 4] = nu_shear * s02 * ri
        tau[i, 5] = nu_shear * s12 * ri
        ss = s00 * s00 + s11 * s11 + s22 * s22 + 2.0 * (s01 * s01 + s02 * s02 + s12 * s12)
        vheat[i] = 0.5 * nu_shear * ss + nu_bulk * trace * trace
        nu[i] = max(nu_shear, nu_bulk)


@njit(parallel=PARALLEL, cache=True, fastmath=FASTMATH, error_model="numpy")
def mixing_length_gradients(pos, vel, mass, h, rho, pres, nbr, nnb, rows, box, qmin, aux):
    """First pass of D.11: |grad rho|, |grad p| and curl v of every particle into ``aux``.

    Gradients as (1/rho_i) sum_j m_j (f_j - f_i) grad_i W_ij, the same estimator as V_i.
    """
    inv_box = _inverse_box(box)
    for a in prange(rows.shape[0]):
        i = rows[a]
        xi, yi, zi = pos[i, 0], pos[i, 1], pos[i, 2]
        hi = h[i]
        rx = 0.0
        ry = 0.0
        rz = 0.0
        px = 0.0
        py = 0.0
        pz = 0.0
        wx = 0.0
        wy = 0.0
        wz = 0.0
        dvs = 0.0
        for k in range(nnb[i]):
            j = nbr[i, k]
            dx, dy, dz, g = _pair_gradient(i, j, xi, yi, zi, hi, pos, h, mass, box, inv_box, qmin)
            dr = rho[j] - rho[i]
            dp = pres[j] - pres[i]
            rx += dr * dx * g
            ry += dr * dy * g
            rz += dr * dz * g
            px += dp * dx * g
            py += dp * dy * g
            pz += dp * dz * g
            ux = vel[j, 0] - vel[i, 0]
            uy = vel[j, 1] - vel[i, 1]
            uz = vel[j, 2] - vel[i, 2]
            # (curl v)_x = d_y v_z - d_z v_y, with d_b f = sum (f_j - f_i) g r_ij,b
            wx += (uz * dy - uy * dz) * g
            wy += (ux * dz - uz * dx) * g
            wz += (uy * dx - ux * dy) * g
            dvs += (ux * dx + uy * dy + uz * dz) * g
        ri = 1.0 / rho[i]
        aux[i, 0] = math.sqrt(rx * rx + ry * ry + rz * rz) * ri
        aux[i, 1] = math.sqrt(px * px + py * py + pz * pz) * ri
        aux[i, 2] = wx * ri
        aux[i, 3] = wy * ri
        aux[i, 4] = wz * ri
        aux[i, 5] = dvs * ri  # div v, the trace of the same gradient


@njit(parallel=PARALLEL, cache=True, fastmath=FASTMATH, error_model="numpy")
def turbulent_viscosity(pos, vel, mass, h, rho, pres, cs, nbr, nnb, rows, box, qmin, bracket_s, bracket_b,
                        l_max, aux, mixlen, nu_s, nu_b):
    """Second pass of D.11 and D.13: the mixing length and nu = [M N_A rho0 s r0 / mu] rho l^2 c_s.

    l_i = min(p/|grad p|, rho/|grad rho|, |v|/|div v|, |v|/|curl v|, |curl v|/|curl curl v|) over
    the terms with a non-zero denominator, clipped to [h_i, l_max] (SPEC §6); ``bracket_s`` and
    ``bracket_b`` are the dimensionless brackets with the shear (M1) and bulk (M2) factors.
    """
    inv_box = _inverse_box(box)
    for a in prange(rows.shape[0]):
        i = rows[a]
        xi, yi, zi = pos[i, 0], pos[i, 1], pos[i, 2]
        hi = h[i]
        cx = 0.0
        cy = 0.0
        cz = 0.0
        for k in range(nnb[i]):
            j = nbr[i, k]
            dx, dy, dz, g = _pair_gradient(i, j, xi, yi, zi, hi, pos, h, mass, box, inv_box, qmin)
            ox = aux[j, 2] - aux[i, 2]
            oy = aux[j, 3] - aux[i, 3]
            oz = aux[j, 4] - aux[i, 4]
            cx += (oz * dy - oy * dz) * g
            cy += (ox * dz - oz * dx) * g
            cz += (oy * dx - ox * dy) * g
        ri = 1.0 / rho[i]
        curlcurl = math.sqrt(cx * cx + cy * cy + cz * cz) * ri
        w = math.sqrt(aux[i, 2] ** 2 + aux[i, 3] ** 2 + aux[i, 4] ** 2)
        v = math.sqrt(vel[i, 0] ** 2 + vel[i, 1] ** 2 + vel[i, 2] ** 2)
        ell = math.inf
        if aux[i, 1] > 0.0:
            ell = min(ell, pres[i] / aux[i, 1])
        if aux[i, 0] > 0.0:
            ell = min(ell, rho[i] / aux[i, 0])
        if aux[i, 5] != 0.0:
            ell = min(ell, v / abs(aux[i, 5]))
        if w > 0.0:
            ell = min(ell, v / w)
        if curlcurl > 0.0:
            ell = min(ell, w / curlcurl)
        ell = min(max(ell, hi), l_max)
        mixlen[i] = ell
        base = rho[i] * ell * ell * cs[i]
        nu_s[i] = bracket_s * base
        nu_b[i] = bracket_b * base
