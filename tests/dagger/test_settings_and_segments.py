import math

import numpy as np
import pytest

from flynn import config as C
from flynn.dagger.noise import add_steering, steering_noise
from flynn.dagger.segment import collision_points, segment_chunks, straight_mask
from flynn.dagger.settings import TRAIN_SEED_BASE, dagger_settings
from flynn.models.registry import MODELS

from ..conftest import REPO


@pytest.fixture(scope="module")
def resolved():
    return C.resolve({}, C.load_schema(REPO / C.SCHEMA_RELATIVE_PATH))


def test_schedules_follow_the_paper_and_repeat_their_last_value(resolved):
    s = dagger_settings(resolved, "flynn")
    assert [s.beta_at(i) for i in range(1, 6)] == [1.0, 0.5, 0.0, 0.0, 0.0]
    assert [s.noise_at(i) for i in range(1, 5)] == [0.5, 0.3, 0.1, 0.0]
    assert (s.train.burn_in, s.train.unroll, s.train.stride) == (50, 80, 50)
    cnn = dagger_settings(resolved, "mobilenet")
    assert (cnn.train.burn_in, cnn.train.unroll, cnn.train.learning_rate) == (32, 40, 1e-4)
    assert cnn.train.camera_dropout == (0.2, 0.2, 0.2) and s.train.camera_dropout == (0.0, 0.0, 0.0)


def test_every_model_collects_on_the_same_layouts_which_never_overlap_evaluation(resolved):
    # Like with like: in one training run every model's iteration i drives the same layouts
    # (and, at beta = 1, the same noisy expert), while shards and iterations never repeat one.
    dagger = {**resolved["dagger"], "episodes_per_iteration": 7, "shards": 3}
    per_model = {}
    for model in MODELS:
        s = dagger_settings({**resolved, "dagger": dagger}, model)
        per_model[model] = [[s.shard_episodes(i, k) for k in range(3)] for i in (1, 2)]
    assert len({repr(v) for v in per_model.values()}) == 1
    seen: set[int] = set()
    for shards in per_model["flynn"]:
        assert [len(x) for x in shards] == [3, 3, 1]
        for seeds in shards:
            assert all(seed >= TRAIN_SEED_BASE for seed in seeds)  # evaluation uses < 10^9
            assert not seen & set(seeds)
            seen |= set(seeds)
    assert not set(dagger_settings(resolved, "flynn").validation_seeds()) & seen
    other_run = dagger_settings({**resolved, "dagger": dagger, "training_seed": 1}, "flynn")
    assert not {s for k in range(3) for s in other_run.shard_episodes(1, k)} & seen


def test_noise_is_held_for_50_steps_every_60():
    rng = np.random.default_rng(0)
    value, trace = 0.0, []
    for step in range(130):
        value = steering_noise(rng, step, 0.5, 50, 60, value)
        trace.append(value)
    trace = np.array(trace)
    assert (trace[50:60] == 0).all() and (trace[110:120] == 0).all()
    assert len(set(trace[:50])) == 1 and trace[0] != 0 and trace[60] != trace[0]
    assert np.abs(trace).max() <= 1.0
    assert steering_noise(rng, 3, 0.0, 50, 60, 0.2) == 0.0


def test_noise_has_the_papers_average_amplitude():
    rng = np.random.default_rng(1)
    draws = np.array([steering_noise(rng, 0, 0.5, 50, 60, 0.0) for _ in range(20000)])
    assert np.abs(draws).mean() == pytest.approx(0.5, abs=0.01)  # "average amplitude 0.5"


@pytest.mark.parametrize("steering", [-1.0, -0.6, -0.2, 0.3, 0.8])
def test_steering_keeps_its_size_within_the_wheel_limits(steering):
    teacher = np.array([0.7, 0.75])
    executed = add_steering(teacher, steering)
    assert np.abs(executed).max() <= 1.0
    turn = ((executed[1] - executed[0]) - (teacher[1] - teacher[0])) / 2
    assert turn == pytest.approx(steering)  # shifted, not clipped


def line(steps, heading=0.0, speed=0.02):
    t = np.arange(steps)[:, None]
    return t * speed * np.array([[math.cos(heading), math.sin(heading)]])


def test_straight_run_is_cut_with_the_stride():
    xy = line(400)
    assert straight_mask(xy)[:390].all()
    chunks = segment_chunks(xy, np.zeros(400, bool), chunk=130, stride=50)
    assert chunks["start"] == [0]
    # One straight segment 0..400 (keypoint 0), starts clamped to >= 130: floor((400-130)/50)+1
    # = 6 cuts at 0, 50, ..., 250 -> clamped {130, 150, 200, 250}.
    assert chunks["straight"] == [130, 150, 200, 250]
    assert chunks["turn"] == [] and chunks["collision"] == []


def test_a_turn_starts_80_steps_before_it():
    straight = line(300)
    angles = np.linspace(0, math.pi / 2, 30)  # 3 degrees per step
    arc = straight[-1] + 0.02 * np.cumsum(np.stack([np.cos(angles), np.sin(angles)], 1), axis=0)
    xy = np.concatenate([straight, arc, arc[-1] + line(200, math.pi / 2)[1:]])
    chunks = segment_chunks(xy, np.zeros(len(xy), bool), chunk=130, stride=50)
    # The heading first changes between displacements 299 and 300; the 5-step lookahead sees
    # that from step 295 on, so the turn begins there and its one chunk (the turn is shorter
    # than a chunk) starts 80 steps earlier. The end, where the lookahead runs out, would give
    # a second turn chunk at 523 - 80 = 443, which does not fit in the 529 steps.
    assert chunks["turn"] == [295 - 80]


def test_collision_chunks_cover_100_before_to_130_after():
    xy = line(600)
    touch = np.zeros(600, bool)
    touch[[300, 301, 302]] = True  # one contact, three flagged steps within 1 m
    assert collision_points(xy, touch) == [300]
    chunks = segment_chunks(xy, touch, chunk=130, stride=50)
    assert chunks["collision"] == [200, 250, 300]  # ceil((230 - 130) / 50) + 1 = 3
    assert chunks["pre_collision"] == [170]
    assert not set(chunks["straight"]) & set(range(171, 430))  # no straight chunk starts there


def test_collision_points_more_than_1_m_apart_are_separate():
    xy = line(600, speed=0.02)
    touch = np.zeros(600, bool)
    touch[[100, 130, 200]] = True  # 0.6 m then 2 m apart
    assert collision_points(xy, touch) == [100, 200]
