"""The arena: constants, the per-episode layout (a pure function of the seed) and the MJCF.

The paper fixes a 14 x 14 m walled arena with 20 cylinders of radius 0.4 m
(docs/sources.md#p8); the other constants follow the authors' environment
(docs/sources.md#c10): cylinders 1.6 m high and at least 1.5 m apart, start and goal at least
1.2 m from every obstacle centre and more than 4.667 m (2/3 of the 7 m half-extent) apart.
The robot is differential drive, its wheels driven by the authors' torque motors
(``WHEEL_ACTUATION = "velocity"`` gives velocity servos instead, the command keeping its
meaning) and frictionless front and rear ball casters. Each wheel
touches the floor through a sphere (one clean contact point; a cylinder-plane contact jitters
under full torque) and is drawn as a tyre-shaped cylinder. The spheres touch only the floor
(collision bit 2, which only the floor accepts): they reach 4 cm beyond the base's disc, and a
spinning wheel with its grip pressed against an obstacle climbed it and rolled the robot onto
its side (measured: 60 degrees of tilt in a validation episode). Obstacles and walls meet the
base and the casters.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np

from flynn import seeding
from flynn.env.conditions import check_texture

ARENA_HALF = 7.0  # wall centre lines at +-7 m
WALL_HALF_THICKNESS = 0.05
WALL_HALF_HEIGHT = 0.3
WALL_INNER = ARENA_HALF - WALL_HALF_THICKNESS  # 6.95 m
N_OBSTACLES = 20
OBSTACLE_RADIUS = 0.4
OBSTACLE_HALF_HEIGHT = 0.8
# Sliding friction of the obstacles, the authors' value (walls and robot keep MuJoCo's 1.0). A
# contact takes the larger of its two geoms' frictions, so the robot's disc grips an obstacle it
# touches rather than sliding along it. The authors' obstacles are 30 kg bodies on slide joints
# locked to +-0.1 mm; the mocap bodies here are immovable, which that lock amounts to.
OBSTACLE_FRICTION = 8.0
OBSTACLE_AREA_HALF = 6.4
OBSTACLE_SPACING = 1.5
PLACEMENT_TRIES = 1024
START_AREA_HALF = 5.5
START_CLEARANCE = 1.2
START_TRIES = 512
GOAL_MIN_DISTANCE = 2.0 / 3.0 * ARENA_HALF  # 4.667 m
GOAL_TRIES = 1024
GOAL_RADIUS = 0.8  # success: robot centre within this of the goal centre
GOAL_SPHERE_RADIUS = 0.25

ROBOT_RADIUS = 0.2
# How far the robot's disc may sink into an obstacle or a wall (soft contacts give a few mm);
# more means the obstacles are not solid, and the env raises.
MAX_PENETRATION = 0.02
ROBOT_HALF_HEIGHT = 0.09
WHEEL_RADIUS = 0.06
WHEEL_HALF_WIDTH = 0.02
# (x, +-y, z) in the base frame. The authors put the axle 5 cm behind the centre; under the
# wheel torque that rocks the body between the casters, so the axle sits under the centre.
WHEEL_OFFSET = (0.0, 0.18, -0.05)
CASTER_POSITION = (0.15, 0.0, -0.05)
# A rear ball too: the torque reaction of the wheels pitches the body, and one ball alone
# would let it tip onto its edge.
REAR_CASTER_X = -0.15
# 5 mm short of the floor: the wheels carry the robot and the balls only stop it pitching.
CASTER_RADIUS = WHEEL_RADIUS - 0.005
BASE_HEIGHT = WHEEL_RADIUS - WHEEL_OFFSET[2]  # base centre above the floor: 0.11 m
TRACK_WIDTH = 2 * WHEEL_OFFSET[1]
MAX_WHEEL_SPEED = 1.25  # m/s of wheel rim at command 1.0
MAX_WHEEL_OMEGA = MAX_WHEEL_SPEED / WHEEL_RADIUS  # rad/s

# How the wheel command drives the wheels. "torque": the authors' motors (gear 3, control +-2,
# hinge damping 0.2, armature 0.02; docs/sources.md#c10), where the command sets a torque and
# the hinge damping turns it into a speed; the command is scaled so that a free wheel settles
# at 1.0 = MAX_WHEEL_SPEED (the authors' own scale, 2 x command, puts 1.0 at 1.8 m/s), so the
# expert's commands, the labels and the policies' outputs mean what they mean under
# "velocity": servos tracking the commanded wheel speed (kv 3, at most 0.5 N m), which this
# repository used before it followed the authors. Only the dynamics differ.
WHEEL_ACTUATIONS = ("velocity", "torque")
WHEEL_ACTUATION = "torque"
VELOCITY_KV = 3.0
VELOCITY_FORCE_LIMIT = 0.5  # N m
VELOCITY_HINGE = {"damping": 0.002, "armature": 0.002}
TORQUE_GEAR = 3.0
TORQUE_CTRL_LIMIT = 2.0
TORQUE_HINGE = {"damping": 0.2, "armature": 0.02}
# Control per unit command: gear x ctrl = damping x omega at the free wheel's steady state.
TORQUE_CTRL_PER_COMMAND = TORQUE_HINGE["damping"] * MAX_WHEEL_OMEGA / TORQUE_GEAR  # 1.389

CAMERA_POSITION = (0.12, 0.07, 0.09)  # left eye; the right eye mirrors y
CAMERA_YAW_DEG = 55.0  # each eye turned outward
CAMERA_FOV_DEG = 120.0  # square images: horizontal = vertical
IMAGE_SIZE = 128

TIMESTEP = 0.002
FRAME_SKIP = 10
CONTROL_DT = TIMESTEP * FRAME_SKIP  # 0.02 s, 50 Hz
# The env's default episode limit (12 s, the paper's), which the expert's own runs keep;
# DAgger's collection and validation pass dagger.max_steps and evaluation evaluation.max_steps,
# so that changing one never changes what the other does.
MAX_STEPS = 600


@dataclass(frozen=True)
class Layout:
    """Everything random about an episode; a pure function of the episode seed."""

    seed: int
    obstacles: np.ndarray  # (20, 2) centres, m
    colours: np.ndarray  # (20, 3) rgb in [0.2, 1]
    start: np.ndarray  # (3,) x, y, yaw
    goal: np.ndarray  # (2,)


def _place_obstacles(rng: np.random.Generator) -> np.ndarray:
    placed: list[np.ndarray] = []
    for _ in range(N_OBSTACLES):
        for _ in range(PLACEMENT_TRIES):
            point = rng.uniform(-OBSTACLE_AREA_HALF, OBSTACLE_AREA_HALF, 2)
            if all(np.hypot(*(point - other)) >= OBSTACLE_SPACING for other in placed):
                placed.append(point)
                break
        else:  # pragma: no cover - 20 discs always fit in 12.8 m x 12.8 m
            raise RuntimeError("could not place the obstacles")
    return np.asarray(placed)


def _clear_point(rng: np.random.Generator, obstacles: np.ndarray) -> np.ndarray:
    for _ in range(START_TRIES):
        point = rng.uniform(-START_AREA_HALF, START_AREA_HALF, 2)
        if np.hypot(*(obstacles - point).T).min() >= START_CLEARANCE:
            return point
    return np.zeros(2)  # the authors' fallback; unreachable in practice


def sample_layout(seed: int) -> Layout:
    """Obstacles, colours, start pose and goal for episode ``seed``."""
    rng = seeding.rng(seed, "arena_layout")
    obstacles = _place_obstacles(rng)
    colours = rng.uniform(0.2, 1.0, (N_OBSTACLES, 3))
    start = _clear_point(rng, obstacles)
    goal = _clear_point(rng, obstacles)
    for _ in range(GOAL_TRIES):
        if np.hypot(*(goal - start)) > GOAL_MIN_DISTANCE:
            break
        goal = _clear_point(rng, obstacles)
    yaw = rng.uniform(-math.pi, math.pi)
    return Layout(seed, obstacles, colours, np.array([*start, yaw]), goal)


@cache
def _texture_file(name: str) -> bytes:
    """PNG bytes of a scikit-image sample photo (shipped inside its wheel, CC0)."""
    import skimage.data

    path = Path(skimage.data.__file__).parent / name
    if not path.is_file():
        raise FileNotFoundError(f"{path}: texture image missing from scikit-image's data folder")
    return path.read_bytes()


def texture_assets(texture: str) -> dict[str, bytes]:
    """Files the MJCF of a texture set refers to (passed to MuJoCo as in-memory assets)."""
    if check_texture(texture) == "realistic":
        return {"grass.png": _texture_file("grass.png"), "gravel.png": _texture_file("gravel.png")}
    return {}


def _texture_xml(texture: str) -> str:
    if texture == "checker":
        return """
    <texture name="floor_tex" type="2d" builtin="checker" width="128" height="128"
             rgb1="0.8 0.8 0.8" rgb2="0.9 0.9 0.9"/>
    <texture name="wall_tex" type="2d" builtin="checker" width="64" height="64"
             rgb1="0.75 0.75 0.82" rgb2="0.55 0.55 0.62"/>
    <texture name="obstacle_tex" type="2d" builtin="checker" width="32" height="32"
             rgb1="0.7 0.2 0.2" rgb2="0.9 0.4 0.4" random="0.3"/>
    <material name="floor_mat" texture="floor_tex" rgba="0.2 0.2 0.2 1" texrepeat="6 6"
              texuniform="true"/>
    <material name="wall_mat" texture="wall_tex" rgba="0.5 0.5 0.5 1" texrepeat="2 1"/>
    <material name="obstacle_mat" texture="obstacle_tex" rgba="0.85 0.2 0.2 1" texrepeat="3 3"/>"""
    return """
    <texture name="sky_tex" type="skybox" builtin="gradient" width="256" height="256"
             rgb1="0.45 0.65 0.95" rgb2="0.95 0.97 1.0"/>
    <texture name="floor_tex" type="2d" file="grass.png"/>
    <texture name="stone_tex" type="2d" file="gravel.png"/>
    <material name="floor_mat" texture="floor_tex" rgba="0.55 0.75 0.35 1" texrepeat="4 4"
              texuniform="true"/>
    <material name="wall_mat" texture="stone_tex" rgba="0.8 0.8 0.78 1" texrepeat="4 1"/>
    <material name="obstacle_mat" texture="stone_tex" rgba="0.8 0.8 0.78 1" texrepeat="2 2"/>"""


def camera_xyaxes(yaw_deg: float) -> str:
    """MJCF xyaxes of a level camera looking along ``yaw_deg`` in its parent frame.

    A MuJoCo camera looks along its -z axis with +y up: x = forward x up, y = up.
    """
    a = math.radians(yaw_deg)
    return f"{math.sin(a):.6f} {-math.cos(a):.6f} 0 0 0 1"


def check_actuation(actuation: str | None) -> str:
    """``actuation``, or WHEEL_ACTUATION for None; a clear error for an unknown one."""
    actuation = WHEEL_ACTUATION if actuation is None else actuation
    if actuation not in WHEEL_ACTUATIONS:
        raise ValueError(f"wheel actuation {actuation!r}: expected one of {WHEEL_ACTUATIONS}")
    return actuation


def _actuator_xml(actuation: str) -> tuple[str, str]:
    """(hinge attributes, actuator elements) of the wheels."""
    if actuation == "torque":
        hinge, ctrl = TORQUE_HINGE, TORQUE_CTRL_LIMIT
        actuators = "\n".join(
            f'    <motor name="{side}" joint="wheel_{side}" gear="{TORQUE_GEAR}"'
            f' ctrlrange="{-ctrl} {ctrl}"/>'
            for side in ("left", "right")
        )
    else:
        hinge, omega, force = VELOCITY_HINGE, MAX_WHEEL_OMEGA, VELOCITY_FORCE_LIMIT
        actuators = "\n".join(
            f'    <velocity name="{side}" joint="wheel_{side}" kv="{VELOCITY_KV}"'
            f' ctrlrange="{-omega:.4f} {omega:.4f}" forcerange="{-force} {force}"/>'
            for side in ("left", "right")
        )
    return f'damping="{hinge["damping"]}" armature="{hinge["armature"]}"', actuators


def build_mjcf(
    texture: str = "checker", fast_render: bool = True, actuation: str | None = None
) -> str:
    """The arena's MJCF. ``fast_render`` trims tessellation and MSAA (the CPU renderer's cost
    is in the vertices); False keeps MuJoCo's default quality (the benchmark baseline).
    ``actuation`` picks the wheels' actuators (None: WHEEL_ACTUATION)."""
    check_texture(texture)
    hinge, actuators = _actuator_xml(check_actuation(actuation))
    quality = (
        '<quality offsamples="0" numslices="20" numstacks="2" numquads="1"/>' if fast_render else ""
    )
    wall = f'size="{ARENA_HALF} {WALL_HALF_THICKNESS} {WALL_HALF_HEIGHT}"'
    # Each obstacle (and the goal marker) is a mocap body, moved per episode through
    # ``data.mocap_pos``. A world geom moved by writing ``model.geom_pos`` is drawn where it
    # was moved, but the collision broad/mid phase keeps the world body's compile-time
    # bounding volumes, so the robot drives through it.
    obstacles = "\n".join(
        f'    <body name="obstacle{i}" mocap="true" pos="0 0 {OBSTACLE_HALF_HEIGHT}">\n'
        f'      <geom name="obstacle{i}" type="cylinder" size="{OBSTACLE_RADIUS} {OBSTACLE_HALF_HEIGHT}"'
        f' friction="{OBSTACLE_FRICTION} 0.005 0.0001" material="obstacle_mat"'
        ' rgba="0.85 0.2 0.2 1"/>\n'
        "    </body>"
        for i in range(N_OBSTACLES)
    )
    wx, wy, wz = WHEEL_OFFSET
    cx, cy, cz = CAMERA_POSITION
    return f"""<mujoco model="flynn_arena">
  <option timestep="{TIMESTEP}" gravity="0 0 -9.81" integrator="implicitfast" cone="elliptic"/>
  <visual>
    {quality}
    <global offwidth="512" offheight="256"/>
    <headlight diffuse="0.4 0.4 0.4" ambient="0.1 0.1 0.1" specular="0 0 0"/>
    <map znear="0.001"/>
  </visual>
  <asset>{_texture_xml(texture)}
  </asset>
  <default>
    <geom friction="1.0 0.005 0.0001"/>
  </default>
  <worldbody>
    <light directional="true" pos="0 0 10" dir="0 0 -1" diffuse="0.3 0.3 0.3" ambient="0.6 0.6 0.6" castshadow="false"/>
    <light directional="true" pos="0 10 5" dir="0 -1 -0.5" diffuse="0.1 0.1 0.1" ambient="0.3 0.3 0.3" castshadow="false"/>
    <light directional="true" pos="0 -10 5" dir="0 1 -0.5" diffuse="0.1 0.1 0.1" ambient="0.3 0.3 0.3" castshadow="false"/>
    <camera name="top" pos="0 0 13" xyaxes="1 0 0 0 1 0" projection="orthographic" fovy="14.4"/>
    <geom name="floor" type="plane" size="10 10 1" material="floor_mat" conaffinity="3"/>
    <geom name="wall_north" type="box" {wall} pos="0 {ARENA_HALF} {WALL_HALF_HEIGHT}" material="wall_mat"/>
    <geom name="wall_south" type="box" {wall} pos="0 {-ARENA_HALF} {WALL_HALF_HEIGHT}" material="wall_mat"/>
    <geom name="wall_east" type="box" {wall} pos="{ARENA_HALF} 0 {WALL_HALF_HEIGHT}" euler="0 0 90" material="wall_mat"/>
    <geom name="wall_west" type="box" {wall} pos="{-ARENA_HALF} 0 {WALL_HALF_HEIGHT}" euler="0 0 90" material="wall_mat"/>
{obstacles}
    <body name="goal" mocap="true" pos="0 0 {GOAL_SPHERE_RADIUS}">
      <geom name="goal" type="sphere" size="{GOAL_SPHERE_RADIUS}" rgba="1 1 1 1" contype="0"
            conaffinity="0"/>
    </body>
    <body name="robot" pos="0 0 {BASE_HEIGHT}">
      <freejoint name="robot_root"/>
      <geom name="base" type="cylinder" size="{ROBOT_RADIUS} {ROBOT_HALF_HEIGHT}" density="100"
            rgba="0.2 0.35 0.85 1"/>
      <geom name="caster" type="sphere" size="{CASTER_RADIUS}" pos="{CASTER_POSITION[0]} 0 {CASTER_POSITION[2]}"
            condim="1" mass="0.05" rgba="0.3 0.3 0.3 1"/>
      <geom name="caster_rear" type="sphere" size="{CASTER_RADIUS}" pos="{REAR_CASTER_X} 0 {CASTER_POSITION[2]}"
            condim="1" mass="0.05" rgba="0.3 0.3 0.3 1"/>
      <camera name="eye_left" pos="{cx} {cy} {cz}" xyaxes="{camera_xyaxes(CAMERA_YAW_DEG)}" fovy="{CAMERA_FOV_DEG}"/>
      <camera name="eye_right" pos="{cx} {-cy} {cz}" xyaxes="{camera_xyaxes(-CAMERA_YAW_DEG)}" fovy="{CAMERA_FOV_DEG}"/>
      <body name="wheel_left" pos="{wx} {wy} {wz}">
        <joint name="wheel_left" type="hinge" axis="0 1 0" {hinge}/>
        <geom name="wheel_left" type="sphere" size="{WHEEL_RADIUS}" density="60" group="3"
              friction="1.5 0.005 0.0001" contype="2" conaffinity="2"/>
        <geom name="tyre_left" type="cylinder" size="{WHEEL_RADIUS} {WHEEL_HALF_WIDTH}" euler="90 0 0"
              contype="0" conaffinity="0" mass="0" rgba="0.1 0.1 0.1 1"/>
      </body>
      <body name="wheel_right" pos="{wx} {-wy} {wz}">
        <joint name="wheel_right" type="hinge" axis="0 1 0" {hinge}/>
        <geom name="wheel_right" type="sphere" size="{WHEEL_RADIUS}" density="60" group="3"
              friction="1.5 0.005 0.0001" contype="2" conaffinity="2"/>
        <geom name="tyre_right" type="cylinder" size="{WHEEL_RADIUS} {WHEEL_HALF_WIDTH}" euler="90 0 0"
              contype="0" conaffinity="0" mass="0" rgba="0.1 0.1 0.1 1"/>
      </body>
    </body>
  </worldbody>
  <actuator>
{actuators}
  </actuator>
</mujoco>
"""


def command_to_ctrl(command: np.ndarray, actuation: str | None = None) -> np.ndarray:
    """The one mapping from a policy's command (left, right wheel speed in [-1, 1]) to the
    actuator controls: wheel angular velocity targets (rad/s) for "velocity", motor controls
    (torque / gear) for "torque". Out-of-range values are clipped."""
    command = np.clip(np.nan_to_num(np.asarray(command, dtype=np.float64), nan=0.0), -1.0, 1.0)
    if check_actuation(actuation) == "torque":
        return command * TORQUE_CTRL_PER_COMMAND
    return command * MAX_WHEEL_OMEGA
