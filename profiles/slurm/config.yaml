# Snakemake workflow profile for a SLURM cluster through the official executor plugin
# (snakemake-executor-plugin-slurm, the `slurm` extra; `make venv` installs it). One run is one job:
#
#   snakemake reproduce-all --workflow-profile profiles/slurm --config profile=paper
#
# Each run asks for what its profile and case family need (workflow/resources.yaml, printed by
# `lmcb job-resources CASE_ID --profile P`): a smoke case 1 CPU, 1.5 GB and 5-15 min; a quick case
# 1 CPU, 2 GB and 10 min-8 h; a paper case 4 CPUs, 4 GB and 3-48 h. The analysis rules (reduce,
# ingest, figures, tables, reports, claims) take seconds to minutes and run on the submit node.
#
# Account and partition are yours, not the project's: none is set here, so sbatch takes the
# cluster's defaults, or SBATCH_ACCOUNT / SBATCH_PARTITION from the environment, or add them to a
# profile of your own (~/.config/snakemake/<name>/config.yaml, `--profile <name>`, which this
# workflow profile completes) or to the command line:
#   --default-resources slurm_account=ACCOUNT slurm_partition=PARTITION
#
# A time limit: SLURM sends SIGTERM, `lmcb run` writes a checkpoint and stops (exit 3), the job
# fails, and Snakemake submits the next attempt (retries), which resumes from the checkpoint
# (--resume-if-same): a paper-profile Werf case of several days runs as legs of at most 48 h.
executor: slurm
jobs: 50
latency-wait: 60
retries: 4
default-resources:
  runtime: 30              # minutes: the cluster rules without resources of their own
  mem_mb: 2000
# Everything except the runs is cheap: keep it on the submit node.
local-cores: 2
