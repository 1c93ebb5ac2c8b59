# The paper's binary (Lanzafame 2024, §2; SPEC §1): M1 = M2 = 1 Msun, d12 = 1e11 cm, frame
# co-rotating with the binary, origin on the primary. The domain starts empty and fills from
# the L1 stream (v_inj = 130 km/s, rho_inj = 1e-14 g/cm^3, T_inj = 1e4 K, mu = 1, cone of
# half-angle 1 rad and height 0.03 with sites every delta = 5e-3); particles are accreted inside
# R_in = 0.01 and lost beyond R_out = 1. This base case is the paper's W3, constant h = 5e-3,
# `av`, gamma = 1.1, t_end = 100 (SPEC §7); the grid (experiments/grid.yaml, issue 6) varies it.
# At this resolution t = 100 takes hours; the smoke test runs it coarser to t = 10:
#   lmcb run experiments/scenes/lmcb.yaml --out runs/smoke --set injection.delta=0.01 \
#       --set injection.h=0.01 --set time.t_end=10
name: lmcb
description: Semi-detached low-mass close binary, L1 stream onto the primary (paper §2).
dimension: 3
physics:
  kernel: cubic
  adaptive: constant
  density: auto        # summation for compact kernels, continuity for Werf (SPEC §3)
  dissipation: av
  gamma: 1.1
  mu: 1.0
binary:
  m1_msun: 1.0
  m2_msun: 1.0
  separation_cm: 1.0e11
domain:
  r_in: 0.01
  r_out: 1.0
injection:
  enabled: true
  v_km_s: 130.0
  rho_g_cm3: 1.0e-14
  temperature_k: 1.0e4
  delta: 5.0e-3
  h: 5.0e-3
  opening_rad: 1.0
  # The paper's "spreading of the order of 1 radian" read as the cone's half-angle (axis to rim):
  # the calibration (experiments/calibration.yaml, docs/physics.md) found it the reading closest to
  # the paper's disc; SPEC §1 reads it as the full apex angle (opening_measure: full).
  opening_measure: half
  height: 0.03
initial_conditions:
  type: empty
time:
  t_end: 100.0
  c_cfl: 0.3
  c_force: 0.25
output:
  dt_snapshot: 1.0
  dt_rates: 0.1
