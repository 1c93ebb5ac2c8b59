# The L1 stream's calibration (experiments/calibration.yaml, lmcb.study.calibration): every reading
# runs its cases; the table puts them beside the paper's numbers. Recorded runs
# (results-of-record/calibration/<reading>/<case>) are restored instead of run (from_record).
#
#   snakemake calibration --cores 2                          results/calibration/calibration.md
#   snakemake calibration --cores 2 --config from_record=false
#   snakemake calibration --cores 2 --config calibration=experiments/calibration_eos_damping.yaml
#                                      another study: results/calibration_eos_damping/ (its file's name)


rule calibration_run:
    output:
        record=f"{CALIB_OUT}/{{reading}}/{{case}}/record.json",
    params:
        scene=calibration_scene,
        dir=lambda w: f"{CALIB_OUT}/{w.reading}/{w.case}",
    log:
        f"{CALIB_OUT}/{{reading}}/{{case}}/run.log",
    conda:
        ENV
    threads: calibration_resource("threads")
    resources:
        mem_mb=calibration_resource("mem_mb"),
        runtime=calibration_resource("runtime"),
    shell:
        "lmcb run-job --scene-yaml {params.scene:q} --out {params.dir:q} --log {log:q} --threads {threads}"
        f" --parked {CALIB_NAME}/{{wildcards.reading}}/{{wildcards.case}}"


rule calibration_reduce:
    localrule: True
    input:
        f"{CALIB_OUT}/{{reading}}/{{case}}/record.json",
    output:
        f"{CALIB_OUT}/{{reading}}/{{case}}/profiles.nc",
    params:
        dir=lambda w: f"{CALIB_OUT}/{w.reading}/{w.case}",
    log:
        f"{CALIB_OUT}/{{reading}}/{{case}}/reduce.log",
    conda:
        ENV
    shell:
        "lmcb reduce {params.dir:q} --out {output:q} > {log:q} 2>&1"


rule calibration_restore:
    localrule: True
    input:
        lambda w: [f"{RECORD}/{CALIB_NAME}/{w.run}/{f}" for f in record_mod.FILES],
    output:
        record=f"{CALIB_OUT}/{{run}}/record.json",
        profiles=f"{CALIB_OUT}/{{run}}/profiles.nc",
        rates=f"{CALIB_OUT}/{{run}}/rates.csv",
    wildcard_constraints:
        run=one_of(CALIB_RECORDED),
    params:
        root=RECORD,
        out=lambda w: f"{CALIB_OUT}/{w.run}",
    log:
        f"{CALIB_OUT}/{{run}}/restore.log",
    conda:
        ENV
    shell:
        f"lmcb record restore {CALIB_NAME}/{{wildcards.run}} --root {{params.root:q}} --out {{params.out:q}} > {{log:q}} 2>&1"


ruleorder: calibration_restore > calibration_run
ruleorder: calibration_restore > calibration_reduce


rule calibration:
    localrule: True
    input:
        spec=config["calibration"],
        datasets=[f"{CALIB_OUT}/{run}/profiles.nc" for run in CALIB_RUNS],
    output:
        md=f"{CALIB_OUT}/calibration.md",
        csv=f"{CALIB_OUT}/calibration.csv",
        html=report(f"{CALIB_OUT}/calibration.html", caption=f"{CAPTIONS}/calibration.rst", category="Calibration",
                    labels={"table": "stream calibration"}),
        summary=f"{CALIB_OUT}/calibration_summary.md",
        summary_html=report(f"{CALIB_OUT}/calibration_summary.html", caption=f"{CAPTIONS}/calibration.rst",
                            category="Calibration", labels={"table": "calibration summary"}),
        runs=f"{CALIB_OUT}/calibration_runs.md",
    params:
        datasets=" ".join(f"--dataset {run}={CALIB_OUT}/{run}/profiles.nc" for run in CALIB_RUNS),
        out=output_dir("csv"),
    log:
        f"{CALIB_OUT}/calibration.log",
    conda:
        ENV
    shell:
        "lmcb calibration table --calibration {input.spec:q} {params.datasets} --out {params.out:q} > {log:q} 2>&1"
