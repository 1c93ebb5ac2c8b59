"""Sedov-Taylor point-blast similarity solution in a uniform, cold medium.

An energy ``E`` is released at ``t = 0`` at the origin of a gas of uniform density
``rho0`` and zero pressure. For ``t > 0`` a strong shock of radius

    r_s(t) = xi0 * (E t^2 / rho0)^(1 / (nu + 2))                                  (1)

runs out, where ``nu = 1, 2, 3`` is planar, cylindrical or spherical geometry. Behind the
shock the flow is self-similar in ``lam = r / r_s``:

    u = D f(lam),   rho = rho0 g(lam),   p = rho0 D^2 h(lam),   D = dr_s/dt = delta r_s / t,

with ``delta = 2 / (nu + 2)``. Substituting into the Euler equations (continuity,
momentum and entropy conservation ``D(p rho^-gamma)/Dt = 0``) gives three linear ODEs for
``f, g, h`` (Sedov 1959, ch. IV; Landau & Lifshitz, *Fluid Mechanics*, §106):

    (f - lam) g' + g f' + (nu - 1) f g / lam = 0                                   (2a)
    (f - lam) f' + h' / g = -(delta - 1)/delta f                                   (2b)
    (f - lam) (h'/h - gamma g'/g) = -2 (delta - 1)/delta                           (2c)

started from the strong-shock Rankine-Hugoniot values at ``lam = 1``

    f(1) = 2/(gamma + 1),   g(1) = (gamma + 1)/(gamma - 1),   h(1) = 2/(gamma + 1).   (3)

The constant ``xi0`` of (1) follows from conservation of the blast energy,

    E = sigma_nu int_0^{r_s} (rho u^2/2 + p/(gamma - 1)) r^(nu-1) dr
      = delta^2 sigma_nu I xi0^(nu+2) E,
    I = int_0^1 (g f^2/2 + h/(gamma - 1)) lam^(nu-1) dlam,                         (4)

so ``xi0 = (delta^2 sigma_nu I)^(-1/(nu+2))`` with ``sigma_nu = 2, 2 pi, 4 pi``. ``E`` is
thus the total energy for ``nu = 3``, the energy per unit length for ``nu = 2``, and for
``nu = 1`` the energy per unit area of the whole slab ``-r_s < x < r_s`` (both sides).
``delta^2 sigma_nu I`` is the ``alpha`` of Kamm & Timmes (2007), ``E = alpha rho0 r_s^(nu+2)/t^2``.

Direct inward integration of (2) as a three-dimensional system is unstable: it admits a
spurious mode ``V - 1/gamma ~ lam^(-nu)`` (``V = f/lam``) that grows without bound towards
the centre. That mode violates the first integral of (2) expressing that the energy
inside any similarity surface ``lam = const`` is constant, i.e. that the energy flux
through it vanishes, ``(rho u^2/2 + p/(gamma-1)) lam D = (rho u^2/2 + gamma p/(gamma-1)) u``
(Landau & Lifshitz §106):

    h = (gamma - 1) g lam^2 V^2 (1 - V) / (2 (gamma V - 1)).                        (5)

Eliminating ``h`` with (5) leaves, in ``s = ln lam`` and ``W = V - 1/gamma > 0``,

    d ln W/ds = gamma V [(nu (gamma-1) + 2) V - (nu + 2)]
                / (2 gamma W (1 - V) - gamma (gamma-1) V^2),                       (6a)
    d ln g/ds = -(nu V + W d ln W/ds) / (V - 1),                                    (6b)

an autonomous equation for ``W`` plus a quadrature for ``g``. ``W`` falls monotonically
from ``(gamma-1)/(gamma (gamma+1))`` at the shock to 0 at the centre, where the
right-hand sides tend to the constants ``2 + nu/(gamma-1)`` and ``nu/(gamma-1)``
(``rho ~ r^(nu/(gamma-1))``, ``p -> const``); in these logarithmic variables the
integration with scipy's ``solve_ivp`` stays well conditioned all the way to
``lam -> 0`` and has none of the isolated singular gamma of the closed-form solution.
In spherical geometry the numerator of (6a) changes sign at the shock for
``gamma >= 7`` and the solution has a different structure, so ``gamma < 7`` is required
there.

References
----------
L. I. Sedov, *Similarity and Dimensional Methods in Mechanics* (1959), ch. IV.
L. D. Landau & E. M. Lifshitz, *Fluid Mechanics*, 2nd ed. (1987), §106.
J. R. Kamm & F. X. Timmes, "On efficient generation of numerically robust Sedov
solutions", LA-UR-07-2849 (2007).

Public API
----------
xi0(gamma, nu=3) -> float
shock_radius(t, E, rho0, gamma, nu=3) -> float
shock_velocity(t, E, rho0, gamma, nu=3) -> float
profile(r, t, E, rho0, gamma, nu=3) -> dict(rho, u, p)
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.integrate import solve_ivp

__all__ = ["xi0", "shock_radius", "shock_velocity", "profile"]

#: Innermost similarity coordinate reached by the ODE integration; inside it the
#: centre asymptotics of eqs. (6) are used, whose relative error O(W) = O(lam^2) is
#: below 1e-23 there.
_LAM_MIN = 1e-12
_RTOL = 1e-11
_ATOL = 1e-13


# --------------------------------------------------------------------------- validation


def _check_gamma_nu(gamma: float, nu: int) -> tuple[float, int]:
    gamma = float(gamma)
    if not math.isfinite(gamma) or gamma <= 1.0:
        raise ValueError(f"gamma must be a finite number > 1, got {gamma!r}")
    if nu not in (1, 2, 3) or isinstance(nu, bool):
        raise ValueError(f"nu must be 1 (planar), 2 (cylindrical) or 3 (spherical), got {nu!r}")
    if nu == 3 and gamma >= 7.0:
        raise ValueError(f"gamma must be < 7 in spherical geometry (nu = 3), got {gamma!r}")
    return gamma, int(nu)


def _check_positive(name: str, value: float) -> float:
    value = float(value)
    if not math.isfinite(value) or value <= 0.0:
        raise ValueError(f"{name} must be finite and positive, got {value!r}")
    return value


# ----------------------------------------------------------------- similarity solution


@dataclass(frozen=True)
class _Similarity:
    """Dimensionless profiles of one ``(gamma, nu)``, tabulated as ``(ln W, ln g)`` in ``s``."""

    gamma: float
    nu: int
    alpha: float          # delta^2 sigma_nu I of eq. (4)
    sol: object           # scipy OdeSolution over s in [s_min, 0]
    s_min: float
    end: np.ndarray       # (ln W, ln g) at s_min, matched to the centre asymptotics

    def state(self, lam: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(f, g, h)`` of eq. (2) at ``0 <= lam <= 1``."""
        gamma, nu = self.gamma, self.nu
        s = np.log(np.maximum(lam, np.finfo(float).tiny))
        ln_w = np.empty_like(lam)
        ln_g = np.empty_like(lam)
        body = s >= self.s_min
        if np.any(body):
            ln_w[body], ln_g[body] = self.sol(s[body])[:2]
        # Centre asymptotics of eqs. (6): d ln W/ds -> 2 + nu/(gamma-1), d ln g/ds -> nu/(gamma-1).
        core = ~body
        ln_w[core] = self.end[0] + (2.0 + nu / (gamma - 1.0)) * (s[core] - self.s_min)
        ln_g[core] = self.end[1] + nu / (gamma - 1.0) * (s[core] - self.s_min)

        w = np.exp(ln_w)
        v = 1.0 / gamma + w
        # eq. (5) in logarithms: g lam^2 / W tends to a constant at the centre although each
        # factor vanishes, so form it before exponentiating.
        h = np.exp(ln_g + 2.0 * s - ln_w
                   + np.log((gamma - 1.0) * v * v * (1.0 - v) / (2.0 * gamma)))
        g = np.exp(ln_g)
        f = v * lam
        g[lam == 0.0] = 0.0
        return f, g, h


