"""Mass transfer through L1: the injection cone and its native sites (paper §2, SPEC §1).

A cone with its apex at L1 and its axis along -x (towards the primary), full opening angle
``opening`` and height ``height``, holds a fixed lattice of native sites of spacing delta
(the creation radius), aligned on the apex; the apex itself is not a site. At every step a
site with no particle within delta receives one: position = the site, velocity = v_inj along
the unit vector from the apex to the site (``velocity="radial"``: the stream opens as in the
paper) or along the axis (``"axial"``), density rho_inj, thermal energy eps(T_inj, gamma), mass
m = rho_inj delta^3 and the case's h. Ids are never reused (``Particles.next_id``).

The stream rate follows from the geometry: a site is refilled once the particle it made has
moved delta away, so the cone's widest cross-section, the base layer of ``base_sites`` sites,
feeds about base_sites * v_inj / delta particles per unit time (sites further up the cone are
shadowed by the particles streaming out of the apex through them).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from lmcb.engine.physics.external import roche_acceleration, roche_potential


def full_opening(opening_rad: float, measure: str) -> float:
    """The cone's full apex angle from the scene's ``opening_rad`` read as ``measure``
    (``full``: the apex angle itself, SPEC §1; ``half``: the axis-to-rim angle)."""
    if measure not in ("full", "half"):
        raise ValueError(f"injection.opening_measure: {measure!r} is not one of 'full', 'half'")
    return opening_rad if measure == "full" else 2.0 * opening_rad


def base_sites(sites: np.ndarray) -> int:
    """The number of sites in the cone's base layer (its widest cross-section)."""
    return int(np.isclose(sites[:, 0], sites[:, 0].min()).sum())


def site_count(delta: float, opening: float, height: float, dim: int) -> float:
    """An upper bound of ``len(native_sites(...))`` (and of the candidates it loops over), from the
    parameters alone: layer i of height/delta holds at most (2 i tan(opening/2) + 1)^(dim-1) sites."""
    layers = math.floor(height / delta + 1e-9)
    return float(layers) * (2.0 * layers * math.tan(0.5 * opening) + 1.0) ** (dim - 1)


def native_sites(apex_x: float, delta: float, opening: float, height: float, dim: int) -> np.ndarray:
    """Lattice points of spacing delta inside the cone (apex excluded), as an (k, 3) array."""
    if not (delta > 0 and height >= delta and 0 < opening < math.pi):
        raise ValueError(f"injection: need delta > 0, height >= delta and 0 < opening < pi "
                         f"(got delta={delta}, height={height}, opening={opening})")
    tan_half = math.tan(0.5 * opening)
    sites = []
    layers = int(math.floor(height / delta + 1e-9))
    for i in range(1, layers + 1):
        s = i * delta
        reach = int(math.floor(s * tan_half / delta + 1e-9))
        for j in range(-reach, reach + 1):
            for k in (range(-reach, reach + 1) if dim == 3 else (0,)):
                if math.hypot(j * delta, k * delta) <= s * tan_half + 1e-12:
                    sites.append((apex_x - s, j * delta, k * delta))
    return np.asarray(sites, dtype=float)


@njit(cache=True)
def site_gaps(sites, pos, n, radius, lo, cell_size, ncell, cell_start, use_grid, near2):
    """near2[s] = the squared distance from site s to its nearest particle, or radius^2 when none
    lies closer than ``radius``. A site is free when near2 >= delta^2 (no particle within delta).

    With ``use_grid`` the particles are sorted by the cells of the current neighbour grid
    and only the cells within radius are searched; otherwise ``_site_gaps_scan``.
    """
    r2 = radius * radius
    near2[:] = r2
    if not use_grid:
        _site_gaps_scan(sites, pos, n, radius, near2)
        return near2
    nx, ny, nz = ncell[0], ncell[1], ncell[2]
    span = int(math.ceil(radius / cell_size))
    for s in range(sites.shape[0]):
        sx, sy, sz = sites[s, 0], sites[s, 1], sites[s, 2]
        best = r2
        cx = int((sx - lo[0]) / cell_size)
        cy = int((sy - lo[1]) / cell_size)
        cz = int((sz - lo[2]) / cell_size)
        for gx in range(max(cx - span, 0), min(cx + span, nx - 1) + 1):
            for gy in range(max(cy - span, 0), min(cy + span, ny - 1) + 1):
                for gz in range(max(cz - span, 0), min(cz + span, nz - 1) + 1):
                    c = (gx * ny + gy) * nz + gz
                    for j in range(cell_start[c], cell_start[c + 1]):
                        dx = pos[j, 0] - sx
                        dy = pos[j, 1] - sy
                        dz = pos[j, 2] - sz
                        best = min(best, dx * dx + dy * dy + dz * dz)
        near2[s] = best
    return near2


