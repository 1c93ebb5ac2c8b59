"""Neighbour lists reused across steps with a Verlet skin (lmcb.engine.neighbours, issue 7).

The candidates of a reused list must hold every pair within the kernel support, step after
step, and the exact list filtered from them must be the one a fresh search gives. Since the
pair loops then see the same list term for term and in the same order, a run with a skin
must equal a run without it bit for bit (tolerance 0, not round-off), and so must a run whose
lists are thrown away at arbitrary steps, as a restart does.
"""
import dataclasses

import numpy as np
import pytest

import lmcb.engine.neighbours.neighbour_list as nbmod  # where NeighbourList reads its tunables and helpers
from lmcb.engine.domain import Accounting
from lmcb.engine.injection import L1Injector
from lmcb.engine.neighbours import NeighbourList, brute_force_pairs, skin_used
from lmcb.engine.particles import Particles
from lmcb.engine.run import effects_from_scene, particles_from_scene, physics_from_scene
from lmcb.engine.scene import load_scene
from lmcb.engine.scheme import Physics
from lmcb.engine.simulation import Simulation

from conftest import SCENES


class MovingSet:
    """Particles drifting with fixed random velocities; h constant or oscillating (as ASPH's does)."""

    def __init__(self, n, periodic, varying_h, seed=5):
        rng = np.random.default_rng(seed)
        self.n = n
        self.periodic = periodic
        self.pos = np.zeros((n, 3))
        self.pos[:] = rng.random((n, 3))
        self.vel = 0.5 * rng.normal(size=(n, 3)) * rng.uniform(0.2, 1.0, (n, 1))
        self.h0 = np.full(n, 0.11) if not varying_h else 0.11 * np.exp(rng.uniform(-0.3, 0.3, n))
        self.phase = rng.uniform(0, 2 * np.pi, n)
        self.varying_h = varying_h
        self.amplitude = 0.15
        self.h = self.h0.copy()
        self.ids = np.arange(n)
        self.t = 0.0

    def permute(self, order):
        for name in ("pos", "vel", "h0", "h", "phase", "ids"):
            arr = getattr(self, name)
            arr[:] = arr[order]

    def advance(self, dt):
        self.t += dt
        self.pos += dt * self.vel
        if self.periodic:
            self.pos %= 1.0
        if self.varying_h:
            self.h[:] = self.h0 * (1.0 + self.amplitude * np.sin(40.0 * self.t + self.phase))

    def true_pairs(self):
        box = np.ones(3) if self.periodic else np.zeros(3)
        return {(int(self.ids[i]), int(self.ids[j]))
                for i, j in brute_force_pairs(self.pos, self.h, self.n, 2.0, self.periodic, box)}


def _follow(moving, nl, steps, dt):
    """Step the set; returns (missing candidate pairs per step, closest approach of the skin's limit)."""
    missing, closest = [], 0.0
    for _ in range(steps):
        moving.advance(dt)
        reused = nl.rebuilds
        if nl._have_list and nl.margin > 0:
            used = skin_used(moving.pos, moving.h, nl.pos0, nl.h0, moving.n, 2.0, moving.periodic, nl.box)
        nbr, nnb = nl.update(moving.pos, moving.h, moving.n, moving.permute)
        ids = moving.ids
        exact = {(int(ids[i]), int(ids[nbr[i, k]])) for i in range(moving.n) for k in range(nnb[i])}
        ref = moving.true_pairs()
        assert exact == ref  # the filtered list is exact at every step
        cand = {(int(ids[i]), int(ids[nl.cand[i, k]])) for i in range(moving.n) for k in range(nl.ncand[i])}
        missing.append(len(ref - cand) if nl.margin > 0 else 0)
        if nl.rebuilds == reused:
            closest = max(closest, used / nl.margin)
    return missing, closest


@pytest.mark.parametrize("periodic", [False, True])
@pytest.mark.parametrize("varying_h", [False, True])
def test_reused_candidates_hold_every_pair_while_particles_move(periodic, varying_h):
    moving = MovingSet(700, periodic, varying_h)
    nl = NeighbourList(3, 2.0, moving.n, periodic, np.zeros(3), np.ones(3), skin=0.4)
    steps = 80
    missing, closest = _follow(moving, nl, steps, dt=0.002)
    assert sum(missing) == 0
    # The lists were reused up to close to the limit the criterion allows, and far more often than rebuilt.
    assert closest > 0.7
    assert nl.rebuilds < steps / 4, nl.rebuilds


