"""Initial conditions of the verification scenes: one generator per ``initial_conditions.type``.

Each generator takes the resolved ``initial_conditions`` mapping and the scene's dimension
and returns the particle arrays (pos, vel, mass, h, rho, eint) as a dict. ``IC_SCHEMAS``
declares every generator's keys with type, description and default; the scene schema
enumerates it, so a scene can name only a generator that exists.
"""
from __future__ import annotations

import math

import numpy as np

STATE = {
    "type": "object", "additionalProperties": False, "required": ["rho", "p"],
    "properties": {
        "rho": {"type": "number", "exclusiveMinimum": 0.0, "description": "Density."},
        "p": {"type": "number", "exclusiveMinimum": 0.0, "description": "Pressure."},
        "v": {"type": "number", "default": 0.0, "description": "Velocity along x."},
    },
}


VECTOR = {"type": "array", "items": {"type": "number"}, "minItems": 1, "maxItems": 3}


def _schema(properties: dict, description: str) -> dict:
    return {"type": "object", "additionalProperties": False, "required": ["type"], "description": description,
            "properties": {"type": {"type": "string"}, **properties}}


IC_SCHEMAS = {
    "keplerian_ring": _schema({
        "tau0": {"type": "number", "exclusiveMinimum": 0.0, "default": 0.008,
                 "description": "Start at the Lynden-Bell & Pringle profile of this tau = 12 nu t / R0^2."},
        "nu": {"type": "number", "exclusiveMinimum": 0.0, "default": 1.0e-3,
               "description": "Kinematic viscosity used for the initial radial velocities (= physics.viscosity.nu_shear)."},
        "central_mass": {"type": "number", "exclusiveMinimum": 0.0, "default": 1.0, "description": "Point mass."},
        "ring_mass": {"type": "number", "exclusiveMinimum": 0.0, "default": 1.0e-3, "description": "Ring mass."},
        "r0": {"type": "number", "exclusiveMinimum": 0.0, "default": 1.0, "description": "Ring radius R0."},
        "r_min": {"type": "number", "exclusiveMinimum": 0.0, "default": 0.4, "description": "Inner edge of the sampled disc."},
        "r_max": {"type": "number", "exclusiveMinimum": 0.0, "default": 1.7, "description": "Outer edge."},
        "spacing": {"type": "number", "exclusiveMinimum": 0.0, "default": 0.02,
                    "description": "Particle spacing (rings of particles; masses follow Sigma)."},
        "h_factor": {"type": "number", "exclusiveMinimum": 0.0, "default": 1.2, "description": "h / spacing."},
        "eint": {"type": "number", "exclusiveMinimum": 0.0, "default": 1.0e-8,
                 "description": "Specific thermal energy (nearly pressure-free)."},
        "sampling": {"enum": ["grid", "equal_mass"], "default": "grid",
                     "description": "grid: rings `spacing` apart, particles `spacing` apart on them, masses "
                                    "m = Sigma x area (unequal); equal_mass: equal masses m = Sigma_peak spacing^2, "
                                    "rings and particles sqrt(m / Sigma(R)) apart, h = h_factor x that local "
                                    "spacing (for adaptive: asph)."},
        "mass_floor": {"type": "number", "exclusiveMinimum": 0.0, "exclusiveMaximum": 1.0, "default": 1.0e-3,
                       "description": "Drop particles lighter than this fraction of the heaviest: very light "
                                      "tracers among heavy neighbours are pushed around and cooled violently."},
    }, "A 2D ring around a point mass with the Lynden-Bell & Pringle surface density at tau0, Keplerian "
       "rotation plus the viscous radial drift: spreads under constant nu (SPEC §9)."),
    "empty": _schema({}, "No particles: the domain fills through injection (the binary scene)."),
    "shock_tube": _schema({
        "n_per_length": {"type": "integer", "minimum": 8, "default": 400,
                         "description": "Particles per unit length (equal spacing both sides)."},
        "x_lo": {"type": "number", "default": -1.0, "description": "Left end of the tube."},
        "x_hi": {"type": "number", "default": 1.0, "description": "Right end of the tube."},
        "x0": {"type": "number", "default": 0.0, "description": "Initial discontinuity."},
        "left": {**STATE, "default": {"rho": 1.0, "p": 1.0, "v": 0.0}},
        "right": {**STATE, "default": {"rho": 0.125, "p": 0.1, "v": 0.0}},
        "h_factor": {"type": "number", "exclusiveMinimum": 0.0, "default": 1.5,
                     "description": "h / particle spacing (constant h)."},
    }, "1D Riemann problem on equally spaced particles of unequal mass (m = rho dx), so that "
       "constant h resolves both states; with a periodic box the tube's ends form a second, "
       "mirrored discontinuity far from the first."),
    "sedov": _schema({
        "n_side": {"type": "integer", "minimum": 8, "default": 32, "description": "Lattice particles per side."},
        "box": {"type": "number", "exclusiveMinimum": 0.0, "default": 1.0, "description": "Side of the cubic box."},
        "rho": {"type": "number", "exclusiveMinimum": 0.0, "default": 1.0, "description": "Ambient density."},
        "p_ambient": {"type": "number", "exclusiveMinimum": 0.0, "default": 1e-6,
                      "description": "Ambient pressure (nearly zero: the similarity solution assumes 0)."},
        "energy": {"type": "number", "exclusiveMinimum": 0.0, "default": 1.0, "description": "Blast energy E."},
        "h_factor": {"type": "number", "exclusiveMinimum": 0.0, "default": 1.2,
                     "description": "h / lattice spacing (constant h)."},
        "r_inject": {"type": "number", "exclusiveMinimum": 0.0, "default": 2.0,
                     "description": "Radius of the energy deposit, in units of h (kernel-weighted)."},
    }, "Sedov-Taylor point blast in a uniform periodic cube (3D lattice centred on the origin)."),
    "blob": _schema({
        "n": {"type": "integer", "minimum": 8, "default": 2000, "description": "Number of particles."},
        "radius": {"type": "number", "exclusiveMinimum": 0.0, "default": 0.5, "description": "Sphere radius."},
        "mass": {"type": "number", "exclusiveMinimum": 0.0, "default": 1.0, "description": "Total mass."},
        "eint": {"type": "number", "exclusiveMinimum": 0.0, "default": 0.05,
                 "description": "Specific thermal energy."},
        "omega": {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3,
                  "default": [0.0, 0.0, 0.5], "description": "Rigid rotation vector."},
        "v_bulk": {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3,
                   "default": [0.1, 0.0, 0.0], "description": "Bulk velocity."},
        "centre": {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3,
                   "default": [0.0, 0.0, 0.0], "description": "Centre of the sphere."},
        "h_factor": {"type": "number", "exclusiveMinimum": 0.0, "default": 1.2,
                     "description": "h / mean particle spacing (constant h)."},
        "seed": {"type": "integer", "default": 1, "description": "Random seed of the positions."},
        "arrangement": {"enum": ["random", "lattice"], "default": "random",
                        "description": "Random positions, or a cubic lattice cut to the sphere (n is then "
                                       "approximate). Werf needs the lattice: random close pairs make its "
                                       "divergent kernel explode in the first step."},
    }, "Isolated uniform gas sphere (random positions) that rotates, drifts and expands into vacuum: "
       "a conservation test."),
    "particles": _schema({
        "pos": {"type": "array", "minItems": 1, "items": VECTOR,
                "description": "Positions, one [x(, y(, z))] per particle (missing components are 0)."},
        "vel": {"type": "array", "items": VECTOR, "default": [],
                "description": "Velocities, one per particle; empty = all at rest."},
        "mass": {"type": "number", "exclusiveMinimum": 0.0, "default": 1.0, "description": "Mass of each particle."},
        "h": {"type": "number", "exclusiveMinimum": 0.0, "default": 0.1, "description": "Smoothing length."},
        "rho": {"oneOf": [{"type": "number", "exclusiveMinimum": 0.0}, {"const": "kernel_sum"}], "default": 1.0,
                "description": "Initial density (continuity density starts from it; summation overwrites it), or "
                               "kernel_sum: sum_j m_j W(r_ij, h) with the scene's kernel (j = i included where the "
                               "kernel's self term is finite), so that a continuity density starts consistent with "
                               "the positions (a close Werf pair)."},
        "eint": {"type": "number", "exclusiveMinimum": 0.0, "default": 1.0, "description": "Specific thermal energy."},
        "lattice_n": {"type": "integer", "minimum": 0, "default": 0,
                      "description": "Also place a cubic (square, linear) lattice of this many particles per side, "
                                     "centred on the origin, with the same m, h, rho and eps; 0 = none."},
        "lattice_spacing": {"type": "number", "exclusiveMinimum": 0.0, "default": 0.1,
                            "description": "Spacing of that lattice."},
    }, "An explicit list of particles: the hand-made states of the stability suite (close pairs, an "
       "isolated particle, particles about to cross the domain's shells)."),
    "binary_ring": _schema({
        "radius": {"type": "number", "exclusiveMinimum": 0.0, "default": 0.2,
                   "description": "Ring radius about the primary [r0]."},
        "width": {"type": "number", "exclusiveMinimum": 0.0, "default": 0.06, "description": "Radial width [r0]."},
        "thickness": {"type": "number", "exclusiveMinimum": 0.0, "default": 0.02,
                      "description": "Full vertical thickness [r0]."},
        "spacing": {"type": "number", "exclusiveMinimum": 0.0, "default": 0.01,
                    "description": "Lattice spacing (cubic lattice cut to the ring's rectangular cross-section)."},
        "rho": {"type": "number", "exclusiveMinimum": 0.0, "default": 2.5e-13,
                "description": "Density [code units; the injected stream has 2.5e-15 = 1e-14 g cm-3 / 3.98]."},
        "eint": {"type": "number", "exclusiveMinimum": 0.0, "default": 3.1e-3,
                 "description": "Specific thermal energy [code units; 3.1e-3 is 1e4 K at gamma = 1.1, mu = 1]."},
        "h_factor": {"type": "number", "exclusiveMinimum": 0.0, "default": 1.0, "description": "h / spacing."},
        "primary_mass": {"type": "number", "exclusiveMinimum": 0.0, "exclusiveMaximum": 1.0, "default": 0.5,
                         "description": "M1 / (M1 + M2): sets the Keplerian speed sqrt(M1 / r) about the primary."},
    }, "A dense Keplerian ring about the primary, in the binary's co-rotating frame (Omega = 1, "
       "origin on the primary): the target the L1 stream hits in the stability suite."),
}