@njit(cache=True)
def _site_gaps_scan(sites, pos, n, radius, near2):
    """``site_gaps`` without a grid: one pass over the particles, testing against the sites only
    those inside the cone's bounding box widened by radius (the stream's head, a few hundred)."""
    lo = np.empty(3)
    hi = np.empty(3)
    for d in range(3):
        lo[d] = sites[:, d].min() - radius
        hi[d] = sites[:, d].max() + radius
    for j in range(n):
        x, y, z = pos[j, 0], pos[j, 1], pos[j, 2]
        if x < lo[0] or x > hi[0] or y < lo[1] or y > hi[1] or z < lo[2] or z > hi[2]:
            continue
        for s in range(sites.shape[0]):
            dx = x - sites[s, 0]
            dy = y - sites[s, 1]
            dz = z - sites[s, 2]
            near2[s] = min(near2[s], dx * dx + dy * dy + dz * dz)


#: How injection places a particle at a free site (``L1Injector``'s ``placement``).
PLACEMENTS = ("site", "continuous")
#: ``continuous`` placement's sub-checks are at most this many delta / v_inj apart. The ballistic
#: model of the half-angle cone at delta = 0.01 (delta / v_inj = 0.04) injects 1094 per unit time
#: with checks every 0.0002, 1092 every 0.0008 (this spacing), 1060 every 0.002, 929 every 0.012
#: (the cap of a block-step cycle, c_cfl delta / v_inj): +-0.5 % from the drawn steps.
SUBCHECK = 0.02


