"""How much of the Verlet skin the particles have used, as a whole and row by row (staleness).

A candidate list built within (support + skin) h_ij holds every pair while no pair can have come
within support h_ij from outside: ``skin_used`` bounds that for the whole list; ``particle_excess``
and ``stale_rows`` for each row, so that one fast particle spoils the rows around it, not the list.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from lmcb.engine.jitopts import PRANGE

from .grid import _axis_cells
from .pairs import PAIR_H_MAX, inverse_box, minimum_image


@njit(cache=True, inline="always")
def _drift(pos, h, pos0, h0, i, half_support, periodic, box, ibx, iby, ibz):
    """e_i of ``skin_used``: how far particle i moved since the build plus how far its support grew."""
    dx = pos[i, 0] - pos0[i, 0]
    dy = pos[i, 1] - pos0[i, 1]
    dz = pos[i, 2] - pos0[i, 2]
    if periodic:
        dx = minimum_image(dx, box[0], ibx)
        dy = minimum_image(dy, box[1], iby)
        dz = minimum_image(dz, box[2], ibz)
    grow = max(h[i] - h0[i], 0.0)
    if PAIR_H_MAX:
        grow *= 2.0  # support * max(h_i, h_j) grows by up to support * max(dh_i, dh_j)
    return math.sqrt(dx * dx + dy * dy + dz * dz) + half_support * grow


@njit(cache=True, **PRANGE)
def skin_used(pos, h, pos0, h0, n, support, periodic, box):
    """max_i 2 e_i / h0_i, e_i = |r_i - r0_i| + (support/2) max(h_i - h0_i, 0), since the build.

    A pair missing from a list built with candidates within (S + s) h0_ij (S = support) was
    at least that far apart; since then it closed by at most d_i + d_j (displacements,
    minimum image) while its interaction radius S h_ij grew by (S/2)(dh_i + dh_j). It cannot
    be within S h_ij while e_i + e_j < s h0_ij, which holds for every pair when each
    e_k < (s/2) h0_k, i.e. while the returned value stays below s.

    With PAIR_H_MAX the radius is S max(h_i, h_j), which grows by at most
    S (dh_i + dh_j), so e_k = |r_k - r0_k| + S max(h_k - h0_k, 0); candidates lie within
    (S + s) max(h0_i, h0_j) >= (S + s) h0_ij, so the same test e_i + e_j < s h0_ij suffices.
    """
    half_support = 0.5 * support
    ibx, iby, ibz = inverse_box(box)
    used = 0.0
    for i in prange(n):
        used = max(used, 2.0 * _drift(pos, h, pos0, h0, i, half_support, periodic, box, ibx, iby, ibz) / h0[i])
    return used


@njit(cache=True, **PRANGE)
def particle_excess(pos, h, pos0, h0, n, support, limit, periodic, box, u):
    """u_k = e_k - (limit/2) h0_k for every particle (e_k as in ``skin_used``); returns max u.

    A pair (i, j) missing from a list built with a skin s can be within the support only when
    e_i + e_j >= s h0_ij = (s/2)(h0_i + h0_j), i.e. u_i + u_j >= 0 with ``limit`` = s (less a
    slack): ``skin_used`` < s is the case where that holds for the largest u with itself.
    """
    half_support = 0.5 * support
    ibx, iby, ibz = inverse_box(box)
    half_limit = 0.5 * limit
    top = -np.inf
    for i in prange(n):
        v = _drift(pos, h, pos0, h0, i, half_support, periodic, box, ibx, iby, ibz) - half_limit * h0[i]
        u[i] = v
        top = max(top, v)
    return top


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
