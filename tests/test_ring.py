"""The viscous Keplerian ring against Lynden-Bell & Pringle (SPEC §9, issue 5).

experiments/scenes/ring.yaml: 2D, point mass, nu = 2.5e-4, equal-mass particles with ASPH h,
nearly isothermal gas (gamma = 1 + 1e-4, c_s^2 = 2e-4), started from the LBP profile at
tau = 0.008. Measured at spacing 0.014 (5064 particles, ~45 s on a shared core; the numbers of
benchmarks/ring_diag.py): L1(Sigma)/M = 0.055 at tau = 0.016 and 0.068 at tau = 0.064, second
moment 1.02 and 0.87 of the exact one. Sigma is each particle's mass spread over its own radial
size sqrt(m/rho): a plain histogram aliases the rings of particles against the bins (0.20 at
tau = 0.016 for the same run). docs/physics.md has the causes of the former 0.15 / 0.30.
"""
import numpy as np
import pytest
from scipy.integrate import quad

from lmcb.exact.lbp import radial_velocity, surface_density
from lmcb.engine.run import run_scene
from lmcb.engine.snapshots import list_snapshots, read_snapshot

from conftest import SCENES

EDGES = np.linspace(0.3, 1.9, 41)
CENTRES = 0.5 * (EDGES[1:] + EDGES[:-1])
NU = 2.5e-4


@pytest.mark.parametrize("tau", [0.004, 0.016, 0.064])
def test_lbp_solution_conserves_mass_and_spreads(tau):
    mass = quad(lambda r: 2 * np.pi * r * surface_density(r, tau), 0.0, 6.0, limit=400)[0]
    assert mass == pytest.approx(1.0, abs=1e-6)
    # Inner gas drifts in, outer gas out (the ring spreads), about a radius that moves out with tau.
    assert radial_velocity(0.7, tau, 1e-3) < 0 < radial_velocity(1.5, tau, 1e-3)


def _sigma(r, m, w):
    """Sigma in EDGES' bins, each particle's mass spread evenly over [r - w/2, r + w/2]."""
    lo, hi = r - 0.5 * w, r + 0.5 * w
    frac = np.clip(np.minimum(hi[:, None], EDGES[None, 1:]) - np.maximum(lo[:, None], EDGES[None, :-1]), 0, None)
    return (m[:, None] * frac / w[:, None]).sum(0) / (2 * np.pi * CENTRES * np.diff(EDGES))


def _profile(path):
    snap = read_snapshot(path)
    f = snap["fields"]
    tau = 0.008 + 12 * NU * snap["header"]["Time"]
    r = np.hypot(f["Coordinates"][:, 0], f["Coordinates"][:, 1])
    m = f["Masses"]
    sigma = _sigma(r, m, np.sqrt(m / f["Density"]))
    exact = 1e-3 * surface_density(CENTRES, tau)
    return tau, float(np.sum(np.abs(sigma - exact)) / np.sum(exact)), float(np.sum(m * (r - 1) ** 2) / m.sum()), m.sum()


def _moment(tau):
    return quad(lambda x: 2 * np.pi * x * surface_density(x, tau) * (x - 1) ** 2, 0.05, 3.0, limit=400)[0]


def test_ring_spreads_as_lynden_bell_pringle(tmp_path):
    run = run_scene(SCENES / "ring.yaml", tmp_path)
    assert run["status"] == "completed"
    rows = [_profile(p) for p in list_snapshots(tmp_path)]
    taus, l1, var, mass = map(np.array, zip(*rows))
    assert l1[0] < 0.03                                  # the sampled start (measured 0.018)
    k016 = int(np.argmin(np.abs(taus - 0.016)))
    assert taus[k016] == pytest.approx(0.016) and taus[-1] == pytest.approx(0.064)
    assert l1[k016] < 0.10                               # measured 0.055
    assert l1[-1] < 0.10                                 # measured 0.068
    assert np.all(np.diff(var) > 0)                      # it spreads
    assert var[k016] == pytest.approx(_moment(0.016), rel=0.05)   # measured +1.9 %
    assert var[-1] == pytest.approx(_moment(0.064), rel=0.2)      # measured -13 % (the wings are sparse)
    assert np.allclose(mass, mass[0], rtol=1e-14)        # no particle lost
    assert run["health"]["min_internal_energy"] > 0


def test_ring_with_block_steps_spreads_as_the_global_step(tmp_path):
    """Block steps (L = 3) on the viscous ring: the viscous stress of a particle not evaluated at a
    tick is that of its last evaluation, kept with it through re-sorts. Measured: the L1 profile
    error 0.0556 at tau = 0.016 and 0.0713 at 0.064 (the global step: 0.0554 and 0.0675), the second
    moment within 0.1 % of the global step's, energy budget 0.0079 both, 0.93 of the particle-steps
    (the ring's limits are alike everywhere). Bounds: those of the global step's test above."""
    run = run_scene(SCENES / "ring.yaml", tmp_path, overrides=[("time.block_levels", 3)])
    assert run["status"] == "completed", run["error"]
    rows = [_profile(p) for p in list_snapshots(tmp_path)]
    taus, l1, var, mass = map(np.array, zip(*rows))
    k016 = int(np.argmin(np.abs(taus - 0.016)))
    assert l1[k016] < 0.10 and l1[-1] < 0.10
    assert var[k016] == pytest.approx(_moment(0.016), rel=0.05)
    assert var[-1] == pytest.approx(_moment(0.064), rel=0.2)
    assert np.allclose(mass, mass[0], rtol=1e-14)
    assert run["health"]["min_internal_energy"] > 0 and run["health"]["energy_error"] < 0.02
