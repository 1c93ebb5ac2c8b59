"""The paper's physics options against known answers (SPEC §4-5): ASPH, Balsara, Morris-Monaghan,
damped EoS, refinements, XSPH, Shepard density."""
import math

import numpy as np
import pytest

from lmcb.analysis.verification import sod_errors
from lmcb.engine.physics.eos_damping import damped_pressure, damping_factor
from lmcb.engine.physics.switches import balsara_switch
from lmcb.engine.run import run_scene
from lmcb.engine.scheme import Physics, Scheme
from lmcb.engine.simulation import Simulation
from lmcb.engine.snapshots import list_snapshots, read_snapshot

from conftest import SCENES
from conftest import make_particles as _particles


def _lattice(n_side, box=1.0, centred=True):
    g = (np.arange(n_side) + 0.5) / n_side * box - (0.5 * box if centred else 0.0)
    X, Y, Z = np.meshgrid(g, g, g, indexing="ij")
    return np.column_stack([X.ravel(), Y.ravel(), Z.ravel()])


# -- ASPH (C.5) ---------------------------------------------------------------------------------
def test_asph_neighbour_count_on_a_uniform_lattice():
    """Uniform (jittered) periodic lattice: once h has adapted, the neighbour count within 2h is
    N_p = 40 within ±15 % (median and mean; a perfect lattice would give its shell count, 32)."""
    ph = Physics(adaptive="asph", periodic=True, box_lo=(0, 0, 0), box_hi=(1, 1, 1), dissipation="none")
    rng = np.random.default_rng(2)
    pos = (_lattice(16, centred=False) + rng.uniform(-0.2, 0.2, (16**3, 3)) / 16) % 1.0
    p = _particles(ph, pos, h=0.03, rho=1.0, mass=1.0 / pos.shape[0])
    sim = Simulation(ph, p)
    for _ in range(4):  # h from the previous density, which itself depends on h
        sim.scheme.derivatives(p)
    nnb = p.nnb[: p.n]
    assert abs(np.median(nnb) - 40) <= 0.15 * 40 and abs(nnb.mean() - 40) <= 0.15 * 40, (np.median(nnb), nnb.mean())
    assert np.mean(np.abs(nnb - 40) <= 0.25 * 40) > 0.9


def test_asph_on_a_plummer_sphere_and_the_h_cap():
    """A Plummer density gradient (a jittered lattice stretched radially to the Plummer mass profile,
    so it keeps the local order of SPH flows): N_p = 40 ± 15 % where the gas is dense; where it is too
    thin, h stops at h_max and the count falls below N_p."""
    rng = np.random.default_rng(8)
    g = _lattice(30, box=2.0)
    g += rng.uniform(-0.2, 0.2, g.shape) * (2.0 / 30)  # jitter: away from the lattice's shell counts
    r = np.linalg.norm(g, axis=1)
    g, r = g[(r < 0.95) & (r > 0)], r[(r < 0.95) & (r > 0)]
    # Uniform ball -> mass fraction u = r^3 -> Plummer radius R = r / sqrt(1 - r^2) (a = 1).
    pos = g * (1.0 / np.sqrt(1.0 - r**2))[:, None]
    n = pos.shape[0]
    ph = Physics(adaptive="asph", dissipation="none", asph_h_max=0.3)
    p = _particles(ph, pos, h=0.1, mass=1.0 / n)
    sim = Simulation(ph, p)
    for _ in range(5):
        sim.scheme.derivatives(p)
    radius = np.linalg.norm(p.pos[: p.n], axis=1)
    h = p.h[: p.n]
    capped = h >= 0.3 - 1e-12
    inner = (radius < 0.5) & ~capped
    assert inner.sum() > 500
    assert abs(np.median(p.nnb[: p.n][inner]) - 40) <= 0.15 * 40, np.median(p.nnb[: p.n][inner])
    assert capped.any() and radius[capped].min() > 0.5  # the cap binds only in the thin outskirts
    assert np.median(p.nnb[: p.n][capped]) < 40


