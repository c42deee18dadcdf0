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
        files=expand(f"{RESULTS}/raw/synthetic/{{name}}", name=SYNTHETIC_FILES),
        metadata=f"{RESULTS}/raw/synthetic/metadata.json",
    log:
        log_path("make_synthetic"),
    benchmark:
        benchmark_path("make_synthetic")
    priority: CONNECTOME_STAGE_PRIORITY
    conda:
        ENV
    params:
        config=job_config("make_synthetic"),
    script:
        "../scripts/make_synthetic.py"


rule download_flywire:
    output:
        f"{RESULTS}/raw/flywire/{{fafb_file}}",
    log:
        log_path("download_flywire", "{fafb_file}"),
    benchmark:
        benchmark_path("download_flywire", "{fafb_file}")
    priority: CONNECTOME_STAGE_PRIORITY
    conda:
        ENV
    params:
        config=job_config("download_flywire"),
    script:
        "../scripts/download_flywire.py"


rule prepare_connectome:
    input:
        connections=raw_fafb(
            CONNECTOME["flywire"]["connections_file"]
            if CONNECTOME["source"] == "flywire"
            else "connections.csv.gz"
        ),
        classification=raw_fafb("classification.csv.gz"),
        cell_types=raw_fafb("consolidated_cell_types.csv.gz"),
        column_assignment=raw_fafb("column_assignment.csv.gz"),
    output:
        neurons=f"{RESULTS}/connectome/fly/neurons.parquet",
        weights=f"{RESULTS}/connectome/fly/weights.npz",
        ports=f"{RESULTS}/connectome/fly/ports.parquet",
        stats=f"{RESULTS}/connectome/fly/stats.json",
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
        config=job_config("prepare_connectome"),
    script:
        "../scripts/prepare_connectome.py"


rule make_smallworld:
    input:
        fly=wiring_folder_files("fly"),
    output:
        neurons=f"{RESULTS}/connectome/smallworld/neurons.parquet",
        weights=f"{RESULTS}/connectome/smallworld/weights.npz",
        ports=f"{RESULTS}/connectome/smallworld/ports.parquet",
        stats=f"{RESULTS}/connectome/smallworld/stats.json",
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
        config=job_config("make_smallworld"),
    script:
        "../scripts/make_smallworld.py"


rule make_rewired:
    input:
        fly=wiring_folder_files("fly"),
    output:
        neurons=f"{RESULTS}/connectome/rewired/neurons.parquet",
        weights=f"{RESULTS}/connectome/rewired/weights.npz",
        ports=f"{RESULTS}/connectome/rewired/ports.parquet",
        stats=f"{RESULTS}/connectome/rewired/stats.json",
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
        config=job_config("make_rewired"),
    script:
        "../scripts/make_rewired.py"
