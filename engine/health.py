"""Health checks of the particle state: no NaN or infinity, rho > 0, eps > 0 (user demand 2).

Compiled without fast-math on purpose: fast-math lets the compiler assume finite values and
delete exactly these tests.
"""
import math

from numba import njit

#: Energy-budget error (|E_now + E_left - E_in| / |E_in|, record.json's ``health.energy_error``) above
#: which a run is not a solution of the equations it integrates: it made or lost more energy than it
#: was given [decision]. A run that crosses it goes on (its state is finite and positive) but says so
#: once in its log and in record.json (``energy_budget_exceeded``); the claims do not judge it.
ENERGY_BUDGET_MAX = 1.0

#: Codes returned by ``first_violation``, with the quantity they name.
VIOLATIONS = {
    0: None,
    1: "position is not finite",
    2: "velocity is not finite",
    3: "density is not finite",
    4: "density is not positive",
    5: "internal energy is not finite",
    6: "internal energy is not positive",
    7: "smoothing length is not finite and positive",
}


@njit(cache=True)
def first_violation(pos, vel, rho, eint, h, n):
    """Index and code of the first particle whose state is unphysical, or (-1, 0)."""
    for i in range(n):
        for d in range(3):
            if not math.isfinite(pos[i, d]):
                return i, 1
            if not math.isfinite(vel[i, d]):
                return i, 2
        if not math.isfinite(rho[i]):
            return i, 3
        if rho[i] <= 0.0:
            return i, 4
        if not math.isfinite(eint[i]):
            return i, 5
        if eint[i] <= 0.0:
            return i, 6
        if not (math.isfinite(h[i]) and h[i] > 0.0):
            return i, 7
    return -1, 0


class HealthError(RuntimeError):
    """A run reached an unphysical state; the message names particle, step and quantity."""

    def __init__(self, message, *, particle_id=None, step=None, quantity=None):
        super().__init__(message)
        self.particle_id = particle_id
        self.step = step
        self.quantity = quantity
