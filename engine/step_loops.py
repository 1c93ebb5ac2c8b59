"""The pair loops of one SPH step, written once and specialised per scene at compile time.

This file is a template: ``lmcb.engine.variants`` copies it into a module of its own for each
combination of effects a scene asks for, replacing only the block between the
``variant-header`` markers with that scene's constants. numba freezes module globals as
compile-time constants, so ``if DISSIPATION == AV:`` is decided by the compiler and an
effect that is off leaves no code behind; each generated module is an ordinary file, so
``cache=True`` works across processes (closures and function arguments do not cache,
docs/design.md). The header below is the default variant (3D cubic, summation density,
``av``) and keeps this file importable and testable as it stands.

Every pair loop runs over the particles ``rows`` (int64 indices) and writes only their rows:
all of them for the global step, those whose step ends for block steps (``lmcb.engine.blocksteps``),
whose other particles keep what their last evaluation wrote.

Sign conventions (SPEC §3): r_ij = r_i - r_j, v_ij = v_i - v_j,
grad_i W_ij = (dW/dr)(r_ij, h_ij) r_ij / r_ij, h_ij = (h_i + h_j)/2 (C.7).

Two ASPH options change the pair kernel (``lmcb.engine.physics.smoothing``, docs/physics.md):
PAIR_KERNEL == KERNEL_MEAN averages the kernels instead of the h's (C.8),
W_ij = (W(r_ij, h_i) + W(r_ij, h_j))/2 and likewise grad W; GRAD_H is the conservative
grad-h form (C.11-C.13), whose reversible terms use each particle's own kernel W(r_ij, h_i)
and whose density is ``gradh_density``. Both need the neighbour variant that pairs within
support * max(h_i, h_j) (``lmcb.engine.neighbours``); a kernel is zero beyond its support, so the
extra pairs contribute nothing to a C.7 term.

References
----------
Lanzafame (2024), Eqs. A.8-A.10, B.1-B.4; SPEC §3-4.
"""
import math

import numpy as np
from numba import njit, prange

from lmcb.engine.jitopts import FASTMATH, PARALLEL
from lmcb.engine.kernels import erf_self_weight
from lmcb.engine.physics.dissipation import av_eta, m97_pi, m97_signal

# Values of the DISSIPATION constant (SPEC §4).
NONE = 0
AV = 1
AV_BALSARA = 2
AV_MM = 3
EOS_DAMPING = 4
MONAGHAN97 = 5

# Values of the PAIR_KERNEL constant: the symmetrisation of the kernel for variable h.
H_MEAN = 0       # C.6-C.7: W_ij = W(r_ij, (h_i + h_j)/2)
KERNEL_MEAN = 1  # C.8: W_ij = (W(r_ij, h_i) + W(r_ij, h_j))/2

# <variant-header>
from lmcb.engine.kernels import cubic_f as kernel_f, cubic_df as kernel_df  # noqa: E402,F401
DIM = 3
KERNEL_NORM = 0.3183098861837907
SELF_TERM = True
PERIODIC = False
CONSTANT_H = False
CONTINUITY = False
SHEPARD = False
DISSIPATION = AV
REFINE = False
XSPH = False
XSPH_SHEPARD = False
VISCOSITY = False
CONDUCTION = False
CURL = True
COUNT_EFFECTS = False
PAIR_KERNEL = H_MEAN
GRAD_H = False
PAIR_STEP_LENGTH = False
# </variant-header>

NEEDS_W = REFINE or XSPH
#: The kernels of both particles' own h are needed (C.8's average, or grad-h's W(r, h_i)).
OWN_H = PAIR_KERNEL == KERNEL_MEAN or GRAD_H


@njit(cache=True, fastmath=FASTMATH, error_model="numpy", inline="always")
def _wrap(d, box, inv_box):
    """Minimum-image separation along one axis (compiled away when not periodic)."""
    if PERIODIC:
        return d - box * math.floor(d * inv_box + 0.5)
    return d


@njit(cache=True, inline="always")
def _inverse_box(box):
    """1/L per axis, 0 for an axis without period (so the wrap leaves it alone)."""
    return (1.0 / box[0] if box[0] > 0.0 else 0.0, 1.0 / box[1] if box[1] > 0.0 else 0.0,
            1.0 / box[2] if box[2] > 0.0 else 0.0)


@njit(cache=True, fastmath=FASTMATH, error_model="numpy", inline="always")
def _kernel_mean(r, hi, hj, qmin):
    """C.8: ((dW/dr)/r, W) of W_ij = (W(r, h_i) + W(r, h_j))/2, off the hot loops' spelled-out path."""
    ai = 1.0 / hi
    aj = 1.0 / hj
    qi = max(r * ai, qmin)
    qj = max(r * aj, qmin)
    dw = 0.5 * KERNEL_NORM * (kernel_df(qi) * ai ** (DIM + 1) + kernel_df(qj) * aj ** (DIM + 1)) / max(r, 1e-300)
    w = 0.5 * KERNEL_NORM * (kernel_f(qi) * ai**DIM + kernel_f(qj) * aj**DIM)
    return dw, w


@njit(cache=True, fastmath=FASTMATH, error_model="numpy", inline="always")
def _pair_geometry(xi, yi, zi, hi, j, pos, h, bx, by, bz, ibx, iby, ibz, qmin):
    """r_ij (minimum image), r^2, r, h_ij (C.7; h_i for constant h), 1/h_ij, q floored at q_min, and 1/r
    (coincident particles, r = 0, get no force, not 0/0): what every force-loop pair starts from."""
    dx = _wrap(xi - pos[j, 0], bx, ibx)
    dy = _wrap(yi - pos[j, 1], by, iby)
    dz = _wrap(zi - pos[j, 2], bz, ibz)
    r2 = dx * dx + dy * dy + dz * dz
    r = math.sqrt(r2)
    hij = hi if CONSTANT_H else 0.5 * (hi + h[j])
    hinv = 1.0 / hij
    return dx, dy, dz, r2, r, hij, hinv, max(r * hinv, qmin), 1.0 / max(r, 1e-300)


