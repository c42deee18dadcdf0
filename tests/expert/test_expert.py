import math
import os
import subprocess
import sys

import numpy as np
import pytest

from flynn.env import arena
from flynn.env.optimal_path import shortest_path_length
from flynn.evaluate.expert_episode import run_expert_episode
from flynn.evaluate.metrics import collision_count
from flynn.expert.follower import HeadingFollower, wheels
from flynn.expert.recovery import RECOVERIES, CollisionRecovery, RecoveryConfig
from flynn.expert.vfh_star import VFHStar


def test_histogram_blocks_the_enlarged_obstacle_and_near_walls():
    planner = VFHStar()
    free = planner.free_sectors(np.zeros(2), np.array([[1.5, 0.0]]))
    half_width = math.degrees(math.asin(planner.cfg.enlarged_radius / 1.5))
    for degrees in (0.0, half_width - 3):
        assert not free[planner.sector(math.radians(degrees))]
    for degrees in (half_width + 3, 90.0, 180.0):
        assert free[planner.sector(math.radians(degrees))]
    near_wall = planner.free_sectors(
        np.array([planner.cfg.wall_limit - 0.3, 0.0]), np.empty((0, 2))
    )
    assert not near_wall[planner.sector(0.0)] and near_wall[planner.sector(math.pi)]


def test_plan_goes_straight_when_clear_and_around_when_blocked():
    planner = VFHStar()
    assert planner.plan(np.array([0, 0, 0.0]), np.array([4.0, 0.0]), np.array([[0.0, 3.0]])) == 0.0
    heading = planner.plan(np.array([0, 0, 0.0]), np.array([4.0, 0.0]), np.array([[2.0, 0.0]]))
    assert heading is not None and abs(heading) > 0.3  # steers off the direct line
    step = np.array([math.cos(heading), math.sin(heading)]) * planner.cfg.step
    assert planner.segment_clear(np.zeros(2), step, np.array([[2.0, 0.0]]))


def test_follower_turns_towards_the_heading_and_slows_for_big_errors():
    follower = HeadingFollower()
    left_turn = follower.command(0.0, 0.5)
    assert left_turn[1] > left_turn[0] > 0  # right wheel faster: turning left
    follower.reset()
    about_face = follower.command(0.0, math.pi - 0.1)
    assert about_face[0] == pytest.approx(-about_face[1])  # on the spot
    assert np.abs(wheels(1.0, 0.8)).max() == pytest.approx(1.0)


def test_recovery_backs_up_then_turns_away_from_the_contact():
    recovery = CollisionRecovery(RecoveryConfig(back_steps=3, turn_steps=2))
    assert recovery.update(np.array([0.0, 0.0]), 0.0) is None
    commands = [recovery.update(np.array([1.0, 0.0]), 0.0)]  # contact on the left
    commands += [recovery.update(np.array([0.0, 0.0]), 0.0) for _ in range(4)]
    backing, turning = commands[:3], commands[3:]
    assert all(c.sum() < 0 for c in backing)  # reversing
    assert all(c[0] > 0 > c[1] for c in turning)  # left wheel forward: nose turns right
    assert all(c[1] < c[0] for c in backing)  # right wheel reverses faster: nose turns right too
    assert recovery.update(np.array([0.0, 0.0]), 0.0) is None  # done: planner again


def _authors_wheels(v: float, angle: float) -> np.ndarray:
    """The authors' command mapping (their vel_angle_to_action): turn = 0.5 x angle, each
    wheel v -+ turn, scaled down together beyond 1; in m/s, their 0.7 being 1.25 m/s."""
    turn = 0.5 * angle
    left, right = v - turn, v + turn
    scale = max(1.0, abs(left), abs(right))
    return np.array([left, right]) / scale / 0.7 * arena.MAX_WHEEL_SPEED


@pytest.mark.parametrize(("touch", "authors_direction"), [((1.0, 0.0), -1.0), ((0.0, 1.0), 1.0)])
def test_the_default_recovery_is_the_authors_back_up_then_the_planner(touch, authors_direction):
    """45 steps of the authors' (v, angle) = (-0.35, 0.1 x dir), dir -1 for a contact on the
    left, in m/s on the ground: 0.625 m/s backwards, each wheel 0.089 m/s off; no turn after."""
    assert RECOVERIES["authors"] == RecoveryConfig()
    recovery = CollisionRecovery()
    commands = [recovery.update(np.array(touch), 0.0)]
    while commands[-1] is not None:
        commands.append(recovery.update(np.zeros(2), 0.0))
    assert len(commands) == 45 + 1  # then the planner again
    expected = _authors_wheels(-0.35, 0.1 * authors_direction)
    for command in commands[:-1]:
        np.testing.assert_allclose(command * arena.MAX_WHEEL_SPEED, expected, rtol=1e-12)
    assert expected.mean() == pytest.approx(-0.625)
    assert abs(expected[1] - expected[0]) / 2 == pytest.approx(0.0893, abs=1e-4)
    # Bumping something while backing ends the back-up: the planner steers from there.
    recovery = CollisionRecovery()
    recovery.update(np.array(touch), 0.0)
    recovery.update(np.zeros(2), 0.0)
    assert recovery.update(np.array(touch), 0.0) is None and not recovery.active


