"""Behaviour categories of an episode, cut into training chunks: the paper's five categories
(docs/sources.md#p14), cut as the authors' trainer cuts them (docs/sources.md#c6).

* start: the first chunk of the episode;
* collision: chunks covering 100 steps before to 130 after each collision point (points closer
  than 1 m to the previous one are merged);
* pre_collision: the chunk ending just before each collision point;
* straight / turn: outside the collision regions, each step is "straight" when the heading of
  the next 5 displacement steps changes by less than 1 degree, else "turn"; straight segments
  are cut with the chunk stride, turn chunks start 80 steps before the turn begins.

All chunk starts other than the start chunk are clamped to after the start region.
"""

from __future__ import annotations

import math

import numpy as np

LOOKAHEAD = 5
STRAIGHT_DEG = 1.0
COLLISION_BEFORE, COLLISION_AFTER = 100, 130
COLLISION_MERGE_M = 1.0
TURN_LEAD = 80


def collision_points(xy: np.ndarray, touch: np.ndarray) -> list[int]:
    """Steps with a contact, keeping a new one only > 1 m from the last kept point."""
    points: list[int] = []
    for step in np.flatnonzero(touch):
        if not points or np.hypot(*(xy[step] - xy[points[-1]])) > COLLISION_MERGE_M:
            points.append(int(step))
    return points


def straight_mask(xy: np.ndarray) -> np.ndarray:
    """(T,) bool: heading change over the next LOOKAHEAD displacements below 1 degree."""
    steps = len(xy)
    delta = np.diff(xy, axis=0)
    heading = np.arctan2(delta[:, 1], delta[:, 0])
    moving = np.hypot(delta[:, 0], delta[:, 1]) > 1e-4
    change = np.abs((np.diff(heading) + math.pi) % (2 * math.pi) - math.pi)
    change[~(moving[1:] & moving[:-1])] = math.pi  # standing still is not "straight"
    straight = np.zeros(steps, dtype=bool)
    limit = math.radians(STRAIGHT_DEG)
    for t in range(steps):
        window = change[t : t + LOOKAHEAD]
        straight[t] = window.size == LOOKAHEAD and bool((window < limit).all())
    return straight


def _cuts(first: int, end: int, chunk: int, stride: int, ceil: bool) -> list[int]:
    length = end - first
    if length < chunk:
        return []
    count = (math.ceil if ceil else math.floor)((length - chunk) / stride) + 1
    return [first + k * stride for k in range(int(count))]


def segment_chunks(
    xy: np.ndarray, touch: np.ndarray, chunk: int, stride: int
) -> dict[str, list[int]]:
    """Chunk start steps per category for one episode of T steps (xy (T, 2), touch (T,))."""
    steps = len(xy)
    fits = lambda start: start >= 0 and start + chunk <= steps  # noqa: E731
    protect = chunk
    clamp = lambda start: max(start, protect)  # noqa: E731
    chunks: dict[str, list[int]] = {
        "start": [0] if fits(0) else [],
        "pre_collision": [],
        "collision": [],
        "straight": [],
        "turn": [],
    }
    excluded = np.zeros(steps, dtype=bool)
    for point in collision_points(xy, touch):
        lo, hi = point - COLLISION_BEFORE, point + COLLISION_AFTER
        excluded[max(lo, 0) : min(hi, steps)] = True
        chunks["collision"] += [
            clamp(s) for s in _cuts(lo, min(hi, steps), chunk, stride, ceil=True)
        ]
        chunks["pre_collision"].append(clamp(point - chunk))
    label = np.where(straight_mask(xy), 1, 2)
    label[excluded] = 0
    keypoints = [t for t in range(steps) if label[t] and (t == 0 or label[t] != label[t - 1])]
    for key in keypoints:
        end = key + 1
        while end < steps and label[end] == label[key]:
            end += 1
        if label[key] == 1:
            chunks["straight"] += [clamp(s) for s in _cuts(key, end, chunk, stride, ceil=False)]
        else:
            starts = _cuts(key - TURN_LEAD, end, chunk, stride, ceil=True) or [key - TURN_LEAD]
            chunks["turn"] += [clamp(s) for s in starts]
    return {name: sorted({s for s in starts if fits(s)}) for name, starts in chunks.items()}
