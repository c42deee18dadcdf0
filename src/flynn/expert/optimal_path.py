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
from collections.abc import Iterable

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


def _arc_clear(centre, radius, start, sweep, others, limit) -> bool:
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


def _arc_entry(centre, radius, start, sweep, goal, region) -> float | None:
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
    radius = obstacle_radius + inflate
    if np.hypot(*(start - goal)) <= goal_radius:
        return 0.0

    points: list[np.ndarray] = [start]
    on_disc: list[tuple[int, float]] = [(-1, 0.0)]
    edges: list[tuple[int, int, float]] = []
    segments: list[tuple[int, int]] = []

    def add_point(disc: int, angle: float) -> int | None:
        point = centres[disc] + radius * _unit(angle)
        if not _inside_box(point, wall_limit):
            return None
        points.append(point)
        on_disc.append((disc, angle % TWO_PI))
        return len(points) - 1

    def others(*exclude: int) -> np.ndarray:
        keep = np.ones(len(centres), dtype=bool)
        keep[list(exclude)] = False
        return centres[keep]

    for disc, centre in enumerate(centres):
        for angle in _point_tangents(start, centre, radius):
            node = add_point(disc, angle)
            if node is not None and _segment_clear(start, points[node], centres, radius):
                edges.append((0, node, float(np.hypot(*(points[node] - start)))))
                segments.append((0, node))
        for angle in _point_tangents(goal, centre, radius):
            add_point(disc, angle)  # reached from elsewhere; the approach to goal is below
    for i in range(len(centres)):
        for j in range(i + 1, len(centres)):
            for a_i, a_j in _bitangents(centres[i], centres[j], radius):
                p, q = add_point(i, a_i), add_point(j, a_j)
                if p is None or q is None:
                    continue
                if _segment_clear(points[p], points[q], centres, radius):
                    length = float(np.hypot(*(points[q] - points[p])))
                    edges += [(p, q, length), (q, p, length)]
                    segments += [(p, q), (q, p)]
    arcs: list[tuple[int, int, int, float, float]] = []
    for disc in range(len(centres)):
        members = [k for k, (d, _) in enumerate(on_disc) if d == disc]
        if len(members) < 2:
            continue
        members.sort(key=lambda k: on_disc[k][1])
        for a, b in zip(members, members[1:] + members[:1], strict=True):
            sweep = (on_disc[b][1] - on_disc[a][1]) % TWO_PI
            if sweep < EPS:
                edges += [(a, b, 0.0), (b, a, 0.0)]
                continue
            if _arc_clear(centres[disc], radius, on_disc[a][1], sweep, others(disc), wall_limit):
                length = radius * sweep
                edges += [(a, b, length), (b, a, length)]
                arcs += [(a, b, disc, on_disc[a][1], sweep), (b, a, disc, on_disc[b][1], -sweep)]

    n = len(points)
    rows, cols, weights = zip(*edges, strict=True) if edges else ((), (), ())
    # csgraph drops explicit zeros, so zero-length hops get a tiny positive weight.
    graph = sp.csr_matrix((np.maximum(weights, 1e-12), (rows, cols)), shape=(n, n))
    distance = dijkstra(graph, directed=True, indices=0)

    best = math.inf
    for node in range(n):
        if not np.isfinite(distance[node]):
            continue
        point = points[node]
        gap = float(np.hypot(*(point - goal)))
        if gap <= goal_radius:
            best = min(best, distance[node])
            continue
        stop = goal + goal_radius * (point - goal) / gap
        if _segment_clear(point, stop, centres, radius) and _inside_box(stop, wall_limit):
            best = min(best, distance[node] + gap - goal_radius)
    for a, b in segments:
        if np.isfinite(distance[a]):
            entry = _segment_entry(points[a], points[b], goal, goal_radius)
            if entry is not None:
                best = min(best, distance[a] + entry)
    for a, _, disc, angle, sweep in arcs:
        if np.isfinite(distance[a]):
            entry = _arc_entry(centres[disc], radius, angle, sweep, goal, goal_radius)
            if entry is not None:
                best = min(best, distance[a] + entry)
    return float(best)
