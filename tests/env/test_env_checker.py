"""Gymnasium's own environment checker on NavigationEnv: spaces, seeding, step determinism,
returned data, render modes and close."""

import math
import warnings

import numpy as np
import pytest
from gymnasium.envs.registration import EnvSpec
from gymnasium.utils import env_checker

from flynn.env.robot_env import NavigationEnv

_GYMNASIUM_EQUIVALENCE = env_checker.data_equivalence


def _nan_equals_nan(data_1, data_2, exact=False):
    floats = isinstance(data_1, float) and isinstance(data_2, float)
    if floats and math.isnan(data_1) and math.isnan(data_2):
        return True
    return _GYMNASIUM_EQUIVALENCE(data_1, data_2, exact)


@pytest.fixture
def nan_tolerant_checker(monkeypatch):
    """check_env compares plain floats with ==, so the nan that means "no contact" in
    info["collision_bearing"] reads as a non-deterministic step; here nan equals nan, and
    everything else is compared as gymnasium does (the function recurses through the patch)."""
    monkeypatch.setattr(env_checker, "data_equivalence", _nan_equals_nan)
    return env_checker.check_env


def _checked_env(**kwargs):
    env = NavigationEnv(**kwargs)
    # A spec lets the checker make fresh copies for each render mode and for the double close,
    # without registering anything in gymnasium's global registry.
    env.spec = EnvSpec("FlynnNavigation-v0", entry_point=NavigationEnv, kwargs=kwargs)
    return env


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
def test_gymnasium_env_checker_passes(nan_tolerant_checker, kwargs):
    env = _checked_env(**kwargs)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        nan_tolerant_checker(env)
    env.close()
    # The checker reports most findings as warnings, not errors: none may come up.
    assert [str(w.message) for w in caught] == []


def test_only_the_no_contact_nan_needs_the_tolerant_comparison():
    # If gymnasium learns to compare nan, this fails: drop the nan_tolerant_checker fixture.
    env = _checked_env(render_eyes=False)
    with pytest.raises(AssertionError, match="Deterministic step info are not equivalent"):
        env_checker.check_env(env)
    env.action_space.seed(123)
    action = env.action_space.sample()
    env.reset(seed=123)
    first = env.step(action)
    env.reset(seed=123)
    second = env.step(action)
    differing = [k for k in first[4] if not _GYMNASIUM_EQUIVALENCE(first[4][k], second[4][k], True)]
    assert differing == ["collision_bearing"] and np.isnan(first[4]["collision_bearing"])


def test_reward_is_a_plain_zero():
    env = NavigationEnv(render_eyes=False)
    env.reset(seed=1)
    _, reward, *_ = env.step(np.array([0.5, 0.5]))
    assert type(reward) is float and reward == 0.0 and math.copysign(1.0, reward) == 1.0
