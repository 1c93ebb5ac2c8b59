# The accuracy-cost study (SPEC §9; lmcb/study/accuracy_cost.py, experiments/accuracy_cost.yaml,
# docs/accuracy_cost.md):
#
#   snakemake accuracy_cost --cores 2 --config profile=smoke     CI: about two minutes
#   snakemake accuracy_cost --cores 2                            quick profile: about 15-25 minutes
#   snakemake accuracy_cost --cores 2 --forcerun accuracy_cost_collect    re-read the results database
#
# One job per (choice, problem, resolution) writes runs/<choice>/<problem>-<resolution>.json; one
# benchmark job times every choice interleaved in one process; the collect step writes
# results/<profile>/accuracy_cost/{table.csv,table.md,runs.csv,pareto.png,verdict.md}. The LMCB
# cost column reads the results database (config db_url) when the collect step runs: it is not
# an input, so ingesting new LMCB runs does not rerun anything until the collect step is forced.


rule accuracy_cost_run:
    output:
        f"{RESULTS}/{{profile}}/accuracy_cost/runs/{{choice}}/{{problem}}-{{res}}.json",
    wildcard_constraints:
        choice=CHOICE_PATTERN,
        problem=r"[a-z]+",
        res=r"[0-9.]+",
    params:
        spec=ac_job_spec,
        study=AC_STUDY_FILE,
    log:
        f"{RESULTS}/{{profile}}/accuracy_cost/logs/{{choice}}/{{problem}}-{{res}}.log",
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=60,
    shell:
        "NUMBA_NUM_THREADS={threads} lmcb accuracy-cost run --study {params.study:q} "
        "--profile {wildcards.profile} --choice {wildcards.choice} --problem {wildcards.problem} "
        "--resolution {wildcards.res} --out {output:q} > {log:q} 2>&1"


rule accuracy_cost_bench:
    output:
        f"{RESULTS}/{{profile}}/accuracy_cost/cost_bench.json",
    params:
        spec=ac_bench_spec,
        study=AC_STUDY_FILE,
    log:
        f"{RESULTS}/{{profile}}/accuracy_cost/logs/cost_bench.log",
    conda:
        ENV
    # Every local core (--cores), so that no job of ours runs beside the benchmark; it steps on one
    # numba thread, so that the ratios are those of the pair loops, not of their parallel scaling.
    # Read when the job is planned (local_cores), not at parse time: a cluster run gives no --cores.
    threads: local_cores
    resources:
        mem_mb=2000,
        runtime=60,
    shell:
        "NUMBA_NUM_THREADS=1 lmcb accuracy-cost bench --study {params.study:q} "
        "--profile {wildcards.profile} --out {output:q} > {log:q} 2>&1"


rule accuracy_cost_collect:
    localrule: True
    input:
        runs=[str(job_path(AC_OUT, c, p, r)) for c, p, r in AC_JOBS],
        bench=f"{AC_OUT}/cost_bench.json",
    output:
        table_csv=f"{AC_OUT}/table.csv",
        table_md=f"{AC_OUT}/table.md",
        runs_csv=f"{AC_OUT}/runs.csv",
        pareto=report(f"{AC_OUT}/pareto.png", caption=f"{CAPTIONS}/accuracy_cost.rst", category="Accuracy and cost",
                      labels={"figure": "Pareto front"}),
        verdict=f"{AC_OUT}/verdict.md",
    params:
        study=AC_STUDY_FILE,
        profile=PROFILE,
        db_url=DB_URL,
        out=output_dir("table_csv"),
    log:
        f"{AC_OUT}/logs/collect.log",
    conda:
        ENV
    shell:
        "lmcb accuracy-cost collect --study {params.study:q} --profile {params.profile} "
        "--runs {input.runs:q} --bench {input.bench:q} --db-url {params.db_url:q} --out {params.out:q} > {log:q} 2>&1"


rule accuracy_cost:
    localrule: True
    input:
        rules.accuracy_cost_collect.output,
