"""Individual (block) time steps (engine/blocksteps.py) against the global step and exact answers."""
import dataclasses
import math

import h5py
import numpy as np
import pytest

from lmcb.analysis.verification import sedov_shock, sod_errors
from lmcb.engine import blocksteps as bs
from lmcb.engine import scene as scene_mod
from lmcb.engine.run import particles_from_scene, physics_from_scene, run_scene
from lmcb.engine.scene import SceneError
from lmcb.engine.simulation import Simulation
from lmcb.engine.snapshots import list_snapshots

from conftest import SCENES


def _sod_simulation(levels, dissipation="av"):
    # A weak tube (p 1 | 0.9, equal densities): every particle's limit stays within 2x of the shortest.
    scene = scene_mod.load_scene(SCENES / "sod.yaml", [("initial_conditions.n_per_length", 200),
                                                       ("initial_conditions.right", {"rho": 1.0, "p": 0.9, "v": 0.0}),
                                                       ("physics.dissipation", dissipation)])
    physics = dataclasses.replace(physics_from_scene(scene), block_levels=levels)
    return Simulation(physics, particles_from_scene(scene, physics))


@pytest.mark.parametrize("dissipation", ["av", "av_mm"])
def test_a_cycle_whose_particles_share_one_level_is_the_global_step_bit_for_bit(dissipation):
    """With L = 1 and every particle's limit within 2x of the shortest, all take the cycle's shortest
    level: the cycle is then two global steps of half the cycle, exactly (the tick arithmetic is
    powers of two), av_mm's evolved alpha included (kicked and predicted as eps). (Later cycles
    differ once a limit falls below half a cycle mid-cycle: that particle halves its step where the
    global run keeps the step it was given.)"""
    glob, block = _sod_simulation(0, dissipation), _sod_simulation(1, dissipation)
    cycle = block.next_dt()
    assert cycle == 2 * glob.next_dt()
    block.step(cycle)
    glob.step(cycle / 2)
    glob.step(cycle / 2)
    assert block.blocks.last_occupancy[1] == 1.0  # everyone one level below the cycle
    assert block.particle_steps == glob.particle_steps == 2 * glob.p.n
    fields = ("pos", "vel", "eint", "rho", "acc", "deint") + (("alpha", "alphapred", "dalpha") if dissipation == "av_mm"
                                                              else ())
    for name in fields:
        assert np.array_equal(getattr(glob.p, name)[: glob.p.n], getattr(block.p, name)[: block.p.n]), name


def test_limiter_keeps_neighbours_within_four_times():
    # A chain 0-1-2-3-4: particle 0 needs the shortest step, the others could take 2^6 of it.
    n = 5
    nbr = np.zeros((n, 2), dtype=np.int32)
    nnb = np.zeros(n, dtype=np.int32)
    for i in range(n):
        row = [j for j in (i - 1, i + 1) if 0 <= j < n]
        nbr[i, : len(row)] = row
        nnb[i] = len(row)
    level = np.array([0, 6, 6, 6, 6], dtype=np.int64)
    bs.limit_by_neighbours(np.arange(n), level, nbr, nnb, np.full(n, 2))
    assert level.tolist() == [0, 2, 4, 6, 6]
    # beside a stiff particle (spread 1) the steps stay within 2x
    level = np.array([0, 6, 6, 6, 6], dtype=np.int64)
    bs.limit_by_neighbours(np.arange(n), level, nbr, nnb, np.array([1, 2, 2, 2, 2]))
    assert level.tolist() == [0, 1, 3, 5, 6]


