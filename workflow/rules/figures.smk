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
            f"{OUT}/figures/{_fig}.png",
        params:
            fig=_fig,
        shell:
            "lmcb figure {params.fig} --figures {config[figures]} --datasets {input} --out {output}"


rule all_figures:
    localrule: True
    input:
        [f"{OUT}/figures/{f}.png" for f in FIGURES_RUN],
