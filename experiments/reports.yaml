# The standard comparison reports (`snakemake reports`, `lmcb compare NAME`): each lists the
# cases it sets side by side; the first is the reference the differences are measured from.
kernels-g1.1:
  description: "kernel comparison at gamma = 1.1, constant h, av (paper §3.1, Figs. 1, 3, 5, 8)"
  cases: [cubic-const-av-g1.1-inviscid, wendland_c2-const-av-g1.1-inviscid, erf-const-av-g1.1-inviscid]
kernels-g1.01:
  description: "kernel comparison at gamma = 1.01, constant h, av (paper §3.2, Figs. 11, 16)"
  cases: [cubic-const-av-g1.01-inviscid, wendland_c2-const-av-g1.01-inviscid, erf-const-av-g1.01-inviscid]
adaptivity-g1.1:
  description: "constant h against ASPH at gamma = 1.1 (paper §3.1, Fig. 1; claim C1)"
  cases: [cubic-const-av-g1.1-inviscid, cubic-asph-av-g1.1-inviscid, wendland_c2-const-av-g1.1-inviscid, wendland_c2-asph-av-g1.1-inviscid]
dissipation-asph-g1.01:
  description: "AV switches on ASPH discs at gamma = 1.01 (paper §3.2, Fig. 15; claim C12)"
  cases: [cubic-asph-av-g1.01-inviscid, cubic-asph-av_balsara-g1.01-inviscid, cubic-asph-av_mm-g1.01-inviscid]
dissipation-werf-g1.1:
  description: "AV against the damped EoS, Werf with refinements, gamma = 1.1 (paper §3.1, Figs. 3, 8; claim C4)"
  cases: [erf-const-av-refine-g1.1-inviscid, erf-const-eos_damping-refine-g1.1-inviscid]
gamma-cubic:
  description: "adiabatic index, W3 constant h av: 5/3, 1.1, 1.01 (paper §3, claim C10)"
  cases: [cubic-const-av-g1.1-inviscid, cubic-const-av-g1.667-inviscid, cubic-const-av-g1.01-inviscid]
viscous-g1.1:
  description: "viscous (M = 2e-5) against inviscid, Werf refine eos_damping, gamma = 1.1 (paper §4, Fig. 27)"
  cases: [erf-const-eos_damping-refine-g1.1-inviscid, erf-const-eos_damping-refine-g1.1-ns2e-05]
viscous-g1.01:
  description: "viscous (M = 2e-5) against inviscid, Werf refine eos_damping, gamma = 1.01 (paper §4, Fig. 27)"
  cases: [erf-const-eos_damping-refine-g1.01-inviscid, erf-const-eos_damping-refine-g1.01-ns2e-05]
viscous-m-g1.667:
  description: "M = 1e-5 against 2e-5 at gamma = 5/3 (paper §4, Fig. 27; claim C6)"
  cases: [erf-const-eos_damping-refine-g1.667-ns1e-05, erf-const-eos_damping-refine-g1.667-ns2e-05]
