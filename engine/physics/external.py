"""External field of the binary in the co-rotating frame (SPEC §1).

Origin on the primary (mass M1), secondary (M2) at r2 = (d, 0, 0), rotation Omega about z:

    f = -M1 r/|r|^3 - M2 (r - r2)/|r - r2|^3 - 2 Omega x v - Omega x (Omega x (r - r_cm)),

r_cm = (M2 d / (M1 + M2), 0, 0). The primary is at rest in this frame, so no other fictitious
force appears. ``roche_acceleration`` adds the position-dependent part (gravity and the
centrifugal term); the Coriolis term is handled by the integrator, which applies it
trapezoidally (explicit in the first kick, implicit in the second: ``lmcb.engine.integrate``),
so that it does no work and the Jacobi constant is conserved.

The Roche effective potential Phi = -M1/|r| - M2/|r - r2| - Omega^2 [(x - x_cm)^2 + y^2]/2
is used for energy diagnostics and for the definition of the primary's lobe.
"""
import math

from numba import njit, prange

from lmcb.engine.jitopts import PRANGE


@njit(cache=True, **PRANGE)
def roche_acceleration(pos, rows, m1, m2, separation, omega, acc):
    """Add gravity of both stars and the centrifugal acceleration to ``acc`` at the particles ``rows``."""
    x_cm = m2 * separation / (m1 + m2)
    w2 = omega * omega
    for a in prange(rows.shape[0]):
        i = rows[a]
        x, y, z = pos[i, 0], pos[i, 1], pos[i, 2]
        r2 = x * x + y * y + z * z
        r3 = r2 * math.sqrt(r2)
        dx2 = x - separation
        s2 = dx2 * dx2 + y * y + z * z
        s3 = s2 * math.sqrt(s2)
        acc[i, 0] += -m1 * x / r3 - m2 * dx2 / s3 + w2 * (x - x_cm)
        acc[i, 1] += -m1 * y / r3 - m2 * y / s3 + w2 * y
        acc[i, 2] += -m1 * z / r3 - m2 * z / s3


@njit(cache=True, **PRANGE)
def add_coriolis(vel, n, omega, acc):
    """Add the Coriolis acceleration -2 Omega x v (Omega along z) to ``acc``."""
    for i in prange(n):
        acc[i, 0] += 2.0 * omega * vel[i, 1]
        acc[i, 1] -= 2.0 * omega * vel[i, 0]


@njit(cache=True)
def roche_potential(x, y, z, m1, m2, separation, omega):
    """Roche effective potential Phi at one point (SPEC §1)."""
    x_cm = m2 * separation / (m1 + m2)
    r = math.sqrt(x * x + y * y + z * z)
    s = math.sqrt((x - separation) ** 2 + y * y + z * z)
    return -m1 / r - m2 / s - 0.5 * omega * omega * ((x - x_cm) ** 2 + y * y)


@njit(cache=True, **PRANGE)
def roche_potential_array(pos, n, m1, m2, separation, omega, out):
    """Phi at every particle."""
    for i in prange(n):
        out[i] = roche_potential(pos[i, 0], pos[i, 1], pos[i, 2], m1, m2, separation, omega)


@njit(cache=True, **PRANGE)
def point_mass_acceleration(pos, rows, m, acc):
    """Add the gravity of a point mass m at the origin, in an inertial frame (the Keplerian ring), at ``rows``."""
    for a in prange(rows.shape[0]):
        i = rows[a]
        x, y, z = pos[i, 0], pos[i, 1], pos[i, 2]
        r2 = x * x + y * y + z * z
        f = -m / (r2 * math.sqrt(r2))
        acc[i, 0] += f * x
        acc[i, 1] += f * y
        acc[i, 2] += f * z


@njit(cache=True, **PRANGE)
def orbital_timestep(pos, n, m1, m2, separation, c_force):
    """Smallest C_f sqrt(r_k^3 / (G M_k)) = C_f / Omega_K over both stars (M2 = 0: a point mass).

    The force step C_f sqrt(h / |a|) resolves the SPH forces on the scale h; an orbit of radius
    r about a star needs r in its place. With h <= r the force step is the shorter one, but
    ASPH lets h grow to h_max = 0.1 next to the primary (R_in = 0.01), where the force step then
    allowed a tenth of an orbit per step: measured on the quick W2 ASPH binary (gamma = 1.1),
    the energy budget opened by 1900 %.
    """
    best = math.inf
    for i in prange(n):
        best = min(best, _orbital_dt(pos, i, m1, m2, separation, c_force))
    return best


@njit(cache=True, **PRANGE)
def orbital_timesteps(pos, rows, m1, m2, separation, c_force, out):
    """out[a] = min(out[a], C_f / Omega_K of ``orbital_timestep``) for particle rows[a] (block steps
    need them one by one)."""
    for a in prange(rows.shape[0]):
        out[a] = min(out[a], _orbital_dt(pos, rows[a], m1, m2, separation, c_force))


@njit(cache=True, inline="always")
def _orbital_dt(pos, i, m1, m2, separation, c_force):
    x, y, z = pos[i, 0], pos[i, 1], pos[i, 2]
    r2 = x * x + y * y + z * z
    dt = c_force * math.sqrt(r2 * math.sqrt(r2) / m1)
    if m2 > 0.0:
        dx = x - separation
        s2 = dx * dx + y * y + z * z
        dt = min(dt, c_force * math.sqrt(s2 * math.sqrt(s2) / m2))
    return dt
