"""Many episodes stepping together: the policy acts on the whole batch in one call, finished
episodes drop out (``Policy.keep``)."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

import numpy as np

from flynn.env.robot_env import NavigationEnv
from flynn.evaluate.metrics import EpisodeOutcome, collision_count
from flynn.models.policy import Policy, observation_batch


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
    after every ``state_stride``-th step's update (steps 0, k, 2k, ...) is kept, as float16."""
    envs = [NavigationEnv(texture, vision, max_steps=max_steps) for _ in seeds]
    observations = [env.reset(seed=int(seed))[0] for env, seed in zip(envs, seeds, strict=True)]
    active = list(range(len(envs)))
    policy.eval()
    policy.reset(len(active))
    outcomes: dict[int, EpisodeOutcome] = {}
    states: list[list[np.ndarray]] = [[] for _ in envs]
    started, steps_done, last_log = time.monotonic(), 0, time.monotonic()
    while active:
        commands = policy.act(observation_batch([observations[i] for i in active]))
        if state_stride > 0 and envs[active[0]].steps % state_stride == 0:
            # Lockstep: every running episode is at the same step.
            hidden = policy.hidden_state().astype(np.float16)
            for row, index in enumerate(active):
                states[index].append(hidden[row])
        still = []
        for row, index in enumerate(active):
            obs, _, done, cut, _ = envs[index].step(commands[row])
            observations[index] = obs
            steps_done += 1
            if done or cut:
                env = envs[index]
                steps = env.trajectory.frame()
                outcomes[index] = EpisodeOutcome(
                    int(seeds[index]),
                    bool(done),
                    env.steps,
                    collision_count(steps, merge_gap),
                    env.trajectory.path_length(),
                    steps,
                    np.stack(states[index]) if states[index] else None,
                    np.arange(len(states[index])) * state_stride if states[index] else None,
                )
                states[index] = []
                env.close()
            else:
                still.append(row)
        if len(still) < len(active):
            policy.keep(np.asarray(still))
            active = [active[row] for row in still]
        now = time.monotonic()
        if log and (now - last_log > 10 or not active):
            last_log = now
            rate = steps_done / max(now - started, 1e-9)
            # Upper bound: every running episode may go on to max_steps.
            left = sum(max_steps - envs[i].steps for i in active)
            log(
                f"{label}: {len(outcomes)}/{len(envs)} episodes done, {steps_done} steps, "
                f"{rate:.0f} steps/s, ETA <= {left / max(rate, 1e-9):.0f} s"
            )
    return [outcomes[i] for i in range(len(envs))]
