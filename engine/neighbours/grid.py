"""Cell grids of the neighbour search: planning a grid (dense or sparse) and binning particles into it.

A grid's cells are cubes of side >= the search radius, so that every partner of a particle lies in
its cell or in one of the cells next to it; unused dimensions (1D, 2D) hold a single cell. A dense
grid stores a start offset per cell (``bin_particles``); a sparse one, too large for that, only its
occupied cells (``bin_occupied``). ``near_particles`` finds the particles around a few rows (a
block-step tick) so that only those need binning.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

#: Most cells a grid may have, relative to the particle number (keeps empty cells cheap).
MAX_CELLS_PER_PARTICLE = 4
#: Largest cell count of a sparse grid (``plan_grid``): cell indices must fit 64-bit integers.
SPARSE_MAX_CELLS = 2**62


class NeighbourGrid:
    """Cell geometry for one build: origin, cell size, cells per dimension, periodicity."""

    def __init__(self, lo, cell_size, ncell, periodic, box, sparse=False):
        self.lo = np.asarray(lo, dtype=np.float64)
        self.cell_size = float(cell_size)
        self.ncell = np.asarray(ncell, dtype=np.int64)
        self.periodic = bool(periodic)
        self.box = np.asarray(box, dtype=np.float64)
        self.ntot = int(ncell[0]) * int(ncell[1]) * int(ncell[2])  # number of cells
        self.sparse = bool(sparse)  # only the occupied cells are stored (``bin_occupied``)


def _extent(pos, n, dim, search_radius, periodic, box_lo, box_hi):
    """Origin and extent of the region to grid, as lists of 3 floats: the periodic box, or the
    particles' bounding box. (Plain floats: the grid plans run every step, and numpy's per-call
    cost on 3-vectors was most of their time at N ~ 500.)"""
    lo = [0.0, 0.0, 0.0]
    extent = [0.0, 0.0, 0.0]
    if periodic:
        for d in range(dim):
            lo[d] = float(box_lo[d])
            extent[d] = float(box_hi[d]) - float(box_lo[d])
        if any(extent[d] < 2.0 * search_radius for d in range(dim)):
            raise ValueError(
                f"periodic box {extent[:dim]} is smaller than twice the interaction "
                f"radius {search_radius:.4g}: the minimum-image convention would miss pairs")
        if not all(abs(extent[d] / extent[0] - 1.0) <= 1e-8 + 1e-12 for d in range(dim)):  # np.allclose's test
            raise ValueError("periodic boxes must be cubes in the used dimensions "
                             f"(got extents {extent[:dim]})")
    elif n:
        blo = np.zeros(3)
        bhi = np.zeros(3)
        bounding_box(pos, n, blo, bhi)
        lo = blo.tolist()
        extent = (bhi - blo).tolist()
    return lo, extent


@njit(cache=True)
def bounding_box(pos, n, lo, hi):
    """lo, hi <- the componentwise min and max of pos[:n] (NaN when any coordinate is NaN).

    One pass in numba: numpy's axis-0 reductions of an (n, 3) array took 0.2 ms at n = 2000,
    called up to three times per step (profile of the paper-profile binary).
    """
    bad = False
    for d in range(3):
        lo[d] = pos[0, d]
        hi[d] = pos[0, d]
    for i in range(n):
        for d in range(3):
            v = pos[i, d]
            bad |= v != v
            lo[d] = min(lo[d], v)
            hi[d] = max(hi[d], v)
    if bad:
        lo[:] = np.nan
        hi[:] = np.nan


def plan_grid(pos, n, dim, search_radius, periodic=False, box_lo=None, box_hi=None, sparse_ok=False):
    """Choose the cell grid for ``n`` particles whose largest interaction radius is given.

    The cell side is at least ``search_radius`` (so that neighbouring cells hold every
    partner) and grows when the particles' bounding box would need more than
    ``MAX_CELLS_PER_PARTICLE * n`` cells (sparse, spread-out sets). With ``sparse_ok`` an open
    grid keeps the side at ``search_radius`` instead and is marked ``sparse``: its particles are
    binned by ``bin_occupied``, which stores the occupied cells only. (A disc and its stream fill
    a small part of their bounding box: at the paper profile the dense grid's cells grew to 3.8
    search radii, and the gather tested ~1000 candidates per particle for ~5 neighbours.)
    """
    if search_radius <= 0.0 or not math.isfinite(search_radius):
        raise ValueError(f"neighbour search radius must be positive and finite (got {search_radius})")
    lo, extent = _extent(pos, n, dim, search_radius, periodic, box_lo, box_hi)
    if not all(math.isfinite(e) for e in extent):
        raise ValueError(f"neighbour grid: particle positions are not finite (extent {extent})")
    cell = search_radius
    budget = max(MAX_CELLS_PER_PARTICLE * max(n, 1), 27)
    box = [0.0, 0.0, 0.0]
    while True:
        ncell = [1, 1, 1]
        for d in range(dim):
            ncell[d] = max(1, int(extent[d] / cell)) if periodic else int(extent[d] / cell) + 1
        if ncell[0] * ncell[1] * ncell[2] <= budget:
            break
        if sparse_ok and not periodic and ncell[0] * ncell[1] * ncell[2] < SPARSE_MAX_CELLS:
            return NeighbourGrid(lo, cell, ncell, False, box, sparse=True)
        cell *= 1.25
    if periodic:
        cell = extent[0] / ncell[0]  # cells tile the periodic box exactly; side >= search_radius
        box[:dim] = extent[:dim]
    return NeighbourGrid(lo, cell, ncell, periodic, box)


@njit(cache=True, inline="always")
def _axis_cell(x, lo, inv, nc):
    """Cell of coordinate x along one axis; beyond the grid, its edge cell."""
    return min(max(int((x - lo) * inv), 0), nc - 1)


@njit(cache=True, inline="always")
def _cell_index(pos, i, lo, inv, ncell):
    """Index (x, then y, then z) of particle i's cell; positions beyond the grid go to its edge cells."""
    cx = _axis_cell(pos[i, 0], lo[0], inv, ncell[0])
    cy = _axis_cell(pos[i, 1], lo[1], inv, ncell[1])
    cz = _axis_cell(pos[i, 2], lo[2], inv, ncell[2])
    return (cx * ncell[1] + cy) * ncell[2] + cz


