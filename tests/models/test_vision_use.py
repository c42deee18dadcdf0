"""Vision use: the blind twin beside a policy in evaluation, and what Table 1 makes of it."""

import math

import numpy as np
import pandas as pd
import pytest
import torch

from flynn.analysis.results import vision_sentence
from flynn.analysis.table import summarise
from flynn.evaluate.episodes import evaluate_episodes
from flynn.evaluate.metrics import vision_use
from flynn.evaluate.settings import evaluation_settings
from flynn.models.policy import Policy
from flynn.models.registry import build_policy

from ..conftest import Homing


class EyesOnly(Policy):
    """Drives on brightness alone: each wheel's speed is its eye's mean intensity, summed over
    time in the state (so the twin's state must stay with its episode). Blanked eyes: zero."""

    name = "eyes"
    encoded_size = 2

    def __init__(self):
        super().__init__()
        self.unused = torch.nn.Parameter(torch.zeros(1))  # where Policy.device looks

    def encode(self, observation):
        left = observation["left"].reshape(len(observation["left"]), -1).mean(axis=1)
        right = observation["right"].reshape(len(observation["right"]), -1).mean(axis=1)
        return (np.stack([left, right], axis=1) / 255.0).astype(np.float32)

    def initial_state(self, batch_size):
        return {"h": torch.zeros(batch_size, 2)}

    def step(self, compact, state):
        h = 0.9 * state["h"] + 0.1 * compact
        return (4.0 * h).clamp(-1, 1), {"h": h}


def _settings(default_config, max_steps=40):
    evaluation = {**default_config["evaluation"], "max_steps": max_steps}
    return evaluation_settings({**default_config, "evaluation": evaluation})


def _episodes(policy, condition, seeds, settings):
    episodes, _, _ = evaluate_episodes(policy, "flynn", condition, seeds, settings, lambda _: None)
    return episodes


def test_a_policy_driven_only_by_its_eyes_uses_vision_fully(default_config):
    settings = _settings(default_config)
    episodes = _episodes(EyesOnly(), "checker", [1, 2, 3], settings)
    assert (episodes["command_magnitude"] > 0).all()
    assert vision_use(episodes) == pytest.approx(1.0, abs=1e-6)
    # One eye open: blanking both takes away what that eye gave, still the whole command.
    assert vision_use(_episodes(EyesOnly(), "left_eye", [1], settings)) == pytest.approx(1.0)
    # Blind, it never moves: no command to compare.
    assert math.isnan(vision_use(_episodes(EyesOnly(), "blind", [1], settings)))


def test_a_policy_that_ignores_its_eyes_uses_no_vision(default_config):
    episodes = _episodes(Homing(), "checker", [1, 2], _settings(default_config))
    assert (episodes["command_magnitude"] > 0).all()
    assert (episodes["vision_change"] == 0).all() and vision_use(episodes) == 0.0


def test_the_twin_stays_with_its_episode_as_others_finish(default_config):
    settings = _settings(default_config, max_steps=60)
    together = _episodes(EyesOnly(), "checker", [4, 5, 6], settings)
    alone = pd.concat([_episodes(EyesOnly(), "checker", [s], settings) for s in (4, 5, 6)])
    np.testing.assert_allclose(
        together[["vision_change", "command_magnitude"]].to_numpy(),
        alone[["vision_change", "command_magnitude"]].to_numpy(),
        rtol=1e-6,
    )


def test_flynn_with_its_eye_gains_zeroed_uses_no_vision(default_config, wirings):
    settings = _settings(default_config, max_steps=25)
    policy = build_policy("flynn", default_config, wirings)
    sighted = _episodes(policy, "checker", [1, 2], settings)
    assert vision_use(sighted) > 0.0
    # Blind, the blanked inputs are the inputs: the twin drives exactly as the policy.
    assert vision_use(_episodes(policy, "blind", [1], settings)) == 0.0
    with torch.no_grad():
        policy.gains[:3] = 0.0  # L1, L2, L3: the eyes' only way in
    assert vision_use(_episodes(policy, "checker", [1, 2], settings)) == 0.0


def test_vision_use_weights_episodes_by_their_steps():
    episodes = pd.DataFrame(
        {"steps": [10, 30], "vision_change": [0.2, 0.0], "command_magnitude": [0.4, 0.4]}
    )
    # (0.2 x 10 + 0) / (0.4 x 40) = 0.125, not the unweighted 0.25.
    assert vision_use(episodes) == pytest.approx(0.125)


def test_table1_reports_vision_use_and_the_caption_flags_models_without_it():
    rows = []
    for model, change in (("flynn", 0.3), ("mobilenet", 0.001)):
        for seed in range(1, 5):
            rows.append(
                dict(
                    model=model,
                    condition="checker",
                    seed=seed,
                    success=seed % 2 == 0,
                    steps=100,
                    spl=0.5,
                    duration_s=2.0,
                    collisions=0,
                    vision_change=change,
                    command_magnitude=0.5,
                )
            )
    summary = summarise(
        pd.DataFrame(rows), seed=0, bootstrap_samples=200, confidence=0.95, significance=0.05
    )
    use = dict(zip(summary["model"], summary["vision_use"], strict=True))
    assert use == pytest.approx({"flynn": 0.6, "mobilenet": 0.002})
    sentence = vision_sentence(use, 0.05)
    assert sentence.startswith("MobileNet does not use vision (")
    assert "FLYNN" not in sentence and "by under 5\\,\\%: MobileNet 0.00" in sentence
    assert "its vision-loss rows do not measure robustness" in sentence
    assert "MobileNet 0.00" in sentence
    assert vision_sentence({"flynn": 0.6, "mobilenet": math.nan}, 0.05) == ""
    two = vision_sentence({"efficientnet": 0.01, "mobilenet": 0.02}, 0.05)
    assert two.startswith("EfficientNet and MobileNet do not use vision") and "their" in two


def test_a_cnn_twin_with_its_black_features_kept_commands_the_same_bits(base_config):
    """The CNN twin keeps each batch size's black-frame features for the rollout: as the
    batch shrinks, its commands are those of the twin that runs the CNN on every blanked
    frame, and a rollout with seen frames (not black) takes the full path."""
    policy = build_policy("mobilenet", base_config).eval()
    generator = np.random.default_rng(3)

    def twin_commands(kept: bool) -> list[np.ndarray]:
        policy.track_blind_twin()
        policy.reset(4)
        commands, batch = [], 4
        for step in range(9):
            if step in (3, 6):
                batch -= 1
                policy.keep(np.arange(batch))
            blanked = np.zeros((batch, policy.encoded_size), dtype=np.float32)
            blanked[:, -4:] = generator.uniform(-1, 1, (batch, 4)) if kept else tails[step]
            tails[step] = blanked[:, -4:].copy()
            act = policy.act_blind_twin if kept else lambda b: Policy.act_blind_twin(policy, b)
            commands.append(act(blanked))
        return commands

    tails: dict[int, np.ndarray] = {}
    kept = twin_commands(kept=True)
    assert sorted(policy._black_features) == [2, 3, 4]
    recomputed = twin_commands(kept=False)
    assert all(np.array_equal(a, b) for a, b in zip(kept, recomputed, strict=True))
    policy.track_blind_twin()  # a new rollout: the weights may differ, nothing is kept
    assert not policy._black_features
    policy.reset(2)
    seen = np.full((2, policy.encoded_size), 40.0, dtype=np.float32)
    policy.act_blind_twin(seen)
    assert not policy._black_features
