# Every sidecar of the run in one file, built after everything else.


rule collect_provenance:
    input:
        planned(PLAN.results_targets),
    output:
        flynn.layout.table(RESULTS, flynn.layout.MANIFEST),
    log:
        log_path("collect_provenance"),
    benchmark:
        benchmark_path("collect_provenance")
    conda:
        ENV
    params:
        config=job_config(),
    script:
        "../scripts/collect_provenance.py"


# The run as a Provenance Run Crate (flynn.provenance.crate), from the same sidecars as the manifest.
rule write_crate:
    input:
        flynn.layout.table(RESULTS, flynn.layout.MANIFEST),
    output:
        flynn.layout.table(RESULTS, "ro-crate-metadata.json"),
    log:
        log_path("write_crate"),
    benchmark:
        benchmark_path("write_crate")
    conda:
        ENV
    params:
        config=job_config(),
    script:
        "../scripts/write_crate.py"
