"""Spreading of a viscous ring with constant nu: the Lynden-Bell & Pringle (1974) solution.

For a ring of mass M released at radius R0 around a point mass, with
tau = 12 nu t / R0^2 and x = R / R0 (Pringle 1981, Eq. 2.13):

    Sigma(x, tau) = M / (pi R0^2) tau^-1 x^(-1/4) exp(-(1 + x^2)/tau) I_(1/4)(2x / tau).

The exponentially scaled Bessel function keeps it finite for small tau:
exp(-(1 + x^2)/tau) I_(1/4)(2x/tau) = exp(-(1 - x)^2/tau) ive(1/4, 2x/tau).
The radial velocity follows from angular-momentum conservation,
v_R = -3 / (Sigma R^(1/2)) d/dR (nu Sigma R^(1/2)).
"""
from __future__ import annotations

import numpy as np
from scipy.special import ive


def surface_density(r, tau: float, mass: float = 1.0, r0: float = 1.0):
    """Sigma(R, tau) of a ring of ``mass`` started at ``r0`` (tau = 12 nu t / r0^2 > 0)."""
    if not tau > 0:
        raise ValueError(f"tau must be positive (got {tau})")
    x = np.asarray(r, dtype=float) / r0
    return mass / (np.pi * r0**2) / tau * x ** (-0.25) * np.exp(-((1.0 - x) ** 2) / tau) * ive(0.25, 2.0 * x / tau)


def radial_velocity(r, tau: float, nu: float, r0: float = 1.0, dr: float = 1e-5):
    """v_R(R, tau) = -3 / (Sigma sqrt(R)) d(nu Sigma sqrt(R))/dR, by central differences."""
    r = np.asarray(r, dtype=float)
    f_plus = nu * surface_density(r + dr, tau, 1.0, r0) * np.sqrt(r + dr)
    f_minus = nu * surface_density(r - dr, tau, 1.0, r0) * np.sqrt(r - dr)
    sigma = surface_density(r, tau, 1.0, r0)
    with np.errstate(divide="ignore", invalid="ignore"):
        v = -3.0 / (sigma * np.sqrt(r)) * (f_plus - f_minus) / (2 * dr)
    return np.where(sigma > 0, v, 0.0)
