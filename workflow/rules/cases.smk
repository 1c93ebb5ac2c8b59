# One case: run (lmcb run-job on the resolved scene), reduce (profile dataset), ingest (results DB).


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
    conda:
        ENV
    # Per profile and case family (workflow/resources.yaml): a smoke case asks for one core and
    # minutes, a paper-profile viscous Werf case for 4 cores and 48 h (then resumes in the next attempt).
    threads: case_resource("threads")
    resources:
        mem_mb=case_resource("mem_mb"),
        runtime=case_resource("runtime"),
    shell:
        "lmcb run-job --scene-yaml {params.scene:q} --out {params.dir:q} --log {log:q} --threads {threads}"
        " --parked {wildcards.profile}/{wildcards.case}"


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
    params:
        root=RECORD,
        out=lambda w: case_dir(w.case, w.profile),
    log:
        f"{RESULTS}/{{profile}}/{{case}}/restore.log",
    conda:
        ENV
    shell:
        "lmcb record restore {wildcards.profile}/{wildcards.case} --root {params.root:q} --out {params.out:q} > {log:q} 2>&1"


ruleorder: restore_case > run_case
ruleorder: restore_case > reduce_case


rule reduce_case:
    localrule: True
    input:
        record=f"{RESULTS}/{{profile}}/{{case}}/record.json",
    output:
        f"{RESULTS}/{{profile}}/{{case}}/profiles.nc",
    params:
        dir=lambda w: case_dir(w.case, w.profile),
    log:
        f"{RESULTS}/{{profile}}/{{case}}/reduce.log",
    conda:
        ENV
    shell:
        "lmcb reduce {params.dir:q} --profile {wildcards.profile} --out {output:q} > {log:q} 2>&1"


rule ingest_case:
    localrule: True
    input:
        record=f"{RESULTS}/{{profile}}/{{case}}/record.json",
        profiles=f"{RESULTS}/{{profile}}/{{case}}/profiles.nc",
    output:
        f"{RESULTS}/{{profile}}/{{case}}/ingested.json",
    params:
        db_url=DB_URL,
        dir=lambda w: case_dir(w.case, w.profile),
    log:
        f"{RESULTS}/{{profile}}/{{case}}/ingest.log",
    conda:
        ENV
    shell:
        "lmcb db --url {params.db_url:q} ingest {params.dir:q} --profile {wildcards.profile} "
        "--marker {output:q} > {log:q} 2>&1"


rule combine_profiles:
    localrule: True
    input:
        datasets_of(CASES),
    output:
        f"{OUT}/profiles.nc",
    log:
        f"{OUT}/logs/combine_profiles.log",
    conda:
        ENV
    shell:
        "lmcb combine {input:q} --out {output:q} > {log:q} 2>&1"


rule all_cases:
    localrule: True
    input:
        [f"{case_dir(c)}/ingested.json" for c in CASES],
