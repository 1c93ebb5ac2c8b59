"""Thermal conduction (D.29-D.31, SPEC §6) against the heat kernel, with the engine's real step.

A periodic 1D tube at uniform density with a Gaussian bump of eps. The hydrodynamics stays on
(pressure forces, the leapfrog, every time-step limit), but eps is scaled down to 1e-8 so that the
pressure bump moves no particle measurably: the bump's pressure gradient accelerates particles by
~(gamma - 1) d eps/dx ~ 1e-7, i.e. they move by < 5e-8 (measured) = 1e-5 of the spacing over the run,
while diffusion (linear in eps, so the scale does not matter to it) doubles the bump's variance.
"""
import math

import numpy as np
import pytest

from lmcb.engine.particles import Particles
from lmcb.engine.scheme import Physics, Scheme
from lmcb.engine.simulation import Simulation

SIGMA0 = 0.05
EPS0 = 1e-8


def _tube(n, kappa=1e-3, c_cond=0.1, h_factor=2.0):
    """n particles on [0, 1), h = 2 dx (cubic: the lattice's second moment of the pair operator is 1
    to 1e-4 at h = 2 dx, 0.988 at 1.5 dx, which would leave a resolution-independent 1 % error)."""
    ph = Physics(dim=1, dissipation="none", conduction="constant", kappa=kappa, c_cond=c_cond, periodic=True,
                 box_lo=(0, 0, 0), box_hi=(1, 1, 1), gamma=5 / 3)
    dx = 1.0 / n
    pos = np.zeros((n, 3))
    pos[:, 0] = (np.arange(n) + 0.5) * dx
    eps = EPS0 * (1.0 + np.exp(-((pos[:, 0] - 0.5) ** 2) / (2 * SIGMA0**2)))
    p = Particles(n, effects=ph.effects())
    p.add(pos, np.zeros((n, 3)), dx, h_factor * dx, 1.0, eps)
    return Simulation(ph, p)


def _heat_kernel(x, t, kappa):
    """eps of the periodic heat equation from the Gaussian (images at +-1 included)."""
    s2 = SIGMA0**2 + 2 * kappa * t
    bump = sum(np.exp(-((x - 0.5 - k) ** 2) / (2 * s2)) for k in (-1, 0, 1))
    return EPS0 * (1.0 + SIGMA0 / math.sqrt(s2) * bump)


def test_gaussian_spreads_as_the_heat_kernel_and_converges():
    """Run until the variance has doubled (t = sigma0^2 / (2 kappa)). Max error relative to the bump:
    measured 3.6e-3, 8.9e-4, 2.2e-4 at 100, 200, 400 particles (h/sigma = 0.4, 0.2, 0.1): second order.
    Bounds: 1.5e-3 at 200 (1.7x measured), and each halving must gain >= 3 (second order gives 4)."""
    kappa = 1e-3
    errors = []
    for n in (100, 200, 400):
        sim = _tube(n, kappa)
        e_start = sim.totals()["energy"]
        sim.advance_to(SIGMA0**2 / (2 * kappa))
        p = sim.p
        exact = _heat_kernel(p.pos[: p.n, 0], sim.t, kappa)
        errors.append(np.max(np.abs(p.eint[: p.n] - exact)) / EPS0)
        assert sim.dt_limiter == "conduction" or sim.dt_limiter == "dt_max"
        # Particles stay put (the premise of the comparison): < 1e-4 of the spacing.
        assert np.max(np.abs(p.pos[: p.n, 0] - (np.arange(n) + 0.5) / n)) < 1e-4 / n
        # Total energy: the conduction conserves sum m eps exactly; what is left is the leapfrog's
        # error on the tiny pressure-driven motion (measured 8e-12 ... 4e-14 relative).
        assert abs(sim.totals()["energy"] - e_start) / e_start < 1e-10
    print("conduction max error / amplitude:", errors)
    assert errors[1] < 1.5e-3
    assert errors[0] / errors[1] > 3.0 and errors[1] / errors[2] > 3.0


def test_rate_signs_and_round_off_conservation():
    """deps/dt of the initial bump: cooling where eps'' < 0 (|x - 0.5| < sigma), heating in the wings,
    matching kappa eps'' within 1 % of its peak (measured 0.99 % at h/sigma = 0.2 ... the kernel's
    smoothing, O((h/sigma)^2)); and sum m deps/dt = 0 to round-off (measured 5e-17 of sum m |deps/dt|)."""
    kappa = 1e-3
    sim = _tube(200, kappa)
    p = sim.p
    x = p.pos[: p.n, 0] - 0.5
    g = np.exp(-(x**2) / (2 * SIGMA0**2))
    lap = kappa * EPS0 * g * (x**2 / SIGMA0**4 - 1 / SIGMA0**2)
    de = p.deint[: p.n]
    core, wings = np.abs(x) < 0.8 * SIGMA0, (np.abs(x) > 1.2 * SIGMA0) & (g > 1e-3)
    assert np.all(de[core] < 0) and np.all(de[wings] > 0)
    assert np.max(np.abs(de - lap)) < 0.015 * np.max(np.abs(lap))
    m = p.mass[: p.n]
    assert abs(np.sum(m * de)) < 1e-14 * np.sum(m * np.abs(de))


