"""The scheme: which effects a scene turns on, and the specialised step built from them.

``Physics`` (``lmcb.engine.physics_options``) is the engine-side description of a scene's physics
(plain values, validated); ``Scheme`` turns it into the compile-time constants of one
``lmcb.engine.step_loops`` variant, owns the neighbour list and evaluates the derivatives. Nothing here runs per pair: the
loops are in the generated variant; this file only decides and orchestrates.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from lmcb.engine import step_loops
from lmcb.engine.eos import ideal_gas, pressure_factor
from lmcb.engine.physics.conduction import d29_factor, viscous_diffusivity
from lmcb.engine import neighbours as neighbours_default
from lmcb.engine.physics.smoothing import asph_eta, asph_smoothing_length, gradh_newton_step
from lmcb.engine.neighbours import NeighbourList
from lmcb.engine.physics.external import point_mass_acceleration, roche_acceleration
from lmcb.engine.variants import load_variant
# Re-exported: the choices and the record live in lmcb.engine.physics_options; callers import them from here too.
from lmcb.engine.physics_options import (ADAPTIVE_MODES, BLOCK_STEP_OPTIONS, CONDUCTION_MODELS,  # noqa: F401
                                         DENSITY_MODES, DISSIPATIONS, GRADH_MAX_ITERATIONS, MAX_BLOCK_LEVELS,
                                         PAIR_LOOPS, STEP_LENGTHS, SYMMETRISATIONS, XSPH_CONTINUITY, XSPH_WEIGHTS,
                                         Physics, block_steps_allowed)


@dataclass
class Scheme:
    """Evaluates the derivatives of a particle set with the step variant of ``physics``."""

    physics: Physics
    capacity: int = 1024
    loops: object = field(init=False)
    neighbours: NeighbourList = field(init=False)

    def __post_init__(self):
        ph = self.physics
        self.loops = load_variant("lmcb.engine.step_loops", ph.variant_constants())
        # C.7's pair test is this module's own; C.8 and grad-h use the support * max(h_i, h_j) variant.
        self.neighbour_module = (load_variant("lmcb.engine.neighbours", {"PAIR_H_MAX": True}) if ph.pair_h_max
                                 else neighbours_default)
        self.neighbours = self.neighbour_module.NeighbourList(
            ph.dim, ph.kernel_obj.support, self.capacity, ph.periodic, np.array(ph.box_lo, float),
            np.array(ph.box_hi, float), skin=ph.skin)
        self.box = np.zeros(3)
        if ph.periodic:
            self.box[: ph.dim] = np.subtract(ph.box_hi, ph.box_lo)[: ph.dim]
        self.box_lo = np.zeros(3)
        self.box_lo[: ph.dim] = np.asarray(ph.box_lo, float)[: ph.dim]
        self.qmin = 0.0 if ph.kernel_obj.finite_self_term else ph.q_min
        self.binary = ph.binary_obj
        self.grid_valid = False
        # Instrumentation exists only in builds that count effects (tests).
        self.counters = np.zeros((self.capacity if ph.count_effects else 0, 4), dtype=np.int64)
        self._empty = np.zeros(0)
        self._all_rows = np.zeros(0, dtype=np.int64)
        self.rows = self._all_rows  # those of the last evaluation
        # grad-h scratch: d rho/dh and the bracket of each particle's root (reset every evaluation).
        self._drhodh = self._empty
        self._hlo = self._empty
        self._hhi = self._empty
        self._once_buf = np.zeros((step_loops.ONCE_SLICES, 0, step_loops.ONCE_FIELDS))  # forces_once's sums
        self._active = np.zeros(0, dtype=np.int8)  # forces_once: 1 on the rows being evaluated
        self._udrift = np.zeros((0, 3))  # xsph_continuity = drift: v + eps_x dv_xsph, and its divergence
        self._divu = self._empty
        self.gradh_iterations = 0   # h-rho iterations of the last evaluation
        self.gradh_residual = 0.0   # its largest relative residual |h - eta (m/rho)^(1/d)| / h

    def derivatives(self, p, tick: int | None = None) -> int:
        """Neighbours (reused across steps, ``NeighbourList.update``), then density (summation
        runs), EoS and forces; returns the number of particles evaluated.

        Uses the predicted velocity, energy and (continuity runs) density of ``p``; writes
        ``acc``, ``deint``, ``drho``, ``divv``, ``curlv``, ``vsig``, ``nnb``, ``pres``, ``cs``.
        The particles may be reordered (when the memory order has lost its locality).

        With ``tick`` (block steps, ``lmcb.engine.blocksteps``) only the particles whose step ends at
        that tick are evaluated: the pair loops and the external field run over their rows, and
        the others keep what their last evaluation wrote. Everyone's pressure is recomputed from
        the last density and the predicted energy, which is what the evaluated particles' forces
        see of the others.
        """
        ph = self.physics
        n = p.n
        if n == 0:
            self.invalidate_grid()
            return
        if ph.asph_grad_h:
            nbr, nnb = self._solve_h(p)  # h and rho together (C.11-C.12); the density is done
        else:
            if ph.adaptive == "asph":
                # C.5 from the previous density; recomputed every step.
                asph_smoothing_length(p.rho if not ph.continuity else p.rhopred, p.mass, n, ph.dim,
                                      ph.kernel_obj.support, ph.asph_n_p, ph.asph_h_max, p.h)
            # Block steps: only the rows of the particles whose step ends at this tick are read.
            active = None if tick is None else (lambda: np.flatnonzero(p.tick_end[:n] == tick))
            nbr, nnb = self.neighbours.update(p.pos, p.h, n, p.permute, active=active)
        # After the update: it may have reordered the particles.
        if tick is None:
            self.rows = self._every(n)
            p.nnb[:n] = nnb[:n]
        else:
            self.rows = np.flatnonzero(p.tick_end[:n] == tick)
            p.nnb[self.rows] = nnb[self.rows]  # the others keep the count of their last evaluation
        missing = self.physics.effects() - p.effects
        if missing:
            raise ValueError(f"particle arrays lack the fields of effect(s) {sorted(missing)}")
        if self.physics.count_effects and self.counters.shape[0] < n:
            self.counters = np.zeros((p.capacity, 4), dtype=np.int64)
        self.density(p)
        self.forces(p)
        if ph.term.rate is not None:
            ph.term.rate(self, p)
        if self.binary is not None:
            b = self.binary
            roche_acceleration(p.pos, self.rows, b.m1, b.m2, b.separation, b.omega, p.acc)
        if ph.point_mass is not None:
            point_mass_acceleration(p.pos, self.rows, ph.point_mass, p.acc)
        self.grid_valid = True
        return self.rows.shape[0]

    def _every(self, n):
        """The rows 0..n-1 (kept between evaluations: the global step allocates nothing)."""
        if self._all_rows.shape[0] < n:
            self._all_rows = np.arange(max(n, self.capacity), dtype=np.int64)
        return self._all_rows[:n]

    def _solve_h(self, p):
        """h_i = min(eta (m_i/rho_i)^(1/d), h_max) with rho_i = sum_j m_j W(r_ij, h_i), for every particle.

        Newton-Raphson with a bisection fallback (``gradh_newton_step``) from C.5 of the last density;
        each iteration updates the neighbour list for the current h (pairs within support
        max(h_i, h_j)) and sums rho_i(h_i) and d rho_i/dh_i (``gradh_density``). It stops when every
        residual |h_i - eta (m_i/rho_i)^(1/d)| / h_i is below ``Physics.asph_tol`` *before* an update,
        so the h, rho and f = 1/Omega it leaves belong together exactly. Returns (nbr, nnb).
        """
        ph = self.physics
        n = p.n
        if self._drhodh.shape[0] < p.capacity:
            self._drhodh = np.zeros(p.capacity)
            self._hlo = np.zeros(p.capacity)
            self._hhi = np.zeros(p.capacity)
        self._hlo[:n] = 0.0
        self._hhi[:n] = np.inf
        eta = asph_eta(ph.dim, ph.kernel_obj.support, ph.asph_n_p)
        # First guess: C.5 from the last density, i.e. the last h wherever the last solve converged (a rule of
        # the state alone, so a resumed run solves as the uninterrupted one did); the initial conditions' rho
        # at the first evaluation.
        asph_smoothing_length(p.rho, p.mass, n, ph.dim, ph.kernel_obj.support, ph.asph_n_p, ph.asph_h_max, p.h)
        sorts = self.neighbours.sorts
        for iteration in range(1, GRADH_MAX_ITERATIONS + 1):
            nbr, nnb = self.neighbours.update(p.pos, p.h, n, p.permute)
            if self.neighbours.sorts != sorts:  # the particles were reordered: the brackets with them
                sorts = self.neighbours.sorts
                self._hlo[:n] = 0.0
                self._hhi[:n] = np.inf
            self.loops.gradh_density(p.pos, p.mass, p.h, nbr, nnb, self._every(n), self.box, p.rho, self._drhodh)
            worst = gradh_newton_step(p.h, p.rho, self._drhodh, p.mass, n, ph.dim, eta, ph.asph_h_max, ph.asph_tol,
                                      self._hlo, self._hhi, p.fgradh)
            if worst < ph.asph_tol:
                self.gradh_iterations = iteration
                self.gradh_residual = worst
                return nbr, nnb
        raise RuntimeError(f"physics.asph.grad_h: the h-rho iteration did not converge in {GRADH_MAX_ITERATIONS} "
                           f"iterations (largest residual {worst:.3g}, physics.asph.tol = {ph.asph_tol:g})")

    def density(self, p) -> None:
        """Summation density (A.8, Shepard-normalised when asked) on the current neighbour list."""
        ph = self.physics
        if ph.continuity or ph.asph_grad_h:
            return  # grad-h: rho came with h (``_solve_h``)
        nbr, nnb, n, rows = self.neighbours.nbr, self.neighbours.nnb, p.n, self.rows
        if ph.shepard:
            if rows.shape[0] < n:
                p.rhoscratch[:n] = p.rho[:n]  # the rows not evaluated keep their density through the swap
            self.loops.density_summation(p.pos, p.mass, p.h, nbr, nnb, rows, self.box, self.qmin, p.rho,
                                         p.rhoscratch)
            p.rho, p.rhoscratch = p.rhoscratch, p.rho
        else:
            self.loops.density_summation(p.pos, p.mass, p.h, nbr, nnb, rows, self.box, self.qmin, p.rho, p.rho)

    def forces(self, p) -> None:
        """EoS, the dissipation's per-particle terms, then the pair force loop.

        The force loop takes each pair once (``Physics.pair_once``; constant h only when every h is the
        same, so that the pair's h is symmetric), the rows being evaluated marked in ``_active``
        (``step_loops.forces_once``)."""
        ph = self.physics
        n, rows = p.n, self.rows
        rho = p.rhopred if ph.continuity else p.rho
        once = ph.pair_once and (ph.adaptive != "constant" or p.h[:n].min() == p.h[:n].max())
        if once:
            self._mark(p, rows)
        try:
            ideal_gas(rho, p.epred, n, ph.gamma, ph.mu, p.pres, p.cs)
            pressure_factor(p.pres, rho, n, p.prho2)
            if ph.refine_sums:
                self.loops.shepard_sums(p.pos, p.mass, p.h, rho, self.neighbours.nbr, self.neighbours.nnb, rows,
                                        self.box, self.qmin, p.shep)
            signal_cs, dcoef = self._dissipation_terms(p, rho)
            self._transport_terms(p, rho)
            self._pair_forces(p, rho, signal_cs, dcoef, once)
            if ph.xsph and ph.continuity and ph.xsph_continuity == "drift":
                self._drift_continuity(p, rho)
        finally:
            if once:
                self._active[rows] = 0

    def _mark(self, p, rows) -> None:
        """The evaluated rows' mask and the once loops' buffers, for the current capacity."""
        if self._once_buf.shape[1] < p.n:
            self._once_buf = np.zeros((step_loops.ONCE_SLICES, p.pos.shape[0], step_loops.ONCE_FIELDS))
        if self._active.shape[0] < p.n:
            self._active = np.zeros(p.pos.shape[0], dtype=np.int8)
        self._active[rows] = 1

    def _divergence(self, p, vel, rho, out) -> None:
        """div of ``vel`` on the evaluated rows into ``out`` (``step_loops.velocity_divergence``), gathered:
        a loop this light gained nothing from each pair once (its scattered writes cost what it saved)."""
        self.loops.velocity_divergence(p.pos, vel, p.mass, p.h, rho, p.shep, self.neighbours.nbr,
                                       self.neighbours.nnb, self.rows, self.box, self.qmin, out)

    def _dissipation_terms(self, p, rho):
        """The dissipation's per-particle inputs of the force loop: (the signal's sound speed, the
        switch coefficients), from its term's ``prepare`` (``lmcb.engine.physics.terms``)."""
        prepare = self.physics.term.prepare
        return (p.cs, self._empty) if prepare is None else prepare(self, p, rho)

    def _transport_terms(self, p, rho) -> None:
        """Viscosities, the viscous stress and the conductivities of the evaluated rows."""
        ph = self.physics
        nbr, nnb, n, rows = self.neighbours.nbr, self.neighbours.nnb, p.n, self.rows
        if ph.viscosity == "constant":
            p.nu_s[:n] = ph.nu_shear
            p.nu_b[:n] = ph.nu_bulk
        elif ph.viscosity == "turbulent":
            self.loops.mixing_length_gradients(p.pos, p.vpred, p.mass, p.h, rho, p.pres, nbr, nnb, rows, self.box,
                                               self.qmin, p.aux)
            self.loops.turbulent_viscosity(p.pos, p.vpred, p.mass, p.h, rho, p.pres, p.cs, nbr, nnb, rows, self.box,
                                           self.qmin, ph.ns_m_shear * ph.ns_bracket_per_m,
                                           ph.ns_m_bulk * ph.ns_bracket_per_m, ph.mixing_length_max, p.aux,
                                           p.mixlen, p.nu_s, p.nu_b)
        if ph.viscosity != "none":
            self.loops.velocity_gradient(p.pos, p.vpred, p.mass, p.h, rho, nbr, nnb, rows, self.box, self.qmin,
                                         p.nu_s, p.nu_b, p.tau, p.nu, p.vrate, p.vheat)
        if ph.conduction == "constant":
            p.kappa[:n] = ph.kappa
        elif ph.conduction == "viscous":
            viscous_diffusivity(p.nu_s, n, d29_factor(ph.gamma), p.kappa)

    def _pair_forces(self, p, rho, signal_cs, dcoef, once) -> None:
        """The force loop: each pair once (``step_loops.forces_once``) or gathered (``forces``)."""
        ph = self.physics
        nbr, nnb, rows = self.neighbours.nbr, self.neighbours.nnb, self.rows
        if once:
            self.loops.forces_once(p.pos, p.vpred, p.mass, p.h, rho, signal_cs, p.prho2, p.exrho2, dcoef, p.shep, nbr,
                                   nnb,
                                   rows, self._active, self.box, self.qmin, ph.alpha, ph.beta, ph.xi_frac, ph.m97_k,
                                   ph.m97_beta, p.acc, p.deint, p.drho, p.divv, p.curlv, p.xsph_dv, p.vsig, p.hdt,
                                   self._once_buf)
            return
        fgradh = p.fgradh if ph.asph_grad_h else self._empty
        self.loops.forces(p.pos, p.vpred, p.mass, p.h, rho, signal_cs, p.prho2, p.exrho2, dcoef, p.tau, p.vheat,
                          p.epred, p.kappa, fgradh, p.shep, nbr, nnb, rows, self.box, self.qmin, ph.alpha, ph.beta, ph.xi_frac,
                          ph.m97_k, ph.m97_beta, p.acc, p.deint, p.drho, p.divv, p.curlv, p.xsph_dv, p.vsig, p.hdt,
                          self.counters)

    def _drift_continuity(self, p, rho) -> None:
        """A.9 with the velocity that moves the particles (A.18): drho_i/dt = -rho_i div u_i,
        u = v + eps_x dv_xsph of this evaluation, written to ``divv`` (the integrator's
        rho <- rho exp(-dt/2 div), the Courant divergence limit) and ``drho``. A.9 with v lets the
        density follow a motion the particles do not make (docs/physics.md)."""
        n, rows = p.n, self.rows
        if self._udrift.shape[0] < n:
            self._udrift = np.empty((p.pos.shape[0], 3))
            self._divu = np.empty(p.pos.shape[0])
        np.multiply(p.xsph_dv[:n], self.physics.xsph_eps, out=self._udrift[:n])
        self._udrift[:n] += p.vpred[:n]
        self._divergence(p, self._udrift, rho, self._divu)
        p.divv[rows] = self._divu[rows]
        p.drho[rows] = -rho[rows] * self._divu[rows]

    def particles_removed(self, fate, n, exact_rows=None) -> None:
        """A stable compaction removed the particles with ``fate[i] != 0`` of the first n: the
        lists are renumbered, not searched afresh (``NeighbourList.remove``; ``exact_rows``: the
        rows a block-step tick made exact)."""
        self.grid_valid = False
        self.neighbours.remove(fate, n, exact_rows)

    def particles_added(self, p, first: int) -> None:
        """Particles ``first..p.n-1`` were appended (``NeighbourList.add``)."""
        self.grid_valid = False
        self.neighbours.add(p.pos, p.h, first, p.n)

    def invalidate_grid(self) -> None:
        """The particle arrays changed (removal, injection, a restored step): the neighbour list
        and grid no longer apply; the next evaluation searches afresh."""
        self.grid_valid = False
        self.neighbours.invalidate()
