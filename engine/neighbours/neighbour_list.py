"""``NeighbourList``: the exact list of each evaluation, from candidates reused across steps (Verlet skin).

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

Particles removed by a stable compaction (accretion, outflow) renumber the lists instead of
expiring them (``NeighbourList.remove``); appended particles (injection) get their rows and are
put into their neighbours' (``NeighbourList.add``), so the exact list of the last evaluation
stays exact for the present particles: block steps' limiter reads it at a cycle's start. A
block-step tick searches its few active rows on a binning of the particles around them only
(``near_particles``), not of all N.

The tunables below are read from this module when a list runs: set (or monkeypatch) them here,
not on the package, which only re-exports them.
"""
from __future__ import annotations

import math

import numba
import numpy as np

from .blocks import block_disorder, block_starts, plan_blocks, sort_by_blocks
from .compact import compact_build_state, compact_rows, compact_rows_of
from .filtering import exact_rows, filter_neighbours, filter_rows
from .by_h import cell_hmax, exact_rows_by_h, slot_hmax
from .gather import FORWARD_COLUMNS, column_runs, gather_half, gather_half_by_h, sorted_copies
from .grid import MAX_CELLS_PER_PARTICLE, bin_occupied, bin_particles, near_particles, plan_grid
from .rows import append_reverse, complete_rows
from .skin import particle_excess, skin_used, stale_rows

