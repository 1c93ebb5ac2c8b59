"""The domain boundary of the binary scene and the run's mass accounting (SPEC §1, §10).

A particle with |r| < R_in is accreted by the primary; with |r| > R_out it is lost
(outflow); closer than R_in to the secondary it is also lost (SPEC [decision]). Removed
particles leave the arrays (a stable, in-place compaction: the survivors keep their order),
and their count, mass, momentum and energy go into ``Accounting``.

Invariant at every step (tests/test_domain.py):
    initial + injected = in domain + accreted + lost,   for counts and for mass.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import njit

from lmcb.engine.physics.external import roche_potential


@njit(cache=True, inline="always")
def _fate(pos, i, r_in, r_out, separation):
    """0 stays, 1 accreted (|r| < r_in), 2 lost (|r| > r_out or within r_in of the secondary)."""
    x, y, z = pos[i, 0], pos[i, 1], pos[i, 2]
    r2 = x * x + y * y + z * z
    s2 = (x - separation) ** 2 + y * y + z * z
    if r2 < r_in * r_in:
        return 1
    if r2 > r_out * r_out or s2 < r_in * r_in:
        return 2
    return 0


@njit(cache=True)
def classify(pos, n, r_in, r_out, separation, fate):
    """fate[i] = 0 stays, 1 accreted (|r| < r_in), 2 lost (|r| > r_out or near the secondary)."""
    removed = 0
    for i in range(n):
        fate[i] = _fate(pos, i, r_in, r_out, separation)
        if fate[i] != 0:
            removed += 1
    return removed


@njit(cache=True)
def classify_rows(pos, n, rows, r_in, r_out, separation, fate):
    """``classify`` for the particles ``rows`` only, fate 0 for every other of the first n; fate
    is written only when one of them crossed (a block-step tick calls this: no O(n) pass then)."""
    removed = 0
    for a in range(rows.shape[0]):
        if _fate(pos, rows[a], r_in, r_out, separation) != 0:
            removed += 1
    if removed:
        fate[:n] = 0
        for a in range(rows.shape[0]):
            fate[rows[a]] = _fate(pos, rows[a], r_in, r_out, separation)
    return removed


@njit(cache=True)
def _compact_1(arr, fate, n):
    k = 0
    for i in range(n):
        if fate[i] == 0:
            arr[k] = arr[i]
            k += 1


@njit(cache=True)
def _compact_3(arr, fate, n):
    """Stable in-place compaction of the rows of a 2D array (any number of columns)."""
    k = 0
    for i in range(n):
        if fate[i] == 0:
            for c in range(arr.shape[1]):
                arr[k, c] = arr[i, c]
            k += 1


@dataclass
class Tally:
    """Count, mass, momentum and energy (thermal + kinetic + Roche potential) of particles."""

    count: int = 0
    mass: float = 0.0
    momentum: np.ndarray = field(default_factory=lambda: np.zeros(3))
    energy: float = 0.0

    def add(self, mass, vel, eint, phi) -> None:
        self.count += int(mass.shape[0])
        self.mass += float(mass.sum())
        self.momentum = self.momentum + (mass[:, None] * vel).sum(axis=0)
        self.energy += float(np.sum(mass * (eint + 0.5 * np.einsum("ij,ij->i", vel, vel) + phi)))

    def as_dict(self) -> dict:
        return {"count": self.count, "mass": self.mass, "momentum": self.momentum.tolist(), "energy": self.energy}

    @classmethod
    def from_dict(cls, d: dict) -> "Tally":
        return cls(int(d["count"]), float(d["mass"]), np.asarray(d["momentum"], float), float(d["energy"]))


@dataclass
class Accounting:
    """What entered and left the domain since the start of the run."""

    initial: Tally = field(default_factory=Tally)
    injected: Tally = field(default_factory=Tally)
    accreted: Tally = field(default_factory=Tally)
    lost: Tally = field(default_factory=Tally)

    def as_dict(self) -> dict:
        return {k: getattr(self, k).as_dict() for k in ("initial", "injected", "accreted", "lost")}

    @classmethod
    def from_dict(cls, d: dict) -> "Accounting":
        return cls(**{k: Tally.from_dict(v) for k, v in d.items()})


class ShellBoundary:
    """Removal at R_in (accreted), R_out and near the secondary (lost), with accounting.

    Parameters
    ----------
    r_in, r_out : float
        Inner (accretion) and outer (outflow) radii about the primary.
    binary : lmcb.engine.binary.Binary
        For the secondary's position and the Roche potential of removed particles.
    accounting : Accounting
    """

    def __init__(self, r_in, r_out, binary, accounting):
        if not 0.0 < r_in < r_out:
            raise ValueError(f"domain: need 0 < r_in < r_out (got r_in={r_in}, r_out={r_out})")
        self.r_in, self.r_out = float(r_in), float(r_out)
        self.binary = binary
        self.accounting = accounting
        self._fate = np.zeros(0, dtype=np.int8)

    def apply(self, sim) -> int:
        """Remove the particles that crossed a boundary; returns how many."""
        fate = self._fates(sim.p)
        removed = classify(sim.p.pos, sim.p.n, self.r_in, self.r_out, self.binary.separation, fate)
        self._remove(sim, fate, removed)
        return removed

    def remove_rows(self, sim, rows):
        """Block steps, at a tick: remove those of ``rows`` (particles whose step has just ended,
        so their state is synchronised and books as at a step's end) that crossed a boundary.
        Returns the fate of each of the first n before the compaction, or None if none crossed."""
        fate = self._fates(sim.p)
        n = sim.p.n
        removed = classify_rows(sim.p.pos, n, rows, self.r_in, self.r_out, self.binary.separation, fate)
        if removed == 0:
            return None
        self._remove(sim, fate, removed, exact_rows=rows)
        return fate[:n].copy()

    def books(self) -> dict:
        """The accounting's state, for a rejected block cycle to restore (``restore_books``)."""
        return self.accounting.as_dict()

    def restore_books(self, state: dict) -> None:
        for key, tally in Accounting.from_dict(state).__dict__.items():
            setattr(self.accounting, key, tally)

    def _fates(self, p):
        if self._fate.shape[0] < p.capacity:
            self._fate = np.zeros(p.capacity, dtype=np.int8)
        return self._fate

    def _remove(self, sim, fate, removed, exact_rows=None):
        """Book (``Accounting``) and compact away the particles with fate != 0 of the first n."""
        if removed == 0:
            return
        p = sim.p
        n = p.n
        b = self.binary
        for code, tally in ((1, self.accounting.accreted), (2, self.accounting.lost)):
            sel = np.flatnonzero(fate[:n] == code)
            if sel.size:
                phi = np.array([roche_potential(*p.pos[i], b.m1, b.m2, b.separation, b.omega) for i in sel])
                tally.add(p.mass[sel], p.vel[sel], p.eint[sel], phi)
        for name in p.fields:
            arr = getattr(p, name)
            (_compact_3 if arr.ndim == 2 else _compact_1)(arr, fate, n)
        p.n = n - removed
        sim.scheme.particles_removed(fate, n, exact_rows)
