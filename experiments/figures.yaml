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
  expect: 'Constant-h SPH discs (left) are bound in the primary''s potential well; the ASPH 40-neighbour models (right) form no bound disc and show "an intense stream crushing". (L119, L154)'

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
  expect: 'Bottom: n_p(N_n) shows Eq. (C.5) is statistically effective; secondary peaks hold only "a few hundreds" of particles (high N_n from the h=0.1 cap); not bimodal. (L143)'

fig03:
  family: xy_map
  quantity: rho
  cases:
  - erf-const-av-refine-g1.1-inviscid
  - erf-const-eos_damping-refine-g1.1-inviscid
  caption: xy density maps, 16 colours, Werf inviscid discs, gamma=1.1. (L134)
  expect: 'Left (AV): disc much like the constant-h ones of Fig. 1, "weak but clear evidence of spiral pattern"; right (EoS damping B.41): smaller disc, no spirals, residual toroidal ring. (L162, L173, L175)'

fig04:
  family: histograms
  quantity:
  - nn
  cases:
  - erf-const-av-refine-g1.1-inviscid
  - erf-const-eos_damping-refine-g1.1-inviscid
  caption: Neighbour-count (within 4h) distributions n_p(N_n) for the two Werf models of Fig. 3. (L141)
  expect: 'Neighbour counts within 4h are statistically satisfactory; only "hundreds of particles" (the outflowing diluted halo) have few neighbours. (L158-160)'

fig05:
  family: rz_map
  quantity: rho
  cases:
  - cubic-const-av-g1.1-inviscid
  - wendland_c2-const-av-g1.1-inviscid
  - erf-const-av-refine-g1.1-inviscid
  - erf-const-eos_damping-refine-g1.1-inviscid
  caption: (r_xy, z) plots for the most significant models of Figs. 1 and 3. (L152)
  expect: 'Similar angular thickness; W3/W1 show a low-density surface envelope and outer-edge outflow, Werf+AV (3rd) almost none, Werf+B.41 (bottom) a strong outer-edge outflow. (L177, L182)'

fig06:
  family: xy_map
  quantity: v
  cases:
  - erf-const-av-refine-g1.1-inviscid
  - erf-const-eos_damping-refine-g1.1-inviscid
  caption: xy maps of total velocity v for the Werf models of Fig. 3. (L171)
  expect: 'Both Werf models show an "undoubted radial gradient of speed", the kinematics being controlled by gravity. (L184)'

fig07:
  family: xy_map
  quantity: eps
  cases:
  - erf-const-av-refine-g1.1-inviscid
  - erf-const-eos_damping-refine-g1.1-inviscid
  caption: xy maps of specific thermal energy eps for the Werf models of Fig. 3. (L180)
  expect: 'A radial eps gradient in both models, overlaid by "a hot component" especially in the right (EoS damping B.41) model. (L184)'

fig08:
  family: profiles
  quantity: rho
  cases:
  - cubic-const-av-g1.1-inviscid
  - wendland_c2-const-av-g1.1-inviscid
  - erf-const-av-refine-g1.1-inviscid
  - erf-const-eos_damping-refine-g1.1-inviscid
  caption: Radial and vertical distributions of rho*1e14 for the most significant models of Figs. 1 and 3. (L189)
  expect: 'W3/W1: rather flat radial rho; Werf: a rho peak from a residual torus and thinner discs (less high-|z| gas); Werf+B.41: torus peak stays put, extended outflowing halo. (L195, L203-205)'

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
  expect: 'W3 and W1 eps "strictly comparable"; eps follows S r^-3/2 with S~0.1-0.2 where a cold component exists (Werf models), S~0.2 without it. (L207)'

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
  expect: 'Radial v agrees with Keplerian except subkeplerian surface gas; Werf+AV deviates least, Werf+B.41 shows large deviations and scattered particles. (L209, L214)'

fig11:
  family: xy_map
  quantity: rho
  cases:
  - cubic-const-av-g1.01-inviscid
  - cubic-asph-av-g1.01-inviscid
  - wendland_c2-const-av-g1.01-inviscid
  - wendland_c2-asph-av-g1.01-inviscid
  caption: xy density maps, SPH (left) and ASPH (right), W3 (top) and W1 (bottom), gamma=1.01. (L212)
  expect: 'Both constant-h discs are radially larger than the ASPH ones; ASPH discs show better-developed spirals, and ASPH W1 (bottom-right) a scattered halo. (L233, L242, L249)'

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
  expect: 'Top: a large population of particles with h > 1e-2, h statistically largest for the W1 ASPH model; bottom: N_n shows Eq. (C.5) is statistically effective. (L229, L233, L249)'

