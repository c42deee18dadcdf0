"""VFH* with privileged obstacle positions (Ulrich & Borenstein 2000).

A binary polar histogram of the directions blocked by the enlarged obstacles within the
active window, candidate directions from the free valleys, and an A* look-ahead over headings
projected a fixed step ahead: the first heading of the cheapest look-ahead path is the answer.

The histogram is a Python integer, one bit per sector (bit s = sector s free), built from
each near obstacle's blocked arc by index arithmetic; only the sectors within 1e-9 of an
arc's edge are decided by the exact per-sector test the histogram defines
(:meth:`VFHStar.free_sectors`); a near wall blocks a leading run of the sectors facing it,
found by bisection with the same exact test. The valleys are runs of set bits. A plan costs a
few microseconds of Python per look-ahead node instead of dozens of NumPy calls, and gives the
same headings to the bit as the per-sector formulation in a job's portable environment (tested
on recorded situations). Natively on an AVX-512 CPU the two can differ at an arc's edge: the
per-sector test took its half-widths from NumPy's ``arcsin``, whose AVX-512 kernel rounds 1 ulp
away from the C library's ``asin`` used here.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

import numpy as np

from flynn.env import arena

TWO_PI = 2 * math.pi
# How close (in sectors) to an arc's edge a sector centre must lie to be decided by the exact
# angular test rather than by index arithmetic: index rounding errors are about 1e-13.
EDGE_TOLERANCE = 1e-9


@dataclass(frozen=True)
class VFHConfig:
    """Planner constants (distances in m, angles in sectors of 360/sectors degrees)."""

    sectors: int = 180
    window: float = 3.0
    robot_radius: float = arena.ROBOT_RADIUS
    safety_margin: float = 0.1  # the authors' teacher (docs/sources.md#c16)
    obstacle_radius: float = arena.OBSTACLE_RADIUS
    wall_inner: float = arena.WALL_INNER
    wall_window: float = 0.8
    wide_valley: int = 8
    edge_shift: int = 3
    step: float = 0.6
    max_depth: int = 5
    max_expansions: int = 300
    max_candidates: int = 5
    goal_weight: float = 0.6
    turn_weight: float = 0.3
    # Hysteresis: the first step also pays for leaving the previous plan's heading, so the
    # robot does not dither between two equally good gaps.
    previous_weight: float = 0.5

    @property
    def enlarged_radius(self) -> float:
        return self.obstacle_radius + self.robot_radius + self.safety_margin

    @property
    def wall_limit(self) -> float:
        return self.wall_inner - self.robot_radius - self.safety_margin


def _inside(angle: float, phi: float, half: float) -> bool:
    """The histogram's exact test: ``angle`` within ``half`` of ``phi`` (wrap-around)."""
    return abs(((angle - phi) + math.pi) % TWO_PI - math.pi) <= half


def _lowest_bit(mask: int) -> int:
    """Index of the lowest set bit of ``mask`` (> 0)."""
    return (mask & -mask).bit_length() - 1


