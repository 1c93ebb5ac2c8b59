# The paper's claims C1-C14 (SPEC §11), each judged by a number. Read by analysis/claims.py
# (`lmcb claims --claims FILE`); every case must read as a case id (lmcb/caseid.py).
#
# Each claim names its `metric`, a function of analysis/claims.py registered under that name
# (`@metric("ratio")`), and gives it the cases and thresholds below; a new claim is an entry
# here, plus a metric when none of the registered ones measures it. Every claim has:
#   statement   what the paper says (the table's `statement` column)
#   measures    what the metric measures (the table's `metric` column)
#   reason      why the threshold is what it is
#   figures     the figures the claim rests on (shown beside it in claims.html)
# and the metric's own keys:
#   ratio             pairs [numerator, denominator] of one `quantity` (a profile diagnostic at
#                     t_end); the ratio farthest from 1 is shown; `below: x` (every ratio < x) or
#                     `range: [lo, hi]` (every ratio within)
#   range             each case's `quantity` within `range: [lo, hi]`; the value farthest outside
#                     the band is shown (`worst: from_centre`: farthest from its centre; `worst:
#                     largest`: the largest, for a deviation whose ideal is the band's 0); `details`
#                     names the values' entry (default `values`)
#   disc_fraction     pairs [numerator, denominator] of disc_n, where a numerator case need only
#                     have completed (it may form no disc at all); the largest ratio, `below: x`
#   disc_ratio        disc_n of `disc` over that of `no_disc` (which need only have completed), `at_least: x`
#   spreading         pairs [a, b]: the growth rate of the disc radius over the second half of the
#                     run, a minus b; the largest difference, `below: x`
#   eos_damping       pairs [damped, av]: disc radius ratio `below: x` and the torus peak's range over
#                     the last third of the damped run at most `max_peak_range` of its radius
#   cost_ratio        wall time per particle-step (loop only) of `numerator` over `denominator`,
#                     within `ratio` widened by `scatter`; each run needs `min_particle_steps`
#   rate_ratio        pairs [a, b]: mean accretion rate (last third) a / b; the smallest, `above: x`
#   relative_change   pairs [switch, base]: relative change of each of `quantities`; the largest,
#                     |change| <= `max_change`
#   neighbour_counts  median disc neighbour count of each case of each group within its `range`
#                     ([lo, hi], or [lo] with no upper bound) widened by its `tolerance`; the
#                     smallest value of group `value_of` is shown
# A claim may give its `threshold` text when the metric's thresholds are more than one number.

C1:
  statement: "gamma = 1.1: ASPH with W3 or W1 forms no bound disc, constant h does (§3.1, Fig. 1)"
  metric: disc_fraction
  measures: "disc N at t_end, ASPH / const (largest over W3, W1)"
  pairs:
    - [cubic-asph-av-g1.1-inviscid, cubic-const-av-g1.1-inviscid]
    - [wendland_c2-asph-av-g1.1-inviscid, wendland_c2-const-av-g1.1-inviscid]
  below: 0.25
  reason: "a quarter of the constant-h disc or less is 'no bound disc'"
  figures: [fig01]

C2:
  statement: "Werf discs are thinner than W3/W1 ones (§3.1, Figs. 5, 8)"
  metric: ratio
  measures: "angular thickness Werf / W3 and Werf / W1 (const h, av; largest over gamma = 1.1, 1.01)"
  quantity: disc_thickness
  pairs:
    - [erf-const-av-g1.1-inviscid, cubic-const-av-g1.1-inviscid]
    - [erf-const-av-g1.1-inviscid, wendland_c2-const-av-g1.1-inviscid]
    - [erf-const-av-g1.01-inviscid, cubic-const-av-g1.01-inviscid]
    - [erf-const-av-g1.01-inviscid, wendland_c2-const-av-g1.01-inviscid]
  below: 0.9
  reason: "thinner by at least 10 %, beyond the scatter of a 90th percentile of a few hundred particles"
  figures: [fig05, fig08]

