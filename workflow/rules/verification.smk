# Verification scenes against exact solutions (Sod: Riemann; Sedov: similarity solution).

VERIFY_OUT = "results/verification"


rule run_verification:
    input:
        scenes=["experiments/scenes/sod.yaml", "experiments/scenes/sedov.yaml"],
    output:
        summary=f"{VERIFY_OUT}/summary.md",
        summary_json=f"{VERIFY_OUT}/summary.json",
        sod=f"{VERIFY_OUT}/sod.png",
        sedov=f"{VERIFY_OUT}/sedov.png",
    log:
        f"{VERIFY_OUT}/logs/verification.log",
    threads: 2
    shell:
        "lmcb verify --out {VERIFY_OUT} > {log} 2>&1"


rule verification:
    input:
        rules.run_verification.output,
