"""Collision recovery: back up with the nose turning away from the contact, then hand back to
the planner, which steers around the obstacle (the authors' teacher, docs/sources.md#c16).

The authors' back-up is (v, angle) = (-0.35, +-0.1) of their command mapping for 45 steps
(turn = 0.5 x angle, each wheel v -+ turn, 0.7 = 1.25 m/s on the ground); in this project's
wheel units (1 = 1.25 m/s) that is a speed of 0.35 / 0.7 = 0.5 and a wheel offset of
0.05 / 0.7: 0.625 m/s backwards, each wheel 0.089 m/s faster or slower. ``RECOVERIES["turn"]``
is this project's earlier recovery, faster and steeper, with a turn on the spot after it."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flynn.expert.follower import wheels

# The authors' command that moves the robot at this project's unit wheel speed (1.25 m/s).
AUTHORS_COMMAND_PER_UNIT = 0.7


@dataclass(frozen=True)
class RecoveryConfig:
    """Durations in control steps; speeds in wheel units (1 = 1.25 m/s)."""

    back_steps: int = 45
    back_speed: float = 0.35 / AUTHORS_COMMAND_PER_UNIT
    # Each wheel's offset from -back_speed while backing (the nose turns away from the contact).
    back_turn: float = 0.05 / AUTHORS_COMMAND_PER_UNIT
    turn_steps: int = 0  # turning on the spot after the back-up
    turn_speed: float = 0.6


RECOVERIES: dict[str, RecoveryConfig] = {
    "authors": RecoveryConfig(),
    "turn": RecoveryConfig(back_speed=0.6, back_turn=0.18, turn_steps=12),
}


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
            # Bumped something while backing: stop backing (turn now, or hand back).
            self._step = cfg.turn_steps
        if not self.active:
            return None
        self._step -= 1
        # The yaw rate follows right - left whichever way the robot rolls, so the same sign of
        # turn rotates the nose the same way while reversing and on the spot: away from the
        # contact in both phases.
        if self._step >= cfg.turn_steps:
            return wheels(-cfg.back_speed, cfg.back_turn * self._direction)
        return wheels(0.0, cfg.turn_speed * self._direction)
