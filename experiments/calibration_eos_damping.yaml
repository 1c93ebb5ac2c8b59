# The damped EoS's calibration: which reading of B.41's density n gives the paper's damped-EoS disc.
#
# B.41 damps the pressure through x = n^(-1/3) div v / (3 c), C = (K / pi) arccot(R x), with K = 2e3
# "tuned" (paper §3.1) and p*/p - 1 ~ 1e-6 - 1e-5; which density n is is not said (SPEC §4 reads the
# SPH particle number density). Each reading runs the damped-EoS case beside its `av` partner at the
# quick profile, the cheapest binary in which the damped disc's described features can be measured
# (the paper's damped cases are Werf's; a constant-h W3 case costs ~1/20 of one):
#
#   snakemake calibration --cores 2 --config calibration=experiments/calibration_eos_damping.yaml
#
# Output: results/calibration_eos_damping/calibration.{md,csv}; the runs of record are in
# results-of-record/calibration_eos_damping/<reading>/<case>. docs/calibration.md quotes the table.

title: "The damped EoS's readings of B.41 against the paper's damped-EoS discs"
profile: quick
# The integration its runs of record ran (the quick profile's before it took the paper profile's,
# and C_cfl = 0.3 before the damped EoS took 0.15: experiments/grid.yaml, `numerics`).
scene: {time.block_levels: 3, time.c_orbit: null, injection.placement: site, time.c_cfl: 0.3}

cases:
  - cubic-const-eos_damping-g1.1-inviscid
  - cubic-const-av-g1.1-inviscid

readings:
  particles:
    description: "SPEC §4: n = rho / m, the SPH particle number density, K = 2e3 (p*/p - 1 ~ 10-1e5 measured)"
    scene: {physics.eos_damping.number_density: particles, physics.eos_damping.k: 2000.0}
  molecules:
    description: "n = rho N_A / mu, the gas's molecular number density, K = 2e3 (p*/p - 1 ~ 1e-11 measured)"
    scene: {physics.eos_damping.number_density: molecules, physics.eos_damping.k: 2000.0}
  particles_k1e-5:
    description: "n = rho / m with K = 1e-5, the K that gives the paper's p*/p - 1 ~ 1e-6 - 1e-5 (measured 2e-7)"
    scene: {physics.eos_damping.number_density: particles, physics.eos_damping.k: 1.0e-5}

# The paper's descriptions of its damped-EoS discs (§3.1-3.2, Figs. 3, 8, 16, 22), each as a number.
targets:
  - metric: disc_n_ratio
    case: cubic-const-eos_damping-g1.1-inviscid
    versus: cubic-const-av-g1.1-inviscid
    range: [0.25, 10]
    source: "§3.1 (Fig. 3): K is tuned 'right just for enabling the formation of a statistical significant disc structure' (at least a quarter of the av disc's particles)"
  - metric: radius_ratio
    case: cubic-const-eos_damping-g1.1-inviscid
    versus: cubic-const-av-g1.1-inviscid
    range: [0, 0.9]
    source: "§3.1 (Fig. 3), claim C4: the damping 'reduces the overall disc's radial spreading ... Such a smaller disc structure'"
  - metric: torus_peak_range
    case: cubic-const-eos_damping-g1.1-inviscid
    range: [0, 0.2]
    source: "§3.2 (Figs. 8, 22), claim C4: 'a non-viscous disc structure dominated by a steady toroidal ring' (the density peak's range over the last third within 20 % of its radius)"
  - metric: rates_ordered
    case: cubic-const-eos_damping-g1.1-inviscid
    range: [1, 1]
    source: "§3.1: 'small, symmetrical, surrounded by a chaotic flow of outflowing gas' (mass transfer above accretion above outflow, last third)"
