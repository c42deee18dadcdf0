# Shared by the rule files (validated config, wildcard constraints, path helpers).
import functools
import os
import re
import sys
from pathlib import Path
from types import SimpleNamespace

import flynn.analysis.paper_table
import flynn.config
import flynn.dagger.memory
import flynn.errors
import flynn.jobs
import flynn.models.imagenet
import flynn.numerics
import flynn.protocol
import flynn.roster
import flynn.tracking
import flynn.variants
from flynn.connectome.flywire import required_files
from flynn.connectome.prepare import PAPER_V783
from flynn.connectome.synthetic import FILE_NAMES as SYNTHETIC_FILES
from flynn.env.conditions import VISION_STUDY
from flynn.evaluate.settings import evaluation_settings
from flynn.io import CONNECTOME_FILES
from flynn.env.conditions import EVAL_CONDITIONS

# Fails before any job runs, with one line naming the bad key.
try:
    _resolved = flynn.config.resolve(
        config,
        flynn.config.load_schema(Path(REPO_ROOT) / flynn.config.SCHEMA_RELATIVE_PATH),
    )
except flynn.config.ConfigError as error:
    raise WorkflowError(f"invalid configuration: {error}") from None
config.clear()
config.update(_resolved)

# Portable mode: the variables that pin every library's CPU kernels, set here because NumPy
# and MKL read them once, when a job's process loads them; every job inherits them and checks
# them (flynn.numerics). Native mode sets none.
try:
    flynn.numerics.apply(config["reproducibility"])
except flynn.errors.FlynnError as error:
    raise WorkflowError(f"invalid configuration: {error}") from None

# The keys of the paper's protocol this configuration does not follow (Table 1's caption):
# those this preset changes, and the deliberate deviations every preset shares (the protocol
# gives their reasons; `flynn protocol` lists them).
_PROTOCOL_ROWS = flynn.protocol.compare(
    config,
    flynn.protocol.load_protocol(
        Path(REPO_ROOT) / flynn.protocol.PROTOCOL_RELATIVE_PATH
    ),
)
PROTOCOL_DEVIATIONS = {
    "preset": [row.key for row in flynn.protocol.undeclared(_PROTOCOL_ROWS)],
    "deliberate": [row.key for row in flynn.protocol.deliberate(_PROTOCOL_ROWS)],
}

# This run's folder: results/ for the default run, results/runs/<run>/ for a named one
# (flynn.variants), which reads the default run's files where they are exactly its own.
RUN_NAME = config["run"]
DEFAULT_RESULTS = flynn.variants.DEFAULT_RESULTS
RESULTS = flynn.variants.results_folder(RUN_NAME)
# MLflow (flynn.tracking): where the training and evaluation jobs log, passed as resources
# (not params) so that where runs are logged never reruns a job. One experiment per
# configuration, named by the hash of everything but the tracking section itself.
TRACKING = config["tracking"]
TRACKING_RESOURCES = {
    "tracking_uri": (
        (TRACKING["uri"] or f"sqlite:///{RESULTS}/mlflow.db")
        if TRACKING["enabled"]
        else ""
    ),
    "tracking_experiment": flynn.tracking.experiment_name(
        config["preset"],
        flynn.config.config_sha256(
            {k: v for k, v in config.items() if k != "tracking"}
        ),
    ),
}
CONNECTOME = config["connectome"]
ENV = "../envs/flynn.yaml"
DAGGER = config["dagger"]
# Independent training runs: results/models/<model>/seed<k>/ and results/eval/<model>/seed<k>/.
# Every model has the first (the figures' run); dagger.model_training_seeds may give a model
# fewer than the others.
TRAINING_SEEDS = DAGGER["training_seeds"]
# (model, training seed) of every trained model's runs, null draws aside.
MODEL_RUNS = [
    (model, seed)
    for model in DAGGER["models"]
    for seed in flynn.config.training_seeds_of(config, model)
]
FLYWIRE_FILES = required_files(CONNECTOME["flywire"]["connections_file"])

# A local run schedules against this machine's memory unless --resources mem_mb says
# otherwise, so that two large jobs (the paper's CNN micro-batch takes ~22 GB) never run side
# by side into the OOM killer. The executor is not known while the Snakefile is read, so a
# cluster run is told by its job limit (--jobs, which every cluster profile sets; a local run
# gives --cores): its scheduler then places the jobs, and its requests stay as asked.
if (
    workflow.global_resources["_nodes"].value is None
    and "mem_mb" not in workflow.global_resources
):
    workflow.register_resource("mem_mb", flynn.jobs.machine_memory_mb())