@njit(cache=True, fastmath=FASTMATH, error_model="numpy", inline="always")
def _pair_eta(vr, r2, hij, cij, alpha, beta, xi_frac, dcoef, i, j):
    """Dissipative factor eta_ij of the scene's AV form (0 for `none`, `eos_damping`, `monaghan97`).

    av: B.3-B.4; av_balsara: mu scaled by (f_i + f_j)/2 (B.5, SPEC §4); av_mm: the pair's
    alpha_ij = (alpha_i + alpha_j)/2 and beta_ij = 2 alpha_ij (B.7-B.9). ``dcoef`` holds f_i
    (Balsara) or alpha_i (Morris-Monaghan).
    """
    if DISSIPATION == AV:
        return av_eta(vr, r2, hij, cij, alpha, beta, xi_frac, 1.0)
    if DISSIPATION == AV_BALSARA:
        return av_eta(vr, r2, hij, cij, alpha, beta, xi_frac, 0.5 * (dcoef[i] + dcoef[j]))
    if DISSIPATION == AV_MM:
        a = 0.5 * (dcoef[i] + dcoef[j])
        return av_eta(vr, r2, hij, cij, a, 2.0 * a, xi_frac, 1.0)
    return 0.0


# Integer signal-speed accumulation: resolution and cap in units of the particle's scale.
SIGNAL_RESOLUTION = 1048576.0  # 2^20
SIGNAL_CAP = 1.0e12


@njit(cache=True, fastmath=FASTMATH, error_model="numpy", inline="always")
def _pair_signal(cij, eta, vr, rinv, b97):
    """Signal speed of a pair: c_ij (1 + eta/2) plus the approach speed.

    monaghan97: the pair's v_sig itself (B.16), c_i + c_j = 2 c_ij plus b97 times the approach speed.
    """
    if DISSIPATION == MONAGHAN97:
        return m97_signal(cij, cij, vr, rinv, b97)
    approach = -vr * rinv if vr < 0.0 else 0.0
    return cij * (1.0 + 0.5 * eta) + approach


@njit(cache=True, fastmath=FASTMATH, error_model="numpy", inline="always")
def _signal_units(v, inv_scale):
    """v in integer units of 2^-20 scale, rounded up (so max never underestimates)."""
    return np.int64(min(v * inv_scale, SIGNAL_CAP) * SIGNAL_RESOLUTION) + 1


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def _exact_signal(i, pos, vel, h, cs, nbr, nnb, box, alpha, beta, xi_frac, dcoef, b97):
    """Plain max over the neighbours: the fallback when the integer scale saturates."""
    bx, by, bz = box[0], box[1], box[2]
    ibx, iby, ibz = _inverse_box(box)
    ci = cs[i]
    vmax = ci
    for k in range(nnb[i]):
        j = nbr[i, k]
        dx = _wrap(pos[i, 0] - pos[j, 0], bx, ibx)
        dy = _wrap(pos[i, 1] - pos[j, 1], by, iby)
        dz = _wrap(pos[i, 2] - pos[j, 2], bz, ibz)
        r2 = dx * dx + dy * dy + dz * dz
        rinv = 1.0 / max(math.sqrt(r2), 1e-300)
        vr = ((vel[i, 0] - vel[j, 0]) * dx + (vel[i, 1] - vel[j, 1]) * dy + (vel[i, 2] - vel[j, 2]) * dz)
        hij = h[i] if CONSTANT_H else 0.5 * (h[i] + h[j])
        cij = 0.5 * (ci + cs[j])
        eta = _pair_eta(vr, r2, hij, cij, alpha, beta, xi_frac, dcoef, i, j)
        vmax = max(vmax, _pair_signal(cij, eta, vr, rinv, b97))
    return vmax


@njit(parallel=PARALLEL, cache=True, fastmath=FASTMATH, error_model="numpy")
def density_summation(pos, mass, h, nbr, nnb, rows, box, qmin, rho_old, rho):
    """Density by summation, rho_i = sum_j m_j W(r_ij, h_ij) (A.8), self term included
    when the kernel has a finite one (SPEC §2).

    With SHEPARD (refinements, or Werf's summation option) the sum is normalised by
    sum_j (m_j / rho_j) W_ij (A.37) with the previous densities ``rho_old`` (a separate
    array: every i reads its neighbours' old values while others are being written). It is
    exact for a uniform density and, for Werf, free of the missing self term (SPEC §2).

    With PAIR_KERNEL == KERNEL_MEAN, W_ij = (W(r_ij, h_i) + W(r_ij, h_j))/2 (C.8); the self term
    is W(0, h_i) either way.
    """
    bx, by, bz = box[0], box[1], box[2]
    ibx, iby, ibz = _inverse_box(box)
    for a in prange(rows.shape[0]):
        i = rows[a]
        xi, yi, zi = pos[i, 0], pos[i, 1], pos[i, 2]
        hi = h[i]
        acc = 0.0
        norm = 0.0
        if SELF_TERM:
            w0 = kernel_f(0.0) / hi**DIM
            acc = mass[i] * w0
            if SHEPARD:
                norm = mass[i] / rho_old[i] * w0
        for k in range(nnb[i]):
            j = nbr[i, k]
            dx = _wrap(xi - pos[j, 0], bx, ibx)
            dy = _wrap(yi - pos[j, 1], by, iby)
            dz = _wrap(zi - pos[j, 2], bz, ibz)
            r = math.sqrt(dx * dx + dy * dy + dz * dz)
            if PAIR_KERNEL == KERNEL_MEAN:
                hinv_i = 1.0 / hi
                hinv_j = 1.0 / h[j]
                w = 0.5 * (kernel_f(max(r * hinv_i, qmin)) * hinv_i**DIM
                           + kernel_f(max(r * hinv_j, qmin)) * hinv_j**DIM)
            else:
                if CONSTANT_H:
                    hinv = 1.0 / hi
                else:
                    hinv = 2.0 / (hi + h[j])
                q = max(r * hinv, qmin)
                w = kernel_f(q) * hinv**DIM
            acc += mass[j] * w
            if SHEPARD:
                norm += mass[j] / rho_old[j] * w
        if SHEPARD:
            rho[i] = acc / norm if norm > 0.0 else rho_old[i]
        else:
            rho[i] = KERNEL_NORM * acc


