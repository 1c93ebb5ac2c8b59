# Verification scenes against exact solutions (Sod: Riemann; Sedov: similarity solution).

VERIFY_OUT = f"{RESULTS}/verification"


rule run_verification:
    localrule: True
    input:
        scenes=["experiments/scenes/sod.yaml", "experiments/scenes/sedov.yaml"],
    output:
        summary=f"{VERIFY_OUT}/summary.md",
        summary_json=f"{VERIFY_OUT}/summary.json",
        sod=f"{VERIFY_OUT}/sod.png",
        sedov=f"{VERIFY_OUT}/sedov.png",
    log:
        f"{VERIFY_OUT}/logs/verification.log",
    params:
        quick="--quick" if PROFILE == "smoke" else "",  # CI's smoke run: lowest resolutions only
    threads: 2
    shell:
        "lmcb verify --scenes experiments/scenes --out {VERIFY_OUT} {params.quick} > {log} 2>&1"


rule verification:
    localrule: True
    input:
        rules.run_verification.output,
