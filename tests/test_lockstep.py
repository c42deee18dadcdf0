"""The shared lockstep loop: the same episodes as stepping each env by hand, and collection and
evaluation both run through it."""

import dataclasses

import numpy as np
import pandas as pd
import pytest

from flynn import lockstep
from flynn.dagger import collect
from flynn.dagger.settings import dagger_settings
from flynn.env.robot_env import NavigationEnv
from flynn.evaluate.episodes import evaluate_episodes
from flynn.evaluate.settings import evaluation_settings
from flynn.expert.policy import ExpertPolicy

from .conftest import Homing

# Blind layouts where Homing reaches the goal at different steps (210, 244, 251) or not (1).
SEEDS = [9, 13, 1, 19]
MAX_STEPS = 260


def by_hand(seed):
    """One episode, one env, no batching: (success, trajectory frame, states (T, 1))."""
    env, policy = NavigationEnv("checker", "blind", max_steps=MAX_STEPS), Homing()
    observation, _ = env.reset(seed=seed)
    policy.reset(1)
    states = []
    while True:
        batch = {key: value[None] for key, value in observation.items()}
        command = policy.act(batch)[0]
        states.append(policy.hidden_state()[0])
        observation, _, done, cut, _ = env.step(command)
        if done or cut:
            return bool(done), env.trajectory.frame(), np.stack(states)


def test_lockstep_gives_what_stepping_each_episode_by_hand_gives():
    policy = Homing()
    envs = [NavigationEnv("checker", "blind", max_steps=MAX_STEPS) for _ in SEEDS]
    seen, lines = [], []
    states = [[] for _ in SEEDS]

    def choose(batch):
        commands = policy.act_encoded(batch.compact)
        for row, index in enumerate(batch.episodes):
            states[index].append(policy.hidden_state()[row])
        assert [info["layout_seed"] for info in batch.infos] == [SEEDS[i] for i in batch.episodes]
        seen.append((batch.step, list(batch.episodes)))
        return commands

    success = lockstep.run_lockstep(policy, envs, SEEDS, choose, log=lines.append)
    alone = [by_hand(seed) for seed in SEEDS]
    assert success == [reached for reached, _, _ in alone] == [True, True, False, True]
    for env, kept, (_, frame, hand) in zip(envs, states, alone, strict=True):
        pd.testing.assert_frame_equal(env.trajectory.frame(), frame, check_exact=True)
        # The policy's state stayed with its episode as others left the batch.
        np.testing.assert_array_equal(np.stack(kept), hand)
    lengths = [len(frame) for _, frame, _ in alone]
    assert lengths == [252, 211, MAX_STEPS, 250]
    # Every step once, in order; an episode leaves the batch after its last step.
    assert [step for step, _ in seen] == list(range(MAX_STEPS))
    for step, episodes in seen:
        assert episodes == [i for i, n in enumerate(lengths) if n > step]
    # Progress in steps: the bound on the total tightened to the count as episodes ended.
    assert lines[-1].startswith(f"rollout: {sum(lengths)}/<={sum(lengths)} steps, ")
    assert lines[-1].endswith(", ETA 0 s; 4/4 episodes done")


def spy_on(module, monkeypatch):
    """Wrap ``module``'s ``run_lockstep`` (the shared one), recording every step's commands."""
    assert module.run_lockstep is lockstep.run_lockstep
    shared = lockstep.run_lockstep
    executed: dict[tuple[int, int], np.ndarray] = {}

    def spying(policy, envs, seeds, choose, **kwargs):
        def recording(batch):
            commands = choose(batch)
            for row, index in enumerate(batch.episodes):
                executed[(int(seeds[index]), batch.step)] = np.array(commands[row])
            return commands

        return shared(policy, envs, seeds, recording, **kwargs)

    monkeypatch.setattr(module, "run_lockstep", spying)
    return executed


def test_evaluation_runs_through_the_shared_loop(default_config, monkeypatch):
    # Evaluation reaches the loop through flynn.lockstep.run_policy_alone.
    executed = spy_on(lockstep, monkeypatch)
    evaluation = {**default_config["evaluation"], "max_steps": MAX_STEPS}
    settings = evaluation_settings({**default_config, "evaluation": evaluation})
    episodes, steps, _ = evaluate_episodes(
        Homing(), "homing", "blind", SEEDS, settings, lambda _: None
    )
    assert episodes["steps"].tolist() == [252, 211, MAX_STEPS, 250]
    assert len(executed) == len(steps)
    keys = zip(steps["seed"], steps["step"], strict=True)
    looped = np.array([executed[key] for key in keys])
    np.testing.assert_array_equal(steps[["command_left", "command_right"]].to_numpy(), looped)


@pytest.fixture
def short_collection(default_config, monkeypatch):
    """Collection settings for 2 episodes of at most 40 steps (iteration 2: beta < 1)."""

    class ShortEnv(NavigationEnv):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **{**kwargs, "max_steps": 40})

    monkeypatch.setattr(collect, "NavigationEnv", ShortEnv)
    settings = dagger_settings(default_config, "flynn")
    return dataclasses.replace(settings, episodes_per_iteration=2, shards=1)


def test_collection_runs_through_the_shared_loop(short_collection, monkeypatch, tmp_path):
    executed = spy_on(collect, monkeypatch)
    lines = []
    summary = collect.collect_shard(
        short_collection, 2, 0, Homing(), tmp_path / "shard.parquet", lines.append
    )
    stored = pd.read_parquet(tmp_path / "shard.parquet")
    assert summary["beta"] == 0.5 and set(stored["beta"]) == {0.5}
    assert len(stored) == len(executed) == 2 * 40
    keys = zip(stored["episode"], stored["step"], strict=True)
    looped = np.array([executed[key] for key in keys])
    np.testing.assert_array_equal(stored[["executed_left", "executed_right"]].to_numpy(), looped)
    assert any(line.startswith("collect flynn iter 2 shard 0: 80/<=80 steps") for line in lines)
    # Each stored row is the state its episode was in: replaying the executed commands in a
    # fresh env gives the stored poses, touch flags and teacher labels.
    for seed, rows in stored.groupby("episode", sort=False):
        env, expert = NavigationEnv("checker", "blind", max_steps=40), ExpertPolicy()
        observation, info = env.reset(seed=int(seed))
        for row in rows.itertuples():
            np.testing.assert_array_equal(
                np.float32([row.x, row.y, row.yaw]), info["pose"].astype(np.float32)
            )
            assert (row.collision_left, row.collision_right) == tuple(observation["collision"] > 0)
            teacher = expert.act(info, observation["collision"])
            assert (row.teacher_left, row.teacher_right) == tuple(teacher)
            observation, _, _, _, info = env.step([row.executed_left, row.executed_right])