fig13:
  family: xy_map
  quantity: v
  cases:
  - cubic-const-av-g1.01-inviscid
  - cubic-asph-av-g1.01-inviscid
  - wendland_c2-const-av-g1.01-inviscid
  - wendland_c2-asph-av-g1.01-inviscid
  caption: xy total-velocity maps of the models of Fig. 11. (L238)
  expect: 'The four v maps "show no significant differences". (L251)'

fig14:
  family: xy_map
  quantity: eps
  cases:
  - cubic-const-av-g1.01-inviscid
  - cubic-asph-av-g1.01-inviscid
  - wendland_c2-const-av-g1.01-inviscid
  - wendland_c2-asph-av-g1.01-inviscid
  caption: xy specific-thermal-energy maps of the models of Fig. 11. (L245)
  expect: 'eps maps are regular in all four models, but the two bottom (W1) panels show larger eps than the W3 ones. (L251)'

fig15:
  family: xy_map
  quantity: rho
  cases:
  - cubic-asph-av_balsara-g1.01-inviscid
  - cubic-asph-av_mm-g1.01-inviscid
  - wendland_c2-asph-av_balsara-g1.01-inviscid
  - wendland_c2-asph-av_mm-g1.01-inviscid
  caption: xy density maps of four ASPH models, W3 (top) and W1 (bottom), AV limiters, gamma=1.01. (L262)
  expect: 'AV limiters (B.5-B.6 left, B.7-B.9 right) give no significant differences from the ASPH discs of Fig. 11 (right), in structure or particle number. (L257)'

fig16:
  family: xy_map
  quantity: rho
  cases:
  - erf-const-av-g1.01-inviscid
  - erf-const-av-refine-g1.01-inviscid
  - erf-const-eos_damping-refine-g1.01-inviscid
  - erf-const-eos_damping-refine-xsph-g1.01-inviscid
  caption: xy density maps, 16 colours, four Werf inviscid models at gamma=1.01. (L271)
  expect: 'Left (AV): regular, symmetric discs with more particles and weak spirals at t~150; right (B.41, XSPH alike): a torus with no outward stretching and a tenuous envelope. (L259, L264)'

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
  expect: 'All four Werf models integrate over "hundreds–thousands of companions" within 4h; only a small population (outflow/stream particles) has few neighbours. (L266)'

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
  expect: 'Werf discs are the thinnest; W3/W1 discs, ASPH especially, are "even too thick"; the B.41 disc shows slow radial transport. (L268-273)'

fig19:
  family: xy_map
  quantity: v
  cases:
  - erf-const-av-g1.01-inviscid
  - erf-const-av-refine-g1.01-inviscid
  - erf-const-eos_damping-refine-g1.01-inviscid
  - erf-const-eos_damping-refine-xsph-g1.01-inviscid
  caption: xy total-velocity maps of the four Werf models of Fig. 16. (L300)
  expect: 'A "common radial gradient of speed unites all four models". (L275)'

fig20:
  family: xy_map
  quantity: eps
  cases:
  - erf-const-av-g1.01-inviscid
  - erf-const-av-refine-g1.01-inviscid
  - erf-const-eos_damping-refine-g1.01-inviscid
  - erf-const-eos_damping-refine-xsph-g1.01-inviscid
  caption: xy specific-thermal-energy maps of the four Werf models of Fig. 16. (L309)
  expect: 'Radial eps gradient plus an envelope of particles hotter than the disc at the same r_xy, especially in the two right (B.41) models. (L277-282)'

fig21:
  family: profiles
  quantity: rho
  cases:
  - cubic-const-av-g1.01-inviscid
  - wendland_c2-const-av-g1.01-inviscid
  - cubic-asph-av-g1.01-inviscid
  - wendland_c2-asph-av-g1.01-inviscid
  caption: Radial and vertical distributions of rho*1e14 for the models of Fig. 11 (gamma=1.01). (L316)
  expect: 'ASPH (bottom) reach lower minimum and statistically higher rho than constant-h, with spiral ridges; W1 rho peaks flatter toward small r_xy than W3. (L284-293)'

