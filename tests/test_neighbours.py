"""The cell-list neighbour search returns exactly the brute-force pairs (SPEC §3, C.7), with or
without a skin, in a canonical order; the memory sort follows the current state alone."""
import numpy as np
import pytest

from lmcb.engine.neighbours import (FORWARD_COLUMNS, MAX_CELLS_PER_PARTICLE, NeighbourList, bin_occupied, block_disorder,
                                    brute_force_pairs, column_runs, near_particles, plan_blocks, plan_grid, radix_order)


class Arrays:
    """Per-particle arrays that ``NeighbourList.update`` may reorder, with the original indices."""

    def __init__(self, pos, h):
        self.pos, self.h = pos.copy(), h.copy()
        self.ids = np.arange(pos.shape[0])
        self.orders = []

    def permute(self, order):
        self.orders.append(order.copy())
        for name in ("pos", "h", "ids"):
            arr = getattr(self, name)
            arr[:] = arr[order]


def _update(nl, arrays):
    n = arrays.pos.shape[0]
    nbr, nnb = nl.update(arrays.pos, arrays.h, n, arrays.permute)
    ids = arrays.ids
    pairs = {(int(ids[i]), int(ids[nbr[i, k]])) for i in range(n) for k in range(nnb[i])}
    cand = {(int(ids[i]), int(ids[nl.cand[i, k]])) for i in range(n) for k in range(nl.ncand[i])}
    return pairs, cand


def _random_set(dim, seed):
    rng = np.random.default_rng(seed)
    n = {1: 300, 2: 800, 3: 1500}[dim]
    pos = np.zeros((n, 3))
    pos[:, :dim] = rng.random((n, dim))
    # Mixed h over a factor of 4, so the symmetric h_ij criterion matters.
    h = np.exp(rng.uniform(np.log(0.01), np.log(0.04), n)) * {1: 1.0, 2: 2.0, 3: 3.0}[dim]
    return pos, h


@pytest.mark.parametrize("dim", [1, 2, 3])
@pytest.mark.parametrize("periodic", [False, True])
@pytest.mark.parametrize("skin", [0.0, 0.5])
def test_cell_list_matches_brute_force(dim, periodic, skin):
    pos, h = _random_set(dim, 10 + dim)
    n = pos.shape[0]
    nl = NeighbourList(dim, 2.0, n, periodic, np.zeros(3), np.ones(3), stride=4, skin=skin)  # tiny stride: growth
    arrays = Arrays(pos, h)
    pairs, cand = _update(nl, arrays)
    box = np.zeros(3)
    if periodic:
        box[:dim] = 1.0
    ref = set(brute_force_pairs(pos, h, n, 2.0, periodic, box))
    assert len(ref) > 5 * n  # a meaningful number of pairs
    assert pairs == ref
    assert nl.margin == skin
    if skin:
        assert cand == set(brute_force_pairs(pos, h, n, 2.0 + skin, periodic, box)) and len(cand) > len(ref)
    # Symmetric: j in list(i) <=> i in list(j); each row ascending (the order the pair loops sum in).
    assert all((j, i) in pairs for i, j in pairs)
    assert all(np.all(np.diff(nl.nbr[i, : nl.nnb[i]]) > 0) for i in range(n))
    assert nl.nbr.shape[1] >= max(np.bincount([i for i, _ in ref]))


@pytest.mark.parametrize("dim", [1, 2, 3])
@pytest.mark.parametrize("skin", [0.0, 0.2])
def test_periodic_box_of_two_cells_sees_both_images(dim, skin):
    """With two cells per axis the other cell neighbours a particle's cell on both sides."""
    rng = np.random.default_rng(20 + dim)
    n = {1: 40, 2: 120, 3: 300}[dim]
    pos = np.zeros((n, 3))
    pos[:, :dim] = rng.random((n, dim))
    h = np.full(n, 0.2)
    nl = NeighbourList(dim, 2.0, n, True, np.zeros(3), np.ones(3), skin=skin)
    pairs, _ = _update(nl, Arrays(pos, h))
    assert np.all(plan_grid(pos, n, dim, (2.0 + skin) * 0.2, True, np.zeros(3), np.ones(3)).ncell[:dim] == 2)
    box = np.zeros(3)
    box[:dim] = 1.0
    assert pairs == set(brute_force_pairs(pos, h, n, 2.0, True, box)) and len(pairs) > n


