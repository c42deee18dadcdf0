import math

import numpy as np
import pytest

from flynn.env import arena, sensors
from flynn.env.conditions import EVAL_CONDITIONS, camera_mask
from flynn.env.robot_env import NavigationEnv
from flynn.expert.policy import ExpertPolicy

# Obstacle centres far outside the walls, 2 m apart.
OUT_OF_THE_WAY = 50.0 + 2.0 * np.arange(40, dtype=float).reshape(20, 2)


def clear_arena(env, pose=(0.0, 0.0, 0.0)):
    """Obstacles out of the way, robot at rest at ``pose``."""
    env.place_obstacles(OUT_OF_THE_WAY)
    env.place_robot(np.asarray(pose, dtype=float))


def drive(env, seed, steps):
    expert = ExpertPolicy()
    obs, info = env.reset(seed=seed)
    for _ in range(steps):
        obs, _, done, cut, info = env.step(expert.act(info, obs["collision"]))
        if done or cut:
            break
    return env.trajectory.frame()


def test_same_seed_same_trajectory_other_seed_other():
    a = drive(NavigationEnv(render_eyes=False), 11, 120)
    b = drive(NavigationEnv(render_eyes=False), 11, 120)
    c = drive(NavigationEnv(render_eyes=False), 12, 120)
    assert a.equals(b)
    assert not np.allclose(a[["x", "y"]].to_numpy()[:50], c[["x", "y"]].to_numpy()[:50])


def test_observation_matches_its_space_and_info_is_privileged():
    env = NavigationEnv()
    obs, info = env.reset(seed=3)
    assert env.observation_space.contains(obs)
    assert obs["left"].shape == (128, 128) and obs["left"].dtype == np.uint8
    assert obs["left"].std() > 5 and obs["right"].std() > 5
    assert info["obstacles"].shape == (20, 2) and info["goal"].shape == (2,)
    np.testing.assert_allclose(obs["wind"], sensors.wind(info["pose"], info["goal"]), atol=1e-6)
    assert np.hypot(*obs["wind"]) == pytest.approx(1.0, abs=1e-6)


@pytest.mark.parametrize("actuation", arena.WHEEL_ACTUATIONS)
def test_full_speed_is_about_1_25_m_per_s_and_turns_follow_the_command(actuation):
    env = NavigationEnv(render_eyes=False, wheel_actuation=actuation)
    env.reset(seed=0)
    clear_arena(env)
    for _ in range(60):
        *_, info = env.step(np.array([1.0, 1.0]))
    assert np.hypot(*info["velocity"][:2]) == pytest.approx(arena.MAX_WHEEL_SPEED, rel=0.08)
    for _ in range(40):
        *_, info = env.step(np.array([-1.0, 1.0]))  # right wheel forward: turn left
    expected = 2 * arena.MAX_WHEEL_SPEED / arena.TRACK_WIDTH
    assert info["velocity"][2] == pytest.approx(expected, rel=0.1)


@pytest.mark.parametrize("where", [(0.0, 0.0, 0.0), (4.5, -3.0, 2.0), (-5.0, 5.5, -1.0)])
@pytest.mark.parametrize(
    ("bearing", "flags"),
    [(0.0, [1.0, 1.0]), (40.0, [1.0, 0.0]), (-40.0, [0.0, 1.0])],
)
def test_collision_side_comes_from_the_contact_bearing(bearing, flags, where):
    env = NavigationEnv(render_eyes=False)
    env.reset(seed=1)
    clear_arena(env, where)
    x, y, yaw = where
    angle = math.radians(bearing) + yaw
    centres = OUT_OF_THE_WAY.copy()
    centres[0] = [x + 0.75 * math.cos(angle), y + 0.75 * math.sin(angle)]
    env.place_obstacles(centres)
    for _ in range(100):
        obs, *_, info = env.step(np.array([0.5, 0.5]))
        if obs["collision"].any():
            break
    assert obs["collision"].tolist() == flags
    # The robot has moved on by the time it touches: the bearing grows a little.
    assert math.degrees(info["collision_bearing"]) == pytest.approx(1.3 * bearing, abs=8)
    steps = env.trajectory.frame()
    assert steps[["collision_left", "collision_right"]].to_numpy()[-1].tolist() == [
        bool(f) for f in flags
    ]


def _luma_by_product(rgb: np.ndarray) -> np.ndarray:
    """The luma as first written: one float32 product of the channels with the weights."""
    return np.clip(rgb.astype(np.float32) @ sensors.GRAY_WEIGHTS + 0.5, 0, 255).astype(np.uint8)


