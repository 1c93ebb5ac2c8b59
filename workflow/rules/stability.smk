# The stability suite of hard cases (experiments/stability.yaml; lmcb/study/stability.py): each case
# run fresh, judged (finite, rho > 0, eps > 0, energy bound, its own check) and tabulated. An
# UNSTABLE row is a result (--failure-ok): it shows in the table instead of stopping the workflow.


rule stability:
    localrule: True
    # the longest single job of a smoke reproduction (~2 min, one process): started first on one core, it
    # overlaps the case runs
    priority: 50
    input:
        suite="experiments/stability.yaml",
    output:
        md=f"{STABILITY_OUT}/stability.md",
        csv=f"{STABILITY_OUT}/stability.csv",
        html=report(f"{STABILITY_OUT}/stability.html", caption=f"{CAPTIONS}/stability.rst", category="Tables",
                    labels={"table": "stability suite"}),
    params:
        out=output_dir("csv"),
    log:
        f"{STABILITY_OUT}/logs/stability.log",
    conda:
        ENV
    shell:
        "lmcb stability run --suite {input.suite:q} --out {params.out:q} --failure-ok > {log:q} 2>&1"