def _fast_few(periodic, varying_h, n=1500, fast=2):
    """A slow set (lists would last ~50 steps) with ``fast`` particles that use the skin in 4."""
    moving = MovingSet(n, periodic, varying_h, seed=7)
    moving.h0 *= 0.07 / 0.11
    moving.h[:] = moving.h0
    moving.amplitude = 0.02
    moving.vel *= 0.12
    direction = moving.vel[:fast] / np.linalg.norm(moving.vel[:fast], axis=1)[:, None]
    moving.vel[:fast] = 0.9 * direction  # 0.05 h per step of 0.002 (the default skin, 0.4, is 0.2 h per particle)
    return moving


@pytest.mark.parametrize("periodic, varying_h", [(False, True), (True, False)])
def test_rows_around_fast_particles_are_refreshed_and_the_rest_kept(periodic, varying_h, monkeypatch):
    """Two fast particles exhaust the skin for their surroundings only: the rows that the per-row
    test cannot clear are searched afresh (partial refresh), the others kept, and the exact list
    equals the brute-force one at every step; without the partial refresh the fastest particle
    forces a rebuild of every row far more often."""
    monkeypatch.setattr(nbmod, "MAX_STALE", 0.5)  # a small box: each fast particle spoils 27 of 343 cells
    steps, rebuilds = 30, {}
    for partial in (True, False):
        moving = _fast_few(periodic, varying_h)
        nl = NeighbourList(3, 2.0, moving.n, periodic, np.zeros(3), np.ones(3), skin=0.4)
        nl.partial = partial
        if partial:
            missing, _ = _follow(moving, nl, steps, dt=0.002)
            assert sum(missing) == 0
            assert nl.refreshes > 5 and 0 < nl.refreshed_rows < 0.5 * moving.n * nl.refreshes
        else:
            for _ in range(steps):
                moving.advance(0.002)
                nl.update(moving.pos, moving.h, moving.n, moving.permute)
        assert nl.margin > 0.0
        rebuilds[partial] = nl.rebuilds
    assert rebuilds[True] < 0.5 * rebuilds[False], rebuilds



def _remove(moving, fate):
    """The stable compaction of lmcb.engine.domain, on the moving set."""
    keep = fate == 0
    for name in ("pos", "vel", "h0", "h", "phase", "ids"):
        setattr(moving, name, getattr(moving, name)[keep].copy())
    moving.n = int(keep.sum())


def _add(moving, k, rng):
    for name, new in (("pos", rng.random((k, 3))), ("vel", 0.5 * rng.normal(size=(k, 3))),
                      ("h0", moving.h0[:k].copy()), ("h", moving.h[:k].copy()), ("phase", moving.phase[:k].copy()),
                      ("ids", moving.n + 10_000 + np.arange(k))):
        setattr(moving, name, np.concatenate([getattr(moving, name), new]))
    moving.n += k


def _exact_pairs(moving, nl):
    ids = moving.ids
    return {(int(ids[i]), int(ids[nl.nbr[i, k]])) for i in range(moving.n) for k in range(nl.nnb[i])}