@pytest.mark.parametrize("actuation", ["velocity", "torque"])
@pytest.mark.parametrize("name", sorted(RECOVERIES))
@pytest.mark.parametrize(("touch", "away"), [((1.0, 0.0), -1.0), ((0.0, 1.0), 1.0)])
def test_recovery_turns_the_nose_away_from_the_contact_in_both_phases(touch, away, name, actuation):
    """Drive the recovery's own commands in the arena: after a left contact the heading must
    turn right (negative) while backing up and again while turning on the spot (where the
    recovery has that phase), and the mirror image; the back-up reaches its speed."""
    from flynn.env.robot_env import NavigationEnv

    from ..env.test_env import clear_arena

    cfg = RECOVERIES[name]
    env = NavigationEnv(render_eyes=False, max_steps=10**6, wheel_actuation=actuation)
    env.reset(seed=1)
    clear_arena(env, (0.0, 0.0, 0.0))
    recovery = CollisionRecovery(cfg)
    poses = [env.pose()]
    command = recovery.update(np.array(touch), 0.0)
    while command is not None:
        env.step(command)
        poses.append(env.pose())
        command = recovery.update(np.zeros(2), 0.0)
    poses = np.array(poses)
    yaws = np.unwrap(poses[:, 2])
    assert len(yaws) == cfg.back_steps + cfg.turn_steps + 1
    backing = yaws[cfg.back_steps] - yaws[0]
    assert away * backing > math.radians(10), math.degrees(backing)
    if cfg.turn_steps:
        turning = yaws[-1] - yaws[cfg.back_steps]
        assert away * turning > math.radians(10), math.degrees(turning)
    # The back-up's speed over its last 10 steps: the commanded one (1.0 = 1.25 m/s), within
    # the lag of the wheels' dynamics.
    last = poses[cfg.back_steps - 10 : cfg.back_steps + 1, :2]
    speed = np.hypot(*np.diff(last, axis=0).T).sum() / (10 * arena.CONTROL_DT)
    assert speed == pytest.approx(cfg.back_speed * arena.MAX_WHEEL_SPEED, rel=0.1)


def test_collision_count_merges_contacts_within_10_steps():
    import pandas as pd

    flags = np.zeros(60, dtype=bool)
    flags[[3, 4, 9, 30, 45]] = True
    steps = pd.DataFrame({"collision_left": flags, "collision_right": np.zeros(60, dtype=bool)})
    assert collision_count(steps) == 3  # {3, 4, 9} | {30} | {45}


@pytest.mark.parametrize(
    ("seed", "actuation"),
    [(21, None), (22, None), (23, None), (24, None), (25, None), (21, "torque"), (22, "torque")],
)
def test_expert_reaches_the_goal_and_its_path_is_no_shorter_than_the_optimum(seed, actuation):
    result = run_expert_episode(seed, wheel_actuation=actuation)
    assert result.success and result.steps < arena.MAX_STEPS
    layout = arena.sample_layout(seed)
    optimal = shortest_path_length(layout.start, layout.goal, layout.obstacles)
    assert optimal <= result.path_length + 1e-6
    assert result.path_length < 1.6 * optimal


def _per_sector_planner():
    from ..conftest import REPO, load_script

    return load_script(REPO / "benchmarks/_baselines.py").PerSectorVFHStar()


def _in_portable_process(check: str) -> None:
    """Run the check ``check`` of this module in a fresh process with a job's portable pins.

    The per-sector oracle computes its arcs with NumPy's ``arcsin``, whose AVX-512 kernel
    rounds 1 ulp away from the C library's ``asin`` that the bit-mask planner calls; the pins
    keep NumPy off those kernels in every job, so that is where the two must agree.
    """
    from flynn import numerics

    from ..conftest import REPO

    environment = numerics.apply("portable", dict(os.environ))
    done = subprocess.run(
        [sys.executable, "-c", f"from tests.expert import test_expert; test_expert.{check}()"],
        cwd=REPO, env=environment, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]


