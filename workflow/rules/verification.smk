# Verification scenes against exact solutions (Sod: Riemann; Sedov: similarity solution).


rule run_verification:
    localrule: True
    input:
        scenes=["experiments/scenes/sod.yaml", "experiments/scenes/sedov.yaml"],
    output:
        summary=f"{VERIFY_OUT}/summary.md",
        summary_json=f"{VERIFY_OUT}/summary.json",
        sod=report(f"{VERIFY_OUT}/sod.png", caption=f"{CAPTIONS}/verification.rst", category="Verification",
                   labels={"problem": "Sod shock tube"}),
        sedov=report(f"{VERIFY_OUT}/sedov.png", caption=f"{CAPTIONS}/verification.rst", category="Verification",
                     labels={"problem": "Sedov-Taylor blast"}),
    log:
        f"{VERIFY_OUT}/logs/verification.log",
    params:
        scenes=input_dir("scenes"),
        out=output_dir("summary"),
        quick="--quick" if PROFILE == "smoke" else "",  # CI's smoke run: lowest resolutions only
    threads: 2
    conda:
        ENV
    shell:
        "lmcb verify --scenes {params.scenes:q} --out {params.out:q} {params.quick} > {log:q} 2>&1"


rule verification:
    localrule: True
    input:
        rules.run_verification.output,
