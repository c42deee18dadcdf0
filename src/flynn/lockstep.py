"""The lockstep loop shared by DAgger collection, DAgger validation and evaluation: many
episodes step together, the policy encodes the whole batch in one call, finished episodes drop
out of the batch (``Policy.keep``).

What differs between the callers, which commands are executed and what is recorded, lives in
their ``choose`` callback; this loop only resets, encodes, steps and retires episodes.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from flynn.env.robot_env import NavigationEnv
from flynn.jobrun.progress import Progress
from flynn.models.policy import Policy, observation_batch


@dataclass(frozen=True)
class LockstepBatch:
    """The running episodes at one step, one row per episode (B rows)."""

    step: int  # steps every running episode has taken so far (lockstep: the same for all)
    episodes: list[int]  # (B,) index into the loop's envs / seeds of each row
    compact: np.ndarray  # (B, D) float32: the policy's encoding of the observations
    observations: list[dict[str, np.ndarray]]  # (B,) the observations that were encoded
    infos: list[dict]  # (B,) privileged state (pose, goal, ...) for a teacher


def run_lockstep(
    policy: Policy,
    envs: Sequence[NavigationEnv],
    seeds: Sequence[int],
    choose: Callable[[LockstepBatch], np.ndarray],
    *,
    log: Callable[[str], None] | None = None,
    label: str = "rollout",
) -> list[bool]:
    """Reset ``envs[i]`` to layout ``seeds[i]`` and step every episode together until each
    ends (goal reached or the env's ``max_steps``); closes each env when its episode ends.

    Each step ``choose`` gets the batch and returns the commands (B, 2) to execute. The loop
    resets the policy's state and keeps it aligned with the batch rows, but never acts:
    ``choose`` advances the state (``policy.act_encoded(batch.compact)``) when it uses the
    policy, so collection at beta = 1, which only encodes, pays for no student step.

    Progress goes to ``log`` (when given) in steps, against an upper bound that assumes every
    running episode may go on to its ``max_steps``. Returns, per episode, whether it reached
    the goal."""
    observations, infos = [], []
    for env, seed in zip(envs, seeds, strict=True):
        obs, info = env.reset(seed=int(seed))
        observations.append(obs)
        infos.append(info)
    success = [False] * len(envs)
    active = list(range(len(envs)))
    policy.eval()
    policy.reset(len(active))
    total = sum(env.max_steps for env in envs)
    progress = Progress(log, label, total=total, upper_bound=True) if log else None
    step, steps_done = 0, 0
    while active:
        batch = LockstepBatch(
            step,
            active,
            policy.encode(observation_batch([observations[i] for i in active])),
            [observations[i] for i in active],
            [infos[i] for i in active],
        )
        commands = choose(batch)
        still = []
        for row, index in enumerate(active):
            obs, _, done, cut, info = envs[index].step(commands[row])
            observations[index], infos[index] = obs, info
            if done or cut:
                success[index] = bool(done)
                envs[index].close()
            else:
                still.append(row)
        step += 1
        steps_done += len(active)
        if len(still) < len(active):
            policy.keep(np.asarray(still))
            active = [active[row] for row in still]
        if progress is not None:
            progress.total = steps_done + sum(envs[i].max_steps - step for i in active)
            progress.update(steps_done, f"{len(envs) - len(active)}/{len(envs)} episodes done")
    return success


class Rollouts(NamedTuple):
    """What :func:`run_policy_alone` returns, one entry per layout seed."""

    envs: list[NavigationEnv]  # the finished envs (their trajectories)
    success: list[bool]  # whether the episode reached the goal
    states: list[list[np.ndarray]]  # kept hidden states (H,) float16, see state_stride
    # With blind_twin: per episode (sum over steps of mean |command - blind twin's command|,
    # sum over steps of mean |command|), the two wheels averaged; else None.
    vision: list[tuple[float, float]] | None


def run_policy_alone(
    policy: Policy,
    seeds: Sequence[int],
    *,
    texture: str,
    vision: str,
    max_steps: int,
    state_stride: int = 0,
    blind_twin: bool = False,
    log: Callable[[str], None] | None = None,
    label: str = "rollout",
    watch: Callable[[LockstepBatch, np.ndarray], None] | None = None,
) -> Rollouts:
    """``policy`` alone on every layout seed, its own commands executed, episodes cut after
    ``max_steps``. With ``state_stride`` > 0 the state (H,) after every ``state_stride``-th
    step's update (steps 0, k, 2k, ...) is kept, as float16. With ``blind_twin`` the policy's
    blind twin (``Policy.track_blind_twin``) runs beside it on the same inputs with both eyes
    blanked; its commands are never executed, only compared. ``watch`` sees every step's batch
    and the commands (B, 2) chosen for it, after the policy's update and before the envs step
    (``flynn episode --model`` films an evaluation episode through it); it changes nothing."""
    envs = [NavigationEnv(texture, vision, max_steps=max_steps) for _ in seeds]
    states: list[list[np.ndarray]] = [[] for _ in envs]
    # Blind, the blanked inputs are the inputs: the twin would repeat every command exactly,
    # so it is not run there (elsewhere it adds 14 % to a FLYNN rollout and 55 % to a MobileNet
    # one at the tiny preset's sizes).
    twin_differs = blind_twin and vision != "blind"
    change = np.zeros(len(envs))
    magnitude = np.zeros(len(envs))

    def choose(batch: LockstepBatch) -> np.ndarray:
        """The policy's commands (B, 2); the state after this step's update when it is kept."""
        commands = policy.act_encoded(batch.compact)
        if blind_twin:
            rows = np.asarray(batch.episodes)
            if twin_differs:
                blanked = policy.blank_eyes(observation_batch(batch.observations))
                change[rows] += np.abs(commands - policy.act_blind_twin(blanked)).mean(axis=1)
            magnitude[rows] += np.abs(commands).mean(axis=1)
        if state_stride > 0 and batch.step % state_stride == 0:
            hidden = policy.hidden_state().astype(np.float16)
            for row, index in enumerate(batch.episodes):
                states[index].append(hidden[row])
        if watch is not None:
            watch(batch, commands)
        return commands

    policy.track_blind_twin(twin_differs)
    try:
        success = run_lockstep(policy, envs, seeds, choose, log=log, label=label)
    finally:
        policy.track_blind_twin(False)
    twin = list(zip(change.tolist(), magnitude.tolist(), strict=True)) if blind_twin else None
    return Rollouts(envs, success, states, twin)