# The wiring's size as the configuration fixes it, before prepare_connectome has counted it:
# the synthetic brain's targets, or FlyWire v783 as the paper counts it.
if CONNECTOME["source"] == "synthetic":
    WIRING_SIZE = (
        CONNECTOME["synthetic"]["n_neurons"],
        int(
            CONNECTOME["synthetic"]["n_neurons"]
            * CONNECTOME["synthetic"]["mean_out_degree"]
        ),
    )
else:
    WIRING_SIZE = (PAPER_V783["neurons"], PAPER_V783["connections"])


def training_mem_mb(wildcards):
    """A training job's memory request (flynn.dagger.memory): its model, micro-batch, chunk
    length and wiring size."""
    return flynn.dagger.memory.training_request_mb(
        config, wildcards.model, *WIRING_SIZE
    )


# Null wirings (connectome.nulls): each draw is a model of its own (flynn.roster).
NULL_DRAWS = flynn.config.null_draws(config)


wildcard_constraints:
    wiring="|".join(sorted(flynn.roster.wirings())),
    model="|".join([*flynn.roster.names(), *(draw.model for draw in NULL_DRAWS)]),
    null_family="|".join(flynn.roster.NULL_FAMILIES),
    draw=r"[1-9]\d*",
    iteration=r"\d+",
    training_seed=r"\d+",
    condition="|".join(EVAL_CONDITIONS),
    shard=r"\d+",
    fafb_file="|".join(re.escape(name) for name in FLYWIRE_FILES),
    backbone="|".join(
        re.escape(Path(name).stem) for name in flynn.models.imagenet.FILES.values()
    ),


def raw_fafb(name):
    """Path of one FAFB-format input file for the configured connectome source."""
    return f"{raw_root()}/raw/{CONNECTOME['source']}/{name}"


def log_path(rule_name, *parts):
    """results/logs/<rule>/<parts>.log"""
    return os.path.join(RESULTS, "logs", rule_name, *parts) + ".log"


def benchmark_path(rule_name, *parts):
    """results/benchmarks/<rule>/<parts>.tsv"""
    return os.path.join(RESULTS, "benchmarks", rule_name, *parts) + ".tsv"


def wiring_files(wildcards):
    """The prepared wiring a connectome model is built on (none for the CNNs): the jobs build
    the model from the folder these files are in."""
    wiring = flynn.roster.by_name(wildcards.model).wiring
    if wiring is None:
        return []
    return wiring_folder_files(wiring)


def wiring_folder_files(wiring):
    """The prepared files of ``wiring`` (fly, smallworld, rewired, <null family>/draw<k>)."""
    return expand(
        f"{wiring_root(wiring)}/connectome/{wiring}/{{name}}", name=CONNECTOME_FILES
    )


# torchvision's files, checked against their published (or first-recorded) sha256: one copy
# for every run, the default's and the named ones' (the models read them from here).
IMAGENET_FOLDER = f"{DEFAULT_RESULTS}/raw/imagenet"


def backbone_weights(wildcards):
    """torchvision's ImageNet weights a CNN starts from (none with random initialisation)."""
    if (
        flynn.roster.by_name(wildcards.model).is_connectome
        or config["models"]["vision"]["pretrained"] != "imagenet"
    ):
        return []
    return [
        str(
            flynn.models.imagenet.weights_path(
                flynn.roster.base_name(wildcards.model), IMAGENET_FOLDER
            )
        )
    ]


# One training run's folder (the rules' wildcards spelled out).
RUN = "{model}/seed{training_seed}"


def run_folder(kind, wildcards):
    """results/<kind>/<model>/seed<k> of the job's training run (kind: models or eval)."""
    return training_run_folder(kind, wildcards.model, wildcards.training_seed)


def training_run_folder(kind, model, seed):
    """<results>/<kind>/<model>/seed<seed> (kind: models or eval): the default run's where
    this named run reuses that training run's files of ``kind``, else this run's."""
    return f"{training_run_root(kind, model, int(seed))}/{kind}/{model}/seed{seed}"


def final_checkpoint(wildcards):
    """The training run's last checkpoint (what its evaluations and films drive)."""
    return f"{run_folder('models', wildcards)}/iter{FINAL_ITERATION}/checkpoint.pt"


def merged_evaluation(kind):
    """The training run's merged evaluation of the job's condition ("" or ".trajectories")."""

    def path(wildcards):
        return f"{run_folder('eval', wildcards)}/{wildcards.condition}{kind}.parquet"

    return path


def previous_checkpoint(wildcards):
    """Iteration i collects and trains starting from iteration i - 1's weights."""
    iteration = int(wildcards.iteration)
    if iteration == 1:
        return []
    return f"{run_folder('models', wildcards)}/iter{iteration - 1}/checkpoint.pt"