def _rhs(s: float, y: np.ndarray, gamma: float, nu: int) -> np.ndarray:
    """Eqs. (6) for ``y = (ln W, ln g, J)``, ``J`` the running energy integral of eq. (4)."""
    ln_w, ln_g, _ = y
    w = math.exp(ln_w)
    v = 1.0 / gamma + w
    dln_w = gamma * v * ((nu * (gamma - 1.0) + 2.0) * v - (nu + 2.0)) \
        / (2.0 * gamma * w * (1.0 - v) - gamma * (gamma - 1.0) * v * v)
    dln_g = -(nu * v + w * dln_w) / (v - 1.0)
    lam = math.exp(s)
    ln_h = ln_g + 2.0 * s - ln_w + math.log((gamma - 1.0) * v * v * (1.0 - v) / (2.0 * gamma))
    dj = (0.5 * math.exp(ln_g) * (lam * v) ** 2 + math.exp(ln_h) / (gamma - 1.0)) * lam ** nu
    return np.array([dln_w, dln_g, dj])


@lru_cache(maxsize=32)
def _similarity(gamma: float, nu: int) -> _Similarity:
    delta = 2.0 / (nu + 2.0)
    sigma = {1: 2.0, 2: 2.0 * math.pi, 3: 4.0 * math.pi}[nu]
    # eq. (3): V(1) = f(1) = 2/(gamma+1), so W(1) = (gamma-1)/(gamma (gamma+1)).
    y_shock = np.array([math.log((gamma - 1.0) / (gamma * (gamma + 1.0))),
                        math.log((gamma + 1.0) / (gamma - 1.0)),
                        0.0])
    s_min = math.log(_LAM_MIN)
    sol = solve_ivp(_rhs, (0.0, s_min), y_shock, method="DOP853", args=(gamma, nu),
                    rtol=_RTOL, atol=_ATOL, dense_output=True)
    if not sol.success:  # pragma: no cover - eqs. (6) are regular for the accepted gamma
        raise RuntimeError(f"Sedov similarity integration failed: {sol.message}")
    end = sol.y[:, -1]
    sim = _Similarity(gamma=gamma, nu=nu, alpha=0.0, sol=sol.sol, s_min=s_min, end=end[:2])
    # J decreases from 0 as s runs inwards; below _LAM_MIN only the thermal energy of the
    # (constant) central pressure contributes at leading order.
    h_centre = sim.state(np.array([0.0]))[2][0]
    integral = -end[2] + h_centre / (gamma - 1.0) * _LAM_MIN ** nu / nu
    return _Similarity(gamma=gamma, nu=nu, alpha=delta ** 2 * sigma * integral,
                       sol=sol.sol, s_min=s_min, end=end[:2])


