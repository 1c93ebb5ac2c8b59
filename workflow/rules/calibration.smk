# The L1 stream's calibration (experiments/calibration.yaml, lmcb.study.calibration): every reading
# runs its cases; the table puts them beside the paper's numbers. Recorded runs
# (results-of-record/calibration/<reading>/<case>) are restored instead of run (from_record).
#
#   snakemake calibration --cores 2                          results/calibration/calibration.md
#   snakemake calibration --cores 2 --config from_record=false

from lmcb.study import calibration as calibration_mod

CALIBRATION = calibration_mod.load(config["calibration"])
CALIB_OUT = f"{RESULTS}/calibration"
CALIB_RUNS = [f"{r}/{c}" for r, c in calibration_mod.runs(CALIBRATION)]
CALIB_RECORDED = [n for n in record_mod.recorded(RECORD, "calibration") if n in CALIB_RUNS] \
    if from_record("calibration") else []


def calibration_scene(wildcards):
    """The run's resolved scene: a param, so editing a reading reruns its runs only."""
    return scene_mod.dump(calibration_mod.reading_scene(GRID, CALIBRATION, wildcards.reading, wildcards.case))


rule calibration_run:
    output:
        record=f"{CALIB_OUT}/{{reading}}/{{case}}/record.json",
    params:
        scene=calibration_scene,
        dir=lambda w: f"{CALIB_OUT}/{w.reading}/{w.case}",
    log:
        f"{CALIB_OUT}/{{reading}}/{{case}}/run.log",
    threads: config["threads_per_case"]
    resources:
        mem_mb=8000,
        runtime=48 * 60,
    run:
        run_scene_job(params.scene, params.dir, log[0], threads)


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
    shell:
        "lmcb reduce {params.dir} --out {output} > {log} 2>&1"


rule calibration_restore:
    localrule: True
    input:
        lambda w: [f"{RECORD}/calibration/{w.run}/{f}" for f in record_mod.FILES],
    output:
        record=f"{CALIB_OUT}/{{run}}/record.json",
        profiles=f"{CALIB_OUT}/{{run}}/profiles.nc",
        rates=f"{CALIB_OUT}/{{run}}/rates.csv",
    wildcard_constraints:
        run=one_of(CALIB_RECORDED),
    log:
        f"{CALIB_OUT}/{{run}}/restore.log",
    shell:
        "lmcb record restore calibration/{wildcards.run} --root {RECORD:q} --out {CALIB_OUT}/{wildcards.run} > {log} 2>&1"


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
        summary=f"{CALIB_OUT}/calibration_summary.md",
    params:
        datasets=" ".join(f"--dataset {run}={CALIB_OUT}/{run}/profiles.nc" for run in CALIB_RUNS),
    log:
        f"{CALIB_OUT}/calibration.log",
    shell:
        "lmcb calibration table --calibration {input.spec:q} {params.datasets} --out {CALIB_OUT} > {log} 2>&1"