def cumulative_shards(wildcards):
    """Every shard collected for the training run up to this iteration (the DAgger pool)."""
    return [
        f"{run_folder('models', wildcards)}/iter{i}/data/shard{s}.parquet"
        for i in range(1, int(wildcards.iteration) + 1)
        for s in range(DAGGER["shards"])
    ]


# Scheduling on a few cores: each model is a chain (collect -> train per iteration, then its
# evaluations and analysis), and the run ends when the chain with the most work left ends. So a
# job's priority is the work of its chain still ahead of it, in seconds (critical-path
# scheduling): the job-seconds per DAgger iteration and for the evaluations (with the PCA) of
# each model, measured on the default preset with two cores (docs/performance.md,
# "The default DAG"; the roster's costs). Priorities order jobs only; results never depend on them.
# Below the connectome stage's priority (connectome.smk), which every connectome chain waits on.
def model_chain_priority(wildcards):
    """Seconds of its model's chain still ahead of the job (iterations left, then the
    evaluations): the longest remaining chain goes first."""
    model = wildcards.model
    left = (
        FINAL_ITERATION - int(wildcards.iteration) + 1
        if "iteration" in wildcards.keys()
        else 0
    )
    costs = flynn.roster.by_name(model).costs
    return costs.seconds_per_iteration * left + costs.seconds_of_evaluation


def job_config(rule):
    """The configuration a job of ``rule`` reads (flynn.jobs.job_config): its params entry
    ``config``, the only configuration its script sees, so what reruns a job is what it reads.
    """

    def of(wildcards):
        return flynn.jobs.job_config(config, rule, wildcards)

    return of


# Evaluation and analysis targets.
EVALUATION = config["evaluation"]
try:
    EVALUATION_SETTINGS = evaluation_settings(config)
except ValueError as error:
    raise WorkflowError(f"invalid configuration: {error}") from None
FINAL_ITERATION = DAGGER["iterations"]
FIGURES = f"{RESULTS}/figures"


def condition_state_stride(wildcards):
    """Hidden-state stride of the job's condition: passed derived, so that editing which
    conditions keep states reruns only the conditions that change."""
    return EVALUATION_SETTINGS.state_stride_for(wildcards.condition)


def evaluation_gpus(wildcards):
    """GPUs an evaluation job asks for (the CNNs evaluate on the CPU)."""
    return (
        EVALUATION["connectome_gpus"]
        if flynn.roster.by_name(wildcards.model).is_connectome
        else 0
    )


def evaluation_shards(suffix):
    """The shard files of the job's model and condition that merge_evaluation gathers."""

    def files(wildcards):
        folder = os.path.join(run_folder("eval", wildcards), wildcards.condition)
        return [
            os.path.join(folder, f"shard{shard}{suffix}")
            for shard in range(EVALUATION["shards"])
        ]

    return files


def merged_evaluations(kind, first_run_only=False):
    """Merged per-(model, training run, condition) files of every evaluated model ("" or
    ".trajectories"): of all its runs, or of the first run only."""
    return [
        f"{training_run_folder('eval', model, seed)}/{condition}{kind}.parquet"
        for model, seed in MODEL_RUNS
        if not first_run_only or seed == TRAINING_SEEDS[0]
        for condition in EVALUATION["conditions"]
    ]


def training_run_files(name):
    """``name`` (train_log.parquet, validation.json) of every iteration of every model's
    training runs."""
    return [
        f"{training_run_folder('models', model, seed)}/iter{iteration}/{name}"
        for model, seed in MODEL_RUNS
        for iteration in range(1, FINAL_ITERATION + 1)
    ]


def figure_pair(name):
    """PDF and PNG of one figure."""
    return multiext(f"{FIGURES}/{name}", ".pdf", ".png")


# One GIF per model and condition filmed (evaluation.film_conditions: every condition unless
# it says otherwise), of the first training run (rule film_examples).
EPISODE_FILMS = [
    f"{FIGURES}/episodes/{model}/seed{TRAINING_SEEDS[0]}/{condition}.gif"
    for model in DAGGER["models"]
    for condition in EVALUATION["conditions"]
    if condition in EVALUATION["film_conditions"].get(model, EVALUATION["conditions"])
]


EVALUATION_FIGURES = [
    f"{FIGURES}/{name}.{ext}"
    for name in (
        "performance",
        "trajectories_flynn",
        "trajectories_realistic",
        "trajectories_vision_loss",
        "arena",
        "aggregate",
        "training",
    )
    for ext in ("pdf", "png")
]


