"""Werf with the refinements in sparse neighbourhoods and in the binary scene (docs/physics.md,
"`refine` (A.37, A.39) and Werf's self weight").

The Werf runs of the binary died within the first orbit: particles of the stream whose only
neighbours sat in the kernel's Gaussian tail had their Shepard sum S_i (A.37) fall to 1e-3 ... 1e-15,
the normalised divergence -D_i/S_i then drove their continuity density to 1e-24 (rho_inj = 2.5e-15)
and the normalised pressure gradient (A.39) divided by rho_i and S_i accelerated them to 1e15. The
Shepard sum now keeps its j = i term, Werf's weight over the particle's own volume, erf(a_i/h).
"""
import math

import numpy as np
import pytest

from lmcb.study.grid import Grid
from lmcb.engine.kernels import erf_self_weight, get_kernel
from lmcb.engine.particles import Particles
from lmcb.engine.run import Run, units_of_scene
from lmcb.engine.scheme import Physics
from lmcb.engine.simulation import Simulation

from conftest import GRID_FILE


def _lattice_shepard_sum(spacing, dim):
    """Sum over j != i of V_j W_ij on a cubic lattice, h = 1 (the Werf sum without its self term)."""
    k = int(4 / spacing) + 1
    g = np.arange(-k, k + 1) * spacing
    r = np.sqrt(sum(x**2 for x in np.meshgrid(*([g] * dim)))).ravel()
    r = r[(r > 0) & (r < 4)]
    return spacing**dim * float(get_kernel("erf").w(r, 1.0, dim).sum())


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_werf_self_weight_completes_the_partition_of_unity(dim):
    """sum_j V_j W_ij = 1 (A.21) needs the j = i term: Werf's weight inside the particle's own ball,
    erf(a/h). Measured in 3D: the neighbours alone give 0.29 at spacing h (the injection lattice),
    0.61 at h/2; with the self weight 0.909 and 0.950, converging to 1."""
    previous = 0.0
    for spacing in (1.0, 0.5, 0.25):
        neighbours = _lattice_shepard_sum(spacing, dim)
        total = neighbours + erf_self_weight(spacing**dim, 1.0, dim)
        assert 0.9 < total < 1.0 and total > previous
        previous = total
    assert _lattice_shepard_sum(1.0, dim) < 0.45  # what the Shepard sum was without it
    # The ball's radius: erf(a/h) with V = 2a, pi a^2, 4/3 pi a^3.
    volume = {1: 2 * 0.3, 2: math.pi * 0.3**2, 3: 4 / 3 * math.pi * 0.3**3}[dim]
    assert erf_self_weight(volume, 1.0, dim) == pytest.approx(math.erf(0.3), rel=1e-12)


def test_refined_werf_pair_drifting_apart_keeps_its_density():
    """A lone pair separating from h to beyond the 4h support (refine, continuity density).

    Before: div v = -D/S with S = V_j W_ij alone is v_r |W'|/W = v_r (2q + 2/q)/h, so rho followed
    W(r_ij) down the Gaussian tail, W(4h)/W(h) ~ 2e-8. Now S includes erf(a_i/h) ~ 0.6 and the
    density falls by what the pair's own kernel sum loses. Measured: rho/rho0 = 0.948 at 4.2 h;
    1.76e-8 without the self term."""
    h = 0.01
    ph = Physics(kernel="erf", dissipation="none", refine=True, gamma=5 / 3)
    p = Particles(2, effects=ph.effects())
    m, rho0 = 1e-6, 1e-6 / h**3  # rho0 = m / h^3: a lattice of spacing h
    p.add([[-0.5 * h, 0, 0], [0.5 * h, 0, 0]], [[-0.5, 0, 0], [0.5, 0, 0]], m, h, rho0, 1e-6)
    sim = Simulation(ph, p, dt_max=2e-4)  # 0.02 h per step
    while np.linalg.norm(p.pos[0] - p.pos[1]) < 4.2 * h and sim.step_count < 10000:
        sim.step()
    assert np.linalg.norm(p.pos[0] - p.pos[1]) >= 4.2 * h
    assert np.all(p.rho[:2] > 0.9 * rho0) and np.all(p.rho[:2] <= rho0)
    assert np.allclose(p.vel[:2, 0], [-0.5, 0.5], rtol=1e-6)  # equal pressures: no A.39 force