def test_wake_up_cuts_a_long_step_and_corrects_its_first_kick():
    """Particle 1 (level 5: ticks 0-32) is woken at tick 3 by particle 0 taking level 0: its step
    must end at tick 4 (the first tick of level 0 + 2 after 3), and its first half kick, given for
    32 ticks, becomes one for 4: v -= (32 - 4)/2 delta a."""
    nbr = np.array([[1], [0]], dtype=np.int32)
    nnb = np.array([1, 1], dtype=np.int32)
    level = np.array([0, 5], dtype=np.int64)
    start = np.array([3, 0], dtype=np.int64)
    end = np.array([3, 32], dtype=np.int64)
    delta = 0.01
    vel = np.zeros((2, 3))
    acc = np.array([[0.0, 0.0, 0.0], [2.0, -1.0, 0.5]])
    vel[1] = 16 * delta * acc[1]  # the first half kick of the 32-tick step
    eint = np.array([1.0, 1.0 + 16 * delta * 0.3])
    deint = np.array([0.0, 0.3])
    rho = np.ones(2)
    divv = np.array([0.0, 0.2])
    alpha = np.array([0.5, 0.5 + 16 * delta * 1.5])  # an evolved state (av_mm's alpha), rate 1.5
    dalpha = np.array([0.0, 1.5])
    woken = bs.wake_neighbours(np.array([0]), level, start, end, nbr, nnb, 3, delta, vel, acc, eint, deint, rho,
                               divv, True, alpha, dalpha, 1.0, np.full(2, 2))
    assert woken == 1 and end[1] == 4 and level[1] == 2
    assert alpha[1] == pytest.approx(0.5 + 2 * delta * 1.5, abs=1e-15)
    assert np.allclose(vel[1], 2 * delta * acc[1], rtol=0, atol=1e-15)  # half of 4 ticks
    assert eint[1] == pytest.approx(1.0 + 2 * delta * 0.3, abs=1e-15)
    assert rho[1] == pytest.approx(math.exp(14 * delta * 0.2))  # continuity: exp(-dhalf div v), dhalf < 0
    # a neighbour already within 4x is left alone
    assert bs.wake_neighbours(np.array([0]), level, start, end, nbr, nnb, 3, delta, vel, acc, eint, deint,
                              rho, divv, True, np.empty(0), np.empty(0), 0.0, np.full(2, 2)) == 0


@pytest.mark.parametrize("levels", [3])
def test_sod_with_block_steps_matches_the_global_step(tmp_path, levels):
    """Sod at 400 particles/unit, t = 0.2: the density L1 error against the exact solution is the global
    step's within 10 % (measured at L = 3: 0.00571 against 0.00587), and the energy budget holds to
    1e-3 (measured 1.1e-4; global 4.6e-4). Sod's limits are alike everywhere, so the work saved is
    small (151 550 particle-steps against 159 200)."""
    runs = {}
    for label, over in (("global", []), ("block", [("time.block_levels", levels)])):
        record = run_scene(SCENES / "sod.yaml", tmp_path / label, overrides=over)
        assert record["status"] == "completed"
        runs[label] = (record, sod_errors(list_snapshots(tmp_path / label)[-1]))
    (rg, eg), (rb, eb) = runs["global"], runs["block"]
    assert eb["finite"] and eb["min_eint"] > 0
    assert eb["L1_rho"] == pytest.approx(eg["L1_rho"], rel=0.10)
    assert rb["health"]["energy_error"] < 1e-3
    assert rb["steps"] < rg["steps"] / 4  # cycles of 8 shortest steps


@pytest.mark.parametrize("dissipation", ["av", "av_mm"])
def test_sedov_blast_with_block_steps_saves_work_and_keeps_the_shock(tmp_path, dissipation):
    """Sedov at 16^3: the cold gas outside the blast steps up to 16x longer. Measured at L = 4: the
    shock radius equals the global step's (av 0.3696 both; av_mm 0.3693 and 0.3694), energy to
    2.2e-4 (av_mm 2.8e-4), particle-steps 0.25 of the global step's (av_mm 0.24). Bounds: radius
    within 1 % (a tenth of the 10 % the coarse grid's shock is off the similarity solution), energy
    1e-3, work below 0.4; av_mm's alpha, particle by particle, within 0.01 of the global step's
    (1 % of alpha_max; measured at most 0.0027, in the shock)."""
    over = [("initial_conditions.n_side", 16), ("physics.dissipation", dissipation)]
    glob = run_scene(SCENES / "sedov.yaml", tmp_path / "g", overrides=over)
    block = run_scene(SCENES / "sedov.yaml", tmp_path / "b", overrides=over + [("time.block_levels", 4)])
    sg, sb = (sedov_shock(list_snapshots(tmp_path / d)[-1]) for d in ("g", "b"))
    assert block["status"] == "completed"
    assert sb["r_shock"] == pytest.approx(sg["r_shock"], rel=0.01)
    assert abs(sb["energy"] - 1.0) < 1e-3 and block["health"]["energy_error"] < 1e-3
    assert block["particle_steps"] < 0.4 * glob["particle_steps"]
    assert block["health"]["min_internal_energy"] > 0
    if dissipation == "av_mm":
        alpha = {}
        for d in ("g", "b"):
            with h5py.File(list_snapshots(tmp_path / d)[-1]) as f:
                part = f["PartType0"]
                alpha[d] = part["Alpha"][:][np.argsort(part["ParticleIDs"][:])]
        assert alpha["g"].max() == alpha["b"].max() == 1.0  # the shock drives alpha to its cap in both
        assert np.abs(alpha["g"] - alpha["b"]).max() < 0.01


