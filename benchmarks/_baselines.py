"""The formulations that the hot paths replaced, kept as the benchmarks' baselines and the
tests' oracles: each computes what its replacement must reproduce, the slow way.
"""

from __future__ import annotations

import heapq
import math

import numpy as np

from flynn.env.sensors import wrap_angle
from flynn.expert.vfh_star import VFHStar


class PerSectorVFHStar(VFHStar):
    """VFH* as first written: the histogram by one angular test per sector and obstacle in
    NumPy arrays, the valleys by rolling and differencing it, the look-ahead on NumPy points
    (``flynn.expert.vfh_star`` plans the same headings with integer bit masks). The sector
    lookup and the straight-line check are unchanged and inherited."""

    def free_sectors(self, position: np.ndarray, obstacles: np.ndarray) -> np.ndarray:
        """(sectors,) bool: directions with no enlarged obstacle and no near wall ahead."""
        cfg = self.cfg
        rel = obstacles - position
        distance = np.hypot(rel[:, 0], rel[:, 1])
        near = distance - cfg.enlarged_radius < cfg.window
        blocked = np.zeros(cfg.sectors, dtype=bool)
        if near.any():
            d = distance[near]
            phi = np.arctan2(rel[near, 1], rel[near, 0])
            half = np.where(
                d > cfg.enlarged_radius,
                np.arcsin(np.minimum(1.0, cfg.enlarged_radius / np.maximum(d, 1e-9))),
                math.pi / 2,
            )
            blocked = (
                np.abs(wrap_angle(self.angles[:, None] - phi[None, :])) <= half[None, :]
            ).any(axis=1)
        limit = cfg.wall_limit
        with np.errstate(divide="ignore", invalid="ignore"):
            tx = np.where(
                self._cos > 1e-9,
                (limit - position[0]) / self._cos,
                np.where(self._cos < -1e-9, (-limit - position[0]) / self._cos, np.inf),
            )
            ty = np.where(
                self._sin > 1e-9,
                (limit - position[1]) / self._sin,
                np.where(self._sin < -1e-9, (-limit - position[1]) / self._sin, np.inf),
            )
        blocked |= np.minimum(tx, ty) < cfg.wall_window
        return ~blocked

    def candidates(self, free: np.ndarray, goal_angle: float) -> list[float]:
        """Candidate headings: valley edges (wide valleys) or centres, plus the goal if free."""
        cfg = self.cfg
        if free.all():
            return [goal_angle]
        if not free.any():
            return []
        # Rotate so that index 0 is blocked: runs of free sectors then never wrap around.
        offset = int(np.flatnonzero(~free)[0])
        rolled = np.roll(free, -offset)
        edges = np.diff(np.concatenate([[0], rolled.astype(np.int8), [0]]))
        starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
        chosen: list[float] = []
        for start, end in zip(starts, ends, strict=True):
            width = end - start
            if width > cfg.wide_valley:
                shift = min(width // 2, cfg.edge_shift)
                picks = [start + shift, end - 1 - shift]
            else:
                picks = [start + (width - 1) / 2]
            chosen.extend(
                float(self.angles[0] + ((p + offset) % cfg.sectors) * self.resolution)
                for p in picks
            )
        if free[self.sector(goal_angle)]:
            chosen.append(goal_angle)
        return chosen

    def plan(
        self,
        pose: np.ndarray,
        goal: np.ndarray,
        obstacles: np.ndarray,
        previous: float | None = None,
    ) -> float | None:
        """Heading (rad, world frame) to steer now; None when every direction is blocked.

        ``previous`` is the heading planned at the last step (None at an episode's start).
        """
        cfg = self.cfg
        position = np.asarray(pose[:2], dtype=np.float64)
        goal = np.asarray(goal, dtype=np.float64)
        to_goal = goal - position
        distance = float(np.hypot(*to_goal))
        goal_angle = math.atan2(to_goal[1], to_goal[0])
        if self.segment_clear(position, goal, obstacles):
            return goal_angle
        depth_limit = max(1, min(cfg.max_depth, int(min(cfg.window, distance) // cfg.step)))
        counter = 0
        # heap entries: (f, tie, g, depth, x, y, heading, first heading)
        heap = [(distance, counter, 0.0, 0, position[0], position[1], float(pose[2]), None)]
        expansions = 0
        best: tuple[float, float | None] = (math.inf, None)
        while heap and expansions < cfg.max_expansions:
            _, _, g, depth, x, y, heading, first = heapq.heappop(heap)
            here = np.array([x, y])
            remaining = float(np.hypot(*(goal - here)))
            if depth == depth_limit or remaining < cfg.step:
                if first is not None:
                    return first
                continue
            expansions += 1
            local_goal = math.atan2(goal[1] - y, goal[0] - x)
            options = self.candidates(self.free_sectors(here, obstacles), local_goal)
            if not options:
                continue
            penalties = [
                cfg.goal_weight * abs(wrap_angle(c - local_goal))
                + cfg.turn_weight * abs(wrap_angle(c - heading))
                + (
                    cfg.previous_weight * abs(wrap_angle(c - previous))
                    if depth == 0 and previous is not None
                    else 0.0
                )
                for c in options
            ]
            order = np.argsort(penalties)[: cfg.max_candidates]
            for k in order:
                angle = options[k]
                step = min(cfg.step, remaining)
                nxt = here + step * np.array([math.cos(angle), math.sin(angle)])
                cost = g + step + penalties[k]
                h = float(np.hypot(*(goal - nxt)))
                counter += 1
                root = angle if first is None else first
                if cost + h < best[0]:
                    best = (cost + h, root)
                heapq.heappush(
                    heap, (cost + h, counter, cost, depth + 1, nxt[0], nxt[1], angle, root)
                )
        return best[1]


def luma_by_product(rgb: np.ndarray) -> np.ndarray:
    """(..., H, W, 3) uint8 RGB -> (..., H, W) uint8 luma as first written: the channels
    converted to float32 and multiplied with the weights as one product, then clipped."""
    from flynn.env.sensors import GRAY_WEIGHTS

    return np.clip(rgb.astype(np.float32) @ GRAY_WEIGHTS + 0.5, 0, 255).astype(np.uint8)
