# The study's workflow (SPEC §10). Thin: rules live in workflow/rules/*.smk.
# Until the LMCB grid lands (issues 3-6) it regenerates the engine's verification products:
# Table A.1, the kernel profiles of Figs. A.40/A.41, and the Sod / Sedov verification runs.
#
#   snakemake reproduce_all --cores 2      everything
#   snakemake tableA1 | figA40 | figA41 | verification

include: "workflow/rules/kernels.smk"
include: "workflow/rules/verification.smk"


rule reproduce_all:
    input:
        rules.tableA1.input,
        rules.figA40.input,
        rules.figA41.input,
        rules.verification.input,
