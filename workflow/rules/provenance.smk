# Every sidecar of the run in one file, built after everything else.


rule collect_provenance:
    input:
        f"{RESULTS}/table1.tex",
        EVALUATION_FIGURES,
        PCA_TARGETS,
    output:
        f"{RESULTS}/provenance/manifest.json",
    log:
        log_path("collect_provenance"),
    benchmark:
        benchmark_path("collect_provenance")
    conda:
        ENV
    params:
        config=job_config("collect_provenance"),
    script:
        "../scripts/collect_provenance.py"
