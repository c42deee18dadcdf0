"""What one run's DAG holds, from its resolved configuration: its training runs, its targets,
the files its jobs write on the way, and which of them a named run reads from the default run.

The workflow (``workflow/rules/common.smk``) builds one :class:`RunPlan` when the Snakefile is
read and its rules ask it for files; the paths themselves are :mod:`flynn.layout`'s. This
module imports nothing heavier than the standard library and the configuration's modules, so
the Snakefile reads it without loading torch.
"""

from __future__ import annotations

import re
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from flynn import config as flynn_config
from flynn import layout, numerics, protocol, roster, tracking, variants
from flynn.connectome.flywire import required_files
from flynn.connectome.prepare import PAPER_V783
from flynn.connectome.synthetic import FILE_NAMES as SYNTHETIC_FILES
from flynn.env.conditions import EVAL_CONDITIONS, VISION_STUDY
from flynn.models import imagenet

# The figures of the evaluation (rules plot_*), beside Table 1.
EVALUATION_FIGURES = (
    "performance",
    "trajectories_flynn",
    "trajectories_realistic",
    "trajectories_vision_loss",
    "arena",
    "aggregate",
    "training",
)
# The tables beside the figures and Table 1's LaTeX, which the manifest records.
INTERMEDIATE_TABLES = ("table1.csv", "table1_seeds.csv", "aggregate.csv")


def resolve_for_workflow(config: Mapping[str, Any], repo: Path) -> dict[str, Any]:
    """The run's configuration as every job sees it: ``config`` (Snakemake's, overlays merged)
    resolved against the schema, and portable mode's numerics pins set in this process's
    environment, which every job inherits and checks (flynn.numerics): NumPy and MKL read them
    once, when a job's process loads them. Says on stderr what it pinned. One-line FlynnError
    naming the bad key."""
    resolved = flynn_config.resolve(
        config, flynn_config.load_schema(repo / flynn_config.SCHEMA_RELATIVE_PATH)
    )
    pins = numerics.apply(resolved["reproducibility"])
    if pins:
        print(
            f"flynn: reproducibility {resolved['reproducibility']}: jobs run with "
            + " ".join(f"{name}={value}" for name, value in sorted(pins.items())),
            file=sys.stderr,
        )
    return resolved


def protocol_deviations(config: Mapping[str, Any], repo: Path) -> dict[str, list[str]]:
    """The keys of the paper's protocol this configuration does not follow (Table 1's caption):
    those this preset changes, and the deliberate deviations every preset shares (the protocol
    gives their reasons; ``flynn protocol`` lists them)."""
    rows = protocol.compare(config, protocol.load_protocol(repo / protocol.PROTOCOL_RELATIVE_PATH))
    return {
        "preset": [row.key for row in protocol.undeclared(rows)],
        "deliberate": [row.key for row in protocol.deliberate(rows)],
    }


def tracking_resources(config: Mapping[str, Any], results: str) -> dict[str, str]:
    """Where the training and evaluation jobs log to MLflow (flynn.tracking), passed as
    resources, not params, so that where runs are logged never reruns a job: one experiment per
    configuration, named by the hash of everything but the tracking section itself."""
    settings = config["tracking"]
    uri = (settings["uri"] or f"sqlite:///{results}/mlflow.db") if settings["enabled"] else ""
    untracked = {key: value for key, value in config.items() if key != "tracking"}
    return {
        "tracking_uri": uri,
        "tracking_experiment": tracking.experiment_name(
            config["preset"], flynn_config.config_sha256(untracked)
        ),
    }


def tracking_notice(config: Mapping[str, Any], results: str, repo: Path) -> str | None:
    """The line a run says when its MLflow runs go outside its results folder (a server, or a
    store file elsewhere, from ``tracking.uri``): that folder is then not all the run wrote."""
    uri = tracking_resources(config, results)["tracking_uri"]
    if not uri:
        return None
    if uri.startswith("sqlite:///"):
        store = Path(uri.removeprefix("sqlite:///"))
        store = store if store.is_absolute() else repo / store
        inside = (repo / results).resolve()
        if store.resolve().is_relative_to(inside):
            return None
    return (
        f"tracking: MLflow runs go to {uri}, outside {results}/ (config key tracking.uri); "
        f"{results}/ then holds every file of the run but those runs"
    )


