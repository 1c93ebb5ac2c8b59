"""The force loop, gathered: each particle sums its pairs from its own side.

Momentum (A.10) and thermal energy (SPEC §3) with the dissipative pressure of §4,
pr = p/rho^2 and ex = (p* - p)/rho^2 (``prho2``, ``exrho2``; ex exists for eos_damping):

    dv_i/dt   = - sum_j m_j [(pr_i + pr_j)(1 + eta_ij) + xi_ij] grad_i W_ij
    deps_i/dt = sum_j m_j [pr_i + (eta_ij (pr_i + pr_j) + xi_ij)/2] v_ij . grad_i W_ij,
    xi_ij = ex_i + ex_j if v_ij . r_ij < 0 else 0
    drho_i/dt = sum_j m_j v_ij . grad_i W_ij                                   (A.9)
    div v_i   = -(1/rho_i) sum_j m_j v_ij . grad_i W_ij
    curl v_i  = -(1/rho_i) sum_j m_j v_ij x grad_i W_ij

Momentum and sum m (eps + v^2/2) are conserved to round-off. The reversible part of the
energy equation is the standard p_i/rho_i^2 form, not SPEC §3's symmetric half-half split:
both conserve energy exactly with this momentum equation, but the symmetric split charges
half of a hot particle's pdV work to its cold neighbour, whose eps then turns negative in a
blast (measured: the Sedov scene fails at step 8). docs/physics.md records the departure.
The dissipative part is split evenly and heats both particles of an approaching pair: eta_ij = 0
unless v_ij . r_ij < 0, and the damped EoS's excess ex = (p* - p)/rho^2 enters a pair only when it
approaches (xi_ij), so it never turns heat into kinetic energy. Applied in every pair, a compressed
particle's excess (up to (1 + K|x|)^2 ~ 1e6 times p, lagged one step) did expansion work on
receding neighbours out of thermal energy: shared evenly, it drained an expanding neighbour
(binary, quick profile, t = 0.558: deps = -0.86 held while eps fell to 3e-10, a Zeno collapse
of the cooling limit); charged to the compressed particle itself, it drove that particle's eps
negative in one step once its own excess had pushed its neighbours apart (t = 18.527).

With REFINE (A.37, A.39; SPEC §5) div v is Shepard-normalised, div v_i = -(1/S_i) sum_j V_j v_ij .
grad_i W_ij with V_j = m_j/rho_j, deps_i/dt = -(p_i/rho_i) div v_i, and the dissipative part keeps
the symmetric form (a difference form would cancel it). The reversible force is, with
REFINE_CONSERVATIVE (the default), that energy equation's partner,

    dv_i/dt = -(1/rho_i) sum_j V_j (p_i/S_i + p_j/S_j) grad_i W_ij,

for which sum_i m_i (v_i . dv_i/dt + deps_i/dt) and sum_i m_i dv_i/dt vanish pair by pair, the S_j
coming from ``shepard_sums`` before the loop; otherwise A.39's Shepard-normalised difference
gradient, dv_i/dt = -(1/rho_i) sum_j V_j (p_j - p_i) grad_i W_ij / S_i, which conserves neither
(SPEC §5: the drift is reported) and creates energy wherever sum_j V_j grad_i W_ij != 0
(docs/physics.md). S_i = sum_j (m_j/rho_j) W_ij runs over j = 1..N
as A.37 writes it, i included: V_i W(0) for a kernel with a finite self term, and for Werf,
whose W(0) diverges, its weight inside the particle's own volume V_i = m_i/rho_i, erf(a_i/h)
(``lmcb.engine.kernels.erf_self_weight``). Without it a Werf particle whose neighbours sit in the
kernel's Gaussian tail has S_i -> 0, and the normalisation turns the tail's vanishing
contributions into full-strength gradients (docs/physics.md: the binary's time-step collapse).

With XSPH (A.18-A.19) ``xsph_dv`` = sum_j m_j (v_j - v_i) / rho_ij W_ij, rho_ij = (rho_i + rho_j)/2;
with XSPH_SHEPARD divided by w_i + sum_j m_j W_ij / rho_ij, w_i the particle's own weight (REFINE's
self term): v_i + eps_x dv_i is then a convex combination of v_i and its neighbours' v_j. A.19's
weights are unbounded with Werf (W -> inf as r -> 0): one close neighbour at q < 0.29 outweighs
the particle itself, and the correction overshoots (docs/physics.md).

With VISCOSITY the Navier-Stokes stress of ``velocity_gradient`` adds
sum_j m_j (tau_i/rho_i^2 + tau_j/rho_j^2) . grad_i W_ij (A.10) and its heating ``vheat``.

With DISSIPATION == MONAGHAN97 the dissipative term is Monaghan's (1997) Pi_ij of B.14
(``lmcb.engine.physics.dissipation.m97_pi``; K = ``k97``, v_sig = c_i + c_j - ``b97`` w_ij) in place
of eta_ij (p_i/rho_i^2 + p_j/rho_j^2); the same split then gives the thermal part of B.15,
(1/2) sum_j m_j Pi_ij v_ij . grad_i W_ij >= 0 (docs/physics.md derives it from B.15's e*_ij term).
Its Courant speed is v_sig itself (``_pair_signal``).

With CONDUCTION the heat diffusion of ``lmcb.engine.physics.conduction`` (Brookshaw 1985, Cleary &
Monaghan 1999) adds sum_j m_j (kappa_i/rho_j + kappa_j/rho_i)(eps_i - eps_j) r_ij . grad_i W_ij
/ r_ij^2 to deps_i/dt, ``eps`` the predicted specific thermal energy and ``kappa`` the diffusivities.

With PAIR_KERNEL == KERNEL_MEAN every grad W_ij above is the kernel average (C.8),
(grad_i W(r_ij, h_i) + grad_i W(r_ij, h_j))/2 (the AV's mu_ij keeps h_ij = (h_i + h_j)/2 as its
length). With GRAD_H (C.11-C.13; Springel & Hernquist 2002, Price 2012) the reversible terms use
each particle's own kernel and the grad-h factor f_i = ``fgradh`` = 1/Omega_i,
Omega_i = 1 + (h_i/(d rho_i)) d rho_i/d h_i (C.12; the paper's f_i):

    dv_i/dt   = - sum_j m_j [f_i pr_i grad_i W(h_i) + f_j pr_j grad_i W(h_j) + Pi_ij grad_i W_ij]
    deps_i/dt = f_i pr_i sum_j m_j v_ij . grad_i W(h_i) + (1/2) sum_j m_j Pi_ij v_ij . grad_i W_ij

with Pi_ij the dissipative term of the scene (eta_ij (pr_i + pr_j), m97's Pi_ij, the damped EoS's
excess) and W_ij the symmetric kernel of PAIR_KERNEL; C.13 is the total-energy form of the same
equations (the engine evolves eps, SPEC §3). div v, curl v, XSPH, viscosity and conduction keep
the symmetric kernel. REFINE and CONTINUITY are refused with GRAD_H (``lmcb.engine.scheme.Physics``).

The signal speed of the Courant limit is the largest over the neighbours of
c_ij (1 + eta_ij / 2) + max(0, -v_ij . r_ij / r_ij): the effective sound speed of the
pressure p (1 + eta) (c (1 + eta/2) bounds c sqrt(1 + eta)) plus the approach speed
(for eos_damping ``cs`` holds c (1 - C x), SPEC §4). LLVM does not vectorise a
floating-point max-reduction, which made this loop 2.7x slower (measured), but it
vectorises an integer one: the candidates are accumulated as integer multiples of
2^-20 c_i, rounded up so the result never underestimates (``_signal_units``); a candidate
too large for that scale falls back to an exact second pass.

``hdt`` is the length the time-step limits use: h_i, or, for a kernel that diverges at
r = 0 (Werf), the nearest neighbour's distance when it is closer (floored at q_min h_i):
such a kernel has no scale below h, and a close pair's forces change on the scale of
its separation. With PAIR_STEP_LENGTH (variable h) also no longer than the smallest h_ij of
i's pairs: a large-h particle's pairs with small-h neighbours act on h_ij < h_i.
"""

