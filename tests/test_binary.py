"""The binary's external field (SPEC §1): L1 as a root, and a ballistic test particle that keeps
its Jacobi constant in the co-rotating frame."""
import math

import numpy as np
import pytest

from lmcb.engine.binary import Binary
from lmcb.engine.particles import Particles
from lmcb.engine.physics.external import roche_potential
from lmcb.engine.scheme import Physics
from lmcb.engine.simulation import Simulation


def test_l1_equal_masses_and_mass_ratio_half():
    assert Binary(0.5, 0.5).l1 == pytest.approx(0.5, abs=1e-12)
    # M2/M1 = 0.5: L1 moves towards the lighter secondary (known value 0.57075 from the primary).
    assert Binary(2 / 3, 1 / 3).l1 == pytest.approx(0.57075, abs=5e-5)
    b = Binary(2 / 3, 1 / 3)
    assert abs(b.dphi_dx(b.l1)) < 1e-12
    # L1 is a saddle on the axis: a maximum of Phi along x.
    assert b.potential(b.l1) > b.potential(b.l1 - 1e-3) and b.potential(b.l1) > b.potential(b.l1 + 1e-3)


def test_roche_acceleration_is_minus_grad_phi():
    b = Binary(0.5, 0.5)
    p = Particles(1, effects=("roche",))
    x0 = np.array([0.2, -0.13, 0.05])
    p.add([x0], [[0.0, 0.0, 0.0]], 1e-12, 1e-3, 1e-12, 1e-12)
    sim = Simulation(Physics(dissipation="none", binary=(b.m1, b.m2, b.separation)), p)
    eps = 1e-6
    grad = [(roche_potential(*(x0 + eps * e), 0.5, 0.5, 1.0, 1.0) - roche_potential(*(x0 - eps * e), 0.5, 0.5, 1.0, 1.0))
            / (2 * eps) for e in np.eye(3)]
    assert np.allclose(sim.p.acc[0], -np.array(grad), rtol=1e-7)


def _jacobi(p):
    x, v = p.pos[0], p.vel[0]
    return 0.5 * v @ v + roche_potential(x[0], x[1], x[2], 0.5, 0.5, 1.0, 1.0)


def _jacobi_errors(dt, orbits=10):
    """Largest |C - C0| / |C0| in each orbit of a test particle about the primary, at step dt."""
    r0 = 0.2
    v_kepler = math.sqrt(0.5 / r0)
    period = 2 * math.pi * r0**1.5 / math.sqrt(0.5)
    p = Particles(1, effects=("roche",))
    # Inertial circular speed, seen from the rotating frame (Omega = 1), slightly eccentric and inclined.
    p.add([[r0, 0.0, 0.0]], [[0.0, 1.02 * v_kepler - r0, 0.05]], 1e-12, 1e-3, 1e-12, 1e-12)
    sim = Simulation(Physics(dissipation="none", binary=(0.5, 0.5, 1.0)), p)
    c0 = _jacobi(sim.p)
    per_orbit = int(round(period / dt))
    worst = np.zeros(orbits)
    for k in range(orbits * per_orbit):
        sim.step(dt)
        worst[k // per_orbit] = max(worst[k // per_orbit], abs(_jacobi(sim.p) - c0) / abs(c0))
    assert np.linalg.norm(sim.p.pos[0]) < 0.5  # still bound to the primary
    return worst


def test_ballistic_particle_keeps_its_jacobi_constant():
    """10 orbits of a test particle about the primary (no SPH forces: it has no neighbours).

    The Coriolis term is integrated trapezoidally, so the scheme is time-reversible and the
    Jacobi constant oscillates at O(dt^2) without drifting. Measured (largest per orbit, every
    step): 9.0e-7 at dt = 1e-3 and 3.6e-6 at 2e-3 (ratio 4.0: second order); the mean of the last
    three orbits' largest errors is 0.99x the first three's at both steps. Bounds:
    1.5e-6 at dt = 1e-3, a ratio within 3.5-4.5 of second order's 4, and the last three orbits
    within 10 % of the first three (a drift of 1.2e-8 per orbit, 1.4 % of the oscillation, would
    cross it). Short steps keep it cheap: 12 000 steps instead of the 80 000 of dt = 1e-4.
    """
    fine, coarse = _jacobi_errors(1e-3), _jacobi_errors(2e-3)
    assert fine.max() < 1.5e-6, fine
    assert 3.5 < coarse.max() / fine.max() < 4.5, (coarse.max(), fine.max())
    for worst in (fine, coarse):
        assert abs(worst[-3:].mean() / worst[:3].mean() - 1.0) < 0.1, worst
