# Sod (1978) shock tube: the 1D Riemann problem (rho, v, p) = (1, 0, 1) | (0.125, 0, 0.1).
# Compared with the exact Riemann solution (lmcb.exact.riemann) at t = 0.2 on |x| < 0.5;
# the periodic tube [-1, 1) puts its second (mirrored) discontinuity at x = +-1, whose waves
# do not reach |x| < 0.5 by t = 0.2. Runs in a few seconds (800 particles). Equal spacing with
# unequal masses lets one constant h serve both states.
name: sod
description: Sod shock tube, gamma = 1.4, cubic kernel, constant h, Monaghan AV (pressure form).
dimension: 1
physics:
  kernel: cubic
  adaptive: constant
  density: summation
  dissipation: av
  gamma: 1.4
boundaries:
  periodic: true
  box_lo: [-1.0]
  box_hi: [1.0]
time:
  t_end: 0.2
  c_cfl: 0.3
output:
  dt_snapshot: 0.05
  dt_rates: 0.05
initial_conditions:
  type: shock_tube
  n_per_length: 400
  left: {rho: 1.0, p: 1.0, v: 0.0}
  right: {rho: 0.125, p: 0.1, v: 0.0}
  h_factor: 2.5   # constant h must still resolve the rarefied gas, whose spacing grows 2.35x
