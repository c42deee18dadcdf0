# Shared by the rule files. The resolved configuration, the run plan (flynn.runplan, what the
# DAG holds, where each file is), and the functions of the rules' wildcards that read it.
from pathlib import Path

import flynn.analysis.paper_table
import flynn.dagger.memory
import flynn.errors
import flynn.jobs
import flynn.layout
import flynn.provenance
import flynn.roster
import flynn.runplan
import flynn.variants
from flynn.connectome.synthetic import FILE_NAMES as SYNTHETIC_FILES
from flynn.evaluate.settings import evaluation_settings

# Fails before any job runs, with one line naming the bad key; sets portable mode's numerics
# pins for every job (and says which).
try:
    _resolved = flynn.runplan.resolve_for_workflow(config, Path(REPO_ROOT))
    EVALUATION_SETTINGS = evaluation_settings(_resolved)
except (flynn.errors.FlynnError, ValueError) as error:
    raise WorkflowError(f"invalid configuration: {error}") from None
config.clear()
config.update(_resolved)

# This run's folder: results/ for the default run, results/runs/<run>/ for a named one, which
# reads the default run's files where they are exactly its own (flynn.variants). The reuse
# check reads the rules' params, so the files it decides are asked for when the DAG is built
# (the input functions below), after every rule is defined.
PLAN = flynn.runplan.RunPlan(
    config,
    (
        flynn.variants.Reuse(
            params_of=flynn.runplan.rule_params_of(rules),
            code=flynn.variants.current_code(),
            repo=Path(REPO_ROOT),
        )
        if config["run"]
        else None
    ),
)
RESULTS = PLAN.results
# One folder, one preset: a run of another preset than the one the folder's files were made by
# is refused here, in one line naming both (flynn.variants.check_folder).
try:
    flynn.variants.check_folder(RESULTS, config, workflow.overwrite_configfiles)
except flynn.errors.FlynnError as error:
    raise WorkflowError(str(error)) from None
FIGURES = flynn.layout.figures(RESULTS)
ENV = "../envs/flynn.yaml"
CONNECTOME = config["connectome"]
DAGGER = config["dagger"]
EVALUATION = config["evaluation"]
FINAL_ITERATION = PLAN.final_iteration
FIRST_SEED = PLAN.first_seed
PROTOCOL_DEVIATIONS = flynn.runplan.protocol_deviations(config, Path(REPO_ROOT))
TRACKING_RESOURCES = flynn.runplan.tracking_resources(config, RESULTS)
PAPER_TABLE_ROWS = flynn.analysis.paper_table.read_paper_table(
    Path(REPO_ROOT) / flynn.analysis.paper_table.PAPER_TABLE_RELATIVE_PATH
)
# One training run's folder (the rules' wildcards spelled out).
RUN = "{model}/seed{training_seed}"

# A local run schedules against this machine's memory unless --resources mem_mb says
# otherwise, so that two large jobs (the paper's CNN micro-batch takes ~22 GB) never run side
# by side into the OOM killer. A cluster run (--jobs, which every cluster profile sets) has no
# node count of None: its scheduler places the jobs, and its requests stay as asked.
if workflow.nodes is None and "mem_mb" not in workflow.global_resources:
    workflow.register_resource("mem_mb", flynn.jobs.machine_memory_mb())


wildcard_constraints:
    **PLAN.wildcard_constraints(),


def planned(files, *args, **kwargs):
    """An input function giving the run plan's ``files(*args, **kwargs)`` when the DAG is
    built (a named run's reuse check needs every rule defined)."""
    return lambda wildcards: files(*args, **kwargs)


def log_path(rule_name, *parts):
    """results/logs/<rule>/<parts>.log"""
    return flynn.layout.log(RESULTS, rule_name, *parts)


def benchmark_path(rule_name, *parts):
    """results/benchmarks/<rule>/<parts>.tsv"""
    return flynn.layout.benchmark(RESULTS, rule_name, *parts)


def figure_pair(name):
    """PDF and PNG of one figure."""
    return flynn.layout.figure_files(RESULTS, name)


