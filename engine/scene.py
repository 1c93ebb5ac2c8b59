"""Scene files: the YAML that says what to simulate, validated against one schema.

Every key has a type, a description and a default in ``SCHEMA`` (JSON Schema, draft 2020-12);
unknown keys are refused (``additionalProperties: false``), so a typo fails loudly instead of
being ignored. ``load_scene`` returns the resolved scene: the file, then ``--set`` overrides,
then the defaults, validated, with the combination rules of SPEC §7 checked. Errors are
``SceneError`` with a message naming the key path and the allowed values.
"""
from __future__ import annotations

import copy
import math
from pathlib import Path

import jsonschema
import yaml

from lmcb.engine.ics import IC_DIMENSIONS, IC_SCHEMAS
from lmcb.engine.kernels import KERNELS
from lmcb.engine.physics.terms import DISSIPATIONS
from lmcb.engine.yamlio import SceneLoader, describe_error, load_yaml  # noqa: F401  (re-exported; the loader itself needs no numba)

NUMBER = {"type": "number"}

PHYSICS_SCHEMA = {
    "type": "object",
    "additionalProperties": False,
    "description": "Which effects the step includes and their coefficients (SPEC §3-4).",
    "properties": {
        "kernel": {"enum": list(KERNELS), "default": "cubic", "description": "SPH kernel (SPEC §2)."},
        "adaptive": {"enum": ["constant", "asph"], "default": "constant",
                     "description": "Smoothing-length mode: constant h per particle, or ASPH (C.5; compact "
                                    "kernels only)."},
        "density": {"enum": ["summation", "continuity", "shepard", "auto"], "default": "auto",
                    "description": "Density by summation (A.8), continuity (A.9) or Shepard-normalised "
                                   "summation (A.37; self excluded for Werf); auto = continuity for Werf, "
                                   "summation otherwise."},
        "dissipation": {"enum": list(DISSIPATIONS), "default": "av",
                        "description": "Dissipation (SPEC §4): " + ", ".join(t.summary for t in DISSIPATIONS.values())
                                       + " (lmcb.engine.physics.terms)."},
        "refine": {"type": "boolean", "default": False,
                   "description": "The paper's refinements: Shepard normalisation (A.37) and the normalised "
                                  "difference pressure gradient (A.39)."},
        "refine_gradient": {"enum": ["conservative", "a39"], "default": "conservative",
                            "description": "The refinements' pressure force: conservative (the partner of their "
                                           "Shepard-normalised div v, -(1/rho_i) sum_j V_j (p_i/S_i + p_j/S_j) "
                                           "grad_i W_ij: energy and momentum exact) or a39 (A.39's difference "
                                           "gradient as written, which creates energy in a disordered flow; "
                                           "docs/physics.md)."},
        "xsph": {"type": "boolean", "default": False, "description": "XSPH position correction (A.18-A.19)."},
        "xsph_eps": {"type": "number", "minimum": 0.0, "maximum": 1.0, "default": 1.0,
                     "description": "epsilon_x of XSPH (paper: 1)."},
        "xsph_weights": {"enum": ["shepard", "a19"], "default": "shepard",
                         "description": "XSPH weights: A.19's m_j W_ij / rho_ij (a19), or those divided by their "
                                        "sum with the particle's own weight (shepard: v + eps_x dv is a convex "
                                        "combination of velocities, bounded with Werf's unbounded W at r -> 0)."},
        "xsph_continuity": {"enum": ["drift", "velocity"], "default": "drift",
                            "description": "With XSPH and continuity (A.9), the velocity in A.9: the one that "
                                           "moves the particles, v + eps_x dv (drift), or v (velocity, A.9 "
                                           "as written)."},
        "asph": {
            "type": "object", "additionalProperties": False, "default": {},
            "description": "ASPH smoothing lengths (C.5).",
            "properties": {
                "n_p": {"type": "number", "exclusiveMinimum": 0.0, "default": 40.0,
                        "description": "Target neighbour number N_p."},
                "h_max": {"type": "number", "exclusiveMinimum": 0.0, "default": 0.1, "description": "Cap of h."},
                "symmetrisation": {"enum": ["h_mean", "kernel_mean"], "default": "h_mean",
                                   "description": "Pair kernel for variable h: h_mean, W(r_ij, (h_i + h_j)/2) "
                                                  "(C.6-C.7), or kernel_mean, (W(r_ij, h_i) + W(r_ij, h_j))/2 (C.8; "
                                                  "pairs within support * max(h_i, h_j)); kernel_mean needs adaptive: "
                                                  "asph."},
                "grad_h": {"type": "boolean", "default": False,
                           "description": "Conservative grad-h form (C.11-C.13): h_i = eta (m_i/rho_i)^(1/d) (C.5) and "
                                          "rho_i = sum_j m_j W(r_ij, h_i) solved together by Newton-Raphson, forces "
                                          "f_i p_i/rho_i^2 grad W(h_i) + f_j p_j/rho_j^2 grad W(h_j). Needs adaptive: "
                                          "asph, summation density; not with refine or block steps."},
                "tol": {"type": "number", "exclusiveMinimum": 0.0, "exclusiveMaximum": 0.1, "default": 1.0e-6,
                        "description": "grad_h only: the h-rho iteration stops when every "
                                       "|h_i - eta (m_i/rho_i)^(1/d)| / h_i is below this."},
            },
        },
        "gamma": {"type": "number", "exclusiveMinimum": 1.0, "default": 1.6666666666666667,
                  "description": "Adiabatic index of the ideal-gas EoS (B.1); must exceed 1."},
        "mu": {"type": "number", "exclusiveMinimum": 0.0, "default": 1.0,
               "description": "Mean molecular weight (B.1)."},
        **{t.block: t.block_schema() for t in DISSIPATIONS.values() if t.block},
        "q_min": {"type": "number", "minimum": 0.0, "exclusiveMaximum": 0.5, "default": 1e-3,
                  "description": "Floor of r/h in W and grad W for kernels with no finite self term (Werf)."},
        "curl": {"type": "boolean", "default": False, "description": "Compute curl v (diagnostic)."},
        "viscosity": {
            "type": "object", "additionalProperties": False, "default": {},
            "description": "Navier-Stokes viscosity (A.14-A.17): none, or constant kinematic viscosities "
                           "(the verification mode of SPEC §6).",
            "properties": {
                "model": {"enum": ["none", "constant", "turbulent"], "default": "none",
                          "description": "none; constant nu (verification); turbulent: D.13 with the mixing "
                                         "length D.11 (needs `binary` for the units)."},
                "m_shear": {"type": "number", "minimum": 0.0, "default": 0.0,
                            "description": "D.13's M of the shear part (paper: 1e-5, 2e-5)."},
                "m_bulk": {"type": "number", "minimum": 0.0, "default": 0.0,
                           "description": "D.13's M of the bulk part (paper: equal to m_shear)."},
                "l_max": {"type": "number", "exclusiveMinimum": 0.0, "default": 1.0,
                          "description": "Cap L of the mixing length [r0]."},
                "nu_shear": {"type": "number", "minimum": 0.0, "default": 0.0, "description": "Shear nu."},
                "nu_bulk": {"type": "number", "minimum": 0.0, "default": 0.0, "description": "Bulk nu."},
                "c_visc": {"type": "number", "exclusiveMinimum": 0.0, "maximum": 1.0, "default": 0.25,
                           "description": "Factor of the viscous time-step limit C_v / vrate_i, vrate_i the decay rate of the stiffest viscous mode of particle i's pairs (docs/physics.md); at most 1."},
            },
        },
        "conduction": {
            "type": "object", "additionalProperties": False, "default": {},
            "description": "Thermal conduction (D.29-D.31, SPEC §6; off by default): heat diffusion "
                           "d eps/dt = div(rho kappa grad eps) / rho in the pairwise form of Brookshaw (1985).",
            "properties": {
                "model": {"enum": ["none", "constant", "viscous"], "default": "none",
                          "description": "none; constant diffusivity kappa (verification); viscous: D.29's "
                                         "kappa = 3 (gamma - 1) nu from the shear viscosity (needs "
                                         "physics.viscosity)."},
                "kappa": {"type": "number", "minimum": 0.0, "default": 0.0,
                          "description": "Thermal diffusivity of model constant [r0 v0]."},
                "c_cond": {"type": "number", "exclusiveMinimum": 0.0, "maximum": 1.0, "default": 0.1,
                           "description": "Factor of the diffusion time-step limit C_cond h^2 / kappa."},
            },
        },
        "merge_fraction": {"type": "number", "minimum": 0.0, "exclusiveMaximum": 1.0, "default": 0.0,
                           "description": "Merge pairs closer than this fraction of h, conserving mass, "
                                          "momentum and energy (the paper's Werf merging option); 0 = off."},
    },
}

