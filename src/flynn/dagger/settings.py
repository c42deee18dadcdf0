"""Typed DAgger settings from config.yaml (dagger.*), and the per-iteration schedules."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from flynn import roster, seeding
from flynn.config import family_value, model_family, typed

CATEGORIES = ("start", "pre_collision", "collision", "straight", "turn")
# The objective every model trains on: this optimiser on this loss between the teacher's
# commands and the student's after the burn-in. Named here, without torch, so that the protocol
# check reads what flynn.dagger.train builds (train.OPTIMIZERS, train.LOSSES) without loading it.
OPTIMIZER = "Adam"
LOSS = "MSE"
# Training-episode seeds live in [10^9, 2 * 10^9); evaluation uses small seeds (1..10^6).
TRAIN_SEED_BASE = 1_000_000_000


@dataclass(frozen=True)
class TrainSettings:
    """Chunking and optimisation constants of one model family."""

    burn_in: int
    unroll: int
    stride: int
    learning_rate: float
    grad_clip: float
    ratios: dict[str, float]
    camera_dropout: tuple[float, float, float]

    @property
    def chunk(self) -> int:
        return self.burn_in + self.unroll


@dataclass(frozen=True)
class DaggerSettings:
    """Everything DAgger needs for one model."""

    model: str
    iterations: int
    beta: tuple[float, ...]
    noise: tuple[float, ...]
    noise_hold: int = field(metadata={"key": "noise_hold_steps"})
    noise_period: int = field(metadata={"key": "noise_period_steps"})
    episodes_per_iteration: int
    shards: int
    train_steps: int
    batch_chunks: int
    accumulation: int
    buffer_capacity: int
    validation_episodes: int
    max_steps: int  # episode limit of collection and validation
    train: TrainSettings
    seed: int
    # Which independent training run of the model this is (dagger.training_seeds): its own
    # DAgger layouts and noise (shared by all models of the run, so they collect alike),
    # sampling and initialisation; the validation layouts are shared by all runs.
    training_seed: int

    def stream(self, purpose: str) -> str:
        """The random stream ``purpose`` of this training run (seeding.training_purpose)."""
        return seeding.training_purpose(purpose, self.training_seed)

    def beta_at(self, iteration: int) -> float:
        """Teacher share in iteration (1-based); the last value repeats."""
        return self.beta[min(iteration, len(self.beta)) - 1]

    def noise_at(self, iteration: int) -> float:
        return self.noise[min(iteration, len(self.noise)) - 1]

    def shard_episodes(self, iteration: int, shard: int) -> list[int]:
        """Episode seeds of one collection shard: the same for every model of a training run,
        so that all models collect on the same layouts, and disjoint across training runs,
        iterations, shards and from the evaluation seeds."""
        per_shard = -(-self.episodes_per_iteration // self.shards)
        first = shard * per_shard
        count = max(0, min(per_shard, self.episodes_per_iteration - first))
        return [
            TRAIN_SEED_BASE
            + seeding.derived_seed(self.seed, self.stream("dagger/layouts"), iteration, first + k)
            % TRAIN_SEED_BASE
            for k in range(count)
        ]

    def validation_seeds(self) -> list[int]:
        """Held-out checker layouts for the progress check after each iteration (the same for
        every model and training run, so that their validation curves compare)."""
        return [
            TRAIN_SEED_BASE
            + seeding.derived_seed(self.seed, "dagger/validation", k) % TRAIN_SEED_BASE
            for k in range(self.validation_episodes)
        ]


def training_seed_of(config: Mapping[str, Any]) -> int:
    """The training run ``config`` describes: a model job's own ``training_seed``, or, for the
    whole run's configuration, the first of ``dagger.training_seeds``."""
    if "training_seed" in config:
        return int(config["training_seed"])
    return int(config["dagger"]["training_seeds"][0])


def dagger_settings(config: Mapping[str, Any], model: str) -> DaggerSettings:
    """Typed view of ``dagger`` for ``model``: the shared keys, then its family's section
    (``dagger.wired`` or ``dagger.vision``), whose train_steps / batch_chunks win when set.
    The training run is :func:`training_seed_of` ``config``."""
    section = config["dagger"]
    name = model_family(model)
    family = section[name]
    # The wired family's dropout is zero by then (flynn.config.check_cross_keys). A
    # variant's overrides replace its family's values here, the one place every job and the
    # protocol check read them from.
    family = {**family, **dict(roster.by_name(model).dagger_overrides)}
    train = typed(TrainSettings, family, f"dagger.{name}")
    values = {
        **section,
        "model": model,
        "train_steps": family_value(section, name, "train_steps"),
        "batch_chunks": family_value(section, name, "batch_chunks"),
        "train": train,
        "seed": config["seed"],
        "training_seed": training_seed_of(config),
    }
    return typed(DaggerSettings, values, "dagger")
