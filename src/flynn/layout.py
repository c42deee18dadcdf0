"""Where every file of a run lives under its results folder: one function per artefact.

The workflow's rules, the CLI, replay and rerun spell paths through these functions only, so
the layout is written down once. Every function takes the run's folder (``results`` or
``results/runs/<run>``) first; its other arguments are formatted as given, so a rule passes
Snakemake's wildcards as text (``checkpoint(root, "{model}", "{training_seed}",
"{iteration}")``) and code passes values.

    <root>/raw/<source>/<file>                       FAFB-format input (synthetic or FlyWire)
    <root>/raw/imagenet/<file>.pth                   torchvision's ImageNet weights
    <root>/connectome/<wiring>/<file>                a prepared wiring (fly, smallworld, ...)
    <root>/models/<model>/seed<k>/iter<i>/           one DAgger iteration of training run k:
        data/shard<s>.parquet, checkpoint.pt, train_log.parquet, validation.json
    <root>/eval/<model>/seed<k>/<condition>/shard<s>{.parquet,.trajectories.parquet,.states.npy}
    <root>/eval/<model>/seed<k>/<condition>{,.trajectories}.parquet   merged over shards
    <root>/analysis/<model>/seed<k>/pca.{json,npz}, <root>/analysis/pca_summary.tex
    <root>/figures/<name>.{pdf,png}, <root>/figures/episodes/<model>/seed<k>/<condition>.gif
    <root>/logs/<rule>/<parts>.log, <root>/benchmarks/<rule>/<parts>.tsv
    <root>/provenance/manifest.json, <root>/tracking/evaluations.csv
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

from flynn.io import CONNECTOME_FILES

# The default run's folder, relative to the working directory (named runs: results/runs/<name>).
RESULTS = "results"
# Which configuration a results folder's files belong to (flynn.variants.check_folder).
FOLDER_STAMP = "provenance/run.json"
# The run's manifest: every file of its DAG with its sidecar (flynn.provenance.build_manifest).
MANIFEST = "provenance/manifest.json"

# The parts of a DAgger iteration's training job (train_dagger's outputs).
ITERATION_FILES = ("checkpoint.pt", "train_log.parquet", "validation.json")
# The per-shard files of an evaluation job (evaluate_policy's outputs).
EVALUATION_SHARD_SUFFIXES = (".parquet", ".trajectories.parquet", ".states.npy")
# Merged evaluation kinds: the episodes ("") and their trajectories.
MERGED_KINDS = ("", ".trajectories")
IMAGENET = "raw/imagenet"


def raw_file(root: Any, source: Any, name: Any) -> str:
    """A FAFB-format input file of ``source`` (synthetic, flywire)."""
    return f"{root}/raw/{source}/{name}"


def imagenet_folder(root: Any) -> str:
    """The folder of torchvision's ImageNet weights (flynn.models.imagenet.weights_path)."""
    return f"{root}/{IMAGENET}"


def wirings_folder(root: Any) -> str:
    """The folder of every prepared wiring (one sub-folder each)."""
    return f"{root}/connectome"


def wiring_file(root: Any, wiring: Any, name: Any) -> str:
    """One prepared file of ``wiring`` (fly, smallworld, rewired, <null family>/draw<k>)."""
    return f"{wirings_folder(root)}/{wiring}/{name}"


def wiring_files(root: Any, wiring: Any) -> list[str]:
    """Every prepared file of ``wiring`` (flynn.io.CONNECTOME_FILES)."""
    return [wiring_file(root, wiring, name) for name in CONNECTOME_FILES]


def training_run(root: Any, kind: str, model: Any, seed: Any) -> str:
    """The folder of training run ``seed`` of ``model``: its training (``kind`` models) or its
    evaluations (``kind`` eval)."""
    return f"{root}/{kind}/{model}/seed{seed}"


def iteration_folder(root: Any, model: Any, seed: Any, iteration: Any) -> str:
    """One DAgger iteration's folder of a training run."""
    return f"{training_run(root, 'models', model, seed)}/iter{iteration}"


def dagger_shard(root: Any, model: Any, seed: Any, iteration: Any, shard: Any) -> str:
    """One collection job's episodes (collect_dagger)."""
    return f"{iteration_folder(root, model, seed, iteration)}/data/shard{shard}.parquet"