@pytest.mark.parametrize("periodic", [False, True])
def test_filtered_list_equals_the_gathered_one_row_for_row(periodic):
    """Also for pairs exactly at the support: a lattice with h = spacing puts many at r = 2h."""
    side = 12
    g = (np.arange(side) + 0.5) / side
    pos = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    rng = np.random.default_rng(4)
    pos[::3] += rng.normal(scale=1e-3, size=pos[::3].shape)  # and some off the lattice
    pos %= 1.0
    h = np.full(pos.shape[0], 1.0 / side)
    n = pos.shape[0]
    lists = []
    for skin in (0.0, 0.7):
        nl = NeighbourList(3, 2.0, n, periodic, np.zeros(3), np.ones(3), skin=skin)
        arrays = Arrays(pos, h)
        nl.update(arrays.pos, arrays.h, n, arrays.permute)
        lists.append((arrays.ids.copy(), [nl.nbr[i, : nl.nnb[i]].copy() for i in range(n)]))
    (ids0, rows0), (ids1, rows1) = lists
    assert np.array_equal(ids0, ids1)  # the same memory order
    assert all(np.array_equal(a, b) for a, b in zip(rows0, rows1))
    # Pairs exactly at the support fall either way depending on how the minimum image is rounded
    # (the brute force rounds it differently); all others agree.
    box = np.ones(3) if periodic else np.zeros(3)
    inner, outer = (len(brute_force_pairs(pos, h, n, 2.0 * (1 + e), periodic, box)) for e in (-1e-12, 1e-12))
    assert inner < outer  # there are boundary pairs
    assert inner <= sum(len(r) for r in rows0) <= outer


def test_particles_far_apart_have_no_neighbours():
    pos = np.zeros((3, 3))
    pos[:, 0] = [0.0, 10.0, 20.0]
    arrays = Arrays(pos, np.full(3, 0.1))
    pairs, _ = _update(NeighbourList(3, 2.0, 3), arrays)
    assert pairs == set()


def test_spread_out_set_caps_the_number_of_cells():
    # Two clumps 1e4 apart would need 1e12 cells of side 2h; the grids must coarsen instead.
    rng = np.random.default_rng(3)
    pos = np.concatenate([rng.random((200, 3)) * 0.1, 1e4 + rng.random((200, 3)) * 0.1])
    h = np.full(400, 0.01)
    assert np.prod(plan_grid(pos, 400, 3, 2.4 * 0.01).ncell) <= MAX_CELLS_PER_PARTICLE * 400
    blocks = plan_blocks(pos, 400, 3, 2.0 * 0.01)
    assert np.prod(blocks.ncell * blocks.bsize) <= max(MAX_CELLS_PER_PARTICLE * 400, 27 * 64)
    pairs, _ = _update(NeighbourList(3, 2.0, 400), Arrays(pos, h))
    assert pairs == set(brute_force_pairs(pos, h, 400, 2.0, False, np.zeros(3)))


def _thin_disc(n, dim, seed):
    """A thin ring with a few particles far above and beside it: its bounding box needs far more
    cells of side 2h than the dense grid's budget (the binary's disc and stream)."""
    rng = np.random.default_rng(seed)
    pos = np.zeros((n, 3))
    r = rng.uniform(0.3, 0.5, n)
    phi = rng.uniform(0.0, 2.0 * np.pi, n)
    pos[:, 0] = r * np.cos(phi) if dim > 1 else rng.uniform(-0.5, 0.5, n)
    if dim > 1:
        pos[:, 1] = r * np.sin(phi)
    if dim > 2:
        pos[:, 2] = rng.normal(scale=0.004, size=n)
    stray = rng.choice(n, 12, replace=False)
    spread = {1: 100.0, 2: 3.0, 3: 1.0}[dim]
    pos[stray, :dim] += rng.uniform(-spread, spread, (12, dim))
    h = np.exp(rng.uniform(np.log(0.003), np.log(0.006), n)) * {1: 1.0, 2: 3.0, 3: 2.0}[dim]
    return pos, h


