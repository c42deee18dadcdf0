"""The teacher: VFH* heading, PID follower and collision recovery behind one ``act`` call."""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from flynn.expert.follower import FollowerConfig, HeadingFollower
from flynn.expert.recovery import CollisionRecovery, RecoveryConfig
from flynn.expert.vfh_star import VFHConfig, VFHStar


class ExpertPolicy:
    """Privileged expert; ``act`` takes the env's info dict and the touch flags."""

    def __init__(
        self,
        vfh: VFHConfig | None = None,
        follower: FollowerConfig | None = None,
        recovery: RecoveryConfig | None = None,
    ) -> None:
        self.planner = VFHStar(vfh)
        self.follower = HeadingFollower(follower)
        self.recovery = CollisionRecovery(recovery)
        self.last_heading: float | None = None

    def reset(self) -> None:
        self.follower.reset()
        self.recovery.reset()
        self.last_heading = None

    @property
    def recovering(self) -> bool:
        return self.recovery.active

    def act(self, info: Mapping, touch: np.ndarray) -> np.ndarray:
        """Wheel command (left, right) in [-1, 1] for the current privileged state."""
        pose, goal = np.asarray(info["pose"]), np.asarray(info["goal"])
        bearing = math.atan2(goal[1] - pose[1], goal[0] - pose[0]) - pose[2]
        bearing = (bearing + math.pi) % (2 * math.pi) - math.pi
        command = self.recovery.update(touch, bearing)
        if command is not None:
            self.follower.reset()
            return command
        heading = self.planner.plan(pose, goal, np.asarray(info["obstacles"]), self.last_heading)
        if heading is None:  # boxed in: turn towards the goal on the spot
            heading = pose[2] + bearing
        self.last_heading = heading
        return self.follower.command(float(pose[2]), heading)
