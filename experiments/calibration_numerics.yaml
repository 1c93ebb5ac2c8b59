# The quick selection under two time integrations: what closing the energy budget costs and changes.
#
# The quick profile's runs of record stepped with L = 3 block levels and the orbital limit at C_f
# until this study, which left the compact kernels' energy budgets open by 0.5-50 % of the injected
# energy (the ASPH cases the worst, a gain); the paper profile's L = 4, C_orb = 1/32 and continuous
# placement close them (docs/physics.md, "The orbital factor"), and the quick profile now runs
# them. Each reading runs the quick selection as the former integration ran it (19 cases; Werf +
# XSPH joined the selection after the switch): `recorded` the former integration (its runs are the
# former quick records, kept in results-of-record/calibration_numerics/recorded/), `closed` the
# present one (its runs are the quick records: results-of-record/quick/ holds the same files). The
# table puts claim C1 (gamma = 1.1: ASPH forms no bound disc, constant h does; an energy gain could
# bias it) and every run's budget and wall time side by side:
#
#   snakemake calibration --cores 2 --config calibration=experiments/calibration_numerics.yaml
#
# Output: results/calibration_numerics/calibration.{md,csv}; the runs of record are in
# results-of-record/calibration_numerics/<reading>/<case>.

title: "The quick selection under the recorded and the energy-closing time integration"
profile: quick
scene: {}

cases:
  - cubic-const-av-g1.1-inviscid
  - cubic-asph-av-g1.1-inviscid
  - wendland_c2-const-av-g1.1-inviscid
  - wendland_c2-asph-av-g1.1-inviscid
  - erf-const-av-g1.1-inviscid
  - erf-const-av-refine-g1.1-inviscid
  - erf-const-eos_damping-refine-g1.1-inviscid
  - erf-const-eos_damping-refine-g1.01-inviscid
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

readings:
  recorded:
    description: "the quick profile's former integration: L = 3, C_orb = C_f, injection at step ends, C_cfl = 0.3 for the damped EoS too"
    scene: {time.block_levels: 3, time.c_orbit: null, injection.placement: site, time.c_cfl: 0.3}
  closed:
    description: "the paper and quick profiles' integration: L = 4, C_orb = 1/32, continuous placement, C_cfl = 0.15 for the damped EoS"
    scene: {time.block_levels: 4, time.c_orbit: 0.03125, injection.placement: continuous}

# C1's measure (experiments/claims.yaml), then each run's absolute energy budget over the injected
# energy (record.json health.energy_error) against the 2 % the project asks of every case.
targets:
  - metric: disc_n_ratio
    case: cubic-asph-av-g1.1-inviscid
    versus: cubic-const-av-g1.1-inviscid
    range: [0, 0.25]
    source: "§3.1 (Fig. 1), claim C1: W3 with ASPH forms no bound disc at gamma = 1.1, with constant h it does (a quarter of the constant-h disc or less)"
  - metric: disc_n_ratio
    case: wendland_c2-asph-av-g1.1-inviscid
    versus: wendland_c2-const-av-g1.1-inviscid
    range: [0, 0.25]
    source: "§3.1 (Fig. 1), claim C1: the same for W1"
  - metric: energy_error
    case: cubic-const-av-g1.1-inviscid
    range: [0, 0.02]
    source: "energy budget |E + E_out - (E_0 + E_in)| / |E_0 + E_in| (2 % asked of every case)"
  - metric: energy_error
    case: cubic-asph-av-g1.1-inviscid
    range: [0, 0.02]
    source: "energy budget |E + E_out - (E_0 + E_in)| / |E_0 + E_in| (2 % asked of every case)"
  - metric: energy_error
    case: wendland_c2-const-av-g1.1-inviscid
    range: [0, 0.02]
    source: "energy budget |E + E_out - (E_0 + E_in)| / |E_0 + E_in| (2 % asked of every case)"
  - metric: energy_error
    case: wendland_c2-asph-av-g1.1-inviscid
    range: [0, 0.02]
    source: "energy budget |E + E_out - (E_0 + E_in)| / |E_0 + E_in| (2 % asked of every case)"
  - metric: energy_error
    case: erf-const-av-g1.1-inviscid
    range: [0, 0.02]
    source: "energy budget |E + E_out - (E_0 + E_in)| / |E_0 + E_in| (2 % asked of every case)"
  - metric: energy_error
    case: erf-const-av-refine-g1.1-inviscid
    range: [0, 0.02]
    source: "energy budget |E + E_out - (E_0 + E_in)| / |E_0 + E_in| (2 % asked of every case)"
  - metric: energy_error
    case: erf-const-eos_damping-refine-g1.1-inviscid
    range: [0, 0.02]
    source: "energy budget |E + E_out - (E_0 + E_in)| / |E_0 + E_in| (2 % asked of every case)"
  - metric: energy_error
    case: erf-const-eos_damping-refine-g1.01-inviscid
    range: [0, 0.02]
    source: "energy budget |E + E_out - (E_0 + E_in)| / |E_0 + E_in| (2 % asked of every case)"
  - metric: energy_error
    case: cubic-const-av-g1.667-inviscid
    range: [0, 0.02]
    source: "energy budget |E + E_out - (E_0 + E_in)| / |E_0 + E_in| (2 % asked of every case)"
  - metric: energy_error
    case: cubic-const-av-g1.01-inviscid
    range: [0, 0.02]
    source: "energy budget |E + E_out - (E_0 + E_in)| / |E_0 + E_in| (2 % asked of every case)"
  - metric: energy_error
    case: cubic-asph-av-g1.01-inviscid
    range: [0, 0.02]
    source: "energy budget |E + E_out - (E_0 + E_in)| / |E_0 + E_in| (2 % asked of every case)"
  - metric: energy_error
    case: wendland_c2-const-av-g1.01-inviscid
    range: [0, 0.02]
    source: "energy budget |E + E_out - (E_0 + E_in)| / |E_0 + E_in| (2 % asked of every case)"
  - metric: energy_error
    case: wendland_c2-asph-av-g1.01-inviscid
    range: [0, 0.02]
    source: "energy budget |E + E_out - (E_0 + E_in)| / |E_0 + E_in| (2 % asked of every case)"
  - metric: energy_error
    case: cubic-asph-av_balsara-g1.01-inviscid
    range: [0, 0.02]
    source: "energy budget |E + E_out - (E_0 + E_in)| / |E_0 + E_in| (2 % asked of every case)"
  - metric: energy_error
    case: cubic-asph-av_mm-g1.01-inviscid
    range: [0, 0.02]
    source: "energy budget |E + E_out - (E_0 + E_in)| / |E_0 + E_in| (2 % asked of every case)"
  - metric: energy_error
    case: wendland_c2-asph-av_balsara-g1.01-inviscid
    range: [0, 0.02]
    source: "energy budget |E + E_out - (E_0 + E_in)| / |E_0 + E_in| (2 % asked of every case)"
  - metric: energy_error
    case: wendland_c2-asph-av_mm-g1.01-inviscid
    range: [0, 0.02]
    source: "energy budget |E + E_out - (E_0 + E_in)| / |E_0 + E_in| (2 % asked of every case)"
  - metric: energy_error
    case: erf-const-av-g1.01-inviscid
    range: [0, 0.02]
    source: "energy budget |E + E_out - (E_0 + E_in)| / |E_0 + E_in| (2 % asked of every case)"
  - metric: energy_error
    case: erf-const-av-refine-g1.01-inviscid
    range: [0, 0.02]
    source: "energy budget |E + E_out - (E_0 + E_in)| / |E_0 + E_in| (2 % asked of every case)"
