# Null wirings (connectome.nulls, docs/nulls.md): draw k of each family is the wiring
# results/connectome/<family>/draw<k>/ and the model <family>-draw<k>, trained and evaluated
# by the model rules exactly as FLYNN; compare_nulls sets FLYNN against each family's draws.
# With no nulls configured (the default) none of these jobs is in the DAG.


rule make_null_wiring:
    input:
        fly=planned(PLAN.wiring_files, "fly"),
    output:
        neurons=flynn.layout.wiring_file(
            RESULTS, "{null_family}/draw{draw}", "neurons.parquet"
        ),
        weights=flynn.layout.wiring_file(
            RESULTS, "{null_family}/draw{draw}", "weights.npz"
        ),
        ports=flynn.layout.wiring_file(
            RESULTS, "{null_family}/draw{draw}", "ports.parquet"
        ),
        stats=flynn.layout.wiring_file(
            RESULTS, "{null_family}/draw{draw}", "stats.json"
        ),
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
        config=null_wiring_job_config,
    script:
        "../scripts/make_null_wiring.py"


rule compare_nulls:
    input:
        planned(PLAN.null_comparison_inputs),
    output:
        csv=report(
            flynn.layout.table(RESULTS, "nulls.csv"),
            caption="../report/nulls_table.rst",
            category="Null wirings",
        ),
        tex=report(
            flynn.layout.table(RESULTS, "nulls.tex"),
            caption="../report/nulls_table.rst",
            category="Null wirings",
        ),
        pdf=report(
            flynn.layout.figure(RESULTS, "nulls.pdf"),
            caption="../report/nulls.rst",
            category="Null wirings",
        ),
        png=flynn.layout.figure(RESULTS, "nulls.png"),
    log:
        log_path("compare_nulls"),
    benchmark:
        benchmark_path("compare_nulls")
    conda:
        ENV
    params:
        config=job_config(
            "seed",
            "connectome.source",
            # Every draw's numbers: adding a draw reruns the comparison.
            "connectome.nulls",
            *flynn.jobs.EVALUATION_PROTOCOL,
        ),
    script:
        "../scripts/compare_nulls.py"
