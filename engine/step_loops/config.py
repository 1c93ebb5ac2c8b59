"""Compile-time constants of one step variant: the header ``lmcb.engine.variants`` replaces."""

# Values of the DISSIPATION constant: the pair loops' dissipative forms (SPEC §4), each named by the
# dissipations that compile it (``lmcb.engine.physics.terms.Dissipation.pair_form``).
NONE = 0
AV = 1           # B.2-B.4
AV_SCALED = 2    # B.2-B.4 with mu_ij scaled by (f_i + f_j)/2 of a per-particle switch (Balsara's B.5)
AV_ALPHA = 3     # B.2-B.4 with alpha_ij = (alpha_i + alpha_j)/2, beta_ij = 2 alpha_ij (Morris-Monaghan B.7-B.9)
EOS_DAMPING = 4  # B.41-B.42: the damped EoS's excess pressure in compression
MONAGHAN97 = 5   # B.14-B.16

# Values of the PAIR_KERNEL constant: the symmetrisation of the kernel for variable h.
H_MEAN = 0       # C.6-C.7: W_ij = W(r_ij, (h_i + h_j)/2)
KERNEL_MEAN = 1  # C.8: W_ij = (W(r_ij, h_i) + W(r_ij, h_j))/2

# <variant-header>
from lmcb.engine.kernels import cubic_f as kernel_f, cubic_df as kernel_df  # noqa: E402,F401
DIM = 3
KERNEL_NORM = 0.3183098861837907
SELF_TERM = True
PERIODIC = False
CONSTANT_H = False
CONTINUITY = False
SHEPARD = False
DISSIPATION = AV
REFINE = False
REFINE_CONSERVATIVE = False
XSPH = False
XSPH_SHEPARD = False
VISCOSITY = False
CONDUCTION = False
CURL = True
COUNT_EFFECTS = False
PAIR_KERNEL = H_MEAN
GRAD_H = False
PAIR_STEP_LENGTH = False
EOS_APPROACH = 0.0
# </variant-header>

NEEDS_W = REFINE or XSPH
#: The kernels of both particles' own h are needed (C.8's average, or grad-h's W(r, h_i)).
OWN_H = PAIR_KERNEL == KERNEL_MEAN or GRAD_H