C3:
  statement: "Werf discs spread radially more slowly (§3.1, §5.2)"
  metric: spreading
  measures: "d(disc radius)/dt over the second half of the run, Werf minus W3/W1 (largest)"
  pairs:
    - [erf-const-av-g1.1-inviscid, cubic-const-av-g1.1-inviscid]
    - [erf-const-av-g1.1-inviscid, wendland_c2-const-av-g1.1-inviscid]
    - [erf-const-av-g1.01-inviscid, cubic-const-av-g1.01-inviscid]
    - [erf-const-av-g1.01-inviscid, wendland_c2-const-av-g1.01-inviscid]
  below: 0
  reason: "a slower spread is a smaller growth rate of the radius"
  figures: [fig08, fig22]

C4:
  statement: "EoS damping: a smaller disc whose toroidal density peak keeps its radius (§3.1-3.2, Figs. 8, 22)"
  metric: eos_damping
  measures: "disc radius eos_damping / av (largest), and the torus peak's range over the last third of the run"
  pairs:
    - [erf-const-eos_damping-refine-g1.1-inviscid, erf-const-av-refine-g1.1-inviscid]
    - [erf-const-eos_damping-refine-g1.01-inviscid, erf-const-av-refine-g1.01-inviscid]
  below: 0.9
  max_peak_range: 0.2
  threshold: "radius ratio < 0.9 and peak range <= 20 % of its radius"
  reason: "smaller by at least 10 %; 'keeps its radius' within two radial bins at r ~ 0.1"
  figures: [fig08, fig22]

C5:
  statement: "non-viscous discs reach a tidal truncation radius of about 0.3 (§3.1)"
  metric: range
  measures: "disc radius (95th percentile of r_xy) of the gamma = 1.1 constant-h W3/W1 runs at t_end"
  quantity: disc_radius
  cases: [cubic-const-av-g1.1-inviscid, wendland_c2-const-av-g1.1-inviscid]
  range: [0.25, 0.35]
  worst: from_centre
  details: radii
  reason: "'about 0.3' read as +-0.05 (the tidal radius of q = 1 is 0.3-0.35 d)"
  figures: [fig01, fig08]

C6:
  statement: "viscous gamma = 5/3: M = 1e-5 gives no significant disc, M = 2e-5 does (§4, Fig. 27)"
  metric: disc_ratio
  measures: "disc N ratio M = 2e-5 / M = 1e-5"
  disc: erf-const-eos_damping-refine-g1.667-ns2e-05
  no_disc: erf-const-eos_damping-refine-g1.667-ns1e-05
  at_least: 2
  reason: "a significant disc holds at least twice the particles of an insignificant one"
  figures: [fig27]

C7:
  statement: "Werf costs 4-5x compact kernels at equal particle numbers (§5.1)"
  metric: cost_ratio
  measures: "wall time per particle-step (loop only), Werf / W3 (gamma = 1.1, const h, av)"
  numerator: erf-const-av-g1.1-inviscid
  denominator: cubic-const-av-g1.1-inviscid
  ratio: [4, 5]
  scatter: 0.25            # shared 2-core machine: per-particle-step timings scatter by up to ~25 %
  min_particle_steps: 1000000  # less work than this is timed mostly by the interpreter, not the loops
  reason: "the paper's 4-5x widened by the 25 % timing scatter of this machine"
  figures: []

C8:
  statement: "eps(r_xy) follows S r^-3/2 with S of about 0.1-0.2 (Figs. 9, 23, 24, 32)"
  metric: range
  measures: "least-squares S of disc particles near z = 0"
  quantity: s_fit
  cases: [cubic-const-av-g1.1-inviscid, wendland_c2-const-av-g1.1-inviscid, erf-const-av-refine-g1.1-inviscid,
          cubic-const-av-g1.01-inviscid, wendland_c2-const-av-g1.01-inviscid]
  range: [0.08, 0.25]
  reason: "0.1-0.2 widened by half the spacing of the paper's S curves"
  figures: [fig09, fig23]

C9:
  statement: "v(r_xy) is Keplerian inside r_xy of about 0.1-0.2 (Figs. 10, 25, 26, 33)"
  metric: range
  measures: "median |v / v_K - 1| for r_xy < 0.15"
  quantity: kepler_deviation
  cases: [cubic-const-av-g1.1-inviscid, wendland_c2-const-av-g1.1-inviscid, erf-const-av-refine-g1.1-inviscid,
          cubic-const-av-g1.01-inviscid, wendland_c2-const-av-g1.01-inviscid]
  range: [0.0, 0.1]
  worst: largest
  reason: "within 10 % of Keplerian"
  figures: [fig10, fig25]