from numba import njit, prange

from lmcb.engine.jitopts import FASTMATH, PARALLEL

from .config import (COUNT_EFFECTS, CONDUCTION, CURL, DISSIPATION, EOS_DAMPING, GRAD_H, NONE, PAIR_STEP_LENGTH, REFINE,
                     REFINE_CONSERVATIVE, SELF_TERM, VISCOSITY, XSPH, XSPH_SHEPARD)
from .pair import (_inverse_box, _pair_dissipation, _pair_geometry, _pair_kernel, _pair_signal, _pair_weight,
                   _self_weight, _signal_speed, _signal_units)
from .row_outputs import _write_row


@njit(cache=True, fastmath=FASTMATH, error_model="numpy", inline="always")
def _reversible(mj, pri, prj, pgi, fgradh, j, diss, dwdr_r, dwi, dwj, vr, pshep):
    """The pair's force factor f (dv_i/dt -= f r_ij), its term of deps_i/dt and m_j v_ij . grad_i W_ij:
    A.10 and SPEC §3; with GRAD_H C.11 (each particle's own kernel); with REFINE the dissipative part
    only (the reversible heating is -(p_i/rho_i) div v_i, the reversible force A.39's difference
    gradient) but with REFINE_CONSERVATIVE, whose reversible force is ``pshep`` =
    (p_i/S_i + p_j/S_j)/(rho_i rho_j) (``_shepard_pressure``)."""
    s = mj * vr * dwdr_r
    if GRAD_H:
        return mj * (pgi * dwi + fgradh[j] * prj * dwj + diss * dwdr_r), pgi * mj * vr * dwi + 0.5 * diss * s, s
    if REFINE_CONSERVATIVE:
        return mj * (pshep + diss) * dwdr_r, 0.5 * diss * s, s
    if REFINE:
        return mj * diss * dwdr_r, 0.5 * diss * s, s
    return mj * (pri + prj + diss) * dwdr_r, (pri + 0.5 * diss) * s, s