def _situations(count: int, seed: int):
    """Random positions and layouts, a third with an obstacle overlapping the robot's enlarged
    disc and a third hugging a wall, where arcs and wall windows meet sector edges."""
    rng = np.random.default_rng(seed)
    for index in range(count):
        position = rng.uniform(-arena.WALL_INNER, arena.WALL_INNER, 2)
        obstacles = rng.uniform(-arena.OBSTACLE_AREA_HALF, arena.OBSTACLE_AREA_HALF, (20, 2))
        if index % 3 == 0:
            obstacles[0] = position + rng.normal(0.0, 0.3, 2)
        elif index % 3 == 1:
            position[index % 2] = math.copysign(rng.uniform(5.5, 6.9), position[index % 2])
        yield position, obstacles, rng.uniform(-math.pi, math.pi)


def test_histogram_and_candidates_are_the_per_sector_formulation_bit_for_bit():
    _in_portable_process("check_histogram_and_candidates")


def check_histogram_and_candidates() -> None:
    planner, per_sector_planner = VFHStar(), _per_sector_planner()
    for position, obstacles, goal_angle in _situations(1500, seed=5):
        free = planner.free_sectors(position, obstacles)
        assert np.array_equal(free, per_sector_planner.free_sectors(position, obstacles))
        assert planner.candidates(free, goal_angle) == per_sector_planner.candidates(
            free, goal_angle
        )
    # Arcs whose edges fall on sector centres, where only the exact angular test decides:
    # obstacles straight along a sector's centre at the distances that make the half-width a
    # whole number of sectors.
    start = np.zeros(2)
    for sector in (0, 37, 90, 179):
        bearing = planner.angles[sector]
        for sectors_wide in range(3, 45):
            distance = planner.cfg.enlarged_radius / math.sin(sectors_wide * planner.resolution)
            obstacle = distance * np.array([[math.cos(bearing), math.sin(bearing)]])
            assert np.array_equal(
                planner.free_sectors(start, obstacle),
                per_sector_planner.free_sectors(start, obstacle),
            ), (sector, sectors_wide)
    # Wall windows whose edge falls on a sector's ray: positions within a few ulps of the one
    # where the gap to a wall divided by that ray's component towards it is the window, so
    # only the exact division decides; and positions past the wall limit.
    limit, window, no_obstacles = planner.cfg.wall_limit, planner.cfg.wall_window, np.zeros((0, 2))
    for sector in (0, 20, 44, 89, 90, 133, 179):
        for axis, sign in ((0, 1.0), (0, -1.0), (1, 1.0), (1, -1.0)):
            component = sign * (np.cos if axis == 0 else np.sin)(planner.angles)[sector]
            coordinate = sign * (limit - window * component)
            for _ in range(40):
                coordinate = np.nextafter(coordinate, -math.inf)
            for step in range(-40, 41):
                position = np.full(2, 0.3)
                position[axis] = coordinate
                assert np.array_equal(
                    planner.free_sectors(position, no_obstacles),
                    per_sector_planner.free_sectors(position, no_obstacles),
                ), (sector, axis, sign, step)
                coordinate = np.nextafter(coordinate, math.inf)
            position[axis] = sign * (limit + 0.05)
            assert np.array_equal(
                planner.free_sectors(position, no_obstacles),
                per_sector_planner.free_sectors(position, no_obstacles),
            )


def test_plans_are_the_per_sector_formulation_bit_for_bit_along_expert_episodes():
    """Every plan of two expert episodes, with the headings the episodes planned before, as
    the collection's teacher meets them, and plans in random situations."""
    _in_portable_process("check_plans")


def check_plans() -> None:
    from flynn.env.robot_env import NavigationEnv
    from flynn.expert.policy import ExpertPolicy

    planner, env, planned = VFHStar(), NavigationEnv(render_eyes=False), 0
    per_sector_planner = _per_sector_planner()
    for seed in (3, 8):
        expert = ExpertPolicy()
        obs, info = env.reset(seed=seed)
        done = cut = False
        while not (done or cut):
            arguments = (info["pose"], info["goal"], info["obstacles"], expert.last_heading)
            fast = planner.plan(*arguments)
            assert fast == per_sector_planner.plan(*arguments), (seed, info["step"])
            planned += 1
            obs, _, done, cut, info = env.step(expert.act(info, obs["collision"]))
    assert planned > 200
    for position, obstacles, goal_angle in _situations(300, seed=6):
        pose = np.array([*position, goal_angle])
        goal = -position
        for previous in (None, goal_angle + 0.4):
            assert planner.plan(pose, goal, obstacles, previous) == per_sector_planner.plan(
                pose, goal, obstacles, previous
            )
