# The paper's claims C1-C14 judged from the profile datasets and the results database (SPEC §11).


rule claims:
    localrule: True
    input:
        spec=config["claims"],
        grid=config["grid"],
        datasets=datasets_of(CASES),
        ingested=[f"{case_dir(c)}/ingested.json" for c in CASES],
        figures=[f"{OUT}/figures/{f}.png" for f in FIGURES_RUN],  # the claims' HTML shows the figure each rests on
    output:
        csv=f"{OUT}/claims/claims.csv",
        md=f"{OUT}/claims/claims.md",
        html=report(f"{OUT}/claims/claims.html", caption=f"{CAPTIONS}/claims.rst", category="Claims",
                    labels={"table": "claims C1-C14"}),
    params:
        profile=PROFILE,
        results=results_root,
        db_url=DB_URL,
        out=output_dir("csv"),
    log:
        f"{OUT}/claims/claims.log",
    conda:
        ENV
    shell:
        "lmcb claims --claims {input.spec:q} --grid {input.grid:q} --profile {params.profile} --results {params.results:q} "
        "--db-url {params.db_url:q} --out {params.out:q} > {log:q} 2>&1"