class L1Injector:
    """Create particles at the free native sites of the L1 cone every step.

    Parameters
    ----------
    binary : lmcb.engine.binary.Binary
    delta : float
        Site spacing and creation radius.
    v_inj, rho_inj, eint_inj, h : float
        Stream speed, density, specific thermal energy and smoothing length (code units).
    opening, height : float
        Full opening angle (rad) and height of the cone.
    dim : int
    accounting : lmcb.engine.domain.Accounting
    velocity : {"radial", "axial"}
        Direction of the new particles' velocity: from the apex through the site, or along -x.
    placement : {"site", "continuous"}
        Where a particle created at a free site starts: on the site (the rule applied at the checks'
        cadence, so the stream thins as the checks grow apart: the steps, or block-step cycles), or
        ``continuous``: the rule replayed at sub-checks over the step just taken, each particle
        made at the sub-check its site became free and carried since along its direction (the rule
        in the limit of checks at every instant, whatever the step; ``SUBCHECK``).
    """

    def __init__(self, binary, delta, v_inj, rho_inj, eint_inj, h, opening, height, dim, accounting,
                 velocity="radial", placement="site"):
        self.binary = binary
        self.apex = np.array([binary.l1, 0.0, 0.0])
        self.delta = float(delta)
        self.sites = native_sites(binary.l1, delta, opening, height, dim)
        if velocity == "radial":
            rel = self.sites - self.apex
            self.directions = rel / np.linalg.norm(rel, axis=1)[:, None]
        elif velocity == "axial":
            self.directions = np.tile([-1.0, 0.0, 0.0], (len(self.sites), 1))
        else:
            raise ValueError(f"injection.velocity: {velocity!r} is not one of 'radial', 'axial'")
        self.v_inj, self.rho_inj, self.eint_inj, self.h = float(v_inj), float(rho_inj), float(eint_inj), float(h)
        self.mass = self.rho_inj * self.delta**3
        self.accounting = accounting
        if placement not in PLACEMENTS:
            raise ValueError(f"injection.placement: {placement!r} is not one of {', '.join(map(repr, PLACEMENTS))}")
        self.placement = placement
        self._near2 = np.zeros(len(self.sites))
        # the sites' bounding box widened by delta: particles outside it cannot block a site
        self._box_lo = self.sites.min(axis=0) - self.delta
        self._box_hi = self.sites.max(axis=0) + self.delta
        self._acc = np.zeros((len(self.sites), 3))

    def apply(self, sim) -> int:
        """Inject at every free site; returns how many particles were created."""
        p = sim.p
        if self.placement == "continuous":
            new, age = self._freed_since_last_check(sim)
        else:
            new, age = self._free_now(sim), None
        if new.size == 0:
            return 0
        pos = self.sites[new]
        if age is not None:
            pos = pos + (self.v_inj * age)[:, None] * self.directions[new]
        vel = self.v_inj * self.directions[new]
        k = new.size
        first = p.n
        p.add(pos, vel, self.mass, self.h, self.rho_inj, self.eint_inj)
        sim.scheme.particles_added(p, first)  # the grid of the free-site search no longer applies
        rows = slice(first, first + k)
        # The first half kick of a new particle uses the external field at its site (its SPH
        # forces arrive with the next evaluation).
        b = self.binary
        acc = self._acc[:k]
        acc[:] = 0.0
        roche_acceleration(pos, np.arange(k), b.m1, b.m2, b.separation, b.omega, acc)
        p.acc[rows] = acc
        p.deint[rows] = 0.0
        p.divv[rows] = 0.0
        p.cs[rows] = math.sqrt(sim.physics.gamma * (sim.physics.gamma - 1.0) * self.eint_inj / sim.physics.mu)
        p.vsig[rows] = p.cs[rows]
        p.hdt[rows] = self.h
        phi = np.array([roche_potential(*x, b.m1, b.m2, b.separation, b.omega) for x in pos])
        self.accounting.injected.add(np.full(k, self.mass), vel, np.full(k, self.eint_inj), phi)
        return k

    def _free_now(self, sim):
        """The sites free at the present positions (no particle within delta)."""
        p = sim.p
        grid = sim.scheme.neighbours.grid if sim.scheme.grid_valid else None
        if grid is not None and grid.periodic:
            grid = None
        near2 = self._near2
        if grid is None:
            site_gaps(self.sites, p.pos, p.n, self.delta, np.zeros(3), 1.0, np.ones(3, np.int64),
                      np.zeros(2, np.int64), False, near2)
        else:
            site_gaps(self.sites, p.pos, p.n, self.delta, grid.lo, grid.cell_size, grid.ncell,
                      sim.scheme.neighbours.cell_start, True, near2)
        return np.flatnonzero(near2 >= self.delta * self.delta)

    def _freed_since_last_check(self, sim):
        """``continuous`` placement: the free-site rule replayed at sub-checks no further apart than
        SUBCHECK delta / v_inj over the step just taken (``sim.last_dt``), the particles near the
        sites carried back along their velocities, each new one forward from its site and sub-check.
        Returns the sites filled and the age at the present time of the particle each got (a site
        may appear more than once)."""
        p = sim.p
        span = float(getattr(sim, "last_dt", 0.0) or 0.0)
        checks = int(math.ceil(span * self.v_inj / (SUBCHECK * self.delta)))
        if checks <= 1:
            new = self._free_now(sim)
            return new, np.zeros(new.size)
        n = p.n
        x, u = p.pos[:n], p.vel[:n]
        back = x - u * span
        inside = (np.all((x >= self._box_lo) & (x <= self._box_hi), axis=1)
                  | np.all((back >= self._box_lo) & (back <= self._box_hi), axis=1))
        x, u = x[inside], u[inside]
        made, ages = [], []
        made_pos = np.empty((0, 3))
        d2 = self.delta * self.delta
        near2 = self._near2
        for k in range(1, checks + 1):
            before = span * (checks - k) / checks  # this sub-check's time before the present
            if made:
                sites = np.concatenate(made)
                travelled = (self.v_inj * (np.concatenate(ages) - before))[:, None]
                made_pos = self.sites[sites] + travelled * self.directions[sites]
            pts = np.ascontiguousarray(np.concatenate([x - u * before, made_pos]))
            site_gaps(self.sites, pts, pts.shape[0], self.delta, np.zeros(3), 1.0, np.ones(3, np.int64),
                      np.zeros(2, np.int64), False, near2)
            free = np.flatnonzero(near2 >= d2)
            if free.size:
                made.append(free)
                ages.append(np.full(free.size, before))
        if not made:
            return np.zeros(0, np.int64), np.zeros(0)
        return np.concatenate(made), np.concatenate(ages)