@njit(cache=True, inline="always")
def _axis_cells(c, nc, periodic):
    """The distinct cells within one of c along an axis: (first, count); cell k is (first + k) % nc."""
    if periodic:
        if nc <= 3:
            return 0, nc
        return c - 1 + nc, 3
    first = max(c - 1, 0)
    return first, min(c + 1, nc - 1) - first + 1


@njit(cache=True)
def bin_particles(pos, n, lo, cell_size, ncell, cell_of, cell_start, order):
    """Counting sort of particles into cells: cell index, cell start offsets and order.

    After the call, particles ``order[cell_start[c]:cell_start[c+1]]`` lie in cell c, in
    ascending index order within each cell.
    """
    nx, ny, nz = ncell[0], ncell[1], ncell[2]
    ntot = nx * ny * nz
    for c in range(ntot + 1):
        cell_start[c] = 0
    inv = 1.0 / cell_size
    for i in range(n):
        c = _cell_index(pos, i, lo, inv, ncell)
        cell_of[i] = c
        cell_start[c + 1] += 1
    for c in range(ntot):
        cell_start[c + 1] += cell_start[c]
    fill = cell_start[:ntot].copy()
    for i in range(n):
        c = cell_of[i]
        order[fill[c]] = i
        fill[c] += 1


#: Bits of the cell index sorted per pass of ``radix_order``.
RADIX_BITS = 11


@njit(cache=True)
def radix_order(keys, n, order, scratch):
    """order[:n] <- the indices that sort keys[:n] (non-negative) ascending, stably.

    Least-significant-digit radix sort, ``RADIX_BITS`` a pass: O(n) per pass and as many passes
    as the largest key has digits (2 for 4 million cells), against O(n log n) for a merge sort
    (``np.argsort(kind="mergesort")`` took 1 ms at n = 1e4, the passes ~0.1 ms).
    """
    radix = 1 << RADIX_BITS
    mask = radix - 1
    largest = 0
    for i in range(n):
        order[i] = i
        largest = max(largest, keys[i])
    count = np.zeros(radix + 1, dtype=np.int64)
    src, dst = order, scratch
    shift = 0
    while shift == 0 or (largest >> shift) > 0:
        count[:] = 0
        for i in range(n):
            count[((keys[src[i]] >> shift) & mask) + 1] += 1
        for d in range(radix):
            count[d + 1] += count[d]
        for i in range(n):
            d = (keys[src[i]] >> shift) & mask
            dst[count[d]] = src[i]
            count[d] += 1
        src, dst = dst, src
        shift += RADIX_BITS
    if src is not order:
        order[:n] = src[:n]


