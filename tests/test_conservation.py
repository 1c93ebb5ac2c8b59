"""An isolated 3D gas blob conserves momentum and angular momentum to round-off, and total
energy to the leapfrog's second order (SPEC §3).

The blob rotates, drifts and expands into vacuum with AV on, so every term of the momentum
and energy equations is exercised. The pair forces are antisymmetric, so momentum errors are
round-off of sums of O(N * neighbours) terms: 1e-13 relative to sum m|v| bounds them with
room for the ~1e-16 per-term error. Energy is conserved by the spatial discretisation
exactly, so its error is the time integrator's and must fall as dt^2.
"""
import numpy as np
import pytest

from lmcb.engine.ics import blob
from lmcb.engine.particles import Particles
from lmcb.engine.scheme import Physics
from lmcb.engine.simulation import Simulation

IC = {"type": "blob", "n": 1500, "radius": 0.5, "mass": 1.0, "eint": 0.05, "omega": [0.2, 0.0, 0.5],
      "v_bulk": [0.1, -0.05, 0.02], "centre": [0.0, 0.0, 0.0], "h_factor": 1.2, "seed": 4}


def _simulation(c_cfl=0.3, kernel="cubic", density=None, c_force=0.25, dissipation="av"):
    # Werf needs a lattice: random close pairs make its divergent kernel explode at once.
    ic = dict(IC, arrangement="lattice" if kernel == "erf" else "random")
    arrays = blob(ic, 3, 5 / 3)
    p = Particles(arrays["pos"].shape[0])
    p.add(arrays["pos"], arrays["vel"], arrays["mass"], arrays["h"], arrays["rho"], arrays["eint"])
    return Simulation(Physics(dim=3, kernel=kernel, gamma=5 / 3, c_cfl=c_cfl, c_force=c_force,
                                    density=density, dissipation=dissipation), p)


def _run(sim, t_end):
    sim.advance_to(t_end)
    return sim.totals()


@pytest.mark.parametrize("kernel", ["cubic", "wendland_c2", "erf"])
def test_momentum_and_angular_momentum_to_round_off(kernel):
    sim = _simulation(kernel=kernel)
    before = sim.totals()
    scale = float(np.sum(sim.p.mass[: sim.p.n] * np.linalg.norm(sim.p.vel[: sim.p.n], axis=1)))
    after = _run(sim, 1.0)
    assert sim.step_count > 10
    assert np.linalg.norm(after["momentum"] - before["momentum"]) / scale < 1e-13
    lscale = float(np.sum(sim.p.mass[: sim.p.n] * np.linalg.norm(np.cross(sim.p.pos[: sim.p.n], sim.p.vel[: sim.p.n]), axis=1)))
    assert np.linalg.norm(after["angular_momentum"] - before["angular_momentum"]) / lscale < 1e-12


def test_energy_error_is_second_order_in_dt():
    errors = []
    # Without AV the right-hand side is smooth (the AV switch on v_ij.r_ij < 0 is not), so
    # the asymptotic order shows at practical step sizes.
    for c_cfl in (0.2, 0.1, 0.05):
        sim = _simulation(c_cfl=c_cfl, c_force=c_cfl, dissipation="none")
        e0 = sim.totals()["energy"]
        errors.append(abs(_run(sim, 1.0)["energy"] - e0) / e0)
    # Halving dt must divide the error by about 4 (second order); 3 leaves room for the
    # step sizes not halving exactly (they follow the flow).
    assert errors[0] < 1e-2
    assert errors[0] / errors[1] > 3.0
    assert errors[1] / errors[2] > 3.0
