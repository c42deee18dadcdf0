"""The navigation task as a Gymnasium environment.

Observation (what every policy sees): ``left``/``right`` grayscale eyes (128, 128) uint8, zero
when the vision condition disables that eye; ``wind`` (cos, sin) of the goal bearing; and
``collision`` (left, right) touch flags. Action: the wheel command (left, right) in [-1, 1].
``info`` carries the privileged state (pose, goal, obstacles) for the expert and the metrics.

Registered with Gymnasium as ``flynn/Navigation-v1`` when this module is imported:
``gymnasium.make("flynn/Navigation-v1", vision="blind")`` after ``import flynn.env.robot_env``,
or ``gymnasium.make("flynn.env.robot_env:flynn/Navigation-v1")``, which imports it.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field
from typing import ClassVar

import gymnasium as gym
import mujoco
import numpy as np
import pandas as pd

from flynn.env import arena, sensors
from flynn.env.conditions import camera_mask, check_texture
from flynn.errors import PenetrationError


def _digest(mjcf: str, assets: dict[str, bytes]) -> str:
    """sha256 of an MJCF and its assets: models compiled from equal digests render alike."""
    digest = hashlib.sha256(mjcf.encode())
    for name in sorted(assets):
        digest.update(name.encode() + b"\0" + assets[name])
    return digest.hexdigest()


@dataclass
class Trajectory:
    """Per-step record of an episode: poses (T + 1, 3), commands (T, 2), touch flags (T, 2),
    clearances (T,): the robot's distance to the nearest obstacle or wall after each step (m,
    negative = penetrating)."""

    poses: list[np.ndarray] = field(default_factory=list)
    commands: list[np.ndarray] = field(default_factory=list)
    collisions: list[np.ndarray] = field(default_factory=list)
    clearances: list[float] = field(default_factory=list)

    def frame(self) -> pd.DataFrame:
        """One row per step: pose before the step, the command, touch flags and clearance
        after it."""
        poses = np.asarray(self.poses[: len(self.commands)]).reshape(-1, 3)
        commands = np.asarray(self.commands).reshape(-1, 2)
        touch = np.asarray(self.collisions).reshape(-1, 2)
        clearance = np.asarray(self.clearances, dtype=np.float32).reshape(-1)
        return pd.DataFrame(
            {
                "step": np.arange(len(commands)),
                "x": poses[:, 0],
                "y": poses[:, 1],
                "yaw": poses[:, 2],
                "command_left": commands[:, 0],
                "command_right": commands[:, 1],
                "collision_left": touch[:, 0].astype(bool),
                "collision_right": touch[:, 1].astype(bool),
                "clearance": clearance,
            }
        )

    def path_length(self) -> float:
        """Distance travelled by the robot centre (m)."""
        xy = np.asarray(self.poses)[:, :2]
        return float(np.hypot(*np.diff(xy, axis=0).T).sum()) if len(xy) > 1 else 0.0


class NavigationEnv(gym.Env):
    """Two-eyed differential-drive robot finding a white sphere among 20 cylinders."""

    metadata: ClassVar[dict] = {
        "render_modes": ["rgb_array"],
        "render_fps": int(1 / arena.CONTROL_DT),
    }

    def __init__(
        self,
        texture: str = "checker",
        vision: str = "full",
        *,
        render_eyes: bool = True,
        image_size: int = arena.IMAGE_SIZE,
        max_steps: int = arena.MAX_STEPS,
        render_mode: str | None = None,
        fast_render: bool = True,
        max_penetration: float = arena.MAX_PENETRATION,
        wheel_actuation: str | None = None,
    ) -> None:
        self.texture = check_texture(texture)
        self.wheel_actuation = arena.check_actuation(wheel_actuation)
        self.vision = vision
        self.eye_mask = camera_mask(vision) if render_eyes else (False, False)
        self.image_size = image_size
        self.max_steps = max_steps
        self.render_mode = render_mode
        mjcf, assets = (
            arena.build_mjcf(texture, fast_render, self.wheel_actuation),
            arena.texture_assets(texture),
        )
        self.model = mujoco.MjModel.from_xml_string(mjcf, assets)
        self._render_key = _digest(mjcf, assets)
        self.data = mujoco.MjData(self.model)
        name = lambda kind, n: mujoco.mj_name2id(self.model, kind, n)  # noqa: E731
        self._obstacle_geoms = np.array(
            [name(mujoco.mjtObj.mjOBJ_GEOM, f"obstacle{i}") for i in range(arena.N_OBSTACLES)]
        )
        self._goal_geom = name(mujoco.mjtObj.mjOBJ_GEOM, "goal")
        mocap = lambda body: int(self.model.body_mocapid[name(mujoco.mjtObj.mjOBJ_BODY, body)])  # noqa: E731
        self._obstacle_mocap = np.array([mocap(f"obstacle{i}") for i in range(arena.N_OBSTACLES)])
        self._goal_mocap = mocap("goal")
        self.max_penetration = max_penetration
        self._robot_body = name(mujoco.mjtObj.mjOBJ_BODY, "robot")
        robot_geoms = [
            name(mujoco.mjtObj.mjOBJ_GEOM, g)
            for g in ("base", "caster", "caster_rear", "wheel_left", "wheel_right")
        ]
        walls = [
            name(mujoco.mjtObj.mjOBJ_GEOM, f"wall_{s}") for s in ("north", "south", "east", "west")
        ]
        self._robot_geoms = frozenset(robot_geoms)
        self._solid_geoms = frozenset([*self._obstacle_geoms.tolist(), *walls])
        self._eyes = [
            name(mujoco.mjtObj.mjOBJ_CAMERA, "eye_left"),
            name(mujoco.mjtObj.mjOBJ_CAMERA, "eye_right"),
        ]
        self._top = name(mujoco.mjtObj.mjOBJ_CAMERA, "top")
        self._renderer = None
        self._top_renderer = None
        size = (image_size, image_size)
        self.observation_space = gym.spaces.Dict(
            {
                "left": gym.spaces.Box(0, 255, size, np.uint8),
                "right": gym.spaces.Box(0, 255, size, np.uint8),
                "wind": gym.spaces.Box(-1.0, 1.0, (2,), np.float32),
                "collision": gym.spaces.Box(0.0, 1.0, (2,), np.float32),
            }
        )
        self.action_space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.layout: arena.Layout | None = None
        self.trajectory = Trajectory()
        self.steps = 0
        self._touch = np.zeros(2, dtype=np.float32)
        self._touch_bearing: float | None = None

    # -- state ---------------------------------------------------------------------------------
    def pose(self) -> np.ndarray:
        """Robot (x, y, yaw) in the world frame."""
        x, y = self.data.xpos[self._robot_body, :2]
        w, qx, qy, qz = self.data.xquat[self._robot_body]
        yaw = math.atan2(2 * (w * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz))
        return np.array([x, y, yaw])

    def obstacle_positions(self) -> np.ndarray:
        """(20, 2) obstacle centres as the physics has them (m)."""
        return self.data.mocap_pos[self._obstacle_mocap, :2].copy()

    def clearance(self) -> tuple[float, str]:
        """Distance from the robot's disc to the nearest obstacle or wall surface (m, negative
        = penetrating) and what that is (``obstacle<i>`` or ``wall``)."""
        xy = self.pose()[:2]
        gaps = np.hypot(*(self.obstacle_positions() - xy).T) - arena.OBSTACLE_RADIUS
        nearest = int(np.argmin(gaps))
        wall = arena.WALL_INNER - float(np.abs(xy).max())
        if wall <= gaps[nearest]:
            return wall - arena.ROBOT_RADIUS, "wall"
        return float(gaps[nearest]) - arena.ROBOT_RADIUS, f"obstacle{nearest}"

    def place_obstacles(self, centres: np.ndarray, colours: np.ndarray | None = None) -> None:
        """Move the obstacles to ``centres`` (20, 2) m (and recolour them, (20, 3) rgb)."""
        self.data.mocap_pos[self._obstacle_mocap, :2] = centres
        if colours is not None:
            self.model.geom_rgba[self._obstacle_geoms, :3] = colours
        mujoco.mj_forward(self.model, self.data)

    def place_goal(self, centre: np.ndarray, height: float = arena.GOAL_SPHERE_RADIUS) -> None:
        """Move the goal marker to ``centre`` (2,) m at ``height``. The marker is only drawn:
        success and the metrics use the layout's goal."""
        self.data.mocap_pos[self._goal_mocap] = [centre[0], centre[1], height]
        mujoco.mj_forward(self.model, self.data)

    def place_robot(self, pose: np.ndarray) -> None:
        """Put the robot at rest at ``pose`` (x, y, yaw)."""
        x, y, yaw = pose
        self.data.qpos[:7] = [
            x,
            y,
            arena.BASE_HEIGHT + 0.002,
            math.cos(yaw / 2),
            0,
            0,
            math.sin(yaw / 2),
        ]
        self.data.qvel[:] = 0.0
        mujoco.mj_forward(self.model, self.data)

    def distance_to_goal(self) -> float:
        """Centre-to-centre distance from the robot to the goal (m)."""
        return float(np.hypot(*(self.pose()[:2] - self.layout.goal)))

    def _contacts(self) -> tuple[np.ndarray, float | None]:
        """Touch flags and the bearing of the first robot-obstacle/wall contact (None if none)."""
        n = self.data.ncon
        if n == 0:
            return np.zeros(2, dtype=np.float32), None
        # The wheels and casters touch the floor at every substep: a few pairs, looked up in
        # Python sets before any array is built (a third of a step's physics time otherwise).
        pairs = self.data.contact.geom[:n].tolist()
        robot, solid = self._robot_geoms, self._solid_geoms
        hits = [(a in robot and b in solid) or (b in robot and a in solid) for a, b in pairs]
        if not any(hits):
            return np.zeros(2, dtype=np.float32), None
        hits = np.array(hits)
        pose = self.pose()
        where = self.data.contact.pos[:n][hits, :2] - pose[:2]
        bearings = sensors.wrap_angle(np.arctan2(where[:, 1], where[:, 0]) - pose[2])
        return sensors.touch_flags(bearings), float(bearings[0])

    def privileged(self) -> dict:
        """The state a policy never sees: for the expert, the metrics and the trajectory.

        ``collision_bearing`` is the bearing (rad, robot frame) of the first contact of the
        last step, None when it touched nothing: None rather than nan, so that two equal
        steps give equal infos (nan != nan)."""
        velocity = self.data.qvel[:6]
        return {
            "pose": self.pose(),
            "velocity": np.array([velocity[0], velocity[1], velocity[5]]),
            "goal": self.layout.goal.copy(),
            "obstacles": self.obstacle_positions(),
            "obstacle_radius": arena.OBSTACLE_RADIUS,
            "distance_to_goal": self.distance_to_goal(),
            "collision_bearing": self._touch_bearing,
            "step": self.steps,
            "layout_seed": self.layout.seed,
        }

    # -- observation ---------------------------------------------------------------------------
    def _eyes_gray(self) -> tuple[np.ndarray, np.ndarray]:
        blank = np.zeros((self.image_size, self.image_size), dtype=np.uint8)
        wanted = [cam for cam, on in zip(self._eyes, self.eye_mask, strict=True) if on]
        if not wanted:
            return blank, blank.copy()
        if self._renderer is None:
            from flynn.env.render import MultiCameraRenderer

            self._renderer = MultiCameraRenderer(
                self.model, self.image_size, max_views=2, share_key=self._render_key
            )
        views = iter(self._renderer.render_gray(self.data, wanted))
        left = next(views) if self.eye_mask[0] else blank
        right = next(views) if self.eye_mask[1] else blank.copy()
        return left, right

    def _observation(self) -> dict:
        left, right = self._eyes_gray()
        return {
            "left": left,
            "right": right,
            "wind": sensors.wind(self.pose(), self.layout.goal),
            "collision": self._touch.copy(),
        }

    # -- gymnasium API -------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start episode ``seed`` (its layout, colours, start and goal depend on it alone)."""
        super().reset(seed=seed)
        episode = seed if seed is not None else int(self.np_random.integers(0, 2**31 - 1))
        self.layout = arena.sample_layout(episode)
        mujoco.mj_resetData(self.model, self.data)
        # Obstacles and the goal marker are mocap bodies: their positions live in data (reset
        # above to the compiled ones), so they are set after the reset; colours live in model.
        self.data.mocap_pos[self._obstacle_mocap, :2] = self.layout.obstacles
        self.model.geom_rgba[self._obstacle_geoms, :3] = self.layout.colours
        self.data.mocap_pos[self._goal_mocap, :2] = self.layout.goal
        self.place_robot(self.layout.start)
        self.steps = 0
        self._touch = np.zeros(2, dtype=np.float32)
        self._touch_bearing = None
        self.trajectory = Trajectory(poses=[self.pose()])
        return self._observation(), self.privileged()

    def step(self, action):
        """Apply the wheel command for one 20 ms control step (10 physics steps)."""
        if self.layout is None:
            raise RuntimeError("call reset() before step()")
        command = np.clip(np.nan_to_num(np.asarray(action, dtype=np.float64)), -1.0, 1.0)
        self.data.ctrl[:] = arena.command_to_ctrl(command, self.wheel_actuation)
        touch = np.zeros(2, dtype=np.float32)
        bearing = None
        for _ in range(arena.FRAME_SKIP):
            mujoco.mj_step(self.model, self.data)
            flags, angle = self._contacts()
            if flags.any() and not touch.any():
                bearing = angle
            touch = np.maximum(touch, flags)
        self._touch, self._touch_bearing = touch, bearing
        self.steps += 1
        clearance, nearest = self.clearance()
        self.trajectory.commands.append(command)
        self.trajectory.collisions.append(touch.copy())
        self.trajectory.clearances.append(clearance)
        self.trajectory.poses.append(self.pose())
        if clearance < -self.max_penetration:
            x, y, _ = self.pose()
            raise PenetrationError(
                f"episode {self.layout.seed}, step {self.steps}: the robot at ({x:.3f}, {y:.3f}) "
                f"is {-clearance:.3f} m inside {nearest} (tolerance {self.max_penetration} m): "
                "the obstacles are not solid"
            )
        distance = self.distance_to_goal()
        terminated = distance < arena.GOAL_RADIUS
        truncated = not terminated and self.steps >= self.max_steps
        info = self.privileged()
        info["success"] = terminated
        # Always 0.0: the policies learn by imitating the expert (DAgger), no reward is used.
        return self._observation(), 0.0, terminated, truncated, info

    def render(self) -> np.ndarray | None:
        """Top view of the arena (256 x 256 RGB) for videos."""
        if self.render_mode != "rgb_array":
            return None
        if self._top_renderer is None:
            from flynn.env.render import MultiCameraRenderer

            self._top_renderer = MultiCameraRenderer(
                self.model, 256, max_views=1, share_key=self._render_key
            )
        return self._top_renderer.render(self.data, [self._top])[0]

    def close(self) -> None:
        for renderer in (self._renderer, self._top_renderer):
            if renderer is not None:
                renderer.close()
        self._renderer = self._top_renderer = None


# The version goes up whenever the environment's behaviour changes, so that two results under
# one id are comparable (Gymnasium's convention). Its changes, one line each:
#   v0: velocity-servo wheels, obstacle friction 1 (the first published default run's arena).
#   v1: torque-controlled wheels, the authors' obstacle friction 8 (docs/arena.md).
ENV_ID = "flynn/Navigation-v1"
# Here rather than in flynn/env/__init__.py: every job that only reads the conditions or the
# arena's constants would import Gymnasium for it. The guard keeps a reimport quiet.
if ENV_ID not in gym.registry:
    gym.register(ENV_ID, entry_point="flynn.env.robot_env:NavigationEnv")
