"""The scheme: which effects a scene turns on, and the specialised step built from them.

``Physics`` is the engine-side description of a scene's physics (plain values, validated);
``Scheme`` turns it into the compile-time constants of one ``engine.step_loops`` variant,
owns the neighbour list and evaluates the derivatives. Nothing here runs per pair: the
loops are in the generated variant; this file only decides and orchestrates.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from engine import step_loops
from engine.eos import ideal_gas
from engine.kernels import get_kernel
from engine.neighbours import NeighbourList
from engine.physics.external import roche_acceleration
from engine.variants import load_variant

DENSITY_MODES = ("summation", "continuity")
DISSIPATIONS = {"none": step_loops.NONE, "av": step_loops.AV}
ADAPTIVE_MODES = ("constant",)


@dataclass(frozen=True)
class Physics:
    """The physics of one scene, as the engine needs it (SPEC §3-4).

    Attributes
    ----------
    dim : int
        1, 2 or 3.
    kernel : str
        A name of ``engine.kernels.KERNELS``.
    adaptive : str
        ``constant`` (h fixed per particle).
    density : str
        ``summation`` (A.8) or ``continuity`` (A.9); None picks the kernel's default
        (continuity for Werf, summation otherwise, SPEC §3).
    dissipation : str
        ``av`` (B.2-B.4) or ``none``.
    gamma, mu : float
        Adiabatic index and mean molecular weight of the EoS (B.1).
    alpha, beta, xi_frac : float
        AV coefficients alpha_*, beta_* and xi^2/h^2 (paper: 1, 2, 0.01).
    q_min : float
        Floor of r/h in W and grad W for kernels without a finite self term (Werf, SPEC §2).
    c_cfl, c_force : float
        Courant and force time-step factors.
    periodic : bool
        Periodic box ``[box_lo, box_hi)`` in the used dimensions.
    curl : bool
        Compute curl v (diagnostic; Balsara's switch needs it).
    count_effects : bool
        Compile instrumentation counters into the pair loops (tests only).
    binary : (m1, m2, separation) or None
        External field of the binary in its co-rotating frame (SPEC §1), or none.
    """

    dim: int = 3
    kernel: str = "cubic"
    adaptive: str = "constant"
    density: str | None = None
    dissipation: str = "av"
    gamma: float = 5.0 / 3.0
    mu: float = 1.0
    alpha: float = 1.0
    beta: float = 2.0
    xi_frac: float = 0.01
    q_min: float = 1e-3
    c_cfl: float = 0.3
    c_force: float = 0.25
    periodic: bool = False
    box_lo: tuple = (0.0, 0.0, 0.0)
    box_hi: tuple = (1.0, 1.0, 1.0)
    curl: bool = False
    count_effects: bool = False
    binary: tuple | None = None

    def __post_init__(self):
        kernel = get_kernel(self.kernel)
        _require(self.dim in (1, 2, 3), "dim", self.dim, "1, 2 or 3")
        _require(self.adaptive in ADAPTIVE_MODES, "adaptive", self.adaptive, ", ".join(ADAPTIVE_MODES))
        if self.density is None:
            object.__setattr__(self, "density", "summation" if kernel.finite_self_term else "continuity")
        _require(self.density in DENSITY_MODES, "density", self.density, ", ".join(DENSITY_MODES))
        if self.density == "summation" and not kernel.finite_self_term:
            raise ValueError(
                f"density: summation is not available for kernel {self.kernel!r} (no finite self "
                "term, SPEC §2); allowed: continuity")
        _require(self.dissipation in DISSIPATIONS, "dissipation", self.dissipation, ", ".join(DISSIPATIONS))
        _require(self.gamma > 1.0, "gamma", self.gamma, "> 1")
        _require(self.mu > 0.0, "mu", self.mu, "> 0")
        for name in ("alpha", "beta", "xi_frac"):
            _require(getattr(self, name) >= 0.0, name, getattr(self, name), ">= 0")
        _require(0.0 < self.c_cfl <= 1.0, "c_cfl", self.c_cfl, "in (0, 1]")
        _require(0.0 < self.c_force <= 1.0, "c_force", self.c_force, "in (0, 1]")
        _require(0.0 <= self.q_min < 0.5, "q_min", self.q_min, "in [0, 0.5)")

    @property
    def kernel_obj(self):
        return get_kernel(self.kernel)

    @property
    def continuity(self) -> bool:
        return self.density == "continuity"

    def variant_constants(self) -> dict:
        """Compile-time constants of the step variant for this physics."""
        kernel = self.kernel_obj
        f_name, df_name = kernel.profiles[self.dim]
        return {
            "kernel_f": ("import", "engine.kernels", f_name),
            "kernel_df": ("import", "engine.kernels", df_name),
            "DIM": int(self.dim),
            "KERNEL_NORM": float(kernel.norm(self.dim)),
            "SELF_TERM": bool(kernel.finite_self_term),
            "PERIODIC": bool(self.periodic),
            "CONSTANT_H": self.adaptive == "constant",
            "CONTINUITY": self.continuity,
            "DISSIPATION": DISSIPATIONS[self.dissipation],
            "CURL": bool(self.curl),
            "COUNT_EFFECTS": bool(self.count_effects),
        }

    def as_dict(self) -> dict:
        return asdict(self)

    def effects(self) -> frozenset:
        """Names of the optional effects that are on (they decide which arrays exist)."""
        on = set()
        if self.continuity:
            on.add("continuity")
        if self.curl:
            on.add("curl")
        if self.binary is not None:
            on.add("roche")
        return frozenset(on)

    @property
    def binary_obj(self):
        from engine.binary import Binary

        return None if self.binary is None else Binary(*self.binary)


def _require(ok, key, value, allowed):
    if not ok:
        raise ValueError(f"{key}: invalid value {value!r}; allowed: {allowed}")


@dataclass
class Scheme:
    """Evaluates the derivatives of a particle set with the step variant of ``physics``."""

    physics: Physics
    capacity: int = 1024
    loops: object = field(init=False)
    neighbours: NeighbourList = field(init=False)

    def __post_init__(self):
        ph = self.physics
        self.loops = load_variant("engine.step_loops", ph.variant_constants())
        self.neighbours = NeighbourList(ph.dim, ph.kernel_obj.support, self.capacity, ph.periodic,
                                        np.array(ph.box_lo, float), np.array(ph.box_hi, float))
        self.box = np.zeros(3)
        if ph.periodic:
            self.box[: ph.dim] = np.subtract(ph.box_hi, ph.box_lo)[: ph.dim]
        self.box_lo = np.zeros(3)
        self.box_lo[: ph.dim] = np.asarray(ph.box_lo, float)[: ph.dim]
        self.qmin = 0.0 if ph.kernel_obj.finite_self_term else ph.q_min
        self.binary = ph.binary_obj
        self.grid_valid = False
        # Instrumentation exists only in builds that count effects (tests).
        self.counters = np.zeros((self.capacity if ph.count_effects else 0, 4), dtype=np.int64)

    def derivatives(self, p) -> None:
        """Sort, find neighbours, then density (summation runs), EoS and forces.

        Uses the predicted velocity, energy and (continuity runs) density of ``p``; writes
        ``acc``, ``deint``, ``drho``, ``divv``, ``curlv``, ``vsig``, ``nnb``, ``pres``, ``cs``.
        """
        ph = self.physics
        n = p.n
        if n == 0:
            self.grid_valid = False
            return
        order = self.neighbours.sort_order(p.pos, p.h, n)
        p.permute(order)
        nbr, nnb = self.neighbours.search(p.pos, p.h, n)
        p.nnb[:n] = nnb[:n]
        missing = self.physics.effects() - p.effects
        if missing:
            raise ValueError(f"particle arrays lack the fields of effect(s) {sorted(missing)}")
        if self.physics.count_effects and self.counters.shape[0] < n:
            self.counters = np.zeros((p.capacity, 4), dtype=np.int64)
        rho = p.rhopred if ph.continuity else p.rho
        if not ph.continuity:
            self.loops.density_summation(p.pos, p.mass, p.h, nbr, nnb, n, self.box, self.qmin, p.rho)
        ideal_gas(rho, p.epred, n, ph.gamma, ph.mu, p.pres, p.cs)
        self.loops.forces(p.pos, p.vpred, p.mass, p.h, rho, p.pres, p.cs, p.prho2, nbr, nnb, n, self.box, self.qmin,
                          ph.alpha, ph.beta, ph.xi_frac, p.acc, p.deint, p.drho, p.divv, p.curlv, p.vsig,
                          p.hdt, self.counters)
        if self.binary is not None:
            b = self.binary
            roche_acceleration(p.pos, n, b.m1, b.m2, b.separation, b.omega, p.acc)
        self.grid_valid = True

    def invalidate_grid(self) -> None:
        """The particle arrays changed (removal, injection): the neighbour grid no longer applies."""
        self.grid_valid = False