@pytest.mark.parametrize("periodic, varying_h", [(False, True), (True, False)])
def test_lists_follow_removal_and_injection_without_a_search(periodic, varying_h):
    """Removal renumbers the lists (``NeighbourList.remove``): the exact list stays the brute-force
    one and ascending, and a skin list keeps serving (no rebuild at the next evaluations, still
    exact). Injection adds the new particles' rows and puts each into its neighbours' rows
    (``NeighbourList.add``): exact again, with no evaluation in between, which block steps'
    limiter relies on at a cycle's start; and into the candidates, on the positions the skin is
    measured from, so the skin list serves on, exact at every later step."""
    rng = np.random.default_rng(11)
    moving = MovingSet(900, periodic, varying_h, seed=3)
    moving.vel *= 0.1  # lists last many steps
    nl = NeighbourList(3, 2.0, 2 * moving.n, periodic, np.zeros(3), np.ones(3), skin=0.4)
    nl._interval = 50.0  # as after long runs between injections: the next build takes a skin
    for _ in range(3):
        moving.advance(0.002)
        nl.update(moving.pos, moving.h, moving.n, moving.permute)
    assert nl.margin > 0.0 and nl.current
    first_rebuilds = nl.rebuilds
    for round_ in range(3):
        fate = (rng.random(moving.n) < 0.1).astype(np.int8)
        n = moving.n
        _remove(moving, fate)
        rebuilds = nl.rebuilds
        nl.remove(fate, n)
        assert nl.current and _exact_pairs(moving, nl) == moving.true_pairs()
        assert all(np.all(np.diff(nl.nbr[i, : nl.nnb[i]]) > 0) for i in range(moving.n))
        for _ in range(2):
            moving.advance(0.002)
            nl.update(moving.pos, moving.h, moving.n, moving.permute)
            assert _exact_pairs(moving, nl) == moving.true_pairs()
        assert nl.rebuilds == rebuilds, "removal expired the skin list"
        first = moving.n
        _add(moving, 40, rng)
        moving.vel[first:] *= 0.1  # as slow as the others: what may expire the list is the injection alone
        nl.add(moving.pos, moving.h, first, moving.n)
        assert nl.current and _exact_pairs(moving, nl) == moving.true_pairs()
        assert all(np.all(np.diff(nl.nbr[i, : nl.nnb[i]]) > 0) for i in range(moving.n))
        assert nl.candidate_additions == round_ + 1  # they joined the candidates: the skin list serves on
        for _ in range(3):
            moving.advance(0.002)
            nl.update(moving.pos, moving.h, moving.n, moving.permute)
            assert _exact_pairs(moving, nl) == moving.true_pairs()
    # Each injection expired the list before (3 rebuilds); now only the skin's use does, once in 18 steps.
    assert nl.rebuilds - first_rebuilds <= 1, nl.rebuilds - first_rebuilds
    # a list that is not exact now (only some rows were updated) is not passed off as one
    moving.advance(0.002)
    nl.update(moving.pos, moving.h, moving.n, moving.permute, active=lambda: np.arange(10))
    first = moving.n
    _add(moving, 5, rng)
    nl.add(moving.pos, moving.h, first, moving.n)
    assert not nl.current


@pytest.mark.parametrize("periodic", [False, True])
def test_removal_keeps_a_refreshed_list_exact(periodic, monkeypatch):
    """Removal while rows are stale (their candidates replaced by exact rows, searched afresh until
    the next build): the stale marks follow their rows through the renumbering, so the list stays
    exact at every later step without a rebuild at the removal."""
    monkeypatch.setattr(nbmod, "MAX_STALE", 0.5)
    rng = np.random.default_rng(8)
    moving = _fast_few(periodic, True, fast=4)
    nl = NeighbourList(3, 2.0, moving.n, periodic, np.zeros(3), np.ones(3), skin=0.4)
    nl._interval = 50.0  # lists may take a skin
    removals = 0
    for step in range(40):
        moving.advance(0.002)
        nl.update(moving.pos, moving.h, moving.n, moving.permute)
        assert _exact_pairs(moving, nl) == moving.true_pairs(), step
        if nl._nstale and nl.margin > 0.0 and step % 2:
            fate = ((rng.random(moving.n) < 0.05) & (moving.ids >= 4)).astype(np.int8)  # the fast ones stay
            n, rebuilds = moving.n, nl.rebuilds
            _remove(moving, fate)
            nl.remove(fate, n)
            assert nl._nstale > 0 and nl.rebuilds == rebuilds
            removals += 1
    assert removals >= 3 and nl.refreshes > 5

def test_a_weaker_row_test_is_caught(monkeypatch):
    """The per-row test can fail the checker too: under-reporting the neighbourhood's excess
    lets pairs go missing."""
    real = nbmod.particle_excess

    def weak(pos, h, pos0, h0, n, support, limit, periodic, box, u):
        top = real(pos, h, pos0, h0, n, support, limit, periodic, box, u)
        u[:n] = np.minimum(u[:n], -0.25 * limit * h0[:n])  # as if nobody had used more than half the skin
        return top

    monkeypatch.setattr(nbmod, "particle_excess", weak)
    monkeypatch.setattr(nbmod, "MAX_STALE", 0.5)
    moving = _fast_few(True, False, fast=20)
    nl = NeighbourList(3, 2.0, moving.n, True, np.zeros(3), np.ones(3), skin=0.4)
    with pytest.raises(AssertionError):
        missing, _ = _follow(moving, nl, 30, dt=0.002)
        assert sum(missing) == 0


def test_a_weaker_criterion_is_caught(monkeypatch):
    """The checker above can fail: under-reporting the displacements lets pairs go missing."""
    monkeypatch.setattr(nbmod, "skin_used", lambda *args: 0.25 * skin_used(*args))
    moving = MovingSet(700, True, True)
    nl = NeighbourList(3, 2.0, moving.n, True, np.zeros(3), np.ones(3), skin=0.4)
    with pytest.raises(AssertionError):
        missing, _ = _follow(moving, nl, 80, dt=0.002)
        assert sum(missing) == 0


