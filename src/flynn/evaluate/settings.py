"""Typed evaluation settings from config.yaml (``evaluation.*``) and the fixed episode seeds."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from flynn.config import typed
from flynn.env.conditions import EVAL_CONDITIONS, EvalCondition

# Keys of the table's and figures' statistics, None in one evaluation job's settings.
_STATISTICS_KEYS = (
    "bootstrap_samples",
    "confidence",
    "significance",
    "dagger_near_zero_success",
    "no_vision_use_below",
)


@dataclass(frozen=True)
class EvaluationSettings:
    """The evaluation protocol: which episodes run under which conditions and what is kept
    of them, and the statistics the table and figures draw from the results.

    Built for the whole run by :func:`evaluation_settings`, or for one evaluation job (one
    condition, one shard) by :func:`shard_settings`: a job's configuration leaves the
    statistics out, so that changing them reruns no episode, and they are None there."""

    episodes: int
    shards: int
    conditions: tuple[str, ...]
    max_steps: int
    collision_merge_steps: int
    state_stride: int
    state_conditions: tuple[str, ...]
    seed: int
    bootstrap_samples: int | None = None
    confidence: float | None = None
    significance: float | None = None
    near_zero_success: float | None = field(
        default=None, metadata={"key": "dagger_near_zero_success"}
    )
    no_vision_use_below: float | None = None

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
                f"condition {name!r} is not evaluated in these settings (evaluation.conditions: "
                f"{', '.join(self.conditions)})"
            )
        return EVAL_CONDITIONS[name]


def episode_seeds(episodes: int) -> list[int]:
    """Layout seeds 1..episodes, as the authors' episode index (never a DAgger seed)."""
    return list(range(1, episodes + 1))


def shard_seeds(episodes: int, shards: int, shard: int) -> list[int]:
    """Contiguous slice of the layout seeds evaluated by job ``shard`` (0-based)."""
    if not 0 <= shard < shards:
        raise ValueError(f"evaluation shard {shard} out of range 0..{shards - 1}")
    per_shard = -(-episodes // shards)
    return episode_seeds(episodes)[shard * per_shard : (shard + 1) * per_shard]


def shard_settings(
    config: Mapping[str, Any], condition: str, state_stride: int
) -> EvaluationSettings:
    """The settings of one evaluation job, from its config (flynn.jobs.evaluate_job_config):
    ``condition`` its only condition, whose hidden-state stride the rule passes derived
    (:meth:`EvaluationSettings.state_stride_for` of the run's settings); no statistics."""
    if condition not in EVAL_CONDITIONS:
        raise ValueError(f"unknown evaluation condition {condition!r}")
    values = {
        **config["evaluation"],
        "conditions": [condition],
        "state_stride": state_stride,
        "state_conditions": [condition],
        "seed": config["seed"],
        **dict.fromkeys(_STATISTICS_KEYS),
    }
    return typed(EvaluationSettings, values, "evaluation")


def evaluation_settings(config: Mapping[str, Any]) -> EvaluationSettings:
    """Typed view of the validated ``evaluation`` section."""
    section = config["evaluation"]
    if int(section["shards"]) > int(section["episodes"]):
        raise ValueError(
            f"config key 'evaluation.shards': {section['shards']} shards for "
            f"{section['episodes']} episodes (expected at most one shard per episode)"
        )
    return typed(EvaluationSettings, {**section, "seed": config["seed"]}, "evaluation")
