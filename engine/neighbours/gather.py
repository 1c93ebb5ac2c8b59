"""The search: half rows gathered from the cells around each particle, every pair once.

The search bins particles into cubic cells of side >= the search radius and, for each
particle, tests the particles of the 3 x 3 columns of cells around it that come after it in
cell order (``gather_half``: every pair once), into fixed-stride rows that the stride grows
to fit; two transposes and a merge complete every row, in ascending index order
(``complete_rows``). Unused dimensions (1D, 2D) hold a single cell. The cell list was chosen
over a tree because the scenes of the engine core have nearly uniform h, where cells waste
little; ``benchmarks/bench_step.py`` measures it against the C reference. Where h varies widely
(ASPH: a disc beside a halo at the cap) ``gather_half_by_h`` takes smaller cells and finds each
pair from its larger-h particle (docs/design.md, "Variable h").
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from lmcb.engine.jitopts import PRANGE

from .by_h import axis_gap, cell_reachable, pair_reach
from .grid import _axis_cell
from .pairs import _pairs


@njit(cache=True, **PRANGE)
def sorted_copies(pos, h, n, order, ssoa):
    """x, y, z and h in the order of ``order`` (the gather's cell order), one row each."""
    for s in prange(n):
        i = order[s]
        ssoa[0, s] = pos[i, 0]
        ssoa[1, s] = pos[i, 1]
        ssoa[2, s] = pos[i, 2]
        ssoa[3, s] = h[i]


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


@njit(cache=True, inline="always")
def _scan_run(first, end, xs, ys, zs, hi, sx, sy, sz, sh, half_support, order, row, count):
    """Append to ``row`` (from ``count``) the particles of slots first..end-1 within the pair's support of
    (xs, ys, zs) with h ``hi``; returns the new count (beyond the row, the last entry is overwritten)."""
    last = row.shape[0] - 1
    if count + (end - first) <= last:
        # Room for the whole run: the compaction's dependence chain is one add.
        for t in range(first, end):
            # Branch-free compaction: always store, advance only for a neighbour.
            row[count] = order[t]
            count += _pairs(xs, ys, zs, hi, sx, sy, sz, sh, t, half_support)
    else:
        for t in range(first, end):
            row[min(count, last)] = order[t]  # past the row, overwrite the last slot
            count += _pairs(xs, ys, zs, hi, sx, sy, sz, sh, t, half_support)
    return count


@njit(cache=True)
def _half_row(s, sx, sy, sz, sh, half_support, lo, inv, ncell, periodic, box, cell_start, order, row):
    """The partners t > s of slot s (cell order), as particle indices: each pair is found once.

    The cells within one of s's form 3 x 3 columns along z, each one or two contiguous runs
    of slots; restricting every run to slots after s halves the work without a per-pair test.
    Returns the count (beyond ``row``'s length the last entry is overwritten).
    """
    nx, ny, nz = ncell[0], ncell[1], ncell[2]
    xi, yi, zi = sx[s], sy[s], sz[s]
    hi = sh[s]
    cx = _axis_cell(xi, lo[0], inv, nx)
    cy = _axis_cell(yi, lo[1], inv, ny)
    cz = _axis_cell(zi, lo[2], inv, nz)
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
                        count = _scan_run(first, cell_start[col + z1 + 1], xs, ys, zs, hi, sx, sy, sz, sh,
                                          half_support, order, row, count)
    return count


@njit(cache=True, **PRANGE)
def gather_half(ssoa, n, support, lo, cell_size, ncell, periodic, box, cell_start, order, slot_cell, runs, nbr, nnb):
    """Half of the pairs |r_ij| < support (h_i + h_j)/2: row i holds the partners found from i's slot.

    ``ssoa`` holds x, y, z and h in cell order (``bin_particles`` at the current positions; slot
    s is particle ``order[s]``), so that the inner loop reads memory sequentially. Cells must
    be at least ``support`` max(h) wide. Every pair is in exactly one of its two rows;
    ``complete_rows`` makes the full, ascending list. The pair test, (x_i + shift) - x_j, is
    the floating-point expression ``filter_neighbours`` evaluates too. Returns the number of
    pairs and the largest row (larger than the stride: grow it and search again).

    On a sparse grid (``runs`` not empty: ``bin_occupied`` and ``column_runs``) slot s's partners
    come from the column runs of its cell ``slot_cell[s]``: the same rows, in the same order, as a
    dense grid of the same cells gives.
    """
    half_support = 0.5 * support
    inv = 1.0 / cell_size
    sx, sy, sz, sh = ssoa[0], ssoa[1], ssoa[2], ssoa[3]
    sparse = runs.shape[0] > 0
    total = 0
    largest = 0
    cap = nbr.shape[1]
    for s in prange(n):
        i = order[s]
        if sparse:
            count = _half_row_runs(s, sx, sy, sz, sh, half_support, runs[slot_cell[s]], order, nbr[i])
        else:
            count = _half_row(s, sx, sy, sz, sh, half_support, lo, inv, ncell, periodic, box, cell_start, order,
                              nbr[i])
        nnb[i] = min(count, cap)
        total += count
        largest = max(largest, count)
    return total, largest


@njit(cache=True, **PRANGE)
def gather_half_by_h(ssoa, n, support, lo, cell_size, ncell, cell_start, order, hcell, nbr, nnb):
    """``gather_half`` for a set whose h varies: each pair in the row of its larger-h particle.

    With cells sized for the largest h, a small-h particle beside a few large-h ones tests every
    particle of cells sized for those (an ASPH disc capped at h_max: ~1 s per build at N ~ 1e4,
    where the pair loops took ~10 ms). Here the cells may be smaller than the search radius: slot
    s tests the cells within support * h_s of it and keeps the partners t with h_t < h_s (ties:
    t after s), whose pair radius (support h_st, h_st <= h_s; or support max(h_s, h_t) = support h_s
    with PAIR_H_MAX) is within that reach. A cell whose nearest point lies beyond the pair radius
    with the largest h it holds (``hcell``: ``by_h.slot_hmax``, capped at h_s) is skipped whole
    (``by_h``). Every pair is in exactly one row, found with the gather's pair test, so
    ``complete_rows`` gives the same list. Open grids (dense) only.
    """
    half_support = 0.5 * support
    sx, sy, sz, sh = ssoa[0], ssoa[1], ssoa[2], ssoa[3]
    cap = nbr.shape[1]
    total = 0
    largest = 0
    for s in prange(n):
        i = order[s]
        count = _larger_h_row(s, sx, sy, sz, sh, half_support, support, lo, cell_size, ncell, cell_start, order,
                              hcell, nbr[i])
        nnb[i] = min(count, cap)
        total += count
        largest = max(largest, count)
    return total, largest


@njit(cache=True)
def _larger_h_row(s, sx, sy, sz, sh, half_support, support, lo, cell_size, ncell, cell_start, order, hcell, row):
    """The partners of slot s whose h is below h_s (ties: after s) in ``gather_half_by_h``'s order,
    reachable cells only; returns the count (beyond ``row``'s length the last entry is overwritten)."""
    inv = 1.0 / cell_size
    nx, ny, nz = ncell[0], ncell[1], ncell[2]
    last = row.shape[0] - 1
    xi, yi, zi, hi = sx[s], sy[s], sz[s], sh[s]
    widest = pair_reach(half_support, hi, hi)
    reach = int(math.ceil(support * hi * inv))
    cx = _axis_cell(xi, lo[0], inv, nx)
    cy = _axis_cell(yi, lo[1], inv, ny)
    cz = _axis_cell(zi, lo[2], inv, nz)
    z0 = max(cz - reach, 0)
    z1 = min(cz + reach, nz - 1)
    count = 0
    for gx in range(max(cx - reach, 0), min(cx + reach, nx - 1) + 1):
        ddx = axis_gap(xi, lo[0], cell_size, gx, nx)
        if not cell_reachable(ddx * ddx, widest):
            continue
        for gy in range(max(cy - reach, 0), min(cy + reach, ny - 1) + 1):
            ddy = axis_gap(yi, lo[1], cell_size, gy, ny)
            dxy = ddx * ddx + ddy * ddy
            if not cell_reachable(dxy, widest):
                continue
            col = (gx * ny + gy) * nz
            for gz in range(z0, z1 + 1):
                g = col + gz
                if cell_start[g] == cell_start[g + 1]:
                    continue
                ddz = axis_gap(zi, lo[2], cell_size, gz, nz)
                if not cell_reachable(dxy + ddz * ddz, pair_reach(half_support, hi, min(hcell[g], hi))):
                    continue
                for t in range(cell_start[g], cell_start[g + 1]):
                    ht = sh[t]
                    mine = ht < hi or (ht == hi and t > s)
                    row[min(count, last)] = order[t]  # branch-free: always store, advance for a partner
                    count += mine and _pairs(xi, yi, zi, hi, sx, sy, sz, sh, t, half_support)
    return count


#: The columns (dx, dy) a sparse half row searches, in ``_half_row``'s order: the cell's own and
#: those after it in cell order. The other four hold only earlier slots, which a half row skips.
FORWARD_COLUMNS = ((0, 0), (0, 1), (1, -1), (1, 0), (1, 1))


@njit(cache=True)
def _column_offsets(ny, nz):
    """FORWARD_COLUMNS as arrays (dx, dy) and their cell-index offsets (a parallel function cannot
    read a global tuple and still be cached)."""
    ncol = len(FORWARD_COLUMNS)
    cdx = np.empty(ncol, dtype=np.int64)
    cdy = np.empty(ncol, dtype=np.int64)
    offset = np.empty(ncol, dtype=np.int64)
    for k in range(ncol):
        cdx[k], cdy[k] = FORWARD_COLUMNS[k]
        offset[k] = (cdx[k] * ny + cdy[k]) * nz
    return cdx, cdy, offset


@njit(cache=True, **PRANGE)
def column_runs(cell_key, cell_start, nocc, ncell, runs, parts):
    """runs[c, k] = (first, end) slots of column FORWARD_COLUMNS[k] around occupied cell c.

    A column's run is its occupied cells with z within one of c's: one contiguous run of slots,
    as cells are sorted by x, then y, then z (open grids only). For a fixed column offset the
    bounds key_c + offset are ascending in c, so one forward sweep per column finds them all (no
    hash); each of ``parts`` threads sweeps a share of the cells from pointers found by binary search.
    """
    nx, ny, nz = ncell[0], ncell[1], ncell[2]
    cdx, cdy, offset = _column_offsets(ny, nz)
    ncol = offset.shape[0]
    keys = cell_key[:nocc]
    for part in prange(parts):
        c0 = part * nocc // parts
        c1 = (part + 1) * nocc // parts
        p = np.zeros(ncol, dtype=np.int64)  # first occupied cell at or above the column's lowest key
        q = np.zeros(ncol, dtype=np.int64)  # first above its highest
        if c0 < c1:
            for k in range(ncol):
                p[k] = np.searchsorted(keys, keys[c0] + offset[k] - 1)
                q[k] = p[k]
        for c in range(c0, c1):
            key = keys[c]
            cz = key % nz
            cy = (key // nz) % ny
            cx = key // (nz * ny)
            below = 1 if cz > 0 else 0
            above = 1 if cz < nz - 1 else 0
            for k in range(ncol):
                low = key + offset[k] - below
                high = key + offset[k] + above
                pk = p[k]
                while pk < nocc and keys[pk] < low:
                    pk += 1
                qk = max(q[k], pk)
                while qk < nocc and keys[qk] <= high:
                    qk += 1
                p[k] = pk
                q[k] = qk
                inside = cx + cdx[k] < nx and 0 <= cy + cdy[k] < ny
                runs[c, k, 0] = cell_start[pk] if inside else 0
                runs[c, k, 1] = cell_start[qk] if inside else 0


@njit(cache=True)
def _half_row_runs(s, sx, sy, sz, sh, half_support, runs, order, row):
    """``_half_row`` on a sparse grid: the partners t > s of slot s in the column ``runs`` of its cell.

    Touching runs (the columns of a thin layer, with no occupied cell between them) are scanned
    as one: the same slots in the same order."""
    xi, yi, zi, hi = sx[s], sy[s], sz[s], sh[s]
    count = 0
    first = max(runs[0, 0], s + 1)
    end = runs[0, 1]
    for k in range(1, runs.shape[0]):
        if runs[k, 0] == runs[k, 1]:
            continue
        if runs[k, 0] == end:
            end = runs[k, 1]
            continue
        count = _scan_run(first, end, xi, yi, zi, hi, sx, sy, sz, sh, half_support, order, row, count)
        first = runs[k, 0]
        end = runs[k, 1]
    return _scan_run(first, end, xi, yi, zi, hi, sx, sy, sz, sh, half_support, order, row, count)
