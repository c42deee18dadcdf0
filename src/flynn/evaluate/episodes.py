"""One evaluation job: a trained policy alone on a shard of the fixed episodes under one
condition, all episodes stepping together in the shared lockstep loop (``flynn.lockstep``),
turned into the job's three outputs (episode rows, trajectories, hidden states)."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import pandas as pd

from flynn.evaluate.metrics import EPISODE_COLUMNS, VISION_COLUMNS, episode_metrics
from flynn.evaluate.settings import EvaluationSettings
from flynn.lockstep import run_policy_alone
from flynn.models.policy import Policy


def evaluate_episodes(
    policy: Policy,
    model: str,
    condition: str,
    seeds: Sequence[int],
    settings: EvaluationSettings,
    log: Callable[[str], None] = print,
    training_seed: int = 0,
) -> tuple[pd.DataFrame, pd.DataFrame, np.ndarray]:
    """Run the episodes and return (episodes, trajectories, states).

    episodes: one row per seed (model, training_seed, condition, EPISODE_COLUMNS,
    VISION_COLUMNS); seed is the episode's layout seed, training_seed the model's training
    run. Contacts closer than ``settings.collision_merge_steps`` steps are one collision.
    trajectories: one row per step (model, training_seed, condition, seed, step, x, y, yaw,
    commands, touch, clearance,
    state_row: the row of ``states`` holding that step's hidden state, -1 if not kept).
    states: (S, H) float16 hidden states after the update of every
    ``settings.state_stride_for(condition)``-th step (steps 0, k, 2k, ...) of every episode,
    episode by episode (S = 0 when none are kept)."""
    spec = settings.condition(condition)
    stride = settings.state_stride_for(condition)
    rollouts = run_policy_alone(
        policy,
        seeds,
        texture=spec.texture,
        vision=spec.vision,
        max_steps=settings.max_steps,
        state_stride=stride,
        blind_twin=True,
        log=log,
        label=f"evaluate {model} {condition}",
    )
    rows, paths, kept = [], [], []
    kept_rows = 0
    for env, seed, reached, states, (change, magnitude) in zip(
        rollouts.envs, seeds, rollouts.success, rollouts.states, rollouts.vision, strict=True
    ):
        trajectory = env.trajectory.frame()
        row = episode_metrics(
            int(seed),
            reached,
            trajectory,
            env.trajectory.path_length(),
            settings.collision_merge_steps,
        )
        steps = max(len(trajectory), 1)
        rows.append(
            {**row, "vision_change": change / steps, "command_magnitude": magnitude / steps}
        )
        state_row = np.full(len(trajectory), -1, dtype=np.int64)
        if states:
            state_row[np.arange(len(states)) * stride] = kept_rows + np.arange(len(states))
            kept_rows += len(states)
            kept.append(np.stack(states))
        paths.append(trajectory.assign(seed=int(seed), state_row=state_row))
    episodes = pd.DataFrame(rows, columns=[*EPISODE_COLUMNS, *VISION_COLUMNS])
    episodes.insert(0, "condition", condition)
    episodes.insert(0, "training_seed", training_seed)
    episodes.insert(0, "model", model)
    trajectories = pd.concat(paths, ignore_index=True) if paths else pd.DataFrame()
    trajectories.insert(0, "condition", condition)
    trajectories.insert(0, "training_seed", training_seed)
    trajectories.insert(0, "model", model)
    trajectories = trajectories.astype(
        {"x": np.float32, "y": np.float32, "yaw": np.float32, "step": np.int32}
    )
    width = kept[0].shape[1] if kept else _state_width(policy)
    states = np.concatenate(kept) if kept else np.zeros((0, width), dtype=np.float16)
    solved = int(episodes["success"].sum())
    log(
        f"evaluate {model} (training seed {training_seed}) {condition}: "
        f"{solved}/{len(episodes)} successes, mean SPL "
        f"{episodes['spl'].mean():.3f}, {episodes['collisions'].mean():.2f} collisions per episode"
    )
    return episodes, trajectories, states


def _state_width(policy: Policy) -> int:
    """H of the policy's hidden state, for an empty states array of the right shape."""
    policy.reset(1)
    return int(policy.hidden_state().shape[1])
