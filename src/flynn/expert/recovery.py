"""Collision recovery: back up while turning the nose away from the contact side, turn on the
spot, then hand back to the planner (the paper's "backing up, turning, and moving forward")."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flynn.expert.follower import wheels


@dataclass(frozen=True)
class RecoveryConfig:
    back_steps: int = 45  # the authors' back-up (docs/sources.md#c16)
    turn_steps: int = 12
    back_speed: float = 0.6
    turn_speed: float = 0.6


class CollisionRecovery:
    """Starts on the rising edge of a contact; ``active`` while it owns the wheels."""

    def __init__(self, cfg: RecoveryConfig | None = None) -> None:
        self.cfg = cfg or RecoveryConfig()
        self.reset()

    def reset(self) -> None:
        self._step = 0
        self._direction = 0.0
        self._was_touching = False

    @property
    def active(self) -> bool:
        return self._step > 0

    def update(self, touch: np.ndarray, goal_bearing: float) -> np.ndarray | None:
        """Wheel command while recovering, else None. ``touch`` = (left, right) flags;
        ``goal_bearing`` (rad, + = left) picks the turn for a head-on contact."""
        touching = bool(np.asarray(touch).any())
        rising = touching and not self._was_touching
        self._was_touching = touching
        cfg = self.cfg
        if rising and not self.active:
            left, right = bool(touch[0]), bool(touch[1])
            if left and not right:
                self._direction = -1.0  # contact on the left: turn the nose right
            elif right and not left:
                self._direction = 1.0
            else:
                self._direction = 1.0 if goal_bearing >= 0 else -1.0
            self._step = cfg.back_steps + cfg.turn_steps
        elif rising and self._step > cfg.turn_steps:
            self._step = cfg.turn_steps  # bumped something while backing: start turning now
        if not self.active:
            return None
        self._step -= 1
        # The yaw rate follows right - left whichever way the robot rolls, so the same sign of
        # turn rotates the nose the same way while reversing and on the spot: away from the
        # contact in both phases.
        if self._step >= cfg.turn_steps:
            return wheels(-cfg.back_speed, 0.3 * cfg.turn_speed * self._direction)
        return wheels(0.0, cfg.turn_speed * self._direction)