SCHEMA = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "type": "object",
    "additionalProperties": False,
    "required": ["name", "dimension", "initial_conditions", "time"],
    "properties": {
        "name": {"type": "string", "pattern": "^[A-Za-z0-9_.-]+$", "description": "Scene (case) name."},
        "description": {"type": "string", "default": "", "description": "What the scene tests and against what."},
        "dimension": {"enum": [1, 2, 3], "description": "Number of spatial dimensions."},
        "physics": {**PHYSICS_SCHEMA, "default": {}},
        "boundaries": {
            "type": "object", "additionalProperties": False, "default": {},
            "description": "Domain boundaries.",
            "properties": {
                "periodic": {"type": "boolean", "default": False, "description": "Periodic box."},
                "box_lo": {"type": "array", "items": NUMBER, "minItems": 1, "maxItems": 3, "default": [0.0, 0.0, 0.0],
                           "description": "Lower corner of the periodic box (first `dimension` entries used)."},
                "box_hi": {"type": "array", "items": NUMBER, "minItems": 1, "maxItems": 3, "default": [1.0, 1.0, 1.0],
                           "description": "Upper corner of the periodic box."},
            },
        },
        "time": {
            "type": "object", "additionalProperties": False, "required": ["t_end"],
            "description": "Clock and time-step control.",
            "properties": {
                "t_start": {"type": "number", "default": 0.0, "description": "Initial time."},
                "t_end": {"type": "number", "description": "End time (must exceed t_start)."},
                "c_cfl": {"type": "number", "exclusiveMinimum": 0.0, "maximum": 1.0, "default": 0.3,
                          "description": "Courant factor."},
                "c_force": {"type": "number", "exclusiveMinimum": 0.0, "maximum": 1.0, "default": 0.25,
                            "description": "Force time-step factor."},
                "c_orbit": {"type": ["number", "null"], "exclusiveMinimum": 0.0, "maximum": 1.0, "default": None,
                            "description": "Orbital time-step factor C_orb of dt <= C_orb / Omega_K(r) about each "
                                           "star or point mass; null: the force factor c_force."},
                "step_length": {"enum": ["own", "pair"], "default": "own",
                                "description": "Length of the Courant and force steps: the particle's own h "
                                                "(own), or the smallest h_ij it interacts on (pair; variable h: "
                                                "a large-h particle's pairs with small-h ones act on h_ij < h_i)."},
                "max_steps": {"type": "integer", "minimum": 1, "default": 10_000_000,
                              "description": "Refuse to run past this many steps (a clear error, not a hang)."},
                "dt_min": {"type": "number", "exclusiveMinimum": 0.0, "default": 1.0e-10,
                           "description": "Stop with a clear error when the time step falls below this."},
                "block_levels": {"type": "integer", "minimum": 0, "maximum": 12, "default": 0,
                                 "description": "Individual (block) time steps: each particle steps 2^k of the "
                                                "smallest step, k <= this (engine/blocksteps.py); 0: one "
                                                "global step."},
            },
        },
        "output": {
            "type": "object", "additionalProperties": False, "default": {},
            "description": "What is written and how often.",
            "properties": {
                "dt_snapshot": {"type": "number", "exclusiveMinimum": 0.0, "default": 0.1,
                                "description": "Interval between snapshots (t_start and t_end always written)."},
                "dt_rates": {"type": "number", "exclusiveMinimum": 0.0, "default": 0.1,
                             "description": "Interval between rows of rates.csv."},
                "log_every_s": {"type": "number", "exclusiveMinimum": 0.0, "default": 10.0,
                                "description": "Seconds between progress log lines (when not on a terminal)."},
                "checkpoint_every_s": {"type": "number", "exclusiveMinimum": 0.0, "default": 600.0,
                                       "description": "Wall-clock seconds between checkpoints (besides those "
                                                      "written with every snapshot)."},
            },
        },
        "binary": {
            "type": "object", "additionalProperties": False,
            "description": "External field of the binary in its co-rotating frame, origin on the primary "
                           "(SPEC §1); absent = no external field. Sets the units: M0 = M1 + M2, r0 = d12.",
            "properties": {
                "m1_msun": {"type": "number", "exclusiveMinimum": 0.0, "default": 1.0,
                            "description": "Primary (accretor) mass in solar masses."},
                "m2_msun": {"type": "number", "exclusiveMinimum": 0.0, "default": 1.0,
                            "description": "Secondary (donor) mass in solar masses."},
                "separation_cm": {"type": "number", "exclusiveMinimum": 0.0, "default": 1.0e11,
                                  "description": "Separation d12 = r0 in cm."},
            },
        },
        "point_mass": {
            "type": "object", "additionalProperties": False,
            "description": "A point mass at the origin, inertial frame (the Keplerian ring); absent = none.",
            "properties": {"mass": {"type": "number", "exclusiveMinimum": 0.0, "default": 1.0,
                                    "description": "Its mass [code units]."}},
        },
        "domain": {
            "type": "object", "additionalProperties": False,
            "description": "Spherical shell around the primary (paper §2): particles inside r_in are accreted, "
                           "outside r_out or within r_in of the secondary lost. Needs `binary`.",
            "properties": {
                "r_in": {"type": "number", "exclusiveMinimum": 0.0, "default": 0.01,
                         "description": "Accretion radius about the primary [r0]."},
                "r_out": {"type": "number", "exclusiveMinimum": 0.0, "default": 1.0,
                          "description": "Outer radius of the domain [r0]."},
            },
        },
        "injection": {
            "type": "object", "additionalProperties": False,
            "description": "Mass transfer through L1: the injection cone and its native sites (SPEC §1). "
                           "Needs `binary`.",
            "properties": {
                "enabled": {"type": "boolean", "default": True, "description": "Switch the stream on or off."},
                "v_km_s": {"type": "number", "exclusiveMinimum": 0.0, "default": 130.0,
                           "description": "Stream speed at L1 [km/s]."},
                "rho_g_cm3": {"type": "number", "exclusiveMinimum": 0.0, "default": 1.0e-14,
                              "description": "Injection density [g/cm^3], converted with rho0 = M0 / r0^3."},
                "temperature_k": {"type": "number", "exclusiveMinimum": 0.0, "default": 1.0e4,
                                  "description": "Injection temperature [K]; eps = R T / (mu (gamma - 1))."},
                "delta": {"type": "number", "exclusiveMinimum": 0.0, "default": 5.0e-3,
                          "description": "Site spacing and creation radius [r0]."},
                "h": {"type": "number", "exclusiveMinimum": 0.0, "default": 5.0e-3,
                      "description": "Smoothing length of injected particles (constant-h runs) [r0]."},
                "opening_rad": {"type": "number", "exclusiveMinimum": 0.0, "exclusiveMaximum": 3.14159,
                                "default": 1.0, "description": "Opening angle of the cone [rad]; "
                                "`opening_measure` says which angle it is."},
                "opening_measure": {"enum": ["full", "half"], "default": "full",
                                    "description": "How `opening_rad` is read (paper §2: 'spreading of the order "
                                                   "of 1 radian'): `full` the apex angle (rim to rim, SPEC §1), "
                                                   "`half` the angle between the axis and the rim (docs/physics.md, "
                                                   "the calibration)."},
                "velocity": {"enum": ["radial", "axial"], "default": "radial",
                             "description": "Direction of a new particle's velocity: `radial` from the apex "
                                            "through its site (the stream opens, SPEC §1), `axial` along the "
                                            "cone's axis, -x (a collimated stream)."},
                "placement": {"enum": ["site", "continuous"], "default": "site",
                              "description": "Where a particle made at a free site starts: on the site, at "
                                             "the checks' cadence (steps or block-step cycles: the stream "
                                             "thins as they grow apart), or `continuous`: one delta behind "
                                             "the particle that freed the site, as if made the moment it "
                                             "became free (the rule with checks at every instant)."},
                "height": {"type": "number", "exclusiveMinimum": 0.0, "default": 0.03,
                           "description": "Height of the cone along -x from L1 [r0]."},
            },
        },
        "initial_conditions": {
            "type": "object", "required": ["type"],
            "description": "Initial particle set: `type` names a generator of lmcb.engine.ics.",
            "properties": {"type": {"enum": sorted(IC_SCHEMAS)}},
        },
    },
}




