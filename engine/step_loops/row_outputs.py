"""A force-loop row's outputs from its sums: how ``forces`` and ``forces_once`` both finish a particle."""

from numba import njit

from lmcb.engine.jitopts import FASTMATH

from .config import CONTINUITY, CURL, REFINE, VISCOSITY, XSPH, XSPH_SHEPARD

#: The sums of a force-loop row, in this order (``forces`` passes them as a tuple, ``forces_once`` holds
#: them in its buffer): acceleration (3), deps/dt, sum_j m_j v_ij . grad W, curl (3), XSPH (3) and its
#: weights' sum, the refinements' pressure gradient G (3), Shepard sum and volume divergence D.
SUM_ACC = 0
SUM_DE = 3
SUM_DV = 4
SUM_CURL = 5
SUM_XSPH = 8
SUM_XW = 11
SUM_GRAD = 12
SUM_SHEP = 15
SUM_DVOL = 16
ROW_SUMS = 17


# The arrays one by one, not in a tuple: numba (0.68) loses the writes of an inlined function into arrays
# it receives in a tuple inside a parallel loop (tests/test_pair_once.py would catch it). At most 30
# arguments: a longer call compiles to CALL_FUNCTION_EX, which numba's inliner refuses.
@njit(cache=True, fastmath=FASTMATH, error_model="numpy", inline="always")
def _write_row(i, s, shep, xw, length, rhoi, pri, hi, qmin, vheat, acc, deint, drho, divv, curlv, xsph_dv, hdt):
    """Row i of the force loop's outputs but the signal speed (``_signal_speed``).

    ``s`` holds the row's sums (``SUM_*`` order); ``shep`` (S_i) and ``xw`` (the XSPH weights' sum)
    include the particle's own term; ``length`` is the step length before its q_min h_i floor. With
    REFINE grad p_i = G_i / S_i (A.39), div v_i = -D_i / S_i (A.37) and the reversible heating
    -(p_i/rho_i) div v_i; otherwise div v_i = -(1/rho_i) sum_j m_j v_ij . grad W.
    """
    de = s[SUM_DE]
    if REFINE:
        inv_s = 1.0 / max(shep, 1e-300)
        acc[i, 0] = s[SUM_ACC] - s[SUM_GRAD] * inv_s / rhoi
        acc[i, 1] = s[SUM_ACC + 1] - s[SUM_GRAD + 1] * inv_s / rhoi
        acc[i, 2] = s[SUM_ACC + 2] - s[SUM_GRAD + 2] * inv_s / rhoi
        div = -s[SUM_DVOL] * inv_s
        de = de - pri * rhoi * div
    else:
        div = -s[SUM_DV] / rhoi
        acc[i, 0] = s[SUM_ACC]
        acc[i, 1] = s[SUM_ACC + 1]
        acc[i, 2] = s[SUM_ACC + 2]
    if VISCOSITY:
        de += vheat[i]
    deint[i] = de
    if CONTINUITY:
        drho[i] = -rhoi * div
    divv[i] = div
    if CURL:
        curlv[i, 0] = -s[SUM_CURL] / rhoi
        curlv[i, 1] = -s[SUM_CURL + 1] / rhoi
        curlv[i, 2] = -s[SUM_CURL + 2] / rhoi
    if XSPH:
        inv_xw = 1.0 / xw if XSPH_SHEPARD else 1.0
        xsph_dv[i, 0] = s[SUM_XSPH] * inv_xw
        xsph_dv[i, 1] = s[SUM_XSPH + 1] * inv_xw
        xsph_dv[i, 2] = s[SUM_XSPH + 2] * inv_xw
    hdt[i] = max(length, qmin * hi)
