from types import SimpleNamespace

# Every sidecar of the run in one file, built after everything else.


rule collect_provenance:
    input:
        f"{RESULTS}/table1.tex",
        EVALUATION_FIGURES,
        PCA_TARGETS,
        NULL_TARGETS,
        VARIANT_TARGETS,
        PAPER_COMPARISON_TARGETS,
        EPISODE_FILMS,
        INTERMEDIATE_FILES,
        f"{RESULTS}/tracking/evaluations.csv",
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


# The run as a Provenance Run Crate (flynn.crate), from the same sidecars as the manifest.
rule write_crate:
    input:
        f"{RESULTS}/provenance/manifest.json",
    output:
        f"{RESULTS}/ro-crate-metadata.json",
    log:
        log_path("write_crate"),
    benchmark:
        benchmark_path("write_crate")
    conda:
        ENV
    params:
        config=job_config("write_crate"),
    script:
        "../scripts/write_crate.py"
