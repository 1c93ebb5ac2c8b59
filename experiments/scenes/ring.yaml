# A viscous ring around a point mass (2D, nearly pressure-free, constant nu = 2.5e-4): the
# Lynden-Bell & Pringle (1974) spreading ring, started from its profile at tau = 0.008 and
# compared with it at tau = 0.016 and 0.064 (tau = 12 nu t / R0^2; t_end = 18.67), see
# tests/test_ring.py and docs/physics.md. Choices, each measured (benchmarks/ring_diag.py):
# - nu = 2.5e-4, not 1e-3: LBP is the thin-disc limit (radial drift slaved to the torque). At
#   nu = 1e-3 the run lasts 0.7 orbit and the LBP flow needs a radial acceleration (0.11 at
#   R = 0.8, with the 2D radial viscous stress 0.05) that Keplerian rotation does not supply:
#   epicycles of ~half the ring's width, the second moment 25 % high then 45 % low.
# - gamma = 1 + 1e-4 with eps = 2: nearly isothermal, c_s^2 = 2e-4 (H/R = 0.014). The viscous
#   heat (Delta eps ~ 0.01-0.03) then changes the pressure by < 2 %; with gamma = 5/3 it heated the
#   ring to c_s ~ 0.04 by tau = 0.016. Some pressure is needed: without it nothing keeps the
#   particles ordered once the shear has broken the rings up. v_phi includes the pressure support.
# - equal-mass particles (m = Sigma_peak spacing^2) with ASPH h (N_p = 20): with masses
#   proportional to Sigma, light wing particles mixed among heavy ones once the rings broke up.
name: ring
description: Keplerian ring spreading under constant viscosity against the Lynden-Bell & Pringle solution.
dimension: 2
physics:
  kernel: cubic
  adaptive: asph
  asph: {n_p: 20}
  density: summation
  dissipation: none
  gamma: 1.0001
  viscosity: {model: constant, nu_shear: 2.5e-4, nu_bulk: 0.0}
point_mass:
  mass: 1.0
time:
  t_end: 18.666666666666667
  c_cfl: 0.3
  c_force: 0.25
output:
  dt_snapshot: 2.6666666666666667
  dt_rates: 2.6666666666666667
initial_conditions:
  type: keplerian_ring
  tau0: 0.008
  nu: 2.5e-4
  spacing: 0.014
  sampling: equal_mass
  mass_floor: 0.01
  eint: 2.0