def shock_tube(ic: dict, dim: int, gamma: float) -> dict:
    """Equal-spacing particles with m = rho dx on [x_lo, x_hi), discontinuity at x0."""
    if dim != 1:
        raise ValueError(f"initial_conditions.type shock_tube is 1D only (dimension: {dim})")
    dx = 1.0 / ic["n_per_length"]
    x = np.arange(ic["x_lo"] + 0.5 * dx, ic["x_hi"], dx)
    left = x < ic["x0"]
    rho = np.where(left, ic["left"]["rho"], ic["right"]["rho"])
    p = np.where(left, ic["left"]["p"], ic["right"]["p"])
    v = np.where(left, ic["left"]["v"], ic["right"]["v"])
    n = x.size
    pos = np.zeros((n, 3))
    pos[:, 0] = x
    vel = np.zeros((n, 3))
    vel[:, 0] = v
    return {"pos": pos, "vel": vel, "mass": rho * dx, "h": np.full(n, ic["h_factor"] * dx), "rho": rho,
            "eint": p / ((gamma - 1.0) * rho)}


def sedov(ic: dict, dim: int, gamma: float) -> dict:
    """Cubic lattice in [-box/2, box/2)^3 with the blast energy in the central particles."""
    if dim != 3:
        raise ValueError(f"initial_conditions.type sedov is 3D only (dimension: {dim})")
    ns = ic["n_side"]
    side = ic["box"]
    dx = side / ns
    g = -0.5 * side + (np.arange(ns) + 0.5) * dx
    X, Y, Z = np.meshgrid(g, g, g, indexing="ij")
    pos = np.column_stack([X.ravel(), Y.ravel(), Z.ravel()])
    n = pos.shape[0]
    m = ic["rho"] * side**3 / n
    h = ic["h_factor"] * dx
    eint = np.full(n, ic["p_ambient"] / ((gamma - 1.0) * ic["rho"]))
    # Kernel-like (cubic) weights spread the energy over a few h, as SPH codes do: a single
    # hot particle would set a needlessly tiny first time step.
    r = np.linalg.norm(pos, axis=1) / (ic["r_inject"] * h / 2.0)
    w = np.where(r < 1, 1 - 1.5 * r**2 + 0.75 * r**3, np.where(r < 2, 0.25 * (2 - r) ** 3, 0.0))
    if w.sum() <= 0:
        raise ValueError("initial_conditions.r_inject: the deposit radius holds no particle")
    eint += ic["energy"] * w / (w.sum() * m)
    return {"pos": pos, "vel": np.zeros((n, 3)), "mass": np.full(n, m), "h": np.full(n, h),
            "rho": np.full(n, ic["rho"]), "eint": eint}