# -- Balsara (B.5-B.6) ----------------------------------------------------------------------------
def _div_curl(velocity_field):
    ph = Physics(dissipation="none", curl=True, periodic=False)
    pos = _lattice(14, box=1.0)
    p = _particles(ph, pos, vel=velocity_field(pos), h=1.3 / 14, mass=1.0 / pos.shape[0])
    Scheme(ph, capacity=p.capacity).derivatives(p)
    inner = np.linalg.norm(p.pos[: p.n], axis=1) < 0.25  # away from the free surface
    f = np.empty(p.n)
    balsara_switch(p.divv, p.curlv, p.cs, p.h, p.n, f)
    return p, f, inner


def test_balsara_switch_vanishes_in_rigid_rotation_and_is_one_in_compression():
    _, f_rot, inner = _div_curl(lambda x: np.cross([0.0, 0.0, 1.0], x))
    assert np.max(f_rot[inner]) < 0.01
    p, f_comp, inner = _div_curl(lambda x: -0.5 * x)
    # A linear field on a lattice: the SPH divergence is off by the kernel's discrete moment, ~0.4 %.
    assert np.allclose(p.divv[: p.n][inner], -1.5, rtol=0.01)
    assert np.min(f_comp[inner]) > 0.999


# -- Morris-Monaghan (B.7-B.9) --------------------------------------------------------------------
def test_mm_alpha_decays_to_alpha0_with_time_constant_tau():
    ph = Physics(dissipation="av_mm", periodic=True, box_lo=(0, 0, 0), box_hi=(1, 1, 1), mm_alpha0=0.1,
                 mm_c=0.2)
    pos = _lattice(10, centred=False)
    p = _particles(ph, pos, h=0.13, eint=1.0, mass=1.0 / pos.shape[0])
    p.alpha[: p.n] = 1.0
    sim = Simulation(ph, p)
    tau = p.h[0] / (0.2 * p.cs[0])
    sim.advance_to(2.0 * tau)
    expected = 0.1 + 0.9 * math.exp(-2.0)
    # Leapfrog on a linear decay: error O((dt/tau)^2) with dt/tau ~ 0.06 here.
    assert np.allclose(p.alpha[: p.n], expected, rtol=2e-3)


def test_mm_alpha_rises_through_a_shock(tmp_path):
    run = run_scene(SCENES / "sod.yaml", tmp_path, overrides=[("physics.dissipation", "av_mm"),
                                                              ("initial_conditions.n_per_length", 200)])
    assert run["status"] == "completed"
    f = read_snapshot(list_snapshots(tmp_path)[-1])["fields"]
    x, alpha = f["Coordinates"][:, 0], f["Alpha"]
    near_shock = np.abs(x - 0.35) < 0.05   # the shock is at x = 0.35 at t = 0.2
    quiet = np.abs(x + 0.6) < 0.1          # undisturbed left state
    assert alpha[near_shock].max() > 0.5
    assert alpha[quiet].max() < 0.15


