"""Exact shortest path for SPL: from the start to the goal region among discs, inside walls.

The robot centre must stay ``inflate`` (its radius) away from every obstacle and wall, so the
free space is a box minus discs of radius R = obstacle radius + inflate. Shortest paths there
are straight tangent segments joined by arcs on the disc boundaries, so the visibility graph
over tangent points (start and goal to every disc, every pair of discs) with arc edges along
each disc is exact. Its last piece heads straight for the goal centre and stops at the goal
region (radius 0.8) -- or enters the region along an arc or segment, which is also handled.
No grid is involved; the only error is floating point. The authors' A* (0.1 m grid, an
inadmissible heuristic) gives an approximate length instead.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra

from flynn.env import arena

EPS = 1e-9
TWO_PI = 2 * math.pi


def _unit(angle: float) -> np.ndarray:
    return np.array([math.cos(angle), math.sin(angle)])


def _segment_clear(a: np.ndarray, b: np.ndarray, centres: np.ndarray, radius: float) -> bool:
    """No point of segment a-b lies inside a disc. Touching is allowed, so a segment may start
    or end on a disc it is tangent to, but not cut into it."""
    seg = b - a
    length2 = float(seg @ seg)
    if centres.size == 0:
        return True
    if length2 < EPS:
        return bool((np.hypot(*(centres - a).T) >= radius - 1e-7).all())
    t = np.clip(((centres - a) @ seg) / length2, 0.0, 1.0)
    closest = a + t[:, None] * seg
    return bool((np.hypot(*(centres - closest).T) >= radius - 1e-7).all())


def _inside_box(point: np.ndarray, limit: float) -> bool:
    return bool(np.abs(point).max() <= limit + 1e-9)


def _point_tangents(point: np.ndarray, centre: np.ndarray, radius: float) -> list[float]:
    """Angles (on the disc) of the two tangent points seen from ``point``."""
    offset = point - centre
    distance = float(np.hypot(*offset))
    if distance <= radius + EPS:
        return []
    phi = math.atan2(offset[1], offset[0])
    alpha = math.acos(radius / distance)
    return [phi + alpha, phi - alpha]


def _bitangents(c1: np.ndarray, c2: np.ndarray, radius: float) -> list[tuple[float, float]]:
    """Angle pairs (on disc 1, on disc 2) of the common tangents of two equal discs."""
    offset = c2 - c1
    distance = float(np.hypot(*offset))
    phi = math.atan2(offset[1], offset[0])
    pairs = [(phi + math.pi / 2, phi + math.pi / 2), (phi - math.pi / 2, phi - math.pi / 2)]
    if distance > 2 * radius + EPS:
        alpha = math.acos(2 * radius / distance)
        pairs += [(phi + alpha, phi + alpha + math.pi), (phi - alpha, phi - alpha + math.pi)]
    return pairs


def _arc_clear(
    centre: np.ndarray,
    radius: float,
    start: float,
    sweep: float,
    others: np.ndarray,
    limit: float,
) -> bool:
    """An arc (start angle, signed sweep) stays inside the box and off the other discs."""
    samples = max(4, int(abs(sweep) / 0.05))
    angles = start + np.linspace(0.0, sweep, samples + 1)
    points = centre + radius * np.stack([np.cos(angles), np.sin(angles)], axis=1)
    if np.abs(points).max() > limit + 1e-9:
        return False
    if others.size == 0:
        return True
    gaps = np.hypot(
        points[:, None, 0] - others[None, :, 0], points[:, None, 1] - others[None, :, 1]
    )
    return bool((gaps >= radius - 1e-7).all())


def _segment_entry(a: np.ndarray, b: np.ndarray, goal: np.ndarray, region: float) -> float | None:
    """Distance along segment a -> b at which it first enters the goal disc (None if never)."""
    seg = b - a
    length = float(np.hypot(*seg))
    if length < EPS:
        return None
    direction = seg / length
    rel = a - goal
    half_b = float(rel @ direction)
    c = float(rel @ rel) - region * region
    if c <= 0:
        return 0.0
    disc = half_b * half_b - c
    if disc < 0:
        return None
    t = -half_b - math.sqrt(disc)
    return t if 0.0 <= t <= length else None


def _arc_entry(
    centre: np.ndarray,
    radius: float,
    start: float,
    sweep: float,
    goal: np.ndarray,
    region: float,
) -> float | None:
    """Arc length from ``start`` (signed ``sweep``) to the first point inside the goal disc."""
    offset = goal - centre
    d = float(np.hypot(*offset))
    if d > radius + region or d + region < radius or d < EPS:
        return None
    if d + radius <= region:  # whole circle inside the region
        return 0.0
    cos_gamma = (radius * radius + d * d - region * region) / (2 * radius * d)
    gamma = math.acos(max(-1.0, min(1.0, cos_gamma)))
    towards = math.atan2(offset[1], offset[0])
    sign = 1.0 if sweep >= 0 else -1.0
    # Angular position along the sweep direction, measured from the arc's start.
    rel = sign * ((towards - start) * sign % TWO_PI)  # in [0, 2pi) along the sweep
    lo, hi = abs(rel) - gamma, abs(rel) + gamma
    if lo <= 0 <= hi or lo - TWO_PI <= 0 <= hi - TWO_PI:
        return 0.0
    first = lo if lo > 0 else lo + TWO_PI
    return radius * first if first <= abs(sweep) + 1e-12 else None


@dataclass(eq=False)  # array fields: identity is the only meaningful equality
class VisibilityGraph:
    """Tangent points on the inflated discs (node 0: the start) and the clear moves between
    them. Besides the weighted ``edges``, the tangent ``segments`` (a, b) and the ``arcs``
    (a, b, disc, start angle, signed sweep) are kept, since the goal region may cut into one.

    Build it with :meth:`build`; :meth:`distances` gives every node's distance from the start.
    """

    centres: np.ndarray
    radius: float
    wall_limit: float
    points: list[np.ndarray]
    on_disc: list[tuple[int, float]]  # (disc, angle in [0, 2 pi)); (-1, 0.0) for the start
    edges: list[tuple[int, int, float]] = field(default_factory=list)
    segments: list[tuple[int, int]] = field(default_factory=list)
    arcs: list[tuple[int, int, int, float, float]] = field(default_factory=list)

    @classmethod
    def build(
        cls,
        start: np.ndarray,
        goal: np.ndarray,
        centres: np.ndarray,
        radius: float,
        wall_limit: float,
    ) -> VisibilityGraph:
        """The graph from ``start`` over discs of ``radius`` around ``centres`` in the box
        |x|, |y| <= ``wall_limit``, with the tangent points seen from ``goal`` among its nodes.
        """
        graph = cls(centres, radius, wall_limit, [start], [(-1, 0.0)])
        graph._add_point_tangents(start, goal)
        graph._add_bitangents()
        graph._add_arcs()
        return graph

    def _add_point(self, disc: int, angle: float) -> int | None:
        """A node on ``disc`` at ``angle``, unless it lies beyond the walls."""
        point = self.centres[disc] + self.radius * _unit(angle)
        if not _inside_box(point, self.wall_limit):
            return None
        self.points.append(point)
        self.on_disc.append((disc, angle % TWO_PI))
        return len(self.points) - 1

    def _add_segment(self, a: int, b: int, both_ways: bool) -> None:
        length = float(np.hypot(*(self.points[b] - self.points[a])))
        self.edges.append((a, b, length))
        self.segments.append((a, b))
        if both_ways:
            self.edges.append((b, a, length))
            self.segments.append((b, a))

    def _add_point_tangents(self, start: np.ndarray, goal: np.ndarray) -> None:
        """Segments from the start to its tangent points; the goal's tangent points are nodes
        reached from elsewhere (the approach to the goal is the query's part)."""
        for disc, centre in enumerate(self.centres):
            for angle in _point_tangents(start, centre, self.radius):
                node = self._add_point(disc, angle)
                if node is not None and _segment_clear(
                    start, self.points[node], self.centres, self.radius
                ):
                    self._add_segment(0, node, both_ways=False)
            for angle in _point_tangents(goal, centre, self.radius):
                self._add_point(disc, angle)

    def _add_bitangents(self) -> None:
        """Clear common tangents of every pair of discs, both ways."""
        for i in range(len(self.centres)):
            for j in range(i + 1, len(self.centres)):
                for a_i, a_j in _bitangents(self.centres[i], self.centres[j], self.radius):
                    p, q = self._add_point(i, a_i), self._add_point(j, a_j)
                    if p is None or q is None:
                        continue
                    if _segment_clear(self.points[p], self.points[q], self.centres, self.radius):
                        self._add_segment(p, q, both_ways=True)

    def _add_arcs(self) -> None:
        """Clear arcs between angularly adjacent nodes on each disc, both ways."""
        for disc in range(len(self.centres)):
            members = [k for k, (d, _) in enumerate(self.on_disc) if d == disc]
            if len(members) < 2:
                continue
            members.sort(key=lambda k: self.on_disc[k][1])
            others = self.centres[np.arange(len(self.centres)) != disc]
            for a, b in zip(members, members[1:] + members[:1], strict=True):
                self._add_arc(disc, a, b, others)

    def _add_arc(self, disc: int, a: int, b: int, others: np.ndarray) -> None:
        start, end = self.on_disc[a][1], self.on_disc[b][1]
        sweep = (end - start) % TWO_PI
        if sweep < EPS:
            self.edges += [(a, b, 0.0), (b, a, 0.0)]
            return
        if _arc_clear(self.centres[disc], self.radius, start, sweep, others, self.wall_limit):
            length = self.radius * sweep
            self.edges += [(a, b, length), (b, a, length)]
            self.arcs += [(a, b, disc, start, sweep), (b, a, disc, end, -sweep)]

    def distances(self) -> np.ndarray:
        """Shortest distance (m) from the start (node 0) to every node; inf where unreachable."""
        n = len(self.points)
        rows, cols, weights = zip(*self.edges, strict=True) if self.edges else ((), (), ())
        # csgraph drops explicit zeros, so zero-length hops get a tiny positive weight.
        matrix = sp.csr_matrix((np.maximum(weights, 1e-12), (rows, cols)), shape=(n, n))
        return dijkstra(matrix, directed=True, indices=0)


def _straight_finishes(
    graph: VisibilityGraph, distance: np.ndarray, goal: np.ndarray, goal_radius: float
) -> Iterator[float]:
    """Per reached node: its distance if inside the goal region, else plus the clear straight
    run towards the goal centre up to the region's edge."""
    for node, point in enumerate(graph.points):
        if not np.isfinite(distance[node]):
            continue
        gap = float(np.hypot(*(point - goal)))
        if gap <= goal_radius:
            yield distance[node]
            continue
        stop = goal + goal_radius * (point - goal) / gap
        if _segment_clear(point, stop, graph.centres, graph.radius) and _inside_box(
            stop, graph.wall_limit
        ):
            yield distance[node] + gap - goal_radius


def _entries_on_the_way(
    graph: VisibilityGraph, distance: np.ndarray, goal: np.ndarray, goal_radius: float
) -> Iterator[float]:
    """Lengths to where a tangent segment or an arc leaving a reached node enters the region."""
    for a, b in graph.segments:
        if np.isfinite(distance[a]):
            entry = _segment_entry(graph.points[a], graph.points[b], goal, goal_radius)
            if entry is not None:
                yield distance[a] + entry
    for a, _, disc, angle, sweep in graph.arcs:
        if np.isfinite(distance[a]):
            entry = _arc_entry(graph.centres[disc], graph.radius, angle, sweep, goal, goal_radius)
            if entry is not None:
                yield distance[a] + entry


def shortest_path_length(
    start: Iterable[float],
    goal: Iterable[float],
    obstacles: np.ndarray,
    *,
    obstacle_radius: float = arena.OBSTACLE_RADIUS,
    inflate: float = arena.ROBOT_RADIUS,
    wall_limit: float = arena.WALL_INNER - arena.ROBOT_RADIUS,
    goal_radius: float = arena.GOAL_RADIUS,
) -> float:
    """Length (m) of the shortest collision-free path of the robot centre from ``start`` into
    the disc of ``goal_radius`` around ``goal``; inf when none exists."""
    start = np.asarray(list(start)[:2], dtype=np.float64)
    goal = np.asarray(list(goal)[:2], dtype=np.float64)
    centres = np.asarray(obstacles, dtype=np.float64).reshape(-1, 2)
    if np.hypot(*(start - goal)) <= goal_radius:
        return 0.0
    graph = VisibilityGraph.build(start, goal, centres, obstacle_radius + inflate, wall_limit)
    distance = graph.distances()
    best = math.inf
    for length in _straight_finishes(graph, distance, goal, goal_radius):
        best = min(best, length)
    for length in _entries_on_the_way(graph, distance, goal, goal_radius):
        best = min(best, length)
    return float(best)
