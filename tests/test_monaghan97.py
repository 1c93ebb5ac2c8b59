"""Monaghan's (1997) signal-velocity viscosity, `monaghan97` (B.14-B.16, SPEC §4), against known answers.

All runs are the 1D periodic Sod tube of experiments/scenes/sod.yaml (one compiled variant), with the
exact Riemann solution of lmcb.exact (Toro ch. 4) as the reference.
"""
import numpy as np
import pytest

from lmcb.exact import riemann
from lmcb.analysis.verification import sod_errors
from lmcb.engine.particles import Particles
from lmcb.engine.run import run_scene
from lmcb.engine.scheme import Physics, Scheme
from lmcb.engine.snapshots import list_snapshots, read_snapshot

from conftest import SCENES


def _energy(path):
    f = read_snapshot(path)["fields"]
    return float(np.sum(f["Masses"] * (f["InternalEnergy"] + 0.5 * np.sum(f["Velocities"] ** 2, axis=1))))


def test_sod_l1_errors_beside_av_and_energy(tmp_path):
    """Sod (gamma = 1.4, 400 per unit length, t = 0.2): L1(rho) reported beside `av`'s.

    Measured: monaghan97 (K = 1) 0.00584, av 0.00588 (K = 0.5: 0.00479). The bound 0.008 is the Sod
    test's own bound at this resolution with the same margin (tests/test_sod.py: ~2x the measured
    error at 800 per length), and within 1.3x of av catches a scheme that smears the shock more.
    Total energy: sum m (eps + v^2/2) changes by 3e-6 over the run (av: 4.6e-4), the leapfrog's error
    (the pair forms conserve it exactly); 1e-4 leaves a margin of 30.
    """
    errors, drift = {}, {}
    for diss in ("av", "monaghan97"):
        out = tmp_path / diss
        record = run_scene(SCENES / "sod.yaml", out, overrides=[("physics.dissipation", diss)])
        assert record["status"] == "completed", record["error"]
        snaps = list_snapshots(out)
        errors[diss] = sod_errors(snaps[-1])
        drift[diss] = abs(_energy(snaps[-1]) - _energy(snaps[0])) / _energy(snaps[0])
    print("Sod L1(rho): av %.4g, monaghan97 %.4g; energy drift av %.2g, monaghan97 %.2g"
          % (errors["av"]["L1_rho"], errors["monaghan97"]["L1_rho"], drift["av"], drift["monaghan97"]))
    m97 = errors["monaghan97"]
    assert m97["finite"] and m97["min_eint"] > 0.0
    assert m97["L1_rho"] < 0.008
    assert m97["L1_rho"] < 1.3 * errors["av"]["L1_rho"]
    assert m97["L1_v"] < 1.3 * errors["av"]["L1_v"] and m97["L1_p"] < 1.3 * errors["av"]["L1_p"]
    assert drift["monaghan97"] < 1e-4