ANALYSIS = config["analysis"]
PCA_CONDITIONS = list(VISION_STUDY)
# Only models this run trains are analysed (asking for others would train them too).
PCA_MODELS = [m for m in ANALYSIS["models"] if m in DAGGER["models"]]
PCA_TARGETS = (
    [f"{RESULTS}/analysis/pca_summary.tex", *figure_pair("pca_kde")]
    if PCA_MODELS
    else []
)


def state_shards(suffix):
    """Per-shard evaluation files of one training run's four vision conditions."""

    def files(wildcards):
        return expand(
            f"{run_folder('eval', wildcards)}/{{condition}}/shard{{shard}}{suffix}",
            condition=PCA_CONDITIONS,
            shard=range(EVALUATION["shards"]),
        )

    return files


def null_comparison_inputs():
    """The merged evaluations compare_nulls reads: FLYNN's and every draw's, for the training
    runs each family is compared on."""
    files = []
    for entry in config["connectome"]["nulls"]:
        models = [
            flynn.roster.NULL_BASE_MODEL,
            *(d.model for d in NULL_DRAWS if d.family == entry["family"]),
        ]
        files += [
            f"{training_run_folder('eval', model, seed)}/{condition}.parquet"
            for model in models
            for seed in entry["training_seeds"]
            for condition in EVALUATION["conditions"]
        ]
    return list(dict.fromkeys(files))


# The variants beside their base models (flynn.analysis.controls): in a run that trains one.
VARIANT_MODELS = [m for m in DAGGER["models"] if flynn.roster.by_name(m).variant_of]
VARIANT_TARGETS = (
    [f"{RESULTS}/controls.csv", f"{RESULTS}/controls.tex"] if VARIANT_MODELS else []
)


def variant_comparison_inputs():
    """The merged evaluations the variants' table reads: FLYNN's, every variant's and its base
    model's, of all their training runs."""
    compared = {"flynn", *VARIANT_MODELS}
    compared |= {flynn.roster.by_name(m).variant_of for m in VARIANT_MODELS}
    return [
        f"{training_run_folder('eval', model, seed)}/{condition}.parquet"
        for model, seed in MODEL_RUNS
        if model in compared
        for condition in EVALUATION["conditions"]
    ]


# This run against the paper's Table I and claims (flynn.analysis.paper_comparison).
PAPER_TABLE_ROWS = flynn.analysis.paper_table.read_paper_table(
    Path(REPO_ROOT) / flynn.analysis.paper_table.PAPER_TABLE_RELATIVE_PATH
)
PAPER_COMPARISON_TARGETS = [
    f"{RESULTS}/paper_comparison.csv",
    f"{RESULTS}/paper_claims.csv",
]
# The internal-state claim compares FLYNN's first training run with SmallWorldNet's.
PAPER_STATE_MODELS = [m for m in ("flynn", "smallworld") if m in PCA_MODELS]


NULL_TARGETS = (
    [f"{RESULTS}/nulls.csv", f"{RESULTS}/nulls.tex", *figure_pair("nulls")]
    if NULL_DRAWS
    else []
)


def raw_files(root):
    """The FAFB-format files of the configured source under ``root``."""
    if CONNECTOME["source"] == "synthetic":
        return [
            *expand(f"{root}/raw/synthetic/{{name}}", name=SYNTHETIC_FILES),
            f"{root}/raw/synthetic/metadata.json",
        ]
    return [f"{root}/raw/flywire/{name}" for name in FLYWIRE_FILES]


def run_files_of(kind, model, seed, root):
    """The files of training run (model, seed) of ``kind`` under ``root``: "models" (every
    iteration's shards, checkpoint, loss log and validation), or "eval" (every condition's
    shards, with the states, and merged files)."""
    files = []
    if kind == "models":
        for iteration in range(1, FINAL_ITERATION + 1):
            folder = f"{root}/models/{model}/seed{seed}/iter{iteration}"
            files += [
                f"{folder}/data/shard{s}.parquet" for s in range(DAGGER["shards"])
            ]
            files += [
                f"{folder}/{name}"
                for name in ("checkpoint.pt", "train_log.parquet", "validation.json")
            ]
        return files
    for condition in EVALUATION["conditions"]:
        folder = f"{root}/eval/{model}/seed{seed}/{condition}"
        files += [f"{folder}.parquet", f"{folder}.trajectories.parquet"]
        files += [
            f"{folder}/shard{s}{suffix}"
            for s in range(EVALUATION["shards"])
            for suffix in (".parquet", ".trajectories.parquet", ".states.npy")
        ]
    return files