# -- whole runs: with a skin = without, bit for bit ------------------------------------------------
def _scene_simulation(path, overrides, skin):
    scene = load_scene(path, overrides)
    physics = dataclasses.replace(physics_from_scene(scene), skin=skin)
    effects = effects_from_scene(scene, physics, Accounting())
    dt_empty = next((physics.c_cfl * e.delta / e.v_inj for e in effects if isinstance(e, L1Injector)), None)
    o = scene["output"]
    return Simulation(physics, particles_from_scene(scene, physics), t0=scene["time"]["t_start"],
                      dt_max=min(o["dt_snapshot"], o["dt_rates"]), effects=effects, dt_empty=dt_empty)


SPEC_STREAM = ("injection.opening_measure", "full")
SCENE_RUNS = {
    "sod": ("sod.yaml", [("initial_conditions.n_per_length", 200), ("time.t_end", 0.1)], 0.1),
    "sedov": ("sedov.yaml", [("initial_conditions.n_side", 14)], 0.01),
    "werf_blob": ("blob.yaml", [("physics.kernel", "erf"), ("initial_conditions.arrangement", "lattice"),
                                ("initial_conditions.n", 1200)], 0.5),
    # t_end 2.5: the stream has reached R_in (particles came and went), the CI's budget; SPEC's
    # narrower stream (a fifth of the particles) tests the lists as well
    "binary": ("lmcb.yaml", [("injection.delta", 0.01), ("injection.h", 0.01), SPEC_STREAM], 2.5),
    "binary_asph": ("lmcb.yaml", [("injection.delta", 0.01), ("injection.h", 0.01), SPEC_STREAM,
                                  ("physics.adaptive", "asph")], 2.5),
    # block steps evaluate a subset per tick on lists updated at every tick: still history-free
    "binary_block_steps": ("lmcb.yaml", [("injection.delta", 0.01), ("injection.h", 0.01), SPEC_STREAM,
                                         ("time.block_levels", 3)], 3.0),
}


@pytest.mark.parametrize("case", list(SCENE_RUNS))
def test_run_with_skin_equals_run_without_bit_for_bit(case, monkeypatch):
    """Every particle array (NeighbourCount included), the clock and the step count are equal
    exactly, tolerance 0: the filtered list is the fresh list, in the same order, so not even
    round-off differs. Three runs: skin 0 (a fresh search every evaluation), the default skin
    (which falls back to fresh exact lists where the flow moves too fast for it), and a skin
    of h used at every build, so that lists are reused in every scene."""
    path, overrides, t_end = SCENE_RUNS[case]
    runs = {}
    for label, skin in (("none", 0.0), ("default", Physics().skin), ("forced", 1.0)):
        with monkeypatch.context() as m:
            if label == "forced":
                m.setattr(nbmod, "MIN_LIFETIME", 0.0)
            runs[label] = sim = _scene_simulation(SCENES / path, overrides, skin)
            sim.advance_to(t_end)
    a = runs["none"]
    # skin 0: every evaluation searched afresh (block steps: often only the active rows)
    assert a.scheme.neighbours.rebuilds + a.scheme.neighbours.row_searches == a.scheme.neighbours.evaluations
    for label in ("default", "forced"):
        b = runs[label]
        assert a.step_count == b.step_count and a.t == b.t and a.p.n == b.p.n and a.p.n > 0
        for name in a.p.fields:
            assert np.array_equal(getattr(a.p, name)[: a.p.n], getattr(b.p, name)[: b.p.n]), (label, name)
    forced = runs["forced"].scheme.neighbours
    assert forced.rebuilds < 0.75 * forced.evaluations, (forced.rebuilds, forced.evaluations)
    if case in ("sod", "sedov"):
        # Lists were kept by refreshing their stale rows (lmcb.engine.neighbours, partial refresh), too.
        assert runs["default"].scheme.neighbours.refreshes > 0
    if case.startswith("binary"):
        acc = runs["forced"].effects[-1].accounting
        assert acc.injected.count > 0 and acc.accreted.count + acc.lost.count > 0  # particles came and went
        assert forced.candidate_additions > 0  # injected particles joined a skin list, which then served on