def test_the_luma_equals_the_weighted_product_for_every_colour():
    """All 2^24 colours: the channel-by-channel luma (RGB and BGRA) gives the product's bytes."""
    colours = np.arange(1 << 24, dtype=np.uint32)
    rgb = np.stack([colours >> 16, (colours >> 8) & 255, colours & 255], -1).astype(np.uint8)
    expected = _luma_by_product(rgb)
    assert np.array_equal(sensors.to_gray(rgb), expected)
    bgra = np.concatenate([rgb[:, ::-1], np.full((len(rgb), 1), 255, np.uint8)], axis=1)
    assert np.array_equal(sensors.bgra_to_gray(bgra), expected)
    # a mutant (the sum in the other order) differs on some colours: the test can tell
    red, green, blue = (rgb[:, k].astype(np.float32) for k in range(3))
    weights = sensors.GRAY_WEIGHTS
    other = (red * weights[0] + (green * weights[1] + blue * weights[2]) + 0.5).astype(np.uint8)
    assert (other != expected).sum() > 0


def test_touch_flags_overlap_within_10_degrees():
    assert sensors.touch_flags(np.radians([5.0])).tolist() == [1.0, 1.0]
    assert sensors.touch_flags(np.radians([-9.0])).tolist() == [1.0, 1.0]
    assert sensors.touch_flags(np.radians([11.0])).tolist() == [1.0, 0.0]
    assert sensors.touch_flags(np.radians([-90.0])).tolist() == [0.0, 1.0]
    assert sensors.touch_flags(np.array([])).tolist() == [0.0, 0.0]


@pytest.mark.parametrize("vision", ["full", "left_eye", "right_eye", "blind"])
def test_vision_condition_masks_and_skips_disabled_cameras(vision):
    env = NavigationEnv(vision=vision)
    obs, _ = env.reset(seed=2)
    left_on, right_on = camera_mask(vision)
    assert (obs["left"].any()) == left_on and (obs["right"].any()) == right_on
    if vision == "blind":
        assert env._renderer is None  # nothing was rendered at all


def test_eval_conditions_are_the_papers_five():
    assert list(EVAL_CONDITIONS) == ["checker", "realistic", "left_eye", "right_eye", "blind"]
    assert EVAL_CONDITIONS["realistic"].texture == "realistic"
    assert {c.texture for k, c in EVAL_CONDITIONS.items() if k != "realistic"} == {"checker"}
    with pytest.raises(ValueError, match="unknown vision condition"):
        camera_mask("one_eye")


def test_episode_ends_at_the_goal_or_the_step_limit():
    env = NavigationEnv(render_eyes=False, max_steps=5)
    env.reset(seed=4)
    goal = env.layout.goal
    clear_arena(env, (goal[0] - 0.7, goal[1], 0.0))
    _, _, done, cut, info = env.step(np.zeros(2))
    assert done and not cut and info["success"]
    env.reset(seed=4)
    for _ in range(5):
        _, _, done, cut, _ = env.step(np.zeros(2))
    assert cut and not done
    steps = env.trajectory.frame()
    assert len(steps) == 5 and len(env.trajectory.poses) == 6


def test_realistic_textures_change_appearance_not_geometry():
    checker, realistic = NavigationEnv("checker"), NavigationEnv("realistic")
    a, info_a = checker.reset(seed=8)
    b, info_b = realistic.reset(seed=8)
    np.testing.assert_array_equal(info_a["obstacles"], info_b["obstacles"])
    np.testing.assert_array_equal(info_a["pose"], info_b["pose"])
    assert np.abs(a["left"].astype(int) - b["left"].astype(int)).mean() > 10


def test_obstacle_colours_show_in_the_images():
    env = NavigationEnv()
    env.reset(seed=5)
    goal = env.layout.goal
    # Face the nearest obstacle so that it fills part of the view.
    nearest = env.layout.obstacles[np.argmin(np.hypot(*(env.layout.obstacles - goal).T))]
    yaw = math.atan2(nearest[1] - goal[1], nearest[0] - goal[0])
    env.place_robot(np.array([goal[0], goal[1], yaw]))
    env.model.geom_rgba[env._obstacle_geoms, :3] = 0.2
    dark = env._eyes_gray()
    env.model.geom_rgba[env._obstacle_geoms, :3] = 1.0
    bright = env._eyes_gray()
    assert sum(int(b.sum()) - int(d.sum()) for b, d in zip(bright, dark, strict=True)) > 1000