# -- damped EoS (B.41-B.42) -----------------------------------------------------------------------
def test_damped_eos_formula_in_compression_and_identity_in_expansion():
    n, dim, k, r = 4, 3, 2.0e3, 1.0e3
    rho = np.full(n, 2.0)
    mass = np.full(n, 0.016)  # spacing (m/rho)^(1/3) = 0.2
    pres = np.full(n, 3.0)
    cs = np.full(n, 1.5)
    divv = np.array([-0.3, -1e-4, 0.0, 0.7])
    ex, cstar = np.empty(n), np.empty(n)
    damped_pressure(rho, mass, pres, cs, divv, n, dim, k, r, 0.0, ex, cstar)
    for i in range(n):
        if divv[i] >= 0:
            assert ex[i] == 0.0 and cstar[i] == cs[i]
            continue
        x = 0.2 * divv[i] / (3 * 1.5)
        c = k / math.pi * (math.pi / 2 - math.atan(r * x))  # arccot in (0, pi)
        pstar = pres[i] * (1 - c * x) ** 2
        assert ex[i] * rho[i] ** 2 == pytest.approx(pstar - pres[i], rel=1e-12)
        assert cstar[i] == pytest.approx(cs[i] * (1 - c * x), rel=1e-12)
    # Strong compression: C -> K.
    assert damping_factor(-1.0, k, r) == pytest.approx(1 + k * (1 - 1 / (math.pi * r)), rel=1e-6)
    # n counting something lighter than the particle (count_mass): the spacing is (count_mass/rho)^(1/3).
    ex2, cstar2 = np.empty(n), np.empty(n)
    damped_pressure(rho, mass, pres, cs, divv, n, dim, k, r, 2.0e-6, ex2, cstar2)  # spacing 1e-2
    x = 1e-2 * divv[0] / (3 * 1.5)
    c = k / math.pi * (math.pi / 2 - math.atan(r * x))
    assert cstar2[0] == pytest.approx(cs[0] * (1 - c * x), rel=1e-12)


def test_damped_eos_counting_molecules_barely_damps_the_paper_binary():
    """B.41's n read as the gas's molecular density (physics.eos_damping.number_density: molecules):
    at rho_inj = 1e-14 g/cm^3 a molecule of mu = 1 is 3.5e-4 cm apart, 3.5e-15 r0, so for a
    compression with div v ~ -1/h = -200 and c ~ 0.02 (T = 1e4 K) x ~ -1.2e-11 and p*/p - 1 ~ 2 K |x|
    ~ 5e-8: the paper's 'p*/p - 1 ~ 1e-6 - 1e-5' is reached only where |div v| / c is 20-200x larger."""
    from lmcb.engine.run import physics_from_scene
    from lmcb.engine.scene import load_scene
    from lmcb.engine.units import UnitSystem

    scene = load_scene(SCENES / "lmcb.yaml", [("physics.dissipation", "eos_damping"),
                                              ("physics.eos_damping.number_density", "molecules")])
    ph = physics_from_scene(scene)
    units = UnitSystem()
    assert ph.eos_count_mass == pytest.approx(1.0 / 6.02214076e23 / units.mass_g, rel=1e-12)
    rho = units.density_from_cgs(1e-14)
    spacing_cm = (ph.eos_count_mass / rho) ** (1 / 3) * units.length_cm
    assert spacing_cm == pytest.approx((1e-14 * 6.02214076e23) ** (-1 / 3), rel=1e-9)  # 3.5e-4 cm
    ex, cstar = np.empty(1), np.empty(1)
    pres, cs = np.array([rho * 4e-4]), np.array([0.02])
    damped_pressure(np.array([rho]), np.array([1.0]), pres, cs, np.array([-200.0]), 1, 3, 2e3, 1e3,
                    ph.eos_count_mass, ex, cstar)
    assert 1e-8 < ex[0] * rho**2 / pres[0] < 1e-7
    assert physics_from_scene(load_scene(SCENES / "lmcb.yaml")).eos_count_mass == 0.0


def test_sod_with_eos_damping_alone_finishes_and_its_error_is_reported(tmp_path):
    """With K = 20 (the paper's K = 2e3 is tuned for the disc's tiny compressions): at a shock,
    x ~ 0.1 makes p* ~ (1 + K x)^2 p, and with K >= 100 the time step collapses to ~1e-9
    (measured: 8e5 steps to t = 0.05), see docs/physics.md."""
    errors = {}
    for diss in ("av", "eos_damping"):
        out = tmp_path / diss
        run = run_scene(SCENES / "sod.yaml", out, overrides=[("physics.dissipation", diss),
                                                             ("physics.eos_damping.k", 20.0)])
        assert run["status"] == "completed", run["error"]
        errors[diss] = sod_errors(list_snapshots(out)[-1])
    print("Sod L1(rho): av %.4g, eos_damping %.4g" % (errors["av"]["L1_rho"], errors["eos_damping"]["L1_rho"]))
    assert errors["eos_damping"]["finite"] and errors["eos_damping"]["min_eint"] > 0
    # Monotone enough to be a shock tube: within a factor 3 of the AV solution's L1 error.
    assert errors["eos_damping"]["L1_rho"] < 3 * errors["av"]["L1_rho"]