def test_head_on_collision_heats_to_the_rankine_hugoniot_state(tmp_path):
    """Two cold streams (rho = 1, v = +-1, p = 1e-4: Mach 84) collide at x = 0; the shocked gas at rest
    must have the exact Riemann solution's eps (strong-shock limit v^2/2 = 0.5) and rho (6 for 1.4).

    Every particle's eps near the collision may only rise (shock heating, no expansion), and the thermal
    energy gained is the kinetic energy lost. Measured with K = 1: eps 0.4999-0.5013 and rho 5.995
    (sd 0.002) on 0.02 < |x| < 0.08 at t = 0.5; tolerance 1 % for the median, 3 % for the extremes
    (the contact's wall heating is excluded by |x| > 0.02). With K = 0.5 the same run fails: the
    streams interpenetrate in clumps, eps from 0.35 to 3.2 (docs/physics.md).
    """
    out = tmp_path / "collision"
    p0 = 1e-4
    record = run_scene(SCENES / "sod.yaml", out, overrides=[
        ("physics.dissipation", "monaghan97"), ("time.t_end", 0.5), ("output.dt_snapshot", 0.5),
        ("initial_conditions.left", {"rho": 1.0, "p": p0, "v": 1.0}),
        ("initial_conditions.right", {"rho": 1.0, "p": p0, "v": -1.0}),
        ("initial_conditions.h_factor", 1.5)])
    assert record["status"] == "completed", record["error"]
    first, last = list_snapshots(out)[0], list_snapshots(out)[-1]
    f0, f = read_snapshot(first)["fields"], read_snapshot(last)["fields"]
    eps0 = p0 / (0.4 * 1.0)
    x = f["Coordinates"][:, 0]
    # Heating >= 0 for every particle of the collision. The periodic tube's other end, x = +-1, is
    # where the streams separate: their tails, at |x| = 0.5 by t = 0.5, cool in a rarefaction.
    assert np.all(f["InternalEnergy"][np.abs(x) < 0.4] >= eps0 * (1.0 - 1e-12))
    shocked = (np.abs(x) > 0.02) & (np.abs(x) < 0.08)
    exact = riemann.sample(x[shocked], 0.5, left=(1.0, 1.0, p0), right=(1.0, -1.0, p0), gamma=1.4, x0=0.0)
    eps_exact = exact["p"] / (0.4 * exact["rho"])
    eps = f["InternalEnergy"][shocked]
    assert np.median(eps) == pytest.approx(np.median(eps_exact), rel=0.01)
    assert np.all(np.abs(eps / eps_exact - 1.0) < 0.03)
    assert np.median(f["Density"][shocked]) == pytest.approx(np.median(exact["rho"]), rel=0.01)

    def parts(fields):
        m = fields["Masses"]
        return np.sum(m * fields["InternalEnergy"]), np.sum(m * 0.5 * np.sum(fields["Velocities"] ** 2, axis=1))

    th0, ke0 = parts(f0)
    th, ke = parts(f)
    assert th > th0 and ke < ke0
    # Energy budget: the leapfrog's error (measured 4e-4 of the total at Mach 84); 2e-3 bound.
    assert abs((th + ke) - (th0 + ke0)) / (th0 + ke0) < 2e-3


def _approaching_pairs():
    """A 1D periodic lattice with a random velocity field: many approaching and receding pairs."""
    n = 64
    rng = np.random.default_rng(3)
    ph = Physics(dim=1, dissipation="monaghan97", periodic=True, box_lo=(-1, 0, 0), box_hi=(1, 1, 1), gamma=1.4)
    x = -1.0 + (np.arange(n) + 0.5) * (2.0 / n)
    pos = np.zeros((n, 3))
    pos[:, 0] = x
    vel = np.zeros((n, 3))
    vel[:, 0] = rng.normal(0.0, 1.0, n)
    p = Particles(n, effects=ph.effects())
    p.add(pos, vel, rng.uniform(0.5, 1.5, n) * 2.0 / n, 2.5 * 2.0 / n, 1.0, rng.uniform(0.5, 1.5, n))
    p.vpred[:n] = p.vel[:n]
    p.epred[:n] = p.eint[:n]
    return ph, p


def test_pair_terms_conserve_momentum_and_energy_and_heat():
    """One evaluation on a random velocity field: sum m a = 0 and sum m (v.a + deps/dt) = 0 to
    round-off (the pair forms are antisymmetric), and the dissipative heating is >= 0 for every
    particle (it is (1/2) sum_j m_j Pi_ij v_ij.grad W_ij with Pi_ij >= 0).

    The heating is the difference to `none` on the same state: the p/rho^2 terms are identical, so the
    difference is Pi's own. Bounds 1e-13 of the summed magnitudes: ~1e-16 per term over 64 x 10 terms.
    """
    ph, p = _approaching_pairs()
    n = p.n
    sc = Scheme(ph, capacity=p.capacity)
    sc.derivatives(p)
    m = p.mass[:n]
    acc, de = p.acc[:n, 0].copy(), p.deint[:n].copy()
    power = m * (p.vpred[:n, 0] * acc + de)
    assert abs(np.sum(m * acc)) < 1e-13 * np.sum(np.abs(m * acc))
    assert abs(np.sum(power)) < 1e-13 * np.sum(np.abs(m * p.vpred[:n, 0] * acc))
    # Courant signal speed: at least c_i + c_j of the neighbours (B.16), so >= 2 min(c).
    assert np.all(p.vsig[:n] >= 2.0 * p.cs[:n].min() * (1 - 1e-12))
    ph0 = Physics(dim=1, dissipation="none", periodic=True, box_lo=(-1, 0, 0), box_hi=(1, 1, 1), gamma=1.4)
    _, q = _approaching_pairs()
    Scheme(ph0, capacity=q.capacity).derivatives(q)
    heating = de - q.deint[:n]
    assert np.all(heating >= -1e-12 * np.abs(de).max())
    assert np.sum(heating > 0) > n // 2
