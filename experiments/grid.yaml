# The model grid of the study (SPEC §7, §10): axes, the rules that exclude combinations,
# the case selections and the resolution profiles. `lmcb cases` lists a selection, `lmcb case
# CASE_ID --profile P` prints the resolved scene that `lmcb run` accepts; lmcb/study/grid.py reads
# this file and checks it against its schema.

# Every case is this scene with the axes below applied (paths relative to this file).
base_scene: scenes/lmcb.yaml

# Axis values as case ids spell them (SPEC §10).
axes:
  kernel: [cubic, wendland_c2, fulk_quinn, gauss, erf]
  adaptive: [const, asph]
  dissipation: [av, av_balsara, av_mm, eos_damping, none]
  refine: [false, true]
  xsph: [false, true]
  gamma: ["1.667", "1.1", "1.01"]
  viscosity: [inviscid, ns1e-05, ns2e-05]

# Constant h of each kernel at the paper's resolution: equal supports 0.01 for the compact
# kernels (paper §3.1: 5e-3 for W3, 1e-2 for W1), 5e-3 for Werf (support 4h = 0.02).
constant_h:
  cubic: 5.0e-3
  wendland_c2: 1.0e-2
  fulk_quinn: 5.0e-3
  gauss: 3.3333333333333335e-3
  erf: 5.0e-3

# Combinations refused, each with the reason the message gives.
exclude:
  - when: {kernel: erf, adaptive: asph}
    reason: "Werf is used with constant h only (SPEC §5: ASPH is for compact kernels)"

# Step factors a physics asks for at every profile (set after the profile's own scene keys).
# The damped EoS's stiff excess pressure answers a compression within a step, which the lagged
# Courant limit on c (1 - C x) follows only at a shorter step: at C_cfl = 0.3 the quick Werf
# gamma = 1.1 case's energy budget opens to 5 % of the injected energy by t = 10, at 0.15 it stays
# at 0.5 % for 1.8x the particle-steps (C_f does not touch it: docs/physics.md, "Time integration").
numerics:
  - when: {dissipation: eos_damping}
    scene: {time.c_cfl: 0.15}
    reason: "the damped EoS closes its energy budget only at half the Courant factor"

# The paper's 25 runs (SPEC §7). t_end in code units (orbital period 2 pi); profiles scale it.
selections:
  paper:
    cubic-const-av-g1.1-inviscid: {t_end: 100}
    cubic-asph-av-g1.1-inviscid: {t_end: 100}
    wendland_c2-const-av-g1.1-inviscid: {t_end: 100}
    wendland_c2-asph-av-g1.1-inviscid: {t_end: 100}
    erf-const-av-g1.1-inviscid: {t_end: 100}
    erf-const-av-refine-g1.1-inviscid: {t_end: 100}
    erf-const-av-xsph-g1.1-inviscid: {t_end: 100}
    erf-const-eos_damping-refine-g1.1-inviscid: {t_end: 100}
    cubic-const-av-g1.667-inviscid: {t_end: 100}
    cubic-const-av-g1.01-inviscid: {t_end: 100}
    cubic-asph-av-g1.01-inviscid: {t_end: 100}
    wendland_c2-const-av-g1.01-inviscid: {t_end: 100}
    wendland_c2-asph-av-g1.01-inviscid: {t_end: 100}
    cubic-asph-av_balsara-g1.01-inviscid: {t_end: 100}
    cubic-asph-av_mm-g1.01-inviscid: {t_end: 100}
    wendland_c2-asph-av_balsara-g1.01-inviscid: {t_end: 100}
    wendland_c2-asph-av_mm-g1.01-inviscid: {t_end: 100}
    erf-const-av-g1.01-inviscid: {t_end: 100}
    erf-const-av-refine-g1.01-inviscid: {t_end: 150}
    erf-const-eos_damping-refine-g1.01-inviscid: {t_end: 100}
    erf-const-eos_damping-refine-xsph-g1.01-inviscid: {t_end: 100}
    erf-const-eos_damping-refine-g1.667-ns1e-05: {t_end: 100}
    erf-const-eos_damping-refine-g1.667-ns2e-05: {t_end: 100}
    erf-const-eos_damping-refine-g1.1-ns2e-05: {t_end: 100}
    erf-const-eos_damping-refine-g1.01-ns2e-05: {t_end: 100}
  # `full` is the factorial over `axes` minus `exclude`; its cases run to this t_end.
  full_t_end: 100
  # The quick profile's cases: every paper case whose cost at that profile fits the default
  # reproduction (docs/pipeline.md) or that is shipped in results-of-record/quick/: the compact
  # kernels, the gamma = 5/3 case, the Werf `av` cases, Werf + XSPH (52 min of one core), the
  # inviscid damped-EoS cases with and without XSPH (~1 h of one core each at C_cfl = 0.15) and the
  # refined Werf gamma = 1.01 case (its t_end of 30: ~4 h of one core), each restored from its
  # record. Left out: the viscous damped-EoS cases, whose Courant step (~1e-4, a tenth of the
  # inviscid damped cases') makes each ~12-15 h of one core; they join when recorded.
  quick:
    - cubic-const-av-g1.1-inviscid
    - cubic-asph-av-g1.1-inviscid
    - wendland_c2-const-av-g1.1-inviscid
    - wendland_c2-asph-av-g1.1-inviscid
    - erf-const-av-g1.1-inviscid
    - erf-const-av-refine-g1.1-inviscid
    - erf-const-av-xsph-g1.1-inviscid
    - erf-const-eos_damping-refine-g1.1-inviscid
    - erf-const-eos_damping-refine-g1.01-inviscid
    - erf-const-eos_damping-refine-xsph-g1.01-inviscid
    - cubic-const-av-g1.667-inviscid
    - cubic-const-av-g1.01-inviscid
    - cubic-asph-av-g1.01-inviscid
    - wendland_c2-const-av-g1.01-inviscid
    - wendland_c2-asph-av-g1.01-inviscid
    - cubic-asph-av_balsara-g1.01-inviscid
    - cubic-asph-av_mm-g1.01-inviscid
    - wendland_c2-asph-av_balsara-g1.01-inviscid
    - wendland_c2-asph-av_mm-g1.01-inviscid
    - erf-const-av-g1.01-inviscid
    - erf-const-av-refine-g1.01-inviscid

