import math

import mujoco
import numpy as np
import pytest

from flynn.env import arena
from flynn.env.robot_env import NavigationEnv

SEEDS = range(40)


@pytest.fixture(scope="module")
def model():
    return mujoco.MjModel.from_xml_string(arena.build_mjcf("checker"))


@pytest.mark.parametrize("seed", SEEDS)
def test_layout_respects_the_placement_rules(seed):
    layout = arena.sample_layout(seed)
    obstacles = layout.obstacles
    assert obstacles.shape == (20, 2) and np.abs(obstacles).max() <= arena.OBSTACLE_AREA_HALF
    gaps = np.hypot(*(obstacles[:, None] - obstacles[None]).transpose(2, 0, 1))
    np.fill_diagonal(gaps, np.inf)
    assert gaps.min() >= arena.OBSTACLE_SPACING
    for point in (layout.start[:2], layout.goal):
        assert np.abs(point).max() <= arena.START_AREA_HALF
        assert np.hypot(*(obstacles - point).T).min() >= arena.START_CLEARANCE
    assert np.hypot(*(layout.goal - layout.start[:2])) > arena.GOAL_MIN_DISTANCE
    assert -math.pi <= layout.start[2] <= math.pi
    assert ((layout.colours >= 0.2) & (layout.colours <= 1.0)).all()


def test_layout_is_a_pure_function_of_the_seed():
    a, b, c = arena.sample_layout(5), arena.sample_layout(5), arena.sample_layout(6)
    for field in ("obstacles", "colours", "start", "goal"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))
    assert not np.allclose(a.obstacles, c.obstacles)


def test_model_geometry(model):
    def geom(name):
        return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)

    wall = geom("wall_north")
    assert model.geom_pos[wall][1] - model.geom_size[wall][1] == pytest.approx(6.95)
    assert model.geom_size[geom("wall_east")][0] == pytest.approx(7.0)
    obstacle = geom("obstacle0")
    assert model.geom_size[obstacle][:2] == pytest.approx([0.4, 0.8])
    assert model.opt.timestep * arena.FRAME_SKIP == pytest.approx(0.02)
    for name in ("eye_left", "eye_right"):
        camera = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, name)
        assert model.cam_fovy[camera] == pytest.approx(120.0)


def test_cameras_look_55_degrees_outward():
    env = NavigationEnv(render_eyes=False)
    env.reset(seed=0)
    yaw = env.pose()[2]
    for name, sign in (("eye_left", 1), ("eye_right", -1)):
        camera = mujoco.mj_name2id(env.model, mujoco.mjtObj.mjOBJ_CAMERA, name)
        forward = -env.data.cam_xmat[camera].reshape(3, 3)[:, 2]  # cameras look along -z
        assert forward[2] == pytest.approx(0.0, abs=1e-3)  # level (the robot stands flat)
        relative = math.degrees(math.atan2(forward[1], forward[0]) - yaw)
        assert (relative + 180) % 360 - 180 == pytest.approx(sign * 55.0, abs=0.5)


def test_command_to_ctrl_clips_and_scales():
    ctrl = arena.command_to_ctrl(np.array([2.0, -0.5]), "velocity")
    assert ctrl[0] == pytest.approx(arena.MAX_WHEEL_OMEGA)
    assert ctrl[1] == pytest.approx(-0.5 * arena.MAX_WHEEL_OMEGA)
    assert arena.command_to_ctrl(np.array([np.nan, 0.0])).tolist() == [0.0, 0.0]


@pytest.mark.parametrize("actuation", arena.WHEEL_ACTUATIONS)
def test_obstacles_have_the_authors_friction_and_nothing_else_does(actuation):
    model = mujoco.MjModel.from_xml_string(arena.build_mjcf("checker", actuation=actuation))
    obstacles = [model.geom(f"obstacle{i}").id for i in range(arena.N_OBSTACLES)]
    assert arena.OBSTACLE_FRICTION == 8.0
    np.testing.assert_array_equal(model.geom_friction[obstacles, 0], 8.0)
    for name in ("wall_north", "wall_east", "floor", "base"):
        assert model.geom_friction[model.geom(name).id, 0] == 1.0, name


def test_velocity_wheels_are_servos():
    model = mujoco.MjModel.from_xml_string(arena.build_mjcf("checker", actuation="velocity"))
    wheels = [model.joint(f"wheel_{side}").dofadr[0] for side in ("left", "right")]
    np.testing.assert_allclose(model.dof_damping[wheels], 0.002)
    assert (model.actuator_biastype == mujoco.mjtBias.mjBIAS_AFFINE).all()  # velocity servo
    np.testing.assert_allclose(model.actuator_forcerange, [[-0.5, 0.5]] * 2)


def test_the_default_wheels_are_the_authors_torque_motors():
    assert arena.WHEEL_ACTUATION == "torque"
    model = mujoco.MjModel.from_xml_string(arena.build_mjcf("checker"))
    wheels = [model.joint(f"wheel_{side}").dofadr[0] for side in ("left", "right")]
    np.testing.assert_allclose(model.dof_damping[wheels], 0.2)
    np.testing.assert_allclose(model.dof_armature[wheels], 0.02)
    assert (model.actuator_biastype == mujoco.mjtBias.mjBIAS_NONE).all()  # plain motor
    np.testing.assert_allclose(model.actuator_gear[:, 0], 3.0)
    np.testing.assert_allclose(model.actuator_ctrlrange, [[-2.0, 2.0]] * 2)
    # A free wheel settles where the motor's torque meets the hinge damping: at command 1.0,
    # MAX_WHEEL_OMEGA, as the velocity servo's target.
    ctrl = arena.command_to_ctrl(np.array([1.0, -2.0]), "torque")
    np.testing.assert_allclose(3.0 * ctrl / 0.2, [arena.MAX_WHEEL_OMEGA, -arena.MAX_WHEEL_OMEGA])
    assert abs(ctrl).max() <= 2.0


def test_unknown_actuation_is_a_clear_error():
    with pytest.raises(ValueError, match="wheel actuation 'servo'"):
        arena.build_mjcf("checker", actuation="servo")
    with pytest.raises(ValueError, match="wheel actuation"):
        NavigationEnv(render_eyes=False, wheel_actuation="servo")


def test_unknown_texture_is_a_clear_error():
    with pytest.raises(ValueError, match="unknown texture set 'grassy'"):
        arena.build_mjcf("grassy")
