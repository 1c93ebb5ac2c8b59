"""Verification of the analytic reference solutions in ``lmcb.exact``.

The references are checked against published numbers (Toro 2009, Tables 4.2/4.3; Sedov's
tables as reproduced by Kamm 2000; Landau & Lifshitz §106) and against the conservation
laws they must satisfy, so that a wrong reference cannot silently pass a wrong engine.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from lmcb.exact import riemann, sedov

GAMMA = 1.4
SOD_LEFT, SOD_RIGHT = (1.0, 0.0, 1.0), (0.125, 0.0, 0.1)


# ----------------------------------------------------------------------------- helpers


def _matches_printed(value: float, printed: str, rel: float = 1e-4) -> bool:
    """True when ``value`` agrees with a tabulated number to its printed precision or ``rel``.

    Toro prints 5-6 significant digits; for tiny entries (p* = 0.00189) the printed
    precision, not a relative tolerance, is what the table guarantees.
    """
    decimals = len(printed.split(".")[1]) if "." in printed else 0
    tol = max(0.5 * 10.0 ** (-decimals), rel * abs(float(printed)))
    return abs(value - float(printed)) <= tol * (1.0 + 1e-12)


def _conserved(sol, gamma):
    rho, u, p = sol["rho"], sol["u"], sol["p"]
    return np.array([rho, rho * u, p / (gamma - 1.0) + 0.5 * rho * u * u])


def _flux(state, gamma):
    rho, u, p = state
    energy = p / (gamma - 1.0) + 0.5 * rho * u * u
    return np.array([rho * u, rho * u * u + p, u * (energy + p)])


def _integrate_piecewise(fn, a: float, b: float, breaks, order: int = 48) -> np.ndarray:
    """Gauss-Legendre quadrature on each smooth piece between the wave positions.

    The exact solution is smooth between waves, so splitting there makes the quadrature
    accurate to rounding; integrating across a jump would not.
    """
    nodes, weights = np.polynomial.legendre.leggauss(order)
    edges = np.unique(np.clip(np.concatenate([[a, b], np.asarray(breaks, float)]), a, b))
    total = 0.0
    for lo, hi in zip(edges[:-1], edges[1:]):
        x = 0.5 * (hi - lo) * nodes + 0.5 * (hi + lo)
        total = total + 0.5 * (hi - lo) * (fn(x) @ weights)
    return total


def _wave_positions(ws: riemann.WaveStructure, x0: float, t: float) -> list[float]:
    speeds = [*ws.left_speeds, ws.u_star, *ws.right_speeds]
    return [x0 + s * t for s in speeds]


def _entropy(rho, p, gamma):
    return p / rho ** gamma


# --------------------------------------------------------------------- Riemann: tables

# Toro (2009), Table 4.1 (data) with Tables 4.2 (p*, u*) and 4.3 (rho*_L, rho*_R), gamma = 1.4.
TORO_TESTS = {
    "1-sod": ((1.0, 0.0, 1.0), (0.125, 0.0, 0.1), ("0.30313", "0.92745", "0.42632", "0.26557")),
    "2-123": ((1.0, -2.0, 0.4), (1.0, 2.0, 0.4), ("0.00189", "0.00000", "0.02185", "0.02185")),
    "3-blast-left": ((1.0, 0.0, 1000.0), (1.0, 0.0, 0.01),
                     ("460.894", "19.5975", "0.57506", "5.99924")),
    "4-blast-right": ((1.0, 0.0, 0.01), (1.0, 0.0, 100.0),
                      ("46.0950", "-6.19633", "5.99242", "0.57511")),
    "5-collision": ((5.99924, 19.5975, 460.894), (5.99242, -6.19633, 46.0950),
                    ("1691.64", "8.68975", "14.2823", "31.0426")),
}


@pytest.mark.parametrize("name", TORO_TESTS)
def test_star_region_matches_toro_tables(name):
    left, right, printed = TORO_TESTS[name]
    ws = riemann.wave_structure(left, right, GAMMA)
    got = (ws.p_star, ws.u_star, ws.rho_star_left, ws.rho_star_right)
    for label, value, ref in zip(("p*", "u*", "rho*L", "rho*R"), got, printed):
        assert _matches_printed(value, ref), f"{name}: {label} = {value!r}, Toro {ref}"
    assert riemann.star_state(left, right, GAMMA) == (ws.p_star, ws.u_star)


def test_sod_star_state_to_1e_4():
    p_star, u_star = riemann.star_state(SOD_LEFT, SOD_RIGHT, GAMMA)
    assert p_star == pytest.approx(0.30313, rel=1e-4)
    assert u_star == pytest.approx(0.92745, rel=1e-4)


def test_sod_wave_positions_and_plateaus_at_t_025():
    """Toro test 1 on [0, 1], x0 = 0.5, t = 0.25: left fan, contact and right shock.

    Expected positions follow from Toro's tabulated p*, u* through eqs. 4.54-4.55 and 4.59;
    the sampled profile is located independently from its jumps and kinks.
    """
    x0, t = 0.5, 0.25
    p_star, u_star = 0.30313, 0.92745
    a_l = math.sqrt(GAMMA * SOD_LEFT[2] / SOD_LEFT[0])
    a_r = math.sqrt(GAMMA * SOD_RIGHT[2] / SOD_RIGHT[0])
    a_star_l = a_l * (p_star / SOD_LEFT[2]) ** ((GAMMA - 1) / (2 * GAMMA))
    s_shock = a_r * math.sqrt((GAMMA + 1) / (2 * GAMMA) * p_star / SOD_RIGHT[2]
                              + (GAMMA - 1) / (2 * GAMMA))
    expected = {"head": x0 - a_l * t, "tail": x0 + (u_star - a_star_l) * t,
                "contact": x0 + u_star * t, "shock": x0 + s_shock * t}
    assert expected["shock"] == pytest.approx(0.93804, abs=1e-5)
    assert expected["contact"] == pytest.approx(0.73186, abs=1e-5)

    x = np.linspace(0.0, 1.0, 100_001)
    dx = x[1] - x[0]
    sol = riemann.sample(x, t, SOD_LEFT, SOD_RIGHT, GAMMA, x0=x0)
    rho, u, p = sol["rho"], sol["u"], sol["p"]

    jumps = np.abs(np.diff(rho))
    contact_i, shock_i = sorted(np.argsort(jumps)[-2:])
    # The fan ends where the velocity reaches its star-region plateau.
    in_fan = np.nonzero(u[:contact_i] < u[contact_i] - 1e-12)[0]
    found = {
        "head": x[np.argmax(rho < SOD_LEFT[0] - 1e-12)],
        "tail": x[in_fan[-1]],
        "contact": 0.5 * (x[contact_i] + x[contact_i + 1]),
        "shock": 0.5 * (x[shock_i] + x[shock_i + 1]),
    }
    # Toro's p*, u* carry 5 significant digits: ~1e-5 t in the positions, plus the grid.
    for key in expected:
        assert found[key] == pytest.approx(expected[key], abs=2 * dx + 1e-5), key

    # Pressure and velocity are continuous at the contact, density is not.
    assert abs(p[contact_i + 1] - p[contact_i]) < 1e-12
    assert abs(u[contact_i + 1] - u[contact_i]) < 1e-12
    assert jumps[contact_i] == pytest.approx(0.42632 - 0.26557, abs=1e-4)

    def at(xq):
        return {k: float(v[np.argmin(np.abs(x - xq))]) for k, v in sol.items()}

    assert at(0.1)["rho"] == 1.0 and at(0.1)["p"] == 1.0 and at(0.1)["u"] == 0.0
    assert at(0.97)["rho"] == 0.125 and at(0.97)["p"] == 0.1 and at(0.97)["u"] == 0.0
    for xq, rho_ref in ((0.6, 0.42632), (0.85, 0.26557)):
        s = at(xq)
        assert s["rho"] == pytest.approx(rho_ref, abs=1e-5)
        assert s["p"] == pytest.approx(0.30313, abs=1e-5)
        assert s["u"] == pytest.approx(0.92745, abs=1e-5)
    # Toro's Fig. 4.7: eint in the star region, p*/(0.4 rho*).
    assert at(0.6)["eint"] == pytest.approx(0.30313 / (0.4 * 0.42632), rel=1e-4)
    assert at(0.85)["eint"] == pytest.approx(0.30313 / (0.4 * 0.26557), rel=1e-4)


# --------------------------------------------------------------- Riemann: conservation

CONSERVATION_CASES = {
    **{k: (v[0], v[1], 1.4) for k, v in TORO_TESTS.items()},
    "colliding": ((1.0, 1.0, 1.0), (1.0, -1.0, 1.0), 1.4),
    "sod-gamma-5/3": (SOD_LEFT, SOD_RIGHT, 5.0 / 3.0),
    "moving-contact-5/3": ((2.0, 0.7, 3.0), (0.5, 0.3, 0.4), 5.0 / 3.0),
}


@pytest.mark.parametrize("name", CONSERVATION_CASES)
def test_sampled_profile_conserves_mass_momentum_energy(name):
    """On a domain the waves have not left, d/dt int U dx = F(a) - F(b) exactly."""
    left, right, gamma = CONSERVATION_CASES[name]
    x0, t = 0.3, 0.2
    ws = riemann.wave_structure(left, right, gamma)
    reach = max(abs(s) for s in (*ws.left_speeds, *ws.right_speeds)) * t
    a, b = x0 - 1.5 * reach - 0.1, x0 + 1.1 * reach + 0.2

    def u_at(time):
        return lambda xs: _conserved(riemann.sample(xs, time, left, right, gamma, x0), gamma)

    initial = _integrate_piecewise(u_at(0.0), a, b, [x0])
    final = _integrate_piecewise(u_at(t), a, b, _wave_positions(ws, x0, t))
    expected = initial + t * (_flux(left, gamma) - _flux(right, gamma))
    scale = np.abs(initial) + t * np.abs(_flux(left, gamma)) + t * np.abs(_flux(right, gamma))
    np.testing.assert_allclose(final, expected, rtol=0, atol=1e-11 * scale.max())
    assert final[0] > 0.0


def test_sod_mass_over_unit_domain():
    """Sod on [0, 1] at t = 0.25: no flux through the walls, mass stays 0.5 + 0.0625."""
    ws = riemann.wave_structure(SOD_LEFT, SOD_RIGHT, GAMMA)
    mass = _integrate_piecewise(
        lambda xs: riemann.sample(xs, 0.25, SOD_LEFT, SOD_RIGHT, GAMMA, x0=0.5)["rho"],
        0.0, 1.0, _wave_positions(ws, 0.5, 0.25))
    assert mass == pytest.approx(0.5625, rel=1e-12)


# ---------------------------------------------------------- Riemann: wave configurations


def test_symmetric_colliding_flow_has_two_shocks():
    """(1, 1, 1) | (1, -1, 1): two equal shocks reflect the flow to rest, u* = 0."""
    gamma, left, right = 1.4, (1.0, 1.0, 1.0), (1.0, -1.0, 1.0)
    ws = riemann.wave_structure(left, right, gamma)
    assert ws.left_wave == ws.right_wave == "shock"
    assert ws.u_star == pytest.approx(0.0, abs=1e-13)
    assert ws.rho_star_left == pytest.approx(ws.rho_star_right, rel=1e-13)
    assert ws.left_speeds[0] == pytest.approx(-ws.right_speeds[0], rel=1e-13)

    # Closed form: (p* - p) sqrt(A / (p* + B)) = u (Toro eq. 4.21) is a quadratic in p*.
    rho, u, p = left
    a_k = 2.0 / ((gamma + 1.0) * rho)
    b_k = (gamma - 1.0) / (gamma + 1.0) * p
    c = u * u / a_k
    q = 0.5 * (c + math.sqrt(c * c + 4.0 * c * (p + b_k)))
    assert ws.p_star == pytest.approx(p + q, rel=1e-12)

    x = np.linspace(-1.0, 1.0, 2001)
    sol = riemann.sample(x, 0.4, left, right, gamma)
    np.testing.assert_allclose(sol["rho"], sol["rho"][::-1], rtol=1e-14)
    np.testing.assert_allclose(sol["p"], sol["p"][::-1], rtol=1e-14)
    np.testing.assert_allclose(sol["u"], -sol["u"][::-1], atol=1e-14)
    centre = riemann.sample(0.0, 0.4, left, right, gamma)
    assert float(centre["p"]) == pytest.approx(ws.p_star) and float(centre["u"]) == 0.0
    # Compression: both shocks raise density and entropy of the gas they pass.
    assert ws.rho_star_left > rho
    assert _entropy(ws.rho_star_left, ws.p_star, gamma) > _entropy(rho, p, gamma)


def test_123_problem_has_two_isentropic_rarefactions():
    """Toro test 2: (1, -2, 0.4) | (1, 2, 0.4), two symmetric rarefactions, p* ~ 0.00189."""
    left, right, _ = TORO_TESTS["2-123"]
    ws = riemann.wave_structure(left, right, GAMMA)
    assert ws.left_wave == ws.right_wave == "rarefaction"
    assert ws.p_star < left[2] and ws.rho_star_left < left[0]

    t = 0.15
    x = np.linspace(-1.0, 1.0, 40_001)
    sol = riemann.sample(x, t, left, right, GAMMA)
    rho, u, p = sol["rho"], sol["u"], sol["p"]
    # No discontinuities anywhere: the solution is Lipschitz, jumps scale with dx.
    dx = x[1] - x[0]
    assert np.max(np.abs(np.diff(rho))) < 10 * dx
    assert np.max(np.abs(np.diff(u))) < 10 * dx
    np.testing.assert_allclose(rho, rho[::-1], rtol=1e-12)
    np.testing.assert_allclose(u, -u[::-1], atol=1e-12)

    fan = (x > ws.left_speeds[0] * t) & (x < ws.left_speeds[1] * t)
    assert fan.sum() > 1000
    a = np.sqrt(GAMMA * p / rho)
    # Across a left rarefaction entropy and the right-going Riemann invariant are constant
    # (Toro eqs. 4.53-4.56 are built on exactly these).
    np.testing.assert_allclose(_entropy(rho, p, GAMMA)[fan], _entropy(1.0, 0.4, GAMMA),
                               rtol=1e-12)
    a_l = math.sqrt(GAMMA * 0.4)
    np.testing.assert_allclose((u + 2 * a / (GAMMA - 1))[fan], -2.0 + 2 * a_l / (GAMMA - 1),
                               rtol=1e-12)
    # Inside a centred fan every point is sonic along its own characteristic: u - a = x/t.
    np.testing.assert_allclose((u - a)[fan], x[fan] / t, atol=1e-12)
    assert float(riemann.sample(0.0, t, left, right, GAMMA)["rho"]) == pytest.approx(
        0.02185, abs=5e-6)


RH_CASES = {
    "sod": (SOD_LEFT, SOD_RIGHT),
    "mirrored-sod": (SOD_RIGHT, SOD_LEFT),
    "colliding": ((1.0, 2.0, 1.0), (0.5, -1.0, 0.3)),
    "strong-blast": ((1.0, 0.0, 1000.0), (1.0, 0.0, 0.01)),
    "moving": ((2.0, 0.7, 3.0), (0.5, 0.3, 0.4)),
}


@pytest.mark.parametrize("gamma", [5.0 / 3.0, 1.4])
@pytest.mark.parametrize("name", RH_CASES)
def test_sampled_states_satisfy_rankine_hugoniot(name, gamma):
    """Across every sampled shock F(U_2) - F(U_1) = S (U_2 - U_1); across the contact u, p
    are continuous; shocks raise entropy, rarefactions keep it."""
    left, right = RH_CASES[name]
    x0, t = 0.0, 0.1
    ws = riemann.wave_structure(left, right, gamma)
    shocks = [(ws.left_speeds[0], ws.left_wave), (ws.right_speeds[0], ws.right_wave)]
    assert any(kind == "shock" for _, kind in shocks), "case must contain a shock"

    eps = 1e-9
    for speed, kind in shocks:
        if kind != "shock":
            continue
        xs = np.array([x0 + speed * t - eps, x0 + speed * t + eps])
        sol = riemann.sample(xs, t, left, right, gamma, x0)
        states = [(sol["rho"][i], sol["u"][i], sol["p"][i]) for i in range(2)]
        u1, u2 = _conserved(sol, gamma).T
        jump_flux = _flux(states[1], gamma) - _flux(states[0], gamma)
        np.testing.assert_allclose(jump_flux, speed * (u2 - u1),
                                   rtol=1e-9, atol=1e-9 * np.abs(jump_flux).max())
        assert sol["rho"][0] != pytest.approx(sol["rho"][1], rel=1e-3)
        # Gas enters a shock from its undisturbed side (the right one for a right shock)
        # and must leave it with higher entropy.
        upstream, downstream = (states[1], states[0]) if speed > ws.u_star else states
        assert _entropy(downstream[0], downstream[2], gamma) > _entropy(
            upstream[0], upstream[2], gamma)

    xc = np.array([x0 + ws.u_star * t - eps, x0 + ws.u_star * t + eps])
    c = riemann.sample(xc, t, left, right, gamma, x0)
    assert c["p"][0] == pytest.approx(c["p"][1], rel=1e-12)
    assert c["u"][0] == pytest.approx(c["u"][1], rel=1e-12, abs=1e-12)
    assert c["rho"][0] == pytest.approx(ws.rho_star_left, rel=1e-12)
    assert c["rho"][1] == pytest.approx(ws.rho_star_right, rel=1e-12)


def test_gamma_5_3_strong_shock_limit():
    """A very strong shock in gamma = 5/3 compresses towards (gamma+1)/(gamma-1) = 4."""
    ws = riemann.wave_structure((1.0, 0.0, 1e6), (1.0, 0.0, 1e-6), 5.0 / 3.0)
    assert ws.right_wave == "shock"
    assert ws.rho_star_right == pytest.approx(4.0, rel=1e-5)
    assert ws.rho_star_right < 4.0


# ------------------------------------------------------------- Riemann: API behaviour


def test_sample_shapes_eint_and_initial_data():
    x = np.linspace(-1, 1, 12).reshape(3, 4)
    sol = riemann.sample(x, 0.1, SOD_LEFT, SOD_RIGHT, GAMMA)
    assert set(sol) == {"rho", "u", "p", "eint"}
    assert all(v.shape == x.shape for v in sol.values())
    np.testing.assert_allclose(sol["eint"], sol["p"] / ((GAMMA - 1) * sol["rho"]))
    assert riemann.sample(0.25, 0.1, SOD_LEFT, SOD_RIGHT, GAMMA)["rho"].shape == ()

    at0 = riemann.sample(np.array([-0.1, 0.0, 0.1]), 0.0, SOD_LEFT, SOD_RIGHT, GAMMA)
    np.testing.assert_array_equal(at0["rho"], [1.0, 0.125, 0.125])
    np.testing.assert_array_equal(at0["p"], [1.0, 0.1, 0.1])


def test_uniform_state_and_galilean_invariance():
    ws = riemann.wave_structure((1.3, 0.4, 2.0), (1.3, 0.4, 2.0), 5.0 / 3.0)
    assert ws.p_star == pytest.approx(2.0, rel=1e-14)
    assert ws.u_star == pytest.approx(0.4, rel=1e-13)

    boost, t = 0.8, 0.2
    moved_l = (SOD_LEFT[0], SOD_LEFT[1] + boost, SOD_LEFT[2])
    moved_r = (SOD_RIGHT[0], SOD_RIGHT[1] + boost, SOD_RIGHT[2])
    p0, u0 = riemann.star_state(SOD_LEFT, SOD_RIGHT, GAMMA)
    p1, u1 = riemann.star_state(moved_l, moved_r, GAMMA)
    assert p1 == pytest.approx(p0, rel=1e-13) and u1 == pytest.approx(u0 + boost, rel=1e-13)
    x = np.linspace(-0.5, 0.5, 101) + 0.00123
    rest = riemann.sample(x, t, SOD_LEFT, SOD_RIGHT, GAMMA)
    moving = riemann.sample(x + boost * t, t, moved_l, moved_r, GAMMA)
    np.testing.assert_allclose(moving["rho"], rest["rho"], rtol=1e-12)
    np.testing.assert_allclose(moving["u"], rest["u"] + boost, rtol=1e-12)


@pytest.mark.parametrize("left, right, gamma, match", [
    ((1.0, -5.0, 0.4), (1.0, 5.0, 0.4), 1.4, r"vacuum: u_r - u_l"),
    ((0.0, 0.0, 1.0), SOD_RIGHT, 1.4, r"rho_l must be positive"),
    (SOD_LEFT, (-0.1, 0.0, 0.1), 1.4, r"rho_r must be positive"),
    ((1.0, 0.0, -1.0), SOD_RIGHT, 1.4, r"p_l must be positive"),
    (SOD_LEFT, (0.125, 0.0, 0.0), 1.4, r"p_r must be positive"),
    (SOD_LEFT, (0.125, float("nan"), 0.1), 1.4, r"u_r must be finite"),
    (SOD_LEFT, SOD_RIGHT, 1.0, r"gamma must be"),
    (SOD_LEFT, (0.125, 0.1), 1.4, r"right state must be"),
])
def test_invalid_riemann_inputs_are_refused(left, right, gamma, match):
    with pytest.raises(ValueError, match=match):
        riemann.star_state(left, right, gamma)
    with pytest.raises(ValueError, match=match):
        riemann.sample([0.0], 0.1, left, right, gamma)


def test_negative_time_is_refused():
    with pytest.raises(ValueError, match="t must be"):
        riemann.sample([0.0], -0.1, SOD_LEFT, SOD_RIGHT, GAMMA)


# ------------------------------------------------------------------------------ Sedov


@pytest.mark.parametrize("gamma, expected", [(5.0 / 3.0, 1.1517), (1.4, 1.0328)])
def test_sedov_xi0_spherical_known_values(gamma, expected):
    assert sedov.xi0(gamma, 3) == pytest.approx(expected, rel=1e-3)
    r_s = sedov.shock_radius(2.0, 3.0, 0.5, gamma)
    assert r_s == pytest.approx(expected * (3.0 * 4.0 / 0.5) ** 0.2, rel=1e-3)


# Sedov (1959) tables as recomputed by Kamm (2000), LA-UR-00-6055, Tables 1-3, gamma = 1.4:
# (lambda, u/u_s, rho/rho_s, p/p_s), normalised by the post-shock values.
SEDOV_TABLES = {
    3: [(0.9913, 0.9814, 0.8388, 0.9116), (0.9342, 0.8745, 0.3248, 0.5929),
        (0.7950, 0.6952, 0.0620, 0.4021), (0.4560, 0.3909, 0.0009, 0.3656),
        (0.1040, 0.0891, 0.0000, 0.3655)],
    2: [(0.9802, 0.9645, 0.7651, 0.8658), (0.8725, 0.7999, 0.2427, 0.5266),
        (0.6390, 0.5521, 0.0362, 0.3867), (0.3654, 0.3133, 0.0021, 0.3732),
        (0.1000, 0.0857, 0.0000, 0.3729)],
    1: [(0.9797, 0.9699, 0.8620, 0.9159), (0.9013, 0.8598, 0.5159, 0.6922),
        (0.7419, 0.6677, 0.2201, 0.4905), (0.4912, 0.4244, 0.0641, 0.4037),
        (0.2320, 0.1989, 0.0095, 0.3905), (0.1040, 0.0891, 0.0013, 0.3900)],
}


@pytest.mark.parametrize("nu", [1, 2, 3])
def test_sedov_profile_matches_sedov_tables(nu):
    t, energy, rho0 = 0.7, 2.0, 1.3
    r_s = sedov.shock_radius(t, energy, rho0, 1.4, nu)
    rows = np.array(SEDOV_TABLES[nu])
    prof = sedov.profile(rows[:, 0] * r_s, t, energy, rho0, 1.4, nu)
    shock = sedov.profile(r_s, t, energy, rho0, 1.4, nu)
    for col, key in ((1, "u"), (2, "rho"), (3, "p")):
        # 4 printed decimals: half a unit plus Kamm's quoted uncertainty of ~1e-4.
        np.testing.assert_allclose(prof[key] / shock[key], rows[:, col], rtol=0, atol=1.5e-4,
                                   err_msg=f"nu={nu} {key}")


@pytest.mark.parametrize("gamma", [1.4, 5.0 / 3.0, 1.2, 3.0])
def test_sedov_spherical_matches_landau_lifshitz_closed_form(gamma):
    """Parametric solution of L&L §106 in V in (1/gamma, 2/(gamma+1)] (spherical only)."""
    g = gamma
    n1 = -(13 * g * g - 7 * g + 12) / ((3 * g - 1) * (2 * g + 1))
    n2 = 5 * (g - 1) / (2 * g + 1)
    n3 = 3 / (2 * g + 1)
    n4 = -n1 / (2 - g)
    n5 = -2 / (2 - g)
    v = np.linspace(2 / (g + 1), 1 / g, 40)[:-1]
    lam = (((g + 1) / 2 * v) ** -2 * ((g + 1) / (7 - g) * (5 - (3 * g - 1) * v)) ** n1
           * ((g + 1) / (g - 1) * (g * v - 1)) ** n2) ** 0.2
    big_g = ((g + 1) / (g - 1) * ((g + 1) / (g - 1) * (g * v - 1)) ** n3
             * ((g + 1) / (7 - g) * (5 - (3 * g - 1) * v)) ** n4
             * ((g + 1) / (g - 1) * (1 - v)) ** n5)
    z = g * (g - 1) * (1 - v) * v * v / (2 * (g * v - 1))   # c^2 = (2r/5t)^2 z

    t, energy, rho0 = 1.0, 1.0, 1.0
    r = lam * sedov.shock_radius(t, energy, rho0, gamma)
    prof = sedov.profile(r, t, energy, rho0, gamma)
    np.testing.assert_allclose(prof["rho"], rho0 * big_g, rtol=1e-8)
    np.testing.assert_allclose(prof["u"], 0.4 * r / t * v, rtol=1e-8)
    np.testing.assert_allclose(prof["p"], prof["rho"] * (0.4 * r / t) ** 2 * z / gamma,
                               rtol=1e-8)


@pytest.mark.parametrize("nu", [1, 2, 3])
@pytest.mark.parametrize("gamma", [1.4, 5.0 / 3.0])
def test_sedov_profile_carries_the_blast_energy(gamma, nu):
    t, energy, rho0 = 0.37, 2.5, 0.8
    r_s = sedov.shock_radius(t, energy, rho0, gamma, nu)
    sigma = {1: 2.0, 2: 2.0 * math.pi, 3: 4.0 * math.pi}[nu]

    def density(r):
        pr = sedov.profile(r, t, energy, rho0, gamma, nu)
        return float(0.5 * pr["rho"] * pr["u"] ** 2 + pr["p"] / (gamma - 1.0)) * r ** (nu - 1)

    total, _ = quad(density, 0.0, r_s, epsabs=0.0, epsrel=1e-10, limit=200)
    assert sigma * total == pytest.approx(energy, rel=1e-6)


@pytest.mark.parametrize("nu", [1, 2, 3])
@pytest.mark.parametrize("gamma", [1.4, 5.0 / 3.0])
def test_sedov_strong_shock_rankine_hugoniot(gamma, nu):
    t, energy, rho0 = 0.5, 1.7, 2.0
    r_s = sedov.shock_radius(t, energy, rho0, gamma, nu)
    d = sedov.shock_velocity(t, energy, rho0, gamma, nu)
    h = 1e-6 * t
    numeric = (sedov.shock_radius(t + h, energy, rho0, gamma, nu)
               - sedov.shock_radius(t - h, energy, rho0, gamma, nu)) / (2 * h)
    assert d == pytest.approx(numeric, rel=1e-8)

    behind = sedov.profile(r_s, t, energy, rho0, gamma, nu)
    assert float(behind["rho"]) == pytest.approx((gamma + 1) / (gamma - 1) * rho0, rel=1e-12)
    assert float(behind["u"]) == pytest.approx(2 * d / (gamma + 1), rel=1e-12)
    assert float(behind["p"]) == pytest.approx(2 * rho0 * d * d / (gamma + 1), rel=1e-12)

    ahead = sedov.profile([r_s * (1 + 1e-9), 2 * r_s], t, energy, rho0, gamma, nu)
    np.testing.assert_array_equal(ahead["rho"], rho0)
    np.testing.assert_array_equal(ahead["u"], 0.0)
    np.testing.assert_array_equal(ahead["p"], 0.0)


@pytest.mark.parametrize("nu", [1, 2, 3])
@pytest.mark.parametrize("gamma", [1.4, 5.0 / 3.0])
def test_sedov_centre_is_evacuated_hot_and_at_rest(gamma, nu):
    t, energy, rho0 = 1.0, 1.0, 1.0
    r_s = sedov.shock_radius(t, energy, rho0, gamma, nu)
    lam = np.concatenate([[0.0], np.geomspace(1e-14, 1.0, 400)])
    prof = sedov.profile(lam * r_s, t, energy, rho0, gamma, nu)
    rho, u, p = prof["rho"], prof["u"], prof["p"]
    assert rho[0] == 0.0 and u[0] == 0.0
    assert 0.0 < p[0] < p[-1]
    assert np.all(np.diff(rho) > 0.0), "density must rise monotonically from the centre"
    assert rho[1] < 1e-12 * rho0
    # rho ~ r^(nu/(gamma-1)) near the centre (centre asymptotics of the similarity ODEs).
    r1, r2 = 1e-3 * r_s, 2e-3 * r_s
    pr = sedov.profile([r1, r2], t, energy, rho0, gamma, nu)
    slope = math.log(pr["rho"][1] / pr["rho"][0]) / math.log(r2 / r1)
    assert slope == pytest.approx(nu / (gamma - 1), rel=1e-4)
    # ... and the gas moves homologously, u -> 2 r / ((nu + 2) gamma t).
    assert pr["u"][0] == pytest.approx(2 * r1 / ((nu + 2) * gamma * t), rel=1e-6)


@pytest.mark.parametrize("nu", [1, 2, 3])
def test_sedov_profile_solves_the_euler_equations(nu):
    """Finite differences of profile(r, t) satisfy continuity, momentum and entropy
    conservation behind the shock: a check of the time dependence and of the momentum
    equation, which the construction of the solution does not use directly."""
    gamma, energy, rho0, t = 5.0 / 3.0, 1.0, 1.0, 0.8
    r_s = sedov.shock_radius(t, energy, rho0, gamma, nu)
    r = np.linspace(0.35, 0.95, 13) * r_s
    hr, ht = 1e-5 * r_s, 1e-5 * t

    def fields(rr, tt):
        pr = sedov.profile(rr, tt, energy, rho0, gamma, nu)
        return np.log(pr["rho"]), pr["u"], np.log(pr["p"]) - gamma * np.log(pr["rho"]), pr["p"]

    c = fields(r, t)
    dr = [(a - b) / (2 * hr) for a, b in zip(fields(r + hr, t), fields(r - hr, t))]
    dt = [(a - b) / (2 * ht) for a, b in zip(fields(r, t + ht), fields(r, t - ht))]
    ln_rho, u, _, p = c
    rho = np.exp(ln_rho)
    d = sedov.shock_velocity(t, energy, rho0, gamma, nu)

    continuity = dt[0] + u * dr[0] + dr[1] + (nu - 1) * u / r
    momentum = dt[1] + u * dr[1] + dr[3] / rho
    entropy = dt[2] + u * dr[2]
    assert np.max(np.abs(continuity)) * t < 1e-6
    assert np.max(np.abs(momentum)) * t / d < 1e-6
    assert np.max(np.abs(entropy)) * t < 1e-6


@pytest.mark.parametrize("kwargs, match", [
    (dict(gamma=1.0), "gamma must be"),
    (dict(gamma=7.5), "gamma must be < 7"),
    (dict(nu=4), "nu must be"),
    (dict(t=0.0), "t must be"),
    (dict(E=-1.0), "E must be"),
    (dict(rho0=0.0), "rho0 must be"),
])
def test_invalid_sedov_inputs_are_refused(kwargs, match):
    args = dict(t=1.0, E=1.0, rho0=1.0, gamma=1.4, nu=3) | kwargs
    with pytest.raises(ValueError, match=match):
        sedov.shock_radius(**args)
    with pytest.raises(ValueError, match=match):
        sedov.profile([0.1], **args)


def test_sedov_negative_radius_is_refused():
    with pytest.raises(ValueError, match="r must be"):
        sedov.profile([-0.1, 0.2], 1.0, 1.0, 1.0, 1.4)
