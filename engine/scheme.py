"""The scheme: which effects a scene turns on, and the specialised step built from them.

``Physics`` is the engine-side description of a scene's physics (plain values, validated);
``Scheme`` turns it into the compile-time constants of one ``lmcb.engine.step_loops`` variant,
owns the neighbour list and evaluates the derivatives. Nothing here runs per pair: the
loops are in the generated variant; this file only decides and orchestrates.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from lmcb.engine import step_loops
from lmcb.engine.eos import ideal_gas, pressure_factor
from lmcb.engine.physics.conduction import d29_factor, viscous_diffusivity
from lmcb.engine.physics.eos_damping import damped_pressure
from lmcb.engine import neighbours as neighbours_default
from lmcb.engine.physics.smoothing import asph_eta, asph_smoothing_length, gradh_newton_step
from lmcb.engine.physics.switches import balsara_switch, mm_alpha_rate
from lmcb.engine.kernels import get_kernel
from lmcb.engine.neighbours import DEFAULT_SKIN, NeighbourList
from lmcb.engine.physics.external import point_mass_acceleration, roche_acceleration
from lmcb.engine.variants import load_variant

DENSITY_MODES = ("summation", "continuity", "shepard")
DISSIPATIONS = {"none": step_loops.NONE, "av": step_loops.AV, "av_balsara": step_loops.AV_BALSARA,
                "av_mm": step_loops.AV_MM, "monaghan97": step_loops.MONAGHAN97,
                "eos_damping": step_loops.EOS_DAMPING}
CONDUCTION_MODELS = ("none", "constant", "viscous")
ADAPTIVE_MODES = ("constant", "asph")
XSPH_WEIGHTS = ("shepard", "a19")
STEP_LENGTHS = ("own", "pair")
XSPH_CONTINUITY = ("drift", "velocity")
#: How the force loop visits a pair: once, both particles getting their share (``step_loops.forces_once``,
#: where the physics allows it: ``Physics.pair_once``), from each side (``step_loops.forces``), or
#: ``auto``: once where that is faster, for a kernel whose profile calls exp (``Kernel.transcendental``;
#: measured by benchmarks/bench_pair_once.py: the gather loop of a polynomial kernel vectorises).
PAIR_LOOPS = ("auto", "once", "gather")
#: ASPH's kernel symmetrisation for variable h: C.7 (mean h, the default) or C.8 (mean kernel).
SYMMETRISATIONS = {"h_mean": step_loops.H_MEAN, "kernel_mean": step_loops.KERNEL_MEAN}
#: Iterations of the grad-h h-rho solve before it gives up (Newton converges in 2-4 from the last h).
GRADH_MAX_ITERATIONS = 50
MAX_BLOCK_LEVELS = 12  # a cycle of 4096 smallest steps: beyond that the smallest step is a global one's noise


#: The physics block steps (time.block_levels > 0) can run: every other value keeps per-particle
#: state that the block scheme does not advance yet.
BLOCK_STEP_OPTIONS = {"dissipation": ("none", "av", "av_balsara"), "viscosity": ("none",), "conduction": ("none",)}


def block_steps_allowed(dissipation: str, viscosity: str = "none", conduction: str = "none") -> bool:
    """Whether a scene with these options can run with block steps (``BLOCK_STEP_OPTIONS``)."""
    values = {"dissipation": dissipation, "viscosity": viscosity, "conduction": conduction}
    return all(values[k] in allowed for k, allowed in BLOCK_STEP_OPTIONS.items())


@dataclass(frozen=True)
class Physics:
    """The physics of one scene, as the engine needs it (SPEC §3-4).

    Attributes
    ----------
    dim : int
        1, 2 or 3.
    kernel : str
        A name of ``lmcb.engine.kernels.KERNELS``.
    adaptive : str
        ``constant`` (h fixed per particle).
    density : str
        ``summation`` (A.8) or ``continuity`` (A.9); None picks the kernel's default
        (continuity for Werf, summation otherwise, SPEC §3).
    dissipation : str
        A key of ``DISSIPATIONS``: ``av`` (B.2-B.4), ``av_balsara``, ``av_mm``, ``monaghan97``
        (B.14-B.16), ``eos_damping`` (B.41-B.42) or ``none``.
    m97_k, m97_beta : float
        K of Monaghan's signal-velocity viscosity (B.14; paper K ~ 1, docs/physics.md) and the
        factor b of w_ij in its signal velocity c_i + c_j - b w_ij (B.16: 1).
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
    refine : bool
        The paper's refinements, A.37 + A.39 (SPEC §5).
    xsph, xsph_eps : bool, float
        XSPH position correction A.18-A.19 with epsilon_x.
    xsph_weights : str
        ``shepard``: A.19's weights divided by their sum with the particle's own (bounded); ``a19``: as written.
    xsph_continuity : str
        ``drift``: with continuity, A.9 uses the velocity that moves the particles, v + eps_x dv_xsph;
        ``velocity``: A.9 with v as written.
    mm_alpha0, mm_alpha_max, mm_c : float
        Morris-Monaghan alpha0, alpha_max and decay constant C (B.7-B.9: 0.1, 1, 0.2).
    eos_k, eos_r : float
        K and R of the damped EoS (B.41: K = 2e3 paper §3.1; R = 1e3 SPEC [decision]).
    asph_n_p, asph_h_max : float
        ASPH neighbour target N_p and cap h_max (C.5: 40, 0.1).
    asph_symmetrisation : str
        ``h_mean`` (C.6-C.7, W(r_ij, (h_i + h_j)/2), the default) or ``kernel_mean`` (C.8,
        (W(r_ij, h_i) + W(r_ij, h_j))/2); ASPH only.
    asph_grad_h, asph_tol : bool, float
        The conservative grad-h form (C.11-C.13): h_i and rho_i solved together,
        h_i = eta (m_i / rho_i)^(1/d) (C.5's relation) with rho_i = sum_j m_j W(r_ij, h_i), to a
        relative residual below ``asph_tol``; ASPH with summation density only.
    viscosity, nu_shear, nu_bulk, c_visc : str, float
        ``none``, ``constant`` (constant kinematic shear and bulk viscosities, the verification
        mode of SPEC §6) or ``turbulent`` (D.13 with the mixing length D.11); the factor of the
        viscous time-step limit C_v h^2 / nu.
    ns_m_shear, ns_m_bulk, ns_bracket_per_m, mixing_length_max : float
        D.13's M factors of the shear and bulk parts, the dimensionless bracket
        N_A rho0 s r0 / mu per unit M (from the scene's units), and the cap L of the mixing length.
    conduction, kappa, c_cond : str, float, float
        Thermal conduction (D.29-D.31, SPEC §6, off by default): ``none``, ``constant`` (diffusivity
        ``kappa`` [r0 v0], the verification mode) or ``viscous`` (kappa_i = 3 (gamma - 1) nu_i, D.29 with
        the shear viscosity of the step); the factor of the time-step limit C_cond h^2 / kappa.
    point_mass : float or None
        Mass of a central point mass at the origin, inertial frame (the Keplerian ring).
    skin : float
        Verlet skin of the neighbour list in units of h (``lmcb.engine.neighbours.DEFAULT_SKIN``;
        0 searches afresh every evaluation). A speed setting only: results are bit-identical
        for every value (``lmcb.engine.neighbours``).
    step_length : str
        ``own``: the time-step limits' length is h_i (Werf: a closer neighbour's distance); ``pair``: also
        no longer than the smallest h_ij of i's pairs (variable h).
    block_levels : int
        Individual time steps in a hierarchy of this many halvings below the cycle's step
        (``lmcb.engine.blocksteps``); 0 is the global step.
    pair_loop : str
        ``once`` (each pair of the force loop evaluated once, where ``pair_once`` allows it), ``gather``
        (from both sides) or ``auto`` (``PAIR_LOOPS``). A speed setting: the results agree to round-off
        (a different order of summation); not a scene key, as ``skin`` is not.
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
    dt_min: float = 1e-10
    periodic: bool = False
    box_lo: tuple = (0.0, 0.0, 0.0)
    box_hi: tuple = (1.0, 1.0, 1.0)
    curl: bool = False
    count_effects: bool = False
    binary: tuple | None = None
    refine: bool = False
    xsph: bool = False
    xsph_eps: float = 1.0
    xsph_weights: str = "shepard"
    xsph_continuity: str = "drift"
    mm_alpha0: float = 0.1
    mm_alpha_max: float = 1.0
    mm_c: float = 0.2
    eos_k: float = 2.0e3
    eos_r: float = 1.0e3
    #: Mass of what B.41's n counts, in code mass: 0 for the SPH particle (n = rho/m_i), or
    #: mu / N_A / M0 for the gas's molecules (physics.eos_damping.number_density: molecules).
    eos_count_mass: float = 0.0
    asph_n_p: float = 40.0
    asph_h_max: float = 0.1
    asph_symmetrisation: str = "h_mean"
    asph_grad_h: bool = False
    asph_tol: float = 1e-6
    viscosity: str = "none"
    nu_shear: float = 0.0
    nu_bulk: float = 0.0
    c_visc: float = 0.25
    ns_m_shear: float = 0.0
    ns_m_bulk: float = 0.0
    ns_bracket_per_m: float = 0.0
    mixing_length_max: float = 1.0
    m97_k: float = 1.0
    m97_beta: float = 1.0
    conduction: str = "none"
    kappa: float = 0.0
    c_cond: float = 0.1
    point_mass: float | None = None
    skin: float = DEFAULT_SKIN
    block_levels: int = 0
    step_length: str = "own"
    pair_loop: str = "auto"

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
                "term, SPEC §2); allowed: continuity, shepard")
        if self.adaptive == "asph" and not kernel.adaptive_allowed:
            raise ValueError(f"adaptive: asph is not allowed with kernel {self.kernel!r} (constant h only)")
        if self.dissipation == "av_balsara":
            object.__setattr__(self, "curl", True)  # the switch needs curl v
        _require(self.asph_symmetrisation in SYMMETRISATIONS, "asph.symmetrisation", self.asph_symmetrisation,
                 ", ".join(SYMMETRISATIONS))
        if self.adaptive != "asph":
            _require(self.asph_symmetrisation == "h_mean", "asph.symmetrisation (with adaptive: constant)",
                     self.asph_symmetrisation, "h_mean (one h for all: C.8 is C.7)")
            _require(not self.asph_grad_h, "asph.grad_h (with adaptive: constant)", self.asph_grad_h,
                     "false (a constant h has no grad-h terms)")
        if self.asph_grad_h:
            _require(self.density == "summation", "density (with asph.grad_h)", self.density,
                     "summation (grad-h solves h with rho_i = sum_j m_j W(r_ij, h_i))")
            _require(not self.refine, "refine (with asph.grad_h)", self.refine,
                     "false (A.39's difference form replaces the pressure term that C.11 corrects)")
            _require(self.block_levels == 0, "time.block_levels (with asph.grad_h)", self.block_levels,
                     "0 (the h-rho solve needs every particle at each evaluation)")
            _require(0.0 < self.asph_tol < 0.1, "asph.tol", self.asph_tol, "in (0, 0.1)")
        _require(self.step_length in STEP_LENGTHS, "time.step_length", self.step_length, ", ".join(STEP_LENGTHS))
        _require(self.xsph_weights in XSPH_WEIGHTS, "xsph_weights", self.xsph_weights, ", ".join(XSPH_WEIGHTS))
        _require(self.xsph_continuity in XSPH_CONTINUITY, "xsph_continuity", self.xsph_continuity,
                 ", ".join(XSPH_CONTINUITY))
        _require(self.viscosity in ("none", "constant", "turbulent"), "viscosity", self.viscosity,
                 "none, constant, turbulent")
        if self.viscosity == "turbulent":
            _require(self.ns_bracket_per_m > 0 and self.ns_m_shear + self.ns_m_bulk > 0,
                     "viscosity.m_shear/m_bulk", (self.ns_m_shear, self.ns_m_bulk), "> 0 (and units known)")
        if self.viscosity == "constant":
            _require(self.nu_shear >= 0 and self.nu_bulk >= 0 and self.nu_shear + self.nu_bulk > 0,
                     "viscosity.nu_shear/nu_bulk", (self.nu_shear, self.nu_bulk), ">= 0, not both 0")
        _require(self.conduction in CONDUCTION_MODELS, "conduction", self.conduction, ", ".join(CONDUCTION_MODELS))
        if self.conduction == "constant":
            _require(self.kappa > 0.0, "conduction.kappa", self.kappa, "> 0 with model constant")
        if self.conduction == "viscous":
            _require(self.viscosity != "none", "conduction", self.conduction,
                     "none or constant when viscosity is none (model viscous takes kappa from nu, D.29)")
        _require(0.0 < self.c_cond <= 1.0, "c_cond", self.c_cond, "in (0, 1]")
        _require(self.m97_k > 0.0, "m97_k", self.m97_k, "> 0")
        _require(self.m97_beta >= 0.0, "m97_beta", self.m97_beta, ">= 0")
        if self.binary is not None and self.point_mass is not None:
            raise ValueError("external field: a binary and a point mass cannot both be set")
        _require(self.dissipation in DISSIPATIONS, "dissipation", self.dissipation, ", ".join(DISSIPATIONS))
        _require(self.gamma > 1.0, "gamma", self.gamma, "> 1")
        _require(self.mu > 0.0, "mu", self.mu, "> 0")
        for name in ("alpha", "beta", "xi_frac"):
            _require(getattr(self, name) >= 0.0, name, getattr(self, name), ">= 0")
        _require(0.0 < self.c_cfl <= 1.0, "c_cfl", self.c_cfl, "in (0, 1]")
        _require(0.0 < self.c_force <= 1.0, "c_force", self.c_force, "in (0, 1]")
        _require(0.0 <= self.q_min < 0.5, "q_min", self.q_min, "in [0, 0.5)")
        _require(self.skin >= 0.0, "skin", self.skin, ">= 0")
        _require(self.pair_loop in PAIR_LOOPS, "pair_loop", self.pair_loop, ", ".join(PAIR_LOOPS))
        _require(0 <= self.block_levels <= MAX_BLOCK_LEVELS, "time.block_levels", self.block_levels,
                 f"an integer in [0, {MAX_BLOCK_LEVELS}]")
        if self.block_levels:
            for key, allowed in BLOCK_STEP_OPTIONS.items():
                _require(getattr(self, key) in allowed, f"physics.{key} (with time.block_levels > 0)",
                         getattr(self, key), ", ".join(allowed))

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
            "kernel_f": ("import", "lmcb.engine.kernels", f_name),
            "kernel_df": ("import", "lmcb.engine.kernels", df_name),
            "DIM": int(self.dim),
            "KERNEL_NORM": float(kernel.norm(self.dim)),
            "SELF_TERM": bool(kernel.finite_self_term),
            "PERIODIC": bool(self.periodic),
            "CONSTANT_H": self.adaptive == "constant",
            "CONTINUITY": self.continuity,
            "SHEPARD": self.shepard,
            "DISSIPATION": DISSIPATIONS[self.dissipation],
            "REFINE": bool(self.refine),
            "XSPH": bool(self.xsph),
            "XSPH_SHEPARD": bool(self.xsph) and self.xsph_weights == "shepard",
            "VISCOSITY": self.viscosity != "none",
            "CONDUCTION": self.conduction != "none",
            "CURL": bool(self.curl),
            "COUNT_EFFECTS": bool(self.count_effects),
            "PAIR_KERNEL": SYMMETRISATIONS[self.asph_symmetrisation],
            "GRAD_H": bool(self.asph_grad_h),
            "PAIR_STEP_LENGTH": self.step_length == "pair" and self.adaptive != "constant",
        }

    @property
    def pair_h_max(self) -> bool:
        """Whether pairs are |r_ij| < support max(h_i, h_j) (C.8, grad-h) rather than support h_ij (C.7)."""
        return self.asph_symmetrisation == "kernel_mean" or self.asph_grad_h

    @property
    def pair_once(self) -> bool:
        """Whether the force loop evaluates each pair once (``step_loops.forces_once``): asked for, and no
        effect whose pair terms are not the swap of each other's (grad-h's and C.8's own-h kernels;
        viscosity and conduction, not written in that form; the counters)."""
        wanted = self.pair_loop == "once" or (self.pair_loop == "auto" and self.kernel_obj.transcendental)
        return wanted and not (self.pair_h_max or self.viscosity != "none" or self.conduction != "none"
                               or self.count_effects)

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
        if self.dissipation in ("av_mm", "av_balsara", "eos_damping"):
            on.add(self.dissipation)
        if self.xsph:
            on.add("xsph")
        if self.shepard:
            on.add("shepard")
        if self.viscosity != "none":
            on.add("viscosity")
        if self.viscosity == "turbulent":
            on.add("turbulent")
        if self.conduction != "none":
            on.add("conduction")
        if self.block_levels:
            on.add("block_steps")
        if self.asph_grad_h:
            on.add("grad_h")
        return frozenset(on)

    @property
    def shepard(self) -> bool:
        """Shepard-normalised summation density: the refinements' A.37, or Werf's option."""
        return self.density == "shepard" or (self.refine and self.density == "summation")

    @property
    def binary_obj(self):
        from lmcb.engine.binary import Binary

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
        self.loops = load_variant("lmcb.engine.step_loops", ph.variant_constants())
        # C.7's pair test is this module's own; C.8 and grad-h use the support * max(h_i, h_j) variant.
        self.neighbour_module = (load_variant("lmcb.engine.neighbours", {"PAIR_H_MAX": True}) if ph.pair_h_max
                                 else neighbours_default)
        self.neighbours = self.neighbour_module.NeighbourList(
            ph.dim, ph.kernel_obj.support, self.capacity, ph.periodic, np.array(ph.box_lo, float),
            np.array(ph.box_hi, float), skin=ph.skin)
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
        self._empty = np.zeros(0)
        self._all_rows = np.zeros(0, dtype=np.int64)
        self.rows = self._all_rows  # those of the last evaluation
        # grad-h scratch: d rho/dh and the bracket of each particle's root (reset every evaluation).
        self._drhodh = self._empty
        self._hlo = self._empty
        self._hhi = self._empty
        self._once_buf = np.zeros((step_loops.ONCE_SLICES, 0, step_loops.ONCE_FIELDS))  # forces_once's sums
        self._active = np.zeros(0, dtype=np.int8)  # forces_once: 1 on the rows being evaluated
        self._udrift = np.zeros((0, 3))  # xsph_continuity = drift: v + eps_x dv_xsph, and its divergence
        self._divu = self._empty
        self.gradh_iterations = 0   # h-rho iterations of the last evaluation
        self.gradh_residual = 0.0   # its largest relative residual |h - eta (m/rho)^(1/d)| / h

    def derivatives(self, p, tick: int | None = None) -> int:
        """Neighbours (reused across steps, ``NeighbourList.update``), then density (summation
        runs), EoS and forces; returns the number of particles evaluated.

        Uses the predicted velocity, energy and (continuity runs) density of ``p``; writes
        ``acc``, ``deint``, ``drho``, ``divv``, ``curlv``, ``vsig``, ``nnb``, ``pres``, ``cs``.
        The particles may be reordered (when the memory order has lost its locality).

        With ``tick`` (block steps, ``lmcb.engine.blocksteps``) only the particles whose step ends at
        that tick are evaluated: the pair loops and the external field run over their rows, and
        the others keep what their last evaluation wrote. Everyone's pressure is recomputed from
        the last density and the predicted energy, which is what the evaluated particles' forces
        see of the others.
        """
        ph = self.physics
        n = p.n
        if n == 0:
            self.invalidate_grid()
            return
        if ph.asph_grad_h:
            nbr, nnb = self._solve_h(p)  # h and rho together (C.11-C.12); the density is done
        else:
            if ph.adaptive == "asph":
                # C.5 from the previous density; recomputed every step.
                asph_smoothing_length(p.rho if not ph.continuity else p.rhopred, p.mass, n, ph.dim,
                                      ph.kernel_obj.support, ph.asph_n_p, ph.asph_h_max, p.h)
            # Block steps: only the rows of the particles whose step ends at this tick are read.
            active = None if tick is None else (lambda: np.flatnonzero(p.tick_end[:n] == tick))
            nbr, nnb = self.neighbours.update(p.pos, p.h, n, p.permute, active=active)
        # After the update: it may have reordered the particles.
        if tick is None:
            self.rows = self._every(n)
            p.nnb[:n] = nnb[:n]
        else:
            self.rows = np.flatnonzero(p.tick_end[:n] == tick)
            p.nnb[self.rows] = nnb[self.rows]  # the others keep the count of their last evaluation
        missing = self.physics.effects() - p.effects
        if missing:
            raise ValueError(f"particle arrays lack the fields of effect(s) {sorted(missing)}")
        if self.physics.count_effects and self.counters.shape[0] < n:
            self.counters = np.zeros((p.capacity, 4), dtype=np.int64)
        self.density(p)
        self.forces(p)
        if ph.dissipation == "av_mm":
            mm_alpha_rate(p.alphapred, p.divv, p.cs, p.h, n, ph.mm_alpha0, ph.mm_c, p.dalpha)
        if self.binary is not None:
            b = self.binary
            roche_acceleration(p.pos, self.rows, b.m1, b.m2, b.separation, b.omega, p.acc)
        if ph.point_mass is not None:
            point_mass_acceleration(p.pos, self.rows, ph.point_mass, p.acc)
        self.grid_valid = True
        return self.rows.shape[0]

    def _every(self, n):
        """The rows 0..n-1 (kept between evaluations: the global step allocates nothing)."""
        if self._all_rows.shape[0] < n:
            self._all_rows = np.arange(max(n, self.capacity), dtype=np.int64)
        return self._all_rows[:n]

    def _solve_h(self, p):
        """h_i = min(eta (m_i/rho_i)^(1/d), h_max) with rho_i = sum_j m_j W(r_ij, h_i), for every particle.

        Newton-Raphson with a bisection fallback (``gradh_newton_step``) from C.5 of the last density;
        each iteration updates the neighbour list for the current h (pairs within support
        max(h_i, h_j)) and sums rho_i(h_i) and d rho_i/dh_i (``gradh_density``). It stops when every
        residual |h_i - eta (m_i/rho_i)^(1/d)| / h_i is below ``Physics.asph_tol`` *before* an update,
        so the h, rho and f = 1/Omega it leaves belong together exactly. Returns (nbr, nnb).
        """
        ph = self.physics
        n = p.n
        if self._drhodh.shape[0] < p.capacity:
            self._drhodh = np.zeros(p.capacity)
            self._hlo = np.zeros(p.capacity)
            self._hhi = np.zeros(p.capacity)
        self._hlo[:n] = 0.0
        self._hhi[:n] = np.inf
        eta = asph_eta(ph.dim, ph.kernel_obj.support, ph.asph_n_p)
        # First guess: C.5 from the last density, i.e. the last h wherever the last solve converged (a rule of
        # the state alone, so a resumed run solves as the uninterrupted one did); the initial conditions' rho
        # at the first evaluation.
        asph_smoothing_length(p.rho, p.mass, n, ph.dim, ph.kernel_obj.support, ph.asph_n_p, ph.asph_h_max, p.h)
        sorts = self.neighbours.sorts
        for iteration in range(1, GRADH_MAX_ITERATIONS + 1):
            nbr, nnb = self.neighbours.update(p.pos, p.h, n, p.permute)
            if self.neighbours.sorts != sorts:  # the particles were reordered: the brackets with them
                sorts = self.neighbours.sorts
                self._hlo[:n] = 0.0
                self._hhi[:n] = np.inf
            self.loops.gradh_density(p.pos, p.mass, p.h, nbr, nnb, self._every(n), self.box, p.rho, self._drhodh)
            worst = gradh_newton_step(p.h, p.rho, self._drhodh, p.mass, n, ph.dim, eta, ph.asph_h_max, ph.asph_tol,
                                      self._hlo, self._hhi, p.fgradh)
            if worst < ph.asph_tol:
                self.gradh_iterations = iteration
                self.gradh_residual = worst
                return nbr, nnb
        raise RuntimeError(f"physics.asph.grad_h: the h-rho iteration did not converge in {GRADH_MAX_ITERATIONS} "
                           f"iterations (largest residual {worst:.3g}, physics.asph.tol = {ph.asph_tol:g})")

    def density(self, p) -> None:
        """Summation density (A.8, Shepard-normalised when asked) on the current neighbour list."""
        ph = self.physics
        if ph.continuity or ph.asph_grad_h:
            return  # grad-h: rho came with h (``_solve_h``)
        nbr, nnb, n, rows = self.neighbours.nbr, self.neighbours.nnb, p.n, self.rows
        if ph.shepard:
            if rows.shape[0] < n:
                p.rhoscratch[:n] = p.rho[:n]  # the rows not evaluated keep their density through the swap
            self.loops.density_summation(p.pos, p.mass, p.h, nbr, nnb, rows, self.box, self.qmin, p.rho,
                                         p.rhoscratch)
            p.rho, p.rhoscratch = p.rhoscratch, p.rho
        else:
            self.loops.density_summation(p.pos, p.mass, p.h, nbr, nnb, rows, self.box, self.qmin, p.rho, p.rho)

    def forces(self, p) -> None:
        """EoS, the dissipation's per-particle terms, then the pair force loop.

        The force loop takes each pair once (``Physics.pair_once``; constant h only when every h is the
        same, so that the pair's h is symmetric), the rows being evaluated marked in ``_active``
        (``step_loops.forces_once``)."""
        ph = self.physics
        n, rows = p.n, self.rows
        rho = p.rhopred if ph.continuity else p.rho
        once = ph.pair_once and (ph.adaptive != "constant" or p.h[:n].min() == p.h[:n].max())
        if once:
            self._mark(p, rows)
        try:
            ideal_gas(rho, p.epred, n, ph.gamma, ph.mu, p.pres, p.cs)
            pressure_factor(p.pres, rho, n, p.prho2)
            signal_cs, dcoef = self._dissipation_terms(p, rho)
            self._transport_terms(p, rho)
            self._pair_forces(p, rho, signal_cs, dcoef, once)
            if ph.xsph and ph.continuity and ph.xsph_continuity == "drift":
                self._drift_continuity(p, rho)
        finally:
            if once:
                self._active[rows] = 0

    def _mark(self, p, rows) -> None:
        """The evaluated rows' mask and the once loops' buffers, for the current capacity."""
        if self._once_buf.shape[1] < p.n:
            self._once_buf = np.zeros((step_loops.ONCE_SLICES, p.pos.shape[0], step_loops.ONCE_FIELDS))
        if self._active.shape[0] < p.n:
            self._active = np.zeros(p.pos.shape[0], dtype=np.int8)
        self._active[rows] = 1

    def _divergence(self, p, vel, rho, out) -> None:
        """div of ``vel`` on the evaluated rows into ``out`` (``step_loops.velocity_divergence``), gathered:
        a loop this light gained nothing from each pair once (its scattered writes cost what it saved)."""
        self.loops.velocity_divergence(p.pos, vel, p.mass, p.h, rho, self.neighbours.nbr, self.neighbours.nnb,
                                       self.rows, self.box, self.qmin, out)

    def _dissipation_terms(self, p, rho):
        """The dissipation's per-particle inputs of the force loop: (the signal's sound speed, the
        switch coefficients)."""
        ph = self.physics
        n = p.n
        if ph.dissipation == "av_balsara":
            balsara_switch(p.divv, p.curlv, p.cs, p.h, n, p.balsara)  # from the previous evaluation
            return p.cs, p.balsara
        if ph.dissipation == "av_mm":
            return p.cs, p.alphapred
        if ph.dissipation == "eos_damping":
            # B.41 from the div v of this evaluation (an extra pair pass; lagged, the stiff damping
            # overshoots: lmcb.engine.step_loops.velocity_divergence).
            self._divergence(p, p.vpred, rho, p.divv)
            damped_pressure(rho, p.mass, p.pres, p.cs, p.divv, n, ph.dim, ph.eos_k, ph.eos_r, ph.eos_count_mass,
                            p.exrho2, p.cstar)
            return p.cstar, self._empty
        return p.cs, self._empty

    def _transport_terms(self, p, rho) -> None:
        """Viscosities, the viscous stress and the conductivities of the evaluated rows."""
        ph = self.physics
        nbr, nnb, n, rows = self.neighbours.nbr, self.neighbours.nnb, p.n, self.rows
        if ph.viscosity == "constant":
            p.nu_s[:n] = ph.nu_shear
            p.nu_b[:n] = ph.nu_bulk
        elif ph.viscosity == "turbulent":
            self.loops.mixing_length_gradients(p.pos, p.vpred, p.mass, p.h, rho, p.pres, nbr, nnb, rows, self.box,
                                               self.qmin, p.aux)
            self.loops.turbulent_viscosity(p.pos, p.vpred, p.mass, p.h, rho, p.pres, p.cs, nbr, nnb, rows, self.box,
                                           self.qmin, ph.ns_m_shear * ph.ns_bracket_per_m,
                                           ph.ns_m_bulk * ph.ns_bracket_per_m, ph.mixing_length_max, p.aux,
                                           p.mixlen, p.nu_s, p.nu_b)
        if ph.viscosity != "none":
            self.loops.velocity_gradient(p.pos, p.vpred, p.mass, p.h, rho, nbr, nnb, rows, self.box, self.qmin,
                                         p.nu_s, p.nu_b, p.tau, p.nu, p.vheat)
        if ph.conduction == "constant":
            p.kappa[:n] = ph.kappa
        elif ph.conduction == "viscous":
            viscous_diffusivity(p.nu_s, n, d29_factor(ph.gamma), p.kappa)

    def _pair_forces(self, p, rho, signal_cs, dcoef, once) -> None:
        """The force loop: each pair once (``step_loops.forces_once``) or gathered (``forces``)."""
        ph = self.physics
        nbr, nnb, rows = self.neighbours.nbr, self.neighbours.nnb, self.rows
        if once:
            self.loops.forces_once(p.pos, p.vpred, p.mass, p.h, rho, signal_cs, p.prho2, p.exrho2, dcoef, nbr, nnb,
                                   rows, self._active, self.box, self.qmin, ph.alpha, ph.beta, ph.xi_frac, ph.m97_k,
                                   ph.m97_beta, p.acc, p.deint, p.drho, p.divv, p.curlv, p.xsph_dv, p.vsig, p.hdt,
                                   self._once_buf)
            return
        fgradh = p.fgradh if ph.asph_grad_h else self._empty
        self.loops.forces(p.pos, p.vpred, p.mass, p.h, rho, signal_cs, p.prho2, p.exrho2, dcoef, p.tau, p.vheat,
                          p.epred, p.kappa, fgradh, nbr, nnb, rows, self.box, self.qmin, ph.alpha, ph.beta, ph.xi_frac,
                          ph.m97_k, ph.m97_beta, p.acc, p.deint, p.drho, p.divv, p.curlv, p.xsph_dv, p.vsig, p.hdt,
                          self.counters)

    def _drift_continuity(self, p, rho) -> None:
        """A.9 with the velocity that moves the particles (A.18): drho_i/dt = -rho_i div u_i,
        u = v + eps_x dv_xsph of this evaluation, written to ``divv`` (the integrator's
        rho <- rho exp(-dt/2 div), the Courant divergence limit) and ``drho``. A.9 with v lets the
        density follow a motion the particles do not make (docs/physics.md)."""
        n, rows = p.n, self.rows
        if self._udrift.shape[0] < n:
            self._udrift = np.empty((p.pos.shape[0], 3))
            self._divu = np.empty(p.pos.shape[0])
        np.multiply(p.xsph_dv[:n], self.physics.xsph_eps, out=self._udrift[:n])
        self._udrift[:n] += p.vpred[:n]
        self._divergence(p, self._udrift, rho, self._divu)
        p.divv[rows] = self._divu[rows]
        p.drho[rows] = -rho[rows] * self._divu[rows]

    def particles_removed(self, fate, n, exact_rows=None) -> None:
        """A stable compaction removed the particles with ``fate[i] != 0`` of the first n: the
        lists are renumbered, not searched afresh (``NeighbourList.remove``; ``exact_rows``: the
        rows a block-step tick made exact)."""
        self.grid_valid = False
        self.neighbours.remove(fate, n, exact_rows)

    def particles_added(self, p, first: int) -> None:
        """Particles ``first..p.n-1`` were appended (``NeighbourList.add``)."""
        self.grid_valid = False
        self.neighbours.add(p.pos, p.h, first, p.n)

    def invalidate_grid(self) -> None:
        """The particle arrays changed (removal, injection, a restored step): the neighbour list
        and grid no longer apply; the next evaluation searches afresh."""
        self.grid_valid = False
        self.neighbours.invalidate()
