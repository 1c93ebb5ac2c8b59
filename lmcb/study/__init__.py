"""The study layer: what is run, and how it is named.

    lmcb.study.grid            the model grid (experiments/grid.yaml): case selections, profiles, resolved scenes
    lmcb.study.verification    runs the verification scenes (Sod, Sedov) and writes their summary
    lmcb.study.stability       runs the stability suite of hard cases (experiments/stability.yaml)
    lmcb.study.accuracy_cost   the accuracy-cost study (experiments/accuracy_cost.yaml): jobs, runs, benchmark
    lmcb.study.jobs            the workflow's jobs: one run as a job (lmcb run-job), job resources (workflow/resources.yaml)

It runs the engine (``lmcb.engine``) and hands the results to ``lmcb.analysis`` to measure,
judge and tabulate; ``lmcb.cli`` is the only layer above it. Case ids are written and read by
``lmcb.caseid``, which every layer may use.
"""