@njit(cache=True, fastmath=FASTMATH, error_model="numpy", inline="always")
def _shepard_pressure(psi, rhoi, j, prho2, rho, shep):
    """(p_i/S_i + p_j/S_j)/(rho_i rho_j), ``psi`` = p_i/S_i: the pair's reversible force factor under
    REFINE_CONSERVATIVE, the partner of the Shepard-normalised div v (docs/physics.md)."""
    rhoj = rho[j]
    return (psi + prho2[j] * rhoj * rhoj / shep[j]) / (rhoi * rhoj)


@njit(cache=True, fastmath=FASTMATH, error_model="numpy", inline="always")
def _stress(tau, i, j, g, dx, dy, dz):
    """m_j (tau_i/rho_i^2 + tau_j/rho_j^2) . grad_i W_ij (A.10), ``g`` = m_j (dW/dr)/r, ``tau`` the
    stress over rho^2 in Voigt order (xx, yy, zz, xy, xz, yz)."""
    t0 = tau[i, 0] + tau[j, 0]
    t1 = tau[i, 1] + tau[j, 1]
    t2 = tau[i, 2] + tau[j, 2]
    t3 = tau[i, 3] + tau[j, 3]
    t4 = tau[i, 4] + tau[j, 4]
    t5 = tau[i, 5] + tau[j, 5]
    return g * (t0 * dx + t3 * dy + t4 * dz), g * (t3 * dx + t1 * dy + t5 * dz), g * (t4 * dx + t5 * dy + t2 * dz)


@njit(cache=True, inline="always")
def _count(counters, i, effect):
    """Count one pair evaluation of an effect (COUNT_EFFECTS: the tests that an effect which is off never acts)."""
    if COUNT_EFFECTS:
        counters[i, effect] += 1


