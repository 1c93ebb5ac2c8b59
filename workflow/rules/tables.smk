# Rate tables (mean rates over the last third of each run; particles/time and g/s).


rule rates_table:
    localrule: True
    input:
        datasets_of(CASES),
    output:
        csv=f"{OUT}/tables/rates.csv",
        md=f"{OUT}/tables/rates.md",
    shell:
        "lmcb rates-table {input} --out {OUT}/tables"
