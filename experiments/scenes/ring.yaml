# A viscous ring around a point mass (2D, nearly pressure-free, constant nu = 1e-3): the
# Lynden-Bell & Pringle (1974) spreading ring, started from its profile at tau = 0.008 and
# compared with it at tau = 0.016 and 0.064 (tau = 12 nu t / R0^2; t_end = 4.67), see
# tests/test_ring.py. About 20 000 particles; tens of seconds on 2 cores.
name: ring
description: Keplerian ring spreading under constant viscosity against the Lynden-Bell & Pringle solution.
dimension: 2
physics:
  kernel: cubic
  adaptive: constant
  density: summation
  dissipation: none
  gamma: 1.6666666666666667
  viscosity: {model: constant, nu_shear: 1.0e-3, nu_bulk: 0.0}
point_mass:
  mass: 1.0
time:
  t_end: 4.6666666666666667
  c_cfl: 0.3
  c_force: 0.25
output:
  dt_snapshot: 0.6666666666666667
  dt_rates: 0.6666666666666667
initial_conditions:
  type: keplerian_ring
  tau0: 0.008
  nu: 1.0e-3
  spacing: 0.02
