"""SPH kernels of the paper (App. A.2, Eqs. A.22–A.26) in 1D, 2D and 3D.

A kernel is data plus two scalar numba functions per dimension: the unnormalised
profile f(q) and its derivative df/dq, q = r/h. The normalised kernel is

    W(r, h) = C_d h^-d f(r/h),        dW/dr = C_d h^-(d+1) f'(r/h),

with C_d computed here by quadrature so that the integral of W over d-dimensional space
(two-sided in 1D) is one — not copied from the paper, whose printed constants are partly
garbled (SPEC §2 [decision]). The registry ``KERNELS`` is the single list of names that the
scene schema, the CLI and the tests enumerate.

Werf (A.26) has no finite self term: W(0) diverges while the radial weight 4 pi r^2 W stays
finite. Its normalisation is the untruncated one, so that the 4h truncation loses
erfc(4) ~ 1.5e-8 of the weight; the separation is floored at ``q_min`` by the callers
(SPEC §2). The Gaussian (A.25) is normalised over its truncated support instead, since its
truncation radius is an option and the paper defines no truncated variant.

References
----------
Lanzafame (2024), App. A.2; Monaghan (1992) for W3; Wendland (1995), Dehnen & Aly (2012)
for W1; Fulk & Quinn (1996) for W2.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from lmcb.engine.jitopts import FASTMATH

DIMENSIONS = (1, 2, 3)
#: Surface of the unit sphere in d dimensions (two points in 1D).
SPHERE_SURFACE = {1: 2.0, 2: 2.0 * math.pi, 3: 4.0 * math.pi}


# --- profiles (unnormalised), one pair (f, df/dq) per kernel and dimension -------------
@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def cubic_f(q):
    """B-spline M4 profile (A.22)."""
    if q < 1.0:
        return 1.0 - 1.5 * q * q + 0.75 * q * q * q
    if q < 2.0:
        t = 2.0 - q
        return 0.25 * t * t * t
    return 0.0


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def cubic_df(q):
    """d/dq of the B-spline profile (A.22)."""
    if q < 1.0:
        return -3.0 * q + 2.25 * q * q
    if q < 2.0:
        t = 2.0 - q
        return -0.75 * t * t
    return 0.0


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def wendland_c2_f(q):
    """Wendland C2 profile (1 - q)^4 (1 + 4q), 2D and 3D (A.23)."""
    if q < 1.0:
        t = 1.0 - q
        return t * t * t * t * (1.0 + 4.0 * q)
    return 0.0


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def wendland_c2_df(q):
    """d/dq (1 - q)^4 (1 + 4q) = -20 q (1 - q)^3 (A.23)."""
    if q < 1.0:
        t = 1.0 - q
        return -20.0 * q * t * t * t
    return 0.0


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def wendland_c2_1d_f(q):
    """Wendland C2 profile of 1D, (1 - q)^3 (1 + 3q) (A.23)."""
    if q < 1.0:
        t = 1.0 - q
        return t * t * t * (1.0 + 3.0 * q)
    return 0.0


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def wendland_c2_1d_df(q):
    """d/dq (1 - q)^3 (1 + 3q) = -12 q (1 - q)^2 (A.23)."""
    if q < 1.0:
        t = 1.0 - q
        return -12.0 * q * t * t
    return 0.0


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def fulk_quinn_f(q):
    """Fulk & Quinn profile (2 - q)^4 (1 + 2q), 2D and 3D (A.24)."""
    if q < 2.0:
        t = 2.0 - q
        return t * t * t * t * (1.0 + 2.0 * q)
    return 0.0


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def fulk_quinn_df(q):
    """d/dq (2 - q)^4 (1 + 2q) = -10 q (2 - q)^3 (A.24)."""
    if q < 2.0:
        t = 2.0 - q
        return -10.0 * q * t * t * t
    return 0.0


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def fulk_quinn_1d_f(q):
    """Fulk & Quinn profile of 1D, (2 - q)^3 (1 + 1.5q) (A.24)."""
    if q < 2.0:
        t = 2.0 - q
        return t * t * t * (1.0 + 1.5 * q)
    return 0.0


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def fulk_quinn_1d_df(q):
    """d/dq (2 - q)^3 (1 + 1.5q) = -6 q (2 - q)^2 (A.24)."""
    if q < 2.0:
        t = 2.0 - q
        return -6.0 * q * t * t
    return 0.0


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def gauss_f(q):
    """Gaussian profile exp(-q^2) (A.25), truncated at 3 (the registry's support)."""
    if q < 3.0:
        return math.exp(-q * q)
    return 0.0


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def gauss_df(q):
    """d/dq exp(-q^2) (A.25)."""
    if q < 3.0:
        return -2.0 * q * math.exp(-q * q)
    return 0.0


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def erf_1d_f(q):
    """Werf of 1D, exp(-q^2) (A.26 two-sided), truncated at 4."""
    if q < 4.0:
        return math.exp(-q * q)
    return 0.0


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def erf_1d_df(q):
    """d/dq exp(-q^2)."""
    if q < 4.0:
        return -2.0 * q * math.exp(-q * q)
    return 0.0


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def erf_2d_f(q):
    """Werf of 2D, exp(-q^2)/q (A.26): the radial weight 2 pi r W is Gaussian."""
    if q < 4.0:
        return math.exp(-q * q) / q
    return 0.0


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def erf_2d_df(q):
    """d/dq exp(-q^2)/q = -exp(-q^2) (1/q^2 + 2)."""
    if q < 4.0:
        return -math.exp(-q * q) * (1.0 / (q * q) + 2.0)
    return 0.0


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def erf_3d_f(q):
    """Werf of 3D, exp(-q^2)/q^2 (A.26): the radial weight 4 pi r^2 W is Gaussian."""
    if q < 4.0:
        return math.exp(-q * q) / (q * q)
    return 0.0


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def erf_3d_df(q):
    """d/dq exp(-q^2)/q^2 = -2 exp(-q^2) (1 + q^2)/q^3."""
    if q < 4.0:
        return -2.0 * math.exp(-q * q) * (1.0 + q * q) / (q * q * q)
    return 0.0



@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def erf_self_weight(volume, h, dim):
    """Werf's weight inside a particle's own volume element: erf(a/h) in 1D, 2D and 3D.

    ``volume`` = m_i / rho_i, a its radius as a d-ball (2a = V in 1D, pi a^2 in 2D,
    4/3 pi a^3 in 3D). The radial weight of Werf is the Gaussian (2/sqrt(pi) h) exp(-q^2) in
    every dimension (A.26, A.31), so the integral of W over the ball is erf(a/h): the finite
    self term j = i of the Shepard sum (A.37) for a kernel whose point value W(0) diverges
    (SPEC §2). Capped at the 4h truncation.
    """
    if dim == 3:
        a = (0.75 * volume / math.pi) ** (1.0 / 3.0)
    elif dim == 2:
        a = math.sqrt(volume / math.pi)
    else:
        a = 0.5 * volume
    return math.erf(min(a / h, 4.0))


# --- registry ---------------------------------------------------------------------------
@dataclass(frozen=True)
class Kernel:
    """One SPH kernel: its profiles per dimension and its properties.

    Attributes
    ----------
    name : str
        Registry name, as used in scene files and case ids.
    support : float
        Radius of the support in units of h (the profile is zero for q >= support).
    profiles : dict
        ``{dim: (name_of_f, name_of_df)}``: module-level function names in this module, so that
        generated step variants can import them by name.
    equation : str
        Paper equation the profile implements.
    finite_self_term : bool
        Whether W(0) is finite (False for Werf: no self contribution, SPEC §2).
    adaptive_allowed : bool
        Whether ASPH may use it (Werf is constant-h only, SPEC §5).
    normalise_to_infinity : bool
        Normalise the untruncated Gaussian radial weight over [0, inf) rather than over the
        support (Werf: its truncation loss erfc(4) is part of the paper's kernel, Table A.1).
    transcendental : bool
        Its profile calls exp. numba (without SVML) does not vectorise a pair loop that does, so the
        force loop evaluates each pair once for it (``lmcb.engine.scheme.Physics.pair_once``).
    """

    name: str
    support: float
    profiles: dict
    equation: str
    finite_self_term: bool = True
    adaptive_allowed: bool = True
    normalise_to_infinity: bool = False
    transcendental: bool = False
    description: str = ""
    _norm_cache: dict = field(default_factory=dict, compare=False, repr=False)

    def f(self, dim: int):
        """The njit profile f(q) of dimension ``dim``."""
        return globals()[self.profiles[_check_dim(dim)][0]]

    def df(self, dim: int):
        """The njit derivative df/dq of dimension ``dim``."""
        return globals()[self.profiles[_check_dim(dim)][1]]

    def norm(self, dim: int) -> float:
        """C_d such that the integral of C_d h^-d f(r/h) over R^d is one (SPEC §2)."""
        dim = _check_dim(dim)
        if dim not in self._norm_cache:
            weight = radial_integral(self.f(dim), dim, self.support)
            if self.normalise_to_infinity:
                # The profile is cut at the support; beyond it the untruncated radial weight
                # S_d q^(d-1) f is S_d exp(-q^2) in every dimension (A.31), whose tail is exact.
                weight += SPHERE_SURFACE[dim] * math.sqrt(math.pi) / 2.0 * math.erfc(self.support)
            self._norm_cache[dim] = 1.0 / weight
        return self._norm_cache[dim]

    # -- vectorised evaluation for tables, figures and tests (not used in the step) -------
    def w(self, r, h, dim: int):
        """W(r, h) evaluated elementwise (numpy arrays or scalars)."""
        q = np.asarray(r, dtype=float) / h
        return self.norm(dim) / h**dim * _apply(self.f(dim), q)

    def dwdr(self, r, h, dim: int):
        """dW/dr(r, h) evaluated elementwise."""
        q = np.asarray(r, dtype=float) / h
        return self.norm(dim) / h ** (dim + 1) * _apply(self.df(dim), q)


def radial_integral(f, dim: int, upper: float) -> float:
    """Integral of S_d q^(d-1) f(q) over [0, upper] (the d-dim volume integral of f(|x|))."""
    from scipy.integrate import quad

    surface = SPHERE_SURFACE[dim]

    def integrand(q):
        return surface * q ** (dim - 1) * f(q)

    # Split at the profile's breakpoints (q = 1, 2) so quad sees smooth pieces.
    points = [p for p in (1.0, 2.0) if p < upper]
    total, _ = quad(integrand, 0.0, upper, epsabs=1e-14, epsrel=1e-13, limit=200, points=points or None)
    return total


def _apply(f, q):
    q = np.asarray(q, dtype=float)
    out = np.fromiter((f(float(v)) for v in q.ravel()), dtype=float, count=q.size)
    return out.reshape(q.shape)


def _check_dim(dim: int) -> int:
    if dim not in DIMENSIONS:
        raise ValueError(f"dimension must be one of {DIMENSIONS} (got {dim!r})")
    return int(dim)


KERNELS: dict[str, Kernel] = {}


def register(kernel: Kernel) -> Kernel:
    """Add a kernel to the registry (names are unique)."""
    if kernel.name in KERNELS:
        raise ValueError(f"kernel {kernel.name!r} registered twice")
    KERNELS[kernel.name] = kernel
    return kernel


register(Kernel("cubic", 2.0, {d: ("cubic_f", "cubic_df") for d in DIMENSIONS}, "A.22",
                description="M4 cubic B-spline W3 (Monaghan 1992)"))
register(Kernel("wendland_c2", 1.0,
                {1: ("wendland_c2_1d_f", "wendland_c2_1d_df"),
                 2: ("wendland_c2_f", "wendland_c2_df"), 3: ("wendland_c2_f", "wendland_c2_df")},
                "A.23", description="Wendland C2 W1 (support h)"))
register(Kernel("fulk_quinn", 2.0,
                {1: ("fulk_quinn_1d_f", "fulk_quinn_1d_df"),
                 2: ("fulk_quinn_f", "fulk_quinn_df"), 3: ("fulk_quinn_f", "fulk_quinn_df")},
                "A.24", description="Fulk & Quinn (1996) W2"))
register(Kernel("gauss", 3.0, {d: ("gauss_f", "gauss_df") for d in DIMENSIONS}, "A.25", transcendental=True,
                description="Gaussian WG truncated at 3h, normalised over its support"))
register(Kernel("erf", 4.0,
                {1: ("erf_1d_f", "erf_1d_df"), 2: ("erf_2d_f", "erf_2d_df"), 3: ("erf_3d_f", "erf_3d_df")},
                "A.26", finite_self_term=False, adaptive_allowed=False, normalise_to_infinity=True, transcendental=True,
                description="Werf (Lanzafame 2010): Gaussian radial weight, truncated at 4h, constant h"))


def get_kernel(name: str) -> Kernel:
    """Look up a kernel by name, with an error that lists the allowed names."""
    try:
        return KERNELS[name]
    except KeyError:
        raise ValueError(f"unknown kernel {name!r}; allowed: {', '.join(KERNELS)}") from None