# -- refinements (A.37, A.39) ---------------------------------------------------------------------
def _blob_lattice(refine, density="summation", rho_field=None, gradient="a39"):
    pos = _lattice(12, box=1.0)
    pos = pos[np.linalg.norm(pos, axis=1) < 0.45]  # a free surface all round
    n = pos.shape[0]
    ph = Physics(dissipation="none", refine=refine, density=density, refine_gradient=gradient)
    rho = np.ones(n) if rho_field is None else rho_field(pos)
    volume = 1.0 / 12**3
    p = _particles(ph, pos, h=1.3 / 12, rho=rho, mass=rho * volume)
    return ph, p


def test_shepard_density_reproduces_constant_and_linear_fields():
    # Constant density, including at the free surface: exact to round-off.
    ph, p = _blob_lattice(refine=True)
    Scheme(ph, capacity=p.capacity).derivatives(p)
    assert np.allclose(p.rho[: p.n], 1.0, rtol=1e-13)
    # Without Shepard the surface particles lose up to half their density.
    ph0, p0 = _blob_lattice(refine=False)
    Scheme(ph0, capacity=p0.capacity).derivatives(p0)
    assert p0.rho[: p0.n].min() < 0.7
    # Linear density rho = 1 + 0.5 x: exact where the neighbourhood is symmetric (the interior).
    ph, p = _blob_lattice(refine=True, rho_field=lambda x: 1.0 + 0.5 * x[:, 0])
    Scheme(ph, capacity=p.capacity).derivatives(p)
    r = np.linalg.norm(p.pos[: p.n], axis=1)
    inner = r < 0.45 - 2 * 1.3 / 12 * 1.01
    assert np.allclose(p.rho[: p.n][inner], 1.0 + 0.5 * p.pos[: p.n][inner, 0], rtol=1e-12)


def test_refined_gradient_of_a_uniform_pressure_vanishes_at_the_free_surface():
    """A.39's difference form gives no force in uniform pressure, even at a free surface, where the
    standard symmetric form pushes the surface outwards."""
    ph, p = _blob_lattice(refine=True)
    Scheme(ph, capacity=p.capacity).derivatives(p)
    assert np.abs(p.acc[: p.n]).max() < 1e-12
    ph0, p0 = _blob_lattice(refine=False)
    Scheme(ph0, capacity=p0.capacity).derivatives(p0)
    assert np.abs(p0.acc[: p0.n]).max() > 1.0


def test_refine_momentum_drift_is_reported(tmp_path):
    """A.39's drift is reported (SPEC §5); the conservative partner's stays at round-off."""
    drifts = {}
    for gradient in ("a39", "conservative"):
        run = run_scene(SCENES / "blob.yaml", tmp_path / gradient, overrides=[
            ("physics.refine", True), ("physics.refine_gradient", gradient), ("time.t_end", 0.2)])
        assert run["status"] == "completed"
        drifts[gradient] = run["health"]["momentum_error"]
    print("refine: momentum drift (relative to sum m|v|)", drifts)
    assert drifts["a39"] is not None and np.isfinite(drifts["a39"]) and drifts["a39"] > 1e-15
    assert drifts["conservative"] < 1e-3 * drifts["a39"]