# What a named run reads from the default run (flynn.variants): a stage's files where the
# whole lineage was made by the jobs this run would run, else it builds its own. Decided once,
# when the Snakefile is read; the default run reads its own folder throughout.
REUSE = (
    flynn.variants.Reuse(
        config=config,
        code=flynn.variants.current_code(),
        repo=Path(REPO_ROOT),
        extra_params={"evaluate_policy": {"state_stride": condition_state_stride}},
    )
    if RUN_NAME
    else None
)


@functools.cache
def _root_of(files):
    """The default run's folder when every one of ``files`` (a tuple of its paths) may be
    reused, else this run's."""
    if not REUSE.all_reusable(files):
        return RESULTS
    return DEFAULT_RESULTS


def raw_root():
    """Where this run's FAFB-format files are."""
    if REUSE is None:
        return RESULTS
    return _root_of(tuple(raw_files(DEFAULT_RESULTS)))


def wiring_root(wiring):
    """Where this run's prepared ``wiring`` is."""
    if REUSE is None:
        return RESULTS
    return _root_of(
        tuple(
            f"{DEFAULT_RESULTS}/connectome/{wiring}/{name}" for name in CONNECTOME_FILES
        )
    )


def training_run_root(kind, model, seed):
    """Where training run (model, seed)'s files of ``kind`` (models, eval) are; its
    evaluations are reused only with its training."""
    if REUSE is None:
        return RESULTS
    own = run_files_of(kind, model, seed, DEFAULT_RESULTS)
    if kind == "eval":
        own = [*run_files_of("models", model, seed, DEFAULT_RESULTS), *own]
    return _root_of(tuple(own))


# Every training run the DAG trains and evaluates, (model, training seed), null draws included.
TRAINING_RUNS = MODEL_RUNS + [
    (draw.model, seed) for draw in NULL_DRAWS for seed in draw.training_seeds
]
# Every evaluation job's episodes (its first output): what track_evaluations reads.
EVALUATION_JOB_FILES = [
    f"{training_run_folder('eval', model, seed)}/{condition}/shard{shard}.parquet"
    for model, seed in TRAINING_RUNS
    for condition in EVALUATION["conditions"]
    for shard in range(EVALUATION["shards"])
]


def intermediate_files():
    """Every file the run's jobs write on the way to its results, besides the targets. The
    manifest records each one, and as targets of rule all a missing one (its job failed and
    Snakemake removed it, or it was deleted) is rebuilt by a plain run, with what was made
    from it; otherwise Snakemake treats it as a temporary file, rebuilt only when something
    downstream must rerun. A named run's list leaves out the default run's files it reuses.
    """
    files = raw_files(RESULTS) if raw_root() == RESULTS else []
    for wiring in [*flynn.roster.wirings(), *(draw.wiring for draw in NULL_DRAWS)]:
        if wiring_root(wiring) == RESULTS:
            files += wiring_folder_files(wiring)
    for model, seed in TRAINING_RUNS:
        files += [
            weights
            for weights in backbone_weights(SimpleNamespace(model=model))
            if weights.startswith(f"{RESULTS}/")
        ]
        for kind in ("models", "eval"):
            if training_run_root(kind, model, seed) == RESULTS:
                files += run_files_of(kind, model, seed, RESULTS)
    # The tables beside the figures and Table 1's LaTeX.
    files += [
        f"{RESULTS}/{name}"
        for name in ("table1.csv", "table1_seeds.csv", "aggregate.csv")
    ]
    files += [
        f"{RESULTS}/analysis/{model}/seed{seed}/pca.{kind}"
        for model, seed in MODEL_RUNS
        if model in PCA_MODELS
        for kind in ("json", "npz")
    ]
    return list(dict.fromkeys(files))


INTERMEDIATE_FILES = intermediate_files()


# A named run says what it reads from the default run, and why it builds the rest itself.
if REUSE is not None:
    for _name in [*flynn.roster.wirings(), *(draw.wiring for draw in NULL_DRAWS)]:
        _files = [
            f"{DEFAULT_RESULTS}/connectome/{_name}/{name}" for name in CONNECTOME_FILES
        ]
        print(
            flynn.variants.describe(RUN_NAME, f"wiring {_name}", _files, REUSE),
            file=sys.stderr,
        )
    for _model, _seed in TRAINING_RUNS:
        for _kind in ("models", "eval"):
            _files = run_files_of(_kind, _model, _seed, DEFAULT_RESULTS)
            _what = f"{_kind} of {_model}/seed{_seed}"
            print(
                flynn.variants.describe(RUN_NAME, _what, _files, REUSE), file=sys.stderr
            )
