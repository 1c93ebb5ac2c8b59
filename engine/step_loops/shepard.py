"""The refinements' Shepard sums before the force loop (``refine_gradient: conservative``)."""

from numba import njit, prange

from lmcb.engine.jitopts import FASTMATH, PARALLEL

from .pair import _inverse_box, _pair_geometry, _pair_weight, _self_weight


@njit(parallel=PARALLEL, cache=True, fastmath=FASTMATH, error_model="numpy")
def shepard_sums(pos, mass, h, rho, nbr, nnb, rows, box, qmin, shep):
    """S_i = sum_{j=1..N} (m_j/rho_j) W_ij of ``rows``, the particle's own term included (A.37;
    for Werf the weight inside its own volume, ``_self_weight``), into ``shep``.

    The conservative force pairs p_i/S_i with its neighbours' p_j/S_j, so every S must be known
    before the force loop starts: the loop's own running sum is i's alone.
    """
    bx, by, bz = box[0], box[1], box[2]
    ibx, iby, ibz = _inverse_box(box)
    for a in prange(rows.shape[0]):
        i = rows[a]
        xi, yi, zi, hi = pos[i, 0], pos[i, 1], pos[i, 2], h[i]
        s = _self_weight(mass[i], rho[i], hi)
        for k in range(nnb[i]):
            j = nbr[i, k]
            _, _, _, _, r, _, hinv, q, _ = _pair_geometry(xi, yi, zi, hi, j, pos, h, bx, by, bz, ibx, iby, ibz, qmin)
            s += mass[j] / rho[j] * _pair_weight(r, q, hinv, 1.0 / hi, h[j], qmin)
        shep[i] = s
