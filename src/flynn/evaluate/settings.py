"""Typed evaluation settings from config.yaml (``evaluation.*``) and the fixed episode seeds."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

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
    near_zero_success: float
    example_episodes: int
    state_stride: int
    state_conditions: tuple[str, ...]
    seed: int

    def state_stride_for(self, condition: str) -> int:
        """Hidden-state stride of ``condition`` (0: its states are not kept)."""
        return self.state_stride if condition in self.state_conditions else 0

    def seeds(self) -> list[int]:
        """Layout seeds 1..episodes, as the authors' episode index (never a DAgger seed)."""
        return list(range(1, self.episodes + 1))

    def shard_seeds(self, shard: int) -> list[int]:
        """Contiguous slice of :meth:`seeds` evaluated by job ``shard`` (0-based)."""
        if not 0 <= shard < self.shards:
            raise ValueError(f"evaluation shard {shard} out of range 0..{self.shards - 1}")
        per_shard = -(-self.episodes // self.shards)
        return self.seeds()[shard * per_shard : (shard + 1) * per_shard]

    def condition(self, name: str) -> EvalCondition:
        """Texture set and vision condition of a configured condition."""
        if name not in self.conditions:
            raise ValueError(
                f"condition {name!r} is not evaluated in this run (evaluation.conditions: "
                f"{', '.join(self.conditions)})"
            )
        return EVAL_CONDITIONS[name]


def evaluation_settings(config: Mapping[str, Any]) -> EvaluationSettings:
    """Typed view of the validated ``evaluation`` section."""
    section = config["evaluation"]
    if int(section["shards"]) > int(section["episodes"]):
        raise ValueError(
            f"config key 'evaluation.shards': {section['shards']} shards for "
            f"{section['episodes']} episodes (expected at most one shard per episode)"
        )
    return EvaluationSettings(
        episodes=int(section["episodes"]),
        shards=int(section["shards"]),
        conditions=tuple(section["conditions"]),
        max_steps=int(section["max_steps"]),
        collision_merge_steps=int(section["collision_merge_steps"]),
        bootstrap_samples=int(section["bootstrap_samples"]),
        confidence=float(section["confidence"]),
        significance=float(section["significance"]),
        near_zero_success=float(section["dagger_near_zero_success"]),
        example_episodes=int(section["example_episodes"]),
        state_stride=int(section["state_stride"]),
        state_conditions=tuple(section["state_conditions"]),
        seed=int(config["seed"]),
    )