def test_binary_with_block_steps_keeps_its_budget(tmp_path):
    """The smoke binary (injection at L1, removal at R_in and R_out) with L = 3 to t = 3: it runs to its
    end and its energy budget error stays below 2.5 % (measured 0.25 %, against 0.011 % for the global
    step, which over-resolves most particles, docs/design.md), with a sixth of the work (measured
    315 493 particle-steps against 2 014 194)."""
    # SPEC's narrower stream (full-angle cone), at which the numbers above were measured
    over = [("injection.delta", 0.01), ("injection.h", 0.01), ("time.t_end", 3.0), ("time.block_levels", 3),
            ("injection.opening_measure", "full")]
    record = run_scene(SCENES / "lmcb.yaml", tmp_path, overrides=over)
    assert record["status"] == "completed", record["error"]
    h = record["health"]
    assert h["energy_error"] < 0.025
    assert h["min_internal_energy"] > 0
    assert record["particle_steps"] < 0.3 * 2_014_194
    assert sum(record["block_steps"]["evaluations_by_depth"]) == record["particle_steps"]  # nothing rejected


def _by_id(run_dir):
    with h5py.File(list_snapshots(run_dir)[-1]) as f:
        part = f["PartType0"]
        order = np.argsort(part["ParticleIDs"][:])
        return {k: part[k][:][order] for k in ("Coordinates", "Density")}


def test_sedov_with_the_damped_eos_under_block_steps_follows_the_global_step(tmp_path, levels=3):
    """The damped EoS (K = 20; the grid's 2e3 collapses the step of a 16^3 blast in both integrators) is
    stiff: its pressure grows with the compression a particle meets within its step. Block steps
    reject a cycle in which a damped particle's step proves over-long and retry it with that particle
    capped. Measured against the global step, particle by particle at t_end: density L1 1.2e-3 (L=3)
    and 1.3e-3 (L=4, not run here: CI time), largest displacement 0.0038 / 0.0034 (6 % of the 1/16 spacing),
    energy 0.40 / 0.57 % against the global step's 0.83 %, particle-steps 0.58 / 0.53. (The half-height shock radius of
    ``sedov_shock`` moves by a 50-bin profile's bin between such runs at 16^3: it is not the measure
    here.) Bounds: density L1 1e-2, displacement a fifth of the spacing, energy 1 %, work 0.75."""
    over = [("initial_conditions.n_side", 16), ("physics.dissipation", "eos_damping"), ("physics.eos_damping.k", 20.0)]
    glob = run_scene(SCENES / "sedov.yaml", tmp_path / "g", overrides=over)
    block = run_scene(SCENES / "sedov.yaml", tmp_path / "b", overrides=over + [("time.block_levels", levels)])
    assert block["status"] == "completed", block["error"]
    g, b = _by_id(tmp_path / "g"), _by_id(tmp_path / "b")
    assert np.abs(b["Density"] - g["Density"]).sum() / g["Density"].sum() < 1e-2
    assert np.linalg.norm(b["Coordinates"] - g["Coordinates"], axis=1).max() < 0.2 / 16
    assert block["health"]["energy_error"] < 1e-2 and block["health"]["min_internal_energy"] > 0
    assert block["particle_steps"] < 0.75 * glob["particle_steps"]


def test_an_over_long_stiff_step_caps_that_particle_and_the_caps_map_by_id():
    """``_find_overlong`` names a damped particle whose step exceeded twice its new limit (and any whose
    eps went <= 0) with the step it may take; ``_apply_caps`` lowers those particles' levels, found by
    id after the rows were reordered."""
    from types import SimpleNamespace

    delta, top = 1.0 / 2**10, 10
    p = SimpleNamespace(tick_start=np.zeros(4, dtype=np.int64), tick_end=np.full(4, 64, dtype=np.int64),
                        level=np.full(4, 6, dtype=np.int64), eint=np.array([1.0, 1.0, 1.0, -1e-3]),
                        ids=np.array([10, 11, 12, 13]), cstar=np.array([3.0, 1.0, 3.0, 1.0]), cs=np.ones(4))
    dt = np.array([20, 20, 40, 64]) * delta  # 0: 64 > 2 x 20 and damped; 1: not damped; 2: 64 < 80
    cycle = bs.BlockCycle(3)
    assert cycle._find_overlong(p, np.arange(4), dt, delta, top, lambda p, rows: p.cstar[rows] > p.cs[rows])
    assert cycle.overlong == {10: 16 * delta, 13: 16 * delta}  # level 4 (16 <= 20); eps < 0: a quarter of 64
    level = np.array([6, 6, 6, 6], dtype=np.int64)
    bs._apply_caps(cycle.overlong, np.arange(4), np.array([13, 12, 11, 10]), delta, top, level)
    assert level.tolist() == [4, 6, 6, 4]