@pytest.mark.parametrize("dim", [1, 2, 3])
@pytest.mark.parametrize("skin", [0.0, 0.4])
def test_sparse_grid_gives_the_dense_grids_list(dim, skin, monkeypatch):
    """A set too spread out for the dense budget is binned on its occupied cells (cells stay 2h
    wide instead of growing): the list is the brute force's and, row for row, the one the dense
    grid with grown cells gives (``SPARSE_MAX_CELLS = 0`` forces that fallback)."""
    from lmcb.engine.neighbours import grid  # where plan_grid reads SPARSE_MAX_CELLS

    pos, h = _thin_disc({1: 400, 2: 1500, 3: 3000}[dim], dim, 40 + dim)
    n = pos.shape[0]
    g = plan_grid(pos, n, dim, (2.0 + skin) * h.max(), sparse_ok=True)
    assert g.sparse and g.cell_size == (2.0 + skin) * h.max() and g.ntot > MAX_CELLS_PER_PARTICLE * n
    results = []
    for sparse_max in (grid.SPARSE_MAX_CELLS, 0):
        monkeypatch.setattr(grid, "SPARSE_MAX_CELLS", sparse_max)
        nl = NeighbourList(dim, 2.0, n, stride=4, skin=skin)
        arrays = Arrays(pos, h)
        pairs, _ = _update(nl, arrays)
        assert nl.sparse_gathers == (1 if sparse_max else 0)
        results.append((arrays.ids.copy(), [nl.nbr[i, : nl.nnb[i]].tolist() for i in range(n)], pairs))
    (ids_s, rows_s, pairs_s), (ids_d, rows_d, pairs_d) = results
    ref = set(brute_force_pairs(pos, h, n, 2.0, False, np.zeros(3)))
    assert len(ref) > 2 * n and pairs_s == ref == pairs_d
    assert np.array_equal(ids_s, ids_d) and rows_s == rows_d


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_active_rows_on_a_sparse_grid_are_the_brute_force_rows(dim, monkeypatch):
    """Block steps' active rows (``update(..., active=)``) searched afresh on the occupied cells
    (``exact_rows`` with ``nocc`` > 0) are, row for row, the brute force's and the dense fallback's; the
    other rows keep what they held."""
    import lmcb.engine.neighbours as neighbours
    from lmcb.engine.neighbours import grid  # where plan_grid reads SPARSE_MAX_CELLS

    pos, h = _thin_disc({1: 400, 2: 1500, 3: 3000}[dim], dim, 50 + dim)
    n = pos.shape[0]
    arrays = Arrays(pos, h)
    NeighbourList(dim, 2.0, n, skin=0.0).update(arrays.pos, arrays.h, n, arrays.permute)  # the memory sort
    pos, h = arrays.pos, arrays.h
    assert plan_grid(pos, n, dim, 2.0 * h.max(), sparse_ok=True).sparse
    ref = set(brute_force_pairs(pos, h, n, 2.0, False, np.zeros(3)))
    rows = np.arange(0, n, 7)  # under ACTIVE_ROWS_MAX of the rows, strays among them
    rows = np.union1d(rows, np.flatnonzero(np.abs(pos[:, 0]) > 0.6))
    assert rows.size <= neighbours.ACTIVE_ROWS_MAX * n
    results = []
    for sparse_max in (grid.SPARSE_MAX_CELLS, 0):
        monkeypatch.setattr(grid, "SPARSE_MAX_CELLS", sparse_max)
        nl = NeighbourList(dim, 2.0, n, stride=4, skin=0.0)  # tiny stride: the rows grow it
        nl.nnb[:] = 0
        nl.nbr[:] = -7  # what an inactive row held
        nbr, nnb = nl.update(pos.copy(), h, n, lambda order: pytest.fail("no reorder expected"), active=lambda: rows)
        assert nl.row_searches == 1
        results.append([nbr[i, : nnb[i]].tolist() for i in rows])
        inactive = np.setdiff1d(np.arange(n), rows)
        assert np.all(nnb[inactive] == 0)
    want = [sorted(j for (a, j) in ref if a == i) for i in rows]
    assert results[0] == want == results[1]
    assert sum(map(len, want)) > 2 * rows.size



@pytest.mark.parametrize("max_cells", [10**6, 50])
def test_particles_near_a_few_rows_hold_all_their_neighbours_and_few_others(max_cells):
    """``near_particles`` (what a block-step tick bins) holds every brute-force neighbour of the
    rows, the rows themselves, ascending; with rows in one corner it leaves most particles out,
    also when the mask must coarsen to fit ``max_cells``; non-finite rows say -1."""
    rng = np.random.default_rng(4)
    n = 4000
    pos = rng.random((n, 3))
    pos[:, 2] *= 0.1
    h = np.full(n, 0.02) * np.exp(rng.uniform(-0.3, 0.3, n))
    reach = 2.0 * h.max()
    rows = np.flatnonzero((pos[:, 0] < 0.15) & (pos[:, 1] < 0.15))[::3]
    out = np.zeros(n, dtype=np.int64)
    m = near_particles(pos, n, rows, rows.size, reach, max_cells, out)
    near = out[:m]
    assert np.all(np.diff(near) > 0)
    wanted = {j for (i, j) in brute_force_pairs(pos, h, n, 2.0, False, np.zeros(3)) if i in set(rows.tolist())}
    assert wanted and wanted <= set(near.tolist()) and set(rows.tolist()) <= set(near.tolist())
    assert m < 0.1 * n, m
    bad = pos.copy()
    bad[rows[0], 1] = np.nan
    assert near_particles(bad, n, rows, rows.size, reach, max_cells, out) == -1

