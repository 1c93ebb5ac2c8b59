"""Dissipative pressure terms of the inviscid runs (paper App. B, SPEC §4).

Pair functions only: they are called inside the pair loops of ``engine.step_loops`` and
compiled into them, so their cost is the arithmetic, not a call.
"""
from numba import njit

from engine.jitopts import FASTMATH


@njit(cache=True, fastmath=FASTMATH, error_model="numpy", inline="always")
def av_eta(vr, r2, hij, cij, alpha, beta, xi_frac, scale):
    """Monaghan's artificial viscosity in the paper's pressure form (B.2-B.4).

    eta_ij = alpha |mu_ij| + beta mu_ij^2 with
    mu_ij = h_ij v_ij.r_ij / (c_ij (r_ij^2 + xi^2)) for approaching pairs (v_ij.r_ij < 0)
    and 0 otherwise, xi^2 = xi_frac h_ij^2. The absolute value is SPEC §4's [decision]:
    B.3 as printed would make the linear term negative in compression.

    Parameters
    ----------
    vr : float
        v_ij . r_ij.
    r2 : float
        r_ij^2.
    hij, cij : float
        Pair smoothing length and mean sound speed c_ij = (c_i + c_j)/2.
    alpha, beta, xi_frac : float
        alpha_*, beta_* and xi^2 / h_ij^2 (paper: 1, 2, 0.01).
    scale : float
        Factor on mu_ij: 1, or Balsara's (f_i + f_j)/2 (B.5).
    """
    if vr >= 0.0:
        return 0.0
    # The floor keeps a cold pair (c -> 0, so p -> 0) finite: p eta then tends to rho v^2 terms.
    mu = scale * hij * vr / (max(cij, 1e-30) * (r2 + xi_frac * hij * hij))
    return -alpha * mu + beta * mu * mu
