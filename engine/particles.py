"""Particle state as a struct of arrays with spare capacity (SPEC §3, §10).

All arrays have the same leading capacity; the first ``n`` rows are live. Vectors are
stored N x 3 whatever the scene's dimension (unused components stay zero), so one compiled
loop serves 1D, 2D and 3D. Values are dimensionless (``lmcb.engine.units``).
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from lmcb.engine.jitopts import PRANGE
from lmcb.engine.physics import terms

#: name -> (dtype, components, meaning [units]); every per-particle array the engine keeps.
FIELDS = {
    "ids": (np.int64, 1, "unique particle id, never reused"),
    "pos": (np.float64, 3, "position r [r0]"),
    "vel": (np.float64, 3, "velocity v; during a step the half-step velocity [v0]"),
    "vpred": (np.float64, 3, "predicted full-step velocity used by the force evaluation [v0]"),
    "mass": (np.float64, 1, "particle mass m [M0]"),
    "h": (np.float64, 1, "smoothing length h [r0]"),
    "rho": (np.float64, 1, "mass density rho [rho0]"),
    "rhopred": (np.float64, 1, "predicted density (continuity-density runs only) [rho0]"),
    "eint": (np.float64, 1, "specific thermal energy eps; during a step the half-step value [eps0]"),
    "epred": (np.float64, 1, "predicted specific thermal energy [eps0]"),
    "pres": (np.float64, 1, "pressure p [p0]"),
    "cs": (np.float64, 1, "sound speed c_s [v0]"),
    "prho2": (np.float64, 1, "p / rho^2, the pair loops' pressure factor [p0 / rho0^2]"),
    "acc": (np.float64, 3, "acceleration dv/dt [v0/t0]"),
    "deint": (np.float64, 1, "d eps/dt [eps0/t0]"),
    "drho": (np.float64, 1, "d rho/dt from continuity (A.9; continuity-density runs only) [rho0/t0]"),
    "divv": (np.float64, 1, "velocity divergence [1/t0]"),
    "curlv": (np.float64, 3, "velocity curl (runs that need it only) [1/t0]"),
    "vsig": (np.float64, 1, "largest signal speed over the neighbours [v0]"),
    "hdt": (np.float64, 1, "length of the time-step limits: h, or a closer neighbour's distance for Werf [r0]"),
    "nnb": (np.int32, 1, "neighbour count within the kernel support"),
    "xsph_dv": (np.float64, 3, "XSPH velocity correction (xsph only) [v0]"),
    "rhoscratch": (np.float64, 1, "new densities of a Shepard summation (shepard only) [rho0]"),
    "shep": (np.float64, 1, "Shepard sum S_i = sum_j (m_j/rho_j) W_ij, own term included (A.37; refine_sums only)"),
    "tau": (np.float64, 6, "viscous stress tau / rho^2 as xx, yy, zz, xy, xz, yz (viscosity only) [p0/rho0^2]"),
    "nu": (np.float64, 1, "largest kinematic viscosity max(nu_s, nu_b) (viscosity only) [r0 v0]"),
    "vrate": (np.float64, 1, "viscous rate of the time step, 4 sum_j (c nu)_ij a_ij^2 (viscosity only) [1/t0]"),
    "nu_s": (np.float64, 1, "shear kinematic viscosity nu_i (viscosity only) [r0 v0]"),
    "nu_b": (np.float64, 1, "bulk kinematic viscosity (viscosity only) [r0 v0]"),
    "mixlen": (np.float64, 1, "mixing length l_i of D.11 (turbulent viscosity only) [r0]"),
    "aux": (np.float64, 6, "|grad rho|, |grad p|, curl v of the mixing length (turbulent viscosity only)"),
    "vheat": (np.float64, 1, "viscous heating rate per unit mass (viscosity only) [eps0/t0]"),
    "kappa": (np.float64, 1, "thermal diffusivity kappa_i of the conduction (conduction only) [r0 v0]"),
    "fgradh": (np.float64, 1, "grad-h factor f_i = 1/Omega_i of C.11-C.12 (grad-h ASPH only)"),
    "tick_start": (np.int64, 1, "tick at which the particle's current step began (block steps only)"),
    "tick_end": (np.int64, 1, "tick at which the particle's current step ends (block steps only)"),
    "level": (np.int64, 1, "the particle's step is 2^level ticks (block steps only)"),
}
#: Fields that exist only when an effect needs them: field -> the effect's name. An effect
#: that is off leaves them as empty placeholders (the compiled loops never touch them).
OPTIONAL_FIELDS = {"rhopred": "continuity", "drho": "continuity", "curlv": "curl", "xsph_dv": "xsph", "rhoscratch": "shepard", "shep": "refine_sums", "tau": "viscosity", "nu": "viscosity", "vrate": "viscosity",
                   "vheat": "viscosity", "nu_s": "viscosity", "nu_b": "viscosity", "mixlen": "turbulent",
                   "aux": "turbulent", "kappa": "conduction", "fgradh": "grad_h", "tick_start": "block_steps",
                   "tick_end": "block_steps", "level": "block_steps"}
# The dissipations' own arrays (lmcb.engine.physics.terms), each present when it is the scene's.
for _name, (*_spec, _term) in terms.particle_fields().items():
    FIELDS[_name] = tuple(_spec)
    OPTIONAL_FIELDS[_name] = _term
#: Initial value of a new particle's row, for the fields that do not start at 0.
INITIAL_VALUES = {name: value for t in terms.DISSIPATIONS.values() for name, value in t.initial.items()}
# A newborn's S_i until its first evaluation, which a neighbour's may precede under block steps.
INITIAL_VALUES["shep"] = 1.0
#: Fields every force evaluation of the global step recomputes after the sort, before any use:
#: permuted only under block steps, where a particle not evaluated at a tick keeps its own.
DERIVED_FIELDS = frozenset({"shep", "tau", "nu", "vrate", "vheat", "nu_s", "nu_b", "mixlen", "aux", "kappa", "fgradh"})


class Particles:
    """Live particle arrays ``self.<field>[:n]`` with room for ``capacity`` particles.

    Parameters
    ----------
    capacity : int
        Rows to allocate (grown by doubling when particles are added beyond it).
    effects : iterable of str
        Effects that are on (``continuity``, ``curl``, ...); the optional fields of the
        others are zero-length placeholders, so an effect that is off allocates nothing.
    """

    def __init__(self, capacity: int, effects=("continuity", "curl")):
        self.n = 0
        self.capacity = 0
        self.next_id = 0
        self.effects = frozenset(effects)
        self.fields = [name for name in FIELDS
                       if name not in OPTIONAL_FIELDS or OPTIONAL_FIELDS[name] in self.effects]
        self._grow(max(int(capacity), 1))

    def _grow(self, capacity: int) -> None:
        for name, (dtype, comps, _) in FIELDS.items():
            rows = capacity if name in self.fields else 0
            shape = (rows,) if comps == 1 else (rows, comps)
            new = np.zeros(shape, dtype=dtype)
            old = getattr(self, name, None)
            if old is not None and rows:
                new[: self.n] = old[: self.n]
            setattr(self, name, new)
        # Scratch rows for permutations: kept, so the step loop allocates nothing.
        self._scratch1 = np.empty(capacity)
        self._scratch3 = np.empty((capacity, 3))
        self._scratch_i = np.empty(capacity, dtype=np.int64)
        self.capacity = capacity

    def add(self, pos, vel, mass, h, rho, eint) -> np.ndarray:
        """Append particles (arrays of equal length); returns their new ids."""
        pos = np.atleast_2d(np.asarray(pos, dtype=float))
        k = pos.shape[0]
        if self.n + k > self.capacity:
            self._grow(max(2 * self.capacity, self.n + k))
        s = slice(self.n, self.n + k)
        self.pos[s] = 0.0
        self.pos[s, : pos.shape[1]] = pos
        vel = np.atleast_2d(np.asarray(vel, dtype=float))
        self.vel[s] = 0.0
        self.vel[s, : vel.shape[1]] = vel
        self.vpred[s] = self.vel[s]
        self.mass[s] = mass
        self.h[s] = h
        self.rho[s] = rho
        if "rhopred" in self.fields:
            self.rhopred[s] = self.rho[s]
        for name, value in INITIAL_VALUES.items():
            if name in self.fields:
                getattr(self, name)[s] = value
        self.eint[s] = eint
        self.epred[s] = self.eint[s]
        ids = np.arange(self.next_id, self.next_id + k, dtype=np.int64)
        self.ids[s] = ids
        self.next_id += k
        self.n += k
        return ids

    def live(self, name: str) -> np.ndarray:
        """The live rows of one field (a view)."""
        return getattr(self, name)[: self.n]

    def permute(self, order: np.ndarray) -> None:
        """Reorder the live particles: new row k holds old row ``order[k]``.

        Skipped when ``order`` is the identity, as it is whenever no particle changed cell
        since the last sort (every step of a slowly moving set, and every step of a tiny one).
        """
        if _is_identity(order):
            return
        scratch1, scratch3, scratch_i = self._scratch1, self._scratch3, self._scratch_i
        keep_derived = "block_steps" in self.effects
        for name in self.fields:
            if name in DERIVED_FIELDS and not keep_derived:
                continue
            dtype, comps, _ = FIELDS[name]
            arr = getattr(self, name)
            if comps not in (1, 3):
                arr[: order.shape[0]] = arr[order]  # the stress (6 components): rare enough to allocate
            elif comps == 3:
                _gather3(arr, order, scratch3)
            elif dtype == np.float64:
                _gather1(arr, order, scratch1)
            else:
                _gather_int(arr, order, scratch_i)

    def state_arrays(self) -> dict:
        """Copies of the live arrays that define the state (for checkpoints and tests)."""
        return {name: getattr(self, name)[: self.n].copy() for name in self.fields}


@njit(cache=True)
def _is_identity(order):
    for k in range(order.shape[0]):
        if order[k] != k:
            return False
    return True


@njit(cache=True, **PRANGE)
def _gather1(arr, order, scratch):
    n = order.shape[0]
    for k in prange(n):
        scratch[k] = arr[order[k]]
    for k in prange(n):
        arr[k] = scratch[k]


@njit(cache=True, **PRANGE)
def _gather3(arr, order, scratch):
    n = order.shape[0]
    for k in prange(n):
        j = order[k]
        scratch[k, 0] = arr[j, 0]
        scratch[k, 1] = arr[j, 1]
        scratch[k, 2] = arr[j, 2]
    for k in prange(n):
        arr[k, 0] = scratch[k, 0]
        arr[k, 1] = scratch[k, 1]
        arr[k, 2] = scratch[k, 2]


@njit(cache=True, **PRANGE)
def _gather_int(arr, order, scratch):
    n = order.shape[0]
    for k in prange(n):
        scratch[k] = arr[order[k]]
    for k in prange(n):
        arr[k] = scratch[k]