@pytest.mark.parametrize("dim", [1, 2, 3])
def test_column_runs_do_not_depend_on_how_the_cells_are_shared_out(dim):
    """Each thread's share of the cells starts from pointers found by binary search: any number of
    shares gives the runs of one sweep (CI runs one numba thread, so the shares are set here), and
    every run holds exactly the slots of its column's cells within one z cell."""
    pos, h = _thin_disc({1: 400, 2: 1500, 3: 3000}[dim], dim, 60 + dim)
    n = pos.shape[0]
    g = plan_grid(pos, n, dim, 2.0 * h.max(), sparse_ok=True)
    cell_of, order, scratch, cell_key, slot_cell = (np.zeros(n, dtype=np.int64) for _ in range(5))
    cell_start = np.zeros(n + 1, dtype=np.int64)
    nocc = bin_occupied(pos, n, g.lo, g.cell_size, g.ncell, cell_of, order, scratch, cell_key, cell_start, slot_cell)
    runs = [np.zeros((nocc, len(FORWARD_COLUMNS), 2), dtype=np.int64) for _ in range(3)]
    for r, parts in zip(runs, (1, 3, 8)):
        column_runs(cell_key, cell_start, nocc, g.ncell, r, parts)
    assert np.array_equal(runs[0], runs[1]) and np.array_equal(runs[0], runs[2])
    nx, ny, nz = g.ncell
    cx, cy, cz = cell_key // (ny * nz), (cell_key // nz) % ny, cell_key % nz
    for c in range(0, nocc, 7):
        for k, (dx, dy) in enumerate(FORWARD_COLUMNS):
            near = np.flatnonzero((cx[:nocc] == cx[c] + dx) & (cy[:nocc] == cy[c] + dy)
                                  & (np.abs(cz[:nocc] - cz[c]) <= 1))
            slots = np.concatenate([np.arange(cell_start[d], cell_start[d + 1]) for d in near] + [[]]).astype(int)
            first, end = runs[0][c, k]
            assert slots.tolist() == list(range(first, end)), (c, k)


def test_radix_order_is_a_stable_argsort():
    """Against numpy's stable sort, with keys beyond 2^40 (several passes) and many repeats."""
    rng = np.random.default_rng(5)
    for high in (1, 50, 2**11, 2**41):
        keys = rng.integers(0, high, 5000).astype(np.int64)
        order = np.zeros(5000, dtype=np.int64)
        radix_order(keys, 5000, order, np.zeros(5000, dtype=np.int64))
        assert np.array_equal(order, np.argsort(keys, kind="stable")), high


def _disorder(nl, pos, n):
    g = plan_blocks(pos, n, 3, nl.support * 0.05, nl.periodic, nl.box_lo, nl.box_hi)
    return block_disorder(pos, n, g.lo, g.cell, g.ncells, g.ncell, g.bsize, np.zeros(n, dtype=np.int64)), g


def test_memory_is_sorted_by_blocks_and_exposed_for_injection():
    rng = np.random.default_rng(8)
    n = 3000
    arrays = Arrays(rng.random((n, 3)), np.full(n, 0.05))
    nl = NeighbourList(3, 2.0, n)
    _update(nl, arrays)
    assert nl.sorts == 1 and len(arrays.orders) == 1  # a random order is sorted at once
    disorder, g = _disorder(nl, arrays.pos, n)
    assert disorder == 0 and nl.grid is not None
    # cell_start[b] is the first row of block b (what lmcb.engine.injection.site_gaps relies on).
    grid = nl.grid
    for b in range(int(np.prod(grid.ncell))):
        rows = arrays.pos[nl.cell_start[b]: nl.cell_start[b + 1]]
        cells = np.minimum(((rows - grid.lo) / grid.cell_size).astype(int), grid.ncell - 1)
        assert np.all((cells[:, 0] * grid.ncell[1] + cells[:, 1]) * grid.ncell[2] + cells[:, 2] == b)
    # At rest: no sort, no search; the grid stays exposed until particles are added or removed.
    _update(nl, arrays)
    assert nl.sorts == 1 and nl.rebuilds == 1 and nl.grid is not None
    nl.invalidate()
    assert nl.grid is None


