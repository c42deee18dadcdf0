"""Evaluation jobs: lockstep episodes as one at a time; one row per episode, one per step."""

import numpy as np
import pandas as pd
import pytest
import torch

from flynn import lockstep
from flynn.env import arena
from flynn.env.robot_env import NavigationEnv
from flynn.errors import PenetrationError
from flynn.evaluate.episodes import evaluate_episodes
from flynn.evaluate.metrics import collision_events
from flynn.evaluate.settings import evaluation_settings, shard_settings

from ..conftest import BearingPolicy, Homing


class WindFollower(BearingPolicy):
    """Steers towards the goal bearing; its state counts steps so that ``keep`` matters."""

    name = "wind"

    def __init__(self):
        super().__init__(gain=0.8)

    def step(self, compact, state):
        turn = self.gain * compact[:, 1:2]  # sin of the bearing
        slow = torch.clamp(state["h"] / 20.0, max=1.0) * 0.6  # speeds up over 20 steps
        command = torch.cat([slow - turn, slow + turn], dim=1).clamp(-1, 1)
        return command, {"h": state["h"] + 1}


def _alone(policy, seeds):
    return lockstep.run_policy_alone(policy, seeds, texture="checker", vision="blind", max_steps=80)


def test_lockstep_gives_the_same_episodes_as_one_at_a_time():
    seeds = [3, 4, 5]
    envs, success, _, _ = _alone(WindFollower(), seeds)
    policy = WindFollower()
    for seed, env, reached in zip(seeds, envs, success, strict=True):
        (single,), (single_reached,), _, _ = _alone(policy, [seed])
        assert env.layout.seed == single.layout.seed == seed
        assert env.steps == single.steps and reached == single_reached
        np.testing.assert_allclose(
            env.trajectory.frame()[["x", "y", "yaw"]].to_numpy(),
            single.trajectory.frame()[["x", "y", "yaw"]].to_numpy(),
        )


def test_evaluate_episodes_tables(default_config):
    config = {**default_config, "evaluation": {**default_config["evaluation"], "max_steps": 40}}
    settings = evaluation_settings(config)
    messages = []
    episodes, steps, _ = evaluate_episodes(
        WindFollower(), "flynn", "left_eye", [1, 2], settings, messages.append
    )
    assert list(episodes["seed"]) == [1, 2]
    assert set(episodes["condition"]) == {"left_eye"} and set(episodes["model"]) == {"flynn"}
    assert (episodes["steps"] <= 40).all()
    assert episodes.loc[~episodes["success"], "spl"].eq(0).all()
    for seed, count in zip(episodes["seed"], episodes["steps"], strict=True):
        assert (steps["seed"] == seed).sum() == count
    assert "successes" in messages[-1]
    assert any("steps/s" in m and "ETA" in m for m in messages)


def test_hidden_states_are_kept_every_stride_steps(default_config):
    evaluation = {**default_config["evaluation"], "max_steps": 23, "state_stride": 5}
    settings = evaluation_settings({**default_config, "evaluation": evaluation})
    _, steps, states = evaluate_episodes(
        WindFollower(), "flynn", "blind", [1, 2], settings, lambda _: None
    )
    assert states.dtype == np.float16 and states.shape == (2 * 5, 1)  # steps 0, 5, ..., 20
    kept = steps[steps["state_row"] >= 0]
    assert kept["step"].tolist() == [0, 5, 10, 15, 20] * 2
    # The state after step t's update counts t + 1 steps (WindFollower's state is a counter).
    np.testing.assert_array_equal(states[kept["state_row"], 0], kept["step"] + 1)
    _, _, none = evaluate_episodes(
        WindFollower(), "flynn", "realistic", [1], settings, lambda _: None
    )
    assert none.shape == (0, 1)  # realistic is not among the state conditions


class GhostObstacleEnv(NavigationEnv):
    """The arena with obstacles that collide with nothing: what the env must refuse."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.model.geom_contype[self._obstacle_geoms] = 0
        self.model.geom_conaffinity[self._obstacle_geoms] = 0


def _blocked_layout_seed() -> int:
    """A layout whose straight line from start to goal runs through an obstacle."""
    for seed in range(1, 200):
        layout = arena.sample_layout(seed)
        start, goal = layout.start[:2], layout.goal
        t = np.clip((layout.obstacles - start) @ (goal - start) / np.sum((goal - start) ** 2), 0, 1)
        closest = start + t[:, None] * (goal - start)
        if np.hypot(*(layout.obstacles - closest).T).min() < 0.2:
            return seed
    raise AssertionError("no blocked layout among seeds 1..199")


def test_evaluation_fails_loudly_when_the_robot_goes_through_an_obstacle(
    default_config, monkeypatch
):
    settings = evaluation_settings(default_config)
    seed = _blocked_layout_seed()
    episodes, _, _ = evaluate_episodes(
        WindFollower(), "flynn", "blind", [seed], settings, lambda _: None
    )
    # Solid obstacles: the episode keeps its distance (touching at most).
    assert episodes["min_clearance"].iloc[0] >= -arena.MAX_PENETRATION
    monkeypatch.setattr(lockstep, "NavigationEnv", GhostObstacleEnv)
    with pytest.raises(PenetrationError, match=rf"episode {seed}, step \d+: .* inside obstacle"):
        evaluate_episodes(WindFollower(), "flynn", "blind", [seed], settings, lambda _: None)


def test_a_jobs_settings_give_the_runs_episodes(default_config):
    evaluation = {**default_config["evaluation"], "max_steps": 50, "state_stride": 7}
    config = {**default_config, "evaluation": evaluation}
    run = evaluation_settings(config)
    job = shard_settings(config, "left_eye", run.state_stride_for("left_eye"))
    assert job.conditions == ("left_eye",) and job.state_stride_for("left_eye") == 7
    assert job.shard_seeds(0) == run.shard_seeds(0) and job.max_steps == 50
    # A job's configuration carries no statistics: changing them reruns no episode.
    assert (job.bootstrap_samples, job.confidence, job.significance) == (None, None, None)
    with pytest.raises(ValueError, match=r"'blind' is not evaluated .*: left_eye\)"):
        job.condition("blind")
    outputs = [
        evaluate_episodes(WindFollower(), "flynn", "left_eye", [1, 2], s, lambda _: None)
        for s in (run, job)
    ]
    for ours, theirs in zip(*outputs, strict=True):
        if isinstance(ours, np.ndarray):
            np.testing.assert_array_equal(ours, theirs)
        else:
            pd.testing.assert_frame_equal(ours, theirs, check_exact=True)
    assert outputs[0][2].shape == (2 * 8, 1)  # steps 0, 7, ..., 49 of both episodes


# Layout 5, blind, 300 steps: Homing touches at steps 257-262, 270-274, 279-282, 286-289 and
# 293-296 (the authors' torque wheels).
@pytest.mark.parametrize(("gap", "count"), [(2, 5), (5, 3), (40, 1)])
def test_collisions_are_the_contact_events_merged_by_the_setting(default_config, gap, count):
    evaluation = {**default_config["evaluation"], "max_steps": 300, "collision_merge_steps": gap}
    settings = evaluation_settings({**default_config, "evaluation": evaluation})
    episodes, steps, _ = evaluate_episodes(
        Homing(), "homing", "blind", [5], settings, lambda _: None
    )
    touch = steps[["collision_left", "collision_right"]].to_numpy()
    assert collision_events(touch, gap).size == count
    assert episodes["collisions"].tolist() == [count]
    assert episodes["first_collision_step"].tolist() == [257]