def blob(ic: dict, dim: int, gamma: float) -> dict:
    """Uniform random sphere (disc, segment) with rigid rotation and a bulk velocity."""
    rng = np.random.default_rng(ic["seed"])
    n = ic["n"]
    radius = ic["radius"]
    volume = {1: 2 * radius, 2: math.pi * radius**2, 3: 4.0 / 3.0 * math.pi * radius**3}[dim]
    if ic["arrangement"] == "lattice":
        spacing = (volume / n) ** (1.0 / dim)
        g = np.arange(-radius + 0.5 * spacing, radius, spacing)
        grids = np.meshgrid(*([g] * dim), indexing="ij")
        cand = np.column_stack([a.ravel() for a in grids])
        x = cand[np.linalg.norm(cand, axis=1) < radius]
        n = x.shape[0]
    else:
        pts = []
        while sum(len(p) for p in pts) < n:
            cand = rng.uniform(-radius, radius, size=(2 * n, dim))
            pts.append(cand[np.linalg.norm(cand, axis=1) < radius])
        x = np.concatenate(pts)[:n]
    pos = np.zeros((n, 3))
    pos[:, :dim] = x
    omega = np.asarray(ic["omega"], float)
    vel = np.cross(omega, pos) + np.asarray(ic["v_bulk"], float)
    vel[:, dim:] = 0.0
    pos[:, :dim] += np.asarray(ic["centre"], float)[:dim]
    spacing = (volume / n) ** (1.0 / dim)
    rho = ic["mass"] / volume
    return {"pos": pos, "vel": vel, "mass": np.full(n, ic["mass"] / n), "h": np.full(n, ic["h_factor"] * spacing),
            "rho": np.full(n, rho), "eint": np.full(n, ic["eint"])}