#: Default skin, in units of the pair's h_ij: candidates lie within (support + skin) h_ij.
#: Measured by benchmarks/bench_skin.py (docs/design.md): on the benchmark scene (N = 1e5,
#: cubic kernel, Courant steps) 0.3-0.6 are within noise of each other, 1.3x (1 thread) and
#: 1.4x (2 threads) faster than 0; 0.4 lasts 6 steps there; 0.2 is short-lived, 0.8+ filters 2.8x.
DEFAULT_SKIN = 0.4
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
#: Block steps: an evaluation of at most this fraction of the rows brings only those rows up to
#: date (``NeighbourList.update``'s ``active``), from the candidates or by a fresh search of them,
#: and leaves the candidate list as it is; above it the whole list is updated.
ACTIVE_ROWS_MAX = 0.25
#: Whether lists are refreshed row by row before being rebuilt (False: rebuilt as soon as the
#: fastest particle has used the skin; the benchmarks compare both).
PARTIAL_REFRESH = True
#: A build gathers each pair from its larger-h particle, on cells sized by the median h
#: (``gather_half_by_h``), when the largest h exceeds the median by this factor (open boxes):
#: cells sized by the largest h made ASPH builds test ~N candidates per particle.
VARIABLE_H_RATIO = 2.0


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
    stale rows afresh, and those rows; ``row_filters`` and ``row_searches`` the block-step
    evaluations that brought only their active rows up to date (``_update_rows``). ``partial``
    (``PARTIAL_REFRESH``) switches the refresh off. ``current``: ``nbr`` is the exact list of
    every present particle at the present positions (after a whole update, and kept so through
    ``remove`` and ``add``; block steps' limiter reads it at a cycle's start).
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
        self.current = False
        self._newidx = np.zeros(0, dtype=np.int64)
        self._near = np.zeros(0, dtype=np.int64)
        self._built_n = -1
        self.uses = 0
        self._rate = 0.0              # skin_used per evaluation, from the last reuse test
        self._since_invalidation = 0
        self._interval = math.inf     # evaluations between invalidations (running mean)
        self.pairs = 0
        self.candidates = 0
        self.rebuilds = 0
        self.builds_by_h = 0  # of them, gathered from the larger-h side (``gather_half_by_h``)
        self.sorts = 0
        self.evaluations = 0
        self.partial = PARTIAL_REFRESH
        self._served = 0              # evaluations served by the last skin list that expired
        self._nstale = 0              # rows whose candidates were replaced by an exact row
        self.refreshes = 0            # evaluations that searched stale rows instead of rebuilding
        self.candidate_additions = 0  # injections whose particles joined the skin list instead of expiring it
        self.refreshed_rows = 0       # rows searched by them, in all
        self.row_filters = 0          # block-step evaluations that filtered only their active rows
        self.row_searches = 0         # ... that searched only their active rows afresh
        self._cell_max = np.zeros(27)
        self._near_max = np.zeros(27)
        self.sparse_gathers = 0       # builds binned on the occupied cells of a sparse grid
        self._cell_key = np.zeros(0, dtype=np.int64)
        self._slot_cell = np.zeros(0, dtype=np.int64)
        self._runs = np.zeros((0, len(FORWARD_COLUMNS), 2), dtype=np.int64)
        self._hcell = np.zeros(0)         # the largest h of each cell (searches on cells of the typical h)
        self._h_typical = 0.0             # the median h of the last build that searched so (0: none did)
        self.row_searches_by_h = 0        # of the row searches, those on cells of the typical h

    def ensure_capacity(self, capacity, keep_exact=False):
        """Buffers for ``capacity`` particles, grown by a quarter at least (a growing set
        reallocates rarely); ``keep_exact`` carries the exact list over, the rest is lost."""
        if capacity > self._capacity:
            old, old_capacity = self.nbr, self._capacity
            old_count = self.nnb if keep_exact else None  # (no nnb yet at the first call)
            capacity = max(capacity, int(1.25 * old_capacity))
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
            if keep_exact and self.current:
                self.nbr[:old_capacity] = old
                self.nnb[:old_capacity] = old_count
            else:
                self.current = False

    # -- the step's entry point --------------------------------------------------------------
    def update(self, pos, h, n, permute, active=None, reorder=True):
        """The exact list of the current state; returns (nbr, nnb).

        ``permute(order)`` must reorder every per-particle array of the caller in place (new
        row k = old row ``order[k]``), ``pos`` and ``h`` included; it is called when the
        memory order has lost its locality (``block_disorder``), a rule of the current state
        alone, so that two runs in the same state reorder alike whatever their lists' history.

        ``active`` (block steps): a function returning the rows the caller will read. When they
        are at most ``ACTIVE_ROWS_MAX`` of the rows only they are made exact (``_update_rows``);
        the other rows then hold whatever they held, and the particles are not reordered (the
        memory order is a matter of the full evaluations: at a block-step cycle's end everyone is
        evaluated, and between two of them the particles drift by less than a step).
        ``reorder=False`` never reorders (a list wanted between evaluations: the limiter's at a
        cycle's start when the last one's was lost, as after a resume, must not sort where the
        uninterrupted run, whose list was kept, does not).
        """
        self.evaluations += 1
        self._since_invalidation += 1
        self.ensure_capacity(n)
        hmax = float(h[:n].max())
        if active is not None:
            rows = active()
            if rows.shape[0] <= ACTIVE_ROWS_MAX * n:
                self._sorted_now = False  # the particles drifted since they were sorted
                self.current = False
                self._update_rows(pos, h, n, rows, hmax)
                return self.nbr, self.nnb
        order = self._locality_order(pos, n, hmax) if reorder else None
        if order is not None:
            permute(order)
            self._have_list = False  # its indices are stale
        if not self._reusable(pos, h, n):
            self._build(pos, h, n, hmax)
        if self.margin > 0.0:
            self._filter(pos, h, n)
        self.current = True
        return self.nbr, self.nnb

    def invalidate(self):
        """Particles were added, removed or restored: the list and the binning no longer apply."""
        self._have_list = False
        self.current = False
        self._sorted_now = False
        since = float(self._since_invalidation)
        self._interval = since if math.isinf(self._interval) else 0.5 * (self._interval + since)
        self._since_invalidation = 0

    def remove(self, fate, n, exact_rows=None):
        """Particles with ``fate[i] != 0`` left the first n by a stable compaction: the lists of
        the survivors are renumbered instead of searched afresh (``compact_rows``).

        ``exact_rows`` (ascending; a block-step tick, where the list is not ``current``): the rows
        that are exact, renumbered alone (``compact_rows_of``), so the tick can read them on.

        Nothing has moved since the lists were made, so an exact list stays exact, and a skin
        list keeps serving: its survivors' candidates still hold every pair within their margin
        (the reuse test measures the survivors' displacements from their positions at the
        build, compacted alike, and a stale row stays marked: ``compact_build_state``). Removal
        at a boundary every few steps then no longer expires the list, nor counts as an
        invalidation in the choice of its skin.
        """
        if self._newidx.shape[0] < n:
            self._newidx = np.zeros(max(n, self._capacity), dtype=np.int64)
        kept = n - int(np.count_nonzero(fate[:n]))
        if self.current:
            compact_rows(self.nbr, self.nnb, fate, n, self._newidx)
        elif exact_rows is not None:
            compact_rows_of(self.nbr, self.nnb, fate, n, exact_rows, self._newidx)
        if self._have_list and self.margin > 0.0 and self._built_n == n:
            compact_rows(self.cand, self.ncand, fate, n, self._newidx)
            self._nstale = compact_build_state(self.pos0, self.h0, self.stale, self._newidx, n)
            self._built_n = kept
        else:
            self._have_list = False
        self._sorted_now = False  # the locality blocks' row offsets moved

    def add(self, pos, h, first, n):
        """Particles ``first..n-1`` were appended: an exact list stays exact (their rows searched
        at the present positions, each added to its neighbours' rows, ``append_reverse``), and a
        skin list keeps serving (``_add_candidates``); when it cannot, it expires (an invalidation,
        which ``_choose_margin`` counts). A list without a skin is searched afresh at the next
        evaluation either way, so its expiry is not counted: injection alone then no longer keeps
        the lists from taking a skin."""
        keeps = self._have_list and self.margin > 0.0 and self._built_n == first and first < n
        self.ensure_capacity(n, keep_exact=True)
        keeps = keeps and self._have_list  # a reallocation loses the candidates
        current = self.current
        if not (keeps and self._add_candidates(first, n, pos, h)):
            if self._have_list and self.margin == 0.0:
                self._have_list = False  # searched afresh at the next evaluation anyway: no skin expired
            else:
                self.invalidate()
        self._sorted_now = False  # the appended rows lie outside the locality blocks
        if not current or first >= n:
            self.current = current
            return
        rows = np.arange(first, n)
        g, nocc = self._bin_near(pos, n, rows, float(h[:n].max()))
        largest = exact_rows(pos, h, rows, rows.shape[0], self.support, g.periodic, g.box, g.lo, g.cell_size,
                             g.ncell, self._list_start, self.order, self._cell_key, nocc, self.nbr, self.nnb)
        self.current = largest < self.nbr.shape[1] - 1 and append_reverse(self.nbr, self.nnb, first, n)

    def _add_candidates(self, first, n, pos, h):
        """The appended particles' candidate rows, and each in its candidates' rows; True if they fit.

        A new particle's reference position and h are its present ones (``pos0``, ``h0``), and its
        candidates every j with |r0_i - r0_j| < (support + margin) h0_ij, r0_j the reference of j (its
        position at the build, or at its own insertion): the test of the build's gather, on the
        references ``skin_used`` measures the displacements from. So the skin argument holds for the
        new pairs as for the old ones, and a stream that injects every few steps no longer expires
        the list.
        """
        self.pos0[first:n] = pos[first:n]
        self.h0[first:n] = h[first:n]
        self.stale[first:n] = False
        rows = np.arange(first, n)
        support = self.support + self.margin
        h0max = float(self.h0[:n].max())
        # _bin_near's cells are support * hmax wide; the candidates' radius is (support + margin) h.
        g, nocc = self._bin_near(self.pos0, n, rows, h0max * support / self.support)
        largest = exact_rows(self.pos0, self.h0, rows, rows.shape[0], support, g.periodic, g.box, g.lo, g.cell_size,
                             g.ncell, self._list_start, self.order, self._cell_key, nocc, self.cand, self.ncand)
        if largest >= self.cand.shape[1] - 1 or not append_reverse(self.cand, self.ncand, first, n):
            return False
        self.candidates = int(self.ncand[:n].sum())
        self._built_n = n
        self.candidate_additions += 1
        return True

    @property
    def grid(self):
        """The locality blocks, when the particles are sorted by them at their current positions.

        Then ``cell_start[b]`` is the first row of block b (``lmcb.engine.injection`` searches them);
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
                             g.ncell, self._list_start, self.order, self._cell_key, 0, self.cand, self.ncand)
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
        h_typical = float(np.median(h[:n])) if n and not self.periodic else hmax
        by_h = hmax > VARIABLE_H_RATIO * h_typical
        self.builds_by_h += by_h
        if by_h:
            g = plan_grid(pos, n, self.dim, support * h_typical, False, self.box_lo, self.box_hi)
        else:
            g = plan_grid(pos, n, self.dim, support * hmax, self.periodic, self.box_lo, self.box_hi, sparse_ok=True)
        if g.sparse:
            self._bin_occupied(pos, n, g)
        else:
            if self._list_start.shape[0] < g.ntot + 1:
                self._list_start = np.zeros(g.ntot + 1, dtype=np.int64)
            bin_particles(pos, n, g.lo, g.cell_size, g.ncell, self.cell_of, self._list_start, self.order)
        sorted_copies(pos, h, n, self.order, self._ssoa)
        self._h_typical = h_typical if by_h else 0.0  # the ticks' row searches follow the last build
        if by_h:
            self._hcell = self._cell_buffer(g.ntot)
            slot_hmax(self._ssoa[3], self._list_start, g.ntot, self._hcell)
        while True:
            # The exact list is the scratch of a skin list's search, and the reverse.
            scratch, count = (self.nbr, self.nnb) if margin > 0.0 else (self.cand, self.ncand)
            out, out_count = (self.cand, self.ncand) if margin > 0.0 else (self.nbr, self.nnb)
            if by_h:
                total, largest = gather_half_by_h(self._ssoa, n, support, g.lo, g.cell_size, g.ncell,
                                                  self._list_start, self.order, self._hcell, scratch, count)
            else:
                total, largest = gather_half(self._ssoa, n, support, g.lo, g.cell_size, g.ncell, g.periodic, g.box,
                                             self._list_start, self.order, self._slot_cell,
                                             self._runs if g.sparse else self._runs[:0], scratch, count)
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

    def _bin_occupied(self, pos, n, g, runs=True):
        """Bin for a sparse grid: the occupied cells (returns how many) and, for a gather
        (``runs``), their forward column runs (``column_runs``)."""
        if self._list_start.shape[0] < n + 1:
            self._list_start = np.zeros(n + 1, dtype=np.int64)
        if self._cell_key.shape[0] < n:
            self._cell_key = np.zeros(self._capacity, dtype=np.int64)
            self._slot_cell = np.zeros(self._capacity, dtype=np.int64)
        nocc = bin_occupied(pos, n, g.lo, g.cell_size, g.ncell, self.cell_of, self.order, self._key, self._cell_key,
                            self._list_start, self._slot_cell)
        if not runs:
            return nocc
        if self._runs.shape[0] < nocc:
            self._runs = np.zeros((int(1.25 * nocc) + 8, len(FORWARD_COLUMNS), 2), dtype=np.int64)
        column_runs(self._cell_key, self._list_start, nocc, g.ncell, self._runs, numba.get_num_threads())
        self.sparse_gathers += 1
        return nocc

    def _update_rows(self, pos, h, n, rows, hmax):
        """Rows ``rows`` of the exact list, ascending, the others untouched: filtered from the
        candidates while these hold every pair (the reuse test of ``_reusable`` without its
        bookkeeping), else searched afresh on a grid of the current positions (``exact_rows``,
        the filter's pair test). The candidates are neither rebuilt nor refreshed, so a tick of
        a few active particles costs a few O(n) passes and their own pairs, not a rebuild."""
        nrows = rows.shape[0]
        if (self._have_list and n == self._built_n and self.margin > 0.0 and self._nstale == 0
                and skin_used(pos, h, self.pos0, self.h0, n, self.support, self.periodic, self.box)
                < self.margin * (1.0 - REUSE_SLACK)):
            filter_rows(pos, h, rows, nrows, self.support, self.periodic, self.box, self.cand, self.ncand,
                        self.nbr, self.nnb)
            self.row_filters += 1
            return
        self.row_searches += 1
        if (not self.periodic and self._h_typical > 0.0 and hmax > VARIABLE_H_RATIO * self._h_typical
                and self._search_rows_by_h(pos, h, n, rows, hmax)):
            return
        g, nocc = self._bin_near(pos, n, rows, hmax)
        while True:
            largest = exact_rows(pos, h, rows, nrows, self.support, g.periodic, g.box, g.lo, g.cell_size, g.ncell,
                                 self._list_start, self.order, self._cell_key, nocc, self.nbr, self.nnb)
            if largest < self.nbr.shape[1]:
                return
            self._grow(largest)        # both lists: the candidates are gone
            self._have_list = False

    def _cell_buffer(self, ncells):
        if self._hcell.shape[0] < ncells:
            self._hcell = np.zeros(int(1.25 * ncells) + 8)
        return self._hcell

    def _search_rows_by_h(self, pos, h, n, rows, hmax):
        """``_update_rows``'s fresh search where h varies widely: the particles around the rows
        binned on cells of the last build's typical h, each row searching the cells its pairs can
        reach (``exact_rows_by_h``); on cells of support * max(h) a tick's row tested every
        particle within a few of the largest h. False when a row's position is not finite (the
        general search then refuses it, naming it)."""
        nrows = rows.shape[0]
        if self._near.shape[0] < n:
            self._near = np.zeros(max(n, self._capacity), dtype=np.int64)
        m = near_particles(pos, n, rows, nrows, self.support * hmax, MAX_CELLS_PER_PARTICLE * n + 27, self._near)
        if m < 0:
            return False
        self.row_searches_by_h += 1
        near = self._near[:m]
        sub = np.ascontiguousarray(pos[near])
        g = plan_grid(sub, m, self.dim, self.support * self._h_typical, False, self.box_lo, self.box_hi)
        if self._list_start.shape[0] < g.ntot + 1:
            self._list_start = np.zeros(g.ntot + 1, dtype=np.int64)
        bin_particles(sub, m, g.lo, g.cell_size, g.ncell, self.cell_of, self._list_start, self.order)
        self.order[:m] = near[self.order[:m]]
        hcell = self._cell_buffer(g.ntot)
        cell_hmax(h, self.order, self._list_start, g.ntot, hcell)
        while True:
            largest = exact_rows_by_h(pos, h, rows, nrows, self.support, hmax, g.lo, g.cell_size, g.ncell,
                                      self._list_start, self.order, hcell, self.nbr, self.nnb)
            if largest < self.nbr.shape[1]:
                return True
            self._grow(largest)        # both lists: the candidates are gone
            self._have_list = False

    def _bin_now(self, pos, n, hmax):
        """The particles binned at their present positions on cells of support * max(h), for
        ``exact_rows``: returns the grid and its occupied cells (sparse grids) or 0."""
        g = plan_grid(pos, n, self.dim, self.support * hmax, self.periodic, self.box_lo, self.box_hi, sparse_ok=True)
        if g.sparse:
            return g, self._bin_occupied(pos, n, g, runs=False)
        if self._list_start.shape[0] < g.ntot + 1:
            self._list_start = np.zeros(g.ntot + 1, dtype=np.int64)
        bin_particles(pos, n, g.lo, g.cell_size, g.ncell, self.cell_of, self._list_start, self.order)
        return g, 0

    def _bin_near(self, pos, n, rows, hmax):
        """``_bin_now`` for the particles around ``rows`` only (``near_particles``; open grids),
        ``order`` holding their indices: what ``exact_rows`` needs to search those rows."""
        if self.periodic:
            return self._bin_now(pos, n, hmax)
        if self._near.shape[0] < n:
            self._near = np.zeros(max(n, self._capacity), dtype=np.int64)
        m = near_particles(pos, n, rows, rows.shape[0], self.support * hmax, MAX_CELLS_PER_PARTICLE * n + 27,
                           self._near)
        if m < 0:
            return self._bin_now(pos, n, hmax)  # which refuses positions that are not finite
        near = self._near[:m]
        g, nocc = self._bin_now(np.ascontiguousarray(pos[near]), m, hmax)
        self.order[:m] = near[self.order[:m]]
        return g, nocc

    def _filter(self, pos, h, n):
        self.pairs = int(filter_neighbours(pos, h, n, self.support, self.periodic, self.box, self.cand, self.ncand,
                                           self.nbr, self.nnb))

    def _grow(self, largest):
        """Widen both lists (they are each other's scratch), with head-room so that a slowly
        densifying flow does not search twice each step."""
        stride = int(largest * 1.25) + 8
        self.nbr = np.zeros((self._capacity, stride), dtype=np.int32)
        self.cand = np.zeros((self._capacity, stride), dtype=np.int32)