@dataclass
class RunPlan:
    """The run of ``config``, its files under ``results`` (this run's folder).

    ``reuse``: for a named run, which of the default run's files it may read as its own
    (flynn.variants); None for the default run, which reads its own folder throughout.
    """

    config: Mapping[str, Any]
    reuse: variants.Reuse | None = None

    def __post_init__(self) -> None:
        config = self.config
        self.results = variants.results_folder(config["run"])
        self.dagger = config["dagger"]
        self.evaluation = config["evaluation"]
        self.final_iteration = int(self.dagger["iterations"])
        self.first_seed = self.dagger["training_seeds"][0]
        self.null_draws = flynn_config.null_draws(config)
        # (model, training seed) of every trained model's runs, null draws aside.
        self.model_runs = [
            (model, seed)
            for model in self.dagger["models"]
            for seed in flynn_config.training_seeds_of(config, model)
        ]
        # Every training run the DAG trains and evaluates, null draws included.
        self.training_runs = self.model_runs + [
            (draw.model, seed) for draw in self.null_draws for seed in draw.training_seeds
        ]
        self.flywire_files = required_files(config["connectome"]["flywire"]["connections_file"])
        # Only models this run trains are analysed (asking for others would train them too).
        self.pca_models = [m for m in config["analysis"]["models"] if m in self.dagger["models"]]
        self.variant_models = [
            m for m in self.dagger["models"] if roster.by_name(m).variant_of is not None
        ]
        self._root_cache: dict[tuple[str, ...], str] = {}

    # Where things are: this run's folder, or the default run's where a named run reuses it.
    def _root_of(self, files: Sequence[str]) -> str:
        key = tuple(files)
        if key not in self._root_cache:
            reusable = self.reuse is not None and self.reuse.all_reusable(key)
            self._root_cache[key] = variants.DEFAULT_RESULTS if reusable else self.results
        return self._root_cache[key]

    def raw_root(self) -> str:
        """Where this run's FAFB-format files are."""
        if self.reuse is None:
            return self.results
        return self._root_of(self.raw_files(variants.DEFAULT_RESULTS))

    def wiring_root(self, wiring: str) -> str:
        """Where this run's prepared ``wiring`` is."""
        if self.reuse is None:
            return self.results
        return self._root_of(layout.wiring_files(variants.DEFAULT_RESULTS, wiring))

    def run_root(self, kind: str, model: str, seed: int | str) -> str:
        """Where training run (model, seed)'s files of ``kind`` (models, eval) are; its
        evaluations are reused only with its training. ``seed`` may be a wildcard's string."""
        seed = int(seed)
        if self.reuse is None:
            return self.results
        own = self.run_files(kind, model, seed, variants.DEFAULT_RESULTS)
        if kind == "eval":
            own = [*self.run_files("models", model, seed, variants.DEFAULT_RESULTS), *own]
        return self._root_of(own)

    # Files.
    def raw_files(self, root: str) -> list[str]:
        """The FAFB-format files of the configured source under ``root``."""
        source = self.config["connectome"]["source"]
        if source == "synthetic":
            names = [*SYNTHETIC_FILES, "metadata.json"]
        else:
            names = list(self.flywire_files)
        return [layout.raw_file(root, source, name) for name in names]

    def raw_file(self, name: str) -> str:
        """One FAFB-format input file of the configured source, where this run reads it."""
        return layout.raw_file(self.raw_root(), self.config["connectome"]["source"], name)

    def wiring_files(self, wiring: str) -> list[str]:
        """The prepared files of ``wiring``, where this run reads them."""
        return layout.wiring_files(self.wiring_root(wiring), wiring)

    def run_files(self, kind: str, model: str, seed: int, root: str) -> list[str]:
        """The files of training run (model, seed) of ``kind`` under ``root``: "models" (every
        iteration's shards, checkpoint, loss log and validation) or "eval" (every condition's
        shards, with the states, and merged files)."""
        if kind == "models":
            return layout.training_files(
                root,
                model,
                seed,
                iterations=self.final_iteration,
                shards=self.dagger["shards"],
            )
        return layout.evaluation_files(
            root,
            model,
            seed,
            conditions=self.evaluation["conditions"],
            shards=self.evaluation["shards"],
        )

    def checkpoint(self, model: str, seed: Any, iteration: Any) -> str:
        """Iteration ``iteration``'s checkpoint of training run (model, seed), where read."""
        return layout.checkpoint(self.run_root("models", model, seed), model, seed, iteration)

    def previous_checkpoint(self, model: str, seed: Any, iteration: Any) -> str | None:
        """What iteration ``iteration`` collects and trains from: iteration - 1's weights (None
        for the first, which starts from the model's initial weights)."""
        iteration = int(iteration)
        return None if iteration == 1 else self.checkpoint(model, seed, iteration - 1)

    def cumulative_shards(self, model: str, seed: Any, iteration: Any) -> list[str]:
        """Every shard collected for the training run up to ``iteration`` (the DAgger pool)."""
        root = self.run_root("models", model, seed)
        return [
            layout.dagger_shard(root, model, seed, i, s)
            for i in range(1, int(iteration) + 1)
            for s in range(self.dagger["shards"])
        ]

    def merged_evaluation(self, model: str, seed: Any, condition: str, kind: str) -> str:
        """A training run's merged evaluation of ``condition`` ("" or ".trajectories")."""
        root = self.run_root("eval", model, seed)
        return layout.merged_evaluation(root, model, seed, condition, kind)

    def evaluation_shards(
        self, model: str, seed: Any, conditions: Sequence[str], suffix: str
    ) -> list[str]:
        """A training run's evaluation shards with ``suffix`` in each of ``conditions``."""
        root = self.run_root("eval", model, seed)
        return [
            layout.evaluation_shard(root, model, seed, condition, shard, suffix)
            for condition in conditions
            for shard in range(self.evaluation["shards"])
        ]

    def wildcard_constraints(self) -> dict[str, str]:
        """The rules' wildcards as regular expressions: only names and numbers this run has."""
        return {
            "wiring": "|".join(sorted(roster.wirings())),
            "model": "|".join([*roster.names(), *(d.model for d in self.null_draws)]),
            "null_family": "|".join(roster.NULL_FAMILIES),
            "draw": r"[1-9]\d*",
            "iteration": r"\d+",
            "training_seed": r"\d+",
            "condition": "|".join(EVAL_CONDITIONS),
            "shard": r"\d+",
            "fafb_file": "|".join(re.escape(name) for name in self.flywire_files),
            "backbone": "|".join(re.escape(Path(n).stem) for n in imagenet.FILES.values()),
        }

    def final_checkpoints(self) -> list[str]:
        """The last checkpoint of every trained model's runs."""
        return [self.checkpoint(m, s, self.final_iteration) for m, s in self.model_runs]

    def merged_evaluations(self, kind: str, first_run_only: bool = False) -> list[str]:
        """Merged per-(model, training run, condition) files of every evaluated model ("" or
        ".trajectories"): of all its runs, or of the first run only."""
        return [
            layout.merged_evaluation(self.run_root("eval", m, s), m, s, condition, kind)
            for m, s in self.model_runs
            if not first_run_only or s == self.first_seed
            for condition in self.evaluation["conditions"]
        ]

    def training_run_files(self, name: str) -> list[str]:
        """``name`` (train_log.parquet, validation.json) of every iteration of every model's
        training runs."""
        return [
            layout.iteration_file(self.run_root("models", m, s), m, s, iteration, name)
            for m, s in self.model_runs
            for iteration in range(1, self.final_iteration + 1)
        ]

    def evaluation_job_files(self) -> list[str]:
        """Every evaluation job's episodes (its first output): what track_evaluations reads."""
        return [
            layout.evaluation_shard(self.run_root("eval", m, s), m, s, condition, shard)
            for m, s in self.training_runs
            for condition in self.evaluation["conditions"]
            for shard in range(self.evaluation["shards"])
        ]

    def null_comparison_inputs(self) -> list[str]:
        """The merged evaluations compare_nulls reads: FLYNN's and every draw's, for the
        training runs each family is compared on."""
        files = []
        for entry in self.config["connectome"]["nulls"]:
            models = [
                roster.NULL_BASE_MODEL,
                *(d.model for d in self.null_draws if d.family == entry["family"]),
            ]
            files += [
                layout.merged_evaluation(self.run_root("eval", m, s), m, s, condition)
                for m in models
                for s in entry["training_seeds"]
                for condition in self.evaluation["conditions"]
            ]
        return list(dict.fromkeys(files))

    def variant_comparison_inputs(self) -> list[str]:
        """The merged evaluations the variants' table reads: FLYNN's, every variant's and its
        base model's, of all their training runs."""
        compared = {"flynn", *self.variant_models}
        compared |= {roster.by_name(m).variant_of for m in self.variant_models}
        return [
            layout.merged_evaluation(self.run_root("eval", m, s), m, s, condition)
            for m, s in self.model_runs
            if m in compared
            for condition in self.evaluation["conditions"]
        ]

    def backbone_weights(self, model: str) -> list[str]:
        """torchvision's ImageNet weights a CNN starts from (none for the connectome models and
        with random initialisation): one copy for every run, the default's."""
        if (
            roster.by_name(model).is_wired
            or self.config["models"]["vision"]["pretrained"] != "imagenet"
        ):
            return []
        folder = layout.imagenet_folder(variants.DEFAULT_RESULTS)
        return [str(imagenet.weights_path(roster.base_name(model), folder))]

    def wiring_size(self) -> tuple[int, int]:
        """(neurons, connections) of the fly wiring as the configuration fixes it, before
        prepare_connectome has counted it: the synthetic brain's targets, or FlyWire v783 as
        the paper counts it."""
        connectome = self.config["connectome"]
        if connectome["source"] != "synthetic":
            return (PAPER_V783["neurons"], PAPER_V783["connections"])
        synthetic = connectome["synthetic"]
        return (
            synthetic["n_neurons"],
            int(synthetic["n_neurons"] * synthetic["mean_out_degree"]),
        )

    # Targets.
    def films(self) -> list[str]:
        """One GIF per model and condition filmed (evaluation.film_conditions: every condition
        unless it says otherwise), of the first training run (rule film_examples)."""
        conditions = self.evaluation["conditions"]
        return [
            layout.film(self.results, model, self.first_seed, condition)
            for model in self.dagger["models"]
            for condition in conditions
            if condition in self.evaluation["film_conditions"].get(model, conditions)
        ]

    def evaluation_figures(self) -> list[str]:
        """The evaluation's figures, PDF and PNG each."""
        return [f for name in EVALUATION_FIGURES for f in layout.figure_files(self.results, name)]

    def pca_targets(self) -> list[str]:
        """The PCA summary and its figure, where the run analyses a model."""
        if not self.pca_models:
            return []
        return [
            layout.table(self.results, "analysis/pca_summary.tex"),
            *layout.figure_files(self.results, "pca_kde"),
        ]

    def null_targets(self) -> list[str]:
        """The null-wiring comparison, where the run has null draws."""
        if not self.null_draws:
            return []
        return [
            layout.table(self.results, "nulls.csv"),
            layout.table(self.results, "nulls.tex"),
            *layout.figure_files(self.results, "nulls"),
        ]

    def variant_targets(self) -> list[str]:
        """The variants' table beside their base models, where the run trains a variant."""
        if not self.variant_models:
            return []
        return [layout.table(self.results, n) for n in ("controls.csv", "controls.tex")]

    def paper_state_models(self) -> list[str]:
        """The models the internal-state claim compares (FLYNN's first run, SmallWorldNet's),
        those this run analyses."""
        return [m for m in ("flynn", "smallworld") if m in self.pca_models]

    def pca_conditions(self) -> list[str]:
        """The conditions the PCA of hidden states reads (the vision study's four)."""
        return list(VISION_STUDY)

    def paper_comparison_targets(self) -> list[str]:
        """This run against the paper's Table I and claims (flynn.analysis.paper_comparison)."""
        return [layout.table(self.results, n) for n in ("paper_comparison.csv", "paper_claims.csv")]

    def results_targets(self) -> list[str]:
        """Everything the run makes before its provenance: Table 1, the figures, analyses and
        films, every intermediate file, and the evaluations' tracking table."""
        return [
            layout.table(self.results, "table1.tex"),
            *self.evaluation_figures(),
            *self.pca_targets(),
            *self.null_targets(),
            *self.variant_targets(),
            *self.paper_comparison_targets(),
            *self.films(),
            # Missing intermediates too: Snakemake rebuilds one only when it is a target.
            *self.intermediate_files(),
            layout.table(self.results, "tracking/evaluations.csv"),
        ]

    def all_targets(self) -> list[str]:
        """What rule all asks for: every wiring's statistics, every trained model's last
        checkpoint (also where a named run reads them from the default run), the results, and
        the run's manifest and RO-Crate."""
        return [
            *(layout.wiring_file(self.wiring_root(w), w, "stats.json") for w in roster.wirings()),
            *self.final_checkpoints(),
            *self.results_targets(),
            layout.table(self.results, layout.MANIFEST),
            layout.table(self.results, "ro-crate-metadata.json"),
        ]

    def intermediate_files(self) -> list[str]:
        """Every file the run's jobs write on the way to its results, besides the targets. The
        manifest records each one, and as targets of rule all a missing one (its job failed and
        Snakemake removed it, or it was deleted) is rebuilt by a plain run, with what was made
        from it; otherwise Snakemake treats it as a temporary file, rebuilt only when something
        downstream must rerun. A named run's list leaves out the default run's files it reuses.
        """
        results = self.results
        files = self.raw_files(results) if self.raw_root() == results else []
        for wiring in self.all_wirings():
            if self.wiring_root(wiring) == results:
                files += layout.wiring_files(results, wiring)
        for model, seed in self.training_runs:
            files += [w for w in self.backbone_weights(model) if w.startswith(f"{results}/")]
            for kind in ("models", "eval"):
                if self.run_root(kind, model, seed) == results:
                    files += self.run_files(kind, model, seed, results)
        files += [layout.table(results, name) for name in INTERMEDIATE_TABLES]
        files += [
            layout.pca_file(results, model, seed, ext)
            for model, seed in self.model_runs
            if model in self.pca_models
            for ext in ("json", "npz")
        ]
        return list(dict.fromkeys(files))

    def all_wirings(self) -> list[str]:
        """The roster's wirings and every null draw's."""
        return [*roster.wirings(), *(draw.wiring for draw in self.null_draws)]

    def reuse_lines(self) -> list[str]:
        """A named run's first lines: per stage, whether it reads the default run's files or
        why it makes its own (flynn.variants.describe); none for the default run."""
        if self.reuse is None:
            return []
        run, default = self.config["run"], variants.DEFAULT_RESULTS
        lines = [
            variants.describe(
                run, f"wiring {wiring}", layout.wiring_files(default, wiring), self.reuse
            )
            for wiring in self.all_wirings()
        ]
        for model, seed in self.training_runs:
            for kind in ("models", "eval"):
                files = self.run_files(kind, model, seed, default)
                what = f"{kind} of {model}/seed{seed}"
                lines.append(variants.describe(run, what, files, self.reuse))
        return lines


def rule_params_of(rules: Any) -> Callable[[str, Any], dict[str, Any]]:
    """``params_of`` for :class:`flynn.variants.Reuse` from Snakemake's ``rules`` object: the
    params rule ``name`` gives a job with ``wildcards`` (callables called with them)."""

    def params_of(name: str, wildcards: Any) -> dict[str, Any]:
        params = getattr(rules, name).params
        return {
            key: value(wildcards) if callable(value) else value for key, value in params.items()
        }

    return params_of
