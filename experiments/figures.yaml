# The paper's figures 1-39 (SPEC §8): which family draws each, from which cases' profile
# datasets. Read by analysis/figures.py; every case must be in the grid's paper selection.
# Families: xy_map (16-colour scatter in the orbital plane), rz_map ((r_xy, z) scatter),
# profiles (radial and vertical distributions, with the Keplerian curve for v and
# eps = S r^-3/2, S = 0.1, 0.2, 0.3 for eps), histograms (h and/or N_n), rates (vs time),
# emission_line (4 views). Panels are drawn at each case's last snapshot (t_end of the run:
# 100 or 150 in the paper). Captions paraphrase the paper (line numbers of ../shared/paper).

fig01:
  family: xy_map
  quantity: rho
  cases:
  - cubic-const-av-g1.1-inviscid
  - cubic-asph-av-g1.1-inviscid
  - wendland_c2-const-av-g1.1-inviscid
  - wendland_c2-asph-av-g1.1-inviscid
  caption: xy density maps, 16 colours, SPH (left) and ASPH (right), W3 (top) and W1 (bottom), gamma=1.1. (L128)

fig02:
  family: histograms
  quantity:
  - h
  - nn
  cases:
  - cubic-asph-av-g1.1-inviscid
  - wendland_c2-asph-av-g1.1-inviscid
  caption: 'Histograms for the two ASPH models of Fig. 1: particles per h (top) and per neighbour count N_n (bottom).
    (L131)'

fig03:
  family: xy_map
  quantity: rho
  cases:
  - erf-const-av-refine-g1.1-inviscid
  - erf-const-eos_damping-refine-g1.1-inviscid
  caption: xy density maps, 16 colours, Werf inviscid discs, gamma=1.1. (L134)

fig04:
  family: histograms
  quantity:
  - nn
  cases:
  - erf-const-av-refine-g1.1-inviscid
  - erf-const-eos_damping-refine-g1.1-inviscid
  caption: Neighbour-count (within 4h) distributions n_p(N_n) for the two Werf models of Fig. 3. (L141)

fig05:
  family: rz_map
  quantity: rho
  cases:
  - cubic-const-av-g1.1-inviscid
  - wendland_c2-const-av-g1.1-inviscid
  - erf-const-av-refine-g1.1-inviscid
  - erf-const-eos_damping-refine-g1.1-inviscid
  caption: (r_xy, z) plots for the most significant models of Figs. 1 and 3. (L152)

fig06:
  family: xy_map
  quantity: v
  cases:
  - erf-const-av-refine-g1.1-inviscid
  - erf-const-eos_damping-refine-g1.1-inviscid
  caption: xy maps of total velocity v for the Werf models of Fig. 3. (L171)

fig07:
  family: xy_map
  quantity: eps
  cases:
  - erf-const-av-refine-g1.1-inviscid
  - erf-const-eos_damping-refine-g1.1-inviscid
  caption: xy maps of specific thermal energy eps for the Werf models of Fig. 3. (L180)

fig08:
  family: profiles
  quantity: rho
  cases:
  - cubic-const-av-g1.1-inviscid
  - wendland_c2-const-av-g1.1-inviscid
  - erf-const-av-refine-g1.1-inviscid
  - erf-const-eos_damping-refine-g1.1-inviscid
  caption: Radial and vertical distributions of rho*1e14 for the most significant models of Figs. 1 and 3. (L189)

fig09:
  family: profiles
  quantity: eps
  cases:
  - cubic-const-av-g1.1-inviscid
  - wendland_c2-const-av-g1.1-inviscid
  - erf-const-av-refine-g1.1-inviscid
  - erf-const-eos_damping-refine-g1.1-inviscid
  caption: Radial and vertical eps distributions for the most significant models of Figs. 1 and 7; red S r^-3/2
    curves, S=0.1,0.2,0.3. (L198)

fig10:
  family: profiles
  quantity: v
  cases:
  - cubic-const-av-g1.1-inviscid
  - wendland_c2-const-av-g1.1-inviscid
  - erf-const-av-refine-g1.1-inviscid
  - erf-const-eos_damping-refine-g1.1-inviscid
  caption: Radial and vertical total-velocity distributions for the most significant models of Figs. 1 and 6; red
    Keplerian profile. (L201)

