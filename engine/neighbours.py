"""Neighbour search for variable smoothing lengths: a cell list and a brute-force reference.

Pairs are defined symmetrically, as the equations need them (C.7): i and j interact when

    |r_i - r_j| < support * h_ij,        h_ij = (h_i + h_j) / 2,

so the list of i holds j exactly when the list of j holds i, and pairwise forces cancel.

The fast path bins particles into cubic cells of side ``cell_size`` >= support * max(h),
sorts the particles by cell (the caller permutes its arrays with the returned order, which
makes the later gather loops walk memory almost sequentially), and gathers for every i the
particles of the neighbouring cells into a fixed-stride list ``nbr[i, :nnb[i]]``. A fixed
stride keeps the search a single parallel pass without races; the capacity grows when a
particle overflows it, and the search is then repeated. Unused dimensions (1D, 2D) hold a
single cell. The cell list was chosen over a tree because the scenes of the engine core have
nearly uniform h, where a 27-cell gather does no wasted work and vectorises; the benchmark
``benchmarks/bench_step.py`` measures it against the C reference. Scenes with a wide range
of h (ASPH in the binary) would favour a tree, whose cost does not grow with max(h)/min(h).

``brute_force_pairs`` is the O(N^2) reference that the tests compare the fast path against.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

#: Most cells a grid may have, relative to the particle number (keeps empty cells cheap).
MAX_CELLS_PER_PARTICLE = 4


class NeighbourGrid:
    """Cell geometry for one build: origin, cell size, cells per dimension, periodicity."""

    def __init__(self, lo, cell_size, ncell, periodic, box):
        self.lo = np.asarray(lo, dtype=np.float64)
        self.cell_size = float(cell_size)
        self.ncell = np.asarray(ncell, dtype=np.int64)
        self.periodic = bool(periodic)
        self.box = np.asarray(box, dtype=np.float64)


def plan_grid(pos, n, dim, search_radius, periodic=False, box_lo=None, box_hi=None):
    """Choose the cell grid for ``n`` particles whose largest interaction radius is given.

    The cell side is at least ``search_radius`` (so that neighbouring cells hold every
    partner) and grows when the particles' bounding box would need more than
    ``MAX_CELLS_PER_PARTICLE * n`` cells (sparse, spread-out sets).
    """
    if search_radius <= 0.0 or not math.isfinite(search_radius):
        raise ValueError(f"neighbour search radius must be positive and finite (got {search_radius})")
    if periodic:
        lo = np.zeros(3)
        lo[:dim] = box_lo[:dim]
        extent = np.zeros(3)
        extent[:dim] = np.asarray(box_hi[:dim]) - np.asarray(box_lo[:dim])
        if np.any(extent[:dim] < 2.0 * search_radius):
            raise ValueError(
                f"periodic box {extent[:dim].tolist()} is smaller than twice the interaction "
                f"radius {search_radius:.4g}: the minimum-image convention would miss pairs")
    else:
        p = pos[:n, :]
        lo = p.min(axis=0) if n else np.zeros(3)
        extent = (p.max(axis=0) - lo) if n else np.zeros(3)
        lo = lo.copy()
    cell = search_radius
    budget = max(MAX_CELLS_PER_PARTICLE * max(n, 1), 27)
    while True:
        ncell = np.ones(3, dtype=np.int64)
        for d in range(dim):
            ncell[d] = max(1, int(extent[d] / cell)) if periodic else int(extent[d] / cell) + 1
        if int(np.prod(ncell)) <= budget:
            break
        cell *= 1.25
    if periodic:
        # Cells must tile the periodic box exactly; their side is then >= search_radius.
        cell_side = extent[:dim] / ncell[:dim]
        cell = float(cell_side.min())
        if not np.allclose(cell_side, cell, rtol=1e-12):
            raise ValueError("periodic boxes must be cubes in the used dimensions "
                             f"(got extents {extent[:dim].tolist()})")
    box = np.zeros(3)
    if periodic:
        box[:dim] = extent[:dim]
    return NeighbourGrid(lo, cell, ncell, periodic, box)


@njit(cache=True)
def bin_particles(pos, n, lo, cell_size, ncell, cell_of, cell_start, order):
    """Counting sort of particles into cells: cell index, cell start offsets and order.

    After the call, particles ``order[cell_start[c]:cell_start[c+1]]`` lie in cell c.
    """
    nx, ny, nz = ncell[0], ncell[1], ncell[2]
    ntot = nx * ny * nz
    for c in range(ntot + 1):
        cell_start[c] = 0
    inv = 1.0 / cell_size
    for i in range(n):
        cx = min(max(int((pos[i, 0] - lo[0]) * inv), 0), nx - 1)
        cy = min(max(int((pos[i, 1] - lo[1]) * inv), 0), ny - 1)
        cz = min(max(int((pos[i, 2] - lo[2]) * inv), 0), nz - 1)
        c = (cx * ny + cy) * nz + cz
        cell_of[i] = c
        cell_start[c + 1] += 1
    for c in range(ntot):
        cell_start[c + 1] += cell_start[c]
    fill = cell_start[:ntot].copy()
    for i in range(n):
        c = cell_of[i]
        order[fill[c]] = i
        fill[c] += 1


@njit(parallel=True, cache=True)
def gather_neighbours(pos, h, n, support, hmax, lo, cell_size, ncell, periodic, box,
                      cell_start, nbr, nnb):
    """Fill ``nbr[i, :nnb[i]]`` with every j != i with |r_ij| < support (h_i + h_j)/2.

    Particles must be sorted by cell (``bin_particles`` then a permutation). Returns the
    total number of pairs and the largest per-particle count, which exceeds the list's
    stride when the caller must grow it and search again.
    """
    nx, ny, nz = ncell[0], ncell[1], ncell[2]
    cap = nbr.shape[1]
    last = cap - 1
    half_support = 0.5 * support
    inv = 1.0 / cell_size
    total = 0
    largest = 0
    for i in prange(n):
        xi, yi, zi = pos[i, 0], pos[i, 1], pos[i, 2]
        hi = h[i]
        reach = support * 0.5 * (hi + hmax)
        span = int(math.ceil(reach * inv))
        cx = min(max(int((xi - lo[0]) * inv), 0), nx - 1)
        cy = min(max(int((yi - lo[1]) * inv), 0), ny - 1)
        cz = min(max(int((zi - lo[2]) * inv), 0), nz - 1)
        sx, sy, sz = min(span, nx // 2) if periodic and nx > 1 else span, \
            min(span, ny // 2) if periodic and ny > 1 else span, \
            min(span, nz // 2) if periodic and nz > 1 else span
        if nx == 1:
            sx = 0
        if ny == 1:
            sy = 0
        if nz == 1:
            sz = 0
        count = 0
        slot = 0
        for ox in range(cx - sx, cx + sx + 1):
            shx = 0.0
            gx = ox
            if periodic:
                if gx < 0:
                    gx += nx
                    shx = box[0]
                elif gx >= nx:
                    gx -= nx
                    shx = -box[0]
            elif gx < 0 or gx >= nx:
                continue
            for oy in range(cy - sy, cy + sy + 1):
                shy = 0.0
                gy = oy
                if periodic:
                    if gy < 0:
                        gy += ny
                        shy = box[1]
                    elif gy >= ny:
                        gy -= ny
                        shy = -box[1]
                elif gy < 0 or gy >= ny:
                    continue
                for oz in range(cz - sz, cz + sz + 1):
                    shz = 0.0
                    gz = oz
                    if periodic:
                        if gz < 0:
                            gz += nz
                            shz = box[2]
                        elif gz >= nz:
                            gz -= nz
                            shz = -box[2]
                    elif gz < 0 or gz >= nz:
                        continue
                    c = (gx * ny + gy) * nz + gz
                    # Shifting i rather than j keeps the inner loop free of periodic logic.
                    xs = xi + shx
                    ys = yi + shy
                    zs = zi + shz
                    for j in range(cell_start[c], cell_start[c + 1]):
                        dx = xs - pos[j, 0]
                        dy = ys - pos[j, 1]
                        dz = zs - pos[j, 2]
                        rmax = half_support * (hi + h[j])
                        inside = (dx * dx + dy * dy + dz * dz < rmax * rmax) & (j != i)
                        # Branch-free compaction (as in ../shared/bench): always store, advance
                        # only for a neighbour; past the stride keep overwriting the last slot.
                        nbr[i, slot] = j
                        count += inside
                        slot = count if count < last else last
        nnb[i] = min(count, cap)
        total += count
        largest = max(largest, count)
    return total, largest


@njit(cache=True)
def brute_force_pairs(pos, h, n, support, periodic, box):
    """All ordered pairs (i, j), i != j, with |r_ij| < support h_ij, by testing every pair.

    The reference the cell list is tested against (O(N^2)); minimum image when periodic.
    """
    out = []
    for i in range(n):
        for j in range(n):
            if i == j:
                continue
            r2 = 0.0
            for d in range(3):
                dx = pos[i, d] - pos[j, d]
                if periodic and box[d] > 0.0:
                    dx -= box[d] * np.rint(dx / box[d])
                r2 += dx * dx
            rmax = support * 0.5 * (h[i] + h[j])
            if r2 < rmax * rmax:
                out.append((i, j))
    return out


class NeighbourList:
    """A reusable neighbour list with its cell-list buffers (no allocation per step).

    Parameters
    ----------
    dim : int
        Dimension of the scene (unused coordinates are zero).
    support : float
        Kernel support in units of h.
    capacity : int
        Number of particles the buffers can hold (grown on demand).
    periodic : bool, box_lo, box_hi
        Periodic box, when the scene has one.
    stride : int
        Initial capacity of each particle's neighbour row.
    """

    def __init__(self, dim, support, capacity, periodic=False, box_lo=None, box_hi=None, stride=64):
        self.dim = dim
        self.support = float(support)
        self.periodic = bool(periodic)
        self.box_lo = None if box_lo is None else np.asarray(box_lo, dtype=float)
        self.box_hi = None if box_hi is None else np.asarray(box_hi, dtype=float)
        self.nbr = np.zeros((capacity, stride), dtype=np.int32)
        self.nnb = np.zeros(capacity, dtype=np.int32)
        self.cell_of = np.zeros(capacity, dtype=np.int64)
        self.order = np.zeros(capacity, dtype=np.int64)
        self.cell_start = np.zeros(28, dtype=np.int64)
        self.grid = None
        self.pairs = 0
        self.rebuilds = 0

    def ensure_capacity(self, capacity):
        if capacity > self.nbr.shape[0]:
            stride = self.nbr.shape[1]
            self.nbr = np.zeros((capacity, stride), dtype=np.int32)
            self.nnb = np.zeros(capacity, dtype=np.int32)
            self.cell_of = np.zeros(capacity, dtype=np.int64)
            self.order = np.zeros(capacity, dtype=np.int64)

    def sort_order(self, pos, h, n):
        """Bin ``n`` particles; returns the permutation that sorts them by cell.

        The caller applies it to every per-particle array, then calls ``search``.
        """
        hmax = float(h[:n].max()) if n else 1.0
        self.grid = plan_grid(pos, n, self.dim, self.support * hmax, self.periodic, self.box_lo, self.box_hi)
        ncells = int(np.prod(self.grid.ncell))
        if self.cell_start.shape[0] < ncells + 1:
            self.cell_start = np.zeros(ncells + 1, dtype=np.int64)
        self.ensure_capacity(n)
        g = self.grid
        bin_particles(pos, n, g.lo, g.cell_size, g.ncell, self.cell_of, self.cell_start, self.order)
        return self.order[:n]

    def search(self, pos, h, n):
        """Fill the list for particles already sorted by ``sort_order`` (same positions)."""
        g = self.grid
        g_bins = self.cell_start
        # Sorted positions need cell_start only, which permutation does not change.
        hmax = float(h[:n].max()) if n else 1.0
        while True:
            total, largest = gather_neighbours(pos, h, n, self.support, hmax, g.lo, g.cell_size, g.ncell,
                                               g.periodic, g.box, g_bins, self.nbr, self.nnb)
            if largest < self.nbr.shape[1]:  # the last slot is the compaction scratch
                break
            # Grow with head-room so that a slowly densifying flow does not search twice each step.
            self.nbr = np.zeros((self.nbr.shape[0], int(largest * 1.25) + 8), dtype=np.int32)
        self.pairs = int(total)
        self.rebuilds += 1
        return self.nbr, self.nnb