def ballistic_stream_rate(sites: np.ndarray, directions: np.ndarray, v_inj: float, delta: float,
                          dt: float, t_end: float, binary=None, t_skip: float | None = None,
                          jitter: float = 0.5, seed: int = 0) -> float:
    """Injection rate (particles per unit time) that the cone's geometry sets, without SPH forces.

    The free-site rule applied every ``dt`` to test particles: straight lines at v_inj, or, with
    ``binary``, orbits in the co-rotating Roche field (gravity, centrifugal and Coriolis terms,
    leapfrog): near L1 the saddle accelerates the stream by ~25 % across the cone's height and the
    Coriolis term shifts it sideways by about a site spacing, which changes how often a site is
    shadowed. A particle stops mattering once it leaves the sites' bounding box widened by delta.
    The rate is counted after ``t_skip`` (default: twice the time to cross that box), so it is the
    steady rate a run's ``rates.csv`` shows before the stream meets anything.

    The sites are a lattice and are refilled in step, so a fixed step resonates with the time a
    particle takes to clear its site (delta / v_inj): at delta = 5e-3 the rate of one fixed dt
    differs from the next by up to 30 %. A run's steps vary from one to the next, so each step
    here is drawn uniformly from dt (1 +- ``jitter``) (seeded: the same answer every call).
    """
    from scipy.spatial import cKDTree  # a test of the geometry, not the step: kept out of import time

    lo, hi = sites.min(axis=0) - delta, sites.max(axis=0) + delta
    t_skip = 2.0 * (hi[0] - lo[0]) / v_inj if t_skip is None else t_skip
    pos, vel = np.empty((0, 3)), np.empty((0, 3))
    made, t = 0, 0.0

    def accel(x, v):
        a = np.zeros_like(x)
        if binary is not None and len(x):
            roche_acceleration(x, np.arange(len(x)), binary.m1, binary.m2, binary.separation, binary.omega, a)
            a[:, 0] += 2.0 * binary.omega * v[:, 1]
            a[:, 1] -= 2.0 * binary.omega * v[:, 0]
        return a

    rng = np.random.default_rng(seed)
    while t < t_end:
        step = dt * (1.0 + jitter * (2.0 * rng.random() - 1.0))
        if len(pos):
            dist, _ = cKDTree(pos).query(sites, distance_upper_bound=delta)
            free = ~(dist < delta)
        else:
            free = np.ones(len(sites), dtype=bool)
        if t >= t_skip:
            made += int(free.sum())
        pos = np.concatenate([pos, sites[free]])
        vel = np.concatenate([vel, v_inj * directions[free]])
        vel = vel + 0.5 * step * accel(pos, vel)
        pos = pos + vel * step
        vel = vel + 0.5 * step * accel(pos, vel)
        t += step
        keep = np.all((pos >= lo) & (pos <= hi), axis=1)
        pos, vel = pos[keep], vel[keep]
    return made / (t - t_skip)