fig11:
  family: xy_map
  quantity: rho
  cases:
  - cubic-const-av-g1.01-inviscid
  - cubic-asph-av-g1.01-inviscid
  - wendland_c2-const-av-g1.01-inviscid
  - wendland_c2-asph-av-g1.01-inviscid
  caption: xy density maps, SPH (left) and ASPH (right), W3 (top) and W1 (bottom), gamma=1.01. (L212)

fig12:
  family: histograms
  quantity:
  - h
  - nn
  cases:
  - cubic-asph-av-g1.01-inviscid
  - wendland_c2-asph-av-g1.01-inviscid
  caption: 'Histograms for the two ASPH models of Fig. 11: particles per h (top) and per neighbour count N_n (bottom).
    (L227)'

fig13:
  family: xy_map
  quantity: v
  cases:
  - cubic-const-av-g1.01-inviscid
  - cubic-asph-av-g1.01-inviscid
  - wendland_c2-const-av-g1.01-inviscid
  - wendland_c2-asph-av-g1.01-inviscid
  caption: xy total-velocity maps of the models of Fig. 11. (L238)

fig14:
  family: xy_map
  quantity: eps
  cases:
  - cubic-const-av-g1.01-inviscid
  - cubic-asph-av-g1.01-inviscid
  - wendland_c2-const-av-g1.01-inviscid
  - wendland_c2-asph-av-g1.01-inviscid
  caption: xy specific-thermal-energy maps of the models of Fig. 11. (L245)

fig15:
  family: xy_map
  quantity: rho
  cases:
  - cubic-asph-av_balsara-g1.01-inviscid
  - cubic-asph-av_mm-g1.01-inviscid
  - wendland_c2-asph-av_balsara-g1.01-inviscid
  - wendland_c2-asph-av_mm-g1.01-inviscid
  caption: xy density maps of four ASPH models, W3 (top) and W1 (bottom), AV limiters, gamma=1.01. (L262)

fig16:
  family: xy_map
  quantity: rho
  cases:
  - erf-const-av-g1.01-inviscid
  - erf-const-av-refine-g1.01-inviscid
  - erf-const-eos_damping-refine-g1.01-inviscid
  - erf-const-eos_damping-refine-xsph-g1.01-inviscid
  caption: xy density maps, 16 colours, four Werf inviscid models at gamma=1.01. (L271)

fig17:
  family: histograms
  quantity:
  - nn
  cases:
  - erf-const-av-g1.01-inviscid
  - erf-const-av-refine-g1.01-inviscid
  - erf-const-eos_damping-refine-g1.01-inviscid
  - erf-const-eos_damping-refine-xsph-g1.01-inviscid
  caption: Neighbour-count (within 4h) distributions n_p(N_n) for the four Werf models of Fig. 16. (L280)

fig18:
  family: rz_map
  quantity: rho
  cases:
  - cubic-const-av-g1.01-inviscid
  - cubic-asph-av-g1.01-inviscid
  - wendland_c2-const-av-g1.01-inviscid
  - wendland_c2-asph-av-g1.01-inviscid
  - erf-const-av-refine-g1.01-inviscid
  - erf-const-eos_damping-refine-g1.01-inviscid
  caption: (r_xy, z) plots of the Fig. 11 models and of the Fig. 16 Werf models with refinements (A.37, A.39). (L289)

fig19:
  family: xy_map
  quantity: v
  cases:
  - erf-const-av-g1.01-inviscid
  - erf-const-av-refine-g1.01-inviscid
  - erf-const-eos_damping-refine-g1.01-inviscid
  - erf-const-eos_damping-refine-xsph-g1.01-inviscid
  caption: xy total-velocity maps of the four Werf models of Fig. 16. (L300)

fig20:
  family: xy_map
  quantity: eps
  cases:
  - erf-const-av-g1.01-inviscid
  - erf-const-av-refine-g1.01-inviscid
  - erf-const-eos_damping-refine-g1.01-inviscid
  - erf-const-eos_damping-refine-xsph-g1.01-inviscid
  caption: xy specific-thermal-energy maps of the four Werf models of Fig. 16. (L309)

