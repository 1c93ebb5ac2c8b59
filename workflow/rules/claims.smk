# The paper's claims C1-C14 judged from the profile datasets and the results database (SPEC §11).


rule claims:
    localrule: True
    input:
        config["claims"],
        config["grid"],
        datasets_of(CASES),
        [f"{case_dir(c)}/ingested.json" for c in CASES],
        [f"{OUT}/figures/{f}.png" for f in FIGURES_RUN],  # the claims' HTML shows the figure each rests on
    output:
        csv=f"{OUT}/claims/claims.csv",
        md=f"{OUT}/claims/claims.md",
        html=f"{OUT}/claims/claims.html",
    log:
        f"{OUT}/claims/claims.log",
    shell:
        "lmcb claims --claims {config[claims]:q} --grid {config[grid]:q} --profile {PROFILE} --results {RESULTS} --db-url {DB_URL:q} "
        "--out {OUT}/claims > {log} 2>&1"
