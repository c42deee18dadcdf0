from types import SimpleNamespace

# Every sidecar of the run in one file, built after everything else.


def intermediate_files():
    """Every file the run's jobs write on the way to its results. The manifest records each
    one, and naming them here makes a missing one (its job failed and Snakemake removed it,
    or it was deleted) a file a plain run rebuilds, with what was made from it; otherwise
    Snakemake rebuilds a missing intermediate only when something downstream must rerun.
    """
    if CONNECTOME["source"] == "synthetic":
        raw = [
            *expand(f"{RESULTS}/raw/synthetic/{{name}}", name=SYNTHETIC_FILES),
            f"{RESULTS}/raw/synthetic/metadata.json",
        ]
    else:
        raw = [raw_fafb(name) for name in FLYWIRE_FILES]
    wirings = [*flynn.roster.wirings(), *(draw.wiring for draw in NULL_DRAWS)]
    files = [
        *raw,
        *expand(
            f"{RESULTS}/connectome/{{wiring}}/{{name}}",
            wiring=wirings,
            name=CONNECTOME_FILES,
        ),
    ]
    runs = [(model, seed) for model in DAGGER["models"] for seed in TRAINING_SEEDS]
    runs += [(draw.model, seed) for draw in NULL_DRAWS for seed in draw.training_seeds]
    for model, seed in runs:
        folder = f"{model}/seed{seed}"
        files += backbone_weights(SimpleNamespace(model=model))
        for iteration in range(1, FINAL_ITERATION + 1):
            root = f"{RESULTS}/models/{folder}/iter{iteration}"
            files += [f"{root}/data/shard{s}.parquet" for s in range(DAGGER["shards"])]
            files += [
                f"{root}/{name}"
                for name in ("checkpoint.pt", "train_log.parquet", "validation.json")
            ]
        for condition in EVALUATION["conditions"]:
            root = f"{RESULTS}/eval/{folder}/{condition}"
            files += [f"{root}.parquet", f"{root}.trajectories.parquet"]
            files += [
                f"{root}/shard{s}{suffix}"
                for s in range(EVALUATION["shards"])
                for suffix in (".parquet", ".trajectories.parquet", ".states.npy")
            ]
    files += expand(
        f"{RESULTS}/analysis/{RUN}/pca.{{kind}}",
        model=PCA_MODELS,
        training_seed=TRAINING_SEEDS,
        kind=("json", "npz"),
    )
    return list(dict.fromkeys(files))


rule collect_provenance:
    input:
        f"{RESULTS}/table1.tex",
        EVALUATION_FIGURES,
        PCA_TARGETS,
        NULL_TARGETS,
        EPISODE_FILMS,
        intermediate_files(),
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