# Resolution profiles (SPEC §7). `scale` multiplies h and the injection spacing delta (the
# particle mass rho_inj delta^3 follows); `t_end_factor` multiplies each case's t_end;
# `block_levels` gives block steps to the cases whose physics they advance (every dissipation and
# viscosity; conduction keeps the global step); `selection` is what the workflow runs by default.
profiles:
  # Four block levels and the orbital factor 1/32 close the energy budget to ~0.3 % where L = 3 with
  # C_orb = C_f left it open by up to 50 % (docs/physics.md, "The orbital factor"); six are cheaper but
  # the W1 constant-h case fails at t = 1.4 with them (docs/physics.md, "Open problems");
  # continuous placement keeps the stream's rate independent of the cycles' length (a cycle of up to
  # 0.3 delta / v_inj thinned it by up to 14 %: docs/physics.md, "Injection").
  paper:
    description: "the paper's resolution and run length"
    scale: 1.0
    t_end_factor: 1.0
    dt_snapshot: 1.0
    dt_rates: 0.1
    block_levels: 4
    scene:
      time.c_orbit: 0.03125
      injection.placement: continuous
  # Measured at the calibrated stream (docs/pipeline.md, benchmarks): the median neighbour count of
  # a constant-h W3 disc falls steeply with the scale (paper 9-10 by t = 15, 2x 7, 2.5x 2: at 2.5x the
  # 0.03-high cone holds two layers of sites, not three), so the default stays at 2x, the coarsest
  # scale whose compact discs keep the claims' guard of 6 neighbours; t = 20 is three orbits.
  # Its time integration is the paper profile's (docs/calibration.md, "The quick profile under the
  # energy-closing integration": every compact-kernel budget under 2 % where L = 3 with C_orb = C_f
  # left them open by up to 50 %, at 1.1-3.9x the particle-steps).
  quick:
    description: "2x h and delta (1/8 the particle mass), t_end = 20 (three orbits), block steps: the default reproduction; its selection leaves out the viscous damped-EoS cases"
    scale: 2.0
    t_end_factor: 0.2
    dt_snapshot: 1.0
    dt_rates: 0.1
    block_levels: 4
    selection: quick
    scene:
      time.c_orbit: 0.03125
      injection.placement: continuous
  # CI runs the plumbing, not the physics: SPEC's narrower cone keeps its streams 5x lighter.
  smoke:
    description: "seconds per case, for CI: the whole pipeline end to end (SPEC's narrower stream)"
    scale: 4.0
    t_end_factor: 0.03
    dt_snapshot: 0.5
    dt_rates: 0.1
    scene:
      injection.opening_measure: full
