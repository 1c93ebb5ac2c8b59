"""Exact solution of the Riemann problem for the 1D Euler equations of an ideal gas.

The initial data are two constant states ``W = (rho, u, p)`` separated at ``x0``.
The solution consists of a left wave (shock or rarefaction), a contact discontinuity
moving with ``u*`` and a right wave (shock or rarefaction). The star-region pressure
``p*`` is the root of the pressure function (Toro eq. 4.5)

    f(p) = f_L(p; W_L) + f_R(p; W_R) + (u_R - u_L) = 0,

with ``f_K`` the shock branch (eq. 4.6/4.7, constants eq. 4.8) for ``p > p_K`` and the
rarefaction branch otherwise. ``u*`` follows from eq. 4.9 and the solution at any
``(x, t)`` is found by sampling the self-similar wave pattern in ``S = (x - x0) / t``
(Toro §4.5, eqs. 4.50-4.63).

All equation numbers refer to E. F. Toro, *Riemann Solvers and Numerical Methods for
Fluid Dynamics*, 3rd ed., Springer (2009), chapter 4.

Public API
----------
star_state(left, right, gamma) -> (p_star, u_star)
wave_structure(left, right, gamma) -> WaveStructure
sample(x, t, left, right, gamma, x0=0.0) -> dict(rho, u, p, eint)
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from scipy.optimize import brentq

__all__ = ["WaveStructure", "star_state", "wave_structure", "sample"]


@dataclass(frozen=True)
class WaveStructure:
    """The wave pattern of one Riemann problem.

    Attributes
    ----------
    p_star, u_star : float
        Pressure and velocity of the star region (Toro eqs. 4.5, 4.9).
    rho_star_left, rho_star_right : float
        Densities either side of the contact (eqs. 4.50/4.53 and 4.57/4.60).
    left_wave, right_wave : str
        ``"shock"`` or ``"rarefaction"``.
    left_speeds, right_speeds : tuple of float
        ``(outer, inner)`` edge speeds of each wave: head and tail of a rarefaction
        (eqs. 4.55, 4.62); both equal the shock speed for a shock (eqs. 4.52, 4.59).
        The contact moves with ``u_star``.
    """

    p_star: float
    u_star: float
    rho_star_left: float
    rho_star_right: float
    left_wave: str
    right_wave: str
    left_speeds: tuple[float, float]
    right_speeds: tuple[float, float]


# --------------------------------------------------------------------------- validation


def _check_gamma(gamma: float) -> float:
    gamma = float(gamma)
    if not math.isfinite(gamma) or gamma <= 1.0:
        raise ValueError(f"gamma must be a finite number > 1, got {gamma!r}")
    return gamma


def _check_state(state: Sequence[float], side: str) -> tuple[float, float, float]:
    """Return ``(rho, u, p)`` as floats, refusing states the ideal-gas solution cannot take."""
    try:
        rho, u, p = (float(v) for v in state)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{side} state must be a sequence (rho_{side[0]}, u_{side[0]}, "
                         f"p_{side[0]}) of three numbers, got {state!r}") from exc
    s = side[0]
    for name, value in ((f"rho_{s}", rho), (f"u_{s}", u), (f"p_{s}", p)):
        if not math.isfinite(value):
            raise ValueError(f"{name} must be finite, got {value!r}")
    if rho <= 0.0:
        raise ValueError(f"rho_{s} must be positive, got {rho!r}")
    if p <= 0.0:
        raise ValueError(f"p_{s} must be positive, got {p!r}")
    return rho, u, p


def _sound_speed(rho: float, p: float, gamma: float) -> float:
    return math.sqrt(gamma * p / rho)


def _check_no_vacuum(wl, wr, gamma: float) -> None:
    """Pressure positivity condition, Toro eq. 4.40.

    When ``u_R - u_L >= 2 (a_L + a_R) / (gamma - 1)`` the two rarefactions cannot meet
    and a vacuum opens between them; ``f(p)`` then has no positive root.
    """
    a_l = _sound_speed(wl[0], wl[2], gamma)
    a_r = _sound_speed(wr[0], wr[2], gamma)
    du_crit = 2.0 * (a_l + a_r) / (gamma - 1.0)
    du = wr[1] - wl[1]
    if du >= du_crit:
        raise ValueError(
            f"initial data generate vacuum: u_r - u_l = {du!r} >= 2 (a_l + a_r)/(gamma - 1)"
            f" = {du_crit!r} (pressure positivity condition, Toro eq. 4.40)")


# --------------------------------------------------------------------- pressure function


def _f_side(p: float, rho_k: float, p_k: float, gamma: float) -> float:
    """One-sided pressure function ``f_K(p)`` of Toro eqs. 4.6-4.8.

    Shock branch for ``p > p_K`` (eq. 4.21), rarefaction branch otherwise (eq. 4.26).
    Both branches and their first derivatives agree at ``p = p_K``, so the choice at
    equality is immaterial.
    """
    if p > p_k:
        a_k = 2.0 / ((gamma + 1.0) * rho_k)
        b_k = (gamma - 1.0) / (gamma + 1.0) * p_k
        return (p - p_k) * math.sqrt(a_k / (p + b_k))
    c_k = _sound_speed(rho_k, p_k, gamma)
    return 2.0 * c_k / (gamma - 1.0) * ((p / p_k) ** ((gamma - 1.0) / (2.0 * gamma)) - 1.0)


def _solve_star(wl, wr, gamma: float) -> tuple[float, float]:
    """Root ``p*`` of eq. 4.5 and ``u*`` from eq. 4.9.

    ``f`` is monotone increasing and concave in ``p`` (Toro §4.3.1) and, when eq. 4.40
    holds, ``f(0) < 0``; so ``[0, p_hi]`` with ``f(p_hi) > 0`` brackets exactly one root
    and Brent's method cannot fail, unlike a Newton iteration from a poor guess.
    """
    rho_l, u_l, p_l = wl
    rho_r, u_r, p_r = wr
    du = u_r - u_l

    def f(p: float) -> float:
        return _f_side(p, rho_l, p_l, gamma) + _f_side(p, rho_r, p_r, gamma) + du

    p_hi = max(p_l, p_r)
    while f(p_hi) < 0.0:
        p_hi *= 4.0
    if f(p_hi) == 0.0:  # e.g. identical states: the root is the bracket end itself
        p_star = p_hi
    else:
        # xtol ~ 0 so the stopping test is purely relative: p* may be many orders of
        # magnitude below p_L, p_R (strong rarefactions), where an absolute tolerance
        # would return noise.
        p_star = brentq(f, 0.0, p_hi, xtol=1e-300, rtol=4.0 * np.finfo(float).eps,
                        maxiter=500)
    u_star = 0.5 * (u_l + u_r) + 0.5 * (_f_side(p_star, rho_r, p_r, gamma)
                                        - _f_side(p_star, rho_l, p_l, gamma))
    return p_star, u_star


# ------------------------------------------------------------------------ wave geometry


def _left_wave(rho: float, u: float, p: float, p_star: float, u_star: float, gamma: float):
    """Density behind, kind and edge speeds of a left-facing wave (Toro eqs. 4.50-4.55).

    Returns ``(rho_star, kind, (outer_speed, inner_speed))``. Right-facing waves reuse
    this through the mirror symmetry ``x -> -x, u -> -u`` (Toro §4.5).
    """
    a = _sound_speed(rho, p, gamma)
    ratio = p_star / p
    gm = (gamma - 1.0) / (gamma + 1.0)
    if p_star > p:
        rho_star = rho * (ratio + gm) / (gm * ratio + 1.0)                          # eq. 4.50
        s = u - a * math.sqrt((gamma + 1.0) / (2.0 * gamma) * ratio
                              + (gamma - 1.0) / (2.0 * gamma))                     # eq. 4.52
        return rho_star, "shock", (s, s)
    rho_star = rho * ratio ** (1.0 / gamma)                                          # eq. 4.53
    a_star = a * ratio ** ((gamma - 1.0) / (2.0 * gamma))                            # eq. 4.54
    return rho_star, "rarefaction", (u - a, u_star - a_star)                         # eq. 4.55


def _mirror(w):
    rho, u, p = w
    return rho, -u, p


def wave_structure(left: Sequence[float], right: Sequence[float],
                   gamma: float) -> WaveStructure:
    """Star state, wave types and wave speeds of the Riemann problem ``left | right``.

    Parameters
    ----------
    left, right : sequence of float
        Primitive states ``(rho, u, p)``; densities and pressures must be positive.
    gamma : float
        Ratio of specific heats, ``gamma > 1``.

    Returns
    -------
    WaveStructure

    Raises
    ------
    ValueError
        For non-finite or non-positive densities/pressures, ``gamma <= 1``, or data that
        violate the pressure positivity condition (Toro eq. 4.40, vacuum generation).
    """
    gamma = _check_gamma(gamma)
    wl = _check_state(left, "left")
    wr = _check_state(right, "right")
    _check_no_vacuum(wl, wr, gamma)
    p_star, u_star = _solve_star(wl, wr, gamma)
    rho_sl, kind_l, speeds_l = _left_wave(*wl, p_star, u_star, gamma)
    rho_sr, kind_r, speeds_r = _left_wave(*_mirror(wr), p_star, -u_star, gamma)
    return WaveStructure(
        p_star=p_star, u_star=u_star,
        rho_star_left=rho_sl, rho_star_right=rho_sr,
        left_wave=kind_l, right_wave=kind_r,
        left_speeds=speeds_l, right_speeds=(-speeds_r[0], -speeds_r[1]),
    )


def star_state(left: Sequence[float], right: Sequence[float],
               gamma: float) -> tuple[float, float]:
    """Pressure and velocity ``(p*, u*)`` of the star region (Toro eqs. 4.5, 4.9).

    Parameters
    ----------
    left, right : sequence of float
        Primitive states ``(rho, u, p)``; densities and pressures must be positive.
    gamma : float
        Ratio of specific heats, ``gamma > 1``.

    Returns
    -------
    (p_star, u_star) : tuple of float

    Raises
    ------
    ValueError
        See :func:`wave_structure`.
    """
    ws = wave_structure(left, right, gamma)
    return ws.p_star, ws.u_star


# ----------------------------------------------------------------------------- sampling


def _sample_left_of_contact(s: np.ndarray, w, p_star: float, u_star: float, rho_star: float,
                            kind: str, speeds: tuple[float, float], gamma: float):
    """Primitive variables at speeds ``s <= u*`` (Toro §4.5.1, Fig. 4.14 left half).

    Outside the wave the undisturbed state, inside the star region the star state and,
    for a rarefaction, the fan of eq. 4.56 in between.
    """
    rho_k, u_k, p_k = w
    rho = np.full_like(s, rho_star)
    u = np.full_like(s, u_star)
    p = np.full_like(s, p_star)

    outer, inner = speeds
    ahead = s <= outer
    rho[ahead], u[ahead], p[ahead] = rho_k, u_k, p_k

    if kind == "rarefaction":
        fan = (s > outer) & (s < inner)
        a_k = _sound_speed(rho_k, p_k, gamma)
        # eq. 4.56: the fan is the C+ characteristic family centred at (x0, 0).
        base = 2.0 / (gamma + 1.0) + (gamma - 1.0) / ((gamma + 1.0) * a_k) * (u_k - s[fan])
        rho[fan] = rho_k * base ** (2.0 / (gamma - 1.0))
        u[fan] = 2.0 / (gamma + 1.0) * (a_k + 0.5 * (gamma - 1.0) * u_k + s[fan])
        p[fan] = p_k * base ** (2.0 * gamma / (gamma - 1.0))
    return rho, u, p


def sample(x, t: float, left: Sequence[float], right: Sequence[float], gamma: float,
           x0: float = 0.0) -> dict[str, np.ndarray]:
    """Exact solution of the Riemann problem ``left | right`` at positions ``x``, time ``t``.

    Parameters
    ----------
    x : array_like
        Positions.
    t : float
        Time, ``t >= 0``; at ``t = 0`` the initial data are returned (``x < x0`` left,
        ``x >= x0`` right).
    left, right : sequence of float
        Primitive states ``(rho_l, u_l, p_l)`` and ``(rho_r, u_r, p_r)`` at ``t = 0`` for
        ``x < x0`` and ``x > x0``.
    gamma : float
        Ratio of specific heats, ``gamma > 1``.
    x0 : float, optional
        Initial position of the discontinuity.

    Returns
    -------
    dict
        ``rho``, ``u``, ``p`` and the specific internal energy
        ``eint = p / ((gamma - 1) rho)``, float arrays of the shape of ``x``.
        Points exactly on the contact (``S = u*``) take the left star state (Toro's
        convention in §4.5).

    Raises
    ------
    ValueError
        For invalid states or vacuum-generating data (see :func:`wave_structure`), and
        for negative or non-finite ``t`` or ``x0``.
    """
    ws = wave_structure(left, right, gamma)
    gamma = float(gamma)
    t = float(t)
    x0 = float(x0)
    if not math.isfinite(t) or t < 0.0:
        raise ValueError(f"t must be finite and non-negative, got {t!r}")
    if not math.isfinite(x0):
        raise ValueError(f"x0 must be finite, got {x0!r}")

    x = np.asarray(x, dtype=float)
    wl = tuple(float(v) for v in left)
    wr = tuple(float(v) for v in right)
    if t == 0.0:
        # The similarity variable is undefined at t = 0; only the sign of x - x0 matters.
        s = np.where(x < x0, -np.inf, np.inf)
    else:
        s = (x - x0) / t
    s = np.atleast_1d(s)

    rho = np.empty_like(s)
    u = np.empty_like(s)
    p = np.empty_like(s)

    lhs = s <= ws.u_star
    rho[lhs], u[lhs], p[lhs] = _sample_left_of_contact(
        s[lhs], wl, ws.p_star, ws.u_star, ws.rho_star_left, ws.left_wave, ws.left_speeds,
        gamma)

    # The right half is the left half of the mirrored problem x -> -x, u -> -u.
    rhs = ~lhs
    rho_m, u_m, p_m = _sample_left_of_contact(
        -s[rhs], _mirror(wr), ws.p_star, -ws.u_star, ws.rho_star_right, ws.right_wave,
        (-ws.right_speeds[0], -ws.right_speeds[1]), gamma)
    rho[rhs], u[rhs], p[rhs] = rho_m, -u_m, p_m

    shape = x.shape
    rho, u, p = rho.reshape(shape), u.reshape(shape), p.reshape(shape)
    return {"rho": rho, "u": u, "p": p, "eint": p / ((gamma - 1.0) * rho)}