def keplerian_ring(ic: dict, dim: int, gamma: float) -> dict:
    """Concentric rings of particles, equally spaced, masses m = Sigma(R, tau0) x area per particle."""
    from lmcb.exact.lbp import radial_velocity, surface_density

    if dim != 2:
        raise ValueError(f"initial_conditions.type keplerian_ring is 2D only (dimension: {dim})")
    d = ic["spacing"]
    if ic["sampling"] == "equal_mass":
        return _keplerian_ring_equal_mass(ic, gamma)
    radii = np.arange(ic["r_min"] + 0.5 * d, ic["r_max"], d)
    pos, vel, mass = [], [], []
    for r in radii:
        k = max(int(round(2 * math.pi * r / d)), 3)
        phi = (np.arange(k) + 0.5 * (len(pos) % 2)) * 2 * math.pi / k
        sigma = ic["ring_mass"] * surface_density(r, ic["tau0"], 1.0, ic["r0"])
        m = sigma * 2 * math.pi * r * d / k
        v_phi = math.sqrt(ic["central_mass"] / r)
        v_r = float(radial_velocity(r, ic["tau0"], ic["nu"], ic["r0"]))
        c, s = np.cos(phi), np.sin(phi)
        pos.append(np.column_stack([r * c, r * s, np.zeros(k)]))
        vel.append(np.column_stack([v_r * c - v_phi * s, v_r * s + v_phi * c, np.zeros(k)]))
        mass.append(np.full(k, m))
    pos, vel, mass = np.concatenate(pos), np.concatenate(vel), np.concatenate(mass)
    keep = mass > ic["mass_floor"] * mass.max()
    n = int(keep.sum())
    rho = mass[keep] / d**2  # the 2D density is the surface density
    return {"pos": pos[keep], "vel": vel[keep], "mass": mass[keep], "h": np.full(n, ic["h_factor"] * d),
            "rho": rho, "eint": np.full(n, ic["eint"])}


