"""The pair loops of one SPH step, written once and specialised per scene at compile time.

This file is a template: ``engine.variants`` copies it into a module of its own for each
combination of effects a scene asks for, replacing only the block between the
``variant-header`` markers with that scene's constants. numba freezes module globals as
compile-time constants, so ``if DISSIPATION == AV:`` is decided by the compiler and an
effect that is off leaves no code behind; each generated module is an ordinary file, so
``cache=True`` works across processes (closures and function arguments do not cache,
docs/design.md). The header below is the default variant (3D cubic, summation density,
``av``) and keeps this file importable and testable as it stands.

Sign conventions (SPEC §3): r_ij = r_i - r_j, v_ij = v_i - v_j,
grad_i W_ij = (dW/dr)(r_ij, h_ij) r_ij / r_ij, h_ij = (h_i + h_j)/2 (C.7).

References
----------
Lanzafame (2024), Eqs. A.8-A.10, B.1-B.4; SPEC §3-4.
"""
import math

from numba import njit, prange

from engine.jitopts import FASTMATH
from engine.physics.dissipation import av_eta

# Values of the DISSIPATION constant.
NONE = 0
AV = 1

# <variant-header>
from engine.kernels import cubic_f as kernel_f, cubic_df as kernel_df  # noqa: E402,F401
DIM = 3
KERNEL_NORM = 0.3183098861837907
SELF_TERM = True
PERIODIC = False
CONSTANT_H = False
CONTINUITY = False
DISSIPATION = AV
CURL = True
COUNT_EFFECTS = False
# </variant-header>


@njit(cache=True, fastmath=FASTMATH, inline="always")
def _wrap(d, box):
    """Minimum-image separation along one axis (compiled away when not periodic)."""
    if PERIODIC and box > 0.0:
        return d - box * math.floor(d / box + 0.5)
    return d


@njit(parallel=True, cache=True, fastmath=FASTMATH)
def density_summation(pos, mass, h, nbr, nnb, n, box, qmin, rho):
    """Density by summation, rho_i = sum_j m_j W(r_ij, h_ij) (A.8), self term included
    when the kernel has a finite one (SPEC §2)."""
    bx, by, bz = box[0], box[1], box[2]
    for i in prange(n):
        xi, yi, zi = pos[i, 0], pos[i, 1], pos[i, 2]
        hi = h[i]
        acc = 0.0
        if SELF_TERM:
            acc = mass[i] * kernel_f(0.0) / hi**DIM
        for k in range(nnb[i]):
            j = nbr[i, k]
            dx = _wrap(xi - pos[j, 0], bx)
            dy = _wrap(yi - pos[j, 1], by)
            dz = _wrap(zi - pos[j, 2], bz)
            r = math.sqrt(dx * dx + dy * dy + dz * dz)
            if CONSTANT_H:
                hinv = 1.0 / hi
            else:
                hinv = 2.0 / (hi + h[j])
            q = max(r * hinv, qmin)
            acc += mass[j] * kernel_f(q) * hinv**DIM
        rho[i] = KERNEL_NORM * acc


