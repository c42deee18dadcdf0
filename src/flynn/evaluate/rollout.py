"""A policy alone on many episodes, stepping together in the shared lockstep loop
(``flynn.rollout``): the policy's own commands are executed, its hidden states optionally kept."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from flynn.evaluate.metrics import EpisodeOutcome, collision_count
from flynn.models.policy import Policy
from flynn.rollout import run_policy_alone


def run_policy_episodes(
    policy: Policy,
    seeds: Sequence[int],
    *,
    texture: str = "checker",
    vision: str = "full",
    max_steps: int = 600,
    merge_gap: int = 10,
    state_stride: int = 0,
    log: Callable[[str], None] | None = None,
    label: str = "rollout",
) -> list[EpisodeOutcome]:
    """Run ``policy`` alone on every layout seed, all episodes in lockstep (contacts closer than
    ``merge_gap`` steps are one collision). With ``state_stride`` > 0 the policy's hidden state
    (B, H) after every ``state_stride``-th step's update (steps 0, k, 2k, ...) is kept, as
    float16, in each outcome's ``states`` (S, H)."""
    envs, success, states = run_policy_alone(
        policy,
        seeds,
        texture=texture,
        vision=vision,
        max_steps=max_steps,
        state_stride=state_stride,
        log=log,
        label=label,
    )
    outcomes = []
    for env, seed, reached, kept in zip(envs, seeds, success, states, strict=True):
        steps = env.trajectory.frame()
        outcomes.append(
            EpisodeOutcome(
                int(seed),
                reached,
                env.steps,
                collision_count(steps, merge_gap),
                env.trajectory.path_length(),
                steps,
                np.stack(kept) if kept else None,
                np.arange(len(kept)) * state_stride if kept else None,
            )
        )
    return outcomes