def test_binary_with_the_damped_eos_under_block_steps_rejects_and_keeps_its_budget(tmp_path):
    """The smoke binary with the damped EoS (K = 2e3) and L = 3 to t = 1.5: cycles are rejected where
    the stream's front compresses (measured 140), and the run keeps its energy budget to 2 % (measured
    0.46 %; the global step 1.4 %, and to t = 3 the global step collapses its step at t = 2.45 where the
    block run completes with 2.4 %)."""
    over = [("injection.delta", 0.01), ("injection.h", 0.01), ("time.t_end", 1.5), ("time.block_levels", 3),
            ("injection.opening_measure", "full"), ("physics.dissipation", "eos_damping"), ("physics.kernel", "cubic")]
    record = run_scene(SCENES / "lmcb.yaml", tmp_path, overrides=over)
    assert record["status"] == "completed", record["error"]
    h = record["health"]
    assert h["rejected_steps"] > 0 and h["energy_error"] < 0.02 and h["min_internal_energy"] > 0
    by_depth = record["block_steps"]["evaluations_by_depth"]
    assert sum(by_depth) > record["particle_steps"]  # the rejected cycles' work is counted there
    assert len(by_depth) > 4  # damped particles step below the cycle's shortest level (depth 3)
    acc = record["accounting"]
    assert acc["injected"]["count"] - acc["accreted"]["count"] - acc["lost"]["count"] == record["n_final"]


def test_a_re_sort_under_block_steps_keeps_each_particles_viscous_stress():
    """The viscous stress, viscosity and mixing-length terms are recomputed by every global-step
    evaluation (not permuted: ``DERIVED_FIELDS``); under block steps a particle not evaluated at a
    tick keeps its own, so they move with it."""
    from lmcb.engine.particles import Particles

    for effects, kept in ((("viscosity", "turbulent", "block_steps"), True), (("viscosity", "turbulent"), False)):
        p = Particles(4, effects=effects)
        p.add(np.zeros((4, 3)), np.zeros((4, 3)), 1.0, 0.1, 1.0, 1.0)
        p.tau[:4] = np.arange(24.0).reshape(4, 6)
        p.nu[:4] = p.aux[:4, 0] = [0.0, 1.0, 2.0, 3.0]
        p.permute(np.array([2, 0, 3, 1]))
        assert np.array_equal(p.ids[:4], [2, 0, 3, 1])
        if kept:
            assert np.array_equal(p.tau[:4], np.arange(24.0).reshape(4, 6)[[2, 0, 3, 1]])
            assert np.array_equal(p.nu[:4], [2.0, 0.0, 3.0, 1.0]) and np.array_equal(p.aux[:4, 0], p.nu[:4])
        else:
            assert np.array_equal(p.nu[:4], [0.0, 1.0, 2.0, 3.0])  # left for the evaluation to overwrite


def test_a_rejected_cycle_restores_the_boundary_books():
    from lmcb.engine.domain import Accounting, ShellBoundary

    books = Accounting()
    boundary = ShellBoundary(0.01, 1.0, None, books)
    saved = boundary.books()
    books.accreted.add(np.array([2.0]), np.array([[1.0, 0.0, 0.0]]), np.array([0.5]), np.array([-1.0]))
    assert books.accreted.count == 1
    boundary.restore_books(saved)
    assert books.accreted.count == 0 and books.accreted.mass == 0.0 and boundary.accounting is books


@pytest.mark.parametrize("key, value", [("physics.conduction", {"model": "constant", "kappa": 1e-4})])
def test_block_steps_refuse_what_they_do_not_advance(tmp_path, key, value):
    with pytest.raises((SceneError, ValueError), match=r"block_levels"):
        run_scene(SCENES / "sod.yaml", tmp_path, overrides=[("time.block_levels", 2), (key, value)])


def test_levels_from_dt_is_the_largest_power_of_two_below_each_step():
    """level = the largest k <= top with 2^k delta <= dt (0 below 2 delta and for NaN, top for inf),
    the definition written as a loop, at powers of two and either side of them."""
    delta, top = 2.0**-30, 30
    dt = np.array([0.0, delta, 1.9 * delta, 2 * delta, 3 * delta, 4 * delta, 4 * delta * (1 - 1e-15), 2.0**-3,
                   0.7, 1.0, 100.0, np.inf, np.nan])
    level = np.zeros(dt.size, dtype=np.int64)
    bs.levels_from_dt(dt, np.arange(dt.size), delta, top, level)
    expected = []
    for d in dt:
        k = 0
        while k < top and delta * 2.0 ** (k + 1) <= d:
            k += 1
        expected.append(k)
    assert level.tolist() == expected