@njit(parallel=PARALLEL, cache=True, fastmath=FASTMATH, error_model="numpy")
def gradh_density(pos, mass, h, nbr, nnb, rows, box, rho, drhodh):
    """Density with each particle's own h and its h-derivative, for the grad-h form (C.11-C.12).

        rho_i = sum_j m_j W(r_ij, h_i)                                       (A.8 with h_i)
        d rho_i / d h_i = sum_j m_j dW(r_ij, h_i)/dh_i                       (C.12)
        dW(r, h)/dh = -(C_d / h^(d+1)) (d F(q) + q F'(q)),   W = C_d F(q) / h^d, q = r/h,

    self term included (j = i: q = 0). The h of each particle is the root of
    h_i = eta (m_i / rho_i(h_i))^(1/d) (``lmcb.engine.physics.smoothing.gradh_newton_step``); the
    neighbour list must hold every j within support * h_i (the PAIR_H_MAX neighbour variant).
    Compact kernels only (q_min plays no part: there is no divergence to floor).
    """
    bx, by, bz = box[0], box[1], box[2]
    ibx, iby, ibz = _inverse_box(box)
    f0 = kernel_f(0.0)
    for a in prange(rows.shape[0]):
        i = rows[a]
        xi, yi, zi = pos[i, 0], pos[i, 1], pos[i, 2]
        hinv = 1.0 / h[i]
        acc = mass[i] * f0
        dacc = -DIM * mass[i] * f0
        for k in range(nnb[i]):
            j = nbr[i, k]
            dx = _wrap(xi - pos[j, 0], bx, ibx)
            dy = _wrap(yi - pos[j, 1], by, iby)
            dz = _wrap(zi - pos[j, 2], bz, ibz)
            q = math.sqrt(dx * dx + dy * dy + dz * dz) * hinv
            fq = kernel_f(q)
            acc += mass[j] * fq
            dacc -= mass[j] * (DIM * fq + q * kernel_df(q))
        rho[i] = KERNEL_NORM * acc * hinv**DIM
        drhodh[i] = KERNEL_NORM * dacc * hinv ** (DIM + 1)


