# Internal-state analysis (paper Fig. 8): PCA / KDE of the hidden states over the evaluation
# episodes of the four vision conditions, and the BF = BL + BR test, per training run; the
# figure shows the first run of each model, the summary all runs.


rule analyse_pca:
    input:
        states=state_shards(".states.npy"),
        trajectories=state_shards(".trajectories.parquet"),
    output:
        summary=f"{RESULTS}/analysis/{RUN}/pca.json",
        arrays=f"{RESULTS}/analysis/{RUN}/pca.npz",
    log:
        log_path("analyse_pca", RUN),
    benchmark:
        benchmark_path("analyse_pca", RUN)
    conda:
        ENV
    resources:
        mem_mb=8000,
    params:
        config=job_config("analyse_pca"),
    script:
        "../scripts/analyse_pca.py"


rule plot_pca:
    input:
        expand(
            f"{RESULTS}/analysis/{RUN}/pca.npz",
            model=PCA_MODELS,
            training_seed=TRAINING_SEEDS[0],
        ),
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
        config=job_config("plot_pca"),
        models=PCA_MODELS,
    script:
        "../scripts/plot_pca.py"


rule summarise_pca:
    input:
        [
            f"{RESULTS}/analysis/{model}/seed{seed}/pca.json"
            for model, seed in MODEL_RUNS
            if model in PCA_MODELS
        ],
    output:
        report(
            f"{RESULTS}/analysis/pca_summary.tex",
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
        config=job_config("summarise_pca"),
    script:
        "../scripts/summarise_pca.py"
