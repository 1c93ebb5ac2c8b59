"""The viscous time step follows the pairs: vrate against the viscous Jacobian's stiffest mode.

The engine's leapfrog with a predicted velocity is stable on dv/dt = lambda v for |lambda| dt < 1
(``benchmarks/velocity_jacobian.py``; ``tests/test_benchmarks.py`` steps it across z = 1), and a
viscous particle's step is at most C_v / vrate_i (``lmcb.engine.step_loops.viscosity``). So the
step is stable where |lambda| <= max vrate: exact for one isolated pair, measured here on
periodic lattices. At fixed positions and energies without a dissipation, the accelerations
depend on the velocities through the viscous stress alone: dA/dv is the viscous operator.
"""
import sys

import numpy as np
import pytest
from scipy.sparse.linalg import eigs

from lmcb.engine.particles import Particles
from lmcb.engine.scheme import Physics
from lmcb.engine.simulation import Simulation

from conftest import ROOT

sys.path.insert(0, str(ROOT / "benchmarks"))

from velocity_jacobian import jacobian_operator  # noqa: E402

NU = 1e-3


def _state(kernel, pos, h, box=None, nu_bulk=0.0, seed=1):
    rng = np.random.default_rng(seed)
    periodic = box is not None
    ph = Physics(kernel=kernel, dissipation="none", viscosity="constant", nu_shear=NU, nu_bulk=nu_bulk,
                 periodic=periodic, box_lo=(0, 0, 0), box_hi=(box,) * 3 if periodic else (1, 1, 1), gamma=5 / 3)
    p = Particles(pos.shape[0], effects=ph.effects())
    p.add(pos, 1e-3 * rng.standard_normal(pos.shape), 1.0 / pos.shape[0], h, 1.0, 1e-10)
    sim = Simulation(ph, p)
    sim.scheme.derivatives(sim.p)
    return sim


def _lattice(kernel, n_side, h_over_spacing, jitter, nu_bulk=0.0):
    """A periodic unit cube of n_side^3 particles, each moved by up to ``jitter`` spacings per axis."""
    g = (np.arange(n_side) + 0.5) / n_side
    pos = np.column_stack([a.ravel() for a in np.meshgrid(g, g, g, indexing="ij")])
    pos = (pos + jitter / n_side * np.random.default_rng(1).uniform(-1, 1, pos.shape)) % 1.0
    return _state(kernel, pos, h_over_spacing / n_side, box=1.0, nu_bulk=nu_bulk)


def _stiffest(sim) -> float:
    op = jacobian_operator(sim)[0]
    start = np.random.default_rng(0).standard_normal(op.shape[0])
    return float(np.abs(eigs(op, k=3, which="LM", ncv=40, tol=1e-6, v0=start, return_eigenvectors=False)).max())


@pytest.mark.parametrize("kernel, nu_bulk", [("erf", 0.0), ("erf", 2 * NU), ("cubic", NU)])
def test_an_isolated_pair_decays_at_vrate_exactly(kernel, nu_bulk):
    """Two particles 0.7 h apart: v_j - v_i along r_ij decays at 4 ((4/3) nu_s + nu_b) a^2 (both
    gradients equal, both stresses act), a = (m/rho) |grad W|: the Jacobian's eigenvalue is -vrate
    to the central difference's accuracy (1e-6 relative perturbation: ~1e-8)."""
    h = 0.1
    sim = _state(kernel, np.array([[0.5, 0.5, 0.5], [0.5 + 0.7 * h, 0.5, 0.5]]), h, nu_bulk=nu_bulk)
    op = jacobian_operator(sim)[0]
    values = np.linalg.eigvals(np.column_stack([op.matvec(e) for e in np.eye(6)]))
    vrate = sim.p.vrate[:2]
    assert vrate[0] == pytest.approx(vrate[1], rel=1e-12)
    assert values.real.min() == pytest.approx(-vrate[0], rel=1e-6)
    assert np.abs(values.imag).max() < 1e-6 * vrate[0]
    # the transverse modes at 4 nu_s a^2, the centre of mass at 0
    transverse = vrate[0] * NU / ((4 / 3) * NU + nu_bulk)
    assert sorted(values.real)[1:3] == pytest.approx([-transverse, -transverse], rel=1e-6)
    assert np.abs(sorted(values.real)[3:]).max() < 1e-6 * vrate[0]


@pytest.mark.parametrize("kernel, n_side, h_over_spacing, jitter, nu_bulk, measured", [
    ("cubic", 7, 1.2, 0.0, 0.0, 0.984),
    ("cubic", 7, 1.2, 0.3, 0.0, 0.981),
    ("erf", 11, 1.2, 0.0, 0.0, 0.680),
    ("erf", 11, 1.2, 0.35, 0.0, 0.935),
    ("erf", 11, 1.2, 0.35, NU, 0.931),
])
def test_vrate_bounds_the_stiffest_viscous_mode_of_a_lattice(kernel, n_side, h_over_spacing, jitter, nu_bulk,
                                                             measured):
    """On regular and disordered periodic lattices the stiffest viscous mode stays below max vrate
    (measured ratios 0.47-0.98, ``measured`` here: a change of the operator or of vrate moves them),
    so C_v <= 1 keeps every mode inside the leapfrog's bound."""
    sim = _lattice(kernel, n_side, h_over_spacing, jitter, nu_bulk)
    ratio = _stiffest(sim) / sim.p.vrate[: sim.p.n].max()
    assert ratio <= 1.0
    assert ratio == pytest.approx(measured, abs=0.01)


def test_a_disordered_werf_lattice_is_stiffer_than_h2_over_nu_says():
    """Why the step follows the pairs: Werf's gradient grows as 1/q^3, so on a lattice jittered by
    0.35 spacings the stiffest mode reaches |lambda| hdt^2 / nu ~ 7 (hdt the nearer of h and the
    nearest neighbour, floored at q_min h): C_v hdt^2 / nu at C_v = 0.25 would step it at z ~ 1.8,
    outside the leapfrog's bound; the engine's step C_v / vrate keeps it at z <= C_v."""
    sim = _lattice("erf", 11, 1.2, 0.35)
    p, n = sim.p, sim.p.n
    stiffest = _stiffest(sim)
    assert stiffest * 0.25 * p.hdt[:n].min() ** 2 / NU > 1.5
    dt = sim.particle_dt(np.arange(n))
    assert stiffest * dt.min() <= sim.physics.c_visc
