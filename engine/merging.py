"""The paper's particle-merging option for Werf close pairs (App. A.2, SPEC §2; off by default).

After a step, every pair closer than ``fraction`` h (found in the step's neighbour list, each
particle in at most one pair per step, closest pairs first) becomes one particle:

    m = m_1 + m_2,   r = (m_1 r_1 + m_2 r_2)/m,   v = (m_1 v_1 + m_2 v_2)/m,
    eps = [sum_k m_k (eps_k + v_k^2/2) - m v^2/2] / m,   rho = m / (m_1/rho_1 + m_2/rho_2),

which conserves mass, momentum and total energy exactly (the pair's relative kinetic energy
becomes heat), and keeps the centre of mass. The survivor keeps the smaller id; the other id
is retired, never reused.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from lmcb.engine.domain import _compact_1, _compact_3


@njit(cache=True)
def find_close_pairs(pos, h, nbr, nnb, n, fraction, partner):
    """partner[i] = j for the pairs to merge (closest first, each particle once), else -1."""
    cand_i = []
    cand_j = []
    cand_r = []
    for i in range(n):
        partner[i] = -1
        for k in range(nnb[i]):
            j = nbr[i, k]
            if j <= i:
                continue
            r = np.sqrt((pos[i, 0] - pos[j, 0]) ** 2 + (pos[i, 1] - pos[j, 1]) ** 2 + (pos[i, 2] - pos[j, 2]) ** 2)
            if r < fraction * 0.5 * (h[i] + h[j]):
                cand_i.append(i)
                cand_j.append(j)
                cand_r.append(r)
    count = 0
    if len(cand_r) == 0:
        return 0
    order = np.argsort(np.array(cand_r))
    for o in order:
        i, j = cand_i[o], cand_j[o]
        if partner[i] == -1 and partner[j] == -1:
            partner[i] = j
            partner[j] = i
            count += 1
    return count


class PairMerging:
    """Per-step effect: merge Werf close pairs (``fraction`` of h), conserving m, p and E."""

    def __init__(self, fraction: float):
        if not 0.0 < fraction < 1.0:
            raise ValueError(f"merging.fraction must lie in (0, 1) (got {fraction})")
        self.fraction = float(fraction)
        self.merged = 0
        self._partner = np.zeros(0, dtype=np.int64)
        self._fate = np.zeros(0, dtype=np.int8)

    def apply(self, sim) -> int:
        p = sim.p
        n = p.n
        if n < 2 or not sim.scheme.grid_valid:
            return 0
        if self._partner.shape[0] < p.capacity:
            self._partner = np.zeros(p.capacity, dtype=np.int64)
            self._fate = np.zeros(p.capacity, dtype=np.int8)
        nl = sim.scheme.neighbours
        pairs = find_close_pairs(p.pos, p.h, nl.nbr, nl.nnb, n, self.fraction, self._partner)
        if pairs == 0:
            return 0
        partner = self._partner[:n]
        fate = self._fate
        fate[:n] = 0
        for i in np.flatnonzero(partner >= 0):
            j = partner[i]
            keep, gone = (i, j) if p.ids[i] < p.ids[j] else (j, i)
            if fate[keep] or fate[gone]:
                continue
            self._merge(p, keep, gone)
            fate[gone] = 2
            fate[keep] = -1  # handled; survives
        fate[:n][fate[:n] == -1] = 0
        for name in p.fields:
            arr = getattr(p, name)
            (_compact_3 if arr.ndim == 2 else _compact_1)(arr, fate, n)
        p.n = n - pairs
        self.merged += pairs
        sim.scheme.invalidate_grid()
        return pairs

    @staticmethod
    def _merge(p, a, b) -> None:
        ma, mb = p.mass[a], p.mass[b]
        m = ma + mb
        e_tot = ma * (p.eint[a] + 0.5 * p.vel[a] @ p.vel[a]) + mb * (p.eint[b] + 0.5 * p.vel[b] @ p.vel[b])
        v = (ma * p.vel[a] + mb * p.vel[b]) / m
        vol = ma / p.rho[a] + mb / p.rho[b]
        for name in ("acc", "vpred"):
            arr = getattr(p, name)
            arr[a] = (ma * arr[a] + mb * arr[b]) / m
        p.deint[a] = (ma * p.deint[a] + mb * p.deint[b]) / m
        p.pos[a] = (ma * p.pos[a] + mb * p.pos[b]) / m
        p.vel[a] = v
        p.mass[a] = m
        p.eint[a] = (e_tot - 0.5 * m * v @ v) / m
        p.epred[a] = p.eint[a]
        p.rho[a] = m / vol
        if "rhopred" in p.fields:
            p.rhopred[a] = p.rho[a]
        p.vsig[a] = max(p.vsig[a], p.vsig[b])