def _ring_v_phi(ic: dict, r: float, gamma: float) -> float:
    """Keplerian plus the pressure support of the ring at constant eps: v^2 = M/R + R (gamma - 1) eps dln Sigma/dR."""
    from lmcb.exact.lbp import surface_density

    dr = 1e-5 * r
    dlns = (math.log(surface_density(r + dr, ic["tau0"], 1.0, ic["r0"]))
            - math.log(surface_density(r - dr, ic["tau0"], 1.0, ic["r0"]))) / (2 * dr)
    return math.sqrt(max(ic["central_mass"] / r + r * (gamma - 1.0) * ic["eint"] * dlns, 0.0))


def _keplerian_ring_equal_mass(ic: dict, gamma: float) -> dict:
    """Equal-mass rings: annuli of width s(R) = sqrt(m / Sigma(R)) holding round(annulus mass / m) particles.

    m = Sigma_peak spacing^2, so the peak is sampled at ``spacing`` and the wings more sparsely, down to
    Sigma = mass_floor x peak. Each ring sits at its annulus's mass-weighted radius with the annulus's
    mass shared equally (masses equal to within the rounding of the particle count, a few per cent at the
    sparsest rings); h = h_factor s(R), rho = Sigma(R).
    """
    from scipy.integrate import quad

    from lmcb.exact.lbp import radial_velocity, surface_density

    tau0, r0, nu = ic["tau0"], ic["r0"], ic["nu"]

    def sigma(r):
        return ic["ring_mass"] * surface_density(r, tau0, 1.0, r0)

    grid = np.linspace(ic["r_min"], ic["r_max"], 20001)
    sig = sigma(grid)
    peak = sig.max()
    inside = grid[sig >= ic["mass_floor"] * peak]
    lo, hi = inside[0], inside[-1]
    m_target = peak * ic["spacing"] ** 2
    pos, vel, mass, hs, rhos = [], [], [], [], []
    a = lo
    while a < hi:
        width = math.sqrt(m_target / sigma(a))
        width = math.sqrt(m_target / sigma(min(a + 0.5 * width, hi)))  # centred estimate
        b = min(a + width, hi)
        if hi - b < 0.5 * width:  # no sliver at the outer edge
            b = hi
        m_ring = quad(lambda r: 2 * math.pi * r * sigma(r), a, b)[0]
        r = quad(lambda r: 2 * math.pi * r * r * sigma(r), a, b)[0] / m_ring
        k = max(int(round(m_ring / m_target)), 1)
        phi = (np.arange(k) + 0.5 * (len(pos) % 2)) * 2 * math.pi / k
        v_phi = _ring_v_phi(ic, r, gamma)
        v_r = float(radial_velocity(r, tau0, nu, r0))
        c, s_ = np.cos(phi), np.sin(phi)
        pos.append(np.column_stack([r * c, r * s_, np.zeros(k)]))
        vel.append(np.column_stack([v_r * c - v_phi * s_, v_r * s_ + v_phi * c, np.zeros(k)]))
        mass.append(np.full(k, m_ring / k))
        local = math.sqrt(m_ring / k / sigma(r))
        hs.append(np.full(k, ic["h_factor"] * local))
        rhos.append(np.full(k, sigma(r)))
        a = b
    pos, vel, mass = np.concatenate(pos), np.concatenate(vel), np.concatenate(mass)
    n = mass.size
    return {"pos": pos, "vel": vel, "mass": mass, "h": np.concatenate(hs), "rho": np.concatenate(rhos),
            "eint": np.full(n, ic["eint"])}


