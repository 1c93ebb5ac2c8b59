# The stability suite of hard cases (issue 7; user demand 2: no NaN, no negative density or
# energy, no silent garbage). Each case is a scene: a base scene file (`base`, relative to this
# file) or an inline scene (`scene`), then dotted overrides (`set`). `lmcb.study.stability` runs
# them and writes results/stability/stability.{csv,md}; tests/test_stability.py (marker `hard`)
# asserts, for every case, finite values, rho > 0, eps > 0, the health counters of record.json,
# the energy bound below and the case's own check (`check`, a function of lmcb.analysis.stability).
#
# energy_bound: |Delta E| / |E| at t_end (record.json health.energy_error). Every pair form
# here conserves energy exactly, so what is left is the leapfrog's error through the hard event;
# each bound is about 10x the error its case measured (in the comment beside it; the
# generated results/stability/stability.md shows the current value), so a regression trips it
# and run-to-run noise does not.
# expect_error: a limit the case crosses on purpose; it must stop with an error containing this.
# long: true marks the long variant of a case (pytest marker `slow`, `lmcb stability run --long`).

cases:
  werf_close_pair_at_rest:
    what: Two Werf particles released at rest 0.01 h apart inside a 6^3 lattice (the kernel's gradient diverges as 1/q).
    scene:
      name: werf_close_pair_at_rest
      dimension: 3
      physics: {kernel: erf, adaptive: constant, density: continuity, dissipation: av, gamma: 1.6666666666666667}
      initial_conditions:
        type: particles
        lattice_n: 6
        lattice_spacing: 0.1
        pos: [[-0.0005, 0.0, 0.0], [0.0005, 0.0, 0.0]]
        h: 0.1
        mass: 1.0e-3
        rho: kernel_sum    # continuity starts from the kernel sum the pair and the lattice make (self excluded)
        eint: 1.0
      time: {t_end: 0.05}
      output: {dt_snapshot: 0.025, dt_rates: 0.025}
    energy_bound: 5.0e-3   # measured 4.4e-4
    check: pair_separates

  werf_pair_head_on_mach20:
    what: Two Werf particles meeting head-on at Mach 20 (relative), in vacuum, through the bounce and back to 2.4 h.
    scene: &werf_pair
      name: werf_pair_head_on_mach20
      dimension: 3
      physics: {kernel: erf, adaptive: constant, density: continuity, dissipation: av, gamma: 1.6666666666666667}
      initial_conditions:
        type: particles
        pos: [[-0.1, 0.0, 0.0], [0.1, 0.0, 0.0]]
        vel: [[10.0, 0.0, 0.0], [-10.0, 0.0, 0.0]]   # approach speed 20 = Mach 20: c = sqrt(gamma (gamma - 1) eps) = 1
        h: 0.1
        mass: 1.0e-3
        rho: kernel_sum
        eint: 0.9
      time: {t_end: 0.006}
      output: {dt_snapshot: 0.003, dt_rates: 0.003}
    energy_bound: 0.2   # measured 0.10: the bounce takes ~4 Courant steps; 0.025 at c_cfl = 0.1, 0.003 at 0.03 (it converges)
    check: pair_separates

  werf_pair_receding_in_vacuum:
    what: >-
      The same pair left to recede past 2.5 h: a lone pair's continuity density has no fixed point
      (rho - m W(r) keeps the offset the bounce's finite steps gave it, and m W(r) falls to 0 in the
      Gaussian tail), so it collapses; the run must stop with the time-step error, not return garbage.
    scene:
      <<: *werf_pair
      name: werf_pair_receding_in_vacuum
      time: {t_end: 0.03}
      output: {dt_snapshot: 0.015, dt_rates: 0.015}
    expect_error: below time.dt_min

  collision_mach10_g1.01:
    what: Head-on collision of two slabs, each at Mach 10, nearly isothermal gas (gamma = 1.01).
    base: scenes/sod.yaml
    set: &collision
      name: collision_mach10_g1.01
      physics.gamma: 1.01
      initial_conditions.n_per_length: 200
      initial_conditions.left: {rho: 1.0, p: 1.0, v: 10.05}     # 10 c, c = sqrt(1.01)
      initial_conditions.right: {rho: 1.0, p: 1.0, v: -10.05}
      time.t_end: 0.03
      output.dt_snapshot: 0.015
      output.dt_rates: 0.015
    energy_bound: 1.0e-3   # measured 4.5e-6
    check: collision_compresses

  collision_mach30_g1.01:
    what: As above at Mach 30 (post-shock density ~ gamma M^2 ~ 900 for an isothermal shock).
    base: scenes/sod.yaml
    set:
      <<: *collision
      name: collision_mach30_g1.01
      initial_conditions.left: {rho: 1.0, p: 1.0, v: 30.15}
      initial_conditions.right: {rho: 1.0, p: 1.0, v: -30.15}
      time.t_end: 0.01
      output.dt_snapshot: 0.005
      output.dt_rates: 0.005
    energy_bound: 1.0e-3   # measured 7.8e-6
    check: collision_compresses

  collision_mach10_g1.667:
    what: Head-on collision at Mach 10, gamma = 5/3 (strong-shock density ratio 4).
    base: scenes/sod.yaml
    set:
      <<: *collision
      name: collision_mach10_g1.667
      physics.gamma: 1.6666666666666667
      initial_conditions.left: {rho: 1.0, p: 1.0, v: 12.91}     # 10 c, c = sqrt(5/3)
      initial_conditions.right: {rho: 1.0, p: 1.0, v: -12.91}
      time.t_end: 0.03
    energy_bound: 1.0e-3   # measured 1.3e-4
    check: collision_compresses

  collision_mach30_g1.667:
    what: Head-on collision at Mach 30, gamma = 5/3.
    base: scenes/sod.yaml
    set:
      <<: *collision
      name: collision_mach30_g1.667
      physics.gamma: 1.6666666666666667
      initial_conditions.left: {rho: 1.0, p: 1.0, v: 38.73}
      initial_conditions.right: {rho: 1.0, p: 1.0, v: -38.73}
      time.t_end: 0.01
      output.dt_snapshot: 0.005
      output.dt_rates: 0.005
    energy_bound: 1.0e-3   # measured 1.1e-4
    check: collision_compresses

  sedov_contrast_1e6:
    what: Sedov blast whose deposit has 1e6 times the ambient specific energy (24^3 lattice).
    base: scenes/sedov.yaml
    set:
      name: sedov_contrast_1e6
      initial_conditions.n_side: 24
      initial_conditions.p_ambient: 8.0e-4   # ambient eps 1.2e-3: 1.06e6 below the deposit's peak
      time.t_end: 0.05
      output.dt_snapshot: 0.025
      output.dt_rates: 0.025
    energy_bound: 3.0e-3   # measured 3.1e-4
    check: sedov_contrast

  sod_pressure_ratio_1e5:
    what: Sod tube with a pressure ratio of 1e5 (p = 1 | 1e-5), against the exact Riemann solution.
    base: scenes/sod.yaml
    set:
      name: sod_pressure_ratio_1e5
      initial_conditions.right: {rho: 0.125, p: 1.0e-5, v: 0.0}
      time.t_end: 0.1
    energy_bound: 1.0e-5   # measured 1.3e-6
    check: sod_matches_riemann

  stream_hits_dense_ring:
    what: The L1 stream (smoke resolution) falling onto a ring 100 times denser than itself at r = 0.2.
    base: scenes/lmcb.yaml
    set:
      name: stream_hits_dense_ring
      injection.delta: 0.01
      injection.h: 0.01
      initial_conditions: {type: binary_ring, radius: 0.2, width: 0.06, thickness: 0.02, spacing: 0.01}
      time.t_end: 1.2
      output.dt_snapshot: 0.4
      output.dt_rates: 0.1
    energy_bound: 5.0e-5   # measured 5.0e-6
    check: stream_reaches_ring

  werf_xsph_stream_head:
    what: >-
      The Werf L1 stream with XSPH at the paper's eps_x = 1 (quick resolution, block steps), through
      its head's first close approaches: with A.19's weights and A.9's v the head's continuity density
      fell to 1e-19 and the step below dt_min at t = 0.86 (docs/physics.md, xsph_weights, xsph_continuity).
    base: scenes/lmcb.yaml
    set:
      name: werf_xsph_stream_head
      physics: {kernel: erf, adaptive: constant, dissipation: av, gamma: 1.1, xsph: true, xsph_eps: 1.0}
      injection.delta: 0.01
      injection.h: 0.01
      time.t_end: 1.5
      time.block_levels: 3
      output.dt_snapshot: 0.5
      output.dt_rates: 0.1
    energy_bound: 0.05   # measured 4.7e-3; with xsph_weights: a19 and xsph_continuity: velocity it stops at t = 0.86
    check: none

  damped_eos_stream_block_steps:
    what: >-
      The W3 L1 stream (smoke resolution) with the damped EoS at the paper's K = 2e3 under block steps
      (L = 3): where the stream's front compresses, p* grows within a step; the over-long steps are
      rejected and retried with those particles capped (docs/design.md). To t = 3 the global step
      collapses its step at t = 2.45 where block steps complete (energy budget 2.4 %).
    base: scenes/lmcb.yaml
    set:
      name: damped_eos_stream_block_steps
      physics: {kernel: cubic, adaptive: constant, dissipation: eos_damping, gamma: 1.1}
      injection.delta: 0.01
      injection.h: 0.01
      injection.opening_measure: full
      time.t_end: 1.5
      time.block_levels: 3
      output.dt_snapshot: 0.5
      output.dt_rates: 0.1
    energy_bound: 0.05   # measured 4.6e-3 (140 cycles retried)
    check: stiff_cycles_retried

  crossing_r_in_and_r_out:
    what: In the binary field, one particle crosses R_in and one R_out in the same (first) step; two spectators stay.
    base: scenes/lmcb.yaml
    set:
      name: crossing_r_in_and_r_out
      injection.enabled: false
      initial_conditions:
        type: particles
        pos: [[0.0105, 0.0, 0.0], [0.0, 0.9995, 0.0], [0.3, 0.0, 0.0], [0.0, -0.3, 0.0]]
        vel: [[-8.0, 0.0, 0.0], [0.0, 8.0, 0.0], [0.0, 0.991, 0.0], [0.991, 0.0, 0.0]]   # 8 ~ 1.2 v_K(R_in)
        h: 0.01
        mass: 2.5e-21      # rho_inj delta^3 at delta = 0.01
        rho: 2.5e-15
        eint: 3.1e-3
      time.t_end: 0.01
      output.dt_snapshot: 0.0003   # caps the step: snapshot 1 follows exactly one step (each crosser needs 6e-5)
      output.dt_rates: 0.0003
    # measured 0.11: the accreted particle's one step (3e-4) covers 0.23 of its distance to the primary,
    # so KDK changes its v^2/2 + Phi by 1.1 (2 % of Phi(R_in) = -48); the four particles' total energy
    # nearly cancels (|E| = 2.6e-20 against 1.2e-19 of |Phi|), which makes that 11 % of it.
    energy_bound: 0.5
    check: both_shells_crossed

  isolated_particle_cubic:
    what: One particle with no neighbour (summation density = its self term), drifting.
    scene: &isolated
      name: isolated_particle_cubic
      dimension: 3
      physics: {kernel: cubic, adaptive: constant, density: summation, dissipation: av, gamma: 1.6666666666666667}
      initial_conditions: {type: particles, pos: [[0.0, 0.0, 0.0]], vel: [[0.3, -0.2, 0.1]], h: 0.1, mass: 1.0,
                           rho: 1.0, eint: 1.0}
      time: {t_end: 1.0}
      output: {dt_snapshot: 0.5, dt_rates: 0.5}
    energy_bound: 1.0e-12   # exact: no force acts
    check: ballistic

  isolated_particle_werf:
    what: One Werf particle with no neighbour (continuity density keeps its initial value), drifting.
    scene:
      <<: *isolated
      name: isolated_particle_werf
      physics: {kernel: erf, adaptive: constant, density: continuity, dissipation: av, gamma: 1.6666666666666667}
    energy_bound: 1.0e-12   # exact: no force acts
    check: ballistic

  asph_h_at_cap:
    what: ASPH blob expanding into vacuum until its outer particles' h sits at h_max (fewer than N_p neighbours).
    base: scenes/blob.yaml
    set:
      name: asph_h_at_cap
      physics.adaptive: asph
      physics.asph: {n_p: 40, h_max: 0.15}
      initial_conditions.n: 1000
      initial_conditions.eint: 1.0
      initial_conditions.h_factor: 1.5
      time.t_end: 0.4
      output.dt_snapshot: 0.2
      output.dt_rates: 0.2
    energy_bound: 2.0e-3   # measured 1.8e-4
    check: h_capped

  inviscid_ring_50_orbits:
    what: A pressure-free Keplerian ring with no dissipation at all, 50 orbits at R0 = 1 (spacing 0.04).
    base: scenes/ring.yaml
    set: &ring
      name: inviscid_ring_50_orbits
      physics.viscosity: {model: none}
      # ring.yaml's viscous test is nearly isothermal with equal-mass ASPH particles; this case keeps
      # the pressure-free constant-h ring it was measured with.
      physics.adaptive: constant
      physics.gamma: 1.6666666666666667
      initial_conditions.eint: 1.0e-8
      initial_conditions.sampling: grid
      initial_conditions.mass_floor: 1.0e-3
      initial_conditions.nu: 1.0e-12
      initial_conditions.r_min: 0.8
      initial_conditions.r_max: 1.2
      initial_conditions.spacing: 0.04
      time.t_end: 314.1592653589793
      output.dt_snapshot: 62.83185307179586
      output.dt_rates: 31.41592653589793
    # measured 1.0e-3 after 10 orbits and 1.5e-3 after 50: a slow drift on top of the leapfrog's
    # oscillation (omega dt ~ 0.045; the adaptive step is not symplectic)
    energy_bound: 3.0e-3
    check: ring_keeps_radius

  inviscid_ring_50_orbits_fine:
    what: The same ring at half the spacing (4x the particles; the long variant).
    long: true
    base: scenes/ring.yaml
    set:
      <<: *ring
      name: inviscid_ring_50_orbits_fine
      initial_conditions.spacing: 0.02
    energy_bound: 3.0e-3
    check: ring_keeps_radius
