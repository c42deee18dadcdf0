"""One evaluation job: a trained policy on a shard of the fixed episodes under one condition."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import pandas as pd

from flynn.evaluate.metrics import EPISODE_COLUMNS, episode_metrics
from flynn.evaluate.rollout import run_policy_episodes
from flynn.evaluate.settings import EvaluationSettings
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

    episodes: one row per seed (model, training_seed, condition, EPISODE_COLUMNS); seed is the
    episode's layout seed, training_seed the model's training run.
    trajectories: one row per step (model, training_seed, condition, seed, step, x, y, yaw,
    commands, touch,
    state_row: the row of ``states`` holding that step's hidden state, -1 if not kept).
    states: (S, H) float16 hidden states of the kept steps (S = 0 when none are kept)."""
    spec = settings.condition(condition)
    outcomes = run_policy_episodes(
        policy,
        seeds,
        texture=spec.texture,
        vision=spec.vision,
        max_steps=settings.max_steps,
        merge_gap=settings.collision_merge_steps,
        state_stride=settings.state_stride_for(condition),
        log=log,
        label=f"evaluate {model} {condition}",
    )
    rows, paths, kept = [], [], []
    kept_rows = 0
    for outcome in outcomes:
        rows.append(
            episode_metrics(
                outcome.seed,
                outcome.success,
                outcome.trajectory,
                outcome.path_length,
                settings.collision_merge_steps,
            )
        )
        state_row = np.full(len(outcome.trajectory), -1, dtype=np.int64)
        if outcome.states is not None:
            state_row[outcome.state_steps] = kept_rows + np.arange(len(outcome.states))
            kept_rows += len(outcome.states)
            kept.append(outcome.states)
        paths.append(outcome.trajectory.assign(seed=outcome.seed, state_row=state_row))
    episodes = pd.DataFrame(rows, columns=list(EPISODE_COLUMNS))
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
