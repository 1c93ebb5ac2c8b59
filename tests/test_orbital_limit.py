"""The orbital time-step limit (docs/physics.md, time step): C_f / Omega_K about each star."""
import numpy as np
import pytest

from lmcb.engine.particles import Particles
from lmcb.engine.physics.external import orbital_timestep
from lmcb.engine.scheme import Physics
from lmcb.engine.simulation import Simulation


def test_orbital_timestep_is_the_shorter_kepler_time_of_the_two_stars():
    rng = np.random.default_rng(3)
    pos = rng.uniform(-1.5, 1.5, size=(500, 3))
    m1, m2, d, c = 0.6, 0.4, 1.0, 0.25
    r1 = np.linalg.norm(pos, axis=1)
    r2 = np.linalg.norm(pos - [d, 0, 0], axis=1)
    expected = c * min(np.sqrt(r1**3 / m1).min(), np.sqrt(r2**3 / m2).min())
    assert orbital_timestep(pos, 500, m1, m2, d, c) == pytest.approx(expected, rel=1e-14)
    assert orbital_timestep(pos, 500, m1, 0.0, 0.0, c) == pytest.approx(c * np.sqrt(r1**3 / m1).min(), rel=1e-14)


def test_a_large_h_particle_beside_the_primary_is_held_to_its_orbit():
    """h = 0.1 at r = 0.012 (ASPH's cap beside R_in): the force step C_f sqrt(h/|a|) would allow
    C_f sqrt(h r^2 / M1) = 2.9x the orbital step; the orbital limit binds and a circular orbit then
    keeps its Jacobi constant over one orbit (25 steps; measured 1.7e-5, radius 3.9e-4 off; the
    bounds are ~10x that, the leapfrog's O((Omega dt)^2) error at Omega dt = 0.25)."""
    ph = Physics(kernel="cubic", dissipation="none", gamma=1.1, binary=(0.5, 0.5, 1.0))
    p = Particles(1, effects=ph.effects())
    r = 0.012
    v = np.sqrt(0.5 / r) - r  # Keplerian about the primary, seen in the frame rotating at Omega = 1
    p.add([[r, 0, 0]], [[0, v, 0]], 1e-20, 0.1, 1e-15, 1e-6)
    sim = Simulation(ph, p)
    e0 = sim.totals()["energy"]
    dt = sim.next_dt()
    assert sim.dt_limiter == "orbital"
    assert dt == pytest.approx(ph.c_force * np.sqrt(r**3 / 0.5), rel=1e-12)
    period = 2 * np.pi / (np.sqrt(0.5 / r**3) - 1.0)
    sim.advance_to(period)
    assert abs(sim.totals()["energy"] / e0 - 1) < 2e-4
    assert np.hypot(*sim.p.pos[0, :2]) == pytest.approx(r, rel=4e-3)