def test_sort_decision_depends_on_the_state_not_on_the_history():
    rng = np.random.default_rng(9)
    n = 3000
    pos, h = rng.random((n, 3)), np.full(n, 0.05)
    walked = Arrays(pos, h)
    nl = NeighbourList(3, 2.0, n)
    _update(nl, walked)
    moves = 0.02 * rng.normal(size=(n, 3))  # per particle id
    for k in range(1, 30):  # a random walk; the list sorts whenever it judges the order stale
        walked.pos[:] = (pos + np.sqrt(k) * moves)[walked.ids] % 1.0
        _update(nl, walked)
    assert nl.sorts > 1
    # A fresh list in the same state (same positions, same memory order) reorders exactly alike.
    for trial in range(2):
        fresh = Arrays(walked.pos, walked.h)
        again = Arrays(walked.pos, walked.h)
        _update(NeighbourList(3, 2.0, n), fresh)
        _update(nl, again)
        assert len(fresh.orders) == len(again.orders)
        assert all(np.array_equal(a, b) for a, b in zip(fresh.orders, again.orders))
        walked.pos[:] = rng.random((n, 3))  # second trial: a state that must be re-sorted


@pytest.mark.parametrize("pair_h_max", [False, True])
@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("skin", [0.0, 0.4])
def test_a_set_of_widely_varying_h_is_gathered_from_the_larger_h_side(pair_h_max, dim, skin):
    """An ASPH-like set, a dense core of small h in a sparse halo at the cap (h from 0.006 to
    0.1): the build gathers each pair from its larger-h particle on cells sized by the median h
    (``gather_half_by_h``), and the list is the brute-force one, for C.7's pair radius and C.8's."""
    from lmcb.engine.variants import load_variant

    mod = load_variant("lmcb.engine.neighbours", {"PAIR_H_MAX": True}) if pair_h_max else None
    NL = mod.NeighbourList if mod else NeighbourList
    brute = mod.brute_force_pairs if mod else brute_force_pairs
    rng = np.random.default_rng(7 + dim)
    n_core, n_halo = 1200, 300
    pos = np.zeros((n_core + n_halo, 3))
    pos[:n_core, :dim] = rng.normal(0.5, 0.05, (n_core, dim))
    pos[n_core:, :dim] = rng.random((n_halo, dim))
    centre = np.linalg.norm(pos[:, :dim] - 0.5, axis=1)
    h = np.clip({2: 0.006, 3: 0.015}[dim] + 0.4 * centre**2, None, 0.1)  # ~20-60 neighbours in the core
    n = pos.shape[0]
    nl = NL(dim, 2.0, n, False, np.zeros(3), np.ones(3), stride=4, skin=skin)
    pairs, cand = _update(nl, Arrays(pos, h))
    assert nl.builds_by_h == 1 and h.max() > 2 * np.median(h)
    ref = set(brute(pos, h, n, 2.0, False, np.zeros(3)))
    assert len(ref) > 5 * n and pairs == ref
    if nl.margin:
        assert cand == set(brute(pos, h, n, 2.0 + nl.margin, False, np.zeros(3)))
    assert all(np.all(np.diff(nl.nbr[i, : nl.nnb[i]]) > 0) for i in range(n))
    # A block-step tick's rows searched afresh (no candidates) on cells of the typical h, the cells
    # their pairs cannot reach skipped: each row is its brute-force row, ascending.
    rows = np.sort(rng.choice(n, 200, replace=False))
    rows = np.union1d(rows, np.argsort(h)[-20:])  # the halo's largest h among them
    nl._have_list = False
    nl.nnb[:n] = 0
    searches = nl.row_searches
    nl._update_rows(pos, h, n, rows, float(h.max()))
    assert nl.row_searches == searches + 1 and nl.row_searches_by_h == 1
    expected = {i: sorted({b if a == i else a for a, b in ref if i in (a, b)}) for i in rows}
    for i in rows:
        assert list(nl.nbr[i, : nl.nnb[i]]) == expected[i], i