class SceneError(ValueError):
    """A scene that cannot be run, with the offending key path in the message."""


def _extend_with_default(validator_class):
    """A validator that fills in defaults while validating (jsonschema FAQ recipe)."""
    validate_properties = validator_class.VALIDATORS["properties"]

    def set_defaults(validator, properties, instance, schema):
        if isinstance(instance, dict):
            for key, sub in properties.items():
                if "default" in sub and key not in instance:
                    instance[key] = copy.deepcopy(sub["default"])
        yield from validate_properties(validator, properties, instance, schema)

    return jsonschema.validators.extend(validator_class, {"properties": set_defaults})


_Validator = _extend_with_default(jsonschema.Draft202012Validator)


def _describe(error) -> str:
    path = ".".join(str(p) for p in error.absolute_path) or "(top level)"
    sch = error.schema if isinstance(error.schema, dict) else {}
    if error.validator == "additionalProperties":
        allowed = sorted(sch.get("properties", {}))
        extra = sorted(set(error.instance) - set(allowed))
        where = path if path != "(top level)" else "scene"
        return f"{where}: unknown key(s) {', '.join(map(repr, extra))}; allowed: {', '.join(allowed)}"
    if error.validator == "enum":
        return f"{path}: invalid value {error.instance!r}; allowed: {', '.join(map(repr, error.validator_value))}"
    if error.validator == "required":
        return f"{path}: {error.message}"
    hint = sch.get("description", "")
    return f"{path}: {error.message}" + (f" ({hint})" if hint else "")