def empty(ic: dict, dim: int, gamma: float) -> dict:
    """No particles at all (the binary's domain starts empty and fills from L1)."""
    return {"pos": np.zeros((0, 3)), "vel": np.zeros((0, 3)), "mass": np.zeros(0), "h": np.zeros(0),
            "rho": np.zeros(0), "eint": np.zeros(0)}


def particles(ic: dict, dim: int, gamma: float) -> dict:
    """The listed particles (then an optional lattice at rest), equal m, h, rho and eps."""
    listed = len(ic["pos"])
    if ic["vel"] and len(ic["vel"]) != listed:
        raise ValueError(f"vel lists {len(ic['vel'])} velocities for {listed} positions")
    k, d = ic["lattice_n"], ic["lattice_spacing"]
    g = (np.arange(k) - 0.5 * (k - 1)) * d
    lattice = np.column_stack([a.ravel() for a in np.meshgrid(*([g] * dim), indexing="ij")]) if k else np.zeros((0, dim))
    n = listed + lattice.shape[0]
    pos, vel = np.zeros((n, 3)), np.zeros((n, 3))
    for i, x in enumerate(ic["pos"]):
        pos[i, : len(x)] = x
    for i, v in enumerate(ic["vel"]):
        vel[i, : len(v)] = v
    if np.any(pos[:, dim:] != 0.0) or np.any(vel[:, dim:] != 0.0):
        raise ValueError(f"pos/vel have components beyond dimension {dim}")
    pos[listed:, :dim] = lattice
    rho = 1.0 if ic["rho"] == "kernel_sum" else ic["rho"]  # kernel_sum: lmcb.engine.assemble.particles_from_scene
    return {"pos": pos, "vel": vel, "mass": np.full(n, ic["mass"]), "h": np.full(n, ic["h"]),
            "rho": np.full(n, rho), "eint": np.full(n, ic["eint"])}


def kernel_sum_density(pos, mass, h, kernel, dim: int) -> np.ndarray:
    """rho_i = sum_j m_j W(|r_i - r_j|, h_i) (A.8; j = i only where W(0) is finite). Brute force: small sets."""
    n = pos.shape[0]
    if n > 20000:
        raise ValueError(f"rho: kernel_sum is for small explicit sets (got {n} particles; at most 20000)")
    rho = np.empty(n)
    for i in range(n):
        r = np.linalg.norm(pos - pos[i], axis=1)
        w = kernel.w(np.where(r > 0, r, 1.0), h[i], dim) * (r > 0)
        if kernel.finite_self_term:
            w[i] = kernel.w(0.0, h[i], dim)
        rho[i] = np.sum(mass * w)
    return rho


