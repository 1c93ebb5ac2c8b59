"""The physics of a scene as the engine needs it: ``Physics`` (plain values, validated) and the choices it allows.

``lmcb.engine.scheme.Scheme`` turns a ``Physics`` into the constants of one compiled step variant
(``Physics.variant_constants``) and evaluates the derivatives with it.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field, make_dataclass

from lmcb.engine import step_loops
from lmcb.engine.kernels import get_kernel
from lmcb.engine.neighbours import DEFAULT_SKIN
from lmcb.engine.physics import terms

DENSITY_MODES = ("summation", "continuity", "shepard")
#: Dissipation name -> the pair loops' form it compiles (``lmcb.engine.physics.terms``).
DISSIPATIONS = {name: getattr(step_loops, t.pair_form) for name, t in terms.DISSIPATIONS.items()}
CONDUCTION_MODELS = ("none", "constant", "viscous")
ADAPTIVE_MODES = ("constant", "asph")
XSPH_WEIGHTS = ("shepard", "a19")
#: The refinements' pressure force: the conservative partner of their div v, or A.39 as written.
REFINE_GRADIENTS = ("conservative", "a39")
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
BLOCK_STEP_OPTIONS = {"dissipation": tuple(n for n, t in terms.DISSIPATIONS.items() if t.block_steps),
                      "viscosity": ("none", "constant", "turbulent"), "conduction": ("none",)}


def block_steps_allowed(dissipation: str, viscosity: str = "none", conduction: str = "none") -> bool:
    """Whether a scene with these options can run with block steps (``BLOCK_STEP_OPTIONS``)."""
    values = {"dissipation": dissipation, "viscosity": viscosity, "conduction": conduction}
    return all(values[k] in allowed for k, allowed in BLOCK_STEP_OPTIONS.items())


@dataclass(frozen=True)
class CorePhysics:
    """The physics of one scene, as the engine needs it (SPEC §3-4).

    ``Physics`` is this record plus one attribute per coefficient of the registered dissipations
    (``lmcb.engine.physics.terms.Param``: ``alpha``, ``beta``, ``xi_frac``, ``mm_alpha0``, ...), with
    the defaults and bounds their modules declare.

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
        A registered dissipation (``DISSIPATIONS``, ``lmcb.engine.physics.terms``).
    gamma, mu : float
        Adiabatic index and mean molecular weight of the EoS (B.1).
    q_min : float
        Floor of r/h in W and grad W for kernels without a finite self term (Werf, SPEC §2).
    c_cfl, c_force : float
        Courant and force time-step factors.
    c_orbit : float or None
        Factor of the orbital limit C_orb / Omega_K(r) (``lmcb.engine.physics.external.orbital_timestep``);
        None takes c_force.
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
    refine_gradient : str
        ``conservative``: the refinements' pressure force is the partner of their Shepard-normalised
        div v, -(1/rho_i) sum_j V_j (p_i/S_i + p_j/S_j) grad_i W_ij (energy and momentum exact);
        ``a39``: A.39's difference gradient as written.
    xsph, xsph_eps : bool, float
        XSPH position correction A.18-A.19 with epsilon_x.
    xsph_weights : str
        ``shepard``: A.19's weights divided by their sum with the particle's own (bounded); ``a19``: as written.
    xsph_continuity : str
        ``drift``: with continuity, A.9 uses the velocity that moves the particles, v + eps_x dv_xsph;
        ``velocity``: A.9 with v as written.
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
        viscous time-step limit C_v / vrate (``lmcb.engine.step_loops.viscosity``).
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
    q_min: float = 1e-3
    c_cfl: float = 0.3
    c_force: float = 0.25
    c_orbit: float | None = None
    dt_min: float = 1e-10
    periodic: bool = False
    box_lo: tuple = (0.0, 0.0, 0.0)
    box_hi: tuple = (1.0, 1.0, 1.0)
    curl: bool = False
    count_effects: bool = False
    binary: tuple | None = None
    refine: bool = False
    refine_gradient: str = "conservative"
    xsph: bool = False
    xsph_eps: float = 1.0
    xsph_weights: str = "shepard"
    xsph_continuity: str = "drift"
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
        _require(self.dissipation in DISSIPATIONS, "dissipation", self.dissipation, ", ".join(DISSIPATIONS))
        if self.term.curl:
            object.__setattr__(self, "curl", True)  # the switch needs curl v
        for attr, param in terms.parameters().items():
            problem = param.problem(getattr(self, attr))
            _require(problem is None, attr, getattr(self, attr), problem)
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
        _require(self.refine_gradient in REFINE_GRADIENTS, "refine_gradient", self.refine_gradient,
                 ", ".join(REFINE_GRADIENTS))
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
        if self.binary is not None and self.point_mass is not None:
            raise ValueError("external field: a binary and a point mass cannot both be set")
        _require(self.gamma > 1.0, "gamma", self.gamma, "> 1")
        _require(self.mu > 0.0, "mu", self.mu, "> 0")
        _require(0.0 < self.c_cfl <= 1.0, "c_cfl", self.c_cfl, "in (0, 1]")
        _require(0.0 < self.c_force <= 1.0, "c_force", self.c_force, "in (0, 1]")
        _require(self.c_orbit is None or 0.0 < self.c_orbit <= 1.0, "c_orbit", self.c_orbit, "in (0, 1] or None")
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
    def orbit_factor(self) -> float:
        """C_orb of the orbital limit: ``c_orbit``, or ``c_force`` when unset."""
        return self.c_force if self.c_orbit is None else self.c_orbit

    @property
    def term(self) -> terms.Dissipation:
        """The dissipation's registered term (``lmcb.engine.physics.terms``)."""
        return terms.DISSIPATIONS[self.dissipation]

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
            "REFINE_CONSERVATIVE": self.refine_sums,
            "XSPH": bool(self.xsph),
            "XSPH_SHEPARD": bool(self.xsph) and self.xsph_weights == "shepard",
            "VISCOSITY": self.viscosity != "none",
            "CONDUCTION": self.conduction != "none",
            "CURL": bool(self.curl),
            "COUNT_EFFECTS": bool(self.count_effects),
            "PAIR_KERNEL": SYMMETRISATIONS[self.asph_symmetrisation],
            "GRAD_H": bool(self.asph_grad_h),
            "PAIR_STEP_LENGTH": self.step_length == "pair" and self.adaptive != "constant",
            "EOS_APPROACH": float(getattr(self, "eos_approach", 0.0)) if self.dissipation == "eos_damping" else 0.0,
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
        if self.term.fields:
            on.add(self.dissipation)
        if self.xsph:
            on.add("xsph")
        if self.refine_sums:
            on.add("refine_sums")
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
    def refine_sums(self) -> bool:
        """The refinements' Shepard sums S_i are computed before the force loop, which pairs p_i/S_i with
        p_j/S_j (``refine_gradient: conservative``)."""
        return bool(self.refine) and self.refine_gradient == "conservative"

    @property
    def shepard(self) -> bool:
        """Shepard-normalised summation density: the refinements' A.37, or Werf's option."""
        return self.density == "shepard" or (self.refine and self.density == "summation")

    @property
    def binary_obj(self):
        from lmcb.engine.binary import Binary

        return None if self.binary is None else Binary(*self.binary)


def _with_term_params(core: type) -> type:
    """``core`` plus the registered dissipations' coefficients as attributes with their declared defaults."""
    params = terms.parameters()
    cls = make_dataclass("Physics", [(attr, type(p.default), field(default=p.default)) for attr, p in params.items()],
                         bases=(core,), frozen=True)
    cls.__module__ = __name__
    cls.__doc__ = core.__doc__.replace("    ``Physics`` is this record", "    This is ``CorePhysics``", 1).rstrip() + "\n" + \
        "".join(f"    {attr} : {type(p.default).__name__}\n        {p.schema.get('description', '')}\n"
                for attr, p in params.items())
    return cls


Physics = _with_term_params(CorePhysics)


def _require(ok, key, value, allowed):
    if not ok:
        raise ValueError(f"{key}: invalid value {value!r}; allowed: {allowed}")
