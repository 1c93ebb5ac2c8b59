"""The binary's geometry: Roche potential, its x-derivative and the inner Lagrangian point L1.

L1 is computed as the root of dPhi/dx on the line of centres between the stars (SPEC §1),
not hard-coded: x_L1 = 0.5 d for equal masses, about 0.5707 d from the primary for
M2/M1 = 0.5 (tests/test_binary.py).
"""
from __future__ import annotations

from dataclasses import dataclass

from lmcb.engine.physics.external import roche_potential


@dataclass(frozen=True)
class Binary:
    """Masses (units of M0 = M1 + M2), separation (r0) and angular velocity of the frame."""

    m1: float = 0.5
    m2: float = 0.5
    separation: float = 1.0

    def __post_init__(self):
        if not (self.m1 > 0 and self.m2 > 0 and self.separation > 0):
            raise ValueError(f"binary: masses and separation must be positive (got m1={self.m1}, "
                             f"m2={self.m2}, separation={self.separation})")

    @property
    def omega(self) -> float:
        """Kepler's third law: Omega^2 d^3 = G (M1 + M2), G = 1."""
        return ((self.m1 + self.m2) / self.separation**3) ** 0.5

    @property
    def x_cm(self) -> float:
        return self.m2 * self.separation / (self.m1 + self.m2)

    def potential(self, x, y=0.0, z=0.0) -> float:
        return roche_potential(float(x), float(y), float(z), self.m1, self.m2, self.separation, self.omega)

    def dphi_dx(self, x: float) -> float:
        """dPhi/dx on the line of centres (y = z = 0), for 0 < x < d."""
        d = self.separation
        return self.m1 / x**2 - self.m2 / (d - x) ** 2 - self.omega**2 * (x - self.x_cm)

    @property
    def l1(self) -> float:
        """x of the inner Lagrangian point: the root of dPhi/dx between the stars."""
        from scipy.optimize import brentq  # scipy.optimize takes ~1 s to import: only where L1 is asked for

        d = self.separation
        return brentq(self.dphi_dx, 1e-9 * d, d * (1 - 1e-9), xtol=1e-15 * d, rtol=1e-15, maxiter=200)

    @property
    def phi_l1(self) -> float:
        return self.potential(self.l1)
