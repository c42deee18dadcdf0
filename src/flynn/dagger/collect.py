"""DAgger collection: the teacher labels every step; the executed command mixes teacher and
student (beta) and carries held steering noise; episodes run in lockstep (``flynn.lockstep``).

A shard holds one row per step (:class:`StepRow`, whose fields are the shard's columns) and
the policy's compact input of that step (``flynn.dagger.data.write_shard``)."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from flynn import seeding
from flynn.dagger.data import write_shard
from flynn.dagger.noise import executed_command, steering_noise
from flynn.dagger.settings import DaggerSettings
from flynn.env.robot_env import NavigationEnv
from flynn.expert.policy import ExpertPolicy
from flynn.lockstep import LockstepBatch, run_lockstep
from flynn.models.policy import Policy


@dataclass(frozen=True)
class StepRow:
    """One collected step: its fields, in order, are the shard's columns."""

    episode: int  # the layout seed
    step: int
    teacher_left: float  # the label: what the teacher commands in this state
    teacher_right: float
    executed_left: float  # what the robot did (:func:`executed_command`)
    executed_right: float
    collision_left: bool  # the touch flags the policy saw
    collision_right: bool
    x: float  # the pose before the step (m, m, rad)
    y: float
    yaw: float
    beta: float  # the teacher's share of the executed command
    noise: float  # the held steering noise of this step (stale while recovering)


STEP_COLUMNS = tuple(item.name for item in dataclasses.fields(StepRow))
# The pose is computed in float64; the shard keeps float32, and the step as int32.
STEP_DTYPES = {"step": np.int32, "x": np.float32, "y": np.float32, "yaw": np.float32}


def steps_frame(rows: list[StepRow]) -> pd.DataFrame:
    """The shard's step table: one row per :class:`StepRow`, columns :data:`STEP_COLUMNS`."""
    values = [tuple(getattr(row, name) for name in STEP_COLUMNS) for row in rows]
    return pd.DataFrame(values, columns=list(STEP_COLUMNS)).astype(STEP_DTYPES)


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
    label = f"collect {settings.model} iter {iteration} shard {shard}"
    envs = [NavigationEnv("checker", "full", max_steps=settings.max_steps) for _ in seeds]
    experts = [ExpertPolicy() for _ in seeds]
    rngs = [
        seeding.rng(
            settings.seed,
            settings.stream("dagger_noise"),
            iteration,
            int(s) % 2**31,
        )
        for s in seeds
    ]
    noise = [0.0] * len(seeds)
    rows: list[StepRow] = []
    compacts: list[np.ndarray] = []
    # What the noise did on the steps that carried it (at beta = 1: executed - teacher).
    noisy_wheels: list[float] = []  # mean over the two wheels of |change|
    noisy_steering: list[float] = []  # |change of (right - left) / 2|

    def choose(batch: LockstepBatch) -> np.ndarray:
        """Label every row with the teacher, record it, and return the executed commands."""
        student = policy.act_encoded(batch.compact) if beta < 1.0 else None
        executed_rows = []
        for row, index in enumerate(batch.episodes):
            expert, info = experts[index], batch.infos[row]
            touch = batch.observations[row]["collision"]
            teacher = expert.act(info, touch)
            if expert.recovering:  # recovery runs the pure teacher, as the authors did
                executed = np.clip(teacher, -1.0, 1.0)
            else:
                noise[index] = steering_noise(
                    rngs[index],
                    batch.step,
                    amplitude,
                    settings.noise_hold,
                    settings.noise_period,
                    noise[index],
                )
                own = None if student is None else student[row]
                executed = executed_command(teacher, own, beta, noise[index])
                if noise[index]:
                    change = executed - executed_command(teacher, own, beta, 0.0)
                    noisy_wheels.append(float(np.abs(change).mean()))
                    noisy_steering.append(float(abs(change[1] - change[0]) / 2))
            x, y, yaw = info["pose"]
            rows.append(
                StepRow(
                    episode=int(seeds[index]),
                    step=batch.step,
                    teacher_left=teacher[0],
                    teacher_right=teacher[1],
                    executed_left=executed[0],
                    executed_right=executed[1],
                    collision_left=bool(touch[0]),
                    collision_right=bool(touch[1]),
                    x=x,
                    y=y,
                    yaw=yaw,
                    beta=beta,
                    noise=noise[index],
                )
            )
            compacts.append(batch.compact[row])
            executed_rows.append(executed)
        return np.stack(executed_rows)

    run_lockstep(policy, envs, seeds, choose, log=log, label=label)
    write_shard(out_path, steps_frame(rows), np.stack(compacts))
    if noisy_steering:
        log(
            f"{label}: noise {amplitude} x max wheel speed; measured over "
            f"{len(noisy_steering)} noisy steps: mean |steering change| "
            f"{np.mean(noisy_steering):.3f}, mean |wheel change| {np.mean(noisy_wheels):.3f}"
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
