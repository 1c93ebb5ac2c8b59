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
        Path(params.dir).mkdir(parents=True, exist_ok=True)
        scene_file = Path(params.dir) / "case.yaml"
        scene_file.write_text(params.scene)
        # A health failure is a result (record.json says failed); an interrupt or a bad scene is not.
        run_logged(["lmcb", "run", str(scene_file), "--out", params.dir, "--resume-if-same", "--failure-ok"],
                   log[0], Path(params.dir) / "history.log", {**os.environ, "NUMBA_NUM_THREADS": str(threads)})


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
