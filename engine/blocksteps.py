"""Individual (block) time steps: a power-of-two hierarchy inside one synchronised cycle.

A cycle is 2^L of the shortest particle step at its start (L = ``time.block_levels``; shorter
when an output or the injection cadence comes first), cut into 2^30 ticks (``TICK_BITS``). A
particle of level k steps 2^k ticks, the largest its own limits allow (Courant, force, orbital:
those of the global step, ``Simulation.particle_dt``), so it can shorten its step at any time
down to the tick while others keep theirs. Its step is the global
scheme's kick-drift-kick (``lmcb.engine.integrate``) with its own dt (Price et al. 2018, §2.3.2):
the first half kick when its step starts, a drift of every particle at every tick that
something happens, the prediction v* = v^1/2 + (t - t_mid) a for everyone, an evaluation of the
particles whose steps end, and their closing half kick. At the cycle's end every step ends
together, so snapshots, effects (injection, removal, merging), checkpoints, energy totals and
health checks see a synchronised state, exactly as with the global step. The domain boundary
also removes, at every tick, the particles whose step ends there and that crossed it (their state
is whole): a particle falling through R_in leaves within its own step, as with the global step,
instead of plunging on towards the star until the cycle's end.

Two rules keep neighbours' steps close, which a stream hitting a quiet disc needs:

- a particle's level is at most its neighbours' + 2 (steps within 4x: Saitoh & Makino 2009);
- a particle whose neighbour has just taken a step more than 4x shorter is woken: its step is
  cut to end at the next tick of level (neighbour's + 2), and its first half kick is corrected
  to the shortened step (Durier & Dalla Vecchia 2012). Its drift so far used the longer kick,
  an error of the order of the step's force change that the global step does not make.

A step may also only start where its level's ticks fall (T a multiple of 2^k), so the hierarchy
stays nested and the cycle ends synchronised. The cost is counted in evaluations
(``Simulation.particle_steps`` adds the evaluated particles only), so s per particle-step stays
comparable with the global step; the skipped particles still cost their drift and prediction
at every tick. A tick's list upkeep scales with its active rows (``NeighbourList.update(...,
active=)``: their rows alone, searched among the particles around them), and the limiter at a
cycle's start reads the list of the cycle-end evaluation, which injection and removal keep exact.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from lmcb.engine.health import HealthError
from lmcb.engine.integrate import kick_row, rotating_kick_row
from lmcb.engine.jitopts import PRANGE
from lmcb.engine.physics import evolved

#: Ticks per cycle, 2^TICK_BITS: a particle may shorten its step down to cycle / 2^30 within a
#: cycle (the cycle itself is 2^block_levels of the shortest step at its start), so a step that
#: must fall mid-cycle always can (Gadget's integer time line does the same).
TICK_BITS = 30


@njit(cache=True)
def levels_from_dt(dt, idx, delta, top, level):
    """level[idx[a]] = the largest k <= top with 2^k delta <= dt[a], at least 0."""
    for a in range(idx.shape[0]):
        ratio = dt[a] / delta
        if not ratio >= 2.0:  # also NaN
            level[idx[a]] = 0
        elif ratio >= 2.0**top:  # also inf
            level[idx[a]] = top
        else:
            level[idx[a]] = math.frexp(ratio)[1] - 1  # ratio = m 2^e, 1/2 <= m < 1: 2^(e-1) <= ratio < 2^e


@njit(cache=True)
def limit_by_neighbours(idx, level, nbr, nnb, spread):
    """Saitoh & Makino (2009): level_i <= level_j + spread_j for every neighbour j, for i in ``idx``
    (spread 2, steps within 4x; 1 beside a stiff particle, ``BlockCycle``).

    Sweeps until nothing changes (a level only falls, so it ends within top + 1 sweeps);
    returns the sweeps made.
    """
    sweeps = 0
    changed = True
    while changed:
        changed = False
        sweeps += 1
        for a in range(idx.shape[0]):
            i = idx[a]
            lo = level[i]
            for k in range(nnb[i]):
                j = nbr[i, k]
                lo = min(lo, level[j] + spread[j])
            if lo < level[i]:
                level[i] = lo
                changed = True
    return sweeps


@njit(cache=True)
def align_levels(idx, level, tick):
    """A step starting at ``tick`` may only be of a level whose ticks fall there (tick = m 2^k)."""
    for a in range(idx.shape[0]):
        i = idx[a]
        while level[i] > 0 and tick % (1 << level[i]) != 0:
            level[i] -= 1


@njit(cache=True)
def wake_neighbours(act, level, tick_start, tick_end, nbr, nnb, tick, delta, vel, acc, eint, deint, rho, divv,
                    continuity, state, srate, scap, spread):
    """Cut the running steps of neighbours more than 2^spread times longer than a new step (Durier &
    Dalla Vecchia 2012; spread as in ``limit_by_neighbours``); returns how many were cut.

    The cut step ends at the first tick after ``tick`` of level (new + spread); its first half kick,
    given for the old length, is corrected to the new one, that of the evolved state ``state``
    (rate ``srate``, within [0, scap]; empty: none) included.
    """
    woken = 0
    for a in range(act.shape[0]):
        i = act[a]
        cap = level[i] + spread[i]
        for k in range(nnb[i]):
            j = nbr[i, k]
            if tick_end[j] == tick or tick_start[j] == tick or level[j] <= cap:
                continue
            span = 1 << cap
            end = (tick // span + 1) * span
            old = tick_end[j] - tick_start[j]
            if end >= tick_end[j]:
                continue
            dhalf = 0.5 * (end - tick_start[j] - old) * delta  # < 0: less of the first kick
            for d in range(3):
                vel[j, d] += dhalf * acc[j, d]
            eint[j] += dhalf * deint[j]
            if continuity:
                rho[j] *= math.exp(-dhalf * divv[j])
            if state.shape[0]:
                state[j] = min(max(state[j] + dhalf * srate[j], 0.0), scap)
            tick_end[j] = end
            level[j] = cap
            woken += 1
    return woken


@njit(cache=True, **PRANGE)
def half_kick(idx, tick_start, tick_end, delta, vel, acc, eint, deint, rho, divv, continuity):
    """v += dt_i/2 a, eps += dt_i/2 deps/dt (and rho *= exp(-dt_i/2 div v)) for i in ``idx``."""
    for a in prange(idx.shape[0]):
        i = idx[a]
        kick_row(i, vel, acc, eint, deint, rho, divv, 0.5 * (tick_end[i] - tick_start[i]) * delta, continuity)


@njit(cache=True, **PRANGE)
def half_kick_rotating(idx, tick_start, tick_end, delta, vel, acc, eint, deint, rho, divv, continuity, omega):
    """The closing half kick with the implicit Coriolis term (``lmcb.engine.integrate.final_kick_rotating``)."""
    for a in prange(idx.shape[0]):
        i = idx[a]
        dt = (tick_end[i] - tick_start[i]) * delta
        k = dt * omega
        rotating_kick_row(i, vel, acc, eint, deint, rho, divv, 0.5 * dt, k, 1.0 / (1.0 + k * k), continuity)


@njit(cache=True)
def add_coriolis_rows(idx, vel, omega, acc):
    """acc_i += -2 Omega x v_i for i in ``idx`` (the explicit half of the trapezoidal rule)."""
    for a in range(idx.shape[0]):
        i = idx[a]
        acc[i, 0] += 2.0 * omega * vel[i, 1]
        acc[i, 1] -= 2.0 * omega * vel[i, 0]


@njit(cache=True, **PRANGE)
def drift_and_predict(pos, vel, vpred, acc, eint, epred, deint, rho, rhopred, divv, tick_start, tick_end, n, dt,
                      tick, delta, continuity, periodic, box_lo, box, xsph, xsph_eps, xsph_dv):
    """Every particle drifts by dt with its half-step velocity; then v*, eps* (and rho*) at ``tick``.

    The prediction is the linear one of the global step, v* = v^1/2 + (t - t_mid) a about the
    middle of each particle's own step: for a particle whose step ends now, v^1/2 + dt_i/2 a.
    """
    for i in prange(n):
        lead = (tick - 0.5 * (tick_start[i] + tick_end[i])) * delta
        for d in range(3):
            drift = vel[i, d] + xsph_eps * xsph_dv[i, d] if xsph else vel[i, d]
            x = pos[i, d] + dt * drift
            if periodic and box[d] > 0.0:
                x = box_lo[d] + (x - box_lo[d]) % box[d]
            pos[i, d] = x
            vpred[i, d] = vel[i, d] + lead * acc[i, d]
        epred[i] = eint[i] + lead * deint[i]
        if continuity:
            rhopred[i] = rho[i] * math.exp(-lead * divv[i])


#: A stiff term's step (the damped EoS) is rejected when it was longer than this many times the limit
#: its particle ends it with: the global step retries it whole (``Simulation.step``), block steps cap
#: the particle (``BlockCycle._find_overlong``).
STIFF_OVERLONG = 2.0


def _stiff_margin(rows, stiff, level):
    """A level lower where the stiff term sets the limit: half the step its limit allows, so that
    the limit may halve within the step before the cycle is rejected for it."""
    sel = rows[stiff]
    level[sel] = np.maximum(level[sel] - 1, 0)


def _apply_caps(caps, rows, ids, delta, top, level):
    """level[i] = min(level[i], the level of caps[ids[i]]) for the rows whose particle id ``caps``
    names (``caps``: particle id -> the longest step it may take)."""
    if not caps or rows.shape[0] == 0:
        return
    want = np.fromiter(caps.keys(), dtype=np.int64, count=len(caps))
    cap = np.fromiter(caps.values(), dtype=np.float64, count=len(caps))
    order = np.argsort(want)
    want, cap = want[order], cap[order]
    at = np.minimum(np.searchsorted(want, ids[rows]), want.shape[0] - 1)
    hit = want[at] == ids[rows]
    sel = rows[hit]
    capped = np.empty(sel.shape[0], dtype=level.dtype)
    levels_from_dt(cap[at[hit]], np.arange(sel.shape[0]), delta, top, capped)
    level[sel] = np.minimum(level[sel], capped)


class BlockCycle:
    """Advance a ``Simulation`` by one cycle of individual steps (see the module docstring).

    Counters (for record.json and the tests): ``evaluations`` (particles evaluated),
    ``ticks`` (evaluation rounds), ``woken`` (steps cut by the wake-up rule), ``removed``
    (particles removed at a tick by the domain boundary, ``_remove_crossed``).
    """

    def __init__(self, levels: int):
        self.levels = int(levels)
        self.overlong = {}  # stiff terms: particle id -> the step it should have taken (``advance``)
        self._spread_buf = np.zeros(0, dtype=np.int64)
        # evaluations by depth below the cycle (0: a step of the whole cycle, L: of its shortest
        # step at the start, deeper: woken, capped or shortened within the cycle)
        self.by_depth = np.zeros(TICK_BITS + 1, dtype=np.int64)
        self.evaluations = 0
        self.ticks = 0
        self.woken = 0
        self.removed = 0
        self.last_occupancy = np.zeros(self.levels + 1)

    def advance(self, sim, cycle: float, caps: dict | None = None, stiff: bool = False) -> int:
        """Advance every particle by ``cycle``; returns the particles evaluated.

        ``caps`` (particle id -> the longest step it may take) bounds those particles' levels. With
        ``stiff`` a step whose particle ends it with a limit below half its length (or with eps <= 0)
        stops the cycle at that tick: ``overlong`` then maps each such particle to the step its limit
        allows, for the caller to restore the cycle's start and retry with those caps
        (``Simulation._advance_blocks``), the block form of the global step's rejection.
        """
        p, ph, sc = sim.p, sim.physics, sim.scheme
        self.overlong = {}
        stiff_rows = ph.term.stiff_rows if stiff else None
        n = p.n
        top = TICK_BITS
        last = 1 << top
        delta = cycle / last
        omega = sim.binary.omega if sim.binary is not None else 0.0
        ev = ph.term.evolved
        # the term's evolved state (av_mm's alpha), kicked with each half kick: empty arrays without one
        state, spred, srate, scap = ev.arrays(p, ph) if ev is not None else (sc._empty, sc._empty, sc._empty, 0.0)

        def kick_state(rows):
            if ev is not None:
                evolved.kick_rows(rows, p.tick_start, p.tick_end, delta, state, srate, scap)
        every = np.arange(n)
        self.plan_levels(sim, delta, caps, stiff_rows)
        p.tick_start[:n] = 0
        p.tick_end[:n] = 1 << p.level[:n]
        # Occupancy of the levels in use, counted from the cycle's own (top) level down.
        self.last_occupancy = np.bincount(top - p.level[:n], minlength=self.levels + 1) / max(n, 1)
        if omega:
            add_coriolis_rows(every, p.vel, omega, p.acc)
        half_kick(every, p.tick_start, p.tick_end, delta, p.vel, p.acc, p.eint, p.deint, p.rho, p.divv,
                  ph.continuity)
        kick_state(every)
        evaluated = 0
        tick = 0
        while tick < last:
            nxt = int(p.tick_end[:n].min())
            drift_and_predict(p.pos, p.vel, p.vpred, p.acc, p.eint, p.epred, p.deint, p.rho, p.rhopred, p.divv,
                              p.tick_start, p.tick_end, n, (nxt - tick) * delta, nxt, delta, ph.continuity,
                              ph.periodic, sc.box_lo, sc.box, ph.xsph, ph.xsph_eps, p.xsph_dv)
            if ev is not None:
                evolved.predict_at_tick(state, spred, srate, p.tick_start, p.tick_end, n, nxt, delta, scap)
            tick = nxt
            evaluated += sc.derivatives(p, tick=tick)  # may reorder the particles: indices after it
            self.ticks += 1
            act = sc.rows  # the particles whose step ends now, as evaluated
            self.by_depth += np.bincount(top - p.level[act], minlength=top + 1)
            if omega:
                half_kick_rotating(act, p.tick_start, p.tick_end, delta, p.vel, p.acc, p.eint, p.deint, p.rho,
                                   p.divv, ph.continuity, omega)
            else:
                half_kick(act, p.tick_start, p.tick_end, delta, p.vel, p.acc, p.eint, p.deint, p.rho, p.divv,
                          ph.continuity)
            kick_state(act)
            if tick < last:
                act = self._remove_crossed(sim, act)
                n = p.n
                if n == 0:
                    break
            dt = sim.particle_dt(act)
            if stiff_rows is not None and self._find_overlong(p, act, dt, delta, top, stiff_rows):
                break
            if tick == last:
                break
            shortest = dt.min() if act.size else np.inf
            if shortest < max(ph.dt_min, delta):
                i = act[np.argmin(dt)]
                # a negative limit comes from eps <= 0 (the cooling limit C eps / |deps/dt|): say so
                state = (f"eps = {p.eint[i]:.3g} <= 0 after its step" if not p.eint[i] > 0.0 else
                         f"v_sig = {p.vsig[i]:.3g}, |a| = {np.linalg.norm(p.acc[i]):.3g}, div v = {p.divv[i]:.3g}")
                raise HealthError(f"time step {shortest:.3g} of particle id {int(p.ids[i])} below "
                                  f"{'time.dt_min' if shortest < ph.dt_min else 'the cycle resolution'} = "
                                  f"{max(ph.dt_min, delta):.3g} at t = {sim.t + tick * delta:.6g} "
                                  f"(block steps; {state}, h = {p.h[i]:.3g}, rho = {p.rho[i]:.3g})",
                                  particle_id=int(p.ids[i]), step=sim.step_count, quantity="dt")
            levels_from_dt(dt, act, delta, top, p.level)
            if stiff_rows is not None:
                _stiff_margin(act, stiff_rows(p, act), p.level)
            _apply_caps(caps, act, p.ids, delta, top, p.level)
            align_levels(act, p.level, tick)
            nbr, nnb = sc.neighbours.nbr, sc.neighbours.nnb
            spread = self._spread(p, stiff_rows)
            limit_by_neighbours(act, p.level, nbr, nnb, spread)
            self.woken += wake_neighbours(act, p.level, p.tick_start, p.tick_end, nbr, nnb, tick, delta, p.vel,
                                          p.acc, p.eint, p.deint, p.rho, p.divv, ph.continuity, state, srate, scap,
                                          spread)
            p.tick_start[act] = tick
            p.tick_end[act] = tick + (1 << p.level[act])
            if omega:
                add_coriolis_rows(act, p.vel, omega, p.acc)
            half_kick(act, p.tick_start, p.tick_end, delta, p.vel, p.acc, p.eint, p.deint, p.rho, p.divv,
                      ph.continuity)
            kick_state(act)
        self.evaluations += evaluated
        return evaluated

    def plan_levels(self, sim, delta: float, caps: dict | None = None, stiff_rows=None) -> None:
        """Levels of a new cycle of ticks ``delta`` into ``p.level`` from the limits of the last
        evaluation: each particle's own limit rounded down to a power of two of ticks, a level lower
        where the stiff term sets it, ``caps`` applied, then within 4x of its neighbours' steps."""
        p, sc = sim.p, sim.scheme
        if not sc.neighbours.current:
            # The limiter needs the lists of the present particles; injection and removal since
            # the last evaluation keep them (``NeighbourList.add``, ``remove``), a resume does not.
            sc.neighbours.update(p.pos, p.h, p.n, p.permute, reorder=False)
        every = np.arange(p.n)
        levels_from_dt(sim.particle_dt(every), every, delta, TICK_BITS, p.level)
        if stiff_rows is not None:
            _stiff_margin(every, stiff_rows(p, every), p.level)
        _apply_caps(caps, every, p.ids, delta, TICK_BITS, p.level)
        limit_by_neighbours(every, p.level, sc.neighbours.nbr, sc.neighbours.nnb, self._spread(p, stiff_rows))

    def counters(self) -> dict:
        """What record.json keeps of the cycles (``lmcb.engine.run``): ticks, steps cut by the
        wake-up, removals at a tick, and the evaluations by depth below the cycle (trailing zeros
        dropped; those of rejected cycles included, so their sum exceeds ``particle_steps`` by the
        work a stiff case's rejections cost), where the work goes."""
        last = int(np.flatnonzero(self.by_depth)[-1]) + 1 if self.by_depth.any() else 0
        return {"ticks": self.ticks, "woken": self.woken, "removed_at_ticks": self.removed,
                "evaluations_by_depth": self.by_depth[:last].tolist()}

    def state(self) -> np.ndarray:
        """The counters as one int array (a checkpoint's), ``restore_state``'s input."""
        return np.concatenate([[self.ticks, self.woken, self.removed, self.evaluations], self.by_depth])

    def restore_state(self, state) -> None:
        state = np.asarray(state, dtype=np.int64)
        self.ticks, self.woken, self.removed, self.evaluations = (int(x) for x in state[:4])
        self.by_depth[:] = state[4:4 + self.by_depth.shape[0]]

    def _spread(self, p, stiff_rows):
        """Levels a neighbour may sit above each particle: 2 (steps within 4x), 1 beside a particle
        where the stiff term sets the limit, whose neighbours' pressure it reads as of their last
        evaluation (the damped EoS's p* follows their own div v: a neighbour compressed since then
        would push back too little)."""
        n = p.n
        if self._spread_buf.shape[0] < n:
            self._spread_buf = np.full(max(n, 2 * self._spread_buf.shape[0]), 2, dtype=np.int64)
        spread = self._spread_buf[:n]
        if stiff_rows is None:
            return spread  # 2 everywhere, never written
        spread[:] = 2
        spread[stiff_rows(p, np.arange(n))] = 1
        return spread

    def _find_overlong(self, p, act, dt, delta, top, stiff_rows) -> bool:
        """Record in ``overlong`` the particles of ``act`` whose step just taken exceeds
        ``STIFF_OVERLONG`` times their new limit ``dt`` where the stiff term sets it (``stiff_rows``), or left eps <= 0 or
        non-finite: the limit the damped EoS switches on within a step is invisible at its start."""
        taken = (p.tick_end[act] - p.tick_start[act]) * delta
        e = p.eint[act]
        broken = ~(e > 0.0) | ~np.isfinite(e) | ~np.isfinite(dt)
        bad = broken | ((taken > STIFF_OVERLONG * dt) & stiff_rows(p, act))
        if not bad.any():
            return False
        rows = act[bad]
        level = np.empty(rows.shape[0], dtype=p.level.dtype)
        levels_from_dt(dt[bad], np.arange(rows.shape[0]), delta, top, level)
        # eps <= 0 says only that the step was too long: a quarter of it (as the global step retries)
        level[broken[bad]] = p.level[rows[broken[bad]]] - 2
        for i, k in zip(rows, level):
            self.overlong[int(p.ids[i])] = (1 << max(min(int(k), int(p.level[i]) - 1), 0)) * delta
        return True

    def _remove_crossed(self, sim, act):
        """The domain boundary's removal of the particles whose step ends at this tick
        (``remove_rows`` of the effects that have one: ``lmcb.engine.domain.ShellBoundary``); returns
        the active rows left, renumbered. Between synchronisations only those particles have a
        whole state to book; without this, one falling through R_in early in a cycle plunges on
        towards the star until the cycle's end, on ever shorter steps."""
        for effect in sim.effects:
            remove_rows = getattr(effect, "remove_rows", None)
            fate = None if remove_rows is None else remove_rows(sim, act)
            if fate is not None:
                kept = fate == 0
                self.removed += int(act.shape[0] - np.count_nonzero(kept[act]))
                act = (np.cumsum(kept) - 1)[act[kept[act]]]
        return act