def _check_finite(node, path: str = "") -> None:
    """Refuse infinities and NaNs anywhere in a scene (``1e999``, ``.inf``, ``.nan``): JSON Schema's
    ``number`` admits them, and an infinite t_end or gamma fails much later with a message about
    something else (or never ends)."""
    if isinstance(node, float) and not math.isfinite(node):
        raise SceneError(f"{path or '(top level)'}: {node!r} is not a finite number")
    if isinstance(node, dict):
        for key, value in node.items():
            _check_finite(value, f"{path}.{key}" if path else str(key))
    elif isinstance(node, list):
        for i, value in enumerate(node):
            _check_finite(value, f"{path}[{i}]")


def validate(scene: dict) -> dict:
    """Validate a scene dict, fill defaults, check combinations; returns the resolved copy."""
    if not isinstance(scene, dict):
        raise SceneError(f"a scene must be a mapping of keys to values, got {type(scene).__name__}")
    _check_finite(scene)
    resolved = copy.deepcopy(scene)
    errors = sorted(_Validator(SCHEMA).iter_errors(resolved), key=lambda e: list(e.absolute_path))
    if errors:
        raise SceneError("invalid scene: " + "; ".join(_describe(e) for e in errors))
    ic = resolved["initial_conditions"]
    ic_errors = sorted(_Validator(IC_SCHEMAS[ic["type"]]).iter_errors(ic), key=lambda e: list(e.absolute_path))
    if ic_errors:
        raise SceneError("invalid scene: " + "; ".join(
            "initial_conditions." + _describe(e) for e in ic_errors))
    _check_combinations(resolved)
    return resolved


