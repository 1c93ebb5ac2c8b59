"""The force loop with each pair evaluated once and its share given to both particles (Newton's third law).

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

import numpy as np
from numba import njit, prange

from lmcb.engine.jitopts import FASTMATH, PARALLEL

from .config import (CONDUCTION, COUNT_EFFECTS, CURL, DISSIPATION, EOS_DAMPING, GRAD_H, OWN_H, PAIR_STEP_LENGTH,
                     REFINE, REFINE_CONSERVATIVE, SELF_TERM, VISCOSITY, XSPH, XSPH_SHEPARD)
from .pair import (_inverse_box, _pair_dissipation, _pair_geometry, _pair_kernel, _pair_signal, _pair_weight,
                   _self_weight, _signal_speed, _signal_units)
from .forces import _shepard_pressure
from .row_outputs import ROW_SUMS, _write_row

#: A particle's fields in ``forces_once``' buffer: its sums (``row_outputs.SUM_*``), then the time-step
#: length (a minimum) and the signal speed (a maximum).
ONCE_SUMS = ROW_SUMS
ONCE_LENGTH = ROW_SUMS
ONCE_SIGNAL = ROW_SUMS + 1
ONCE_FIELDS = ROW_SUMS + 2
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


@njit(cache=True, fastmath=FASTMATH, error_model="numpy", inline="always")
def _give_j(bj, mi, vi, fpair, dx, dy, dz, diss, prj, spair, ux, uy, uz, wrho, wx, wy, wz, pdiff, w, length, sig):
    """Particle j's share of the pair (i, j), into its slice's buffer row ``bj``: ``forces``' terms with i
    and j swapped (r_ji = -r_ij, v_ji = -v_ij, grad_j W_ji = -grad_i W_ij)."""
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
    if REFINE and not REFINE_CONSERVATIVE:
        bj[12] += vi * pdiff * dx
        bj[13] += vi * pdiff * dy
        bj[14] += vi * pdiff * dz
        bj[15] += vi * w
    if REFINE:
        bj[16] += vi * spair
    bj[ONCE_LENGTH] = min(bj[ONCE_LENGTH], length)
    bj[ONCE_SIGNAL] = max(bj[ONCE_SIGNAL], sig)


@njit(cache=True, inline="always")
def _add_row(bi, sums, rmin, vmax):
    """Particle i's own sums into its slice's buffer row."""
    for f in range(ONCE_SUMS):
        bi[f] += sums[f]
    bi[ONCE_LENGTH] = min(bi[ONCE_LENGTH], rmin)
    bi[ONCE_SIGNAL] = max(bi[ONCE_SIGNAL], vmax)


@njit(parallel=PARALLEL, cache=True, fastmath=FASTMATH, error_model="numpy")
def forces_once(pos, vel, mass, h, rho, cs, prho2, exrho2, dcoef, shep, nbr, nnb, rows, active, box, qmin,
                alpha, beta, xi_frac, k97, b97, acc, deint, drho, divv, curlv, xsph_dv, vsig, hdt, buf):
    """``forces`` of ``rows`` with each pair evaluated once (the module's docstring gives the schedule)."""
    if not ONCE_SUPPORTED:
        raise ValueError("forces_once: this variant's physics needs the gather loop (ONCE_SUPPORTED is false)")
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
            hi, ci, pri, rhoi, mi = h[i], cs[i], prho2[i], rho[i], mass[i]
            exi = exrho2[i] if DISSIPATION == EOS_DAMPING else 0.0
            ax = ay = az = de = dv = cx = cy = cz = sx = sy = sz = xw = 0.0
            ux = uy = uz = wrho = gx = gy = gz = ssum = dvol = vj = pdiff = 0.0
            rmin = np.inf
            vmax = 0.0
            vi = mi / rhoi
            p_i = pri * rhoi * rhoi
            psi = p_i / shep[i] if REFINE_CONSERVATIVE else 0.0
            for k in range(nnb[i]):
                j = nbr[i, k]
                aj = active[j] != 0
                if aj and j < i:
                    continue
                dx, dy, dz, r2, r, hij, hinv, q, rinv = _pair_geometry(xi, yi, zi, hi, j, pos, h, bx, by, bz, ibx,
                                                                        iby, ibz, qmin)
                dwdr_r, _, _ = _pair_kernel(r, q, hinv, rinv, 1.0 / hi, h[j], qmin)
                wx, wy, wz = vxi - vel[j, 0], vyi - vel[j, 1], vzi - vel[j, 2]
                vr = wx * dx + wy * dy + wz * dz
                mj, prj = mass[j], prho2[j]
                cij, eta, diss = _pair_dissipation(vr, r2, rinv, hij, ci, cs[j], rhoi, rho[j], pri, prj, exi,
                                                   exrho2[j] if DISSIPATION == EOS_DAMPING else 0.0, alpha, beta,
                                                   xi_frac, k97, b97, dcoef, i, j)
                # With REFINE the reversible part is the difference gradient below, with REFINE_CONSERVATIVE
                # (p_i/S_i + p_j/S_j)/(rho_i rho_j): both symmetric in i and j, as the dissipation is.
                if REFINE_CONSERVATIVE:
                    fpair = (_shepard_pressure(psi, rhoi, j, prho2, rho, shep) + diss) * dwdr_r
                else:
                    fpair = diss * dwdr_r if REFINE else (pri + prj + diss) * dwdr_r
                ax -= mj * fpair * dx
                ay -= mj * fpair * dy
                az -= mj * fpair * dz
                spair = vr * dwdr_r
                de += 0.5 * diss * mj * spair if REFINE else (pri + 0.5 * diss) * mj * spair
                dv += mj * spair
                if CURL:
                    ux = (wy * dz - wz * dy) * dwdr_r
                    uy = (wz * dx - wx * dz) * dwdr_r
                    uz = (wx * dy - wy * dx) * dwdr_r
                    cx += mj * ux
                    cy += mj * uy
                    cz += mj * uz
                w = _pair_weight(r, q, hinv, 1.0 / hi, h[j], qmin) if XSPH or not REFINE_CONSERVATIVE else 0.0
                if REFINE:  # A.37, A.39: both particles' sums carry (p_j - p_i) grad_i W_ij, times the other's volume
                    vj = mj / rho[j]
                    if not REFINE_CONSERVATIVE:
                        pdiff = (prj * rho[j] * rho[j] - p_i) * dwdr_r
                        gx += vj * pdiff * dx
                        gy += vj * pdiff * dy
                        gz += vj * pdiff * dz
                        ssum += vj * w
                    dvol += vj * spair
                if XSPH:
                    wrho = w / (0.5 * (rhoi + rho[j]))
                    xw += mj * wrho
                    sx -= mj * wrho * wx
                    sy -= mj * wrho * wy
                    sz -= mj * wrho * wz
                length = r if not SELF_TERM else np.inf
                length = min(length, hij) if PAIR_STEP_LENGTH else length
                rmin = min(rmin, length)
                sig = _pair_signal(cij, eta, vr, rinv, b97)
                vmax = max(vmax, sig)
                if aj:
                    _give_j(buf[c, j], mi, vi, fpair, dx, dy, dz, diss, prj, spair, ux, uy, uz, wrho, wx, wy, wz,
                            pdiff, w, length, sig)
            _add_row(buf[c, i], (ax, ay, az, de, dv, cx, cy, cz, sx, sy, sz, xw, gx, gy, gz, ssum, dvol), rmin, vmax)
    for a in prange(rows.shape[0]):
        _once_finish(rows[a], pos, vel, mass, h, rho, cs, prho2, dcoef, shep, nbr, nnb, box, qmin, alpha, beta, xi_frac,
                     b97, acc, deint, drho, divv, curlv, xsph_dv, vsig, hdt, buf)


@njit(cache=True, fastmath=FASTMATH, error_model="numpy", inline="always")
def _once_finish(i, pos, vel, mass, h, rho, cs, prho2, dcoef, shep, nbr, nnb, box, qmin, alpha, beta, xi_frac, b97,
                 acc, deint, drho, divv, curlv, xsph_dv, vsig, hdt, buf):
    """Row i of ``forces_once``'s outputs from the slices' sums (into slice 0's), as ``forces`` finishes a row."""
    tot = buf[0, i]
    for t in range(1, buf.shape[0]):
        for f in range(ONCE_SUMS):
            tot[f] += buf[t, i, f]
        tot[ONCE_LENGTH] = min(tot[ONCE_LENGTH], buf[t, i, ONCE_LENGTH])
        tot[ONCE_SIGNAL] = max(tot[ONCE_SIGNAL], buf[t, i, ONCE_SIGNAL])
    rhoi = rho[i]
    hi = h[i]
    ssum = tot[15] + _self_weight(mass[i], rhoi, hi) if REFINE else 0.0  # S_i with its own term (A.37)
    ssum = shep[i] if REFINE_CONSERVATIVE else ssum
    xw = _self_weight(mass[i], rhoi, hi) + tot[11] if XSPH_SHEPARD else 0.0
    ci = cs[i]
    scale = ci if ci > 0.0 else 1.0
    inv_scale = 1.0 / scale
    vunits = max(_signal_units(ci, inv_scale), _signal_units(tot[ONCE_SIGNAL], inv_scale))
    # vheat (here rho, unread): a pair-once variant has no viscosity (forces_once refuses it)
    _write_row(i, tot, ssum, xw, min(hi, tot[ONCE_LENGTH]), rhoi, prho2[i], hi, qmin, rho, acc, deint, drho, divv,
               curlv, xsph_dv, hdt)
    vsig[i] = _signal_speed(i, vunits, scale, pos, vel, h, cs, nbr, nnb, box, alpha, beta, xi_frac, dcoef, b97)
