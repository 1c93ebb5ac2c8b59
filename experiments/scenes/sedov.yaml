# Sedov-Taylor point blast (3D): E = 1 deposited at the centre of a uniform, cold, periodic
# cube (rho = 1). Compared with the similarity solution R(t) = xi0 (E t^2 / rho)^(1/5)
# (lmcb.exact.sedov) at t_end, when the shock has crossed about 0.3 of the box.
# 32^3 particles; about a minute on 2 cores.
name: sedov
description: Sedov-Taylor blast, gamma = 5/3, cubic kernel, constant h, Monaghan AV (pressure form).
dimension: 3
physics:
  kernel: cubic
  adaptive: constant
  density: summation
  dissipation: av
  gamma: 1.6666666666666667
boundaries:
  periodic: true
  box_lo: [-0.5, -0.5, -0.5]
  box_hi: [0.5, 0.5, 0.5]
time:
  t_end: 0.04
  c_cfl: 0.3
output:
  dt_snapshot: 0.01
  dt_rates: 0.01
initial_conditions:
  type: sedov
  n_side: 32
  box: 1.0
  energy: 1.0
  h_factor: 1.2
