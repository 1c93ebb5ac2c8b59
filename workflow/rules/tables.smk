# Rate tables (mean rates over the last third of each run; particles/time and g/s).


rule rates_table:
    localrule: True
    input:
        datasets_of(CASES),
    output:
        csv=f"{OUT}/tables/rates.csv",
        md=f"{OUT}/tables/rates.md",
        html=report(f"{OUT}/tables/rates.html", caption=f"{CAPTIONS}/rates.rst", category="Tables",
                    labels={"table": "rates"}),
    params:
        out=output_dir("csv"),
    log:
        f"{OUT}/logs/rates_table.log",
    conda:
        ENV
    shell:
        "lmcb rates-table {input:q} --out {params.out:q} > {log:q} 2>&1"
