# The stability suite of hard cases (experiments/stability.yaml; lmcb/study/stability.py): each case
# run fresh, judged (finite, rho > 0, eps > 0, energy bound, its own check) and tabulated. An
# UNSTABLE row is a result (--failure-ok): it shows in the table instead of stopping the workflow.

STABILITY_OUT = f"{RESULTS}/stability"


rule stability:
    localrule: True
    input:
        suite="experiments/stability.yaml",
    output:
        md=f"{STABILITY_OUT}/stability.md",
        csv=f"{STABILITY_OUT}/stability.csv",
    log:
        f"{STABILITY_OUT}/logs/stability.log",
    threads: 2
    shell:
        "lmcb stability run --suite {input.suite} --out {STABILITY_OUT} --failure-ok > {log} 2>&1"
