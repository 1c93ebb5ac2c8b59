"""Werf's divergent kernel at close range (SPEC §2): close pairs stay finite and apart, density
by continuity stays positive, and the merging option conserves mass, momentum and energy."""
import numpy as np
import pytest

from lmcb.engine.merging import PairMerging
from lmcb.engine.particles import Particles
from lmcb.engine.scheme import Physics
from lmcb.engine.simulation import Simulation

H = 0.01


def _pair(separation, speed, dissipation="av", effects=()):
    """Two particles of mass 1e-6, with the density the pair itself gives (self excluded, as Werf
    must): continuity then starts consistent with the kernel sum."""
    from lmcb.engine.kernels import get_kernel

    ph = Physics(kernel="erf", dissipation=dissipation, gamma=5 / 3)
    p = Particles(2, effects=ph.effects())
    x = 0.5 * separation
    rho = 1e-6 * float(get_kernel("erf").w(separation, H, 3))
    p.add([[-x, 0, 0], [x, 0, 0]], [[0.5 * speed, 0, 0], [-0.5 * speed, 0, 0]], 1e-6, H, rho, 1.0)
    return Simulation(ph, p, effects=effects)


def _energy(sim):
    t = sim.totals()
    return t["kinetic"] + t["thermal"]


def test_pair_released_at_rest_at_a_hundredth_of_h_separates():
    sim = _pair(0.01 * H, 0.0)
    e0 = _energy(sim)
    while sim.step_count < 20000 and np.linalg.norm(sim.p.pos[0] - sim.p.pos[1]) < 4 * H:
        sim.step()
    d = np.linalg.norm(sim.p.pos[0] - sim.p.pos[1])
    assert d >= 4 * H  # pushed apart past the kernel's reach
    assert np.all(np.isfinite(sim.p.vel[:2])) and np.all(sim.p.rho[:2] > 0) and np.all(sim.p.eint[:2] > 0)
    # An explosion from a near-singular start: 1.4 % measured with the pair-separation time step.
    assert abs(_energy(sim) - e0) / e0 < 0.03
    assert np.allclose(sim.p.vel[0], -sim.p.vel[1], atol=1e-12 * np.abs(sim.p.vel[:2]).max())  # momentum


@pytest.mark.parametrize("dissipation", ["av", "none"])
def test_head_on_pair_at_mach_20_stays_finite_and_apart(dissipation):
    """Measured: with AV the pair turns back at 1.9 h; without, the divergent kernel alone stops it
    at 0.58 h."""
    c = np.sqrt(5 / 3 * (2 / 3) * 1.0)  # eps = 1
    sim = _pair(2.0 * H, 20.0 * c, dissipation=dissipation)
    closest = np.inf
    bounced = False
    # Through the collision and back out to the starting separation (beyond it, the lone pair's
    # continuity density follows the kernel's Gaussian tail towards zero: not a fluid any more).
    while sim.step_count < 50000 and not (bounced and np.linalg.norm(sim.p.pos[0] - sim.p.pos[1]) > 2.0 * H):
        sim.step()
        d = np.linalg.norm(sim.p.pos[0] - sim.p.pos[1])
        closest = min(closest, d)
        bounced = bounced or sim.p.vel[0, 0] < 0
        assert sim.p.pos[0, 0] < sim.p.pos[1, 0]  # they never pass through each other
    assert bounced
    assert closest > 0.0
    assert np.all(np.isfinite(sim.p.vel[:2])) and np.all(sim.p.rho[:2] > 0) and np.all(sim.p.eint[:2] > 0)
    assert sim.p.vel[0, 0] < 0 < sim.p.vel[1, 0]  # bounced


def test_merging_conserves_mass_momentum_and_energy():
    ph = Physics(kernel="erf", dissipation="none")
    p = Particles(4, effects=ph.effects())
    rng = np.random.default_rng(1)
    pos = np.array([[0, 0, 0], [0.0002, 0.0001, 0], [0.02, 0, 0], [0.03, 0.01, 0]], float)
    vel = rng.normal(size=(4, 3))
    p.add(pos, vel, np.array([1.0, 2.0, 1.5, 1.0]) * 1e-6, H, np.array([1.0, 1.2, 0.9, 1.1]), np.array([1.0, 0.5, 2.0, 1.0]))
    merge = PairMerging(0.05)
    sim = Simulation(ph, p, effects=[merge])
    before = sim.totals()
    ids_before = set(p.ids[: p.n])
    assert merge.apply(sim) == 1
    after = sim.totals()
    assert p.n == 3 and set(p.ids[: p.n]) < ids_before and 0 in set(p.ids[: p.n])  # smaller id survives
    assert after["mass"] == pytest.approx(before["mass"], rel=1e-15)
    assert np.allclose(after["momentum"], before["momentum"], rtol=1e-14, atol=1e-20)
    assert after["energy"] == pytest.approx(before["energy"], rel=1e-14)
    com_before = (pos[:2] * np.array([1.0, 2.0])[:, None]).sum(0) / 3.0
    merged = np.flatnonzero(p.ids[: p.n] == 0)[0]
    assert np.allclose(p.pos[merged], com_before)
    assert p.eint[merged] > (1.0 * 1.0 + 2.0 * 0.5) / 3.0  # relative motion became heat
