"""Mass transfer through L1: the injection cone and its native sites (paper §2, SPEC §1).

A cone with its apex at L1 and its axis along -x (towards the primary), full opening angle
``opening`` and height ``height``, holds a fixed lattice of native sites of spacing delta
(the creation radius), aligned on the apex; the apex itself is not a site. At every step a
site with no particle within delta receives one: position = the site, velocity = v_inj along
the unit vector from the apex to the site (the stream opens as in the paper), density
rho_inj, thermal energy eps(T_inj, gamma), mass m = rho_inj delta^3 and the case's h. Ids
are never reused (``Particles.next_id``).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from lmcb.engine.physics.external import roche_acceleration, roche_potential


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
def free_sites(sites, pos, n, delta, lo, cell_size, ncell, cell_start, use_grid, free):
    """free[s] = True when no particle lies within delta of site s.

    With ``use_grid`` the particles are sorted by the cells of the current neighbour grid
    and only the cells within delta are searched; otherwise ``_free_sites_scan``.
    """
    d2 = delta * delta
    if not use_grid:
        _free_sites_scan(sites, pos, n, d2, delta, free)
        return free
    nx, ny, nz = ncell[0], ncell[1], ncell[2]
    span = int(math.ceil(delta / cell_size))
    for s in range(sites.shape[0]):
        sx, sy, sz = sites[s, 0], sites[s, 1], sites[s, 2]
        ok = True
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
                        if dx * dx + dy * dy + dz * dz < d2:
                            ok = False
        free[s] = ok
    return free


@njit(cache=True)
def _free_sites_scan(sites, pos, n, d2, delta, free):
    """``free_sites`` without a grid: one pass over the particles, testing against the sites only
    those inside the cone's bounding box widened by delta (the stream's head, a few hundred)."""
    lo = np.empty(3)
    hi = np.empty(3)
    for d in range(3):
        lo[d] = sites[:, d].min() - delta
        hi[d] = sites[:, d].max() + delta
    free[:] = True
    for j in range(n):
        x, y, z = pos[j, 0], pos[j, 1], pos[j, 2]
        if x < lo[0] or x > hi[0] or y < lo[1] or y > hi[1] or z < lo[2] or z > hi[2]:
            continue
        for s in range(sites.shape[0]):
            dx = x - sites[s, 0]
            dy = y - sites[s, 1]
            dz = z - sites[s, 2]
            if dx * dx + dy * dy + dz * dz < d2:
                free[s] = False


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
    """

    def __init__(self, binary, delta, v_inj, rho_inj, eint_inj, h, opening, height, dim, accounting):
        self.binary = binary
        self.apex = np.array([binary.l1, 0.0, 0.0])
        self.delta = float(delta)
        self.sites = native_sites(binary.l1, delta, opening, height, dim)
        rel = self.sites - self.apex
        self.directions = rel / np.linalg.norm(rel, axis=1)[:, None]
        self.v_inj, self.rho_inj, self.eint_inj, self.h = float(v_inj), float(rho_inj), float(eint_inj), float(h)
        self.mass = self.rho_inj * self.delta**3
        self.accounting = accounting
        self._free = np.zeros(len(self.sites), dtype=np.bool_)
        self._acc = np.zeros((len(self.sites), 3))

    def apply(self, sim) -> int:
        """Inject at every free site; returns how many particles were created."""
        p = sim.p
        grid = sim.scheme.neighbours.grid if sim.scheme.grid_valid else None
        if grid is not None and grid.periodic:
            grid = None
        if grid is None:
            free_sites(self.sites, p.pos, p.n, self.delta, np.zeros(3), 1.0, np.ones(3, np.int64),
                       np.zeros(2, np.int64), False, self._free)
        else:
            free_sites(self.sites, p.pos, p.n, self.delta, grid.lo, grid.cell_size, grid.ncell,
                       sim.scheme.neighbours.cell_start, True, self._free)
        new = np.flatnonzero(self._free)
        if new.size == 0:
            return 0
        pos = self.sites[new]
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