fig21:
  family: profiles
  quantity: rho
  cases:
  - cubic-const-av-g1.01-inviscid
  - wendland_c2-const-av-g1.01-inviscid
  - cubic-asph-av-g1.01-inviscid
  - wendland_c2-asph-av-g1.01-inviscid
  caption: Radial and vertical distributions of rho*1e14 for the models of Fig. 11 (gamma=1.01). (L316)

fig22:
  family: profiles
  quantity: rho
  cases:
  - erf-const-av-g1.01-inviscid
  - erf-const-av-refine-g1.01-inviscid
  - erf-const-eos_damping-refine-g1.01-inviscid
  caption: Radial and vertical rho*1e14 distributions for the most significant Werf models of Fig. 16. (L319)

fig23:
  family: profiles
  quantity: eps
  cases:
  - cubic-const-av-g1.01-inviscid
  - wendland_c2-const-av-g1.01-inviscid
  - cubic-asph-av-g1.01-inviscid
  - wendland_c2-asph-av-g1.01-inviscid
  caption: Radial and vertical eps distributions for the models of Fig. 14; red S r^-3/2 curves, S=0.1,0.2,0.3.
    (L324)

fig24:
  family: profiles
  quantity: eps
  cases:
  - erf-const-av-g1.01-inviscid
  - erf-const-av-refine-g1.01-inviscid
  - erf-const-eos_damping-refine-g1.01-inviscid
  caption: Radial and vertical eps distributions for the most significant models of Fig. 20; red S r^-3/2 curves,
    S=0.1,0.2,0.3. (L327)

fig25:
  family: profiles
  quantity: v
  cases:
  - cubic-const-av-g1.01-inviscid
  - wendland_c2-const-av-g1.01-inviscid
  - cubic-asph-av-g1.01-inviscid
  - wendland_c2-asph-av-g1.01-inviscid
  caption: Radial and vertical total-velocity distributions for the models of Fig. 13; red Keplerian profile. (L330)

fig26:
  family: profiles
  quantity: v
  cases:
  - erf-const-av-g1.01-inviscid
  - erf-const-av-refine-g1.01-inviscid
  - erf-const-eos_damping-refine-g1.01-inviscid
  caption: Radial and vertical total-velocity distributions for the most significant models of Fig. 19; red Keplerian
    profile. (L333)

fig27:
  family: xy_map
  quantity: rho
  cases:
  - erf-const-eos_damping-refine-g1.667-ns1e-05
  - erf-const-eos_damping-refine-g1.667-ns2e-05
  - erf-const-eos_damping-refine-g1.1-ns2e-05
  - erf-const-eos_damping-refine-g1.01-ns2e-05
  caption: xy density maps, 16 colours, viscous Werf discs (refine + B.41 + Navier-Stokes D.13), three gammas. (L352)

fig28:
  family: rz_map
  quantity: rho
  cases:
  - erf-const-eos_damping-refine-g1.667-ns1e-05
  - erf-const-eos_damping-refine-g1.667-ns2e-05
  - erf-const-eos_damping-refine-g1.1-ns2e-05
  - erf-const-eos_damping-refine-g1.01-ns2e-05
  caption: (r_xy, z) plots of the four viscous models of Fig. 27. (L363)

fig29:
  family: xy_map
  quantity: v
  cases:
  - erf-const-eos_damping-refine-g1.667-ns1e-05
  - erf-const-eos_damping-refine-g1.667-ns2e-05
  - erf-const-eos_damping-refine-g1.1-ns2e-05
  - erf-const-eos_damping-refine-g1.01-ns2e-05
  caption: xy total-velocity maps of the viscous models of Fig. 27. (L370)

fig30:
  family: xy_map
  quantity: eps
  cases:
  - erf-const-eos_damping-refine-g1.667-ns1e-05
  - erf-const-eos_damping-refine-g1.667-ns2e-05
  - erf-const-eos_damping-refine-g1.1-ns2e-05
  - erf-const-eos_damping-refine-g1.01-ns2e-05
  caption: xy specific-thermal-energy maps of the viscous models of Fig. 27. (L377)

