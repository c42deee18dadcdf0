# DAgger: collect_dagger(model, training_seed, iteration, shard) -> train_dagger(model,
# training_seed, iteration), per model and independent training run.


rule download_imagenet_weights:
    output:
        f"{flynn.layout.imagenet_folder(flynn.variants.DEFAULT_RESULTS)}/{{backbone}}.pth",
    log:
        log_path("download_imagenet_weights", "{backbone}"),
    benchmark:
        benchmark_path("download_imagenet_weights", "{backbone}")
    conda:
        ENV
    params:
        config=job_config("models.vision.imagenet_base_url"),
    script:
        "../scripts/download_imagenet_weights.py"


rule collect_dagger:
    input:
        checkpoint=previous_checkpoint,
        wiring=wiring_files,
        weights=backbone_weights,
    output:
        flynn.layout.dagger_shard(
            RESULTS, "{model}", "{training_seed}", "{iteration}", "{shard}"
        ),
    log:
        log_path("collect_dagger", RUN, "iter{iteration}", "shard{shard}"),
    benchmark:
        benchmark_path("collect_dagger", RUN, "iter{iteration}", "shard{shard}")
    priority: model_chain_priority
    conda:
        ENV
    resources:
        mem_mb=4000,
    params:
        config=training_job_config,
    script:
        "../scripts/collect_dagger.py"


rule train_dagger:
    input:
        shards=cumulative_shards,
        checkpoint=previous_checkpoint,
        wiring=wiring_files,
        weights=backbone_weights,
    output:
        checkpoint=flynn.layout.checkpoint(
            RESULTS, "{model}", "{training_seed}", "{iteration}"
        ),
        train_log=flynn.layout.iteration_file(
            RESULTS, "{model}", "{training_seed}", "{iteration}", "train_log.parquet"
        ),
        validation=flynn.layout.iteration_file(
            RESULTS, "{model}", "{training_seed}", "{iteration}", "validation.json"
        ),
    log:
        log_path("train_dagger", RUN, "iter{iteration}"),
    benchmark:
        benchmark_path("train_dagger", RUN, "iter{iteration}")
    priority: model_chain_priority
    conda:
        ENV
    # One thread: a second speeds a training step up only 1.25x (FLYNN, 4,000 neurons) to
    # 1.6x (EfficientNet), so two models side by side on one thread each finish sooner.
    # Threads and GPUs are the profile's (profiles/*: set-threads, set-resources).
    threads: 1
    resources:
        **TRACKING_RESOURCES,
        mem_mb=training_mem_mb,
        gpu=0,
    params:
        config=training_job_config,
    script:
        "../scripts/train_dagger.py"


rule plot_training:
    input:
        train_logs=planned(PLAN.training_run_files, "train_log.parquet"),
        validations=planned(PLAN.training_run_files, "validation.json"),
    output:
        pdf=report(
            flynn.layout.figure(RESULTS, "training.pdf"),
            caption="../report/training.rst",
            category="Figures",
            subcategory="Training curves",
        ),
        png=flynn.layout.figure(RESULTS, "training.png"),
    log:
        log_path("plot_training"),
    benchmark:
        benchmark_path("plot_training")
    conda:
        ENV
    params:
        config=job_config("connectome.source"),
    script:
        "../scripts/plot_training.py"