def test_lists_thrown_away_at_random_steps_change_nothing():
    """What a restart does (a fresh list at whatever step the run stopped): no effect on the run."""
    path, overrides, t_end = SCENE_RUNS["sedov"]
    plain = _scene_simulation(SCENES / path, overrides, Physics().skin)
    poked = _scene_simulation(SCENES / path, overrides, Physics().skin)
    rng = np.random.default_rng(2)
    while plain.t < t_end:
        plain.step()
        poked.step()
        if rng.random() < 0.3:
            poked.scheme.invalidate_grid()
    assert poked.scheme.neighbours.rebuilds > plain.scheme.neighbours.rebuilds
    for name in plain.p.fields:
        assert np.array_equal(getattr(plain.p, name)[: plain.p.n], getattr(poked.p, name)[: poked.p.n]), name


# -- how often lists are rebuilt ------------------------------------------------------------------
def _box_simulation(n, speed, skin, shear=0.0):
    """bench_step.py's set-up: random positions in the periodic unit box, ~58 neighbours, random
    velocities of amplitude ``speed`` and a shear flow v_x = shear sin(2 pi y)."""
    rng = np.random.default_rng(1)
    pos = rng.random((n, 3))
    vel = speed * (rng.random((n, 3)) - 0.5)
    vel[:, 0] += shear * np.sin(2 * np.pi * pos[:, 1])
    p = Particles(n)
    p.add(pos, vel, 1.0 / n, 1.2 / n ** (1 / 3), 1.0, 1.0)
    ph = Physics(dim=3, kernel="cubic", periodic=True, box_lo=(0, 0, 0), box_hi=(1, 1, 1), skin=skin)
    return Simulation(ph, p)


def test_slow_flow_rebuilds_far_less_often_than_it_steps():
    sim = _box_simulation(4000, 0.1, Physics().skin)  # Mach ~ 0.05, Courant steps
    for _ in range(60):
        sim.step()
    nl = sim.scheme.neighbours
    assert nl.evaluations == 61
    assert nl.rebuilds <= nl.evaluations / 4, nl.rebuilds
    assert nl.sorts <= 2  # the memory order is kept too


def test_fast_flow_falls_back_to_a_fresh_exact_list():
    """Particles crossing h every step would exhaust any skin at once: the list is then searched
    at the support alone (cheaper), and moves back to a skin when the flow slows. (Random
    velocities cannot do that, the Courant step shrinks with the approach speeds; a supersonic
    shear flow, like a disc's, does.)"""
    sim = _box_simulation(4000, 0.1, Physics().skin, shear=20.0)  # Mach ~ 20
    for _ in range(3):
        sim.step()
    nl = sim.scheme.neighbours
    assert nl.margin == 0.0
    rebuilds, evaluations = nl.rebuilds, nl.evaluations
    for _ in range(5):
        sim.step()
    assert nl.rebuilds - rebuilds == nl.evaluations - evaluations == 5
    sim.p.vel[: sim.p.n] *= 1e-3
    sim.p.acc[: sim.p.n] = 0.0
    for _ in range(5):
        sim.step(1e-4)
    assert nl.margin == Physics().skin


@pytest.mark.parametrize("levels", [0, 3])
def test_asph_binary_gathered_by_h_equals_the_uniform_cells_bit_for_bit(monkeypatch, levels):
    """The ASPH binary's builds gather from the larger-h side (``gather_half_by_h``: h spans the
    stream's 0.01 to the cap), and under block steps its ticks search their rows on the same small
    cells (``_search_rows_by_h``); with that path switched off (ratio infinite) the run is the same
    to the last bit: the list is the same list, in the same order."""
    path, overrides, _ = SCENE_RUNS["binary_asph"]
    overrides = overrides + [("time.block_levels", levels)]
    runs = {}
    for label, ratio in (("by_h", nbmod.VARIABLE_H_RATIO), ("uniform", np.inf)):
        with monkeypatch.context() as m:
            m.setattr(nbmod, "VARIABLE_H_RATIO", ratio)
            runs[label] = sim = _scene_simulation(SCENES / path, overrides, Physics().skin)
            sim.advance_to(1.5)
    a, b = runs["by_h"], runs["uniform"]
    assert a.scheme.neighbours.builds_by_h > 0 and b.scheme.neighbours.builds_by_h == 0
    assert (a.scheme.neighbours.row_searches_by_h > 0) == (levels > 0) and b.scheme.neighbours.row_searches_by_h == 0
    assert a.step_count == b.step_count and a.t == b.t and a.p.n == b.p.n and a.p.n > 100
    for name in a.p.fields:
        assert np.array_equal(getattr(a.p, name)[: a.p.n], getattr(b.p, name)[: b.p.n]), name
