# The study's workflow (SPEC §7-8, §10). Thin: the rules live in workflow/rules/*.smk, the helper
# functions in workflow/rules/common.smk, the configuration in workflow/config.yaml (checked against
# workflow/schemas/config.schema.yaml), the jobs' code in lmcb (lmcb.study.jobs and the CLI).
#
#   snakemake reproduce-all                                 everything, default profile (quick); also reproduce_all
#   snakemake reproduce-all --config profile=smoke
#   snakemake fig08 | rates_table | tableA1 | reports | claims | verification | stability | calibration
#   snakemake --forcerun run_case results/quick/<case_id>/record.json    one case alone
#   lmcb rerun <case_id>                                   one case and what depends on it
#   snakemake --report results/report.html                 the results as one HTML report (after a run)
#   snakemake reproduce-all --workflow-profile profiles/slurm --config profile=paper    on a SLURM cluster
#
# profiles/default/config.yaml (read by Snakemake when no other workflow profile is given) sets the
# local cores, so that the commands above need no --cores.

from snakemake.utils import min_version, validate

min_version("8.0")


configfile: "workflow/config.yaml"


validate(config, "workflow/schemas/config.schema.yaml")


report: "workflow/report/workflow.rst"


include: "workflow/rules/common.smk"
include: "workflow/rules/kernels.smk"
include: "workflow/rules/verification.smk"
include: "workflow/rules/cases.smk"
include: "workflow/rules/figures.smk"
include: "workflow/rules/tables.smk"
include: "workflow/rules/reports.smk"
include: "workflow/rules/claims.smk"
include: "workflow/rules/accuracy_cost.smk"
include: "workflow/rules/stability.smk"
include: "workflow/rules/calibration.smk"


rule reproduce_all:
    localrule: True
    input:
        rules.tableA1.input,
        rules.figA40.input,
        rules.figA41.input,
        rules.verification.input,
        rules.stability.output,
        rules.all_cases.input,
        rules.all_figures.input,
        rules.rates_table.output,
        rules.reports.input,
        rules.claims.output,
        f"{OUT}/profiles.nc",


# The name the study's users type: a rule name need not be a Python identifier when it is given
# with `name:` (it is then not reachable as rules.<name>, which nothing needs).
rule:
    name:
        "reproduce-all"
    localrule: True
    input:
        rules.reproduce_all.input,
