# The accuracy-cost study (SPEC §9; lmcb/study/accuracy_cost.py, analysis/accuracy_cost.py,
# workflow/rules/accuracy_cost.smk, docs/accuracy_cost.md). `snakemake accuracy_cost --config profile=P` runs every
# (choice, problem, resolution) below as one job, times the kernels against each other in one
# interleaved benchmark and writes results/<P>/accuracy_cost/{table.csv,table.md,pareto.png,verdict.md}.
#
# Not every choice runs every problem; the product is chosen so that each problem answers one
# question:
#   sod    1D shock tube (exact Riemann solution): every kernel, every dissipation, ASPH, refine.
#   sedov  3D blast (similarity solution): every kernel at one dissipation (av), refine for Werf,
#          ASPH for W3 - and the problem the Werf / compact cost ratio is measured on.
#   ring   2D viscous Keplerian ring (Lynden-Bell & Pringle): every kernel, no artificial
#          dissipation (the scene's constant physical viscosity nu = 1e-3 does the work).
# Table A.1's 1D summation error is a property of the kernel alone: computed (not run) for
# every kernel at the three spacings dx/h of `table_a1_spacings`.

# h of each kernel relative to the scene's h (= the cubic's): experiments/grid.yaml's constant_h
# divided by constant_h[cubic] (paper §3.1: equal supports 2 h_W3 for the compact kernels, Werf
# with W3's h, i.e. support 4h = twice W3's). This is the paper's "equal particle numbers"
# comparison; tests/test_accuracy_cost.py checks it against the grid.
h_scale:
  cubic: 1.0
  wendland_c2: 2.0
  fulk_quinn: 1.0
  gauss: 0.6666666666666667
  erf: 1.0

# K of the damped EoS (B.41). The paper's K = 2e3 collapses the time step on a shock (docs/
# physics.md: K >= 100 on Sod needs ~1e-9 steps); K = 20 is the largest tried that runs Sod.
eos_damping_k: 20.0

# The claim judged in verdict.md (paper §3.2 "of the order of 5 times", §5.1 "at least ~4-5 times
# longer ... in so far as the total numbers of disc particles are comparable"): wall time per
# particle-step of `werf` over each of `compact`, at equal particle number, against `ratio`
# widened by `scatter` (the 25 % timing scatter of this machine, as claims.py's C7).
claim:
  ratio: [4.0, 5.0]
  scatter: 0.25
  werf: erf-const-av
  compact: [cubic-const-av, wendland_c2-const-av]
  # LMCB cases of the results database standing for `werf` and `compact` (SPEC §7 ids)
  lmcb_werf: erf-const-av-g1.1-inviscid
  lmcb_compact: [cubic-const-av-g1.1-inviscid, wendland_c2-const-av-g1.1-inviscid]

# The LMCB cost column: the latest run of the grid case that matches each choice (the first
# gamma of this list that the database has), in the first of these profiles that has it
# ("current" = the workflow's profile).
lmcb:
  gammas: ["1.1", "1.01", "1.667"]
  profiles: [quick, current]

# Choice id = {kernel}-{const|asph}-{dissipation}[-refine] (the SPEC §10 case-id fragment).
choices:
  cubic-const-av:              {kernel: cubic, adaptive: constant, dissipation: av, problems: [sod, sedov]}
  wendland_c2-const-av:        {kernel: wendland_c2, adaptive: constant, dissipation: av, problems: [sod, sedov]}
  fulk_quinn-const-av:         {kernel: fulk_quinn, adaptive: constant, dissipation: av, problems: [sod, sedov]}
  gauss-const-av:              {kernel: gauss, adaptive: constant, dissipation: av, problems: [sod, sedov]}
  erf-const-av:                {kernel: erf, adaptive: constant, dissipation: av, problems: [sod, sedov]}
  erf-const-av-refine:         {kernel: erf, adaptive: constant, dissipation: av, refine: true, problems: [sod, sedov]}
  cubic-asph-av:               {kernel: cubic, adaptive: asph, dissipation: av, problems: [sod, sedov]}
  wendland_c2-asph-av:         {kernel: wendland_c2, adaptive: asph, dissipation: av, problems: [sod]}
  cubic-const-av_balsara:      {kernel: cubic, adaptive: constant, dissipation: av_balsara, problems: [sod]}
  cubic-const-av_mm:           {kernel: cubic, adaptive: constant, dissipation: av_mm, problems: [sod]}
  cubic-const-eos_damping:     {kernel: cubic, adaptive: constant, dissipation: eos_damping, problems: [sod]}
  erf-const-eos_damping-refine: {kernel: erf, adaptive: constant, dissipation: eos_damping, refine: true, problems: [sod]}
  cubic-const-none:            {kernel: cubic, adaptive: constant, dissipation: none, problems: [sod, ring]}
  wendland_c2-const-none:      {kernel: wendland_c2, adaptive: constant, dissipation: none, problems: [ring]}
  fulk_quinn-const-none:       {kernel: fulk_quinn, adaptive: constant, dissipation: none, problems: [ring]}
  gauss-const-none:            {kernel: gauss, adaptive: constant, dissipation: none, problems: [ring]}
  erf-const-none:              {kernel: erf, adaptive: constant, dissipation: none, problems: [ring]}