def _disordered_blob(kernel, gradient, seed=3):
    """A jittered lattice ball with random velocities and a pressure varying by 2x: a disordered
    flow where sum_j V_j grad_i W_ij != 0, the term A.39 leaves out."""
    rng = np.random.default_rng(seed)
    pos = _lattice(10, box=1.0) + rng.uniform(-0.3, 0.3, (1000, 3)) / 10
    pos = pos[np.linalg.norm(pos, axis=1) < 0.45]
    n = pos.shape[0]
    ph = Physics(kernel=kernel, dissipation="none", refine=True, refine_gradient=gradient)
    p = _particles(ph, pos, h=1.3 / 10, rho=1.0, mass=1.0 / 10**3)
    p.vel[:n] = rng.normal(0.0, 0.3, (n, 3))
    p.vpred[:n] = p.vel[:n]
    p.eint[:n] = p.epred[:n] = rng.uniform(1.0, 2.0, n)
    Scheme(ph, capacity=p.capacity).derivatives(p)
    return p


@pytest.mark.parametrize("kernel", ["cubic", "erf"])
def test_conservative_refinement_conserves_energy_and_momentum(kernel):
    """refine_gradient: conservative, -(1/rho_i) sum_j V_j (p_i/S_i + p_j/S_j) grad_i W_ij, is the partner
    of the energy equation -(p_i/rho_i) div v_i with A.37's Shepard div v: sum_i m_i (v_i . a_i + deps_i/dt)
    and sum_i m_i a_i vanish pair by pair (to round-off, 1e-12 of the sum of the terms' sizes). A.39 as
    written creates energy at a rate that is a sizeable fraction of the pdV work in a disordered flow."""
    rates = {}
    for gradient in ("conservative", "a39"):
        p = _disordered_blob(kernel, gradient)
        n, m = p.n, p.mass[: p.n]
        work = m * np.einsum("ij,ij->i", p.vpred[:n], p.acc[:n])
        heat = m * p.deint[:n]
        rates[gradient] = abs((work + heat).sum()) / np.abs(heat).sum()
        momentum = np.abs((m[:, None] * p.acc[:n]).sum(0)).max() / (m[:, None] * np.abs(p.acc[:n])).sum()
        if gradient == "conservative":
            assert momentum < 1e-12, momentum
    print(kernel, "energy rate / sum |m deps/dt|:", rates)
    assert rates["conservative"] < 1e-12
    assert rates["a39"] > 1e-3


# -- XSPH (A.18-A.19) -----------------------------------------------------------------------------
@pytest.mark.parametrize("weights", ["a19", "shepard"])
def test_xsph_correction_is_the_smoothed_velocity_difference(weights):
    """A.19 against a direct evaluation; zero for a uniform flow. a19: sum_i m_i dv_i = 0 (antisymmetric
    pairs); shepard: the same sum divided by the weights' sum with the particle's own, W(0) m_i / rho_i,
    so v_i + dv_i lies in the box of its own and its neighbours' velocities (a convex combination)."""
    from lmcb.engine.kernels import get_kernel

    pos = _lattice(10, box=1.0)
    ph = Physics(dissipation="none", xsph=True, xsph_weights=weights)
    p = _particles(ph, pos, vel=np.tile([0.3, -0.1, 0.2], (pos.shape[0], 1)), h=0.13, mass=1e-3)
    Scheme(ph, capacity=p.capacity).derivatives(p)
    assert np.abs(p.xsph_dv[: p.n]).max() < 1e-14
    rng = np.random.default_rng(3)
    p = _particles(ph, pos, vel=rng.normal(size=pos.shape), h=0.13, mass=1e-3)
    Scheme(ph, capacity=p.capacity).derivatives(p)
    x, v, rho = p.pos[: p.n], p.vpred[: p.n], p.rho[: p.n]
    w = get_kernel("cubic")
    for i in (0, 137, 555, p.n - 1):
        d = np.linalg.norm(x - x[i], axis=1)
        sel = (d < 0.26) & (d > 0)
        wij = 1e-3 * w.w(d[sel], 0.13, 3) / (0.5 * (rho[i] + rho[sel]))
        ref = (wij[:, None] * (v[sel] - v[i])).sum(0)
        if weights == "shepard":
            ref /= 1e-3 * w.w(np.zeros(1), 0.13, 3)[0] / rho[i] + wij.sum()
            hull = np.vstack([v[i], v[sel]])
            assert np.all(v[i] + p.xsph_dv[i] >= hull.min(0)) and np.all(v[i] + p.xsph_dv[i] <= hull.max(0))
        assert np.allclose(p.xsph_dv[i], ref, rtol=1e-12, atol=1e-15)
    if weights == "a19":
        assert np.allclose((p.mass[: p.n, None] * p.xsph_dv[: p.n]).sum(axis=0), 0.0, atol=1e-14)


