# Internal-state analysis (paper Fig. 8): PCA / KDE of the hidden states over the evaluation
# episodes of the four vision conditions, and the BF = BL + BR test, per training run; the
# figure shows the first run of each model, the summary all runs.


rule analyse_pca:
    input:
        states=evaluation_shards(".states.npy", PLAN.pca_conditions()),
        trajectories=evaluation_shards(".trajectories.parquet", PLAN.pca_conditions()),
    output:
        summary=flynn.layout.pca_file(RESULTS, "{model}", "{training_seed}", "json"),
        arrays=flynn.layout.pca_file(RESULTS, "{model}", "{training_seed}", "npz"),
    log:
        log_path("analyse_pca", RUN),
    benchmark:
        benchmark_path("analyse_pca", RUN)
    conda:
        ENV
    resources:
        mem_mb=8000,
    params:
        config=job_config(
            "seed",
            "analysis.components",
            "analysis.bootstrap_samples",
            "analysis.confidence",
        ),
    script:
        "../scripts/analyse_pca.py"


rule plot_pca:
    input:
        [flynn.layout.pca_file(RESULTS, m, FIRST_SEED, "npz") for m in PLAN.pca_models],
    output:
        report(
            figure_pair("pca_kde"),
            caption="../report/pca_kde.rst",
            category="Figures",
            subcategory="Fig. 8 internal states",
        ),
    log:
        log_path("plot_pca"),
    benchmark:
        benchmark_path("plot_pca")
    conda:
        ENV
    params:
        config=job_config("connectome.source"),
        models=PLAN.pca_models,
    script:
        "../scripts/plot_pca.py"


rule summarise_pca:
    input:
        [
            flynn.layout.pca_file(RESULTS, model, seed, "json")
            for model, seed in PLAN.model_runs
            if model in PLAN.pca_models
        ],
    output:
        report(
            flynn.layout.table(RESULTS, "analysis/pca_summary.tex"),
            caption="../report/pca_summary.rst",
            category="Internal states",
        ),
    log:
        log_path("summarise_pca"),
    benchmark:
        benchmark_path("summarise_pca")
    conda:
        ENV
    params:
        config=job_config("connectome.source"),
    script:
        "../scripts/summarise_pca.py"
