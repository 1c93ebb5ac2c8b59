"""A simulation: particles, a scheme, the clock, and one leapfrog step at a time.

Orchestration only (plain Python): the per-particle work happens in the compiled kernels
of ``lmcb.engine.integrate``, ``lmcb.engine.eos`` and the scheme's step variant.
"""
from __future__ import annotations

import numpy as np

from lmcb.engine.eos import ideal_gas
from lmcb.engine.health import VIOLATIONS, HealthError, first_violation
from lmcb.engine.integrate import final_kick, final_kick_rotating, kick_drift_predict, particle_timesteps, timestep_limits
from lmcb.engine import blocksteps
from lmcb.engine.blocksteps import BlockCycle
from lmcb.engine.physics import evolved
from lmcb.engine.physics.conduction import conduction_timestep, length_factor
from lmcb.engine.physics.external import add_coriolis, orbital_timestep, orbital_timesteps, roche_potential_array
from lmcb.engine.particles import Particles
from lmcb.engine.scheme import Physics, Scheme


class Simulation:
    """Advance a particle set under a scheme with a global, adaptive time step.

    Parameters
    ----------
    physics : Physics
        The scene's physics.
    particles : Particles
        Initial state (density must be set for continuity-density runs).
    t0 : float
        Initial time.
    dt_max : float, optional
        Upper bound on the step (e.g. the output cadence).
    initialise : bool
        Evaluate the derivatives of the initial state (False when the state, derivatives
        included, comes from a checkpoint).
    effects : list
        Per-step effects that add or remove particles (``lmcb.engine.injection.L1Injector``,
        ``lmcb.engine.domain.ShellBoundary``), applied in order after each step.
    dt_empty : float
        Step used while the domain holds no particle (before the first injection).
    """

    def __init__(self, physics: Physics, particles: Particles, t0: float = 0.0, dt_max: float = np.inf,
                 initialise: bool = True, effects=(), dt_empty: float | None = None):
        self.physics = physics
        self.p = particles
        self.t = float(t0)
        self.step_count = 0
        self.particle_steps = 0
        self.dt_max = float(dt_max)
        self.scheme = Scheme(physics, capacity=particles.capacity)
        self._dtc = np.empty(particles.capacity)
        self._dtf = np.empty(particles.capacity)
        self._cond_ell = length_factor(physics.kernel_obj.support)
        self.last_dt = np.nan
        self.dt_limiter = ""
        self.effects = list(effects)
        self.rejected_steps = 0
        self.min_dt = np.inf  # shortest step taken (a health counter of record.json)
        self._saved = None
        self.dt_empty = dt_empty
        self.binary = physics.binary_obj
        self.blocks = BlockCycle(physics.block_levels) if physics.block_levels else None
        self.stiff_caps: dict = {}  # block steps, stiff terms: particle id -> longest step (_advance_blocks)
        p = self.p
        n = p.n
        if physics.adaptive == "constant" and n and np.ptp(p.h[:n]) > 1e-12 * p.h[:n].max():
            # The constant-h variant pairs with h_i alone; unequal h would break the pair symmetry.
            raise ValueError("adaptive: 'constant' needs one smoothing length for every particle "
                             f"(got h from {p.h[:n].min():.4g} to {p.h[:n].max():.4g}); use 'asph' or equal h")
        if initialise:
            p.vpred[:n] = p.vel[:n]
            p.epred[:n] = p.eint[:n]
            if physics.continuity:
                p.rhopred[:n] = p.rho[:n]
            self.scheme.derivatives(p)
        self.check_health()

    # -- the step -------------------------------------------------------------------------
    def next_dt(self) -> float:
        """Global step from the Courant and force limits (SPEC §3), capped by ``dt_max``."""
        p = self.p
        if p.n == 0:
            # Nothing to integrate: step at the injection cadence, or straight to the next output.
            dt = min(self.dt_empty if self.dt_empty is not None else np.inf, self.dt_max)
            if not np.isfinite(dt):
                raise HealthError("the domain is empty, nothing will enter it and no output time bounds the step",
                                  step=self.step_count, quantity="particles")
            self.dt_limiter = "empty"
            return float(dt)
        if self._dtc.shape[0] < p.n:
            self._dtc = np.empty(p.capacity)
            self._dtf = np.empty(p.capacity)
        ph = self.physics
        dtc, dtf, limiter = timestep_limits(p.hdt, p.vsig, p.acc, p.divv, p.eint, p.deint, p.vrate, p.n, ph.c_cfl, ph.c_force,
                                      ph.c_visc, self._dtc, self._dtf)
        dto = self._orbital_dt()
        # Explicit heat diffusion: C_cond h^2 / kappa (lmcb.engine.physics.conduction).
        dtk = (conduction_timestep(p.hdt, p.kappa, p.n, ph.c_cond, self._cond_ell, self._dtf) if ph.conduction != "none"
               else np.inf)
        dt = min(dtc, dtf, dto, dtk, self.dt_max)
        self.dt_global = dt
        self.dt_limiter = ("courant" if dt == dtc else "force" if dt == dtf else "orbital" if dt == dto
                           else "conduction" if dt == dtk else "dt_max")
        if not np.isfinite(dt) or dt < ph.dt_min:
            i = int(limiter)
            # rho and div v say a collapsing density (continuity, Werf); XSPH's correction beyond
            # the velocity itself says its weights sum past 1 (docs/stability.md).
            xsph = (f", XSPH |dv| = {np.linalg.norm(p.xsph_dv[i]) * ph.xsph_eps:.3g} against |v| = "
                    f"{np.linalg.norm(p.vel[i]):.3g}" if ph.xsph else "")
            raise HealthError(
                f"time step {dt:.3g} below time.dt_min = {ph.dt_min:.3g} at step {self.step_count} "
                f"(t = {self.t:.6g}), limited by the {self.dt_limiter} condition of particle id {int(p.ids[i])} "
                f"(v_sig = {p.vsig[i]:.3g}, |a| = {np.linalg.norm(p.acc[i]):.3g}, h = {p.h[i]:.3g}, "
                f"rho = {p.rho[i]:.3g}, div v = {p.divv[i]:.3g}{xsph})",
                particle_id=int(p.ids[i]), step=self.step_count, quantity="dt")
        if self.blocks is not None and self.dt_limiter != "dt_max":
            # A cycle of 2^L of the smallest steps, no longer than the output or injection cadence.
            cap = self.dt_max if self.dt_empty is None else min(self.dt_max, self.dt_empty)
            dt = min(dt * 2.0 ** self.blocks.levels, max(cap, dt))
        return float(dt)

    def particle_dt(self, rows) -> np.ndarray:
        """The own limit min(Courant, force, orbital) of each particle of ``rows``: what the global
        step is the minimum of (block steps take them one by one)."""
        p, ph = self.p, self.physics
        dt = np.empty(rows.shape[0])
        particle_timesteps(p.hdt, p.vsig, p.acc, p.divv, p.eint, p.deint, p.vrate, rows, ph.c_cfl, ph.c_force,
                           ph.c_visc, dt)
        if self.binary is not None or ph.point_mass is not None:
            b = self.binary
            m1, m2, a = (b.m1, b.m2, b.separation) if b is not None else (ph.point_mass, 0.0, 0.0)
            orbital_timesteps(p.pos, rows, m1, m2, a, ph.orbit_factor, dt)
        return dt

    def _orbital_dt(self) -> float:
        """The external field's own limit (``lmcb.engine.physics.external.orbital_timestep``), or inf."""
        ph = self.physics
        if self.binary is not None:
            b = self.binary
            return orbital_timestep(self.p.pos, self.p.n, b.m1, b.m2, b.separation, ph.orbit_factor)
        if ph.point_mass is not None:
            return orbital_timestep(self.p.pos, self.p.n, ph.point_mass, 0.0, 0.0, ph.orbit_factor)
        return np.inf

    def step(self, dt: float | None = None) -> float:
        """Advance by one leapfrog step (``lmcb.engine.integrate``); returns the dt used.

        With a stiff dissipation (``eos_damping``, whose pressure can grow by orders of
        magnitude within one step at a shock) the step is rejected and retried with the new
        limit when the step just taken exceeds ``blocksteps.STIFF_OVERLONG`` (2) times that limit: the lagged signal speed
        cannot see the damping switch on, and an accepted over-long step drives eps negative.
        """
        if dt is None:
            dt = self.next_dt()
        evaluated = self.p.n
        if self.blocks is not None and self.p.n:
            evaluated = self._advance_blocks(dt)
        elif not self.physics.term.stiff:
            self._advance(dt)
        else:
            backup = self._backup()
            for _ in range(30):
                self._advance(dt)
                limit = self._limit_after()
                if dt <= blocksteps.STIFF_OVERLONG * limit:
                    break
                self._restore(backup)
                self.rejected_steps += 1
                # A trial state without a usable limit (eps <= 0 somewhere, or a limit below dt_min)
                # says only that dt was too long: retry with a quarter of it.
                dt = limit if limit >= self.physics.dt_min else 0.25 * dt
                if dt < self.physics.dt_min:
                    raise HealthError(f"time step collapsed below time.dt_min = {self.physics.dt_min:.3g} at step "
                                      f"{self.step_count} (t = {self.t:.6g}) while retrying a rejected step of the "
                                      "stiff damped EoS", step=self.step_count, quantity="dt")
            else:
                raise HealthError(f"step {self.step_count} (t = {self.t:.6g}) rejected 30 times: the damped EoS "
                                  "keeps stiffening", step=self.step_count, quantity="dt")
        self.t += dt
        self.step_count += 1
        self.particle_steps += evaluated
        self.last_dt = dt
        self.min_dt = min(self.min_dt, dt)
        self.check_health()
        for effect in self.effects:
            effect.apply(self)
        return dt

    def _advance_blocks(self, cycle: float) -> int:
        """One block-step cycle (``lmcb.engine.blocksteps``). With a stiff dissipation a cycle in
        which a particle's step proved over-long is restored and retried with that particle's steps
        capped to what its new limit allows, so the stiff particles alone shorten theirs; a cap
        doubles at each cycle that passes and lapses at the cycle's length (a stiff particle
        lengthens its step by at most 2x a cycle, where its lagged limit would jump)."""
        if not self.physics.term.stiff:
            return self.blocks.advance(self, cycle)
        backup = self._backup()
        books = [(e, e.books()) for e in self.effects if hasattr(e, "books")]
        removed = self.blocks.removed
        caps = self.stiff_caps
        for _ in range(30):
            evaluated = self.blocks.advance(self, cycle, caps=caps, stiff=True)
            if not self.blocks.overlong:
                self.stiff_caps = {pid: 2.0 * c for pid, c in caps.items() if 2.0 * c < cycle}
                return evaluated
            for pid, c in self.blocks.overlong.items():
                caps[pid] = min(c, caps.get(pid, c))
            self._restore(backup)
            self.blocks.removed = removed
            for effect, state in books:
                effect.restore_books(state)
            self.rejected_steps += 1
        raise HealthError(f"block cycle at step {self.step_count} (t = {self.t:.6g}) rejected 30 times: the damped "
                          f"EoS keeps stiffening ({len(caps)} particles capped)", step=self.step_count, quantity="dt")

    def _advance(self, dt: float) -> None:
        p = self.p
        ph = self.physics
        sc = self.scheme
        if self.binary is not None:
            # Coriolis term of the first kick, explicit (its implicit half is in the final kick).
            add_coriolis(p.vel, p.n, self.binary.omega, p.acc)
        kick_drift_predict(p.pos, p.vel, p.vpred, p.acc, p.eint, p.epred, p.deint, p.rho, p.rhopred, p.divv,
                           p.n, dt, ph.continuity, ph.periodic, sc.box_lo, sc.box, ph.xsph, ph.xsph_eps, p.xsph_dv)
        ev = ph.term.evolved
        if ev is not None:
            state, spred, srate, scap = ev.arrays(p, ph)
            evolved.kick_predict(state, spred, srate, p.n, 0.5 * dt, scap)
        sc.derivatives(p)
        if ev is not None:
            evolved.kick(state, srate, p.n, 0.5 * dt, scap)
        if self.binary is not None:
            final_kick_rotating(p.vel, p.acc, p.eint, p.deint, p.rho, p.divv, p.n, dt, ph.continuity,
                                self.binary.omega)
        else:
            final_kick(p.vel, p.acc, p.eint, p.deint, p.rho, p.divv, p.n, dt, ph.continuity)

    def _limit_after(self) -> float:
        """The time-step limit of the state just computed (no dt_max cap)."""
        saved = self.dt_max
        self.dt_max = np.inf
        p = self.p
        if first_violation(p.pos, p.vel, p.rho, p.eint, p.h, p.n)[1]:
            return 0.0  # eps <= 0 or a non-finite value: the trial step was too long
        try:
            return self.next_dt()
        except HealthError:
            return 0.0  # below dt_min: the caller shortens the step
        finally:
            self.dt_max = saved

    def _backup(self) -> dict:
        p = self.p
        if self._saved is None or self._saved["capacity"] != p.capacity:
            self._saved = {"capacity": p.capacity, **{name: np.empty_like(getattr(p, name)) for name in p.fields}}
        for name in p.fields:
            self._saved[name][: p.n] = getattr(p, name)[: p.n]
        self._saved["n"] = p.n
        return self._saved

    def _restore(self, saved: dict) -> None:
        p = self.p
        for name in p.fields:
            getattr(p, name)[: saved["n"]] = saved[name][: saved["n"]]
        p.n = saved["n"]
        self.scheme.invalidate_grid()

    def advance_to(self, t_target: float, callback=None) -> None:
        """Step until ``t_target`` exactly (the last step is shortened to land on it)."""
        while self.t < t_target * (1.0 - 1e-14) and self.t < t_target - 1e-300:
            dt = min(self.next_dt(), t_target - self.t)
            self.step(dt)
            if callback is not None:
                callback(self)

    # -- diagnostics ------------------------------------------------------------------------
    def check_health(self) -> None:
        """Raise ``HealthError`` naming the particle, step and quantity of the first violation."""
        p = self.p
        i, code = first_violation(p.pos, p.vel, p.rho, p.eint, p.h, p.n)
        if code:
            quantity = VIOLATIONS[code]
            raise HealthError(
                f"particle id {int(p.ids[i])} at step {self.step_count} (t = {self.t:.6g}): {quantity} "
                f"(rho = {p.rho[i]:.4g}, eps = {p.eint[i]:.4g}, h = {p.h[i]:.4g})",
                particle_id=int(p.ids[i]), step=self.step_count, quantity=quantity)

    def pressure(self) -> np.ndarray:
        """Pressure of the current (not predicted) state, for output."""
        p = self.p
        pres = np.empty(p.n)
        cs = np.empty(p.n)
        ideal_gas(p.rho, p.eint, p.n, self.physics.gamma, self.physics.mu, pres, cs)
        return pres

    def totals(self) -> dict:
        """Mass, momentum, angular momentum and energy of the particles.

        In the binary's frame ``energy`` includes the Roche potential, so that it is the
        (mass-weighted) Jacobi integral, conserved by the external field.
        """
        p = self.p
        n = p.n
        m = p.mass[:n]
        v = p.vel[:n]
        x = p.pos[:n]
        kinetic = 0.5 * np.sum(m * np.einsum("ij,ij->i", v, v))
        thermal = np.sum(m * p.eint[:n])
        potential = 0.0
        if self.binary is not None and n:
            phi = np.empty(n)
            b = self.binary
            roche_potential_array(p.pos, n, b.m1, b.m2, b.separation, b.omega, phi)
            potential = float(np.sum(m * phi))
        return {
            "mass": float(m.sum()),
            "momentum": (m[:, None] * v).sum(axis=0),
            "angular_momentum": (m[:, None] * np.cross(x, v)).sum(axis=0),
            "kinetic": float(kinetic),
            "thermal": float(thermal),
            "potential": potential,
            "energy": float(kinetic + thermal + potential),
        }


__all__ = ["Simulation", "Particles", "Physics"]