@njit(parallel=True, cache=True, fastmath=FASTMATH)
def forces(pos, vel, mass, h, rho, pres, cs, nbr, nnb, n, box, qmin, alpha, beta, xi_frac,
           acc, deint, drho, divv, curlv, vsig, hdt, counters):
    """Pressure forces, thermal energy, continuity rate, div v, curl v and signal speeds.

    Momentum (A.10) and thermal energy (SPEC §3 [decision]) with the dissipative pressure
    p*_i = p_i (1 + eta_ij) of B.2:

        dv_i/dt   = - sum_j m_j (p_i/rho_i^2 + p_j/rho_j^2)(1 + eta_ij) grad_i W_ij
        deps_i/dt = sum_j m_j [p_i/rho_i^2 + eta_ij (p_i/rho_i^2 + p_j/rho_j^2)/2] v_ij . grad_i W_ij
        drho_i/dt = sum_j m_j v_ij . grad_i W_ij                                   (A.9)
        div v_i   = -(1/rho_i) sum_j m_j v_ij . grad_i W_ij
        curl v_i  = -(1/rho_i) sum_j m_j v_ij x grad_i W_ij

    Momentum and sum m (eps + v^2/2) are conserved to round-off. The reversible part of the
    energy equation is the standard p_i/rho_i^2 form, not SPEC §3's symmetric half-half split:
    both conserve energy exactly with this momentum equation, but the symmetric split charges
    half of a hot particle's pdV work to its cold neighbour, whose eps then turns negative in a
    blast (measured: the Sedov scene fails at step 8). docs/physics.md records the departure.
    The dissipative part is split evenly and heats both particles of an approaching pair. The signal speed of a pair is c_ij sqrt(1 + eta_ij) plus the approach speed,
    the effective sound speed of the pressure p (1 + eta) seen by an approaching pair.

    ``hdt`` is the length the time-step limits use: h_i, or, for a kernel that diverges at
    r = 0 (Werf), the nearest neighbour's distance when it is closer (floored at q_min h_i):
    such a kernel has no scale below h, and a close pair's forces change on the scale of
    its separation.
    """
    bx, by, bz = box[0], box[1], box[2]
    for i in prange(n):
        xi, yi, zi = pos[i, 0], pos[i, 1], pos[i, 2]
        vxi, vyi, vzi = vel[i, 0], vel[i, 1], vel[i, 2]
        hi = h[i]
        rhoi = rho[i]
        ci = cs[i]
        pri = pres[i] / (rhoi * rhoi)
        ax = 0.0
        ay = 0.0
        az = 0.0
        de = 0.0
        dv = 0.0
        cx = 0.0
        cy = 0.0
        cz = 0.0
        vmax = ci
        rmin = hi
        for k in range(nnb[i]):
            j = nbr[i, k]
            dx = _wrap(xi - pos[j, 0], bx)
            dy = _wrap(yi - pos[j, 1], by)
            dz = _wrap(zi - pos[j, 2], bz)
            r2 = dx * dx + dy * dy + dz * dz
            r = math.sqrt(r2)
            if CONSTANT_H:
                hij = hi
            else:
                hij = 0.5 * (hi + h[j])
            hinv = 1.0 / hij
            q = max(r * hinv, qmin)
            # dW/dr / r; coincident particles (r = 0) get no force, not 0/0.
            dwdr_r = KERNEL_NORM * kernel_df(q) * hinv ** (DIM + 1) / max(r, 1e-300)
            wx = vxi - vel[j, 0]
            wy = vyi - vel[j, 1]
            wz = vzi - vel[j, 2]
            vr = wx * dx + wy * dy + wz * dz
            mj = mass[j]
            rhoj = rho[j]
            cij = 0.5 * (ci + cs[j])
            eta = 0.0
            if DISSIPATION == AV:
                eta = av_eta(vr, r2, hij, cij, alpha, beta, xi_frac)
                if COUNT_EFFECTS:
                    counters[i, 0] += 1
            prj = pres[j] / (rhoj * rhoj)
            f = mj * (pri + prj) * (1.0 + eta) * dwdr_r
            ax -= f * dx
            ay -= f * dy
            az -= f * dz
            s = mj * vr * dwdr_r
            de += (pri + 0.5 * eta * (pri + prj)) * s
            dv += s
            if CURL:
                # v_ij x r_ij, times m_j (dW/dr)/r
                cx += mj * (wy * dz - wz * dy) * dwdr_r
                cy += mj * (wz * dx - wx * dz) * dwdr_r
                cz += mj * (wx * dy - wy * dx) * dwdr_r
            if not SELF_TERM:
                rmin = min(rmin, r)
            approach = -vr / max(r, 1e-300) if vr < 0.0 else 0.0
            vmax = max(vmax, cij * math.sqrt(1.0 + eta) + approach)
        acc[i, 0] = ax
        acc[i, 1] = ay
        acc[i, 2] = az
        deint[i] = de
        if CONTINUITY:
            drho[i] = dv
        divv[i] = -dv / rhoi
        if CURL:
            curlv[i, 0] = -cx / rhoi
            curlv[i, 1] = -cy / rhoi
            curlv[i, 2] = -cz / rhoi
        vsig[i] = vmax
        hdt[i] = max(rmin, qmin * hi)
