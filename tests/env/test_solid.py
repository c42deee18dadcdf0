"""Obstacles and walls are solid wherever a layout puts them (not only where they were compiled),
and the env refuses to go on when the robot is inside one."""

import math

import numpy as np
import pytest

from flynn.env import arena
from flynn.env.robot_env import NavigationEnv
from flynn.errors import PenetrationError

from .test_env import OUT_OF_THE_WAY, clear_arena

CONTACT_DISTANCE = arena.OBSTACLE_RADIUS + arena.ROBOT_RADIUS  # centre to centre, 0.6 m
TOLERANCE = 0.01  # soft contacts: measured 2 mm at full speed


def clear_side(centre: np.ndarray, others: np.ndarray) -> float:
    """Approach direction (rad, from ``centre``) whose 1 m run-up keeps farthest from the other
    obstacles and the walls."""
    best, best_margin = 0.0, -np.inf
    for angle in np.linspace(-math.pi, math.pi, 72, endpoint=False):
        run_up = centre + np.outer(np.linspace(0.6, 1.0, 5), [math.cos(angle), math.sin(angle)])
        to_others = np.hypot(*(others[None] - run_up[:, None]).transpose(2, 0, 1)).min()
        margin = min(to_others - CONTACT_DISTANCE, arena.WALL_INNER - np.abs(run_up).max() - 0.2)
        if margin > best_margin:
            best, best_margin = angle, margin
    return best


def drive_straight(env: NavigationEnv, pose: np.ndarray, target: np.ndarray, steps: int):
    """Full speed ahead from ``pose``; (closest centre distance to ``target``, every step's
    touch flags, speed at the end)."""
    env.place_robot(pose)
    closest, touches = np.inf, []
    for _ in range(steps):
        obs, *_, info = env.step(np.array([1.0, 1.0]))
        closest = min(closest, float(np.hypot(*(env.pose()[:2] - target))))
        touches.append(obs["collision"].copy())
    return closest, np.array(touches), float(np.hypot(*info["velocity"][:2]))


@pytest.mark.parametrize(
    ("seed", "actuation"), [(1, "velocity"), (2, "velocity"), (3, "velocity"), (1, "torque")]
)
def test_every_obstacle_of_a_layout_stops_the_robot(seed, actuation):
    env = NavigationEnv(render_eyes=False, max_steps=10**6, wheel_actuation=actuation)
    env.reset(seed=seed)
    obstacles = env.layout.obstacles
    np.testing.assert_array_equal(env.obstacle_positions(), obstacles)
    for i, centre in enumerate(obstacles):
        angle = clear_side(centre, np.delete(obstacles, i, axis=0))
        start = centre + 1.0 * np.array([math.cos(angle), math.sin(angle)])
        pose = np.array([*start, angle + math.pi])  # facing the obstacle
        closest, touches, speed = drive_straight(env, pose, centre, steps=60)
        assert closest >= CONTACT_DISTANCE - TOLERANCE, f"seed {seed}: obstacle {i} at {centre}"
        assert touches[-1].tolist() == [1.0, 1.0], f"seed {seed}: obstacle {i}, head-on contact"
        assert speed < 0.05  # pushing against it, not sliding past


@pytest.mark.parametrize(
    "pose",
    [(5.0, 0.0, 0.0), (-5.0, 1.0, math.pi), (2.0, 5.0, math.pi / 2), (-3.0, -5.0, -math.pi / 2)],
)
def test_walls_stop_the_robot(pose):
    env = NavigationEnv(render_eyes=False, max_steps=10**6)
    env.reset(seed=1)
    clear_arena(env)
    pose = np.array(pose)
    heading = np.array([math.cos(pose[2]), math.sin(pose[2])])
    target = pose[:2] + heading * 10.0
    drive_straight(env, pose, target, steps=150)
    reached = float(np.abs(env.pose()[:2] @ np.abs(heading)))
    assert reached == pytest.approx(arena.WALL_INNER - arena.ROBOT_RADIUS, abs=TOLERANCE)
    assert env.trajectory.collisions[-1].tolist() == [1.0, 1.0]


def test_a_second_layout_moves_the_solid_obstacles_too():
    env = NavigationEnv(render_eyes=False, max_steps=10**6)
    env.reset(seed=4)
    env.reset(seed=9)  # the layout the physics has must be the latest one
    np.testing.assert_array_equal(env.obstacle_positions(), env.layout.obstacles)
    centre = env.layout.obstacles[0]
    angle = clear_side(centre, env.layout.obstacles[1:])
    start = centre + np.array([math.cos(angle), math.sin(angle)])
    closest, _, _ = drive_straight(env, np.array([*start, angle + math.pi]), centre, steps=60)
    assert closest >= CONTACT_DISTANCE - TOLERANCE


def test_driving_into_a_ghost_obstacle_raises_naming_it():
    env = NavigationEnv(render_eyes=False, max_steps=10**6)
    env.reset(seed=1)
    clear_arena(env)
    centres = OUT_OF_THE_WAY.copy()
    centres[7] = [3.0, 3.0]
    env.place_obstacles(centres)
    env.model.geom_contype[env._obstacle_geoms[7]] = 0  # what a non-solid obstacle does
    env.model.geom_conaffinity[env._obstacle_geoms[7]] = 0
    with pytest.raises(PenetrationError, match=r"episode 1, step \d+: .* inside obstacle7"):
        drive_straight(env, np.array([2.0, 3.0, 0.0]), np.array([3.0, 3.0]), steps=60)


