"""``brute_force_pairs``: the O(N^2) reference that the tests compare the fast path against."""
from __future__ import annotations

from numba import njit

from .pairs import PAIR_H_MAX, minimum_image


@njit(cache=True)
def brute_force_pairs(pos, h, n, support, periodic, box):
    """All ordered pairs (i, j), i != j, with |r_ij| < support h_ij (PAIR_H_MAX: support
    max(h_i, h_j)), by testing every pair.

    The reference the cell list is tested against (O(N^2)); minimum image when periodic.
    """
    out = []
    for i in range(n):
        for j in range(n):
            if i == j:
                continue
            r2 = 0.0
            for d in range(3):
                dx = pos[i, d] - pos[j, d]
                if periodic and box[d] > 0.0:
                    dx = minimum_image(dx, box[d], 1.0 / box[d])
                r2 += dx * dx
            rmax = support * max(h[i], h[j]) if PAIR_H_MAX else support * 0.5 * (h[i] + h[j])
            if r2 < rmax * rmax:
                out.append((i, j))
    return out
