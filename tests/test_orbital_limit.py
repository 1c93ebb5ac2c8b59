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


@pytest.mark.parametrize("length", ["own", "pair"])
def test_pair_step_length_is_the_smallest_pair_h(length):
    """time.step_length: own keeps h_i as the limits' length; pair takes min(h_i, min_j h_ij),
    h_ij = (h_i + h_j)/2 over i's neighbours: a large-h particle among small-h ones is held to
    the scale its pairs act on."""
    from conftest import make_particles
    from lmcb.engine.scheme import Scheme

    rng = np.random.default_rng(4)
    pos = np.vstack([rng.uniform(-0.5, 0.5, (300, 3)), rng.uniform(-0.1, 0.1, (300, 3))])  # a dense core
    ph = Physics(kernel="cubic", adaptive="asph", dissipation="av", step_length=length, asph_h_max=0.6)
    p = make_particles(ph, pos, h=0.2, mass=1.0 / 600)
    scheme = Scheme(ph, capacity=p.capacity)
    for _ in range(3):  # h from the last density (C.5), as in a run
        scheme.derivatives(p)
    n, h = p.n, p.h[: p.n]
    nbr, nnb = scheme.neighbours.nbr, scheme.neighbours.nnb
    pair_h = np.array([min([h[i]] + [0.5 * (h[i] + h[j]) for j in nbr[i, : nnb[i]]]) for i in range(n)])
    assert np.ptp(h) > 0.2 * h.mean()  # the sizes vary, so the two lengths differ
    expected = pair_h if length == "pair" else h
    assert np.allclose(p.hdt[:n], expected, rtol=1e-14)
    assert (pair_h < h).sum() > n // 4


@pytest.mark.parametrize("c_orbit", [None, 0.03125])
def test_orbital_factor_is_its_own_key_and_defaults_to_the_force_factor(c_orbit):
    """time.c_orbit sets the orbital limit's factor alone (the force step keeps c_force); unset, the
    limit takes c_force. A circular orbit at 1/8 the factor keeps its Jacobi constant at least 64x
    better, the leapfrog's O((Omega dt)^2) (measured 1.7e-5 at 0.25 and 4e-13 at 1/32; the bounds are
    ~10x 1.7e-5 and 10x 1.7e-5 / 64)."""
    ph = Physics(kernel="cubic", dissipation="none", gamma=1.1, binary=(0.5, 0.5, 1.0), c_orbit=c_orbit)
    assert ph.orbit_factor == (ph.c_force if c_orbit is None else c_orbit)
    p = Particles(1, effects=ph.effects())
    r = 0.012
    p.add([[r, 0, 0]], [[0, np.sqrt(0.5 / r) - r, 0]], 1e-20, 0.1, 1e-15, 1e-6)
    sim = Simulation(ph, p)
    e0 = sim.totals()["energy"]
    assert sim.next_dt() == pytest.approx(ph.orbit_factor * np.sqrt(r**3 / 0.5), rel=1e-12)
    assert sim.dt_limiter == "orbital"
    sim.advance_to(2 * np.pi / (np.sqrt(0.5 / r**3) - 1.0))
    assert abs(sim.totals()["energy"] / e0 - 1) < (2e-4 if c_orbit is None else 3e-6)


def test_orbital_factor_out_of_range_is_refused_with_its_key():
    from lmcb.engine import scene as scene_mod

    with pytest.raises(ValueError, match="c_orbit"):
        Physics(c_orbit=0.0)
    base = {"name": "x", "dimension": 3, "physics": {"kernel": "cubic"}, "time": {"t_end": 1.0, "c_orbit": 1.5},
            "initial_conditions": {"type": "empty"}}
    with pytest.raises(scene_mod.SceneError, match="time.c_orbit"):
        scene_mod.validate(base)
