# Internal-state analysis (paper Fig. 8): PCA / KDE of the hidden states over the evaluation
# episodes of the four vision conditions, and the BF = BL + BR test.


rule analyse_pca:
    input:
        states=state_shards(".states.npy"),
        trajectories=state_shards(".trajectories.parquet"),
    output:
        summary=f"{RESULTS}/analysis/pca_{{model}}.json",
        arrays=f"{RESULTS}/analysis/pca/{{model}}.npz",
    log:
        log_path("analyse_pca", "{model}"),
    benchmark:
        benchmark_path("analyse_pca", "{model}")
    conda:
        ENV
    resources:
        mem_mb=8000,
    params:
        analysis=ANALYSIS,
    script:
        "../scripts/analyse_pca.py"


rule figure_pca:
    input:
        expand(f"{RESULTS}/analysis/pca/{{model}}.npz", model=PCA_MODELS),
    output:
        report(
            figure_pair("pca_kde"),
            caption="../report/pca_kde.rst",
            category="Figures",
            subcategory="Fig. 8 internal states",
        ),
    log:
        log_path("figure_pca"),
    conda:
        ENV
    params:
        models=PCA_MODELS,
    script:
        "../scripts/figure_pca.py"


rule pca_summary:
    input:
        expand(f"{RESULTS}/analysis/pca_{{model}}.json", model=PCA_MODELS),
    output:
        report(
            f"{RESULTS}/analysis/pca_summary.tex",
            caption="../report/pca_summary.rst",
            category="Internal states",
        ),
    log:
        log_path("pca_summary"),
    conda:
        ENV
    script:
        "../scripts/pca_summary.py"