fig22:
  family: profiles
  quantity: rho
  cases:
  - erf-const-av-g1.01-inviscid
  - erf-const-av-refine-g1.01-inviscid
  - erf-const-eos_damping-refine-g1.01-inviscid
  caption: Radial and vertical rho*1e14 distributions for the most significant Werf models of Fig. 16. (L319)
  expect: 'Refinement changes rho (middle vs top); the B.41 disc (bottom) is "smaller, thinner, and characterized by a massive steady torus in the bulk" with a lower-rho envelope. (L295-304)'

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
  expect: 'From r_xy~0.1 inwards the W1 models show greater heating than the W3 ones (constant-h and ASPH alike); S r^-3/2 no longer strictly fitted. (L311)'

fig24:
  family: profiles
  quantity: eps
  cases:
  - erf-const-av-g1.01-inviscid
  - erf-const-av-refine-g1.01-inviscid
  - erf-const-eos_damping-refine-g1.01-inviscid
  caption: Radial and vertical eps distributions for the most significant models of Fig. 20; red S r^-3/2 curves,
    S=0.1,0.2,0.3. (L327)
  expect: 'Refined Werf (middle) shows surface heating, "two symmetrical bumps" in vertical eps, also at bottom (B.41); S~0.1-0.2 fits "for statistical purposes only". (L313, L335)'

fig25:
  family: profiles
  quantity: v
  cases:
  - cubic-const-av-g1.01-inviscid
  - wendland_c2-const-av-g1.01-inviscid
  - cubic-asph-av-g1.01-inviscid
  - wendland_c2-asph-av-g1.01-inviscid
  caption: Radial and vertical total-velocity distributions for the models of Fig. 13; red Keplerian profile. (L330)
  expect: 'v is Keplerian only for r_xy <= 0.1-0.2 and subkeplerian beyond ~0.2; vertical profiles show low-velocity gas near the disc surfaces (large |z|). (L306)'

fig26:
  family: profiles
  quantity: v
  cases:
  - erf-const-av-g1.01-inviscid
  - erf-const-av-refine-g1.01-inviscid
  - erf-const-eos_damping-refine-g1.01-inviscid
  caption: Radial and vertical total-velocity distributions for the most significant models of Fig. 19; red Keplerian
    profile. (L333)
  expect: 'As Fig. 25: Keplerian v only for r_xy <= 0.1-0.2, subkeplerian farther out; the refinements leave v unaffected (they change only rho, eps). (L302, L306)'

fig27:
  family: xy_map
  quantity: rho
  cases:
  - erf-const-eos_damping-refine-g1.667-ns1e-05
  - erf-const-eos_damping-refine-g1.667-ns2e-05
  - erf-const-eos_damping-refine-g1.1-ns2e-05
  - erf-const-eos_damping-refine-g1.01-ns2e-05
  caption: xy density maps, 16 colours, viscous Werf discs (refine + B.41 + Navier-Stokes D.13), three gammas. (L352)
  expect: 'gamma=5/3: no populated disc at M=1e-5, a bound near-uniform disc at M=2e-5; gamma=1.1: turbulent, random rho peaks; gamma=1.01: rho shells with stretched clumps. (L356, L367-374)'

fig28:
  family: rz_map
  quantity: rho
  cases:
  - erf-const-eos_damping-refine-g1.667-ns1e-05
  - erf-const-eos_damping-refine-g1.667-ns2e-05
  - erf-const-eos_damping-refine-g1.1-ns2e-05
  - erf-const-eos_damping-refine-g1.01-ns2e-05
  caption: (r_xy, z) plots of the four viscous models of Fig. 27. (L363)
  expect: 'The three M=2e-5 discs have comparable radial extent; the gamma=5/3 disc (2nd panel) is "almost double" in angular thickness vs gamma=1.1 and 1.01. (L383-385)'

fig29:
  family: xy_map
  quantity: v
  cases:
  - erf-const-eos_damping-refine-g1.667-ns1e-05
  - erf-const-eos_damping-refine-g1.667-ns2e-05
  - erf-const-eos_damping-refine-g1.1-ns2e-05
  - erf-const-eos_damping-refine-g1.01-ns2e-05
  caption: xy total-velocity maps of the viscous models of Fig. 27. (L370)
  expect: 'v maps "statistically comparable to each other" (same v_min, v_max) and comparable with the inviscid models. (L387)'

fig30:
  family: xy_map
  quantity: eps
  cases:
  - erf-const-eos_damping-refine-g1.667-ns1e-05
  - erf-const-eos_damping-refine-g1.667-ns2e-05
  - erf-const-eos_damping-refine-g1.1-ns2e-05
  - erf-const-eos_damping-refine-g1.01-ns2e-05
  caption: xy specific-thermal-energy maps of the viscous models of Fig. 27. (L377)
  expect: 'A radial eps gradient is visible, especially for the lower gamma values, overlaid by a second component with relevant eps values. (L387)'

