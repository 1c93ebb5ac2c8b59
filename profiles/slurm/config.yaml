# Snakemake profile for a SLURM cluster through the official executor plugin
# (snakemake-executor-plugin-slurm; `pip install -e '.[slurm]'`). One case is one job.
#
#   snakemake reproduce_all --workflow-profile profiles/slurm --config profile=paper
#
# Set your partition and account below (or with --default-resources on the command line).
# A paper-profile case runs for hours (README: measured times per case); the analysis rules
# (reduce, ingest, figures, tables, reports, claims) take seconds to minutes and run locally.
executor: slurm
jobs: 50
latency-wait: 60
retries: 1                 # a preempted run resumes from its checkpoint (lmcb run --resume-if-same)
default-resources:
  slurm_partition: "compute"
  slurm_account: ""
  runtime: 60              # minutes
  mem_mb: 2000
  cpus_per_task: 1
set-threads:
  run_case: 8              # numba threads of one SPH run
set-resources:
  run_case:
    cpus_per_task: 8
    mem_mb: 8000
    runtime: 2880          # 48 h: the slowest Werf viscous case at the paper's resolution
config:
  threads_per_case: 8
# Everything except the runs is cheap: keep it on the submit node.
local-cores: 2
