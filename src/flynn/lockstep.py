"""The lockstep loop shared by DAgger collection, DAgger validation and evaluation: many
episodes step together, the policy encodes the whole batch in one call, finished episodes drop
out of the batch (``Policy.keep``).

What differs between the callers, which commands are executed and what is recorded, lives in
their ``choose`` callback; this loop only resets, encodes, steps and retires episodes.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from flynn.env.robot_env import NavigationEnv
from flynn.models.policy import Policy, observation_batch
from flynn.progress import Progress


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


def run_policy_alone(
    policy: Policy,
    seeds: Sequence[int],
    *,
    texture: str,
    vision: str,
    max_steps: int,
    state_stride: int = 0,
    log: Callable[[str], None] | None = None,
    label: str = "rollout",
) -> tuple[list[NavigationEnv], list[bool], list[list[np.ndarray]]]:
    """``policy`` alone on every layout seed, its own commands executed, episodes cut after
    ``max_steps``: (the finished envs, per-episode success, per-episode kept hidden states).
    With ``state_stride`` > 0 the state (H,) after every ``state_stride``-th step's update
    (steps 0, k, 2k, ...) is kept, as float16."""
    envs = [NavigationEnv(texture, vision, max_steps=max_steps) for _ in seeds]
    states: list[list[np.ndarray]] = [[] for _ in envs]

    def choose(batch: LockstepBatch) -> np.ndarray:
        """The policy's commands (B, 2); the state after this step's update when it is kept."""
        commands = policy.act_encoded(batch.compact)
        if state_stride > 0 and batch.step % state_stride == 0:
            hidden = policy.hidden_state().astype(np.float16)
            for row, index in enumerate(batch.episodes):
                states[index].append(hidden[row])
        return commands

    success = run_lockstep(policy, envs, seeds, choose, log=log, label=label)
    return envs, success, states
