"""Navier-Stokes viscosity, constant-nu mode (A.14-A.17, SPEC §6), against known answers."""
import math

import numpy as np
import pytest

from lmcb.engine.particles import Particles
from lmcb.engine.scheme import Physics
from lmcb.engine.simulation import Simulation

N_SIDE = 40
K = 2.0 * math.pi  # one wavelength across the unit box


def _shear_flow(nu=1e-3, amplitude=0.01, bulk=0.0):
    """v_x = A sin(k y) in a periodic unit cube (lattice), uniform density, nearly no pressure.

    Nearly pressure-free on purpose: a shearing SPH lattice under pressure resists like a solid
    (measured: with p = 2/3 the wave's amplitude grows 14 % in 0.5 time units at nu -> 0), a
    lattice artefact that would mask the viscous decay.
    """
    g = (np.arange(N_SIDE) + 0.5) / N_SIDE
    X, Y, Z = np.meshgrid(g, g, g, indexing="ij")
    pos = np.column_stack([X.ravel(), Y.ravel(), Z.ravel()])
    vel = np.zeros_like(pos)
    vel[:, 0] = amplitude * np.sin(K * pos[:, 1])
    ph = Physics(dissipation="none", viscosity="constant", nu_shear=nu, nu_bulk=bulk, periodic=True,
                 box_lo=(0, 0, 0), box_hi=(1, 1, 1), gamma=5 / 3)
    n = pos.shape[0]
    p = Particles(n, effects=ph.effects())
    p.add(pos, vel, 1.0 / n, 1.2 / N_SIDE, 1.0, 1e-8)
    return Simulation(ph, p)


def test_shear_heating_is_positive_and_matches_the_analytic_rate():
    """Heating per unit mass nu (dv_x/dy)^2 = nu A^2 k^2 cos^2(k y): the SPH rate, summed over the
    box, within 5 % (the kernel's smoothing of a wave with k h = 0.31 costs ~2 %)."""
    nu, a = 1e-3, 0.01
    sim = _shear_flow(nu, a)
    p = sim.p
    heat = p.vheat[: p.n]
    assert np.all(heat >= 0.0)
    exact = nu * (a * K * np.cos(K * p.pos[: p.n, 1])) ** 2
    assert heat.sum() == pytest.approx(exact.sum(), rel=0.05)
    assert np.corrcoef(heat, exact)[0, 1] > 0.99


def test_shear_wave_decays_at_the_viscous_rate_and_energy_is_conserved():
    """v_x amplitude decays as exp(-nu k^2 t) (the exact solution of the linearised equations);
    the kinetic energy lost is the heat gained."""
    nu, a = 2e-3, 0.01
    sim = _shear_flow(nu, a)
    p = sim.p
    e0 = sim.totals()["energy"]
    t_end = 0.5 / (nu * K * K)  # the amplitude falls by e^-0.5
    sim.advance_to(t_end)
    s = np.sin(K * p.pos[: p.n, 1])
    amp = 2.0 * np.mean(p.vel[: p.n, 0] * s)
    measured_rate = -math.log(amp / a) / t_end
    assert measured_rate == pytest.approx(nu * K * K, rel=0.05)
    kinetic0 = 0.25 * a * a  # mean of (A sin)^2 / 2 over the box, unit mass
    assert abs(sim.totals()["energy"] - e0) / kinetic0 < 1e-3
    assert np.all(p.vheat[: p.n] >= 0.0)


def test_viscous_off_variant_never_runs_the_stress():
    """The viscosity pair term is compiled in only when the scene has viscosity."""
    from lmcb.engine.scheme import Scheme

    for visc, expect in (("constant", True), ("none", False)):
        sim = _shear_flow()
        ph = Physics(dissipation="none", viscosity=visc, nu_shear=1e-3 if visc == "constant" else 0.0,
                     periodic=True, box_lo=(0, 0, 0), box_hi=(1, 1, 1), count_effects=True)
        scheme = Scheme(ph, capacity=sim.p.capacity)
        p = Particles(sim.p.n, effects=ph.effects())
        p.add(sim.p.pos[: sim.p.n], sim.p.vel[: sim.p.n], 1.0 / sim.p.n, sim.p.h[0], 1.0, 1.0)
        scheme.derivatives(p)
        assert (scheme.counters[: p.n, 3].sum() > 0) == expect


def test_mixing_length_and_d13_coefficient_on_analytic_fields():
    """D.11 on fields with known length scales, and D.13's value (SPEC §6).

    A density and pressure falling as exp(-x / lam) with a uniform velocity: rho/|grad rho| =
    p/|grad p| = lam (the velocity terms have zero denominators and drop out); clipped to
    [h, L]. Then nu = M [N_A rho0 s r0 / mu] rho l^2 c_s.
    """
    from lmcb.engine.scheme import Physics, Scheme
    from lmcb.engine.units import PAPER_UNITS

    lam = 0.3
    g = (np.arange(30) + 0.5) / 30 - 0.5
    X, Y, Z = np.meshgrid(g, g, g, indexing="ij")
    pos = np.column_stack([X.ravel(), Y.ravel(), Z.ravel()])
    bracket = PAPER_UNITS.viscosity_bracket(1.0)
    ph = Physics(dissipation="none", viscosity="turbulent", ns_m_shear=2e-5, ns_m_bulk=1e-5,
                 ns_bracket_per_m=bracket, gamma=1.1)
    rho = np.exp(-pos[:, 0] / lam)
    p = Particles(pos.shape[0], effects=ph.effects())
    p.add(pos, np.tile([0.2, 0.0, 0.0], (pos.shape[0], 1)), rho / 30**3, 1.2 / 30, rho, 1.0)
    p.vpred[: p.n] = p.vel[: p.n]
    p.epred[: p.n] = p.eint[: p.n]
    Scheme(ph, capacity=p.capacity).derivatives(p)
    inner = np.max(np.abs(p.pos[: p.n]), axis=1) < 0.5 - 2.5 * 1.2 / 30
    ell = p.mixlen[: p.n][inner]
    # The SPH gradient of an exponential on this lattice (h = 0.04 = 0.13 lam) is good to ~1 %.
    assert np.allclose(ell, lam, rtol=0.03)
    expected = 2e-5 * bracket * p.rho[: p.n][inner] * ell**2 * p.cs[: p.n][inner]
    assert np.allclose(p.nu_s[: p.n][inner], expected, rtol=1e-12)
    assert np.allclose(p.nu_b[: p.n][inner], 0.5 * expected, rtol=1e-12)
    assert bracket == pytest.approx(6.022e23 * 3.978 * math.pi * (5.29e-9) ** 2 * 1e11, rel=2e-3)
    # Clipping: a larger lambda than L = 1 is cut to L.
    assert np.all(p.mixlen[: p.n] <= 1.0) and np.all(p.mixlen[: p.n] >= p.h[: p.n] - 1e-15)
