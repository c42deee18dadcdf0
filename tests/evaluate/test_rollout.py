"""Lockstep evaluation: same episodes as one at a time; one row per episode, one per step."""

import numpy as np
import pytest
import torch

from flynn import rollout
from flynn.env import arena
from flynn.env.robot_env import NavigationEnv
from flynn.errors import PenetrationError
from flynn.evaluate.rollout import run_policy_episodes
from flynn.evaluate.run import evaluate_episodes
from flynn.evaluate.settings import evaluation_settings

from ..conftest import BearingPolicy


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


def test_lockstep_gives_the_same_episodes_as_one_at_a_time():
    seeds = [3, 4, 5]
    together = run_policy_episodes(WindFollower(), seeds, vision="blind", max_steps=80)
    policy = WindFollower()
    alone = [run_policy_episodes(policy, [s], vision="blind", max_steps=80)[0] for s in seeds]
    for a, b in zip(together, alone, strict=True):
        assert a.seed == b.seed and a.steps == b.steps and a.success == b.success
        np.testing.assert_allclose(
            a.trajectory[["x", "y", "yaw"]].to_numpy(), b.trajectory[["x", "y", "yaw"]].to_numpy()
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
    monkeypatch.setattr(rollout, "NavigationEnv", GhostObstacleEnv)
    with pytest.raises(PenetrationError, match=rf"episode {seed}, step \d+: .* inside obstacle"):
        evaluate_episodes(WindFollower(), "flynn", "blind", [seed], settings, lambda _: None)
