"""Units of SPEC §1: the normalisation's numbers and the conversions the scenes rely on."""

import pytest

from lmcb.engine.units import PAPER_UNITS, UnitSystem, sound_speed


def test_normalisation_matches_spec_numbers():
    u = PAPER_UNITS
    # SPEC §1 quotes these to 3 significant digits.
    assert u.velocity_cm_s / 1e5 == pytest.approx(515, rel=2e-3)
    assert u.time_s == pytest.approx(1941, rel=2e-3)
    assert u.density_g_cm3 == pytest.approx(3.98, rel=2e-3)
    assert u.energy_erg_g == pytest.approx(2.65e15, rel=2e-3)
    assert u.pressure_erg_cm3 == pytest.approx(u.density_g_cm3 * u.energy_erg_g)


def test_injection_values():
    u = PAPER_UNITS
    assert u.velocity_from_km_s(130.0) == pytest.approx(0.2523, rel=1e-3)
    # Injection Mach number 11-14 for gamma = 5/3 ... 1.01 (SPEC §1).
    v = u.velocity_from_km_s(130.0)
    mach = {g: v / sound_speed(u.eint_from_temperature(1e4, g), g) for g in (5 / 3, 1.1, 1.01)}
    assert 10.5 < mach[5 / 3] < mach[1.1] < mach[1.01] < 14.5


def test_temperature_round_trip_and_gamma_check():
    u = UnitSystem()
    eps = u.eint_from_temperature(1e4, 1.1)
    assert u.temperature_from_eint(eps, 1.1) == pytest.approx(1e4, rel=1e-14)
    with pytest.raises(ValueError, match="gamma must be > 1"):
        u.eint_from_temperature(1e4, 1.0)


def test_rate_conversion_of_the_paper():
    """The paper's particles/time -> g/s factor rho rho0 (delta r0)^3 / t0 ~ 2.6e9 g/s (§5.2).

    The paper gets 2.6e9 by taking the *dimensionless* density as 1e-14; with
    rho_inj = 1e-14 g/cm^3 converted to code units (1e-14 / rho0) the factor is rho0 = 3.98
    times smaller, 6.4e8 g/s. Both are checked, so the binary scene must choose explicitly.
    """
    u = PAPER_UNITS
    delta = 5e-3
    m_paper = 1e-14 * delta**3  # dimensionless rho = 1e-14, as the paper's conversion assumes
    assert u.rate_g_s(1.0, m_paper) == pytest.approx(2.6e9, rel=0.02)
    m_cgs = u.density_from_cgs(1e-14) * delta**3
    assert u.rate_g_s(1.0, m_cgs) == pytest.approx(1e-14 * (delta * 1e11) ** 3 / u.time_s, rel=1e-12)
    assert u.rate_g_s(1.0, m_paper) / u.rate_g_s(1.0, m_cgs) == pytest.approx(u.density_g_cm3, rel=1e-12)