def _check_combinations(scene: dict) -> None:
    t = scene["time"]
    if not t["t_end"] > t["t_start"]:
        raise SceneError(f"time.t_end: {t['t_end']!r} must exceed time.t_start ({t['t_start']!r})")
    ph = scene["physics"]
    kernel = KERNELS[ph["kernel"]]
    if ph["adaptive"] != "constant" and not kernel.adaptive_allowed:
        raise SceneError(f"physics.adaptive: {ph['adaptive']!r} is not allowed with kernel {ph['kernel']!r} "
                         "(Werf is used with constant h only, SPEC §5); allowed: 'constant'")
    if ph["density"] == "summation" and not kernel.finite_self_term:
        raise SceneError(f"physics.density: summation is not available with kernel {ph['kernel']!r} "
                         "(no finite self term, SPEC §2); allowed: continuity, shepard, auto")
    _check_asph(ph, scene["time"])
    for term in DISSIPATIONS.values():
        problem = term.check(scene)
        if problem:
            raise SceneError(problem)
    b = scene["boundaries"]
    dim = scene["dimension"]
    ic_type = scene["initial_conditions"]["type"]
    if dim not in IC_DIMENSIONS[ic_type]:
        raise SceneError(f"dimension: initial_conditions.type {ic_type!r} needs dimension "
                         f"{' or '.join(map(str, IC_DIMENSIONS[ic_type]))} (got {dim})")
    for key in ("domain", "injection"):
        if key in scene and "binary" not in scene:
            raise SceneError(f"{key}: needs the `binary` section (the shell and the L1 stream are defined "
                             "around the binary's stars)")
    if "binary" in scene and "point_mass" in scene:
        raise SceneError("point_mass: a scene has one external field; remove `binary` or `point_mass`")
    visc = scene["physics"]["viscosity"]
    if visc["model"] == "constant" and visc["nu_shear"] + visc["nu_bulk"] <= 0:
        raise SceneError("physics.viscosity: model 'constant' needs nu_shear or nu_bulk > 0")
    if visc["model"] == "turbulent":
        if "binary" not in scene:
            raise SceneError("physics.viscosity: model 'turbulent' needs the `binary` section (its units set "
                             "the D.13 coefficient)")
        if visc["m_shear"] + visc["m_bulk"] <= 0:
            raise SceneError("physics.viscosity: model 'turbulent' needs m_shear or m_bulk > 0")
    cond = scene["physics"]["conduction"]
    if cond["model"] == "constant" and cond["kappa"] <= 0:
        raise SceneError("physics.conduction: model 'constant' needs kappa > 0")
    if cond["model"] == "viscous" and visc["model"] == "none":
        raise SceneError("physics.conduction: model 'viscous' takes kappa from the viscosity (D.29) and needs "
                         "physics.viscosity.model 'constant' or 'turbulent'; allowed without viscosity: "
                         "'none', 'constant'")
    if "binary" in scene and b["periodic"]:
        raise SceneError("boundaries.periodic: a periodic box cannot hold the binary's external field")
    if "domain" in scene and not scene["domain"]["r_in"] < scene["domain"]["r_out"]:
        raise SceneError(f"domain.r_in: {scene['domain']['r_in']!r} must be smaller than domain.r_out "
                         f"({scene['domain']['r_out']!r})")
    if "injection" in scene and scene["injection"]["height"] < scene["injection"]["delta"]:
        raise SceneError(f"injection.height: {scene['injection']['height']!r} holds no site of spacing "
                         f"injection.delta = {scene['injection']['delta']!r}")
    if "injection" in scene and scene["injection"]["opening_measure"] == "half" \
            and not scene["injection"]["opening_rad"] < 0.5 * math.pi:
        raise SceneError(f"injection.opening_rad: {scene['injection']['opening_rad']!r} read as a half-angle "
                         "(injection.opening_measure: half) must be below pi/2 (a cone, not a half-space)")
    if b["periodic"]:
        for key in ("box_lo", "box_hi"):
            if len(b[key]) < dim:
                raise SceneError(f"boundaries.{key}: needs {dim} entries for a {dim}D scene (got {b[key]!r})")
        if any(hi <= lo for lo, hi in zip(b["box_lo"][:dim], b["box_hi"][:dim])):
            raise SceneError("boundaries: box_hi must exceed box_lo in every used dimension")


