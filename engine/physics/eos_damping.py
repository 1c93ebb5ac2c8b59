"""The paper's reformulated EoS, dissipation inside the pressure (B.41-B.42, SPEC §4).

    p*_i = (rho_i / gamma) c_i^2 (1 - C_i x_i)^2 = p_i (1 - C_i x_i)^2,
    x_i = n_i^(-1/d) (div v)_i / (3 c_i),      C_i = (K / pi) arccot(R x_i),  arccot in (0, pi),

with n_i = rho_i / m_i the particle number density (n^(-1/d) the particle spacing; n^(-1/3)
in 3D as the paper writes). C -> K in compression and -> 0 in expansion. **[decision]** the
damping acts only where the flow is compressed, p* = p for div v >= 0: with R = 1e3 the
formula alone would leave C x -> K/(pi R) = 0.64 in a strong expansion and cut the pressure
by (1 - 0.64)^2 there, which the paper's "dissipation working only whenever local flow
compressions are effective" (§3.1) excludes. The Courant signal speed is c_i (1 - C_i x_i).
"""
import math

from numba import njit, prange

from lmcb.engine.jitopts import PRANGE


@njit(cache=True)
def damping_factor(x, k, r):
    """1 - C x with C = (K/pi) arccot(R x), arccot(y) = pi/2 - atan(y) in (0, pi)."""
    c = k / math.pi * (0.5 * math.pi - math.atan(r * x))
    return 1.0 - c * x


@njit(cache=True, **PRANGE)
def damped_pressure(rho, mass, pres, cs, divv, n, dim, k, r, count_mass, exrho2, cstar):
    """Excess (p* - p)/rho^2 and damped signal speed c (1 - C x) of every particle.

    ``count_mass``: the mass of what n counts (n = rho / count_mass); 0 counts SPH particles
    (n_i = rho_i / m_i, SPEC §4), mu / N_A in code units the gas's molecules.
    """
    for i in prange(n):
        if divv[i] >= 0.0 or cs[i] <= 0.0:
            exrho2[i] = 0.0
            cstar[i] = cs[i]
            continue
        spacing = ((mass[i] if count_mass <= 0.0 else count_mass) / rho[i]) ** (1.0 / dim)
        x = spacing * divv[i] / (3.0 * cs[i])
        g = damping_factor(x, k, r)
        exrho2[i] = pres[i] * (g * g - 1.0) / (rho[i] * rho[i])
        cstar[i] = cs[i] * g