def test_shepard_xsph_stays_bounded_where_werf_a19_overshoots():
    """Werf's W grows without bound as r -> 0 (held by q_min): a neighbour at q = 0.05 carries an
    A.19 weight above 1, and v + dv at eps_x = 1 lands beyond every velocity of the pair (the
    overshoot that stopped erf-const-av-xsph-g1.1 at t = 3.04). The Shepard weights keep it between."""
    rng = np.random.default_rng(5)
    pos = _lattice(8, box=1.0) + rng.uniform(-0.01, 0.01, (512, 3))
    pos[1] = pos[0] + [0.0025, 0.0, 0.0]  # q = 0.05 at h = 0.05
    vel = np.zeros_like(pos)
    vel[1] = [1.0, 0.0, 0.0]
    out = {}
    for weights in ("a19", "shepard"):
        ph = Physics(kernel="erf", dissipation="none", xsph=True, xsph_weights=weights)
        p = _particles(ph, pos, vel=vel, h=0.05, mass=1.0 / 512, rho=1.0)
        Scheme(ph, capacity=p.capacity).derivatives(p)
        out[weights] = p.vpred[0, 0] + p.xsph_dv[0, 0]
    assert out["a19"] > 1.0, out  # beyond the fastest velocity of particle 0's neighbourhood
    assert 0.0 < out["shepard"] < 1.0, out


@pytest.mark.parametrize("continuity", ["drift", "velocity"])
def test_drift_continuity_is_the_rate_of_the_summed_density_along_the_motion(continuity):
    """For constant h, d/dt sum_j m_j W(r_i - r_j) along the particles' motion dr/dt = u is exactly
    sum_j m_j (u_i - u_j) . grad_i W_ij: A.9 with u. XSPH moves the particles with u = v + eps_x dv,
    so ``xsph_continuity: drift`` matches a centred finite difference of the summed density over the
    XSPH motion (to its O(dt^2) error, 1e-6 here), while A.9 with v misses it by the correction's share."""
    from lmcb.engine.kernels import get_kernel

    rng = np.random.default_rng(8)
    pos = _lattice(8, box=1.0) + rng.uniform(-0.02, 0.02, (512, 3))
    vel = rng.normal(size=pos.shape)
    ph = Physics(dissipation="none", density="continuity", xsph=True, xsph_continuity=continuity)
    p = _particles(ph, pos, vel=vel, h=0.16, mass=1.0 / 512, rho=1.0)
    Scheme(ph, capacity=p.capacity).derivatives(p)
    u = vel + p.xsph_dv[: p.n]
    w = get_kernel("cubic")

    def summed(x):
        d = np.linalg.norm(x[:, None, :] - x[None, :, :], axis=2)
        return (w.w(d, 0.16, 3) / 512).sum(axis=1)

    dt = 1e-4
    rate = (summed(pos + dt * u) - summed(pos - dt * u)) / (2 * dt)
    err = np.abs(p.drho[: p.n] - rate).max() / np.abs(rate).max()
    if continuity == "drift":
        assert err < 1e-6, err
    else:
        assert err > 1e-2, err  # the XSPH share of the motion is missing
