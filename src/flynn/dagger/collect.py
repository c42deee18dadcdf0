"""DAgger collection: the teacher labels every step; the executed command mixes teacher and
student (beta) and carries held steering noise; episodes run in lockstep (``flynn.lockstep``).

A shard holds one row per step (:class:`StepRow`, whose fields are the shard's columns) and
the policy's compact input of that step (``flynn.dagger.data.write_shard``)."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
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


@dataclass
class _ShardRecorder:
    """One shard's episodes as they run: each step's teacher label and executed command per
    episode (``choose``, the lockstep loop's chooser), and what the noise did."""

    settings: DaggerSettings
    iteration: int
    seeds: Sequence[int]
    policy: Policy
    experts: list[ExpertPolicy] = field(init=False)
    rngs: list[np.random.Generator] = field(init=False)
    noise: list[float] = field(init=False)
    rows: list[StepRow] = field(default_factory=list)
    compacts: list[np.ndarray] = field(default_factory=list)
    # What the noise did on the steps that carried it (at beta = 1: executed - teacher).
    noisy_wheels: list[float] = field(default_factory=list)  # mean of the two wheels' |change|
    noisy_steering: list[float] = field(default_factory=list)  # |change of (right - left) / 2|

    def __post_init__(self) -> None:
        settings, seeds = self.settings, self.seeds
        self.beta = settings.beta_at(self.iteration)
        self.amplitude = settings.noise_at(self.iteration)
        self.experts = [ExpertPolicy() for _ in seeds]
        self.rngs = [
            seeding.rng(
                settings.seed, settings.stream("dagger_noise"), self.iteration, int(s) % 2**31
            )
            for s in seeds
        ]
        self.noise = [0.0] * len(seeds)

    def choose(self, batch: LockstepBatch) -> np.ndarray:
        """Label every row with the teacher, record it, and return the executed commands."""
        student = self.policy.act_encoded(batch.compact) if self.beta < 1.0 else None
        executed_rows = []
        for row, index in enumerate(batch.episodes):
            own = None if student is None else student[row]
            executed_rows.append(self._step(batch, row, index, own))
        return np.stack(executed_rows)

    def _step(self, batch: LockstepBatch, row: int, index: int, own: np.ndarray | None):
        """One episode's step: the teacher's label, the executed command (the pure teacher
        while it recovers from a contact, as the authors' did), and its record."""
        expert, info = self.experts[index], batch.infos[row]
        touch = batch.observations[row]["collision"]
        teacher = expert.act(info, touch)
        if expert.recovering:
            executed = np.clip(teacher, -1.0, 1.0)
        else:
            settings = self.settings
            self.noise[index] = steering_noise(
                self.rngs[index],
                batch.step,
                self.amplitude,
                settings.noise_hold,
                settings.noise_period,
                self.noise[index],
            )
            executed = executed_command(teacher, own, self.beta, self.noise[index])
            if self.noise[index]:
                change = executed - executed_command(teacher, own, self.beta, 0.0)
                self.noisy_wheels.append(float(np.abs(change).mean()))
                self.noisy_steering.append(float(abs(change[1] - change[0]) / 2))
        x, y, yaw = info["pose"]
        self.rows.append(
            StepRow(
                episode=int(self.seeds[index]),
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
                beta=self.beta,
                noise=self.noise[index],
            )
        )
        self.compacts.append(batch.compact[row])
        return executed

    def summary(self) -> dict:
        """What the shard holds and what its noise did (the paper's "average amplitude" is
        measured over the steps that carried noise)."""
        steering, wheels = self.noisy_steering, self.noisy_wheels
        return {
            "episodes": len(self.seeds),
            "steps": len(self.rows),
            "beta": self.beta,
            "noise": self.amplitude,
            "noisy_steps": len(steering),
            "mean_abs_noise_steering": float(np.mean(steering)) if steering else 0.0,
            "mean_abs_noise_per_wheel": float(np.mean(wheels)) if wheels else 0.0,
            "seeds": [int(s) for s in self.seeds],
        }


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
    label = f"collect {settings.model} iter {iteration} shard {shard}"
    envs = [NavigationEnv("checker", "full", max_steps=settings.max_steps) for _ in seeds]
    recorder = _ShardRecorder(settings, iteration, seeds, policy)
    run_lockstep(policy, envs, seeds, recorder.choose, log=log, label=label)
    write_shard(out_path, steps_frame(recorder.rows), np.stack(recorder.compacts))
    summary = recorder.summary()
    if summary["noisy_steps"]:
        log(
            f"{label}: noise {recorder.amplitude} x max wheel speed; measured over "
            f"{summary['noisy_steps']} noisy steps: mean |steering change| "
            f"{summary['mean_abs_noise_steering']:.3f}, mean |wheel change| "
            f"{summary['mean_abs_noise_per_wheel']:.3f}"
        )
    return summary