def test_a_particle_falling_through_r_in_mid_cycle_leaves_within_its_step():
    """A particle falling radially onto the primary from r = 0.05 crosses R_in = 0.01 at a tick
    between synchronisations (L = 4; its steps shrink as r^1.5, a quiet particle at r = 0.5 keeps
    the cycle long). It is removed at the end of the step in which it crossed, as the global step
    removes it, and books about the Jacobi constant it started with (v^2/2 + Phi, conserved by the
    fall in the rotating frame): within 3 %, the global step's own error on this fall being 2.0 %
    (-10.41 against -10.63; L = 4 books -10.52). Before, it fell on until the cycle's end: here
    into the star, its step below time.dt_min (a HealthError); in the paper case to r ~ 1e-3
    (L = 4: energy-budget error 0.265 at t = 6)."""
    from lmcb.engine.binary import Binary
    from lmcb.engine.domain import Accounting, ShellBoundary
    from lmcb.engine.particles import Particles
    from lmcb.engine.physics.external import roche_potential
    from lmcb.engine.scheme import Physics

    physics = Physics(dissipation="none", binary=(0.5, 0.5, 1.0), block_levels=4)
    b = Binary(0.5, 0.5, 1.0)
    accounting = Accounting()
    shell = ShellBoundary(0.01, 1.0, b, accounting)
    p = Particles(2, effects=physics.effects())
    pos = np.array([[0.05, 0.0, 0.0], [-0.5, 0.0, 0.0]])
    vel = np.zeros((2, 3))
    vel[0, 1] = -b.omega * 0.05  # at rest in the inertial frame: a radial fall onto the primary
    p.add(pos, vel, 1e-9, 1e-3, 1e-12, 1e-3)
    jacobi = 0.5 * vel[0] @ vel[0] + roche_potential(*pos[0], b.m1, b.m2, b.separation, b.omega)
    sim = Simulation(physics, p, effects=[shell], dt_empty=1.0)
    while accounting.accreted.count == 0 and sim.t < 0.05:
        sim.step()
    assert accounting.accreted.count == 1 and sim.p.n == 1
    assert sim.blocks.removed == 1  # at a tick, not by the cycle end's boundary pass
    booked = accounting.accreted.energy / accounting.accreted.mass - 1e-3  # minus the thermal energy
    assert booked == pytest.approx(jacobi, rel=0.03)


def test_removal_at_a_tick_renumbers_the_active_rows():
    """``ShellBoundary.remove_rows`` removes only those of the given rows that crossed (a crossing
    particle outside them stays for its own step's end) and carries the exact rows of the others,
    renumbered, so the tick's limiter and wake-up read them on (``compact_rows_of``)."""
    from lmcb.engine.binary import Binary
    from lmcb.engine.domain import Accounting, ShellBoundary
    from lmcb.engine.particles import Particles
    from lmcb.engine.scheme import Physics

    physics = Physics(dissipation="none", binary=(0.5, 0.5, 1.0), block_levels=3)
    shell = ShellBoundary(0.01, 1.0, Binary(0.5, 0.5, 1.0), Accounting())
    # 0: inside R_in, active; 1, 2: active neighbours of 0 and of each other; 3: inside, not active; 4 far
    pos = np.array([[0.009, 0.0, 0.0], [0.0105, 0.0, 0.0], [0.012, 0.0, 0.0], [-0.005, 0.0, 0.0], [0.3, 0, 0]])
    p = Particles(5, effects=physics.effects())
    p.add(pos, np.zeros((5, 3)), 1e-9, 1e-3, 1e-12, 1e-3)
    sim = Simulation(physics, p, effects=[shell], dt_empty=1.0)
    nl = sim.scheme.neighbours
    nl.update(p.pos, p.h, p.n, p.permute)
    ids = p.ids[:5].copy()
    act = np.array([0, 1, 2])
    nl.current = False  # as after a tick's row update: only the active rows are exact
    nl.nnb[3:5] = 7     # rows nobody may read
    fate = shell.remove_rows(sim, act)
    assert list(fate) == [1, 0, 0, 0, 0]
    assert sim.p.n == 4 and list(sim.p.ids[:4]) == [ids[1], ids[2], ids[3], ids[4]]
    # Rows of the old 1 and 2, now 0 and 1: each other, without the removed particle.
    assert list(nl.nbr[0, :nl.nnb[0]]) == [1] and list(nl.nbr[1, :nl.nnb[1]]) == [0]
