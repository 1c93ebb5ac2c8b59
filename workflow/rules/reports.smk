# The standard comparison reports (experiments/reports.yaml): kernels at each gamma,
# dissipations, viscous against inviscid. `lmcb compare` writes HTML and a Markdown summary.
# A profile that runs a selection builds the reports whose cases are all in it.

REPORTS_RUN = {r: s for r, s in REPORTS.items() if all(c in CASES for c in s["cases"])}


rule report:
    localrule: True
    input:
        lambda w: datasets_of(REPORTS[w.report]["cases"]) + [f"{case_dir(c)}/ingested.json" for c in REPORTS[w.report]["cases"]],
    output:
        html=f"{OUT}/reports/{{report}}.html",
        md=f"{OUT}/reports/{{report}}.md",
    wildcard_constraints:
        report=one_of(list(REPORTS_RUN)),
    shell:
        "lmcb compare {wildcards.report} --profile {PROFILE} --results {RESULTS} --db-url {DB_URL:q} "
        "--reports {config[reports]} --out {output.html}"


rule reports:
    localrule: True
    input:
        [f"{OUT}/reports/{r}.html" for r in REPORTS_RUN],
