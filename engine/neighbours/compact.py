"""Rows renumbered after particles are removed by a stable compaction (accretion, outflow).

Particles removed by a stable compaction renumber the lists instead of expiring them
(``NeighbourList.remove``): nothing has moved, so an exact list stays exact and a skin list
keeps serving.
"""
from __future__ import annotations

from numba import njit


@njit(cache=True)
def survivor_ranks(fate, n, newidx):
    """newidx[i] = the rank of particle i among the survivors (fate 0) of the first n, else -1."""
    k = 0
    for i in range(n):
        newidx[i] = k if fate[i] == 0 else -1
        k += fate[i] == 0


@njit(cache=True, inline="always")
def _carry_row(lists, counts, i, newidx):
    """Row i to row newidx[i], renumbered, without the removed particles' entries."""
    r = newidx[i]
    c = 0
    for a in range(counts[i]):
        j = newidx[lists[i, a]]
        if j >= 0:
            lists[r, c] = j
            c += 1
    counts[r] = c


@njit(cache=True)
def compact_rows(lists, counts, fate, n, newidx):
    """The rows of the survivors (fate 0) of a stable compaction of n particles, renumbered.

    Row i goes to row newidx[i] (its rank among the survivors) without the removed particles'
    entries; renumbering is monotonic, so ascending rows stay ascending. In place: row i is
    written at or above where it is read, after every row above it was read.
    """
    survivor_ranks(fate, n, newidx)
    for i in range(n):
        if newidx[i] >= 0:
            _carry_row(lists, counts, i, newidx)


@njit(cache=True)
def compact_rows_of(lists, counts, fate, n, rows, newidx):
    """``compact_rows`` for the rows ``rows`` (ascending) alone: the others are overwritten or
    left as they were (a block-step tick's list, whose other rows nobody reads before they are
    searched again). Row rows[a] is written at or above every row still to be read."""
    survivor_ranks(fate, n, newidx)
    for a in range(rows.shape[0]):
        if newidx[rows[a]] >= 0:
            _carry_row(lists, counts, rows[a], newidx)


@njit(cache=True)
def compact_build_state(pos0, h0, stale, newidx, n):
    """A skin list's per-row state of the survivors in their new order (``compact_rows``'s
    ``newidx``): positions and h at the build, and the stale marks (rows whose candidates were
    replaced by an exact row); returns the stale rows left."""
    count = 0
    for i in range(n):
        r = newidx[i]
        if r >= 0:
            for d in range(3):
                pos0[r, d] = pos0[i, d]
            h0[r] = h0[i]
            stale[r] = stale[i]
            count += stale[i]
    return count
