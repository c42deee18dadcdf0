"""The robot's senses: grayscale eyes, wind (bearing to the goal) and left/right touch."""

from __future__ import annotations

import math

import numpy as np

# ITU-R 601 luma, as the authors' grayscale conversion.
GRAY_WEIGHTS = np.array([0.2989, 0.5870, 0.1140], dtype=np.float32)
TOUCH_OVERLAP_RAD = math.radians(10.0)


def to_gray(rgb: np.ndarray) -> np.ndarray:
    """(..., H, W, 3) uint8 RGB -> (..., H, W) uint8 luma."""
    return luma(rgb[..., 0], rgb[..., 1], rgb[..., 2])


def bgra_to_gray(bgra: np.ndarray) -> np.ndarray:
    """(..., H, W, 4) uint8 BGRA (the renderbuffer's layout) -> (..., H, W) uint8 luma."""
    return luma(bgra[..., 2], bgra[..., 1], bgra[..., 0])


def luma(red: np.ndarray, green: np.ndarray, blue: np.ndarray) -> np.ndarray:
    """uint8 luma of uint8 channels: w_r R + w_g G + w_b B in float32, summed left to right,
    plus 0.5, truncated. Equal, for all 2^24 colours, to the float32 product with
    ``GRAY_WEIGHTS`` (tested), without converting and copying the three channels first. The
    weights sum to 0.9999, so the result lies in [0.5, 255.5) and needs no clipping."""
    gray = np.multiply(red, GRAY_WEIGHTS[0], dtype=np.float32)
    gray += np.multiply(green, GRAY_WEIGHTS[1], dtype=np.float32)
    gray += np.multiply(blue, GRAY_WEIGHTS[2], dtype=np.float32)
    gray += np.float32(0.5)
    return gray.astype(np.uint8)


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
