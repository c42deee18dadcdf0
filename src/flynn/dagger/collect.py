"""DAgger collection: the teacher labels every step; the executed command mixes teacher and
student (beta) and carries held steering noise; episodes run in lockstep (``flynn.rollout``)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd

from flynn import seeding
from flynn.dagger.data import write_shard
from flynn.dagger.settings import DaggerSettings
from flynn.env.robot_env import NavigationEnv
from flynn.expert.policy import ExpertPolicy
from flynn.models.policy import Policy
from flynn.rollout import LockstepBatch, run_lockstep


def steering_noise(
    rng: np.random.Generator, step: int, amplitude: float, hold: int, period: int, current: float
) -> float:
    """Held steering perturbation: a new draw at the start of each period, on for ``hold``
    steps, off for the rest of the period. The paper gives the *average* amplitude (0.5 x max
    wheel speed in iteration 1), so draws are uniform in (-2a, 2a): mean |noise| = a (the
    authors' code drew uniform(-a, a), mean a / 2)."""
    phase = step % period
    if amplitude <= 0 or phase >= hold:
        return 0.0
    return float(rng.uniform(-2.0 * amplitude, 2.0 * amplitude)) if phase == 0 else current


def add_steering(command: np.ndarray, steering: float) -> np.ndarray:
    """``command`` (left, right) with ``steering`` added to the turn (right - left = 2 x
    steering more), keeping both wheels within [-1, 1] by shifting them together rather than
    clipping one, so the perturbation keeps its size; only a difference beyond 2 is cut."""
    left, right = float(command[0]) - steering, float(command[1]) + steering
    shift = max(0.0, max(left, right) - 1.0) - max(0.0, -1.0 - min(left, right))
    return np.clip(np.array([left - shift, right - shift]), -1.0, 1.0)


def collect_shard(
    settings: DaggerSettings,
    iteration: int,
    shard: int,
    policy: Policy,
    out_path: str | Path,
    log: Callable[[str], None] = print,
) -> dict:
    """Run the shard's episodes and write the parquet shard. ``policy`` encodes every step's
    observation (what is stored) and, when beta < 1, acts as the student."""
    seeds = settings.shard_episodes(iteration, shard)
    beta, amplitude = settings.beta_at(iteration), settings.noise_at(iteration)
    envs = [NavigationEnv("checker", "full") for _ in seeds]
    experts = [ExpertPolicy() for _ in seeds]
    rngs = [
        seeding.rng(
            settings.seed,
            settings.stream(f"dagger_noise/{settings.model}"),
            iteration,
            int(s) % 2**31,
        )
        for s in seeds
    ]
    noise = [0.0] * len(seeds)
    rows, compacts = [], []
    # What the noise did on the steps that carried it (at beta = 1: executed - teacher).
    noisy_wheels: list[float] = []  # mean over the two wheels of |change|
    noisy_steering: list[float] = []  # |change of (right - left) / 2|

    def choose(batch: LockstepBatch) -> np.ndarray:
        """Label every row with the teacher, record it, and return the executed commands."""
        student = policy.act_encoded(batch.compact) if beta < 1.0 else None
        executed_rows = []
        for row, index in enumerate(batch.episodes):
            expert = experts[index]
            touch = batch.observations[row]["collision"]
            teacher = expert.act(batch.infos[row], touch)
            executed = teacher.copy()
            if not expert.recovering:  # recovery runs the pure teacher, as the authors did
                if student is not None:
                    executed = beta * teacher + (1 - beta) * student[row]
                noise[index] = steering_noise(
                    rngs[index],
                    batch.step,
                    amplitude,
                    settings.noise_hold,
                    settings.noise_period,
                    noise[index],
                )
                if noise[index]:
                    before = np.clip(executed, -1.0, 1.0)
                    executed = add_steering(before, noise[index])
                    change = executed - before
                    noisy_wheels.append(float(np.abs(change).mean()))
                    noisy_steering.append(float(abs(change[1] - change[0]) / 2))
            executed = np.clip(executed, -1.0, 1.0)
            rows.append(
                (
                    int(seeds[index]),
                    batch.step,
                    *teacher,
                    *executed,
                    bool(touch[0]),
                    bool(touch[1]),
                    *batch.infos[row]["pose"],
                    beta,
                    noise[index],
                )
            )
            compacts.append(batch.compact[row])
            executed_rows.append(executed)
        return np.stack(executed_rows)

    run_lockstep(
        policy,
        envs,
        seeds,
        choose,
        log=log,
        label=f"collect {settings.model} iter {iteration} shard {shard}",
    )
    columns = [
        "episode",
        "step",
        "teacher_left",
        "teacher_right",
        "executed_left",
        "executed_right",
        "collision_left",
        "collision_right",
        "x",
        "y",
        "yaw",
        "beta",
        "noise",
    ]
    steps = pd.DataFrame(rows, columns=columns).astype(
        {"step": np.int32, "x": np.float32, "y": np.float32, "yaw": np.float32}
    )
    write_shard(out_path, steps, np.stack(compacts))
    if noisy_steering:
        log(
            f"collect {settings.model} iter {iteration} shard {shard}: noise {amplitude} x max "
            f"wheel speed; measured over {len(noisy_steering)} noisy steps: mean |steering "
            f"change| {np.mean(noisy_steering):.3f}, "
            f"mean |wheel change| {np.mean(noisy_wheels):.3f}"
        )
    return {
        "episodes": len(seeds),
        "steps": len(rows),
        "beta": beta,
        "noise": amplitude,
        # Measured over the steps that carried noise: the paper's "average amplitude".
        "noisy_steps": len(noisy_steering),
        "mean_abs_noise_steering": float(np.mean(noisy_steering)) if noisy_steering else 0.0,
        "mean_abs_noise_per_wheel": float(np.mean(noisy_wheels)) if noisy_wheels else 0.0,
        "seeds": [int(s) for s in seeds],
    }
