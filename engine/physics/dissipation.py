"""Dissipative pressure terms of the inviscid runs (paper App. B, SPEC §4).

Pair functions only: they are called inside the pair loops of ``lmcb.engine.step_loops`` and
compiled into them, so their cost is the arithmetic, not a call.
"""
from numba import njit

from lmcb.engine.jitopts import FASTMATH
from lmcb.engine.physics.terms import Dissipation, Param, register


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


@njit(cache=True, fastmath=FASTMATH, error_model="numpy", inline="always")
def m97_signal(ci, cj, vr, rinv, b):
    """Monaghan's (1997) signal velocity of a pair (B.16), v_sig = c_i + c_j - b w_ij.

    w_ij = v_ij.r_ij / r_ij; b = 1 is B.16 as the paper prints it, b = 2 the stronger form of
    Monaghan (1997) and Price (2012). A receding pair's -b w < 0 is dropped, so v_sig >= c_i + c_j
    (it is also the pair's Courant speed, which must not fall below the sound speeds).
    """
    w = vr * rinv
    return ci + cj - b * w if w < 0.0 else ci + cj


@njit(cache=True, fastmath=FASTMATH, error_model="numpy", inline="always")
def m97_pi(vr, rinv, ci, cj, rhoij, k, b):
    """Monaghan's (1997) signal-velocity viscosity Pi_ij (B.14), 0 for receding pairs.

    Pi_ij = -K v_sig w_ij / rho_ij with w_ij = v_ij.r_ij / r_ij < 0, rho_ij = (rho_i + rho_j)/2 and
    v_sig of ``m97_signal``.
    B.14 calls it eta_ij, but it is not the dimensionless factor of the pressure form (B.2): it
    has the units of p / rho^2 and enters the momentum equation beside p_i/rho_i^2 + p_j/rho_j^2
    (Monaghan 1997, Eq. 4.1): dv_i/dt = -sum_j m_j (p_i/rho_i^2 + p_j/rho_j^2 + Pi_ij) grad_i W_ij.
    Pi_ij >= 0, and its heating (1/2) m_j Pi_ij v_ij.grad_i W_ij >= 0 is the thermal part of B.15.

    Parameters
    ----------
    vr : float
        v_ij . r_ij.
    rinv : float
        1 / r_ij.
    ci, cj : float
        Sound speeds.
    rhoij : float
        (rho_i + rho_j) / 2.
    k, b : float
        K of B.14 and the factor b of w_ij in v_sig (``m97_signal``; B.16: 1).
    """
    if vr >= 0.0:
        return 0.0
    w = vr * rinv
    return -k * m97_signal(ci, cj, vr, rinv, b) * w / rhoij


register(Dissipation("none", "NONE", "none", block_steps=True))
register(Dissipation(
    "av", "AV", "Monaghan AV in pressure form (B.2-B.4)",
    block="av", block_description="Artificial-viscosity coefficients (B.3-B.4), of every AV form.",
    params=(Param("alpha", "alpha", 1.0, {"type": "number", "minimum": 0.0, "description": "alpha_* (linear term)."}),
            Param("beta", "beta", 2.0, {"type": "number", "minimum": 0.0, "description": "beta_* (quadratic term)."}),
            Param("xi_frac", "xi_frac", 0.01, {"type": "number", "minimum": 0.0,
                                               "description": "xi^2 / h_ij^2, the softening of B.4."})),
    block_steps=True))
register(Dissipation(
    "monaghan97", "MONAGHAN97", "Monaghan's (1997) signal-velocity viscosity (B.14-B.16)",
    block="monaghan97", block_description="Monaghan (1997) signal-velocity viscosity (B.14-B.16).",
    params=(Param("m97_k", "k", 1.0, {"type": "number", "exclusiveMinimum": 0.0,
                                      "description": "K of B.14 (paper: K ~ 1; with B.16's v_sig, K = 0.5 lets "
                                                     "colliding streams interpenetrate, docs/physics.md)."}),
            Param("m97_beta", "beta", 1.0, {"type": "number", "minimum": 0.0,
                                            "description": "b of the signal velocity c_i + c_j - b v_ij.r_ij/r_ij "
                                                           "(B.16 prints 1; Monaghan 1997 and Price 2012 use 2, "
                                                           "stronger for strong shocks)."}))))
