"""Neighbour lists for variable smoothing lengths, reused across steps (Verlet skin).

One module a job (the docstring of each says why it works as it does):

- ``pairs``: the pair criterion (the variant header ``PAIR_H_MAX``), its two pair tests, and the minimum image.
- ``grid``: cell grids, dense or sparse: planning one, binning particles into it, the particles near a few rows.
- ``blocks``: the memory order's locality blocks: planning them, their disorder, the sort by block.
- ``gather``: the search: half rows from the 3 x 3 columns of cells (or the sparse grid's column runs).
- ``rows``: half rows completed into full ascending rows (transposes, merge), appended rows put into others.
- ``filtering``: the exact list: candidates filtered by the pair test, rows searched afresh with it.
- ``skin``: how much of the skin the particles have used, for the whole list and row by row (stale rows).
- ``compact``: rows renumbered after particles are removed by a stable compaction.
- ``reference``: ``brute_force_pairs``, the O(N^2) reference the tests compare the fast path against.
- ``neighbour_list``: ``NeighbourList``, which runs them: reuse, partial refresh, rebuild, removal, addition.

Every name below is re-exported here, so ``from lmcb.engine.neighbours import X`` works as it did
when this package was one module. Tunables (``MAX_STALE``, ``MIN_LIFETIME``, ``SPARSE_MAX_CELLS``,
...) are read from the module that defines them: set or monkeypatch them there
(``neighbour_list``, ``grid``), not here. ``lmcb.engine.variants`` generates the ``PAIR_H_MAX``
variant as a copy of the whole package, so its modules import each other relatively.
"""
from .blocks import SORT_BLOCK, BlockGrid, block_disorder, block_starts, plan_blocks, sort_by_blocks
from .compact import compact_build_state, compact_rows, compact_rows_of, survivor_ranks
from .filtering import exact_rows, filter_neighbours, filter_rows
from .gather import FORWARD_COLUMNS, column_runs, gather_half, sorted_copies
from .grid import (MAX_CELLS_PER_PARTICLE, RADIX_BITS, SPARSE_MAX_CELLS, NeighbourGrid, bin_occupied, bin_particles,
                   bounding_box, near_particles, plan_grid, radix_order)
from .neighbour_list import (ACTIVE_ROWS_MAX, DEFAULT_SKIN, MAX_STALE, MIN_LIFETIME, PARTIAL_REFRESH, REUSE_SLACK,
                             SORT_DISORDER, NeighbourList)
from .pairs import PAIR_H_MAX, image_shift, inverse_box, minimum_image
from .reference import brute_force_pairs
from .rows import append_reverse, complete_rows, merge_rows, transpose_pairs
from .skin import particle_excess, skin_used, stale_rows

__all__ = [
    "ACTIVE_ROWS_MAX", "DEFAULT_SKIN", "FORWARD_COLUMNS", "MAX_CELLS_PER_PARTICLE", "MAX_STALE", "MIN_LIFETIME",
    "PAIR_H_MAX", "PARTIAL_REFRESH", "RADIX_BITS", "REUSE_SLACK", "SORT_BLOCK", "SORT_DISORDER", "SPARSE_MAX_CELLS",
    "BlockGrid", "NeighbourGrid", "NeighbourList",
    "append_reverse", "bin_occupied", "bin_particles", "block_disorder", "block_starts", "bounding_box",
    "brute_force_pairs", "column_runs", "compact_build_state", "compact_rows", "compact_rows_of", "complete_rows",
    "exact_rows", "filter_neighbours", "filter_rows", "gather_half", "image_shift", "inverse_box", "merge_rows",
    "minimum_image", "near_particles", "particle_excess", "plan_blocks", "plan_grid", "radix_order", "skin_used",
    "sort_by_blocks", "sorted_copies", "stale_rows", "survivor_ranks", "transpose_pairs",
]
