"""The exact list: candidates filtered by the pair test, and rows searched afresh with that same test.

Every step filters the candidates down to the exact list (``filter_neighbours``), in ascending
index order; rows whose candidates may be incomplete are searched afresh (``exact_rows``). Both
use the one pair test of ``pairs._within``, the same floating-point expression as the gather's, so
their rows are those a search rebuilt that step gives, term for term and in the same order.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from lmcb.engine.jitopts import PRANGE

from .grid import _axis_cells, _cell_index
from .pairs import _within, inverse_box


@njit(cache=True, inline="always")
def _filter_row(pos, h, i, half_support, periodic, box, ibx, iby, ibz, cand, ncand, nbr, nnb):
    """Row i of the exact list from its candidates (``filter_neighbours``); returns its length."""
    xi, yi, zi = pos[i, 0], pos[i, 1], pos[i, 2]
    hi = h[i]
    m = ncand[i]
    for k in range(m):
        j = cand[i, k]
        nbr[i, k] = j if _within(pos, h, xi, yi, zi, hi, j, half_support, periodic, box, ibx, iby, ibz) else -1
    slot = 0
    for k in range(m):
        v = nbr[i, k]
        nbr[i, slot] = v
        slot += v >= 0
    nnb[i] = slot
    return slot


@njit(cache=True, **PRANGE)
def filter_neighbours(pos, h, n, support, periodic, box, cand, ncand, nbr, nnb):
    """The exact list from a candidate list: j of ``cand[i]`` with |r_ij| < support h_ij, in order.

    Minimum image (x_i - L round(x_ij / L)) - x_j when periodic: for a pair within the support
    the same operations on the same values as the gather's (x_i + shift) - x_j, so the result
    equals a fresh ``gather_neighbours`` at ``support`` bit for bit. Two passes per row, the test
    (vectorised: no loop-carried dependence) writing j or -1, then the compaction; measured twice
    as fast as one branch-free pass. ``nbr`` must be as wide as ``cand``. Returns the total
    number of pairs.
    """
    half_support = 0.5 * support
    ibx, iby, ibz = inverse_box(box)
    total = 0
    for i in prange(n):
        total += _filter_row(pos, h, i, half_support, periodic, box, ibx, iby, ibz, cand, ncand, nbr, nnb)
    return total


@njit(cache=True, **PRANGE)
def filter_rows(pos, h, rows, nrows, support, periodic, box, cand, ncand, nbr, nnb):
    """``filter_neighbours`` for rows ``rows[:nrows]`` only (block steps' active particles)."""
    half_support = 0.5 * support
    ibx, iby, ibz = inverse_box(box)
    total = 0
    for r in prange(nrows):
        total += _filter_row(pos, h, rows[r], half_support, periodic, box, ibx, iby, ibz, cand, ncand, nbr, nnb)
    return total


@njit(cache=True, inline="always")
def _insert_within(pos, h, i, xi, yi, zi, hi, first, end, order, half_support, periodic, box, ibx, iby, ibz,
                   cand, count):
    """Insert the j = order[first:end] within the pair's support of i into i's ascending row
    (``_within``: the filter's pair test); returns the row's length, counting those past the stride."""
    cap = cand.shape[1]
    for t in range(first, end):
        j = order[t]
        if j == i:
            continue
        if _within(pos, h, xi, yi, zi, hi, j, half_support, periodic, box, ibx, iby, ibz):
            if count < cap:
                k = count
                while k > 0 and cand[i, k - 1] > j:
                    cand[i, k] = cand[i, k - 1]
                    k -= 1
                cand[i, k] = j
            count += 1
    return count


@njit(cache=True, **PRANGE)
def exact_rows(pos, h, rows, nrows, support, periodic, box, lo, cell_size, ncell, cell_start, order, cell_key, nocc,
               cand, ncand):
    """Rows ``rows[:nrows]`` of ``cand`` searched afresh: every j with |r_ij| < support h_ij, ascending.

    The pair test is ``filter_neighbours``'s (so the row is what the filter of a fresh list
    gives); the cells, at least support * max(h) wide at the current positions, are
    ``bin_particles``'s (``nocc`` = 0) or, on a sparse grid, ``bin_occupied``'s ``nocc`` occupied
    cells (open grids): there each of the 9 columns (dx, dy) around i's cell holds its cells with
    z within one of i's as one run of occupied cells, found by binary search in the ascending
    ``cell_key``, so a row costs its candidates and 18 searches, not those of cells grown to fit
    a dense budget. Returns the longest row (a row longer than ``cand``'s stride is not written
    whole: the caller then rebuilds the list).
    """
    half_support = 0.5 * support
    ibx, iby, ibz = inverse_box(box)
    nx, ny, nz = ncell[0], ncell[1], ncell[2]
    inv = 1.0 / cell_size
    keys = cell_key[:nocc]
    cap = cand.shape[1]
    largest = 0
    for r in prange(nrows):
        i = rows[r]
        xi, yi, zi = pos[i, 0], pos[i, 1], pos[i, 2]
        hi = h[i]
        c = _cell_index(pos, i, lo, inv, ncell)
        cx, cy, cz = c // (ny * nz), (c // nz) % ny, c % nz
        count = 0
        if nocc > 0:
            for gx in range(max(cx - 1, 0), min(cx + 1, nx - 1) + 1):
                for gy in range(max(cy - 1, 0), min(cy + 1, ny - 1) + 1):
                    column = (gx * ny + gy) * nz
                    first = np.searchsorted(keys, column + max(cz - 1, 0))
                    end = np.searchsorted(keys, column + min(cz + 1, nz - 1) + 1)
                    count = _insert_within(pos, h, i, xi, yi, zi, hi, cell_start[first], cell_start[end], order,
                                           half_support, False, box, ibx, iby, ibz, cand, count)
        else:
            fx, kx = _axis_cells(cx, nx, periodic)
            fy, ky = _axis_cells(cy, ny, periodic)
            fz, kz = _axis_cells(cz, nz, periodic)
            for a in range(kx):
                gx = (fx + a) % nx
                for b in range(ky):
                    gy = (fy + b) % ny
                    for d in range(kz):
                        g = (gx * ny + gy) * nz + (fz + d) % nz
                        count = _insert_within(pos, h, i, xi, yi, zi, hi, cell_start[g], cell_start[g + 1], order,
                                               half_support, periodic, box, ibx, iby, ibz, cand, count)
        ncand[i] = min(count, cap)
        largest = max(largest, count)
    return largest
