# The standard comparison reports (experiments/reports.yaml): kernels at each gamma,
# dissipations, viscous against inviscid. `lmcb compare` writes HTML and a Markdown summary.
# A profile that runs a selection builds the reports whose cases are all in it.

REPORTS_RUN = {r: s for r, s in REPORTS.items() if all(c in CASES for c in s["cases"])}


rule report:
    localrule: True
    input:
        lambda w: datasets_of(REPORTS[w.report]["cases"]) + [f"{case_dir(c)}/ingested.json" for c in REPORTS[w.report]["cases"]],
    output:
        html=report(f"{OUT}/reports/{{report}}.html", caption=f"{CAPTIONS}/comparison.rst",
                    category="Comparison reports", labels={"report": "{report}"}),
        md=f"{OUT}/reports/{{report}}.md",
    wildcard_constraints:
        report=one_of(list(REPORTS_RUN)),
    params:
        profile=PROFILE,
        results=results_root,
        db_url=DB_URL,
        reports=config["reports"],
        description=lambda w: rst_text(REPORTS[w.report].get("description", w.report)),  # the caption shows it
    log:
        f"{OUT}/logs/reports/{{report}}.log",
    conda:
        ENV
    shell:
        "lmcb compare {wildcards.report} --profile {params.profile} --results {params.results:q} "
        "--db-url {params.db_url:q} --reports {params.reports:q} --out {output.html:q} > {log:q} 2>&1"


rule reports:
    localrule: True
    input:
        [f"{OUT}/reports/{r}.html" for r in REPORTS_RUN],
