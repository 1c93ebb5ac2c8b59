"""The paper's reformulated EoS, dissipation inside the pressure (B.41-B.42, SPEC §4).

    p*_i = (rho_i / gamma) c_i^2 (1 - C_i x_i)^2 = p_i (1 - C_i x_i)^2,
    x_i = n_i^(-1/d) (div v)_i / (3 c_i),      C_i = (K / pi) arccot(R x_i),  arccot in (0, pi),

with n_i = rho_i / m_i the particle number density (n^(-1/d) the particle spacing; n^(-1/3)
in 3D as the paper writes). C -> K in compression and -> 0 in expansion. **[decision]** the
damping acts only where the flow is compressed, p* = p for div v >= 0: with R = 1e3 the
formula alone would leave C x -> K/(pi R) = 0.64 in a strong expansion and cut the pressure
by (1 - 0.64)^2 there, which the paper's "dissipation working only whenever local flow
compressions are effective" (§3.1) excludes. The Courant signal speed is c_i (1 - C_i x_i).
"""
import math

import numpy as np
from numba import njit, prange

from lmcb.engine.jitopts import PRANGE
from lmcb.engine.physics.terms import Dissipation, Param, register
from lmcb.engine.units import UnitSystem


@njit(cache=True)
def damping_factor(x, k, r):
    """1 - C x with C = (K/pi) arccot(R x), arccot(y) = pi/2 - atan(y) in (0, pi)."""
    c = k / math.pi * (0.5 * math.pi - math.atan(r * x))
    return 1.0 - c * x


@njit(cache=True, **PRANGE)
def damped_pressure(rho, mass, pres, cs, divv, n, dim, k, r, count_mass, exrho2, cstar):
    """Excess (p* - p)/rho^2 and damped signal speed c (1 - C x) of every particle.

    ``count_mass``: the mass of what n counts (n = rho / count_mass); 0 counts SPH particles
    (n_i = rho_i / m_i, SPEC §4), mu / N_A in code units the gas's molecules.
    """
    for i in prange(n):
        if divv[i] >= 0.0 or cs[i] <= 0.0:
            exrho2[i] = 0.0
            cstar[i] = cs[i]
            continue
        spacing = ((mass[i] if count_mass <= 0.0 else count_mass) / rho[i]) ** (1.0 / dim)
        x = spacing * divv[i] / (3.0 * cs[i])
        g = damping_factor(x, k, r)
        exrho2[i] = pres[i] * (g * g - 1.0) / (rho[i] * rho[i])
        cstar[i] = cs[i] * g


def _count_mass(scene):
    """``eos_count_mass`` of the scene: 0 for SPH particles, mu / N_A / M0 for molecules."""
    if scene["physics"]["eos_damping"]["number_density"] == "particles":
        return {"eos_count_mass": 0.0}
    b = scene["binary"]
    return {"eos_count_mass": UnitSystem(b["m1_msun"], b["m2_msun"], b["separation_cm"]).molecule_mass(
        scene["physics"]["mu"])}


def _check(scene):
    if scene["physics"]["eos_damping"]["number_density"] == "molecules" and "binary" not in scene:
        return ("physics.eos_damping.number_density: 'molecules' needs the `binary` section (its units turn rho "
                "into a molecular number density)")
    return None


def _prepare(scheme, p, rho):
    # B.41 from the div v of this evaluation (an extra pair pass; lagged, the stiff damping
    # overshoots: lmcb.engine.step_loops.velocity_divergence).
    ph = scheme.physics
    scheme._divergence(p, p.vpred, rho, p.divv)
    damped_pressure(rho, p.mass, p.pres, p.cs, p.divv, p.n, ph.dim, ph.eos_k, ph.eos_r, ph.eos_count_mass,
                    p.exrho2, p.cstar)
    return p.cstar, scheme._empty


def _damped_rows(p, rows):
    # the damping acts (c* > c) where the flow compresses: there its limit can fall within a step
    return p.cstar[rows] > p.cs[rows]


register(Dissipation(
    "eos_damping", "EOS_DAMPING", "the damped EoS (B.41-B.42)",
    block="eos_damping", block_description="Damped EoS (B.41-B.42).",
    params=(Param("eos_k", "k", 2.0e3, {"type": "number", "minimum": 0.0, "description": "K (paper §3.1: 2e3)."}),
            Param("eos_r", "r", 1.0e3, {"type": "number", "exclusiveMinimum": 0.0,
                                        "description": "R >> 1 of arccot(R x) (SPEC [decision]: 1e3)."}),
            Param("eos_approach", "approach", 0.0, {
                "type": "number", "minimum": 0.0,
                "description": "0 (the paper's reading): a pair takes the excess whenever it approaches, a "
                               "switch that jumps as v_ij . r_ij changes sign; a > 0: in proportion to its "
                               "approach speed -v_ij . r_ij / |r_ij| up to a c_ij, continuous in v (docs/physics.md)."}),
            Param(None, "number_density", "particles", {
                "enum": ["particles", "molecules"],
                "description": "n of x = n^(-1/3) div v / (3c) (B.41): `particles`, the SPH particle number "
                               "density rho/m (SPEC §4), or `molecules`, the gas's own rho N_A / mu (needs `binary` "
                               "for the units; docs/physics.md, the calibration)."}),
            Param("eos_count_mass", None, 0.0, {
                "type": "number", "minimum": 0.0,
                "description": "Mass of what B.41's n counts, in code mass (derived from number_density): 0 for "
                               "the SPH particle (n = rho/m_i), mu / N_A / M0 for the gas's molecules."})),
    fields={"exrho2": (np.float64, 1, "(p* - p)/rho^2 of the damped EoS (eos_damping only) [p0/rho0^2]"),
            "cstar": (np.float64, 1, "damped signal speed c (1 - C x) (eos_damping only) [v0]")},
    stiff=True, block_steps=True, stiff_rows=_damped_rows, check=_check, derive=_count_mass, prepare=_prepare))
