"""DAgger's executed command: the teacher-student mix and the held steering noise on it (the
collection jobs' and ``flynn expert-eval --noise``'s; NumPy only, so a CLI importing it pulls in
no torch)."""

from __future__ import annotations

import numpy as np


def steering_noise(
    rng: np.random.Generator, step: int, amplitude: float, hold: int, period: int, current: float
) -> float:
    """Held steering perturbation: a new draw at the start of each period, on for ``hold``
    steps, off for the rest of the period. The paper gives the *average* amplitude (0.5 x max
    wheel speed in iteration 1, docs/sources.md#p13), so draws are uniform in (-2a, 2a): mean
    |noise| = a (the authors' code drew uniform(-a, a), mean a / 2: docs/sources.md#c11)."""
    phase = step % period
    if amplitude <= 0 or phase >= hold:
        return 0.0
    return float(rng.uniform(-2.0 * amplitude, 2.0 * amplitude)) if phase == 0 else current


def add_steering(command: np.ndarray, steering: float) -> np.ndarray:
    """``command`` (left, right) with ``steering`` added to the turn (right - left = 2 x
    steering more), keeping both wheels within [-1, 1] by shifting them together rather than
    clipping one, so the perturbation keeps its size; only a difference beyond 2 is cut."""
    left, right = float(command[0]) - steering, float(command[1]) + steering
    shift = max(0.0, max(left, right) - 1.0) - max(0.0, -1.0 - min(left, right))
    return np.clip(np.array([left - shift, right - shift]), -1.0, 1.0)


def executed_command(
    teacher: np.ndarray, student: np.ndarray | None, beta: float, noise: float
) -> np.ndarray:
    """The wheel command (2,) executed while the teacher is not recovering from a contact.

    The mix beta x teacher + (1 - beta) x student (the teacher alone when there is no student,
    as at beta = 1) is limited to [-1, 1] before the steering noise is added
    (:func:`add_steering`), so the noise keeps its size whatever the mix; the result lies in
    [-1, 1]. teacher, student: (2,) commands (left, right); noise: the held steering value."""
    mixed = teacher if student is None else beta * teacher + (1 - beta) * student
    if noise:
        mixed = add_steering(np.clip(mixed, -1.0, 1.0), noise)
    return np.clip(mixed, -1.0, 1.0)
