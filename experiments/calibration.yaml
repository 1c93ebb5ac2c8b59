# The L1 stream's calibration: which reading of the paper's set-up (§2) gives the paper's disc.
#
# The paper fixes the stream's speed, density and temperature, and describes the injection cone in
# words ("arbitrary spreading and height ... of the order of 1 radian and 3e-2"). Each reading below
# is a set of scene keys those words allow; every reading runs the listed cases at the calibration
# profile and is judged against the paper's own numbers (`targets`).
#
#   snakemake calibration --cores 2      the table from the shipped runs (results-of-record/calibration/)
#   snakemake calibration --cores 2 --config from_record=false     rerun every reading (hours)
#
# Output: results/calibration/calibration.{md,csv} (one row per reading and target). A reading may
# `stop` a case before the profile's t_end, with its reason: the table shows each run's t_reached.

profile: paper               # the resolution the readings are judged at (experiments/grid.yaml)
scene:                       # keys every reading shares
  time.block_levels: 3       # block steps: the W3 constant-h case in ~25 min at the SPEC stream
  time.c_orbit: null         # the runs of record's orbital limit (C_f) and injection placement,
  injection.placement: site  # not the paper profile's 1/32 and continuous

cases:
  - cubic-const-av-g1.1-inviscid
  - cubic-asph-av-g1.1-inviscid

# A reading's `stop` ends a run before t = 100 once it has missed its targets in the direction time
# moves them (delete a stop to run on: time.t_end is resumable, the run continues from its checkpoint).
readings:
  spec:
    description: "SPEC §1: 1 rad is the cone's full apex angle (rim to rim); velocities radial from L1"
    scene: {injection.opening_measure: full, injection.velocity: radial}
    stop:
      cubic-asph-av-g1.1-inviscid:
        t_end: 50
        reason: >-
          from t = 27 the disc holds 1.1-1.3e4 particles, twice the paper's 6-7e3 at t = 100, and gains
          ~50 per unit of time; t = 100 would take ~4 h more here
  half_angle:
    description: "1 rad is the angle between the cone's axis and its rim: 8.1x the base area of `spec`"
    scene: {injection.opening_measure: half, injection.velocity: radial}
    stop:
      cubic-const-av-g1.1-inviscid:
        t_end: 40
        reason: >-
          the disc's median neighbour count stays at 8-10 from t = 4 to 39 and falls (paper 12-15), its
          radius grows past 0.35 and S stays below 0.06 (paper 0.1-0.2); t = 100 would take ~14 h more here
      cubic-asph-av-g1.1-inviscid:
        t_end: 8
        reason: >-
          at t = 7 the disc holds 3.4e4 particles, 5x the paper's 6-7e3 at t = 100, and the number grows
          with every unit of time while the stream feeds it; t = 100 would take ~30 h here

# The paper's numbers each reading is measured against. `metric` names a disc diagnostic of the
# case's last snapshot (analysis.reduce), or a derived quantity of analysis.calibration.METRICS.
targets:
  - metric: nn_median
    case: cubic-const-av-g1.1-inviscid
    range: [12, 15]
    source: "§3.1 (after Fig. 4): N_n 'roughly of the order of a 12-15 in the disc steady configuration' (W3, W1, constant h)"
  - metric: n_total
    case: cubic-asph-av-g1.1-inviscid
    range: [6000, 7000]
    source: "§3.1 (Fig. 2): 'the total number of the disc particles (N ~ 6e3 - 7e3)' of the gamma = 1.1 ASPH models"
  - metric: disc_n_ratio
    case: cubic-asph-av-g1.1-inviscid
    versus: cubic-const-av-g1.1-inviscid
    range: [0, 0.25]
    source: "§3.1 (Fig. 1), claim C1: with ASPH no bound disc forms at gamma = 1.1, with constant h it does"
  - metric: disc_radius
    case: cubic-const-av-g1.1-inviscid
    range: [0.25, 0.35]
    source: "§3.1, claim C5: the tidal truncation radius, ~0.3, is 'reached well before t = 100'"
  - metric: s_fit
    case: cubic-const-av-g1.1-inviscid
    range: [0.1, 0.2]
    source: "Figs. 9, 23, 24, claim C8: eps ~ S r^-3/2 with S between the paper's curves 0.1 and 0.2"
  - metric: kepler_deviation
    case: cubic-const-av-g1.1-inviscid
    range: [0, 0.1]
    source: "Figs. 10, 25, claim C9: v Keplerian inside r_xy ~ 0.1-0.2 (median |v/v_K - 1| for r_xy < 0.15)"
  - metric: rates_ordered
    case: cubic-const-av-g1.1-inviscid
    range: [1, 1]
    source: "Figs. 34-36: 'the rates referring to the mass-transfer are the highest, while those referring to the outflow from the outer disc edge are the lowest' (last third of the run)"
