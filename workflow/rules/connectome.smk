# Connectome stage: FAFB-format files (FlyWire download or synthetic) -> results/connectome/fly/,
# and the two controls built from it: the Watts-Strogatz wiring -> results/connectome/smallworld/
# and the fly's own graph rewired with every degree kept -> results/connectome/rewired/.
#
# Every connectome-model chain waits on these jobs, so they go first (priority) and ask for
# one thread: a two-thread job only starts when both cores are free at once, and on two cores
# a stream of one-thread DAgger jobs kept it (and both connectome chains) waiting for 28 min
# of a 50 min run. Clusters and workstations give them more threads (profiles/*: set-threads).

# Above every model chain's priority (common.smk: seconds of work left, < 2,000).
CONNECTOME_STAGE_PRIORITY = 10_000


rule make_synthetic:
    output:
        files=[flynn.layout.raw_file(RESULTS, "synthetic", n) for n in SYNTHETIC_FILES],
        metadata=flynn.layout.raw_file(RESULTS, "synthetic", "metadata.json"),
    log:
        log_path("make_synthetic"),
    benchmark:
        benchmark_path("make_synthetic")
    priority: CONNECTOME_STAGE_PRIORITY
    conda:
        ENV
    params:
        config=job_config("seed", "connectome.synthetic", "connectome.min_synapses"),
    script:
        "../scripts/make_synthetic.py"


rule download_flywire:
    output:
        flynn.layout.raw_file(RESULTS, "flywire", "{fafb_file}"),
    log:
        log_path("download_flywire", "{fafb_file}"),
    benchmark:
        benchmark_path("download_flywire", "{fafb_file}")
    priority: CONNECTOME_STAGE_PRIORITY
    conda:
        ENV
    params:
        config=job_config("connectome.flywire"),
    script:
        "../scripts/download_flywire.py"


rule prepare_connectome:
    input:
        connections=planned(
            PLAN.raw_file,
            (
                CONNECTOME["flywire"]["connections_file"]
                if CONNECTOME["source"] == "flywire"
                else "connections.csv.gz"
            ),
        ),
        classification=planned(PLAN.raw_file, "classification.csv.gz"),
        cell_types=planned(PLAN.raw_file, "consolidated_cell_types.csv.gz"),
        column_assignment=planned(PLAN.raw_file, "column_assignment.csv.gz"),
    output:
        neurons=flynn.layout.wiring_file(RESULTS, "fly", "neurons.parquet"),
        weights=flynn.layout.wiring_file(RESULTS, "fly", "weights.npz"),
        ports=flynn.layout.wiring_file(RESULTS, "fly", "ports.parquet"),
        stats=flynn.layout.wiring_file(RESULTS, "fly", "stats.json"),
    log:
        log_path("prepare_connectome"),
    benchmark:
        benchmark_path("prepare_connectome")
    priority: CONNECTOME_STAGE_PRIORITY
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=8000,
    params:
        config=job_config(
            "seed",
            "connectome.source",
            "connectome.min_synapses",
            "connectome.spectral_radius",
            "connectome.ports",
            "connectome.flywire.connections_file",
            "connectome.flywire.allow_count_mismatch",
            "connectome.graph_metrics",
        ),
    script:
        "../scripts/prepare_connectome.py"


rule make_smallworld:
    input:
        fly=planned(PLAN.wiring_files, "fly"),
    output:
        neurons=flynn.layout.wiring_file(RESULTS, "smallworld", "neurons.parquet"),
        weights=flynn.layout.wiring_file(RESULTS, "smallworld", "weights.npz"),
        ports=flynn.layout.wiring_file(RESULTS, "smallworld", "ports.parquet"),
        stats=flynn.layout.wiring_file(RESULTS, "smallworld", "stats.json"),
    log:
        log_path("make_smallworld"),
    benchmark:
        benchmark_path("make_smallworld")
    priority: CONNECTOME_STAGE_PRIORITY
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=8000,
    params:
        config=job_config(
            "seed",
            "connectome.smallworld",
            "connectome.spectral_radius",
            "connectome.graph_metrics",
        ),
    script:
        "../scripts/make_smallworld.py"


rule make_rewired:
    input:
        fly=planned(PLAN.wiring_files, "fly"),
    output:
        neurons=flynn.layout.wiring_file(RESULTS, "rewired", "neurons.parquet"),
        weights=flynn.layout.wiring_file(RESULTS, "rewired", "weights.npz"),
        ports=flynn.layout.wiring_file(RESULTS, "rewired", "ports.parquet"),
        stats=flynn.layout.wiring_file(RESULTS, "rewired", "stats.json"),
    log:
        log_path("make_rewired"),
    benchmark:
        benchmark_path("make_rewired")
    priority: CONNECTOME_STAGE_PRIORITY
    conda:
        ENV
    threads: 1
    resources:
        mem_mb=8000,
    params:
        config=job_config(
            "seed",
            "connectome.rewired",
            "connectome.spectral_radius",
            "connectome.graph_metrics",
        ),
    script:
        "../scripts/make_rewired.py"