def iteration_file(root: Any, model: Any, seed: Any, iteration: Any, name: str) -> str:
    """One of the training job's files (``ITERATION_FILES``)."""
    if name not in ITERATION_FILES:
        raise ValueError(f"{name!r}: not a training job's file ({', '.join(ITERATION_FILES)})")
    return f"{iteration_folder(root, model, seed, iteration)}/{name}"


def checkpoint(root: Any, model: Any, seed: Any, iteration: Any) -> str:
    """The weights after one DAgger iteration."""
    return iteration_file(root, model, seed, iteration, "checkpoint.pt")


def evaluation_shard(
    root: Any, model: Any, seed: Any, condition: Any, shard: Any, suffix: str = ".parquet"
) -> str:
    """One evaluation job's file (``suffix`` one of ``EVALUATION_SHARD_SUFFIXES``)."""
    if suffix not in EVALUATION_SHARD_SUFFIXES:
        raise ValueError(f"{suffix!r}: not an evaluation shard's suffix")
    return f"{training_run(root, 'eval', model, seed)}/{condition}/shard{shard}{suffix}"


def merged_evaluation(root: Any, model: Any, seed: Any, condition: Any, kind: str = "") -> str:
    """A training run's merged evaluation of one condition (``kind`` "" or ".trajectories")."""
    if kind not in MERGED_KINDS:
        raise ValueError(f"{kind!r}: not a merged evaluation kind")
    return f"{training_run(root, 'eval', model, seed)}/{condition}{kind}.parquet"


def training_files(root: Any, model: Any, seed: Any, *, iterations: int, shards: int) -> list[str]:
    """Every file of a training run's training: each iteration's ``shards`` collection shards
    and its training job's files."""
    files: list[str] = []
    for iteration in range(1, iterations + 1):
        files += [dagger_shard(root, model, seed, iteration, s) for s in range(shards)]
        files += [iteration_file(root, model, seed, iteration, n) for n in ITERATION_FILES]
    return files


def evaluation_files(
    root: Any, model: Any, seed: Any, *, conditions: Iterable[str], shards: int
) -> list[str]:
    """Every file of a training run's evaluations: per condition the merged files and every
    shard's files."""
    files: list[str] = []
    for condition in conditions:
        files += [merged_evaluation(root, model, seed, condition, kind) for kind in MERGED_KINDS]
        files += [
            evaluation_shard(root, model, seed, condition, s, suffix)
            for s in range(shards)
            for suffix in EVALUATION_SHARD_SUFFIXES
        ]
    return files


def pca_file(root: Any, model: Any, seed: Any, ext: str) -> str:
    """One training run's PCA of its hidden states (``ext`` json or npz)."""
    return f"{root}/analysis/{model}/seed{seed}/pca.{ext}"


def table(root: Any, name: str) -> str:
    """A run-level table or record (table1.csv, controls.tex, paper_claims.csv, ...)."""
    return f"{root}/{name}"


def figures(root: Any) -> str:
    """The folder of the run's figures."""
    return f"{root}/figures"


def figure(root: Any, file_name: str) -> str:
    """One file of the run's figures (``aggregate.pdf``)."""
    return f"{figures(root)}/{file_name}"


def figure_files(root: Any, name: str, extensions: Sequence[str] = (".pdf", ".png")) -> list[str]:
    """A figure's files, one per extension."""
    return [figure(root, f"{name}{ext}") for ext in extensions]


def film(root: Any, model: Any, seed: Any, condition: Any) -> str:
    """The report's example episodes of one model, run and condition (film_examples)."""
    return f"{figures(root)}/episodes/{model}/seed{seed}/{condition}.gif"


def log(root: Any, rule: str, *parts: Any) -> str:
    """A job's log."""
    return "/".join(str(p) for p in (root, "logs", rule, *parts)) + ".log"


def benchmark(root: Any, rule: str, *parts: Any) -> str:
    """A job's Snakemake benchmark (wall time, memory)."""
    return "/".join(str(p) for p in (root, "benchmarks", rule, *parts)) + ".tsv"
