# DAgger: collect_dagger(model, iteration, shard) -> train_dagger(model, iteration), per model.


rule download_imagenet_weights:
    output:
        f"{RESULTS}/raw/imagenet/{{backbone}}.pth",
    log:
        log_path("download_imagenet_weights", "{backbone}"),
    conda:
        ENV
    params:
        base_url=IMAGENET_URL,
    script:
        "../scripts/download_imagenet_weights.py"


rule collect_dagger:
    input:
        checkpoint=previous_checkpoint,
        wiring=wiring_files,
        weights=backbone_weights,
    output:
        f"{RESULTS}/models/{{model}}/iter{{iteration}}/data/shard{{shard}}.parquet",
    log:
        log_path("collect_dagger", "{model}", "iter{iteration}", "shard{shard}"),
    benchmark:
        benchmark_path("collect_dagger", "{model}", "iter{iteration}", "shard{shard}")
    conda:
        ENV
    resources:
        mem_mb=4000,
    params:
        settings=model_settings,
    script:
        "../scripts/collect_dagger.py"


rule train_dagger:
    input:
        shards=cumulative_shards,
        checkpoint=previous_checkpoint,
        wiring=wiring_files,
        weights=backbone_weights,
    output:
        checkpoint=f"{RESULTS}/models/{{model}}/iter{{iteration}}/checkpoint.pt",
        train_log=f"{RESULTS}/models/{{model}}/iter{{iteration}}/train_log.parquet",
        validation=f"{RESULTS}/models/{{model}}/iter{{iteration}}/validation.json",
    log:
        log_path("train_dagger", "{model}", "iter{iteration}"),
    benchmark:
        benchmark_path("train_dagger", "{model}", "iter{iteration}")
    conda:
        ENV
    threads: DAGGER["train_threads"]
    resources:
        mem_mb=8000,
        gpu=DAGGER["train_gpus"],
    params:
        settings=model_settings,
    script:
        "../scripts/train_dagger.py"
