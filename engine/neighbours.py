"""Neighbour lists for variable smoothing lengths, reused across steps (Verlet skin).

Pairs are defined symmetrically, as the equations need them (C.7): i and j interact when

    |r_i - r_j| < support * h_ij,        h_ij = (h_i + h_j) / 2,

so the list of i holds j exactly when the list of j holds i, and pairwise forces cancel.

The search bins particles into cubic cells of side >= the search radius and, for each
particle, tests the particles of the 3 x 3 columns of cells around it that come after it in
cell order (``gather_half``: every pair once), into fixed-stride rows that the stride grows
to fit; two transposes and a merge complete every row, in ascending index order
(``complete_rows``). Unused dimensions (1D, 2D) hold a single cell. The cell list was chosen
over a tree because the scenes of the engine core have nearly uniform h, where cells waste
little; ``benchmarks/bench_step.py`` measures it against the C reference.

``NeighbourList.update`` reuses the search across steps (Verlet 1967): it gathers *candidates*
within (support + skin) h_ij and keeps them while no pair can have come within support h_ij
from outside (``skin_used``), so most steps neither sort, permute nor gather. When the fastest
particles have used the skin, only the rows around them are searched afresh (partial refresh,
``NeighbourList._refresh_rows``: a per-row test with a per-cell bound), until too many rows are
stale and the list is rebuilt: the life of a list is set by the flow around a particle, not by
the fastest of N (which grows with N). Every step then
filters the candidates down to the exact list (``filter_neighbours``), in ascending index
order. The pair loops therefore see the same list, term for term and in the same order, as a
search rebuilt that step: results do not depend on when the list was built, which keeps a
resumed run bit-identical to an uninterrupted one whatever step it stopped at, and a run with
a skin bit-identical to one without (tests/test_skin.py). For the same reason the memory order
of the particles (which the pair loops' sums follow) changes only by a rule of the current
state alone (``block_disorder``), never because a list happened to expire.

``brute_force_pairs`` is the O(N^2) reference that the tests compare the fast path against.
"""
from __future__ import annotations

import math

import numba
import numpy as np
from numba import njit, prange

#: Most cells a grid may have, relative to the particle number (keeps empty cells cheap).
MAX_CELLS_PER_PARTICLE = 4
#: Default skin, in units of the pair's h_ij: candidates lie within (support + skin) h_ij.
#: Measured by benchmarks/bench_skin.py (docs/design.md): on the benchmark scene (N = 1e5,
#: cubic kernel, Courant steps) 0.3-0.6 are within noise of each other, 1.3x (1 thread) and
#: 1.4x (2 threads) faster than 0; 0.4 lasts 6 steps there; 0.2 is short-lived, 0.8+ filters 2.8x.
DEFAULT_SKIN = 0.4
#: Side of a locality block, in cells: the memory order is sorted by block, then by cell.
SORT_BLOCK = 4
#: The particles are re-sorted when more than this fraction is out of block order.
SORT_DISORDER = 0.25
#: A list with a skin is built only when it is expected to serve at least this many evaluations
#: (it costs more to build and must be filtered; below this, an exact list each step is cheaper:
#: the break-even life measured by benchmarks/bench_skin.py is 1.8-2.7 evaluations).
MIN_LIFETIME = 3.0
#: Relative head-room of the reuse test over floating-point error in the displacements.
REUSE_SLACK = 1e-6
#: Partial refresh (``NeighbourList._refresh_rows``): once the global test fails, only the rows
#: that the per-row test cannot clear are searched afresh; the whole list is rebuilt when more
#: than this fraction of the rows is stale.
MAX_STALE = 0.05
#: Whether lists are refreshed row by row before being rebuilt (False: rebuilt as soon as the
#: fastest particle has used the skin; the benchmarks compare both).
PARTIAL_REFRESH = True


class NeighbourGrid:
    """Cell geometry for one build: origin, cell size, cells per dimension, periodicity."""

    def __init__(self, lo, cell_size, ncell, periodic, box):
        self.lo = np.asarray(lo, dtype=np.float64)
        self.cell_size = float(cell_size)
        self.ncell = np.asarray(ncell, dtype=np.int64)
        self.periodic = bool(periodic)
        self.box = np.asarray(box, dtype=np.float64)
        self.ntot = int(ncell[0]) * int(ncell[1]) * int(ncell[2])  # number of cells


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


def plan_grid(pos, n, dim, search_radius, periodic=False, box_lo=None, box_hi=None):
    """Choose the cell grid for ``n`` particles whose largest interaction radius is given.

    The cell side is at least ``search_radius`` (so that neighbouring cells hold every
    partner) and grows when the particles' bounding box would need more than
    ``MAX_CELLS_PER_PARTICLE * n`` cells (sparse, spread-out sets).
    """
    if search_radius <= 0.0 or not math.isfinite(search_radius):
        raise ValueError(f"neighbour search radius must be positive and finite (got {search_radius})")
    lo, extent = _extent(pos, n, dim, search_radius, periodic, box_lo, box_hi)
    if not all(math.isfinite(e) for e in extent):
        raise ValueError(f"neighbour grid: particle positions are not finite (extent {extent})")
    cell = search_radius
    budget = max(MAX_CELLS_PER_PARTICLE * max(n, 1), 27)
    while True:
        ncell = [1, 1, 1]
        for d in range(dim):
            ncell[d] = max(1, int(extent[d] / cell)) if periodic else int(extent[d] / cell) + 1
        if ncell[0] * ncell[1] * ncell[2] <= budget:
            break
        cell *= 1.25
    box = [0.0, 0.0, 0.0]
    if periodic:
        cell = extent[0] / ncell[0]  # cells tile the periodic box exactly; side >= search_radius
        box[:dim] = extent[:dim]
    return NeighbourGrid(lo, cell, ncell, periodic, box)