def _check_asph(ph: dict, t: dict) -> None:
    """The ASPH options C.8 and grad-h (C.11-C.13) need ASPH, and grad-h its own density and full steps."""
    asph = ph["asph"]
    if ph["adaptive"] != "asph":
        if asph["symmetrisation"] != "h_mean":
            raise SceneError(f"physics.asph.symmetrisation: {asph['symmetrisation']!r} needs physics.adaptive: 'asph' "
                             "(with one constant h, C.8 is C.7); allowed with adaptive 'constant': 'h_mean'")
        if asph["grad_h"]:
            raise SceneError("physics.asph.grad_h: true needs physics.adaptive: 'asph' (a constant h has no grad-h "
                             "terms); allowed with adaptive 'constant': false")
    if not asph["grad_h"]:
        return
    if ph["density"] not in ("summation", "auto"):
        raise SceneError(f"physics.density: {ph['density']!r} cannot be used with physics.asph.grad_h: true (the "
                         "grad-h form solves h with rho_i = sum_j m_j W(r_ij, h_i)); allowed: 'summation', 'auto'")
    if ph["refine"]:
        raise SceneError("physics.refine: true cannot be used with physics.asph.grad_h: true (A.39's difference "
                         "form replaces the pressure term that C.11 corrects); allowed: false")
    if t["block_levels"]:
        raise SceneError(f"time.block_levels: {t['block_levels']!r} cannot be used with physics.asph.grad_h: true "
                         "(the h-rho solve needs every particle at each evaluation); allowed: 0")