# --------------------------------------------------------------------------- public API


def xi0(gamma: float, nu: int = 3) -> float:
    """Dimensionless shock-radius constant ``xi0`` of eq. (1), from energy conservation (4).

    Parameters
    ----------
    gamma : float
        Ratio of specific heats, ``gamma > 1``.
    nu : {1, 2, 3}
        Planar, cylindrical or spherical geometry.

    Returns
    -------
    float
        ``xi0 = alpha^(-1/(nu+2))``; e.g. 1.0328 for ``gamma = 1.4`` and 1.1517 for
        ``gamma = 5/3`` in spherical geometry.
    """
    gamma, nu = _check_gamma_nu(gamma, nu)
    return _similarity(gamma, nu).alpha ** (-1.0 / (nu + 2.0))


def shock_radius(t: float, E: float, rho0: float, gamma: float, nu: int = 3) -> float:
    """Shock radius ``r_s = xi0 (E t^2 / rho0)^(1/(nu+2))``, eq. (1).

    Parameters
    ----------
    t : float
        Time since the explosion, ``t > 0``.
    E : float
        Blast energy (total for ``nu = 3``, per unit length for ``nu = 2``, per unit area
        of the whole slab for ``nu = 1``).
    rho0 : float
        Density of the undisturbed medium.
    gamma : float
        Ratio of specific heats, ``gamma > 1``.
    nu : {1, 2, 3}
        Planar, cylindrical or spherical geometry.

    Returns
    -------
    float
    """
    t = _check_positive("t", t)
    E = _check_positive("E", E)
    rho0 = _check_positive("rho0", rho0)
    return xi0(gamma, nu) * (E * t * t / rho0) ** (1.0 / (nu + 2.0))


def shock_velocity(t: float, E: float, rho0: float, gamma: float, nu: int = 3) -> float:
    """Shock speed ``D = dr_s/dt = 2 r_s / ((nu + 2) t)``, the time derivative of eq. (1).

    Parameters
    ----------
    t, E, rho0, gamma, nu
        As in :func:`shock_radius`.

    Returns
    -------
    float
    """
    return 2.0 / (nu + 2.0) * shock_radius(t, E, rho0, gamma, nu) / float(t)


def profile(r, t: float, E: float, rho0: float, gamma: float,
            nu: int = 3) -> dict[str, np.ndarray]:
    """Density, velocity and pressure of the Sedov-Taylor blast wave.

    Parameters
    ----------
    r : array_like
        Distance from the centre (``|x|`` for the planar case), ``r >= 0``.
    t, E, rho0, gamma, nu
        As in :func:`shock_radius`.

    Returns
    -------
    dict
        ``rho``, ``u`` (radial velocity, away from the centre) and ``p``, float arrays of
        the shape of ``r``. Outside the shock (``r > r_s``) the undisturbed state
        ``(rho0, 0, 0)``; at ``r = r_s`` the strong-shock state of eq. (3); at the centre
        ``rho = u = 0`` and a finite pressure.

    Raises
    ------
    ValueError
        For ``gamma <= 1``, ``nu`` not in {1, 2, 3}, non-positive ``t``, ``E``, ``rho0``
        or negative/non-finite ``r``.
    """
    gamma, nu = _check_gamma_nu(gamma, nu)
    r = np.asarray(r, dtype=float)
    if not np.all(np.isfinite(r)) or np.any(r < 0.0):
        raise ValueError("r must be finite and non-negative")
    r_s = shock_radius(t, E, rho0, gamma, nu)
    d = shock_velocity(t, E, rho0, gamma, nu)

    lam = np.atleast_1d(r / r_s)
    rho = np.full_like(lam, float(rho0))
    u = np.zeros_like(lam)
    p = np.zeros_like(lam)

    post = lam <= 1.0
    f, g, h = _similarity(gamma, nu).state(lam[post])
    rho[post] = rho0 * g
    u[post] = d * f
    p[post] = rho0 * d * d * h
    return {"rho": rho.reshape(r.shape), "u": u.reshape(r.shape), "p": p.reshape(r.shape)}