def test_explicit_limit_is_stable_and_binds():
    """The diffusion limit C_cond h^2 / kappa with C_cond = 0.1: stable (the lattice's fastest mode
    needs C < 0.375 here; measured onset of error growth at 0.4) and the limiting condition of the run."""
    sim = _tube(100, 1e-3)
    sim.step()
    assert sim.dt_limiter == "conduction"
    assert sim.last_dt == pytest.approx(0.1 * (2.0 / 100) ** 2 / 1e-3, rel=1e-12)


def test_viscous_mode_in_2d_gives_d29_diffusivity_and_the_laplacian():
    """2D (the pair operator's factor is 2 in every dimension): kappa = 3 (gamma - 1) nu (D.29 with the
    engine's EoS), and deps/dt = kappa lap(eps) of a Gaussian (sigma = 0.1) on a periodic lattice at
    rest, h = 2 dx. Max error relative to the peak rate, measured 3.1e-2 and 8.6e-3 at 64^2 and 128^2
    (h/sigma = 0.31, 0.16): second order. Bounds 1.2e-2 at 128^2 (1.4x measured), gain >= 3."""
    nu, gamma = 1e-3, 1.4
    ph = Physics(dim=2, dissipation="none", viscosity="constant", nu_shear=nu, nu_bulk=0.0,
                 conduction="viscous", periodic=True, box_lo=(0, 0, 0), box_hi=(1, 1, 1), gamma=gamma)
    kappa = 3 * (gamma - 1) * nu
    sigma = 0.1
    errors = []
    for n_side in (64, 128):
        g = (np.arange(n_side) + 0.5) / n_side
        X, Y = np.meshgrid(g, g, indexing="ij")
        pos = np.zeros((n_side**2, 3))
        pos[:, 0], pos[:, 1] = X.ravel(), Y.ravel()
        r2 = (pos[:, 0] - 0.5) ** 2 + (pos[:, 1] - 0.5) ** 2
        gauss = np.exp(-r2 / (2 * sigma**2))
        n = pos.shape[0]
        p = Particles(n, effects=ph.effects())
        p.add(pos, np.zeros((n, 3)), 1.0 / n, 2.0 / n_side, 1.0, 1.0 + gauss)
        p.vpred[:n] = 0.0
        p.epred[:n] = p.eint[:n]
        Scheme(ph, capacity=p.capacity).derivatives(p)
        assert np.allclose(p.kappa[:n], kappa, rtol=1e-14)
        lap = kappa * gauss * (r2 / sigma**4 - 2 / sigma**2)
        errors.append(np.max(np.abs(p.deint[:n] - lap)) / np.max(np.abs(lap)))
        assert abs(np.sum(p.mass[:n] * p.deint[:n])) < 1e-13 * np.sum(p.mass[:n] * np.abs(p.deint[:n]))
    print("2D conduction rate error / peak:", errors)
    assert errors[1] < 1.2e-2 and errors[0] / errors[1] > 3.0


def test_scene_keys_reach_the_engine():
    """physics.conduction and physics.monaghan97 of a scene file become the engine's Physics."""
    from lmcb.engine.run import physics_from_scene
    from lmcb.engine.scene import load_scene

    from conftest import SCENES

    scene = load_scene(SCENES / "sod.yaml", [("physics.conduction", {"model": "constant", "kappa": 2e-3,
                                                                     "c_cond": 0.05}),
                                             ("physics.dissipation", "monaghan97"),
                                             ("physics.monaghan97", {"k": 0.7, "beta": 2.0})])
    ph = physics_from_scene(scene)
    assert (ph.conduction, ph.kappa, ph.c_cond) == ("constant", 2e-3, 0.05)
    assert (ph.dissipation, ph.m97_k, ph.m97_beta) == ("monaghan97", 0.7, 2.0)
    assert ph.variant_constants()["CONDUCTION"] and "conduction" in ph.effects()
    off = physics_from_scene(load_scene(SCENES / "sod.yaml"))
    assert off.conduction == "none" and not off.variant_constants()["CONDUCTION"]
    assert "conduction" not in off.effects()