# Problems: the scene (relative to this file), the scene key a resolution sets, the h_factor of
# the scene's own kernel (cubic; the others get h_scale times it), the metrics (the first is the
# one plotted) and extra scene settings. A resolution is always particles per unit length:
# n_per_length (Sod), n_side of the unit box (Sedov), 1 / spacing (ring).
problems:
  sod:
    scene: scenes/sod.yaml
    dimension: 1
    resolution_key: initial_conditions.n_per_length
    h_factor: 2.5
    metrics: [L1_rho, L1_v, L1_p]
    set: {physics.density: auto}   # the scene asks for summation, which Werf has not (continuity)
  sedov:
    scene: scenes/sedov.yaml
    dimension: 3
    resolution_key: initial_conditions.n_side
    h_factor: 1.2
    metrics: [shock_radius, density_peak]
    set: {physics.density: auto}
  ring:
    scene: scenes/ring.yaml
    dimension: 2
    resolution_key: initial_conditions.spacing
    inverse: true                  # spacing = 1 / resolution
    h_factor: 1.2
    metrics: [L1_sigma]
    # The study's constant-h choices need the scene's grid sampling (equal masses take ASPH h).
    set: {physics.density: auto, initial_conditions.sampling: grid, initial_conditions.mass_floor: 1.0e-3}

# Table A.1 (paper App. A.2): E = 1 - sum_j W(|x_j|) dx over the kernel's support (Werf: 4h).
table_a1_spacings: [0.2, 0.1, 0.05]

# Resolution profiles (`config["profile"]` of the workflow). `choices` (optional) restricts the
# study; `skip` (optional) leaves out single CHOICE/PROBLEM/RESOLUTION jobs; `t_end` /
# `max_steps` override the scene per problem; `bench` sizes the interleaved cost benchmark (the
# Sedov lattice, 3D, n_side^3 particles, every choice of the profile, `rounds` rounds of at least
# `steps` steps and `min_round_s` seconds per choice).
profiles:
  smoke:
    description: "CI: the whole study end to end in about two minutes (a subset of the choices, tiny resolutions)"
    choices: [cubic-const-av, wendland_c2-const-av, erf-const-av, cubic-const-av_mm, cubic-const-none, erf-const-none]
    sod: {resolutions: [100, 141, 200], max_steps: 20000}
    sedov: {resolutions: [10, 12, 14], max_steps: 5000}   # n_side >= 10: Werf's 4h must fit twice in the box
    ring: {resolutions: [20, 25, 33], t_end: 0.5, max_steps: 5000}
    bench: {n_side: 16, rounds: 5, steps: 2, min_round_s: 0.2}
  quick:
    description: "every choice at three moderate resolutions: about 15-25 minutes on 2 cores"
    # Too long for the profile (measured here, load ~7): Werf with the refinements takes 1631
    # steps on Sedov 24^3 (27 min; av alone: 107 steps) and 8.1e4 steps on Sod 800 (8 min); with
    # the damped EoS 1.2e5 steps (8 min). They run in the paper profile; the table notes them.
    skip: [erf-const-av-refine/sedov/24, erf-const-av-refine/sod/800, erf-const-eos_damping-refine/sod/800]
    sod: {resolutions: [200, 400, 800], max_steps: 200000}
    sedov: {resolutions: [12, 16, 24], max_steps: 20000}
    ring: {resolutions: [50, 71, 100], t_end: 2.0, max_steps: 20000}
    bench: {n_side: 24, rounds: 7, steps: 2, min_round_s: 0.5}
  paper:
    description: "the verification scenes' own resolutions and run lengths (hours)"
    sod: {resolutions: [400, 800, 1600], max_steps: 1000000}
    sedov: {resolutions: [24, 32, 48], max_steps: 100000}
    ring: {resolutions: [71, 100, 141], t_end: 4.6666666666666667, max_steps: 100000}
    bench: {n_side: 32, rounds: 7, steps: 2, min_round_s: 1.0}