def binary_ring(ic: dict, dim: int, gamma: float) -> dict:
    """Lattice ring |R - radius| < width/2, |z| < thickness/2; v = (sqrt(M1/R) - Omega R) phi-hat, Omega = 1."""
    if dim != 3:
        raise ValueError(f"initial_conditions.type binary_ring is 3D only (dimension: {dim})")
    d = ic["spacing"]
    r_out = ic["radius"] + 0.5 * ic["width"]
    g = np.arange(-r_out + 0.5 * d, r_out, d)
    gz = np.arange(-0.5 * ic["thickness"] + 0.5 * d, 0.5 * ic["thickness"], d)
    if gz.size == 0:
        gz = np.zeros(1)
    X, Y, Z = np.meshgrid(g, g, gz, indexing="ij")
    pos = np.column_stack([X.ravel(), Y.ravel(), Z.ravel()])
    cyl = np.hypot(pos[:, 0], pos[:, 1])
    pos = pos[np.abs(cyl - ic["radius"]) < 0.5 * ic["width"]]
    cyl = np.hypot(pos[:, 0], pos[:, 1])
    n = pos.shape[0]
    if n == 0:
        raise ValueError("binary_ring: spacing is too coarse for the ring's cross-section (no particle)")
    v_phi = np.sqrt(ic["primary_mass"] / cyl) - cyl  # Keplerian about the primary, seen co-rotating (Omega = 1)
    vel = np.column_stack([-v_phi * pos[:, 1] / cyl, v_phi * pos[:, 0] / cyl, np.zeros(n)])
    return {"pos": pos, "vel": vel, "mass": np.full(n, ic["rho"] * d**3), "h": np.full(n, ic["h_factor"] * d),
            "rho": np.full(n, ic["rho"]), "eint": np.full(n, ic["eint"])}


GENERATORS = {"shock_tube": shock_tube, "sedov": sedov, "blob": blob, "empty": empty,
              "keplerian_ring": keplerian_ring, "particles": particles, "binary_ring": binary_ring}
#: Dimensions each generator supports (checked when a scene is validated).
IC_DIMENSIONS = {"shock_tube": (1,), "sedov": (3,), "blob": (1, 2, 3), "empty": (2, 3), "keplerian_ring": (2,),
                 "particles": (1, 2, 3), "binary_ring": (3,)}
assert set(GENERATORS) == set(IC_SCHEMAS) == set(IC_DIMENSIONS)


def particle_count(ic: dict, dim: int) -> float:
    """An upper bound of the rows a generator allocates (its particles, or the lattice it cuts them
    from), computed from the parameters alone: ``lmcb.engine.limits`` refuses a scene whose arrays
    would not fit before anything is allocated. A float: a careless ``n_side`` overflows nothing."""
    kind = ic["type"]
    if kind == "shock_tube":
        return abs(float(ic["x_hi"]) - float(ic["x_lo"])) * float(ic["n_per_length"]) + 1.0
    if kind == "sedov":
        return float(ic["n_side"]) ** 3
    if kind == "blob":  # a lattice candidate grid spans the sphere's bounding cube: (2r)^d / spacing^d
        return float(ic["n"]) * (2.0 ** dim if ic["arrangement"] == "lattice" else 1.0)
    if kind == "empty":
        return 0.0
    if kind == "keplerian_ring":  # rings `spacing` apart holding >= 3 particles each, <= area / spacing^2 in all
        d, lo, hi = float(ic["spacing"]), float(ic["r_min"]), float(ic["r_max"])
        return math.pi * abs(hi * hi - lo * lo) / d**2 + 3.0 * abs(hi - lo) / d + 3.0
    if kind == "particles":
        return float(len(ic["pos"])) + float(ic["lattice_n"]) ** dim
    if kind == "binary_ring":  # the lattice of the ring's bounding box before the cut
        d = float(ic["spacing"])
        side = (2.0 * float(ic["radius"]) + float(ic["width"])) / d + 1.0
        return side * side * max(float(ic["thickness"]) / d + 1.0, 1.0)
    raise KeyError(kind)


def make_initial_conditions(ic: dict, dim: int, gamma: float) -> dict:
    """Particle arrays of a resolved ``initial_conditions`` mapping."""
    return GENERATORS[ic["type"]](ic, dim, gamma)
