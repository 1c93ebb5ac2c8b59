"""Thermal conduction (paper D.29-D.31, SPEC §6: an option, off by default).

The heat flux of the specific thermal energy, d eps/dt = (1/rho) div(rho kappa grad eps), with the
thermal diffusivity kappa [r0 v0] (the paper's "thermal conductivity coefficient" c, which D.28 calls
dimensionally identical to the kinematic viscosity nu). Its SPH form is the pair term of Brookshaw
(1985) and Cleary & Monaghan (1999), compiled into ``lmcb.engine.step_loops.forces``:

    d eps_i/dt = sum_j m_j (kappa_i/rho_j + kappa_j/rho_i) (eps_i - eps_j) (r_ij . grad_i W_ij) / r_ij^2,

i.e. sum_j m_j (k_i + k_j)(eps_i - eps_j) F_ij / (rho_i rho_j) with the conductivity k = rho kappa and
F_ij = r_ij . grad_i W_ij / r_ij^2 <= 0. The pair factor is symmetric and (eps_i - eps_j) antisymmetric,
so sum_i m_i d eps_i/dt = 0 to round-off, and heat flows from the hotter particle to the colder one.
This file holds the per-particle parts: the diffusivity of each mode and the time-step limit.
"""
import math

import numpy as np
from numba import njit, prange

from lmcb.engine.jitopts import PRANGE


def d29_factor(gamma: float) -> float:
    """kappa / nu of D.29, c = 2 nu c_V / (eps mu), for the engine's ideal gas.

    D.28-D.29 take c_V = 3 R T / 2 (per mole; the paper's "molar specific heat", written with T),
    and the engine's EoS has eps = R T / (mu (gamma - 1)) (B.1, docs/physics.md), so
    c_V / (eps mu) = 3 (gamma - 1) / 2 and c = 3 (gamma - 1) nu: 2 nu for gamma = 5/3, where D.28's
    ratio is Reif's 1 (the paper's "experimentally 1.3-2.5 instead of 1" is the factor 2).
    """
    return 3.0 * (gamma - 1.0)


@njit(cache=True, **PRANGE)
def viscous_diffusivity(nu_s, n, factor, kappa):
    """kappa_i = factor nu_i (D.29, ``d29_factor``) from the shear kinematic viscosity of the step."""
    for i in prange(n):
        kappa[i] = factor * nu_s[i]


def length_factor(support: float) -> float:
    """ell / h of the diffusion limit: 1, or half the support for a kernel whose support is below 2h.

    The pair operator's largest decay rate (a lattice's sawtooth or checkerboard mode) is
    lambda_max = 2 kappa sum_j V_j |F_ij| (1 - cos k.r_ij); in units of kappa / ell^2 with ell = h (cubic,
    Fulk-Quinn, Gauss, Werf) or h/2 (Wendland C2, whose h is the support radius) it is 4 ... 7 on
    lattices of 1-2.5 neighbours per ell in 1D-3D, so the leapfrog's explicit update (stable for
    lambda dt <= 2) needs C < 0.29 ... 0.5 (measured, docs/physics.md): C_cond = 0.1 keeps a margin of 3.
    """
    return min(1.0, 0.5 * support)


@njit(cache=True, **PRANGE)
def conduction_timestep(h, kappa, n, c_cond, ell_factor, dts):
    """Smallest explicit diffusion step C_cond ell_i^2 / kappa_i, ell_i = ``ell_factor`` h_i (inf when no
    particle conducts; ``length_factor``).

    ``h`` is the time-step length ``hdt`` (h, or a closer Werf neighbour's distance); ``dts`` scratch.
    """
    for i in prange(n):
        ell = ell_factor * h[i]
        dts[i] = c_cond * ell * ell / kappa[i] if kappa[i] > 0.0 else math.inf
    if n == 0:
        return math.inf
    return dts[np.argmin(dts[:n])]
