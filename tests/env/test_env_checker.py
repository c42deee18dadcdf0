"""Gymnasium's conventions on NavigationEnv: its own environment checker (spaces, seeding, step
determinism, returned data, render modes and close) and the registered id."""

import math
import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils import env_checker

from flynn.env.robot_env import ENV_ID, NavigationEnv


@pytest.mark.parametrize(
    "kwargs",
    [
        {},  # the configuration the pipeline runs: both eyes, 128 x 128
        {"vision": "left_eye", "image_size": 32, "render_mode": "rgb_array"},
        {"vision": "blind", "image_size": 32},
        {"render_eyes": False, "max_steps": 5},
    ],
    ids=["full", "left_eye_rendered", "blind", "no_eyes"],
)
def test_gymnasium_env_checker_passes(kwargs):
    # Made from the registry: the spec lets the checker make fresh copies for each render mode
    # and for the double close.
    env = gymnasium.make(ENV_ID, **kwargs).unwrapped
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        env_checker.check_env(env)
    env.close()
    # The checker reports most findings as warnings, not errors: none may come up.
    assert [str(w.message) for w in caught] == []


def test_gymnasium_make_gives_the_env_with_its_spaces_and_the_kwargs():
    env = gymnasium.make(ENV_ID, vision="right_eye", image_size=32, max_steps=7)
    navigation = env.unwrapped
    assert type(navigation) is NavigationEnv
    assert (navigation.vision, navigation.image_size, navigation.max_steps) == ("right_eye", 32, 7)
    assert navigation.eye_mask == (False, True)
    assert env.observation_space == gymnasium.spaces.Dict(
        {
            "left": gymnasium.spaces.Box(0, 255, (32, 32), np.uint8),
            "right": gymnasium.spaces.Box(0, 255, (32, 32), np.uint8),
            "wind": gymnasium.spaces.Box(-1.0, 1.0, (2,), np.float32),
            "collision": gymnasium.spaces.Box(0.0, 1.0, (2,), np.float32),
        }
    )
    assert env.action_space == gymnasium.spaces.Box(-1.0, 1.0, (2,), np.float32)
    observation, _ = env.reset(seed=4)
    assert env.observation_space.contains(observation)
    assert not observation["left"].any() and observation["right"].any()  # left eye off
    env.close()
    # The module path in front of the id imports the module that registers it.
    default = gymnasium.make(f"flynn.env.robot_env:{ENV_ID}").unwrapped
    assert (default.texture, default.vision, default.image_size) == ("checker", "full", 128)


def _nan_free(value) -> bool:
    if isinstance(value, float):
        return not math.isnan(value)
    if isinstance(value, np.ndarray) and value.dtype.kind == "f":
        return not np.isnan(value).any()
    return True


def test_info_holds_no_nan_and_the_bearing_only_after_a_contact():
    env = NavigationEnv(render_eyes=False)
    _, info = env.reset(seed=5)
    assert info["collision_bearing"] is None
    assert all(_nan_free(value) for value in info.values())
    touched = False
    for _ in range(400):  # straight ahead until something is in the way
        observation, _, done, cut, info = env.step(np.array([0.6, 0.6]))
        assert all(_nan_free(value) for value in info.values())
        if observation["collision"].any():
            touched = True
            break
        assert info["collision_bearing"] is None
        if done or cut:
            break
    assert touched, "layout 5 driven straight ahead should touch an obstacle or a wall"
    assert isinstance(info["collision_bearing"], float)
    assert abs(info["collision_bearing"]) <= math.pi


def test_reward_is_a_plain_zero():
    env = NavigationEnv(render_eyes=False)
    env.reset(seed=1)
    _, reward, *_ = env.step(np.array([0.5, 0.5]))
    assert type(reward) is float and reward == 0.0 and math.copysign(1.0, reward) == 1.0