@njit(parallel=PARALLEL, cache=True, fastmath=FASTMATH, error_model="numpy")
def forces(pos, vel, mass, h, rho, cs, prho2, exrho2, dcoef, tau, vheat, eps, kappa, fgradh, shep, nbr, nnb, rows, box, qmin,
           alpha, beta, xi_frac, k97, b97, acc, deint, drho, divv, curlv, xsph_dv, vsig, hdt, counters):
    """Pressure forces, thermal energy, continuity rate, div v, curl v, XSPH and signal speeds of ``rows``
    (the module's docstring gives the equations)."""
    bx, by, bz = box[0], box[1], box[2]
    ibx, iby, ibz = _inverse_box(box)
    for a in prange(rows.shape[0]):
        i = rows[a]
        xi, yi, zi = pos[i, 0], pos[i, 1], pos[i, 2]
        vxi, vyi, vzi = vel[i, 0], vel[i, 1], vel[i, 2]
        hi, ci, pri, rhoi = h[i], cs[i], prho2[i], rho[i]
        hinv_i = 1.0 / hi
        epsi = eps[i] if CONDUCTION else 0.0
        kapi = kappa[i] if CONDUCTION else 0.0
        exi = exrho2[i] if DISSIPATION == EOS_DAMPING else 0.0
        pgi = fgradh[i] * pri if GRAD_H else 0.0  # f_i p_i / rho_i^2
        ax = ay = az = de = dv = cx = cy = cz = gx = gy = gz = dvol = sx = sy = sz = 0.0
        if REFINE_CONSERVATIVE:
            ssum = shep[i]  # known before the loop: j's S_j is needed too
        else:
            ssum = _self_weight(mass[i], rhoi, hi) if REFINE else 0.0  # S_i with its j = i term (A.37)
        psi = pri * rhoi * rhoi / ssum if REFINE_CONSERVATIVE else 0.0
        xw = _self_weight(mass[i], rhoi, hi) if XSPH_SHEPARD else 0.0  # the XSPH weights, the particle's own first
        rmin = hi
        scale = ci if ci > 0.0 else 1.0
        inv_scale = 1.0 / scale
        vunits = _signal_units(ci, inv_scale)
        for k in range(nnb[i]):
            j = nbr[i, k]
            dx, dy, dz, r2, r, hij, hinv, q, rinv = _pair_geometry(xi, yi, zi, hi, j, pos, h, bx, by, bz, ibx, iby,
                                                                    ibz, qmin)
            dwdr_r, dwi, dwj = _pair_kernel(r, q, hinv, rinv, hinv_i, h[j], qmin)
            wx, wy, wz = vxi - vel[j, 0], vyi - vel[j, 1], vzi - vel[j, 2]
            vr = wx * dx + wy * dy + wz * dz
            mj, prj = mass[j], prho2[j]
            cij, eta, diss = _pair_dissipation(vr, r2, rinv, hij, ci, cs[j], rhoi, rho[j], pri, prj, exi, exrho2[j]
                                               if DISSIPATION == EOS_DAMPING else 0.0, alpha, beta, xi_frac, k97,
                                               b97, dcoef, i, j)
            if DISSIPATION != NONE and DISSIPATION != EOS_DAMPING:
                _count(counters, i, 0)
            pshep = _shepard_pressure(psi, rhoi, j, prho2, rho, shep) if REFINE_CONSERVATIVE else 0.0
            f, dep, s = _reversible(mj, pri, prj, pgi, fgradh, j, diss, dwdr_r, dwi, dwj, vr, pshep)
            ax -= f * dx
            ay -= f * dy
            az -= f * dz
            de += dep
            dv += s
            if CONDUCTION:  # r_ij . grad_i W_ij / r_ij^2 = (dW/dr)/r: heat goes down the eps difference
                de += mj * (kapi / rho[j] + kappa[j] / rhoi) * (epsi - eps[j]) * dwdr_r
            w = _pair_weight(r, q, hinv, hinv_i, h[j], qmin) if XSPH or not REFINE_CONSERVATIVE else 0.0
            if REFINE:  # A.37, A.39: the Shepard sum, the difference gradient and the volume divergence
                vj = mj / rho[j]
                if not REFINE_CONSERVATIVE:
                    ssum += vj * w
                    dp = vj * (prj * rho[j] * rho[j] - pri * rhoi * rhoi) * dwdr_r
                    gx += dp * dx
                    gy += dp * dy
                    gz += dp * dz
                dvol += vj * vr * dwdr_r
                _count(counters, i, 1)
            if XSPH:  # A.19: m_j W_ij / rho_ij (v_j - v_i)
                wxs = mj * w / (0.5 * (rhoi + rho[j]))
                xw += wxs
                sx -= wxs * wx
                sy -= wxs * wy
                sz -= wxs * wz
                _count(counters, i, 2)
            if VISCOSITY:
                fx, fy, fz = _stress(tau, i, j, mj * dwdr_r, dx, dy, dz)
                ax += fx
                ay += fy
                az += fz
                _count(counters, i, 3)
            if CURL:  # v_ij x r_ij, times m_j (dW/dr)/r
                cx += mj * (wy * dz - wz * dy) * dwdr_r
                cy += mj * (wz * dx - wx * dz) * dwdr_r
                cz += mj * (wx * dy - wy * dx) * dwdr_r
            rmin = min(rmin, r) if not SELF_TERM else rmin
            rmin = min(rmin, hij) if PAIR_STEP_LENGTH else rmin
            vunits = max(vunits, _signal_units(_pair_signal(cij, eta, vr, rinv, b97), inv_scale))
        sums = (ax, ay, az, de, dv, cx, cy, cz, sx, sy, sz, 0.0, gx, gy, gz, 0.0, dvol)
        _write_row(i, sums, ssum, xw, rmin, rhoi, pri, hi, qmin, vheat, acc, deint, drho, divv, curlv, xsph_dv, hdt)
        vsig[i] = _signal_speed(i, vunits, scale, pos, vel, h, cs, nbr, nnb, box, alpha, beta, xi_frac, dcoef, b97)
