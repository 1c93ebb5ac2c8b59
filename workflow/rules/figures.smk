# The paper's figures 1-39 (experiments/figures.yaml): one rule per figure, named as the figure.
# A profile that runs a selection draws the figures with a case in it; a case outside the
# selection is an empty panel labelled so (analysis/figures.py).

FIGURES_RUN = {f: s for f, s in FIGURES.items() if any(c in CASES for c in s["cases"])}

for _fig, _spec in FIGURES_RUN.items():

    rule:
        name:
            _fig
        localrule: True
        input:
            datasets_of([c for c in _spec["cases"] if c in CASES]),
        output:
            report(
                f"{OUT}/figures/{_fig}.png",
                caption=f"{CAPTIONS}/figure.rst",
                category="Figures of the paper",
                subcategory=_spec["family"],
                labels={"figure": f"Fig. {int(_fig[3:])}", "family": _spec["family"]},
            ),
        params:
            fig=_fig,
            figures=config["figures"],
            caption=rst_text(_spec["caption"]),  # shown by the report (workflow/report/figure.rst)
        log:
            f"{OUT}/logs/figures/{_fig}.log",
        conda:
            ENV
        shell:
            "lmcb figure {params.fig} --figures {params.figures:q} --datasets {input:q} --out {output:q} > {log:q} 2>&1"


rule all_figures:
    localrule: True
    input:
        [f"{OUT}/figures/{f}.png" for f in FIGURES_RUN],
