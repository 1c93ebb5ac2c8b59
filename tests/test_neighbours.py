"""The cell-list neighbour search returns exactly the brute-force pairs (SPEC §3, C.7)."""
import numpy as np
import pytest

from engine.neighbours import NeighbourList, brute_force_pairs


def _fast_pairs(pos, h, dim, support, periodic=False, lo=None, hi=None):
    n = pos.shape[0]
    nl = NeighbourList(dim, support, n, periodic, lo, hi, stride=4)  # tiny stride: exercises growth
    order = nl.sort_order(pos, h, n).copy()
    spos, sh = pos[order].copy(), h[order].copy()
    nbr, nnb = nl.search(spos, sh, n)
    pairs = {(int(order[i]), int(order[nbr[i, k]])) for i in range(n) for k in range(nnb[i])}
    return pairs, nl


@pytest.mark.parametrize("dim", [1, 2, 3])
@pytest.mark.parametrize("periodic", [False, True])
def test_cell_list_matches_brute_force(dim, periodic):
    rng = np.random.default_rng(10 + dim)
    n = {1: 300, 2: 800, 3: 1500}[dim]
    pos = np.zeros((n, 3))
    pos[:, :dim] = rng.random((n, dim))
    # Mixed h over a factor of 4, so the symmetric h_ij criterion matters.
    h = np.exp(rng.uniform(np.log(0.01), np.log(0.04), n)) * {1: 1.0, 2: 2.0, 3: 3.0}[dim]
    lo, hi = np.zeros(3), np.ones(3)
    pairs, nl = _fast_pairs(pos, h, dim, 2.0, periodic, lo, hi)
    box = np.zeros(3)
    if periodic:
        box[:dim] = 1.0
    ref = set(brute_force_pairs(pos, h, n, 2.0, periodic, box))
    assert len(ref) > 5 * n  # a meaningful number of pairs
    assert pairs == ref
    # Symmetric: j in list(i) <=> i in list(j).
    assert all((j, i) in pairs for i, j in pairs)
    assert nl.nbr.shape[1] >= max(np.bincount([i for i, _ in ref]))


def test_particles_far_apart_have_no_neighbours():
    pos = np.zeros((3, 3))
    pos[:, 0] = [0.0, 10.0, 20.0]
    h = np.full(3, 0.1)
    pairs, _ = _fast_pairs(pos, h, 3, 2.0)
    assert pairs == set()


def test_spread_out_set_caps_the_number_of_cells():
    # Two clumps 1e4 apart would need 1e12 cells of side 2h; the grid must coarsen instead.
    rng = np.random.default_rng(3)
    pos = np.concatenate([rng.random((200, 3)) * 0.1, 1e4 + rng.random((200, 3)) * 0.1])
    h = np.full(400, 0.01)
    pairs, nl = _fast_pairs(pos, h, 3, 2.0)
    assert np.prod(nl.grid.ncell) <= 4 * 400
    assert pairs == set(brute_force_pairs(pos, h, 400, 2.0, False, np.zeros(3)))
