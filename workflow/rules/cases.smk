# One case: run (lmcb run on the resolved scene), reduce (profile dataset), ingest (results DB).


def resolved_scene(wildcards):
    """The case's resolved scene: a param, so editing the case reruns it (and only it)."""
    try:
        return GRID.scene_yaml(wildcards.case, wildcards.profile)
    except GridError as exc:
        raise ValueError(f"run_case: {exc}") from None


rule run_case:
    output:
        record=f"{RESULTS}/{{profile}}/{{case}}/record.json",
    params:
        scene=resolved_scene,
        dir=lambda w: case_dir(w.case, w.profile),
    log:
        f"{RESULTS}/{{profile}}/{{case}}/run.log",
    benchmark:
        f"{RESULTS}/{{profile}}/{{case}}/benchmark.tsv"
    threads: config["threads_per_case"]
    resources:
        mem_mb=4000,
        runtime=24 * 60,
    run:
        run_scene_job(params.scene, params.dir, log[0], threads)


# A recorded run (results-of-record/<profile>/<case>, lmcb.study.record) is restored, not run.
RECORDED_CASES = record_mod.recorded(RECORD, PROFILE) if from_record(PROFILE) else []


rule restore_case:
    localrule: True
    input:
        lambda w: [f"{RECORD}/{w.profile}/{w.case}/{f}" for f in record_mod.FILES],
    output:
        record=f"{RESULTS}/{{profile}}/{{case}}/record.json",
        profiles=f"{RESULTS}/{{profile}}/{{case}}/profiles.nc",
        rates=f"{RESULTS}/{{profile}}/{{case}}/rates.csv",
    wildcard_constraints:
        profile=one_of([PROFILE]),
        case=one_of(RECORDED_CASES),
    log:
        f"{RESULTS}/{{profile}}/{{case}}/restore.log",
    shell:
        "lmcb record restore {wildcards.profile}/{wildcards.case} --root {RECORD:q} "
        "--out {RESULTS}/{wildcards.profile}/{wildcards.case} > {log} 2>&1"


ruleorder: restore_case > run_case
ruleorder: restore_case > reduce_case


rule reduce_case:
    localrule: True
    input:
        record=f"{RESULTS}/{{profile}}/{{case}}/record.json",
    output:
        f"{RESULTS}/{{profile}}/{{case}}/profiles.nc",
    log:
        f"{RESULTS}/{{profile}}/{{case}}/reduce.log",
    shell:
        "lmcb reduce {RESULTS}/{wildcards.profile}/{wildcards.case} --profile {wildcards.profile} --out {output} > {log} 2>&1"


rule ingest_case:
    localrule: True
    input:
        record=f"{RESULTS}/{{profile}}/{{case}}/record.json",
        profiles=f"{RESULTS}/{{profile}}/{{case}}/profiles.nc",
    output:
        f"{RESULTS}/{{profile}}/{{case}}/ingested.json",
    log:
        f"{RESULTS}/{{profile}}/{{case}}/ingest.log",
    shell:
        "lmcb db --url {DB_URL:q} ingest {RESULTS}/{wildcards.profile}/{wildcards.case} --profile {wildcards.profile} "
        "--marker {output} > {log} 2>&1"


rule combine_profiles:
    localrule: True
    input:
        datasets_of(CASES),
    output:
        f"{OUT}/profiles.nc",
    shell:
        "lmcb combine {input} --out {output}"


rule all_cases:
    localrule: True
    input:
        [f"{case_dir(c)}/ingested.json" for c in CASES],
