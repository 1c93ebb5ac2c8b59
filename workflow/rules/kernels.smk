# Kernel products of the paper (App. A.2): Table A.1 and Figs. A.40/A.41, from lmcb.engine.kernels.


rule kernel_products:
    localrule: True
    output:
        table_csv=f"{KERNEL_OUT}/table_A1.csv",
        table_md=f"{KERNEL_OUT}/table_A1.md",
        fig40=report(f"{KERNEL_OUT}/figA40.png", caption=f"{CAPTIONS}/kernels.rst", category="Kernels (App. A.2)",
                     labels={"figure": "Fig. A.40"}),
        fig40_nc=f"{KERNEL_OUT}/figA40.nc",
        fig41=report(f"{KERNEL_OUT}/figA41.png", caption=f"{CAPTIONS}/kernels.rst", category="Kernels (App. A.2)",
                     labels={"figure": "Fig. A.41"}),
        fig41_nc=f"{KERNEL_OUT}/figA41.nc",
    params:
        out=output_dir("table_csv"),
    log:
        f"{KERNEL_OUT}/logs/kernel_products.log",
    conda:
        ENV
    shell:
        "lmcb kernels --out {params.out:q} > {log:q} 2>&1"


rule tableA1:
    localrule: True
    input:
        rules.kernel_products.output.table_csv,
        rules.kernel_products.output.table_md,


rule figA40:
    localrule: True
    input:
        rules.kernel_products.output.fig40,
        rules.kernel_products.output.fig40_nc,


rule figA41:
    localrule: True
    input:
        rules.kernel_products.output.fig41,
        rules.kernel_products.output.fig41_nc,