def set_key(scene: dict, dotted: str, value) -> None:
    """Apply one ``--set key.path=value`` override (the value is parsed as YAML)."""
    parts = dotted.split(".")
    node = scene
    for part in parts[:-1]:
        if not isinstance(node.get(part, {}), dict):
            raise SceneError(f"--set {dotted}: {part!r} is not a mapping")
        node = node.setdefault(part, {})
    node[parts[-1]] = value


def parse_override(text: str) -> tuple[str, object]:
    """Split ``key.path=value`` and parse the value as YAML (numbers, lists, booleans)."""
    if "=" not in text:
        raise SceneError(f"--set {text!r}: expected key.path=value")
    key, raw = text.split("=", 1)
    try:
        return key.strip(), load_yaml(raw)
    except yaml.YAMLError as exc:
        raise SceneError(f"--set {text!r}: value is not valid YAML ({describe_error(exc)})") from None


#: Largest scene file read (bytes): a scene is a page of keys; an explicit ``particles`` list of the
#: 20,000 positions ``rho: kernel_sum`` takes at most is about 1 MB.
MAX_SCENE_BYTES = 4 * 2**20


def load_scene(path, overrides=()) -> dict:
    """Read a scene file, apply ``key.path=value`` overrides, validate and resolve it."""
    path = Path(path)
    if not path.is_file():
        what = "is a directory, not a scene file" if path.is_dir() else "does not exist"
        raise SceneError(f"scene file {str(path)!r} {what}")
    try:
        size = path.stat().st_size
        if size > MAX_SCENE_BYTES:
            raise SceneError(f"scene file {str(path)!r} holds {size} bytes, more than a scene needs (limit "
                             f"{MAX_SCENE_BYTES}, lmcb.engine.scene.MAX_SCENE_BYTES)")
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise SceneError(f"scene file {str(path)!r} is not UTF-8 text (byte {exc.start}: {exc.reason})") from None
    except OSError as exc:
        raise SceneError(f"scene file {str(path)!r} cannot be read: {exc.strerror or exc}") from None
    if "\x00" in text:
        raise SceneError(f"scene file {str(path)!r} is not a text file (it holds NUL bytes)")
    try:
        scene = load_yaml(text)
    except yaml.YAMLError as exc:
        raise SceneError(f"scene file {str(path)!r} is not valid YAML: {describe_error(exc)}") from None
    if not isinstance(scene, dict):
        raise SceneError(f"scene file {str(path)!r} must hold a mapping of keys to values")
    for item in overrides:
        key, value = parse_override(item) if isinstance(item, str) else item
        set_key(scene, key, value)
    return validate(scene)


def dump(scene: dict) -> str:
    """The resolved scene as YAML (what snapshots and records carry)."""
    return yaml.safe_dump(scene, sort_keys=False)


#: Keys that choose how a run is integrated, how long it runs or how it is described, not what it
#: models, and what a change of each means: a run may resume from a checkpoint under such a change
#: (``Run`` records it in record.json as ``integration_changes``, with the time it took effect). A
#: later ``t_end`` extends a run; an earlier one, not before the checkpoint, ends it there (as
#: Phantom's tmax). Any other difference refuses the resume.
RESUMABLE_KEYS = {"time.block_levels": "the run from here on is integrated differently",
                  "physics.viscosity.c_visc": "the run from here on takes viscous steps of another length",
                  "time.t_end": "the run now ends at the new time",
                  "description": "the scene is described differently (nothing it computes changes)"}


def resumable_changes(old_yaml: str, new_yaml: str) -> list | None:
    """The changes of ``RESUMABLE_KEYS`` from one resolved scene to another, as
    ``[{"key", "from", "to"}]``; None when the scenes differ in anything else.

    Both are resolved by today's schema first: a checkpoint written before a key with a default
    existed resumes under the code that added it, when the default is what it ran. A stored scene
    that is not valid today is not resumable (None)."""
    try:
        old = validate(load_yaml(old_yaml))
    except SceneError:
        return None
    new = validate(load_yaml(new_yaml))
    changes = []
    for dotted in RESUMABLE_KEYS:
        *sections, key = dotted.split(".")
        where_old, where_new = old, new
        for section in sections:
            where_old, where_new = where_old.setdefault(section, {}), where_new.get(section, {})
        before, after = where_old.get(key), where_new.get(key)
        if before != after:
            changes.append({"key": dotted, "from": before, "to": after})
            where_old[key] = after
    return changes if old == new else None