C10:
  statement: "higher gamma gives higher accretion rates (§5.2, Figs. 34-35)"
  metric: rate_ratio
  measures: "mean accretion rate (last third) gamma = 1.1 / gamma = 1.01, same model (smallest)"
  pairs:
    - [cubic-const-av-g1.1-inviscid, cubic-const-av-g1.01-inviscid]
    - [wendland_c2-const-av-g1.1-inviscid, wendland_c2-const-av-g1.01-inviscid]
    - [erf-const-av-g1.1-inviscid, erf-const-av-g1.01-inviscid]
    - [erf-const-av-refine-g1.1-inviscid, erf-const-av-refine-g1.01-inviscid]
  above: 1
  reason: "every model accretes faster at the higher gamma"
  figures: [fig34, fig35]

C11:
  statement: "gamma = 1.01: ASPH discs are radially smaller than constant-h ones (§3.2, Fig. 11)"
  metric: ratio
  measures: "disc radius ASPH / const (largest over W3, W1)"
  quantity: disc_radius
  pairs:
    - [cubic-asph-av-g1.01-inviscid, cubic-const-av-g1.01-inviscid]
    - [wendland_c2-asph-av-g1.01-inviscid, wendland_c2-const-av-g1.01-inviscid]
  below: 0.9
  reason: "smaller by at least 10 %"
  figures: [fig11]

C12:
  statement: "Balsara and Morris-Monaghan switches change ASPH discs little (§3.2, Fig. 15)"
  metric: relative_change
  measures: "relative change of disc N and radius against plain av (largest)"
  quantities: [disc_n, disc_radius]
  pairs:
    - [cubic-asph-av_balsara-g1.01-inviscid, cubic-asph-av-g1.01-inviscid]
    - [cubic-asph-av_mm-g1.01-inviscid, cubic-asph-av-g1.01-inviscid]
    - [wendland_c2-asph-av_balsara-g1.01-inviscid, wendland_c2-asph-av-g1.01-inviscid]
    - [wendland_c2-asph-av_mm-g1.01-inviscid, wendland_c2-asph-av-g1.01-inviscid]
  max_change: 0.2
  reason: "SPEC §11's 20 %"
  figures: [fig15]

C13:
  statement: "viscous gamma = 5/3 disc is about twice as thick as gamma = 1.1 and 1.01 (§4, Fig. 28)"
  metric: ratio
  measures: "angular thickness gamma = 5/3 / gamma = 1.1 and / gamma = 1.01 (M = 2e-5)"
  quantity: disc_thickness
  pairs:
    - [erf-const-eos_damping-refine-g1.667-ns2e-05, erf-const-eos_damping-refine-g1.1-ns2e-05]
    - [erf-const-eos_damping-refine-g1.667-ns2e-05, erf-const-eos_damping-refine-g1.01-ns2e-05]
  range: [1.5, 2.5]
  reason: "'about twice' read as 2 +- 25 %"
  figures: [fig28]

C14:
  statement: >-
    Werf integrates over hundreds-thousands of neighbours; compact kernels 12-15 (gamma = 1.1)
    and 25-30 (gamma = 1.01) at constant h (Figs. 4, 17)
  metric: neighbour_counts
  measures: "median neighbour count of disc particles (smallest Werf value)"
  groups:
    erf: {cases: [erf-const-av-refine-g1.1-inviscid, erf-const-av-refine-g1.01-inviscid], range: [100]}
    compact g1.1: {cases: [cubic-const-av-g1.1-inviscid, wendland_c2-const-av-g1.1-inviscid], range: [12, 15],
                   tolerance: 0.3}
    compact g1.01: {cases: [cubic-const-av-g1.01-inviscid, wendland_c2-const-av-g1.01-inviscid], range: [25, 30],
                    tolerance: 0.3}
  value_of: erf
  threshold: "Werf >= 100; compact within the paper's ranges +-30 %"
  reason: "+-30 %: the paper reads its ranges off histograms"
  figures: [fig04, fig17]
