"""From a resolved scene to the engine's objects: its units, ``Physics``, the initial ``Particles``
and the per-step effects that add or remove particles (``lmcb.engine.run.Run`` assembles a run
from them; tests and benchmarks build single pieces)."""
from __future__ import annotations

import numpy as np

from lmcb.engine import scene as scene_mod
from lmcb.engine.domain import Accounting, ShellBoundary
from lmcb.engine.ics import make_initial_conditions
from lmcb.engine.injection import L1Injector, full_opening
from lmcb.engine.kernels import KERNELS
from lmcb.engine.merging import PairMerging
from lmcb.engine.particles import Particles
from lmcb.engine.physics.smoothing import asph_h_of_number_density
from lmcb.engine.physics.terms import physics_values
from lmcb.engine.scheme import Physics
from lmcb.engine.units import UnitSystem


def units_of_scene(scene: dict):
    """The scene's unit system: the binary's (SPEC §1) or, without a binary, code units = cgs."""
    if "binary" not in scene:
        return None
    b = scene["binary"]
    return UnitSystem(b["m1_msun"], b["m2_msun"], b["separation_cm"])


def physics_from_scene(scene: dict) -> Physics:
    """The engine's ``Physics`` of a resolved scene."""
    ph = scene["physics"]
    binary = None
    if "binary" in scene:
        m1, m2 = scene["binary"]["m1_msun"], scene["binary"]["m2_msun"]
        binary = (m1 / (m1 + m2), m2 / (m1 + m2), 1.0)
    b = scene["boundaries"]
    t = scene["time"]
    dim = scene["dimension"]
    lo = (list(b["box_lo"]) + [0.0, 0.0, 0.0])[:3]
    hi = (list(b["box_hi"]) + [1.0, 1.0, 1.0])[:3]
    return Physics(dim=dim, kernel=ph["kernel"], adaptive=ph["adaptive"],
                   density=None if ph["density"] == "auto" else ph["density"], dissipation=ph["dissipation"],
                   gamma=ph["gamma"], mu=ph["mu"], q_min=ph["q_min"], c_cfl=t["c_cfl"], c_force=t["c_force"],
                   c_orbit=t["c_orbit"], step_length=t["step_length"],
                   dt_min=t["dt_min"], block_levels=t["block_levels"],
                   periodic=b["periodic"], box_lo=tuple(lo), box_hi=tuple(hi), curl=ph["curl"], binary=binary,
                   refine=ph["refine"], refine_gradient=ph["refine_gradient"], xsph=ph["xsph"], xsph_eps=ph["xsph_eps"],
                   xsph_weights=ph["xsph_weights"], xsph_continuity=ph["xsph_continuity"],
                   asph_n_p=ph["asph"]["n_p"], asph_h_max=ph["asph"]["h_max"],
                   asph_symmetrisation=ph["asph"]["symmetrisation"], asph_grad_h=ph["asph"]["grad_h"],
                   asph_tol=ph["asph"]["tol"],
                   viscosity=ph["viscosity"]["model"], nu_shear=ph["viscosity"]["nu_shear"],
                   nu_bulk=ph["viscosity"]["nu_bulk"], c_visc=ph["viscosity"]["c_visc"],
                   ns_m_shear=ph["viscosity"]["m_shear"], ns_m_bulk=ph["viscosity"]["m_bulk"],
                   ns_bracket_per_m=(units_of_scene(scene).viscosity_bracket(ph["mu"]) if "binary" in scene else 0.0),
                   mixing_length_max=ph["viscosity"]["l_max"],
                   conduction=ph["conduction"]["model"], kappa=ph["conduction"]["kappa"],
                   c_cond=ph["conduction"]["c_cond"],
                   point_mass=scene["point_mass"]["mass"] if "point_mass" in scene else None,
                   **physics_values(scene))  # the dissipations' coefficients (lmcb.engine.physics.terms)


def effects_from_scene(scene: dict, physics: Physics, accounting: Accounting) -> list:
    """The per-step effects that add or remove particles, in the order they apply."""
    effects = []
    if scene["physics"]["merge_fraction"] > 0.0:
        effects.append(PairMerging(scene["physics"]["merge_fraction"]))
    if "binary" not in scene:
        return effects
    units = units_of_scene(scene)
    binary = physics.binary_obj
    inj = scene.get("injection")
    if inj is not None and inj["enabled"]:
        h_inj = inj["h"]
        if physics.adaptive == "asph":  # SPEC §1: ASPH runs inject with h from the native-site density
            h_inj = asph_h_of_number_density(inj["delta"] ** -scene["dimension"], scene["dimension"],
                                             KERNELS[physics.kernel].support, physics.asph_n_p, physics.asph_h_max)
        effects.append(L1Injector(
            binary, inj["delta"], units.velocity_from_km_s(inj["v_km_s"]), units.density_from_cgs(inj["rho_g_cm3"]),
            units.eint_from_temperature(inj["temperature_k"], physics.gamma, physics.mu), h_inj,
            full_opening(inj["opening_rad"], inj["opening_measure"]), inj["height"], scene["dimension"], accounting,
            velocity=inj["velocity"], placement=inj["placement"]))
    if "domain" in scene:
        effects.append(ShellBoundary(scene["domain"]["r_in"], scene["domain"]["r_out"], binary, accounting))
    return effects


def particles_from_scene(scene: dict, physics: Physics) -> Particles:
    """The initial particle set of a resolved scene, with the arrays its effects need.

    Raises ``SceneError`` when the initial conditions cannot be built or do not fit the
    scene (particles outside the periodic box, non-positive h, density or energy).
    """
    try:
        arrays = make_initial_conditions(scene["initial_conditions"], scene["dimension"], scene["physics"]["gamma"])
    except ValueError as exc:
        raise scene_mod.SceneError(f"initial_conditions: {exc}") from None
    dim = scene["dimension"]
    ic = scene["initial_conditions"]
    if ic["type"] == "particles" and ic["rho"] == "kernel_sum":
        from lmcb.engine.ics import kernel_sum_density

        arrays["rho"] = kernel_sum_density(arrays["pos"], arrays["mass"], arrays["h"],
                                           KERNELS[scene["physics"]["kernel"]], dim)
    b = scene["boundaries"]
    if b["periodic"]:
        lo, hi = np.asarray(b["box_lo"][:dim]), np.asarray(b["box_hi"][:dim])
        x = arrays["pos"][:, :dim]
        if np.any(x < lo) or np.any(x >= hi):
            raise scene_mod.SceneError(
                f"initial_conditions: particles lie outside the periodic box [{lo.tolist()}, {hi.tolist()}) "
                f"(they span [{x.min(axis=0).tolist()}, {x.max(axis=0).tolist()}]); set boundaries.box_lo/box_hi "
                "to the initial conditions' domain")
    for key in ("h", "rho", "eint", "mass"):
        if not np.all(np.asarray(arrays[key]) > 0.0):
            raise scene_mod.SceneError(f"initial_conditions: {key} must be positive for every particle")
    n = arrays["pos"].shape[0]
    p = Particles(n, effects=physics.effects())
    p.add(arrays["pos"], arrays["vel"], arrays["mass"], arrays["h"], arrays["rho"], arrays["eint"])
    return p
