"""Typed evaluation settings from config.yaml (``evaluation.*``) and the fixed episode seeds."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from flynn.config import typed
from flynn.env.conditions import EVAL_CONDITIONS, EvalCondition


@dataclass(frozen=True)
class EvaluationSettings:
    """The evaluation protocol shared by every model and condition."""

    episodes: int
    shards: int
    conditions: tuple[str, ...]
    max_steps: int
    collision_merge_steps: int
    bootstrap_samples: int
    confidence: float
    significance: float
    near_zero_success: float = field(metadata={"key": "dagger_near_zero_success"})
    example_episodes: int
    state_stride: int
    state_conditions: tuple[str, ...]
    seed: int

    def state_stride_for(self, condition: str) -> int:
        """Hidden-state stride of ``condition`` (0: its states are not kept)."""
        return self.state_stride if condition in self.state_conditions else 0

    def seeds(self) -> list[int]:
        """Layout seeds 1..episodes, as the authors' episode index (never a DAgger seed)."""
        return episode_seeds(self.episodes)

    def shard_seeds(self, shard: int) -> list[int]:
        """Contiguous slice of :meth:`seeds` evaluated by job ``shard`` (0-based)."""
        return shard_seeds(self.episodes, self.shards, shard)

    def condition(self, name: str) -> EvalCondition:
        """Texture set and vision condition of a configured condition."""
        if name not in self.conditions:
            raise ValueError(
                f"condition {name!r} is not evaluated in this run (evaluation.conditions: "
                f"{', '.join(self.conditions)})"
            )
        return EVAL_CONDITIONS[name]


@dataclass(frozen=True)
class ShardSettings:
    """What one evaluation job (one model, condition and shard) reads: not the table's
    statistics, so that changing those does not rerun the episodes."""

    episodes: int
    shards: int
    max_steps: int
    collision_merge_steps: int
    condition_name: str
    state_stride: int

    def shard_seeds(self, shard: int) -> list[int]:
        """Layout seeds of job ``shard`` (0-based), as :meth:`EvaluationSettings.shard_seeds`."""
        return shard_seeds(self.episodes, self.shards, shard)

    def state_stride_for(self, condition: str) -> int:
        """Hidden-state stride of this job's condition (0: its states are not kept)."""
        self._check(condition)
        return self.state_stride

    def condition(self, name: str) -> EvalCondition:
        """Texture set and vision condition of this job's condition."""
        self._check(name)
        return EVAL_CONDITIONS[name]

    def _check(self, name: str) -> None:
        if name != self.condition_name:
            raise ValueError(f"this evaluation job runs {self.condition_name!r}, not {name!r}")


def episode_seeds(episodes: int) -> list[int]:
    """Layout seeds 1..episodes, as the authors' episode index (never a DAgger seed)."""
    return list(range(1, episodes + 1))


def shard_seeds(episodes: int, shards: int, shard: int) -> list[int]:
    """Contiguous slice of the layout seeds evaluated by job ``shard`` (0-based)."""
    if not 0 <= shard < shards:
        raise ValueError(f"evaluation shard {shard} out of range 0..{shards - 1}")
    per_shard = -(-episodes // shards)
    return episode_seeds(episodes)[shard * per_shard : (shard + 1) * per_shard]


def shard_settings(config: Mapping[str, Any], condition: str, state_stride: int) -> ShardSettings:
    """Typed view of an evaluation job's config (flynn.jobs.evaluate_job_config) for
    ``condition``, whose hidden-state stride the rule passes derived
    (:meth:`EvaluationSettings.state_stride_for`)."""
    section = config["evaluation"]
    if condition not in EVAL_CONDITIONS:
        raise ValueError(f"unknown evaluation condition {condition!r}")
    values = {**section, "condition_name": condition, "state_stride": state_stride}
    return typed(ShardSettings, values, "evaluation")


def evaluation_settings(config: Mapping[str, Any]) -> EvaluationSettings:
    """Typed view of the validated ``evaluation`` section."""
    section = config["evaluation"]
    if int(section["shards"]) > int(section["episodes"]):
        raise ValueError(
            f"config key 'evaluation.shards': {section['shards']} shards for "
            f"{section['episodes']} episodes (expected at most one shard per episode)"
        )
    return typed(EvaluationSettings, {**section, "seed": config["seed"]}, "evaluation")