fig31:
  family: profiles
  quantity: rho
  cases:
  - erf-const-eos_damping-refine-g1.667-ns2e-05
  - erf-const-eos_damping-refine-g1.1-ns2e-05
  - erf-const-eos_damping-refine-g1.01-ns2e-05
  caption: Radial and vertical rho*1e14 distributions for the most significant viscous models of Fig. 27. (L394)
  expect: 'gamma=5/3 (top): flat, low rho with clump peaks at r_xy~0.18-0.3; gamma=1.1: narrow rho peaks; gamma=1.01: inward-pulled torus; all mirror-symmetric in z. (L391-404)'

fig32:
  family: profiles
  quantity: eps
  cases:
  - erf-const-eos_damping-refine-g1.667-ns2e-05
  - erf-const-eos_damping-refine-g1.1-ns2e-05
  - erf-const-eos_damping-refine-g1.01-ns2e-05
  caption: Radial and vertical eps distributions for the most significant viscous models of Fig. 30; S r^-3/2 curves.
    (L397)
  expect: 'eps fits S~0.3 for gamma=5/3 and S~0.2 for gamma=1.1, 1.01; vertical profiles show two mirror-symmetric bumps, closer together the lower gamma. (L406)'

fig33:
  family: profiles
  quantity: v
  cases:
  - erf-const-eos_damping-refine-g1.667-ns2e-05
  - erf-const-eos_damping-refine-g1.1-ns2e-05
  - erf-const-eos_damping-refine-g1.01-ns2e-05
  caption: Radial and vertical total-velocity distributions for the most significant viscous models of Fig. 29;
    Keplerian profile. (L402)
  expect: 'v fits the Keplerian profile from r_xy~0.05 inwards; fluctuations are larger the lower the compressibility (gamma=5/3). (L406)'

fig34:
  family: rates
  cases:
  - cubic-const-av-g1.1-inviscid
  - wendland_c2-const-av-g1.1-inviscid
  - erf-const-av-refine-g1.1-inviscid
  - erf-const-eos_damping-refine-g1.1-inviscid
  caption: Mass-transfer, accretion and outer-edge outflow rates vs time (particles/time) for the most significant
    inviscid gamma=1.1 models. (L447)
  expect: 'Mass-transfer rate highest, outflow lowest; accretion higher than at gamma=1.01 (Fig. 35) and raised for W3/W1 by their pressure-force excess vs Werf. (L447, L451-459)'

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
  expect: 'Mass-transfer highest, outflow lowest; accretion lower than at gamma=1.1, raised for W3/W1 "especially in adaptive conditions"; Werf runs not yet steady. (L451-459)'

fig36:
  family: rates
  cases:
  - erf-const-eos_damping-refine-g1.667-ns2e-05
  - erf-const-eos_damping-refine-g1.1-ns2e-05
  - erf-const-eos_damping-refine-g1.01-ns2e-05
  caption: Mass-transfer, accretion and outflow rates vs time for the viscous models, gamma=5/3, 1.1, 1.01. (L457)
  expect: 'Viscosity barely changes the mass-transfer rate; the lower gamma, the faster the inner-edge radial transport, viscous-inviscid gap largest at gamma=1.01. (L484)'

fig37:
  family: emission_line
  cases:
  - cubic-const-av-g1.1-inviscid
  - wendland_c2-const-av-g1.1-inviscid
  - erf-const-av-refine-g1.1-inviscid
  - erf-const-eos_damping-refine-g1.1-inviscid
  caption: Optically thin theoretical emission lines, 4 viewing directions, normalised to -z peak at dlambda=0,
    gamma=1.1 inviscid models of Fig. 34. (L470)
  expect: 'Double-horn profiles in all panels except the bottom (Werf+B.41) one, whose edge-on lines flatten because of the toroidal ring. (L488)'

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
  expect: 'Double-horn profiles; a similar but less pronounced edge-on flattening in the bottom (Werf+B.41) panel. (L488)'

fig39:
  family: emission_line
  cases:
  - erf-const-eos_damping-refine-g1.667-ns2e-05
  - erf-const-eos_damping-refine-g1.1-ns2e-05
  - erf-const-eos_damping-refine-g1.01-ns2e-05
  caption: Optically thin emission lines, 4 directions, normalised to -z peak, for the viscous models of Fig. 36.
    (L478)
  expect: 'The gamma=5/3 viscous disc (top) shows no double horn edge-on but "a one-peak emission line profile"; the other panels show double horns. (L488)'
