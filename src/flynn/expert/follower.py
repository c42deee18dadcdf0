"""From a desired heading to the wheel command: a PID on the heading error sets the turn, the
linear speed falls with the error (turning on the spot beyond 90 degrees)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from flynn.env import arena
from flynn.env.sensors import wrap_angle


@dataclass(frozen=True)
class FollowerConfig:
    """Gains act on radians; the command is in normalised wheel speed (1 = 1.25 m/s)."""

    cruise: float = 1.0
    kp: float = 1.2
    ki: float = 0.0
    kd: float = 0.06
    integral_limit: float = 0.5


def wheels(linear: float, turn: float) -> np.ndarray:
    """(left, right) wheel command from a linear speed and a turn (both normalised), scaled
    down together so that neither wheel exceeds 1."""
    left, right = linear - turn, linear + turn
    scale = max(1.0, abs(left), abs(right))
    return np.array([left / scale, right / scale])


class HeadingFollower:
    """PID heading controller with state (integral, previous error); reset per episode."""

    def __init__(self, cfg: FollowerConfig | None = None, dt: float = arena.CONTROL_DT) -> None:
        self.cfg = cfg or FollowerConfig()
        self.dt = dt
        self.reset()

    def reset(self) -> None:
        self._integral = 0.0
        self._previous: float | None = None

    def command(self, yaw: float, heading: float) -> np.ndarray:
        """Wheel command steering from ``yaw`` towards ``heading`` (rad)."""
        cfg = self.cfg
        error = float(wrap_angle(heading - yaw))
        self._integral = float(
            np.clip(self._integral + error * self.dt, -cfg.integral_limit, cfg.integral_limit)
        )
        derivative = (
            0.0 if self._previous is None else float(wrap_angle(error - self._previous)) / self.dt
        )
        self._previous = error
        turn = float(
            np.clip(cfg.kp * error + cfg.ki * self._integral + cfg.kd * derivative, -1.0, 1.0)
        )
        linear = cfg.cruise * max(0.0, math.cos(error))
        return wheels(linear, turn)