fig31:
  family: profiles
  quantity: rho
  cases:
  - erf-const-eos_damping-refine-g1.667-ns2e-05
  - erf-const-eos_damping-refine-g1.1-ns2e-05
  - erf-const-eos_damping-refine-g1.01-ns2e-05
  caption: Radial and vertical rho*1e14 distributions for the most significant viscous models of Fig. 27. (L394)

fig32:
  family: profiles
  quantity: eps
  cases:
  - erf-const-eos_damping-refine-g1.667-ns2e-05
  - erf-const-eos_damping-refine-g1.1-ns2e-05
  - erf-const-eos_damping-refine-g1.01-ns2e-05
  caption: Radial and vertical eps distributions for the most significant viscous models of Fig. 30; S r^-3/2 curves.
    (L397)

fig33:
  family: profiles
  quantity: v
  cases:
  - erf-const-eos_damping-refine-g1.667-ns2e-05
  - erf-const-eos_damping-refine-g1.1-ns2e-05
  - erf-const-eos_damping-refine-g1.01-ns2e-05
  caption: Radial and vertical total-velocity distributions for the most significant viscous models of Fig. 29;
    Keplerian profile. (L402)

fig34:
  family: rates
  cases:
  - cubic-const-av-g1.1-inviscid
  - wendland_c2-const-av-g1.1-inviscid
  - erf-const-av-refine-g1.1-inviscid
  - erf-const-eos_damping-refine-g1.1-inviscid
  caption: Mass-transfer, accretion and outer-edge outflow rates vs time (particles/time) for the most significant
    inviscid gamma=1.1 models. (L447)

fig35:
  family: rates
  cases:
  - cubic-const-av-g1.01-inviscid
  - wendland_c2-const-av-g1.01-inviscid
  - cubic-asph-av-g1.01-inviscid
  - wendland_c2-asph-av-g1.01-inviscid
  - erf-const-av-g1.01-inviscid
  - erf-const-av-refine-g1.01-inviscid
  - erf-const-eos_damping-refine-g1.01-inviscid
  caption: Mass-transfer, accretion and outflow rates vs time for the most significant inviscid gamma=1.01 models.
    (L454)

fig36:
  family: rates
  cases:
  - erf-const-eos_damping-refine-g1.667-ns2e-05
  - erf-const-eos_damping-refine-g1.1-ns2e-05
  - erf-const-eos_damping-refine-g1.01-ns2e-05
  caption: Mass-transfer, accretion and outflow rates vs time for the viscous models, gamma=5/3, 1.1, 1.01. (L457)

fig37:
  family: emission_line
  cases:
  - cubic-const-av-g1.1-inviscid
  - wendland_c2-const-av-g1.1-inviscid
  - erf-const-av-refine-g1.1-inviscid
  - erf-const-eos_damping-refine-g1.1-inviscid
  caption: Optically thin theoretical emission lines, 4 viewing directions, normalised to -z peak at dlambda=0,
    gamma=1.1 inviscid models of Fig. 34. (L470)

fig38:
  family: emission_line
  cases:
  - cubic-const-av-g1.01-inviscid
  - wendland_c2-const-av-g1.01-inviscid
  - cubic-asph-av-g1.01-inviscid
  - wendland_c2-asph-av-g1.01-inviscid
  - erf-const-av-g1.01-inviscid
  - erf-const-av-refine-g1.01-inviscid
  - erf-const-eos_damping-refine-g1.01-inviscid
  caption: Optically thin emission lines, 4 directions, normalised to -z peak, for the gamma=1.01 inviscid models
    of Fig. 35. (L473)

fig39:
  family: emission_line
  cases:
  - erf-const-eos_damping-refine-g1.667-ns2e-05
  - erf-const-eos_damping-refine-g1.1-ns2e-05
  - erf-const-eos_damping-refine-g1.01-ns2e-05
  caption: Optically thin emission lines, 4 directions, normalised to -z peak, for the viscous models of Fig. 36.
    (L478)