def test_refined_werf_particle_at_the_edge_of_a_dense_pair_is_not_blown_away():
    """A dilute particle at 3.9 h from a pair 1e7 times denser (the configuration that blew up at
    t = 0.9755 of the quick case with a gradient normalised by the tail alone: |a| = 3.8e8, v = 4.7e3).
    Its kernel is empty but for the pair's tail: the A.39 force is the tail's, divided by S_i ~ erf(a_i/h).
    Measured: |a| = 4.8e-8; 2.8e6 with S_i = sum_j V_j W_ij ~ 1e-17 alone."""
    h = 0.01
    ph = Physics(kernel="erf", dissipation="none", refine=True, gamma=1.1)
    p = Particles(3, effects=ph.effects())
    m = 2.5e-21
    p.add([[0.0, 0, 0], [3.9 * h, 0.3 * h, 0], [3.9 * h, -0.3 * h, 0]], np.zeros((3, 3)), m, h,
          np.array([2.3e-17, 3.9e-10, 3.9e-10]), 2e-3)
    sim = Simulation(ph, p)
    # |a| of the dilute particle; the pair's own sound speed is 0.015 and its p/rho/h is ~ 0.02.
    i = int(np.flatnonzero(p.ids[:3] == 0)[0])
    assert np.linalg.norm(p.acc[i]) < 1e-3
    assert np.isfinite(p.acc[:3]).all()


# -- the binary scene at the smoke resolution (a single native site, delta = h = 0.02, t_end = 3) --
@pytest.mark.parametrize("case_id", ["erf-const-av-g1.1-inviscid", "erf-const-av-refine-g1.1-inviscid"])
def test_werf_binary_smoke_case_completes(case_id, tmp_path):
    """The stream from L1 for half an orbit. Measured (t = 3, 39 particles, ~1840 steps): the
    refined case, which failed at t = 0.60 (dt 7e-14, |a| 1.5e23), keeps rho within 0.9-1.8 rho_inj
    and closes its energy budget to 0.23 % (unrefined: 0.10 %)."""
    scene = Grid.load(GRID_FILE).scene(case_id, "smoke")
    record = Run(scene, tmp_path / case_id).execute()
    assert record["status"] == "completed", record.get("error")
    assert record["t_reached"] == pytest.approx(scene["time"]["t_end"])
    health = record["health"]
    assert health["nonfinite_events"] == 0
    rho_inj = units_of_scene(scene).density_from_cgs(scene["injection"]["rho_g_cm3"])
    assert health["min_density"] > 0.5 * rho_inj  # was 1e-24 with the tail-only Shepard sum
    assert health["min_internal_energy"] > 0.0
    assert health["energy_error"] < 0.01
    assert record["accounting"]["injected"]["count"] > 30


# -- the damped EoS's excess acts between approaching particles only (B.41; docs/physics.md) -------
def _three_particles(k):
    """B rushes at A (q = 1, speed 1); C, 3.5 h beyond A, drifts away from it (speed 0.1)."""
    from lmcb.engine.scheme import Scheme

    h = 0.01
    ph = Physics(kernel="erf", dissipation="eos_damping", eos_k=k, gamma=1.1)
    p = Particles(3, effects=ph.effects())
    p.add([[-h, 0, 0], [0, 0, 0], [3.5 * h, 0, 0]], [[1.0, 0, 0], [0, 0, 0], [0.1, 0, 0]], 1e-6, h, 1.0, 3e-3)
    p.vpred[:3] = p.vel[:3]
    p.epred[:3] = p.eint[:3]
    Scheme(ph, capacity=p.capacity).derivatives(p)
    o = np.argsort(p.ids[:3])  # B, A, C
    return p.exrho2[o], p.prho2[o], p.divv[o], p.acc[o], p.deint[o], p.vpred[o], p.mass[o]


def test_damped_excess_acts_between_approaching_particles_only():
    """A and B are compressed (their excess is ~1e3 times p); C expands, with no excess of its own.
    The receding pair A-C feels p only (C's acceleration and heating are those of K = 0): before,
    A's excess pushed C away out of thermal energy, which drove eps to zero or below in the binary
    (t = 0.558 and 18.527 of the quick case). The approaching pair A-B is repelled and heated, and
    sum m (eps + v^2/2) is conserved."""
    ex, pr, divv, acc, deint, v, m = _three_particles(2e3)
    _, _, _, acc0, deint0, _, _ = _three_particles(0.0)
    assert divv[0] < 0 and divv[1] < 0 < divv[2]
    assert ex[0] > 100 * pr[0] and ex[1] > 100 * pr[1] and ex[2] == 0.0
    assert np.allclose(acc[2], acc0[2], rtol=1e-12, atol=0) and deint[2] == pytest.approx(deint0[2], rel=1e-12)
    assert np.all(deint[:2] - deint0[:2] > 100 * np.abs(deint0[:2]))  # A and B heated
    assert acc[0, 0] < 100 * acc0[0, 0] < 0  # B pushed back far harder than by p alone
    va = np.einsum("ij,ij->i", v, acc)
    assert abs(np.sum(m * (va + deint))) < 1e-12 * np.sum(m * np.abs(va))
