# Null wirings (connectome.nulls, docs/nulls.md): draw k of each family is the wiring
# results/connectome/<family>/draw<k>/ and the model <family>-draw<k>, trained and evaluated
# by the model rules exactly as FLYNN; compare_nulls sets FLYNN against each family's draws.
# With no nulls configured (the default) none of these jobs is in the DAG.


rule make_null_wiring:
    input:
        fly=wiring_folder_files("fly"),
    output:
        neurons=f"{RESULTS}/connectome/{{null_family}}/draw{{draw}}/neurons.parquet",
        weights=f"{RESULTS}/connectome/{{null_family}}/draw{{draw}}/weights.npz",
        ports=f"{RESULTS}/connectome/{{null_family}}/draw{{draw}}/ports.parquet",
        stats=f"{RESULTS}/connectome/{{null_family}}/draw{{draw}}/stats.json",
    log:
        log_path("make_null_wiring", "{null_family}", "draw{draw}"),
    benchmark:
        benchmark_path("make_null_wiring", "{null_family}", "draw{draw}")
    priority: CONNECTOME_STAGE_PRIORITY
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=8000,
    params:
        config=job_config("make_null_wiring"),
    script:
        "../scripts/make_null_wiring.py"


rule compare_nulls:
    input:
        null_comparison_inputs(),
    output:
        csv=report(
            f"{RESULTS}/nulls.csv",
            caption="../report/nulls_table.rst",
            category="Null wirings",
        ),
        tex=report(
            f"{RESULTS}/nulls.tex",
            caption="../report/nulls_table.rst",
            category="Null wirings",
        ),
        pdf=report(
            f"{FIGURES}/nulls.pdf",
            caption="../report/nulls.rst",
            category="Null wirings",
        ),
        png=f"{FIGURES}/nulls.png",
    log:
        log_path("compare_nulls"),
    benchmark:
        benchmark_path("compare_nulls")
    conda:
        ENV
    params:
        config=job_config("compare_nulls"),
    script:
        "../scripts/compare_nulls.py"
