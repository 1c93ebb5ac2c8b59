name: erf-const-eos_damping-refine-g1.01-ns2e-05
description: 'Grid case erf-const-eos_damping-refine-g1.01-ns2e-05 at the ''quick''
  profile (2x h and delta (1/8 the particle mass), t_end = 20 (three orbits), block
  steps: the default reproduction; its selection leaves out the viscous damped-EoS
  cases); base scene lmcb.yaml.'
dimension: 3
physics:
  kernel: erf
  adaptive: constant
  density: auto
  dissipation: eos_damping
  gamma: 1.01
  mu: 1.0
  refine: true
  xsph: false
  viscosity:
    model: turbulent
    m_shear: 2.0e-05
    m_bulk: 2.0e-05
    l_max: 1.0
    nu_shear: 0.0
    nu_bulk: 0.0
    c_visc: 0.25
  refine_gradient: conservative
  xsph_eps: 1.0
  xsph_weights: shepard
  xsph_continuity: drift
  asph:
    n_p: 40.0
    h_max: 0.1
    symmetrisation: h_mean
    grad_h: false
    tol: 1.0e-06
  av:
    alpha: 1.0
    beta: 2.0
    xi_frac: 0.01
  monaghan97:
    k: 1.0
    beta: 1.0
  av_mm:
    alpha0: 0.1
    alpha_max: 1.0
    c: 0.2
  eos_damping:
    k: 2000.0
    r: 1000.0
    approach: 0.0
    number_density: particles
  q_min: 0.001
  curl: false
  conduction:
    model: none
    kappa: 0.0
    c_cond: 0.1
  merge_fraction: 0.0
binary:
  m1_msun: 1.0
  m2_msun: 1.0
  separation_cm: 100000000000.0
domain:
  r_in: 0.01
  r_out: 1.0
injection:
  enabled: true
  v_km_s: 130.0
  rho_g_cm3: 1.0e-14
  temperature_k: 10000.0
  delta: 0.01
  h: 0.01
  opening_rad: 1.0
  opening_measure: half
  height: 0.03
  placement: continuous
  velocity: radial
initial_conditions:
  type: empty
time:
  t_end: 20.0
  c_cfl: 0.15
  c_force: 0.25
  block_levels: 4
  c_orbit: 0.03125
  t_start: 0.0
  step_length: own
  max_steps: 10000000
  dt_min: 1.0e-10
output:
  dt_snapshot: 1.0
  dt_rates: 0.1
  log_every_s: 10.0
  checkpoint_every_s: 600.0
boundaries:
  periodic: false
  box_lo:
  - 0.0
  - 0.0
  - 0.0
  box_hi:
  - 1.0
  - 1.0
  - 1.0