class VFHStar:
    """Plans a heading from a position to a goal among disc obstacles inside the walls."""

    def __init__(self, cfg: VFHConfig | None = None) -> None:
        self.cfg = cfg or VFHConfig()
        resolution = 2 * math.pi / self.cfg.sectors
        self.resolution = resolution
        self.angles = -math.pi + resolution * (np.arange(self.cfg.sectors) + 0.5)
        self._cos, self._sin = np.cos(self.angles), np.sin(self.angles)
        self._angle_list = self.angles.tolist()
        self._all = (1 << self.cfg.sectors) - 1
        # The walls at +x, -x, +y and -y: the rays' components towards each.
        self._walls = [
            self._facing(sign * along) for along in (self._cos, self._sin) for sign in (1.0, -1.0)
        ]

    def _facing(self, components: np.ndarray) -> tuple[list[float], list[int]]:
        """The sectors facing a wall, from the most head-on: their rays' ``components``
        (sectors,) towards it where > 1e-9, descending, and the bits of each leading run of
        them (entry k: the first k sectors). Negating is exact, so a component is the very
        value the per-sector test divides by."""
        values = components.tolist()
        facing = sorted(
            (s for s in range(self.cfg.sectors) if values[s] > 1e-9), key=lambda s: -values[s]
        )
        masks = [0]
        for s in facing:
            masks.append(masks[-1] | 1 << s)
        return [values[s] for s in facing], masks

    def sector(self, angle: float) -> int:
        """Index of the sector holding ``angle``."""
        return int(((angle + math.pi) % (2 * math.pi)) // self.resolution) % self.cfg.sectors

    # -- the histogram -------------------------------------------------------------------------
    def free_sectors(self, position: np.ndarray, obstacles: np.ndarray) -> np.ndarray:
        """(sectors,) bool: directions with no enlarged obstacle and no near wall ahead.

        Sector s is blocked by an obstacle at distance d and bearing phi when
        |wrap(angle_s - phi)| <= asin(enlarged / d) (pi / 2 inside the enlarged disc), for
        obstacles with d - enlarged < window; and by a wall when the ray along angle_s meets
        the wall limit within ``wall_window``."""
        obstacles = np.asarray(obstacles, dtype=np.float64).reshape(-1, 2)
        x, y = float(position[0]), float(position[1])
        mask = self._free_mask(x, y, obstacles[:, 0], obstacles[:, 1])
        bits = np.frombuffer(mask.to_bytes((self.cfg.sectors + 7) // 8, "little"), np.uint8)
        return np.unpackbits(bits, bitorder="little")[: self.cfg.sectors].astype(bool)

    def _free_mask(self, x: float, y: float, obstacle_x: np.ndarray, obstacle_y: np.ndarray) -> int:
        """The free sectors at (x, y) as bits of an integer (bit s set = sector s free)."""
        return self._all & ~(
            self._obstacle_mask(x, y, obstacle_x, obstacle_y) | self._wall_mask(x, y)
        )

    def _obstacle_mask(
        self, x: float, y: float, obstacle_x: np.ndarray, obstacle_y: np.ndarray
    ) -> int:
        """Bits of the sectors blocked by the enlarged obstacles (K,) within the window."""
        cfg = self.cfg
        if not len(obstacle_x):
            return 0
        rel_x, rel_y = obstacle_x - x, obstacle_y - y
        distances = np.hypot(rel_x, rel_y).tolist()
        bearings = np.arctan2(rel_y, rel_x).tolist()
        radius, window, per_radian = cfg.enlarged_radius, cfg.window, 1.0 / self.resolution
        sectors, angles = cfg.sectors, self._angle_list
        blocked = 0
        for distance, phi in zip(distances, bearings, strict=True):
            if not distance - radius < window:
                continue
            half = (
                math.asin(min(1.0, radius / max(distance, 1e-9)))
                if distance > radius
                else math.pi / 2
            )
            # The arc [phi - half, phi + half] in fractional sector indices (sector s's centre
            # is at index s); only an estimate, so the sectors within EDGE_TOLERANCE of its
            # edges are decided by the exact test of free_sectors.
            centre = (phi + math.pi) * per_radian - 0.5
            width = half * per_radian
            low = math.ceil(centre - width - EDGE_TOLERANCE)
            high = math.floor(centre + width + EDGE_TOLERANCE)
            if centre - low > width - EDGE_TOLERANCE and not _inside(
                angles[low % sectors], phi, half
            ):
                low += 1
            if high - centre > width - EDGE_TOLERANCE and not _inside(
                angles[high % sectors], phi, half
            ):
                high -= 1
            if high < low:
                continue
            run = ((1 << (high - low + 1)) - 1) << (low % sectors)
            blocked |= run | (run >> sectors)
        return blocked & self._all

    def _wall_mask(self, x: float, y: float) -> int:
        """Bits of the sectors whose ray meets the wall limit within ``wall_window``.

        A ray whose component towards a wall is c > 0 meets it after gap / c; the gap is
        the same for every ray, so the blocked sectors of one wall are the leading run of its
        sectors sorted by c, found by bisection with the exact test (gap / c < window, the
        division the per-sector formulation makes; -limit - x is -(limit + x) exactly)."""
        cfg = self.cfg
        limit, window = cfg.wall_limit, cfg.wall_window
        blocked = 0
        # A wall whose gap is the window or more blocks nothing: c <= 1 never shortens it.
        for gap, (components, masks) in zip(
            (limit - x, limit + x, limit - y, limit + y), self._walls, strict=True
        ):
            if gap >= window:
                continue
            low, high = 0, len(components)
            while low < high:
                middle = (low + high) // 2
                if gap / components[middle] < window:
                    low = middle + 1
                else:
                    high = middle
            blocked |= masks[low]
        return blocked

    # -- candidate directions ------------------------------------------------------------------
    def candidates(self, free: np.ndarray, goal_angle: float) -> list[float]:
        """Candidate headings: valley edges (wide valleys) or centres, plus the goal if free."""
        bits = np.packbits(np.asarray(free, dtype=bool), bitorder="little")
        return self._candidates(int.from_bytes(bits.tobytes(), "little"), goal_angle)

    def _candidates(self, free: int, goal_angle: float) -> list[float]:
        """:meth:`candidates` of a free-sector mask."""
        cfg = self.cfg
        sectors = cfg.sectors
        if free == self._all:
            return [goal_angle]
        if not free:
            return []
        # Rotate so that bit 0 is blocked: runs of free sectors then never wrap around.
        offset = _lowest_bit(self._all & ~free)
        rolled = ((free >> offset) | (free << (sectors - offset))) & self._all
        starts = rolled & ~(rolled << 1)
        ends = rolled & ~(rolled >> 1)  # the last sector of each run
        first_angle, resolution = self._angle_list[0], self.resolution
        wide_valley, edge_shift = cfg.wide_valley, cfg.edge_shift
        chosen: list[float] = []
        while starts:
            # The lowest set bits (x & -x isolates one), cleared as they are taken.
            start_bit, end_bit = starts & -starts, ends & -ends
            starts ^= start_bit
            ends ^= end_bit
            start, end = start_bit.bit_length() - 1, end_bit.bit_length()
            width = end - start
            if width > wide_valley:
                shift = min(width // 2, edge_shift)
                chosen.append(first_angle + ((start + shift + offset) % sectors) * resolution)
                chosen.append(first_angle + ((end - 1 - shift + offset) % sectors) * resolution)
            else:
                middle = start + (width - 1) / 2
                chosen.append(first_angle + ((middle + offset) % sectors) * resolution)
        if free >> self.sector(goal_angle) & 1:
            chosen.append(goal_angle)
        return chosen

    # -- the look-ahead ------------------------------------------------------------------------
    def segment_clear(self, start: np.ndarray, end: np.ndarray, obstacles: np.ndarray) -> bool:
        """True when the straight segment keeps the robot off every enlarged disc and wall."""
        limit = self.cfg.wall_limit
        if np.abs(end).max() > limit:
            return False
        seg = end - start
        length2 = float(seg @ seg)
        if length2 < 1e-12:
            return True
        t = np.clip(((obstacles - start) @ seg) / length2, 0.0, 1.0)
        closest = start + t[:, None] * seg
        return bool((np.hypot(*(obstacles - closest).T) >= self.cfg.enlarged_radius).all())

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
        obstacles = np.asarray(obstacles, dtype=np.float64).reshape(-1, 2)
        to_goal = goal - position
        distance = float(np.hypot(*to_goal))
        goal_angle = math.atan2(to_goal[1], to_goal[0])
        if self.segment_clear(position, goal, obstacles):
            return goal_angle
        depth_limit = max(1, min(cfg.max_depth, int(min(cfg.window, distance) // cfg.step)))
        # No look-ahead node lies farther than depth_limit steps from the start, so obstacles
        # beyond the window from all of them never enter a histogram.
        reach = cfg.window + cfg.enlarged_radius + depth_limit * cfg.step + 1e-6
        near = np.hypot(*(obstacles - position).T) < reach
        obstacle_x, obstacle_y = obstacles[near, 0].copy(), obstacles[near, 1].copy()
        goal_x, goal_y = float(goal[0]), float(goal[1])
        step_length, max_candidates = cfg.step, cfg.max_candidates
        goal_weight, turn_weight = cfg.goal_weight, cfg.turn_weight
        previous_weight = cfg.previous_weight
        counter = 0
        # heap entries: (f, tie, g, depth, x, y, heading, first heading, distance to goal)
        x0, y0 = float(position[0]), float(position[1])
        heap = [(distance, counter, 0.0, 0, x0, y0, float(pose[2]), None, distance)]
        expansions = 0
        best: tuple[float, float | None] = (math.inf, None)
        while heap and expansions < cfg.max_expansions:
            _, _, g, depth, x, y, heading, first, remaining = heapq.heappop(heap)
            if depth == depth_limit or remaining < step_length:
                if first is not None:
                    return first
                continue
            expansions += 1
            local_goal = math.atan2(goal_y - y, goal_x - x)
            options = self._candidates(self._free_mask(x, y, obstacle_x, obstacle_y), local_goal)
            if not options:
                continue
            with_previous = depth == 0 and previous is not None
            penalties = [
                goal_weight * abs((c - local_goal + math.pi) % TWO_PI - math.pi)
                + turn_weight * abs((c - heading + math.pi) % TWO_PI - math.pi)
                + (
                    previous_weight * abs((c - previous + math.pi) % TWO_PI - math.pi)
                    if with_previous
                    else 0.0
                )
                for c in options
            ]
            # NumPy's argsort of so few values is an insertion sort, which keeps ties in order,
            # as Python's sort does.
            if len(penalties) <= 16:
                order = sorted(range(len(penalties)), key=penalties.__getitem__)[:max_candidates]
            else:
                order = np.argsort(penalties)[:max_candidates].tolist()
            step = min(step_length, remaining)
            angles = [options[k] for k in order]
            next_x = [x + step * math.cos(angle) for angle in angles]
            next_y = [y + step * math.sin(angle) for angle in angles]
            to_go = np.hypot(goal_x - np.array(next_x), goal_y - np.array(next_y)).tolist()
            for k, angle, nx, ny, h in zip(order, angles, next_x, next_y, to_go, strict=True):
                cost = g + step + penalties[k]
                counter += 1
                root = angle if first is None else first
                if cost + h < best[0]:
                    best = (cost + h, root)
                heapq.heappush(heap, (cost + h, counter, cost, depth + 1, nx, ny, angle, root, h))
        return best[1]