class BlockGrid(NeighbourGrid):
    """The locality grid: blocks (``ncell`` of them, side ``cell_size``) of ``bsize`` cells of side ``cell``."""

    def __init__(self, lo, cell, bsize, ncells, periodic, box):
        self.cell = float(cell)
        self.bsize = np.asarray(bsize, dtype=np.int64)
        self.ncells = np.asarray(ncells, dtype=np.int64)
        nblock = -(-self.ncells // self.bsize)
        super().__init__(lo, cell * float(self.bsize.max()), nblock, periodic, box)
        self.cells_per_block = int(self.bsize[0]) * int(self.bsize[1]) * int(self.bsize[2])


def plan_blocks(pos, n, dim, cell_min, periodic=False, box_lo=None, box_hi=None, block=SORT_BLOCK):
    """The locality grid that the memory order is sorted by: blocks of ``block``^dim cells.

    Unlike ``plan_grid`` it depends on the state only through coarse, quantised values, so that
    a particle at rest keeps its block while others move, h jitters or the bounding box grows:
    the cell side is ``cell_min`` rounded up to a power of 2^(1/8), and an open grid's origin
    is a multiple of the block side.
    """
    cell = 2.0 ** (math.ceil(8.0 * math.log2(cell_min)) / 8.0)
    lo, extent = _extent(pos, n, dim, 0.0, periodic, box_lo, box_hi)
    if not all(math.isfinite(e) for e in extent):
        raise ValueError(f"neighbour grid: particle positions are not finite (extent {extent})")
    bsize = [block if d < dim else 1 for d in range(3)]
    budget = max(MAX_CELLS_PER_PARTICLE * max(n, 1), 27 * block**dim)
    while True:
        ncells = [1, 1, 1]
        origin = list(lo)
        if periodic:
            ncells[:dim] = [max(1, int(extent[0] / cell))] * dim
            side = extent[0] / ncells[0]
        else:
            side = cell
            for d in range(dim):
                origin[d] = math.floor(lo[d] / (block * cell)) * (block * cell)
                ncells[d] = (int((lo[d] + extent[d] - origin[d]) / (block * cell)) + 1) * block
        if math.prod(-(-ncells[d] // bsize[d]) * bsize[d] for d in range(3)) <= budget:
            break
        cell *= 2.0
    box = [0.0, 0.0, 0.0]
    if periodic:
        box[:dim] = extent[:dim]
    return BlockGrid(origin, side, bsize, ncells, periodic, box)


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


@njit(cache=True, inline="always")
def _block_key(pos, i, lo, inv, ncells, nblock, bsize):
    """(block index, cell index within the block) of particle i on the locality grid."""
    cx = min(max(int((pos[i, 0] - lo[0]) * inv), 0), ncells[0] - 1)
    cy = min(max(int((pos[i, 1] - lo[1]) * inv), 0), ncells[1] - 1)
    cz = min(max(int((pos[i, 2] - lo[2]) * inv), 0), ncells[2] - 1)
    b = ((cx // bsize[0]) * nblock[1] + cy // bsize[1]) * nblock[2] + cz // bsize[2]
    w = ((cx % bsize[0]) * bsize[1] + cy % bsize[1]) * bsize[2] + cz % bsize[2]
    return b, w


@njit(parallel=True, cache=True)
def block_disorder(pos, n, lo, cell, ncells, nblock, bsize, block_of):
    """Number of particles whose block index is below their predecessor's in memory.

    Zero right after ``sort_by_blocks``; it grows as particles cross block faces. The block
    index orders blocks lexicographically, so the count is unchanged when an open grid grows
    by whole blocks (quantised origin, ``plan_blocks``).
    """
    inv = 1.0 / cell
    for i in prange(n):
        b, _ = _block_key(pos, i, lo, inv, ncells, nblock, bsize)
        block_of[i] = b
    count = 0
    for i in prange(1, n):
        count += block_of[i] < block_of[i - 1]
    return count


@njit(cache=True)
def sort_by_blocks(pos, n, lo, cell, ncells, nblock, bsize, key, key_start, order, block_start):
    """Counting sort by (block, cell within the block): ``order`` and each block's first row.

    Stable: particles of one cell keep their relative order, so the result depends on the
    current state and memory order alone.
    """
    inv = 1.0 / cell
    per_block = bsize[0] * bsize[1] * bsize[2]
    nblocks = nblock[0] * nblock[1] * nblock[2]
    nkeys = nblocks * per_block
    for k in range(nkeys + 1):
        key_start[k] = 0
    for i in range(n):
        b, w = _block_key(pos, i, lo, inv, ncells, nblock, bsize)
        key[i] = b * per_block + w
        key_start[key[i] + 1] += 1
    for k in range(nkeys):
        key_start[k + 1] += key_start[k]
    for b in range(nblocks + 1):
        block_start[b] = key_start[b * per_block]
    fill = key_start[:nkeys].copy()
    for i in range(n):
        order[fill[key[i]]] = i
        fill[key[i]] += 1


@njit(cache=True)
def block_starts(block_of, n, nblocks, block_start):
    """First row of every block, for particles already in block order (no disorder)."""
    b = 0
    for i in range(n):
        while b <= block_of[i]:
            block_start[b] = i
            b += 1
    while b <= nblocks:
        block_start[b] = n
        b += 1


@njit(cache=True, inline="always")
def _axis_runs(c, nc, periodic):
    """Cells c-1..c+1 of one axis as runs of consecutive cells, each seen through one image.

    Returns (runs, first, last, shift, first, last, shift): one or two runs; shift is the
    multiple of the period added to x_i (+1 for the cells wrapped from below, -1 from above).
    """
    if nc == 1:
        return 1, 0, 0, 0, 0, 0, 0
    if not periodic:
        return 1, max(c - 1, 0), min(c + 1, nc - 1), 0, 0, 0, 0
    if c == 0:
        return 2, 0, 1, 0, nc - 1, nc - 1, 1
    if c == nc - 1:
        return 2, nc - 2, nc - 1, 0, 0, 0, -1
    return 1, c - 1, c + 1, 0, 0, 0, 0


@njit(cache=True)
def _half_row(s, sx, sy, sz, sh, half_support, lo, inv, ncell, periodic, box, cell_start, order, row):
    """The partners t > s of slot s (cell order), as particle indices: each pair is found once.

    The cells within one of s's form 3 x 3 columns along z, each one or two contiguous runs
    of slots; restricting every run to slots after s halves the work without a per-pair test.
    Returns the count (beyond ``row``'s length the last entry is overwritten).
    """
    nx, ny, nz = ncell[0], ncell[1], ncell[2]
    last = row.shape[0] - 1
    xi, yi, zi = sx[s], sy[s], sz[s]
    hi = sh[s]
    cx = min(max(int((xi - lo[0]) * inv), 0), nx - 1)
    cy = min(max(int((yi - lo[1]) * inv), 0), ny - 1)
    cz = min(max(int((zi - lo[2]) * inv), 0), nz - 1)
    kx, ax0, ax1, ash, bx0, bx1, bsh = _axis_runs(cx, nx, periodic)
    ky, ay0, ay1, aysh, by0, by1, bysh = _axis_runs(cy, ny, periodic)
    kz, az0, az1, azsh, bz0, bz1, bzsh = _axis_runs(cz, nz, periodic)
    count = 0
    for ra in range(kx):
        x0, x1, xsh = (ax0, ax1, ash) if ra == 0 else (bx0, bx1, bsh)
        xs = xi + xsh * box[0]
        for gx in range(x0, x1 + 1):
            for rb in range(ky):
                y0, y1, ysh = (ay0, ay1, aysh) if rb == 0 else (by0, by1, bysh)
                ys = yi + ysh * box[1]
                for gy in range(y0, y1 + 1):
                    col = (gx * ny + gy) * nz
                    for rc in range(kz):
                        z0, z1, zsh = (az0, az1, azsh) if rc == 0 else (bz0, bz1, bzsh)
                        zs = zi + zsh * box[2]
                        first = max(cell_start[col + z0], s + 1)
                        end = cell_start[col + z1 + 1]
                        if count + (end - first) <= last:
                            # Room for the whole run: the compaction's dependence chain is one add.
                            for t in range(first, end):
                                dx = xs - sx[t]
                                dy = ys - sy[t]
                                dz = zs - sz[t]
                                rmax = half_support * (hi + sh[t])
                                # Branch-free compaction: always store, advance only for a neighbour.
                                row[count] = order[t]
                                count += dx * dx + dy * dy + dz * dz < rmax * rmax
                        else:
                            for t in range(first, end):
                                dx = xs - sx[t]
                                dy = ys - sy[t]
                                dz = zs - sz[t]
                                rmax = half_support * (hi + sh[t])
                                row[min(count, last)] = order[t]  # past the row, overwrite the last slot
                                count += dx * dx + dy * dy + dz * dz < rmax * rmax
    return count


@njit(parallel=True, cache=True)
def gather_half(ssoa, n, support, lo, cell_size, ncell, periodic, box, cell_start, order, nbr, nnb):
    """Half of the pairs |r_ij| < support (h_i + h_j)/2: row i holds the partners found from i's slot.

    ``ssoa`` holds x, y, z and h in cell order (``bin_particles`` at the current positions; slot
    s is particle ``order[s]``), so that the inner loop reads memory sequentially. Cells must
    be at least ``support`` max(h) wide. Every pair is in exactly one of its two rows;
    ``complete_rows`` makes the full, ascending list. The pair test, (x_i + shift) - x_j, is
    the floating-point expression ``filter_neighbours`` evaluates too. Returns the number of
    pairs and the largest row (larger than the stride: grow it and search again).
    """
    half_support = 0.5 * support
    inv = 1.0 / cell_size
    sx, sy, sz, sh = ssoa[0], ssoa[1], ssoa[2], ssoa[3]
    total = 0
    largest = 0
    cap = nbr.shape[1]
    for s in prange(n):
        i = order[s]
        count = _half_row(s, sx, sy, sz, sh, half_support, lo, inv, ncell, periodic, box, cell_start, order, nbr[i])
        nnb[i] = min(count, cap)
        total += count
        largest = max(largest, count)
    return total, largest


@njit(parallel=True, cache=True)
def sorted_copies(pos, h, n, order, ssoa):
    """x, y, z and h in the order of ``order`` (the gather's cell order), one row each."""
    for s in prange(n):
        i = order[s]
        ssoa[0, s] = pos[i, 0]
        ssoa[1, s] = pos[i, 1]
        ssoa[2, s] = pos[i, 2]
        ssoa[3, s] = h[i]


@njit(parallel=True, cache=True)
def transpose_pairs(src, nsrc, n, dst, ndst, parts):
    """``dst[i]`` = the j whose row ``src[j]`` holds i, ascending; returns the largest full row.

    Walking j in order appends to every row in ascending order: one pass over the pairs sorts
    all rows (3-6 ns per pair measured, against ~30 for an insertion sort of the rows). Each
    of ``parts`` threads walks every j but writes only the rows of its share of i, so no two
    threads write one row. A row that would overflow ``dst`` is counted, not written: the
    caller grows the list and retries. "Full row" is |dst[i]| + |src[i]|.
    """
    cap = dst.shape[1]
    largest = 0
    for part in prange(parts):
        lo = part * n // parts
        hi = (part + 1) * n // parts
        for i in range(lo, hi):
            ndst[i] = 0
        for j in range(n):
            for k in range(nsrc[j]):
                i = src[j, k]
                if lo <= i < hi:
                    if ndst[i] < cap:
                        dst[i, ndst[i]] = j
                    ndst[i] += 1
        biggest = 0
        for i in range(lo, hi):
            biggest = max(biggest, ndst[i] + nsrc[i])
        largest = max(largest, biggest)
    return largest


@njit(parallel=True, cache=True)
def merge_rows(a, na, b, nb, n):
    """a[i] <- the ascending merge of a[i, :na[i]] and b[i, :nb[i]] (both ascending), in place."""
    for i in prange(n):
        p = na[i] - 1
        q = nb[i] - 1
        w = na[i] + nb[i] - 1
        while q >= 0:
            if p >= 0 and a[i, p] > b[i, q]:
                a[i, w] = a[i, p]
                p -= 1
            else:
                a[i, w] = b[i, q]
                q -= 1
            w -= 1
        na[i] = na[i] + nb[i]


def complete_rows(half, nhalf, n, out, nout):
    """The full list in ``out``, rows ascending, from ``gather_half``'s (``half`` is overwritten).

    out = transpose(half): for each i, the partners that found it, ascending; transposing that
    back gives each half row sorted; merging the two gives row i. Two passes over half the
    pairs, against a sort of every row. Returns False, writing nothing useful, when a row
    would not fit the stride.
    """
    parts = numba.get_num_threads()
    if transpose_pairs(half, nhalf, n, out, nout, parts) > out.shape[1]:
        return False
    transpose_pairs(out, nout, n, half, nhalf, parts)
    merge_rows(out, nout, half, nhalf, n)
    return True


@njit(parallel=True, cache=True)
def filter_neighbours(pos, h, n, support, periodic, box, cand, ncand, nbr, nnb):
    """The exact list from a candidate list: j of ``cand[i]`` with |r_ij| < support h_ij, in order.

    Minimum image (x_i - L round(x_ij / L)) - x_j when periodic: for a pair within the support
    the same operations on the same values as the gather's (x_i + shift) - x_j, so the result
    equals a fresh ``gather_neighbours`` at ``support`` bit for bit. Two passes per row, the test (vectorised: no loop-carried dependence) writing j
    or -1, then the compaction; measured twice as fast as one branch-free pass. ``nbr`` must be
    as wide as ``cand``. Returns the total number of pairs.
    """
    half_support = 0.5 * support
    ibx = 1.0 / box[0] if box[0] > 0.0 else 0.0
    iby = 1.0 / box[1] if box[1] > 0.0 else 0.0
    ibz = 1.0 / box[2] if box[2] > 0.0 else 0.0
    total = 0
    for i in prange(n):
        xi, yi, zi = pos[i, 0], pos[i, 1], pos[i, 2]
        hi = h[i]
        m = ncand[i]
        for k in range(m):
            j = cand[i, k]
            dx = xi - pos[j, 0]
            dy = yi - pos[j, 1]
            dz = zi - pos[j, 2]
            if periodic:
                dx = (xi - box[0] * np.floor(dx * ibx + 0.5)) - pos[j, 0]
                dy = (yi - box[1] * np.floor(dy * iby + 0.5)) - pos[j, 1]
                dz = (zi - box[2] * np.floor(dz * ibz + 0.5)) - pos[j, 2]
            rmax = half_support * (hi + h[j])
            nbr[i, k] = j if dx * dx + dy * dy + dz * dz < rmax * rmax else -1
        slot = 0
        for k in range(m):
            v = nbr[i, k]
            nbr[i, slot] = v
            slot += v >= 0
        nnb[i] = slot
        total += slot
    return total


@njit(parallel=True, cache=True)
def skin_used(pos, h, pos0, h0, n, support, periodic, box):
    """max_i 2 e_i / h0_i, e_i = |r_i - r0_i| + (support/2) max(h_i - h0_i, 0), since the build.

    A pair missing from a list built with candidates within (S + s) h0_ij (S = support) was
    at least that far apart; since then it closed by at most d_i + d_j (displacements,
    minimum image) while its interaction radius S h_ij grew by (S/2)(dh_i + dh_j). It cannot
    be within S h_ij while e_i + e_j < s h0_ij, which holds for every pair when each
    e_k < (s/2) h0_k, i.e. while the returned value stays below s.
    """
    half_support = 0.5 * support
    ibx = 1.0 / box[0] if box[0] > 0.0 else 0.0
    iby = 1.0 / box[1] if box[1] > 0.0 else 0.0
    ibz = 1.0 / box[2] if box[2] > 0.0 else 0.0
    used = 0.0
    for i in prange(n):
        dx = pos[i, 0] - pos0[i, 0]
        dy = pos[i, 1] - pos0[i, 1]
        dz = pos[i, 2] - pos0[i, 2]
        if periodic:
            dx -= box[0] * math.floor(dx * ibx + 0.5)
            dy -= box[1] * math.floor(dy * iby + 0.5)
            dz -= box[2] * math.floor(dz * ibz + 0.5)
        grow = max(h[i] - h0[i], 0.0)
        used = max(used, 2.0 * (math.sqrt(dx * dx + dy * dy + dz * dz) + half_support * grow) / h0[i])
    return used


@njit(parallel=True, cache=True)
def particle_excess(pos, h, pos0, h0, n, support, limit, periodic, box, u):
    """u_k = e_k - (limit/2) h0_k for every particle (e_k as in ``skin_used``); returns max u.

    A pair (i, j) missing from a list built with a skin s can be within the support only when
    e_i + e_j >= s h0_ij = (s/2)(h0_i + h0_j), i.e. u_i + u_j >= 0 with ``limit`` = s (less a
    slack): ``skin_used`` < s is the case where that holds for the largest u with itself.
    """
    half_support = 0.5 * support
    ibx = 1.0 / box[0] if box[0] > 0.0 else 0.0
    iby = 1.0 / box[1] if box[1] > 0.0 else 0.0
    ibz = 1.0 / box[2] if box[2] > 0.0 else 0.0
    half_limit = 0.5 * limit
    top = -np.inf
    for i in prange(n):
        dx = pos[i, 0] - pos0[i, 0]
        dy = pos[i, 1] - pos0[i, 1]
        dz = pos[i, 2] - pos0[i, 2]
        if periodic:
            dx -= box[0] * math.floor(dx * ibx + 0.5)
            dy -= box[1] * math.floor(dy * iby + 0.5)
            dz -= box[2] * math.floor(dz * ibz + 0.5)
        grow = max(h[i] - h0[i], 0.0)
        v = math.sqrt(dx * dx + dy * dy + dz * dz) + half_support * grow - half_limit * h0[i]
        u[i] = v
        top = max(top, v)
    return top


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
def stale_rows(u, n, cell_of, ncell, periodic, cell_max, near_max, stale):
    """Mark row i stale when u_i + max u over the cells within one of i's cell is not below 0.

    Cells are those of ``bin_particles`` at the current positions, at least support * max(h)
    wide: every particle that can be i's neighbour now lies within one cell of i's, so a row
    that passes holds all of i's neighbours (``particle_excess``). Stale marks are kept (a
    stale row's candidates have been replaced by an exact row). Returns the number of stale rows.
    """
    nx, ny, nz = ncell[0], ncell[1], ncell[2]
    ntot = nx * ny * nz
    for c in range(ntot):
        cell_max[c] = -np.inf
        near_max[c] = np.nan  # not yet computed: only occupied cells are (up to 4 cells per particle)
    for i in range(n):
        c = cell_of[i]
        cell_max[c] = max(cell_max[c], u[i])
    count = 0
    for i in range(n):
        c = cell_of[i]
        m = near_max[c]
        if m != m:
            cx = c // (ny * nz)
            cy = (c // nz) % ny
            cz = c % nz
            fx, kx = _axis_cells(cx, nx, periodic)
            fy, ky = _axis_cells(cy, ny, periodic)
            fz, kz = _axis_cells(cz, nz, periodic)
            m = -np.inf
            for a in range(kx):
                gx = (fx + a) % nx
                for b in range(ky):
                    gy = (fy + b) % ny
                    for d in range(kz):
                        m = max(m, cell_max[(gx * ny + gy) * nz + (fz + d) % nz])
            near_max[c] = m
        if not stale[i] and u[i] + m >= 0.0:
            stale[i] = True
        count += stale[i]
    return count


@njit(parallel=True, cache=True)
def exact_rows(pos, h, rows, nrows, support, periodic, box, lo, cell_size, ncell, cell_start, order, cand, ncand):
    """Rows ``rows[:nrows]`` of ``cand`` searched afresh: every j with |r_ij| < support h_ij, ascending.

    The pair test is ``filter_neighbours``'s (so the row is what the filter of a fresh list
    gives); the cells are ``bin_particles``'s at the current positions, at least support * max(h)
    wide. Returns the longest row (a row longer than ``cand``'s stride is not written whole:
    the caller then rebuilds the list).
    """
    half_support = 0.5 * support
    ibx = 1.0 / box[0] if box[0] > 0.0 else 0.0
    iby = 1.0 / box[1] if box[1] > 0.0 else 0.0
    ibz = 1.0 / box[2] if box[2] > 0.0 else 0.0
    nx, ny, nz = ncell[0], ncell[1], ncell[2]
    inv = 1.0 / cell_size
    cap = cand.shape[1]
    largest = 0
    for r in prange(nrows):
        i = rows[r]
        xi, yi, zi = pos[i, 0], pos[i, 1], pos[i, 2]
        hi = h[i]
        cx = min(max(int((xi - lo[0]) * inv), 0), nx - 1)
        cy = min(max(int((yi - lo[1]) * inv), 0), ny - 1)
        cz = min(max(int((zi - lo[2]) * inv), 0), nz - 1)
        fx, kx = _axis_cells(cx, nx, periodic)
        fy, ky = _axis_cells(cy, ny, periodic)
        fz, kz = _axis_cells(cz, nz, periodic)
        count = 0
        for a in range(kx):
            gx = (fx + a) % nx
            for b in range(ky):
                gy = (fy + b) % ny
                for d in range(kz):
                    c = (gx * ny + gy) * nz + (fz + d) % nz
                    for t in range(cell_start[c], cell_start[c + 1]):
                        j = order[t]
                        if j == i:
                            continue
                        dx = xi - pos[j, 0]
                        dy = yi - pos[j, 1]
                        dz = zi - pos[j, 2]
                        if periodic:
                            dx = (xi - box[0] * np.floor(dx * ibx + 0.5)) - pos[j, 0]
                            dy = (yi - box[1] * np.floor(dy * iby + 0.5)) - pos[j, 1]
                            dz = (zi - box[2] * np.floor(dz * ibz + 0.5)) - pos[j, 2]
                        rmax = half_support * (hi + h[j])
                        if dx * dx + dy * dy + dz * dz < rmax * rmax:
                            if count < cap:
                                # insertion into the ascending row
                                k = count
                                while k > 0 and cand[i, k - 1] > j:
                                    cand[i, k] = cand[i, k - 1]
                                    k -= 1
                                cand[i, k] = j
                            count += 1
        ncand[i] = min(count, cap)
        largest = max(largest, count)
    return largest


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
    """The exact neighbour list of each evaluation, from candidates reused across steps.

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
    skin : float
        Verlet skin in units of h_ij (``DEFAULT_SKIN``); 0 searches afresh at every evaluation.

    After ``update``, ``nbr[i, :nnb[i]]`` is the exact list (ascending indices) and ``pairs``
    its length; ``cand`` / ``ncand`` hold the candidates of the current skin list.
    ``rebuilds``, ``sorts`` and ``evaluations`` count gathers, memory sorts and updates;
    ``refreshes`` and ``refreshed_rows`` the evaluations that kept the list by searching its
    stale rows afresh, and those rows. ``partial`` (``PARTIAL_REFRESH``) switches that off.
    """

    def __init__(self, dim, support, capacity, periodic=False, box_lo=None, box_hi=None, stride=64,
                 skin=DEFAULT_SKIN):
        if not skin >= 0.0:
            raise ValueError(f"neighbour skin must be >= 0 (got {skin})")
        self.dim = dim
        self.support = float(support)
        self.skin = float(skin)
        self.periodic = bool(periodic)
        self.box_lo = None if box_lo is None else np.asarray(box_lo, dtype=float)
        self.box_hi = None if box_hi is None else np.asarray(box_hi, dtype=float)
        self.box = np.zeros(3)
        if self.periodic:
            self.box[:dim] = (self.box_hi - self.box_lo)[:dim]
        self.nbr = np.zeros((0, stride), dtype=np.int32)
        self.cand = np.zeros((0, stride), dtype=np.int32)
        self._capacity = 0
        self.ensure_capacity(capacity)
        self.cell_start = np.zeros(28, dtype=np.int64)   # first row of each locality block
        self._key_start = np.zeros(28, dtype=np.int64)
        self._list_start = np.zeros(28, dtype=np.int64)  # cells of the gather
        self._grid = None
        self._sorted_now = False
        self.margin = 0.0  # skin of the current candidate list (0: the list is exact)
        self._have_list = False
        self._built_n = -1
        self.uses = 0
        self._rate = 0.0              # skin_used per evaluation, from the last reuse test
        self._since_invalidation = 0
        self._interval = math.inf     # evaluations between invalidations (running mean)
        self.pairs = 0
        self.candidates = 0
        self.rebuilds = 0
        self.sorts = 0
        self.evaluations = 0
        self.partial = PARTIAL_REFRESH
        self._served = 0              # evaluations served by the last skin list that expired
        self._nstale = 0              # rows whose candidates were replaced by an exact row
        self.refreshes = 0            # evaluations that searched stale rows instead of rebuilding
        self.refreshed_rows = 0       # rows searched by them, in all
        self._cell_max = np.zeros(27)
        self._near_max = np.zeros(27)

    def ensure_capacity(self, capacity):
        if capacity > self._capacity:
            self.nbr = np.zeros((capacity, self.nbr.shape[1]), dtype=np.int32)
            self.cand = np.zeros((capacity, self.cand.shape[1]), dtype=np.int32)
            self.nnb = np.zeros(capacity, dtype=np.int32)
            self.ncand = np.zeros(capacity, dtype=np.int32)
            self.cell_of = np.zeros(capacity, dtype=np.int64)
            self.order = np.zeros(capacity, dtype=np.int64)
            self._key = np.zeros(capacity, dtype=np.int64)
            self._block_of = np.zeros(capacity, dtype=np.int64)
            self.pos0 = np.zeros((capacity, 3))
            self.h0 = np.zeros(capacity)
            self._ssoa = np.zeros((4, capacity))
            self._u = np.zeros(capacity)
            self.stale = np.zeros(capacity, dtype=np.bool_)
            self._capacity = capacity
            self._have_list = False

    # -- the step's entry point --------------------------------------------------------------
    def update(self, pos, h, n, permute):
        """The exact list of the current state; returns (nbr, nnb).

        ``permute(order)`` must reorder every per-particle array of the caller in place (new
        row k = old row ``order[k]``), ``pos`` and ``h`` included; it is called when the
        memory order has lost its locality (``block_disorder``), a rule of the current state
        alone, so that two runs in the same state reorder alike whatever their lists' history.
        """
        self.evaluations += 1
        self._since_invalidation += 1
        self.ensure_capacity(n)
        hmax = float(h[:n].max())
        order = self._locality_order(pos, n, hmax)
        if order is not None:
            permute(order)
            self._have_list = False  # its indices are stale
        if not self._reusable(pos, h, n):
            self._build(pos, h, n, hmax)
        if self.margin > 0.0:
            self._filter(pos, h, n)
        return self.nbr, self.nnb

    def invalidate(self):
        """Particles were added, removed or restored: the list and the binning no longer apply."""
        self._have_list = False
        self._sorted_now = False
        since = float(self._since_invalidation)
        self._interval = since if math.isinf(self._interval) else 0.5 * (self._interval + since)
        self._since_invalidation = 0

    @property
    def grid(self):
        """The locality blocks, when the particles are sorted by them at their current positions.

        Then ``cell_start[b]`` is the first row of block b (``engine.injection`` searches them);
        otherwise None.
        """
        return self._grid if self._sorted_now else None

    # -- parts --------------------------------------------------------------------------------
    def _locality_order(self, pos, n, hmax):
        """The block sort order when more than ``SORT_DISORDER`` of the particles are out of it."""
        g = plan_blocks(pos, n, self.dim, self.support * hmax, self.periodic, self.box_lo, self.box_hi)
        nblocks = g.ntot
        if self.cell_start.shape[0] < nblocks + 1:
            self.cell_start = np.zeros(nblocks + 1, dtype=np.int64)
        self._grid = g
        disorder = block_disorder(pos, n, g.lo, g.cell, g.ncells, g.ncell, g.bsize, self._block_of)
        self._sorted_now = disorder == 0
        if disorder == 0:
            block_starts(self._block_of, n, nblocks, self.cell_start)
        if disorder <= SORT_DISORDER * n:
            return None
        nkeys = nblocks * g.cells_per_block
        if self._key_start.shape[0] < nkeys + 1:
            self._key_start = np.zeros(nkeys + 1, dtype=np.int64)
        sort_by_blocks(pos, n, g.lo, g.cell, g.ncells, g.ncell, g.bsize, self._key, self._key_start, self.order,
                       self.cell_start)
        self._sorted_now = True
        self.sorts += 1
        return self.order[:n].copy()

    def _reusable(self, pos, h, n):
        """Whether the candidates still hold every pair (``skin_used`` below their margin)."""
        if not self._have_list or n != self._built_n or self.skin == 0.0:
            return False
        used = skin_used(pos, h, self.pos0, self.h0, n, self.support, self.periodic, self.box)
        self._rate = used / self.uses
        if self.margin > 0.0 and used < self.margin * (1.0 - REUSE_SLACK) and self._nstale == 0:
            self.uses += 1
            return True
        if self.margin > 0.0 and self.partial and self._refresh_rows(pos, h, n):
            self.uses += 1
            return True
        return False

    def _refresh_rows(self, pos, h, n):
        """Keep the list by searching afresh only the rows that the per-row test cannot clear.

        Row i still holds every neighbour when u_i + u_j < 0 for every j that can be i's
        neighbour now (``particle_excess``): those j lie within one cell of i's on a grid of
        support * max(h) at the current positions, so the test takes the largest u over those
        cells (``stale_rows``), not over the whole set: one fast particle spoils the rows around
        it, not the list. A row that fails is replaced by its exact row at this evaluation
        (``exact_rows``, ascending, the filter's pair test) and searched afresh at every
        evaluation until the next rebuild. Returns False (rebuild) when more than ``MAX_STALE``
        of the rows are stale or a row does not fit the stride.
        """
        limit = self.margin * (1.0 - REUSE_SLACK)
        particle_excess(pos, h, self.pos0, self.h0, n, self.support, limit, self.periodic, self.box, self._u)
        hmax = float(h[:n].max())
        g = plan_grid(pos, n, self.dim, self.support * hmax, self.periodic, self.box_lo, self.box_hi)
        ncells = g.ntot
        if self._list_start.shape[0] < ncells + 1:
            self._list_start = np.zeros(ncells + 1, dtype=np.int64)
        if self._cell_max.shape[0] < ncells:
            self._cell_max = np.zeros(ncells)
            self._near_max = np.zeros(ncells)
        bin_particles(pos, n, g.lo, g.cell_size, g.ncell, self.cell_of, self._list_start, self.order)
        nstale = stale_rows(self._u, n, self.cell_of, g.ncell, g.periodic, self._cell_max, self._near_max, self.stale)
        if nstale > MAX_STALE * n:
            return False
        rows = np.flatnonzero(self.stale[:n])
        largest = exact_rows(pos, h, rows, rows.shape[0], self.support, g.periodic, g.box, g.lo, g.cell_size,
                             g.ncell, self._list_start, self.order, self.cand, self.ncand)
        if largest >= self.cand.shape[1]:
            return False  # the rebuild grows the stride
        self._nstale = nstale
        self.refreshes += 1
        self.refreshed_rows += nstale
        return True

    def _choose_margin(self, hmax):
        """The skin for a new list: 0 when it would not last ``MIN_LIFETIME`` evaluations.

        The expected life is the skin over the displacement rate of the last list, capped by
        the interval between invalidations (injection every few steps, say). The choice
        changes the cost only: the exact list is the same either way.
        """
        if self.skin == 0.0:
            return 0.0
        if self.periodic and np.min(self.box[: self.dim]) < 2.0 * (self.support + self.skin) * hmax:
            return 0.0
        life = self.skin / self._rate if self._rate > 0.0 else math.inf
        if self.partial:
            # The fastest particle's rate underestimates a list refreshed row by row: use what the
            # last one served.
            life = max(life, self._served)
        interval = max(self._interval, self._since_invalidation)
        return self.skin if min(life, interval) >= MIN_LIFETIME else 0.0

    def _build(self, pos, h, n, hmax):
        """Gather (support + margin) half lists, then complete them into ascending rows."""
        if self._have_list and self.margin > 0.0:
            self._served = self.uses  # the evaluations the expiring skin list served
        margin = self._choose_margin(hmax)
        support = self.support + margin
        g = plan_grid(pos, n, self.dim, support * hmax, self.periodic, self.box_lo, self.box_hi)
        ncells = g.ntot
        if self._list_start.shape[0] < ncells + 1:
            self._list_start = np.zeros(ncells + 1, dtype=np.int64)
        bin_particles(pos, n, g.lo, g.cell_size, g.ncell, self.cell_of, self._list_start, self.order)
        sorted_copies(pos, h, n, self.order, self._ssoa)
        while True:
            # The exact list is the scratch of a skin list's search, and the reverse.
            scratch, count = (self.nbr, self.nnb) if margin > 0.0 else (self.cand, self.ncand)
            out, out_count = (self.cand, self.ncand) if margin > 0.0 else (self.nbr, self.nnb)
            total, largest = gather_half(self._ssoa, n, support, g.lo, g.cell_size, g.ncell, g.periodic, g.box,
                                         self._list_start, self.order, scratch, count)
            # The last slot of a row is the compaction's scratch; rows must also hold both halves.
            if largest < scratch.shape[1] and complete_rows(scratch, count, n, out, out_count):
                break
            self._grow(max(largest, int(out_count[:n].max()) + int(count[:n].max())))
        self.candidates = 2 * int(total)
        if margin == 0.0:
            self.pairs = 2 * int(total)
        self.pos0[:n] = pos[:n]
        self.h0[:n] = h[:n]
        self.stale[:n] = False
        self._nstale = 0
        self.margin = margin
        self._have_list = True
        self._built_n = n
        self.uses = 1
        self.rebuilds += 1

    def _filter(self, pos, h, n):
        self.pairs = int(filter_neighbours(pos, h, n, self.support, self.periodic, self.box, self.cand, self.ncand,
                                           self.nbr, self.nnb))

    def _grow(self, largest):
        """Widen both lists (they are each other's scratch), with head-room so that a slowly
        densifying flow does not search twice each step."""
        stride = int(largest * 1.25) + 8
        self.nbr = np.zeros((self._capacity, stride), dtype=np.int32)
        self.cand = np.zeros((self._capacity, stride), dtype=np.int32)
