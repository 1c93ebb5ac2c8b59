"""Searches where h varies widely (ASPH): cells sized by the typical h, skipped by their largest h.

On cells sized for the typical h, a particle of large h must search many cells; most of them hold
particles whose h is small, and a pair's radius is support h_ij, h_ij = (h_i + h_j)/2, so a cell
can hold a partner of i only if its nearest point lies within support (h_i + h_max,cell)/2 of
i, h_max,cell the largest h in the cell (``cell_hmax``). Cells beyond that are skipped whole
(``cell_reachable``): an ASPH disc's halo particles at h_max then test the cells their pairs can
reach instead of a cube around them (a cube holding 13x their partners in the quick W3 ASPH disc).
Skipping a cell changes no row: the cells that remain are visited in the same order, each pair
passes the same test, so every list is the one the unskipped search gives (tests/test_neighbours.py).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from lmcb.engine.jitopts import PRANGE

from .filtering import _insert_within
from .grid import _cell_index
from .pairs import PAIR_H_MAX

#: Relative head-room of a skip test: a cell is skipped only when its nearest point lies farther than
#: its reach by more than round-off in the cell bounds (the pair test itself is exact).
SKIP_SLACK = 1e-9


@njit(cache=True)
def cell_hmax(h, order, cell_start, ncells, out):
    """out[c] = the largest h of the particles ``order[cell_start[c]:cell_start[c+1]]`` of cell c (0 if empty)."""
    for c in range(ncells):
        m = 0.0
        for t in range(cell_start[c], cell_start[c + 1]):
            m = max(m, h[order[t]])
        out[c] = m


@njit(cache=True)
def slot_hmax(sh, cell_start, ncells, out):
    """``cell_hmax`` for h already in cell order (the gather's ``ssoa`` row)."""
    for c in range(ncells):
        m = 0.0
        for t in range(cell_start[c], cell_start[c + 1]):
            m = max(m, sh[t])
        out[c] = m


@njit(cache=True, inline="always")
def axis_gap(x, lo, cell_size, g, nc):
    """Distance from x to cell g of an axis (0 inside it); the edge cells reach to infinity, as
    ``_axis_cell`` puts positions beyond the grid into them."""
    below = lo + g * cell_size
    above = below + cell_size
    if g == 0:
        below = -math.inf
    if g == nc - 1:
        above = math.inf
    return max(below - x, x - above, 0.0)


@njit(cache=True, inline="always")
def pair_reach(half_support, hi, hj):
    """The largest pair radius of i with a particle of h at most ``hj`` (``pairs._pairs``'s rmax)."""
    return 2.0 * half_support * max(hi, hj) if PAIR_H_MAX else half_support * (hi + hj)


@njit(cache=True, inline="always")
def cell_reachable(gap2, reach):
    """Whether a cell whose nearest point lies at squared distance ``gap2`` may hold a partner within ``reach``."""
    r = reach * (1.0 + SKIP_SLACK)
    return gap2 < r * r


@njit(cache=True, **PRANGE)
def exact_rows_by_h(pos, h, rows, nrows, support, hmax, lo, cell_size, ncell, cell_start, order, hcell, cand, ncand):
    """``filtering.exact_rows`` on cells smaller than the search radius (open, dense grids): row i
    searches the cells within support (h_i + max h)/2 of it, skipping those its pairs cannot reach
    (``hcell``: ``cell_hmax`` of the binning). The same rows, ascending; returns the longest."""
    half_support = 0.5 * support
    cap = cand.shape[1]
    nobox = np.zeros(3)  # open grid: _within without a period
    largest = 0
    for r in prange(nrows):
        i = rows[r]
        count = _row_by_h(pos, h, i, half_support, hmax, lo, cell_size, ncell, cell_start, order, hcell, nobox, cand)
        ncand[i] = min(count, cap)
        largest = max(largest, count)
    return largest


@njit(cache=True)
def _row_by_h(pos, h, i, half_support, hmax, lo, cell_size, ncell, cell_start, order, hcell, nobox, cand):
    """Row i of ``exact_rows_by_h``, ascending; returns its length (counting those past the stride)."""
    nx, ny, nz = ncell[0], ncell[1], ncell[2]
    inv = 1.0 / cell_size
    xi, yi, zi = pos[i, 0], pos[i, 1], pos[i, 2]
    hi = h[i]
    c = _cell_index(pos, i, lo, inv, ncell)
    cx, cy, cz = c // (ny * nz), (c // nz) % ny, c % nz
    widest = pair_reach(half_support, hi, hmax)
    reach = int(math.ceil(widest * inv))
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
            for gz in range(max(cz - reach, 0), min(cz + reach, nz - 1) + 1):
                g = col + gz
                if cell_start[g] == cell_start[g + 1]:
                    continue
                ddz = axis_gap(zi, lo[2], cell_size, gz, nz)
                if cell_reachable(dxy + ddz * ddz, pair_reach(half_support, hi, hcell[g])):
                    count = _insert_within(pos, h, i, xi, yi, zi, hi, cell_start[g], cell_start[g + 1], order,
                                           half_support, False, nobox, 0.0, 0.0, 0.0, cand, count)
    return count
