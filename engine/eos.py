"""Ideal-gas equation of state (B.1): p = (gamma - 1) rho eps / mu, c_s^2 = gamma p / rho."""
import math

from numba import njit, prange

from lmcb.engine.jitopts import PRANGE


@njit(cache=True, **PRANGE)
def ideal_gas(rho, eint, n, gamma, mu, pres, cs):
    """Pressure and adiabatic sound speed of every particle (B.1, SPEC §1)."""
    g1 = (gamma - 1.0) / mu
    for i in prange(n):
        p = g1 * rho[i] * eint[i]
        pres[i] = p
        cs[i] = math.sqrt(gamma * g1 * eint[i]) if eint[i] > 0.0 else 0.0


@njit(cache=True, **PRANGE)
def pressure_factor(pres, rho, n, prho2):
    """p / rho^2 per particle, the factor the pair loops use (once per particle, not per pair)."""
    for i in prange(n):
        prho2[i] = pres[i] / (rho[i] * rho[i])
