# The paper's figures 1-39 (experiments/figures.yaml): one rule per figure, named as the figure.

for _fig, _spec in FIGURES.items():

    rule:
        name:
            _fig
        localrule: True
        input:
            datasets_of(_spec["cases"]),
        output:
            f"{OUT}/figures/{_fig}.png",
        params:
            fig=_fig,
        shell:
            "lmcb figure {params.fig} --figures {config[figures]} --datasets {input} --out {output}"


rule all_figures:
    localrule: True
    input:
        [f"{OUT}/figures/{f}.png" for f in FIGURES],