@njit(cache=True)
def bin_occupied(pos, n, lo, cell_size, ncell, cell_of, order, scratch, cell_key, cell_start, slot_cell):
    """Sort of the particles by cell of a grid that is never enumerated; returns the occupied cells.

    The sparse counterpart of ``bin_particles``, for a grid too large to hold a start offset per
    cell: ``order`` is the particles sorted by cell (stable: ascending index within a cell, as the
    counting sort gives), ``cell_key[:nocc]`` the occupied cells' indices ascending, their slots
    ``cell_start[c]:cell_start[c + 1]``, and ``slot_cell[s]`` the occupied cell of slot s.
    O(n) whatever the bounding box (``radix_order``).
    """
    inv = 1.0 / cell_size
    for i in range(n):
        cell_of[i] = _cell_index(pos, i, lo, inv, ncell)
    radix_order(cell_of, n, order, scratch)
    nocc = 0
    previous = -1
    for s in range(n):
        key = cell_of[order[s]]
        if key != previous:
            previous = key
            cell_key[nocc] = key
            cell_start[nocc] = s
            nocc += 1
        slot_cell[s] = nocc - 1
    cell_start[nocc] = n
    return nocc


@njit(cache=True)
def near_particles(pos, n, rows, nrows, reach, max_cells, out):
    """``out[:m]`` = the particles in the cells of a mask grid (side >= ``reach``) that hold a row
    or touch one that does, ascending; returns m, or -1 when the rows' positions are not finite.

    A superset of every particle within ``reach`` of a row (its cell index differs by at most one
    along each axis), so a search binning only these finds the rows' neighbours: a block-step tick
    bins the few hundred particles around its active rows instead of all of them. The mask covers
    the rows' bounding box grown by ``reach``, with at most ``max_cells`` cells.
    """
    lo = np.empty(3)
    hi = np.empty(3)
    for d in range(3):
        lo[d] = np.inf
        hi[d] = -np.inf
    finite = True
    for a in range(nrows):
        for d in range(3):
            x = pos[rows[a], d]
            finite &= math.isfinite(x)  # min and max would pass over a NaN
            lo[d] = min(lo[d], x)
            hi[d] = max(hi[d], x)
    if not finite:
        return -1
    for d in range(3):
        lo[d] -= reach
        hi[d] += reach
    cell = reach * (1.0 + 1e-9)  # round-off must not put a pair two cells apart
    nc = np.ones(3, dtype=np.int64)
    while True:
        for d in range(3):
            nc[d] = int((hi[d] - lo[d]) / cell) + 1
        if nc[0] * nc[1] * nc[2] <= max_cells:
            break
        cell *= 1.25
    inv = 1.0 / cell
    mask = np.zeros(nc[0] * nc[1] * nc[2], dtype=np.bool_)
    for a in range(nrows):
        i = rows[a]
        cx = int((pos[i, 0] - lo[0]) * inv)
        cy = int((pos[i, 1] - lo[1]) * inv)
        cz = int((pos[i, 2] - lo[2]) * inv)
        for gx in range(max(cx - 1, 0), min(cx + 1, nc[0] - 1) + 1):
            for gy in range(max(cy - 1, 0), min(cy + 1, nc[1] - 1) + 1):
                for gz in range(max(cz - 1, 0), min(cz + 1, nc[2] - 1) + 1):
                    mask[(gx * nc[1] + gy) * nc[2] + gz] = True
    m = 0
    for j in range(n):
        qx = (pos[j, 0] - lo[0]) * inv
        qy = (pos[j, 1] - lo[1]) * inv
        qz = (pos[j, 2] - lo[2]) * inv
        # also false for NaN
        if qx >= 0.0 and qx < nc[0] and qy >= 0.0 and qy < nc[1] and qz >= 0.0 and qz < nc[2]:
            if mask[(int(qx) * nc[1] + int(qy)) * nc[2] + int(qz)]:
                out[m] = j
                m += 1
    return m
