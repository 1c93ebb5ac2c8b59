"""Tests of the kernel registry (lmcb.engine.kernels): the kernels of Eqs. A.22–A.26 in 1D–3D.

The normalisation is checked by an independent quadrature of ``k.w`` (not by calling the
engine's own ``radial_integral``), against closed-form constants, and, for Werf, against
the paper's statement that its 4h truncation loses erfc(4) of the weight (A.28, A.33; SPEC §2).
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from lmcb.engine.kernels import KERNELS, get_kernel

DIMS = (1, 2, 3)
#: Surface of the unit sphere in d dimensions (two end points in 1D: two-sided kernels).
SURFACE = {1: 2.0, 2: 2.0 * math.pi, 3: 4.0 * math.pi}
#: Smoothing length of the tests: not 1, so that a wrong power of h would show.
H = 0.7

CASES = [(name, dim) for name in KERNELS for dim in DIMS]
IDS = [f"{name}-{dim}d" for name, dim in CASES]


def breakpoints(kernel) -> list[float]:
    """q where a profile piece ends (A.22 pieces at 1, 2) plus the support radius."""
    return sorted({p for p in (1.0, 2.0) if p < kernel.support} | {kernel.support})


def enclosed_weight(kernel, dim: int, h: float = H) -> float:
    """Integral of W over the ball r <= support h, by scipy quadrature of k.w."""
    def integrand(r):
        return SURFACE[dim] * r ** (dim - 1) * float(kernel.w(r, h, dim))

    edges = [0.0] + [p * h for p in breakpoints(kernel)]
    return math.fsum(
        quad(integrand, a, b, epsabs=1e-15, epsrel=1e-13, limit=200)[0]
        for a, b in zip(edges[:-1], edges[1:])
    )


def smooth_grid(kernel, n: int = 400) -> np.ndarray:
    """q in (0, support) away from q = 0 and from the breakpoints of the profile."""
    q = np.linspace(0.05, kernel.support - 0.01, n)
    for p in breakpoints(kernel):
        q = q[np.abs(q - p) > 0.01]
    return q


def test_registry_names_and_supports():
    expected = {"cubic": 2.0, "wendland_c2": 1.0, "fulk_quinn": 2.0, "gauss": 3.0, "erf": 4.0}
    assert {name: k.support for name, k in KERNELS.items()} == expected
    assert {k.equation for k in KERNELS.values()} == {"A.22", "A.23", "A.24", "A.25", "A.26"}
    with pytest.raises(ValueError, match="allowed"):
        get_kernel("no_such_kernel")


@pytest.mark.parametrize(("name", "dim"), CASES, ids=IDS)
def test_normalised_to_one(name, dim):
    # Werf loses erfc(4) ~ 1.5e-8 outside its support, well inside the 1e-6 tolerance.
    assert enclosed_weight(get_kernel(name), dim) == pytest.approx(1.0, abs=1e-6)


#: Closed-form C_d of W = C_d h^-d f(q): W3 (Monaghan 1992), W1 (A.23), W2 = W1 stretched by
#: two (its profiles are 8 and 16 times W1's at q/2), WG normalised over its 3h support,
#: Werf normalised over all space (A.26, A.31).
KNOWN_NORMS = {
    ("cubic", 1): 2.0 / 3.0,
    ("cubic", 2): 10.0 / (7.0 * math.pi),
    ("cubic", 3): 1.0 / math.pi,
    ("wendland_c2", 1): 5.0 / 4.0,
    ("wendland_c2", 2): 7.0 / math.pi,
    ("wendland_c2", 3): 21.0 / (2.0 * math.pi),
    ("fulk_quinn", 1): 5.0 / 64.0,
    ("fulk_quinn", 2): 7.0 / (64.0 * math.pi),
    ("fulk_quinn", 3): 21.0 / (256.0 * math.pi),
    ("gauss", 1): 1.0 / (math.sqrt(math.pi) * math.erf(3.0)),
    ("gauss", 2): 1.0 / (math.pi * (1.0 - math.exp(-9.0))),
    ("gauss", 3): 1.0 / (math.pi**1.5 * math.erf(3.0) - 6.0 * math.pi * math.exp(-9.0)),
    ("erf", 1): 1.0 / math.sqrt(math.pi),
    ("erf", 2): 1.0 / math.pi**1.5,
    ("erf", 3): 1.0 / (2.0 * math.pi**1.5),
}


@pytest.mark.parametrize(("name", "dim"), sorted(KNOWN_NORMS), ids=lambda v: str(v))
def test_known_normalisation_constants(name, dim):
    assert get_kernel(name).norm(dim) == pytest.approx(KNOWN_NORMS[name, dim], rel=1e-12)


@pytest.mark.parametrize("dim", DIMS)
def test_werf_truncation_loses_erfc4(dim):
    # A.26 is normalised over the whole space (A.31): cutting it at 4h loses erfc(4) (A.28),
    # 1.5417e-8, not the 2.769e-9 printed in A.33 (SPEC §2).
    loss = 1.0 - enclosed_weight(get_kernel("erf"), dim)
    assert loss == pytest.approx(math.erfc(4.0), abs=1e-10)


@pytest.mark.parametrize(("name", "dim"), CASES, ids=IDS)
def test_non_negative_and_zero_beyond_support(name, dim):
    kernel = get_kernel(name)
    inside = np.linspace(1e-3, kernel.support, 500) * H
    assert np.all(kernel.w(inside, H, dim) >= 0.0)
    # r/h must not round to just below the support, so the r grid starts a hair outside it;
    # with h = 1 the edge q = support itself is exact and already outside (q < support).
    beyond = np.linspace(kernel.support, 1.5 * kernel.support, 50) * H * (1.0 + 1e-12)
    edge = np.array([kernel.support])
    for w, r, h in ((kernel.w, beyond, H), (kernel.dwdr, beyond, H), (kernel.w, edge, 1.0),
                    (kernel.dwdr, edge, 1.0)):
        assert np.all(w(r, h, dim) == 0.0)


@pytest.mark.parametrize(("name", "dim"), CASES, ids=IDS)
def test_gradient_matches_finite_difference(name, dim):
    kernel = get_kernel(name)
    r = smooth_grid(kernel) * H
    step = 1e-6 * H
    fd = (kernel.w(r + step, H, dim) - kernel.w(r - step, H, dim)) / (2.0 * step)
    analytic = kernel.dwdr(r, H, dim)
    np.testing.assert_allclose(analytic, fd, rtol=1e-5, atol=1e-9 * np.max(np.abs(analytic)))


@pytest.mark.parametrize(("name", "dim"), CASES, ids=IDS)
def test_gradient_non_positive(name, dim):
    kernel = get_kernel(name)
    r = np.linspace(1e-3, 1.2 * kernel.support, 600) * H
    assert np.all(kernel.dwdr(r, H, dim) <= 0.0)


def test_werf_radial_weight_is_gaussian():
    # The 2D/3D Werf is built so that S_d r^(d-1) W is the 1D Gaussian 2/(sqrt(pi) h) e^-q^2
    # (App. A.2): finite at r = 0 although W itself diverges there.
    kernel = get_kernel("erf")
    r = np.linspace(0.01, 3.9, 50) * H
    gaussian = 2.0 / (math.sqrt(math.pi) * H) * np.exp(-(r / H) ** 2)
    for dim in DIMS:
        np.testing.assert_allclose(SURFACE[dim] * r ** (dim - 1) * kernel.w(r, H, dim), gaussian,
                                   rtol=1e-7)
