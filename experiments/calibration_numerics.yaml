# The quick profile's claim C1 under the two time integrations: does the energy budget decide it?
#
# The quick profile's runs of record step with L = 3 block levels and the orbital limit at C_f,
# which leaves the compact kernels' energy budgets open by 0.5-50 % of the injected energy (the
# ASPH cases the worst, a gain); the paper profile's L = 4, C_orb = 1/32 and continuous placement
# close them to 0.2-0.6 % (docs/physics.md, "The orbital factor"). C1 (gamma = 1.1: ASPH forms no
# bound disc, constant h does) compares ASPH discs with constant-h ones, so it is the claim an energy
# gain could bias. Each reading runs C1's four cases at the quick profile:
#
#   snakemake calibration --cores 2 --config calibration=experiments/calibration_numerics.yaml
#
# Output: results/calibration_numerics/calibration.{md,csv}, with each run's energy budget and wall
# time; the runs of record are in results-of-record/calibration_numerics/<reading>/<case>.

title: "Claim C1 at the quick profile under the recorded and the energy-closing time integration"
profile: quick
scene: {}

cases:
  - cubic-asph-av-g1.1-inviscid
  - cubic-const-av-g1.1-inviscid
  - wendland_c2-asph-av-g1.1-inviscid
  - wendland_c2-const-av-g1.1-inviscid

readings:
  recorded:
    description: "the quick profile's integration as its runs of record ran it: L = 3, C_orb = C_f, injection at step ends"
    scene: {time.block_levels: 3, time.c_orbit: null, injection.placement: site}
  closed:
    description: "the paper profile's integration: L = 4, C_orb = 1/32, continuous placement (budgets closed to < 1 %)"
    scene: {time.block_levels: 4, time.c_orbit: 0.03125, injection.placement: continuous}

# C1's measure (experiments/claims.yaml) and the budget the runs close, issue-stated.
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
    case: cubic-asph-av-g1.1-inviscid
    range: [0, 0.02]
    source: "the run's absolute energy budget over the injected energy (record.json health.energy_error); 2 % is the bound the project asks of every ASPH case"
  - metric: energy_error
    case: wendland_c2-asph-av-g1.1-inviscid
    range: [0, 0.02]
    source: "the same for W1"
  - metric: energy_error
    case: cubic-const-av-g1.1-inviscid
    range: [0, 0.02]
    source: "the same for the constant-h W3 partner"
  - metric: energy_error
    case: wendland_c2-const-av-g1.1-inviscid
    range: [0, 0.02]
    source: "the same for the constant-h W1 partner"
