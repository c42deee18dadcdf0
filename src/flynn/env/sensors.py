"""The robot's senses: grayscale eyes, wind (bearing to the goal) and left/right touch."""

from __future__ import annotations

import math

import numpy as np

# ITU-R 601 luma, as the authors' grayscale conversion.
GRAY_WEIGHTS = np.array([0.2989, 0.5870, 0.1140], dtype=np.float32)
TOUCH_OVERLAP_RAD = math.radians(10.0)


def to_gray(rgb: np.ndarray) -> np.ndarray:
    """(..., H, W, 3) uint8 RGB -> (..., H, W) uint8 luma."""
    return np.clip(rgb.astype(np.float32) @ GRAY_WEIGHTS + 0.5, 0, 255).astype(np.uint8)


def wrap_angle(angle: np.ndarray | float) -> np.ndarray | float:
    """Angle(s) wrapped to [-pi, pi)."""
    return (np.asarray(angle) + math.pi) % (2 * math.pi) - math.pi


def wind(pose: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """(cos, sin) of the goal's bearing relative to the heading: float32 (2,). No distance."""
    bearing = math.atan2(goal[1] - pose[1], goal[0] - pose[0]) - pose[2]
    return np.array([math.cos(bearing), math.sin(bearing)], dtype=np.float32)


def touch_flags(bearings: np.ndarray) -> np.ndarray:
    """Left/right contact flags (float32 (2,)) from contact bearings (rad, + = left of heading).

    A contact within 10 degrees of straight ahead sets both flags.
    """
    bearings = np.asarray(bearings, dtype=np.float64)
    if bearings.size == 0:
        return np.zeros(2, dtype=np.float32)
    left = bool((bearings > -TOUCH_OVERLAP_RAD).any())
    right = bool((bearings < TOUCH_OVERLAP_RAD).any())
    return np.array([left, right], dtype=np.float32)