@njit(parallel=PARALLEL, cache=True, fastmath=FASTMATH, error_model="numpy")
def forces(pos, vel, mass, h, rho, cs, prho2, exrho2, dcoef, tau, vheat, eps, kappa, fgradh, nbr, nnb, rows, box, qmin,
           alpha, beta, xi_frac, k97, b97, acc, deint, drho, divv, curlv, xsph_dv, vsig, hdt, counters):
    """Pressure forces, thermal energy, continuity rate, div v, curl v and signal speeds.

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

    With REFINE (A.37, A.39; SPEC §5) the reversible force is the Shepard-normalised
    difference gradient, dv_i/dt = -(1/rho_i) sum_j (m_j/rho_j)(p_j - p_i) grad_i W_ij / S_i,
    div v is Shepard-normalised, and deps_i/dt = -(p_i/rho_i) div v_i; the dissipative part keeps
    the symmetric form (a difference form would cancel it). This does not conserve momentum
    exactly (SPEC §5: the drift is reported). S_i = sum_j (m_j/rho_j) W_ij runs over j = 1..N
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
    bx, by, bz = box[0], box[1], box[2]
    ibx, iby, ibz = _inverse_box(box)
    for a in prange(rows.shape[0]):
        i = rows[a]
        xi, yi, zi = pos[i, 0], pos[i, 1], pos[i, 2]
        vxi, vyi, vzi = vel[i, 0], vel[i, 1], vel[i, 2]
        hi = h[i]
        ci = cs[i]
        pri = prho2[i]
        rhoi = rho[i]
        epsi = 0.0
        kapi = 0.0
        if CONDUCTION:
            epsi = eps[i]
            kapi = kappa[i]
        exi = 0.0
        if DISSIPATION == EOS_DAMPING:
            exi = exrho2[i]
        hinv_i = 1.0 / hi
        pgi = 0.0
        if GRAD_H:
            pgi = fgradh[i] * pri  # f_i p_i / rho_i^2
        ax = 0.0
        ay = 0.0
        az = 0.0
        de = 0.0
        dv = 0.0
        cx = 0.0
        cy = 0.0
        cz = 0.0
        # Refinements: Shepard sum S_i with its j = i term (A.37), difference gradient, divergence.
        shep = 0.0
        if REFINE:
            if SELF_TERM:
                shep = mass[i] / rhoi * KERNEL_NORM * kernel_f(0.0) / hi**DIM
            else:
                shep = erf_self_weight(mass[i] / rhoi, hi, DIM)
        gx = 0.0
        gy = 0.0
        gz = 0.0
        dvol = 0.0
        sx = 0.0
        sy = 0.0
        sz = 0.0
        xw = 0.0  # XSPH_SHEPARD: the weights' sum, the particle's own first (as REFINE's S_i)
        if XSPH_SHEPARD:
            if SELF_TERM:
                xw = mass[i] / rhoi * KERNEL_NORM * kernel_f(0.0) / hi**DIM
            else:
                xw = erf_self_weight(mass[i] / rhoi, hi, DIM)
        rmin = hi
        scale = ci if ci > 0.0 else 1.0
        inv_scale = 1.0 / scale
        vunits = _signal_units(ci, inv_scale)
        for k in range(nnb[i]):
            j = nbr[i, k]
            dx, dy, dz, r2, r, hij, hinv, q, rinv = _pair_geometry(xi, yi, zi, hi, j, pos, h, bx, by, bz, ibx, iby,
                                                                    ibz, qmin)
            if OWN_H:
                hinv_j = 1.0 / h[j]
                dwi = KERNEL_NORM * kernel_df(max(r * hinv_i, qmin)) * hinv_i ** (DIM + 1) * rinv
                dwj = KERNEL_NORM * kernel_df(max(r * hinv_j, qmin)) * hinv_j ** (DIM + 1) * rinv
            if PAIR_KERNEL == KERNEL_MEAN:
                dwdr_r = 0.5 * (dwi + dwj)  # C.8
            else:
                dwdr_r = KERNEL_NORM * kernel_df(q) * hinv ** (DIM + 1) * rinv  # (dW/dr) / r
            wx = vxi - vel[j, 0]
            wy = vyi - vel[j, 1]
            wz = vzi - vel[j, 2]
            vr = wx * dx + wy * dy + wz * dz
            mj = mass[j]
            cij = 0.5 * (ci + cs[j])
            eta = _pair_eta(vr, r2, hij, cij, alpha, beta, xi_frac, dcoef, i, j)
            if COUNT_EFFECTS and DISSIPATION != NONE and DISSIPATION != EOS_DAMPING:
                counters[i, 0] += 1
            prj = prho2[j]
            diss = eta * (pri + prj)
            if DISSIPATION == MONAGHAN97:
                diss = m97_pi(vr, rinv, ci, cs[j], 0.5 * (rhoi + rho[j]), k97, b97)
            # The damped EoS's excess acts, like the AV, between approaching particles only (the
            # pair's Riemann problem has a shock, B.37-B.38 -> B.41), and heats both evenly.
            if DISSIPATION == EOS_DAMPING and vr < 0.0:
                diss += exi + exrho2[j]
            if GRAD_H:
                f = mj * (pgi * dwi + fgradh[j] * prj * dwj + diss * dwdr_r)  # C.11
            elif REFINE:
                f = mj * diss * dwdr_r
            else:
                f = mj * (pri + prj + diss) * dwdr_r
            ax -= f * dx
            ay -= f * dy
            az -= f * dz
            s = mj * vr * dwdr_r
            if GRAD_H:
                de += pgi * mj * vr * dwi + 0.5 * diss * s
            elif REFINE:
                de += 0.5 * diss * s
            else:
                de += (pri + 0.5 * diss) * s
            dv += s
            if CONDUCTION:
                # r_ij . grad_i W_ij / r_ij^2 = (dW/dr)/r: heat goes down the eps difference.
                de += mj * (kapi / rho[j] + kappa[j] / rhoi) * (epsi - eps[j]) * dwdr_r
            if NEEDS_W:
                if PAIR_KERNEL == KERNEL_MEAN:
                    w = 0.5 * KERNEL_NORM * (kernel_f(max(r * hinv_i, qmin)) * hinv_i**DIM
                                             + kernel_f(max(r * hinv_j, qmin)) * hinv_j**DIM)
                else:
                    w = KERNEL_NORM * kernel_f(q) * hinv**DIM
            if REFINE:
                vj = mj / rho[j]
                shep += vj * w
                dp = vj * (prj * rho[j] * rho[j] - pri * rhoi * rhoi) * dwdr_r
                gx += dp * dx
                gy += dp * dy
                gz += dp * dz
                dvol += vj * vr * dwdr_r
                if COUNT_EFFECTS:
                    counters[i, 1] += 1
            if XSPH:
                wxs = mj * w / (0.5 * (rhoi + rho[j]))
                if XSPH_SHEPARD:
                    xw += wxs
                sx -= wxs * wx
                sy -= wxs * wy
                sz -= wxs * wz
                if COUNT_EFFECTS:
                    counters[i, 2] += 1
            if VISCOSITY:
                t0 = tau[i, 0] + tau[j, 0]
                t1 = tau[i, 1] + tau[j, 1]
                t2 = tau[i, 2] + tau[j, 2]
                t3 = tau[i, 3] + tau[j, 3]
                t4 = tau[i, 4] + tau[j, 4]
                t5 = tau[i, 5] + tau[j, 5]
                g = mj * dwdr_r
                ax += g * (t0 * dx + t3 * dy + t4 * dz)
                ay += g * (t3 * dx + t1 * dy + t5 * dz)
                az += g * (t4 * dx + t5 * dy + t2 * dz)
                if COUNT_EFFECTS:
                    counters[i, 3] += 1
            if CURL:
                # v_ij x r_ij, times m_j (dW/dr)/r
                cx += mj * (wy * dz - wz * dy) * dwdr_r
                cy += mj * (wz * dx - wx * dz) * dwdr_r
                cz += mj * (wx * dy - wy * dx) * dwdr_r
            if not SELF_TERM:
                rmin = min(rmin, r)
            if PAIR_STEP_LENGTH:
                rmin = min(rmin, hij)
            vunits = max(vunits, _signal_units(_pair_signal(cij, eta, vr, rinv, b97), inv_scale))
        if REFINE:
            # grad p_i = G_i / S_i (A.39); div v_i = -D_i / S_i (A.37 applied to div v).
            inv_s = 1.0 / max(shep, 1e-300)
            ax -= gx * inv_s / rhoi
            ay -= gy * inv_s / rhoi
            az -= gz * inv_s / rhoi
            div = -dvol * inv_s
            de -= pri * rhoi * div
        else:
            div = -dv / rhoi
        if VISCOSITY:
            de += vheat[i]
        acc[i, 0] = ax
        acc[i, 1] = ay
        acc[i, 2] = az
        deint[i] = de
        if CONTINUITY:
            drho[i] = -rhoi * div
        divv[i] = div
        if CURL:
            curlv[i, 0] = -cx / rhoi
            curlv[i, 1] = -cy / rhoi
            curlv[i, 2] = -cz / rhoi
        if XSPH:
            if XSPH_SHEPARD:
                inv_xw = 1.0 / xw
                sx *= inv_xw
                sy *= inv_xw
                sz *= inv_xw
            xsph_dv[i, 0] = sx
            xsph_dv[i, 1] = sy
            xsph_dv[i, 2] = sz
        if vunits > np.int64(SIGNAL_CAP * SIGNAL_RESOLUTION):
            vsig[i] = _exact_signal(i, pos, vel, h, cs, nbr, nnb, box, alpha, beta, xi_frac, dcoef, b97)
        else:
            vsig[i] = vunits * (scale / SIGNAL_RESOLUTION)
        hdt[i] = max(rmin, qmin * hi)


#: Per-particle sums of ``forces_once``: acceleration (3), deps/dt, sum m v.gradW, curl (3), XSPH (3) and
#: its weights' sum, the refinements' pressure gradient (3), Shepard sum and volume divergence; then the
#: time-step length (a minimum) and the signal speed (a maximum).
ONCE_SUMS = 17
ONCE_LENGTH = 17
ONCE_SIGNAL = 18
ONCE_FIELDS = 19
#: ``forces_once`` splits the rows into this many contiguous slices, each summed into its own buffer in
#: row order and the buffers in slice order: the result does not depend on the number of threads (a
#: resumed run equals the uninterrupted one whatever NUMBA_NUM_THREADS), and 8 keeps 2-8 threads busy.
ONCE_SLICES = 8
#: Pair-once evaluation supports these effects; the others need each particle's own view of the pair.
ONCE_SUPPORTED = not (GRAD_H or OWN_H or VISCOSITY or CONDUCTION or COUNT_EFFECTS)


@njit(cache=True, inline="always")
def _once_clear(buf, i):
    for t in range(buf.shape[0]):
        for f in range(ONCE_SUMS):
            buf[t, i, f] = 0.0
        buf[t, i, ONCE_LENGTH] = np.inf
        buf[t, i, ONCE_SIGNAL] = 0.0


@njit(parallel=PARALLEL, cache=True, fastmath=FASTMATH, error_model="numpy")
def forces_once(pos, vel, mass, h, rho, cs, prho2, exrho2, dcoef, nbr, nnb, rows, active, box, qmin,
                alpha, beta, xi_frac, k97, b97, acc, deint, drho, divv, curlv, xsph_dv, vsig, hdt, buf):
    """``forces`` with each pair evaluated once and its share given to both particles (Newton's third law).

    The same equations, terms and outputs as ``forces`` for the effects of ``ONCE_SUPPORTED``, with
    a symmetric pair (h_ij = (h_i + h_j)/2, or one h for all: the caller checks), on an exact
    list that is symmetric between the evaluated rows (``lmcb.engine.neighbours``: one pair test,
    symmetric in i and j). Row i evaluates its pairs with every j except the evaluated j < i,
    whose row evaluates them; a j that is not evaluated (block steps: ``active[j] == 0``) gets
    nothing, as in ``forces``. Each pair's terms are those of ``forces`` with i and j swapped:
    the force m_i (pr_i + pr_j + diss) grad_j W_ji = -m_i (...) grad_i W_ij on j, the energy
    (pr_j + diss/2) m_i v_ij . grad_i W_ij (v_ji . grad_j W_ji = v_ij . grad_i W_ij), curl and
    XSPH likewise. With REFINE both particles' sums of the difference gradient carry the same
    (p_j - p_i) grad_i W_ij, each weighted by the other's volume, and the Shepard sum and the volume
    divergence likewise; the normalisation by S_i (A.37, A.39) is per particle, at the end. The
    signal speed, the time-step length and the pair test are symmetric, so
    ``vsig`` and ``hdt`` equal ``forces``' bit for bit and the sums equal them to round-off (a
    different order of summation). The rows are split into ``ONCE_SLICES`` contiguous slices, each
    adding into its own part of ``buf`` (slices x particles x ``ONCE_FIELDS``), summed at the end in
    slice order: the same bits on any number of threads. The signal speed is
    a plain maximum, turned into ``forces``' units at the end (they are monotonic: the same result).

    numba does not vectorise a loop with scattered writes: where the gather form's loop vectorises
    (a polynomial kernel) it stays faster; where it does not (Werf's exp, without SVML) evaluating each
    pair once wins (``benchmarks/bench_pair_once.py``; ``Physics.pair_once`` chooses).
    """
    bx, by, bz = box[0], box[1], box[2]
    ibx, iby, ibz = _inverse_box(box)
    for a in prange(rows.shape[0]):
        _once_clear(buf, rows[a])
    nrows = rows.shape[0]
    for c in prange(ONCE_SLICES):
        for a in range(c * nrows // ONCE_SLICES, (c + 1) * nrows // ONCE_SLICES):
            i = rows[a]
            xi, yi, zi = pos[i, 0], pos[i, 1], pos[i, 2]
            vxi, vyi, vzi = vel[i, 0], vel[i, 1], vel[i, 2]
            hi = h[i]
            ci = cs[i]
            pri = prho2[i]
            rhoi = rho[i]
            mi = mass[i]
            exi = 0.0
            if DISSIPATION == EOS_DAMPING:
                exi = exrho2[i]
            ax = 0.0
            ay = 0.0
            az = 0.0
            de = 0.0
            dv = 0.0
            cx = 0.0
            cy = 0.0
            cz = 0.0
            sx = 0.0
            sy = 0.0
            sz = 0.0
            xw = 0.0
            rmin = np.inf
            vmax = 0.0
            ux = uy = uz = wrho = w = 0.0
            gx = gy = gz = shep = dvol = 0.0
            vi = mi / rhoi
            p_i = pri * rhoi * rhoi
            for k in range(nnb[i]):
                j = nbr[i, k]
                aj = active[j] != 0
                if aj and j < i:
                    continue
                dx, dy, dz, r2, r, hij, hinv, q, rinv = _pair_geometry(xi, yi, zi, hi, j, pos, h, bx, by, bz, ibx,
                                                                        iby, ibz, qmin)
                dwdr_r = KERNEL_NORM * kernel_df(q) * hinv ** (DIM + 1) * rinv
                wx = vxi - vel[j, 0]
                wy = vyi - vel[j, 1]
                wz = vzi - vel[j, 2]
                vr = wx * dx + wy * dy + wz * dz
                mj = mass[j]
                cj = cs[j]
                cij = 0.5 * (ci + cj)
                eta = _pair_eta(vr, r2, hij, cij, alpha, beta, xi_frac, dcoef, i, j)
                prj = prho2[j]
                diss = eta * (pri + prj)
                if DISSIPATION == MONAGHAN97:
                    diss = m97_pi(vr, rinv, ci, cj, 0.5 * (rhoi + rho[j]), k97, b97)
                if DISSIPATION == EOS_DAMPING and vr < 0.0:
                    diss += exi + exrho2[j]
                if REFINE:
                    fpair = diss * dwdr_r  # the reversible part is the difference gradient below
                else:
                    fpair = (pri + prj + diss) * dwdr_r
                ax -= mj * fpair * dx
                ay -= mj * fpair * dy
                az -= mj * fpair * dz
                spair = vr * dwdr_r
                if REFINE:
                    de += 0.5 * diss * mj * spair
                else:
                    de += (pri + 0.5 * diss) * mj * spair
                dv += mj * spair
                if CURL:
                    ux = (wy * dz - wz * dy) * dwdr_r
                    uy = (wz * dx - wx * dz) * dwdr_r
                    uz = (wx * dy - wy * dx) * dwdr_r
                    cx += mj * ux
                    cy += mj * uy
                    cz += mj * uz
                if NEEDS_W:
                    w = KERNEL_NORM * kernel_f(q) * hinv**DIM
                if REFINE:
                    # A.37, A.39: both particles' sums carry (p_j - p_i) grad_i W_ij, weighted by the other's volume.
                    vj = mj / rho[j]
                    pdiff = (prj * rho[j] * rho[j] - p_i) * dwdr_r
                    gx += vj * pdiff * dx
                    gy += vj * pdiff * dy
                    gz += vj * pdiff * dz
                    shep += vj * w
                    dvol += vj * spair
                if XSPH:
                    wrho = w / (0.5 * (rhoi + rho[j]))
                    xw += mj * wrho
                    sx -= mj * wrho * wx
                    sy -= mj * wrho * wy
                    sz -= mj * wrho * wz
                length = np.inf
                if not SELF_TERM:
                    length = r
                if PAIR_STEP_LENGTH:
                    length = min(length, hij)
                rmin = min(rmin, length)
                sig = _pair_signal(cij, eta, vr, rinv, b97)
                vmax = max(vmax, sig)
                if aj:
                    bj = buf[c, j]
                    bj[0] += mi * fpair * dx
                    bj[1] += mi * fpair * dy
                    bj[2] += mi * fpair * dz
                    if REFINE:
                        bj[3] += 0.5 * diss * mi * spair
                    else:
                        bj[3] += (prj + 0.5 * diss) * mi * spair
                    bj[4] += mi * spair
                    if CURL:
                        bj[5] += mi * ux
                        bj[6] += mi * uy
                        bj[7] += mi * uz
                    if XSPH:
                        bj[8] += mi * wrho * wx
                        bj[9] += mi * wrho * wy
                        bj[10] += mi * wrho * wz
                        bj[11] += mi * wrho
                    if REFINE:
                        bj[12] += vi * pdiff * dx
                        bj[13] += vi * pdiff * dy
                        bj[14] += vi * pdiff * dz
                        bj[15] += vi * w
                        bj[16] += vi * spair
                    bj[ONCE_LENGTH] = min(bj[ONCE_LENGTH], length)
                    bj[ONCE_SIGNAL] = max(bj[ONCE_SIGNAL], sig)
            bi = buf[c, i]
            bi[0] += ax
            bi[1] += ay
            bi[2] += az
            bi[3] += de
            bi[4] += dv
            bi[5] += cx
            bi[6] += cy
            bi[7] += cz
            bi[8] += sx
            bi[9] += sy
            bi[10] += sz
            bi[11] += xw
            bi[12] += gx
            bi[13] += gy
            bi[14] += gz
            bi[15] += shep
            bi[16] += dvol
            bi[ONCE_LENGTH] = min(bi[ONCE_LENGTH], rmin)
            bi[ONCE_SIGNAL] = max(bi[ONCE_SIGNAL], vmax)
    for a in prange(rows.shape[0]):
        _once_finish(rows[a], pos, vel, mass, h, rho, cs, prho2, dcoef, nbr, nnb, box, qmin, alpha, beta, xi_frac,
                     b97, acc, deint, drho, divv, curlv, xsph_dv, vsig, hdt, buf)


@njit(cache=True, fastmath=FASTMATH, error_model="numpy", inline="always")
def _once_finish(i, pos, vel, mass, h, rho, cs, prho2, dcoef, nbr, nnb, box, qmin, alpha, beta, xi_frac, b97,
                 acc, deint, drho, divv, curlv, xsph_dv, vsig, hdt, buf):
    """Row i of ``forces_once``'s outputs from the threads' sums (into thread 0's), as ``forces`` finishes a row."""
    tot = buf[0, i]
    for t in range(1, buf.shape[0]):
        for f in range(ONCE_SUMS):
            tot[f] += buf[t, i, f]
        tot[ONCE_LENGTH] = min(tot[ONCE_LENGTH], buf[t, i, ONCE_LENGTH])
        tot[ONCE_SIGNAL] = max(tot[ONCE_SIGNAL], buf[t, i, ONCE_SIGNAL])
    rhoi = rho[i]
    hi = h[i]
    if REFINE:
        # grad p_i = G_i / S_i (A.39), div v_i = -D_i / S_i, S_i with its own term (A.37), as in ``forces``.
        if SELF_TERM:
            shep = tot[15] + mass[i] / rhoi * KERNEL_NORM * kernel_f(0.0) / hi**DIM
        else:
            shep = tot[15] + erf_self_weight(mass[i] / rhoi, hi, DIM)
        inv_s = 1.0 / max(shep, 1e-300)
        div = -tot[16] * inv_s
        acc[i, 0] = tot[0] - tot[12] * inv_s / rhoi
        acc[i, 1] = tot[1] - tot[13] * inv_s / rhoi
        acc[i, 2] = tot[2] - tot[14] * inv_s / rhoi
        deint[i] = tot[3] - prho2[i] * rhoi * div
    else:
        div = -tot[4] / rhoi
        acc[i, 0] = tot[0]
        acc[i, 1] = tot[1]
        acc[i, 2] = tot[2]
        deint[i] = tot[3]
    if CONTINUITY:
        drho[i] = -rhoi * div
    divv[i] = div
    if CURL:
        curlv[i, 0] = -tot[5] / rhoi
        curlv[i, 1] = -tot[6] / rhoi
        curlv[i, 2] = -tot[7] / rhoi
    if XSPH:
        inv_xw = 1.0
        if XSPH_SHEPARD:
            if SELF_TERM:
                own = mass[i] / rhoi * KERNEL_NORM * kernel_f(0.0) / hi**DIM
            else:
                own = erf_self_weight(mass[i] / rhoi, hi, DIM)
            inv_xw = 1.0 / (own + tot[11])
        xsph_dv[i, 0] = tot[8] * inv_xw
        xsph_dv[i, 1] = tot[9] * inv_xw
        xsph_dv[i, 2] = tot[10] * inv_xw
    ci = cs[i]
    scale = ci if ci > 0.0 else 1.0
    inv_scale = 1.0 / scale
    vunits = max(_signal_units(ci, inv_scale), _signal_units(tot[ONCE_SIGNAL], inv_scale))
    if vunits > np.int64(SIGNAL_CAP * SIGNAL_RESOLUTION):
        vsig[i] = _exact_signal(i, pos, vel, h, cs, nbr, nnb, box, alpha, beta, xi_frac, dcoef, b97)
    else:
        vsig[i] = vunits * (scale / SIGNAL_RESOLUTION)
    hdt[i] = max(min(hi, tot[ONCE_LENGTH]), qmin * hi)


@njit(parallel=PARALLEL, cache=True, fastmath=FASTMATH, error_model="numpy")
def velocity_divergence(pos, vel, mass, h, rho, nbr, nnb, rows, box, qmin, divv):
    """div v of every particle, as ``forces`` computes it, for the damped EoS of the same evaluation.

    -(1/rho_i) sum_j m_j v_ij . grad_i W_ij, or with REFINE -D_i / S_i (A.37, S_i with its j = i
    term). B.41's p* is a function of the current compression: with the div v of the previous
    evaluation (a one-step lag) the stiff excess (up to (1 + K|x|)^2 ~ 1e6 p at K = 2e3) answered
    each step's compression in the next one, when the pair had already rebounded, and the
    alternation grew (binary, quick profile, t = 15.024: x alternating in sign with growing
    amplitude, eps from 3.7 to 5e11 in 14 steps).
    """
    bx, by, bz = box[0], box[1], box[2]
    ibx, iby, ibz = _inverse_box(box)
    for a in prange(rows.shape[0]):
        i = rows[a]
        xi, yi, zi = pos[i, 0], pos[i, 1], pos[i, 2]
        vxi, vyi, vzi = vel[i, 0], vel[i, 1], vel[i, 2]
        hi = h[i]
        rhoi = rho[i]
        dv = 0.0
        dvol = 0.0
        shep = 0.0
        if REFINE:
            if SELF_TERM:
                shep = mass[i] / rhoi * KERNEL_NORM * kernel_f(0.0) / hi**DIM
            else:
                shep = erf_self_weight(mass[i] / rhoi, hi, DIM)
        for k in range(nnb[i]):
            j = nbr[i, k]
            dx = _wrap(xi - pos[j, 0], bx, ibx)
            dy = _wrap(yi - pos[j, 1], by, iby)
            dz = _wrap(zi - pos[j, 2], bz, ibz)
            r = math.sqrt(dx * dx + dy * dy + dz * dz)
            if PAIR_KERNEL == KERNEL_MEAN:
                dwdr_r, wij = _kernel_mean(r, hi, h[j], qmin)
            else:
                hinv = 1.0 / hi if CONSTANT_H else 2.0 / (hi + h[j])
                q = max(r * hinv, qmin)
                dwdr_r = KERNEL_NORM * kernel_df(q) * hinv ** (DIM + 1) / max(r, 1e-300)
            vr = (vxi - vel[j, 0]) * dx + (vyi - vel[j, 1]) * dy + (vzi - vel[j, 2]) * dz
            if REFINE:
                vj = mass[j] / rho[j]
                if PAIR_KERNEL == KERNEL_MEAN:
                    shep += vj * wij
                else:
                    shep += vj * KERNEL_NORM * kernel_f(q) * hinv**DIM
                dvol += vj * vr * dwdr_r
            else:
                dv += mass[j] * vr * dwdr_r
        if REFINE:
            divv[i] = -dvol / max(shep, 1e-300)
        else:
            divv[i] = -dv / rhoi


@njit(cache=True, fastmath=FASTMATH, error_model="numpy", inline="always")
def _pair_gradient(i, j, xi, yi, zi, hi, pos, h, mass, box, inv_box, qmin):
    """r_ij = r_i - r_j (minimum image) and m_j (dW/dr)(r_ij, h_ij) / r_ij: grad_i W_ij = g r_ij.

    Shared by the loops off the hot path (viscosity, mixing length); the density and force loops
    spell it out so that their vectorisation stays under direct control.
    """
    dx = _wrap(xi - pos[j, 0], box[0], inv_box[0])
    dy = _wrap(yi - pos[j, 1], box[1], inv_box[1])
    dz = _wrap(zi - pos[j, 2], box[2], inv_box[2])
    r = math.sqrt(dx * dx + dy * dy + dz * dz)
    if PAIR_KERNEL == KERNEL_MEAN:
        return dx, dy, dz, mass[j] * _kernel_mean(r, hi, h[j], qmin)[0]
    hinv = 1.0 / hi if CONSTANT_H else 2.0 / (hi + h[j])
    q = max(r * hinv, qmin)
    g = mass[j] * KERNEL_NORM * kernel_df(q) * hinv ** (DIM + 1) / max(r, 1e-300)
    return dx, dy, dz, g


@njit(parallel=PARALLEL, cache=True, fastmath=FASTMATH, error_model="numpy")
def velocity_gradient(pos, vel, mass, h, rho, nbr, nnb, rows, box, qmin, nu_s, nu_b, tau, nu, vheat):
    """Navier-Stokes stress of every particle (A.14-A.17), kinematic viscosities ``nu_s``, ``nu_b``.

    V_i = (1/rho_i) sum_j m_j (v_j - v_i) (x) grad_i W_ij, the velocity gradient whose trace is
    the div v of SPEC §4 (**[decision]**: A.16 weighs by m_j / rho_j; rho_i makes the pair sums
    of momentum and heating match exactly), sigma = V + V^T - (2/3) tr V I, and

        tau_i / rho_i^2 = (nu_s sigma_i + nu_b tr V_i I) / rho_i,
        heating_i = nu_s sigma:sigma / 2 + nu_b (tr V_i)^2 >= 0,

    with eta = rho nu_s and zeta = rho nu_b. The momentum term of ``forces`` then removes
    exactly the kinetic energy this heating adds.
    """
    inv_box = _inverse_box(box)
    for a in prange(rows.shape[0]):
        i = rows[a]
        xi, yi, zi = pos[i, 0], pos[i, 1], pos[i, 2]
        vxi, vyi, vzi = vel[i, 0], vel[i, 1], vel[i, 2]
        hi = h[i]
        g00 = 0.0
        g01 = 0.0
        g02 = 0.0
        g10 = 0.0
        g11 = 0.0
        g12 = 0.0
        g20 = 0.0
        g21 = 0.0
        g22 = 0.0
        for k in range(nnb[i]):
            j = nbr[i, k]
            dx, dy, dz, g = _pair_gradient(i, j, xi, yi, zi, hi, pos, h, mass, box, inv_box, qmin)
            ux = vel[j, 0] - vxi
            uy = vel[j, 1] - vyi
            uz = vel[j, 2] - vzi
            # V_ab = sum (v_j - v_i)_a d_b W, d_b W = g r_ij,b
            g00 += ux * dx * g
            g01 += ux * dy * g
            g02 += ux * dz * g
            g10 += uy * dx * g
            g11 += uy * dy * g
            g12 += uy * dz * g
            g20 += uz * dx * g
            g21 += uz * dy * g
            g22 += uz * dz * g
        ri = 1.0 / rho[i]
        g00 *= ri
        g01 *= ri
        g02 *= ri
        g10 *= ri
        g11 *= ri
        g12 *= ri
        g20 *= ri
        g21 *= ri
        g22 *= ri
        trace = g00 + g11 + g22
        # Traceless in the scene's DIM dimensions (A.15's 2/3 is the 3D case); unused axes stay zero.
        s00 = 2.0 * g00 - 2.0 / DIM * trace
        s11 = 2.0 * g11 - 2.0 / DIM * trace if DIM > 1 else 0.0
        s22 = 2.0 * g22 - 2.0 / DIM * trace if DIM > 2 else 0.0
        s01 = g01 + g10
        s02 = g02 + g20
        s12 = g12 + g21
        nu_shear = nu_s[i]
        nu_bulk = nu_b[i]
        tau[i, 0] = (nu_shear * s00 + nu_bulk * trace) * ri
        tau[i, 1] = (nu_shear * s11 + nu_bulk * trace) * ri
        tau[i, 2] = (nu_shear * s22 + nu_bulk * trace) * ri
        tau[i, 3] = nu_shear * s01 * ri
        tau[i, 4] = nu_shear * s02 * ri
        tau[i, 5] = nu_shear * s12 * ri
        ss = s00 * s00 + s11 * s11 + s22 * s22 + 2.0 * (s01 * s01 + s02 * s02 + s12 * s12)
        vheat[i] = 0.5 * nu_shear * ss + nu_bulk * trace * trace
        nu[i] = max(nu_shear, nu_bulk)


@njit(parallel=PARALLEL, cache=True, fastmath=FASTMATH, error_model="numpy")
def mixing_length_gradients(pos, vel, mass, h, rho, pres, nbr, nnb, rows, box, qmin, aux):
    """First pass of D.11: |grad rho|, |grad p| and curl v of every particle into ``aux``.

    Gradients as (1/rho_i) sum_j m_j (f_j - f_i) grad_i W_ij, the same estimator as V_i.
    """
    inv_box = _inverse_box(box)
    for a in prange(rows.shape[0]):
        i = rows[a]
        xi, yi, zi = pos[i, 0], pos[i, 1], pos[i, 2]
        hi = h[i]
        rx = 0.0
        ry = 0.0
        rz = 0.0
        px = 0.0
        py = 0.0
        pz = 0.0
        wx = 0.0
        wy = 0.0
        wz = 0.0
        dvs = 0.0
        for k in range(nnb[i]):
            j = nbr[i, k]
            dx, dy, dz, g = _pair_gradient(i, j, xi, yi, zi, hi, pos, h, mass, box, inv_box, qmin)
            dr = rho[j] - rho[i]
            dp = pres[j] - pres[i]
            rx += dr * dx * g
            ry += dr * dy * g
            rz += dr * dz * g
            px += dp * dx * g
            py += dp * dy * g
            pz += dp * dz * g
            ux = vel[j, 0] - vel[i, 0]
            uy = vel[j, 1] - vel[i, 1]
            uz = vel[j, 2] - vel[i, 2]
            # (curl v)_x = d_y v_z - d_z v_y, with d_b f = sum (f_j - f_i) g r_ij,b
            wx += (uz * dy - uy * dz) * g
            wy += (ux * dz - uz * dx) * g
            wz += (uy * dx - ux * dy) * g
            dvs += (ux * dx + uy * dy + uz * dz) * g
        ri = 1.0 / rho[i]
        aux[i, 0] = math.sqrt(rx * rx + ry * ry + rz * rz) * ri
        aux[i, 1] = math.sqrt(px * px + py * py + pz * pz) * ri
        aux[i, 2] = wx * ri
        aux[i, 3] = wy * ri
        aux[i, 4] = wz * ri
        aux[i, 5] = dvs * ri  # div v, the trace of the same gradient


@njit(parallel=PARALLEL, cache=True, fastmath=FASTMATH, error_model="numpy")
def turbulent_viscosity(pos, vel, mass, h, rho, pres, cs, nbr, nnb, rows, box, qmin, bracket_s, bracket_b,
                        l_max, aux, mixlen, nu_s, nu_b):
    """Second pass of D.11 and D.13: the mixing length and nu = [M N_A rho0 s r0 / mu] rho l^2 c_s.

    l_i = min(p/|grad p|, rho/|grad rho|, |v|/|div v|, |v|/|curl v|, |curl v|/|curl curl v|) over
    the terms with a non-zero denominator, clipped to [h_i, l_max] (SPEC §6); ``bracket_s`` and
    ``bracket_b`` are the dimensionless brackets with the shear (M1) and bulk (M2) factors.
    """
    inv_box = _inverse_box(box)
    for a in prange(rows.shape[0]):
        i = rows[a]
        xi, yi, zi = pos[i, 0], pos[i, 1], pos[i, 2]
        hi = h[i]
        cx = 0.0
        cy = 0.0
        cz = 0.0
        for k in range(nnb[i]):
            j = nbr[i, k]
            dx, dy, dz, g = _pair_gradient(i, j, xi, yi, zi, hi, pos, h, mass, box, inv_box, qmin)
            ox = aux[j, 2] - aux[i, 2]
            oy = aux[j, 3] - aux[i, 3]
            oz = aux[j, 4] - aux[i, 4]
            cx += (oz * dy - oy * dz) * g
            cy += (ox * dz - oz * dx) * g
            cz += (oy * dx - ox * dy) * g
        ri = 1.0 / rho[i]
        curlcurl = math.sqrt(cx * cx + cy * cy + cz * cz) * ri
        w = math.sqrt(aux[i, 2] ** 2 + aux[i, 3] ** 2 + aux[i, 4] ** 2)
        v = math.sqrt(vel[i, 0] ** 2 + vel[i, 1] ** 2 + vel[i, 2] ** 2)
        ell = math.inf
        if aux[i, 1] > 0.0:
            ell = min(ell, pres[i] / aux[i, 1])
        if aux[i, 0] > 0.0:
            ell = min(ell, rho[i] / aux[i, 0])
        if aux[i, 5] != 0.0:
            ell = min(ell, v / abs(aux[i, 5]))
        if w > 0.0:
            ell = min(ell, v / w)
        if curlcurl > 0.0:
            ell = min(ell, w / curlcurl)
        ell = min(max(ell, hi), l_max)
        mixlen[i] = ell
        base = rho[i] * ell * ell * cs[i]
        nu_s[i] = bracket_s * base
        nu_b[i] = bracket_b * base