def test_clearance_is_recorded_every_step():
    env = NavigationEnv(render_eyes=False, max_steps=10**6)
    env.reset(seed=1)
    clear_arena(env)
    centres = OUT_OF_THE_WAY.copy()
    centres[0] = [-2.0, 4.0]
    env.place_obstacles(centres)
    drive_straight(env, np.array([-3.0, 4.0, 0.0]), centres[0], steps=40)
    clearance = env.trajectory.frame()["clearance"].to_numpy()
    after_each_step = np.asarray(env.trajectory.poses[1:])[:, :2]
    expected = np.hypot(*(after_each_step - centres[0]).T) - CONTACT_DISTANCE
    np.testing.assert_allclose(clearance, expected, atol=1e-5)
    assert clearance[0] > 0.35  # starts 0.4 m clear
    assert -TOLERANCE <= min(env.trajectory.clearances) <= 0.0  # in contact, not inside


def test_resets_leave_the_compiled_geometry_alone():
    """Collision detection caches bounding volumes of the compiled geometry, so a layout may
    only move mocap bodies (data) and recolour geoms; any later change that writes geometry
    into the model fails here."""
    import mujoco

    env = NavigationEnv(render_eyes=False)
    fresh = mujoco.MjModel.from_xml_string(arena.build_mjcf("checker"))
    for seed in (3, 8, 21):
        env.reset(seed=seed)
        env.step(np.array([0.5, 0.5]))
    for field in (
        "geom_pos",
        "geom_quat",
        "geom_size",
        "geom_aabb",
        "geom_rbound",
        "geom_contype",
        "geom_conaffinity",
        "body_pos",
        "body_quat",
        "body_mocapid",
    ):
        np.testing.assert_array_equal(getattr(env.model, field), getattr(fresh, field), field)
    assert not np.array_equal(env.model.geom_rgba, fresh.geom_rgba)  # colours are per episode


def _tilt_degrees(env: NavigationEnv) -> float:
    """Angle between the robot's up axis and the vertical."""
    _, x, y, _ = env.data.xquat[env._robot_body]
    return math.degrees(math.acos(min(1.0, 1.0 - 2.0 * (x * x + y * y))))


def test_a_robot_grazing_a_high_friction_obstacle_stays_upright_and_outside_it():
    """Friction 8 on the obstacles: the disc touching one at its side (the obstacle's centre
    0.55 m off the robot's line) may be held, but is neither lifted, tipped nor pulled in."""
    env = NavigationEnv(render_eyes=False, max_steps=10**6)
    env.reset(seed=1)
    obstacles = env._obstacle_geoms
    assert (env.model.geom_friction[obstacles, 0] == arena.OBSTACLE_FRICTION).all()
    centres = OUT_OF_THE_WAY.copy()
    centres[0] = (0.0, 0.55)
    env.place_obstacles(centres)
    closest, touches, _ = drive_straight(env, np.array([-1.0, 0.0, 0.0]), centres[0], 120)
    assert touches.any(axis=1).sum() > 10  # it does touch
    assert closest >= CONTACT_DISTANCE - TOLERANCE
    assert _tilt_degrees(env) < 5.0
    assert env.data.xpos[env._robot_body, 2] == pytest.approx(arena.BASE_HEIGHT, abs=0.01)


@pytest.mark.parametrize("offset", [0.61, 0.63])
def test_a_wheel_grazing_an_obstacle_neither_grips_it_nor_tips_the_robot(offset):
    # The base's disc (0.2 m) passes the obstacle; the wheel's floor sphere (reaching 0.24 m
    # sideways) would meet it. Steering into the obstacle, a gripping wheel climbed it and
    # rolled the robot onto its side (60 degrees in a validation episode).
    env = NavigationEnv(render_eyes=False, max_steps=10**6)
    env.reset(seed=1)
    centres = OUT_OF_THE_WAY.copy()
    centres[0] = (0.0, 0.0)
    env.place_obstacles(centres)
    env.place_robot(np.array([-1.2, offset, 0.0]))
    floor = env.model.geom("floor").id
    wheels = {env.model.geom(name).id for name in ("wheel_left", "wheel_right")}
    worst_tilt, lowest_clearance = 0.0, np.inf
    for step in range(300):
        env.step(np.array([1.0, 1.0]) if step < 50 else np.array([1.0, 0.7]))
        for contact in env.data.contact[: env.data.ncon]:
            pair = {int(contact.geom1), int(contact.geom2)}
            assert not (pair & wheels) or floor in pair, f"step {step}: a wheel touches {pair}"
        worst_tilt = max(worst_tilt, _tilt_degrees(env))
        lowest_clearance = min(lowest_clearance, env.clearance()[0])
    assert worst_tilt < 5.0
    assert lowest_clearance > -TOLERANCE
