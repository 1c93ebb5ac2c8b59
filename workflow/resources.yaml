# Job resources of one SPH run (rules run_case and calibration_run; lmcb.study.jobs.job_resources):
# the profile's base, for a compact-kernel inviscid case such as cubic-const-av-g1.1-inviscid, times
# the factor of the case's family (the first that matches), capped at the profile's max_runtime
# (else the global one). `lmcb job-resources CASE_ID --profile P` prints what one case asks for.
#
# Where the numbers come from (README, measured on this project's 2-core machine):
# - paper: the W3 case runs to t = 100 in 22-24 min with two threads alone, 1 h 15 min on a slow day;
#   the Werf `av` cases take 3-25x that, the viscous Werf damped-EoS cases 45-80x (the quick profile's
#   benchmark.tsv ratios, which the paper run follows): days on 2 cores, a cluster's job. A family whose
#   time exceeds max_runtime runs in legs: a SLURM time limit sends SIGTERM, `lmcb run` writes a
#   checkpoint, and Snakemake's next attempt (profiles/slurm: retries) resumes it (--resume-if-same).
# - quick (2x h and delta, t = 20, one thread, two cases at once): 6-15 min per compact-kernel case
#   (W1 constant h and ASPH at gamma = 1.1, W3 constant h at 1.01), up to an hour for W3 ASPH and
#   W3 constant h when they shared the cores with the test suite (results-of-record/quick: wall_s);
#   a job past its limit is resumed from its checkpoint by the next attempt.
# - smoke: seconds per case, plus numba's compilation on a cold cache (~15 s).
# Memory: a paper-profile run holds ~4e4 particles (resident ~1 GB with numba's compiler loaded).
# threads: numba threads of one run; the workflow's threads_per_case, when set, overrides it.
profiles:
  smoke: {threads: 1, mem_mb: 1500, runtime: 5}
  quick: {threads: 1, mem_mb: 2000, runtime: 15}
  paper: {threads: 4, mem_mb: 4000, runtime: 180}
max_runtime: 2880            # minutes (48 h), the longest job most clusters give; a longer run takes legs
profile_max_runtime:
  smoke: 15
  quick: 480
families:
  - name: werf-viscous       # the viscous Werf damped-EoS cases: 45-80x the W3 case
    when: {kernel: [erf], viscous: true}
    runtime: 80
  - name: werf               # Werf (erf) inviscid: 3-25x
    when: {kernel: [erf]}
    runtime: 25
  - name: compact            # cubic, Wendland C2, Fulk-Quinn, Gaussian: the base
    when: {}
