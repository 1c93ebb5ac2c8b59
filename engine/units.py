"""Units of the study (SPEC §1): the one place where physical constants live.

The dimensionless system has G = 1, M0 = M1 + M2 = 1 and r0 = d12 = 1e11 cm, so
v0 = sqrt(G M0 / r0), t0 = r0 / v0, rho0 = M0 / r0^3, eps0 = v0^2 and p0 = rho0 eps0.
The orbital period is 2 pi (Omega = 1).

Inputs that the paper gives in physical units (v_inj, rho_inj, T_inj) are converted
once, here, with the ideal-gas relations of EoS (B.1):

    eps = R T / (mu (gamma - 1)),        c_s^2 = gamma (gamma - 1) eps / mu.

References
----------
Lanzafame (2024), New Astronomy 105, 102099, §2 and Eq. (B.1).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

#: Gravitational constant [cm^3 g^-1 s^-2].
G_CGS = 6.674e-8
#: Solar mass [g].
MSUN_G = 1.989e33
#: Gas constant R = N_A k_B [erg g^-1 K^-1] (per gram of hydrogen-mass units).
R_GAS_CGS = 8.314e7
#: Avogadro's number [mol^-1] (used by the viscosity coefficient D.13).
AVOGADRO = 6.02214076e23
#: Bohr radius [cm]; pi a0^2 is the geometric cross-section of atomic hydrogen (SPEC §6).
BOHR_RADIUS_CM = 5.29177210903e-9
#: Kilometre in cm.
KM_CM = 1.0e5


@dataclass(frozen=True)
class UnitSystem:
    """Dimensionless normalisation of SPEC §1, built from the binary's masses and separation.

    Parameters
    ----------
    m1_msun, m2_msun : float
        Primary and secondary masses in solar masses (the paper: 1 and 1).
    separation_cm : float
        Separation d12 = r0 in cm (the paper: 1e11 cm).
    """

    m1_msun: float = 1.0
    m2_msun: float = 1.0
    separation_cm: float = 1.0e11

    @property
    def mass_g(self) -> float:
        """M0 = M1 + M2 in grams."""
        return (self.m1_msun + self.m2_msun) * MSUN_G

    @property
    def length_cm(self) -> float:
        """r0 in cm."""
        return self.separation_cm

    @property
    def velocity_cm_s(self) -> float:
        """v0 = sqrt(G M0 / r0) in cm/s."""
        return math.sqrt(G_CGS * self.mass_g / self.length_cm)

    @property
    def time_s(self) -> float:
        """t0 = r0 / v0 in s."""
        return self.length_cm / self.velocity_cm_s

    @property
    def density_g_cm3(self) -> float:
        """rho0 = M0 / r0^3 in g/cm^3."""
        return self.mass_g / self.length_cm**3

    @property
    def energy_erg_g(self) -> float:
        """eps0 = v0^2 in erg/g (specific energy)."""
        return self.velocity_cm_s**2

    @property
    def pressure_erg_cm3(self) -> float:
        """p0 = rho0 eps0 in erg/cm^3."""
        return self.density_g_cm3 * self.energy_erg_g

    # -- conversions -------------------------------------------------------------------
    def velocity_from_km_s(self, v_km_s: float) -> float:
        """Dimensionless velocity of a speed given in km/s."""
        return v_km_s * KM_CM / self.velocity_cm_s

    def density_from_cgs(self, rho_g_cm3: float) -> float:
        """Dimensionless density of a density given in g/cm^3."""
        return rho_g_cm3 / self.density_g_cm3

    def eint_from_temperature(self, temperature_k: float, gamma: float, mu: float = 1.0) -> float:
        """Dimensionless specific thermal energy eps = R T / (mu (gamma - 1)) (Eq. B.1)."""
        _check_gamma(gamma)
        return R_GAS_CGS * temperature_k / (mu * (gamma - 1.0)) / self.energy_erg_g

    def temperature_from_eint(self, eint: float, gamma: float, mu: float = 1.0) -> float:
        """Temperature [K] of a dimensionless specific thermal energy (inverse of the above)."""
        _check_gamma(gamma)
        return eint * self.energy_erg_g * mu * (gamma - 1.0) / R_GAS_CGS

    def rate_g_s(self, particles_per_time: float, particle_mass: float) -> float:
        """Mass rate in g/s of a particle rate (particles per unit time) of given mass.

        With the injection mass m = rho_inj delta^3 this is the paper's conversion
        rho rho0 (delta r0)^3 / t0 per particle per unit time (SPEC §1).
        """
        return particles_per_time * particle_mass * self.mass_g / self.time_s

    def molecule_mass(self, mu: float = 1.0) -> float:
        """The mass of one gas molecule, mu / N_A grams, in code mass units (B.41's n as the gas's
        molecular number density rho N_A / mu)."""
        return mu / AVOGADRO / self.mass_g

    def viscosity_bracket(self, mu: float = 1.0, cross_section_cm2: float | None = None) -> float:
        """D.13's dimensionless bracket N_A rho0 s r0 / mu per unit M (SPEC §6).

        nu = M (N_A / mu) rho l^2 s c_s in cgs becomes, in code units,
        nu = [M N_A rho0 s r0 / mu] rho l^2 c_s, with s = pi a0^2 ~ 8.8e-17 cm^2 the geometric
        cross-section of atomic hydrogen (SPEC [decision]).
        """
        s = math.pi * BOHR_RADIUS_CM**2 if cross_section_cm2 is None else cross_section_cm2
        return AVOGADRO * self.density_g_cm3 * s * self.length_cm / mu

    def as_dict(self) -> dict[str, float]:
        """Unit values for snapshot headers (``length_cm``, ``mass_g``, ``time_s``)."""
        return {"length_cm": self.length_cm, "mass_g": self.mass_g, "time_s": self.time_s}


def sound_speed(eint: float, gamma: float, mu: float = 1.0) -> float:
    """Adiabatic sound speed c_s = sqrt(gamma (gamma - 1) eps / mu) (SPEC §1, from B.1)."""
    _check_gamma(gamma)
    return math.sqrt(gamma * (gamma - 1.0) * eint / mu)


def _check_gamma(gamma: float) -> None:
    if not gamma > 1.0:
        raise ValueError(f"gamma must be > 1 (got {gamma!r}); the ideal-gas EoS (B.1) needs gamma > 1")


#: The paper's binary: M1 = M2 = 1 Msun, d12 = 1e11 cm.
PAPER_UNITS = UnitSystem()
#: Units of the verification scenes (Sod, Sedov): dimensionless with unit conversion factors.
CODE_UNITS = {"length_cm": 1.0, "mass_g": 1.0, "time_s": 1.0}
