# Isolated gas sphere, rotating and drifting, expanding into vacuum (3D, no boundaries).
# Conservation test: linear and angular momentum to round-off, total energy to the
# integrator's order (tests/test_conservation.py). A few seconds.
name: blob
description: Isolated rotating gas blob; momentum, angular momentum and energy conservation.
dimension: 3
physics:
  kernel: cubic
  dissipation: av
  gamma: 1.6666666666666667
time:
  t_end: 0.5
output:
  dt_snapshot: 0.25
  dt_rates: 0.05
initial_conditions:
  type: blob
  n: 2000