def job_config(*keys):
    """A rule's params entry ``config``: the dotted ``keys`` of the configuration its jobs read
    (with preset and reproducibility; flynn.jobs.rule_job_config), the only configuration its
    script sees, so what reruns a job is what it reads."""
    return lambda wildcards: flynn.jobs.rule_job_config(config, keys)


# The configurations of the jobs that read by their wildcards (flynn.jobs).
def training_job_config(wildcards):
    """A collection or training job's: its model family's sections and its training run."""
    return flynn.jobs.training_job_config(
        config, wildcards.model, int(wildcards.training_seed)
    )


def evaluation_job_config(wildcards):
    """An evaluation or film job's: the episodes, its model family's section, its run."""
    return flynn.jobs.evaluation_job_config(
        config, wildcards.model, int(wildcards.training_seed)
    )


def null_wiring_job_config(wildcards):
    """A null wiring draw's: its family's section and seed."""
    return flynn.jobs.null_wiring_job_config(
        config, wildcards.null_family, int(wildcards.draw)
    )


# Inputs of one job, from its wildcards.
def wiring_files(wildcards):
    """The prepared wiring a connectome model is built on (none for the CNNs)."""
    wiring = flynn.roster.by_name(wildcards.model).wiring
    return [] if wiring is None else PLAN.wiring_files(wiring)


def backbone_weights(wildcards):
    """torchvision's ImageNet weights a CNN starts from (none with random initialisation)."""
    return PLAN.backbone_weights(wildcards.model)


def previous_checkpoint(wildcards):
    """Iteration i collects and trains from iteration i - 1's weights (none for the first)."""
    previous = PLAN.previous_checkpoint(
        wildcards.model, wildcards.training_seed, wildcards.iteration
    )
    return previous or []


def final_checkpoint(wildcards):
    """The training run's last checkpoint (what its evaluations and films drive)."""
    return PLAN.checkpoint(wildcards.model, wildcards.training_seed, FINAL_ITERATION)


def cumulative_shards(wildcards):
    """Every shard collected for the training run up to this iteration (the DAgger pool)."""
    return PLAN.cumulative_shards(
        wildcards.model, wildcards.training_seed, wildcards.iteration
    )


def merged_evaluation(kind):
    """The training run's merged evaluation of the job's condition ("" or ".trajectories")."""
    return lambda w: PLAN.merged_evaluation(w.model, w.training_seed, w.condition, kind)


def evaluation_shards(suffix, conditions=None):
    """The training run's evaluation shards with ``suffix``: of the job's condition (what
    merge_evaluation gathers), or of every one of ``conditions`` (what the PCA reads).
    """
    return lambda w: PLAN.evaluation_shards(
        w.model, w.training_seed, conditions or [w.condition], suffix
    )


def condition_state_stride(wildcards):
    """Hidden-state stride of the job's condition: passed derived, so that editing which
    conditions keep states reruns only the conditions that change."""
    return EVALUATION_SETTINGS.state_stride_for(wildcards.condition)


def evaluation_gpus(wildcards):
    """GPUs an evaluation job asks for (the CNNs evaluate on the CPU)."""
    if flynn.roster.by_name(wildcards.model).is_wired:
        return EVALUATION["connectome_gpus"]
    return 0


def training_mem_mb(wildcards):
    """A training job's memory request (flynn.dagger.memory): its model, micro-batch, chunk
    length and wiring size."""
    return flynn.dagger.memory.training_request_mb(
        config, wildcards.model, *PLAN.wiring_size()
    )


# Scheduling on a few cores: each model is a chain (collect -> train per iteration, then its
# evaluations and analysis), and the run ends when the chain with the most work left ends. So a
# job's priority is the work of its chain still ahead of it, in seconds (critical-path
# scheduling), from the roster's measured costs (docs/performance.md, "The default DAG").
# Priorities order jobs only; results never depend on them. Below the connectome stage's
# priority (connectome.smk), which every connectome chain waits on.
def model_chain_priority(wildcards):
    """Seconds of its model's chain still ahead of the job (iterations left, then the
    evaluations): the longest remaining chain goes first."""
    left = 0
    if "iteration" in wildcards.keys():
        left = FINAL_ITERATION - int(wildcards.iteration) + 1
    costs = flynn.roster.by_name(wildcards.model).costs
    return costs.seconds_per_iteration * left + costs.seconds_of_evaluation
