# Snakemake's default workflow profile (used when no --workflow-profile is given): a local run on
# every core of this machine, so that `snakemake reproduce-all` runs as typed. --cores N overrides it.
# A cluster: --workflow-profile profiles/slurm (which replaces this file).
cores: all
