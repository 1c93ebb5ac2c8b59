"""The memory order's locality blocks: particles sorted by block of ``SORT_BLOCK``^dim cells, then by cell.

The pair loops' sums follow the memory order, so it changes only by a rule of the current state
alone (``block_disorder``), never because a list happened to expire: two runs in the same state
reorder alike whatever their lists' history (``NeighbourList.update``).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from lmcb.engine.jitopts import PRANGE

from .grid import MAX_CELLS_PER_PARTICLE, NeighbourGrid, _axis_cell, _extent

#: Side of a locality block, in cells: the memory order is sorted by block, then by cell.
SORT_BLOCK = 4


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


@njit(cache=True, inline="always")
def _block_key(pos, i, lo, inv, ncells, nblock, bsize):
    """(block index, cell index within the block) of particle i on the locality grid."""
    cx = _axis_cell(pos[i, 0], lo[0], inv, ncells[0])
    cy = _axis_cell(pos[i, 1], lo[1], inv, ncells[1])
    cz = _axis_cell(pos[i, 2], lo[2], inv, ncells[2])
    b = ((cx // bsize[0]) * nblock[1] + cy // bsize[1]) * nblock[2] + cz // bsize[2]
    w = ((cx % bsize[0]) * bsize[1] + cy % bsize[1]) * bsize[2] + cz % bsize[2]
    return b, w


@njit(cache=True, **PRANGE)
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
