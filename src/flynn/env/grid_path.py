"""The authors' L* for SPL: an A* path on an occupancy grid, shortcut by line of sight
(docs/sources.md#c17), so that SPL can be computed the way the paper's numbers were.

The grid has 0.1 m cells over the 14 x 14 m arena; a cell is occupied when its centre lies within
0.5 m of an obstacle centre (radius 0.4 m inflated by 0.1 m) or within 0.1 m of the arena's
border. A* moves between the 8 neighbours of a cell at a cost of the step's length in metres
plus 0.8 exp(-clearance / 0.1 m), the clearance being the entered cell's distance to the nearest
occupied cell; its heuristic is the straight-line distance counted in cells (ten times the
metres), so it is inadmissible and the path it returns need not be the shortest, as in the
authors' code. The path is shortcut greedily (from each kept point, the farthest later point in
a straight line of free cells), its length taken between cell centres, and the 0.8 m goal radius
subtracted. Where A* finds no path within its 20,000 expansions, or the start or goal has no
free cell within 12 cells, the straight-line distance stands in.

:func:`flynn.env.optimal_path.shortest_path_length` is the exact length this project's SPL uses.
"""

from __future__ import annotations

import heapq
import math

import numpy as np
from scipy import ndimage

from flynn.env import arena

CELL = 0.1  # m
INFLATE = 0.1  # m, around the obstacles and along the border
CLEARANCE_WEIGHT = 0.8
CLEARANCE_SCALE = 0.1  # m
MAX_EXPANSIONS = 20_000
SNAP_RADIUS = 12  # cells
CELLS = round(2 * arena.ARENA_HALF / CELL)  # 140 a side
_CENTRES = -arena.ARENA_HALF + CELL * (np.arange(CELLS) + 0.5)
_NEIGHBOURS = [(di, dj) for di in (-1, 0, 1) for dj in (-1, 0, 1) if di or dj]


def occupancy(obstacles: np.ndarray) -> np.ndarray:
    """(CELLS, CELLS) bool, indexed [x cell, y cell]: the occupied cells for obstacle centres
    ``obstacles`` (N, 2) m."""
    x, y = np.meshgrid(_CENTRES, _CENTRES, indexing="ij")
    occupied = (np.abs(x) > arena.ARENA_HALF - INFLATE) | (np.abs(y) > arena.ARENA_HALF - INFLATE)
    reach = arena.OBSTACLE_RADIUS + INFLATE
    for ox, oy in np.asarray(obstacles, dtype=float):
        occupied |= (x - ox) ** 2 + (y - oy) ** 2 <= reach * reach
    return occupied


def _cell_of(point: np.ndarray) -> tuple[int, int]:
    index = np.floor((np.asarray(point, dtype=float) + arena.ARENA_HALF) / CELL).astype(int)
    index = np.clip(index, 0, CELLS - 1)
    return int(index[0]), int(index[1])


def _snap(cell: tuple[int, int], occupied: np.ndarray) -> tuple[int, int] | None:
    """``cell``, or the nearest free cell within SNAP_RADIUS cells (None if there is none)."""
    if not occupied[cell]:
        return cell
    i, j = cell
    best, best_distance = None, math.inf
    for di in range(-SNAP_RADIUS, SNAP_RADIUS + 1):
        for dj in range(-SNAP_RADIUS, SNAP_RADIUS + 1):
            a, b = i + di, j + dj
            distance = di * di + dj * dj
            if (
                0 <= a < CELLS
                and 0 <= b < CELLS
                and distance <= SNAP_RADIUS * SNAP_RADIUS
                and not occupied[a, b]
                and distance < best_distance
            ):
                best, best_distance = (a, b), distance
    return best


def _astar(
    start: tuple[int, int], goal: tuple[int, int], occupied: np.ndarray
) -> list[tuple[int, int]] | None:
    """Cells from ``start`` to ``goal`` (both free), or None within MAX_EXPANSIONS."""
    penalty = CLEARANCE_WEIGHT * np.exp(
        -ndimage.distance_transform_edt(~occupied) * CELL / CLEARANCE_SCALE
    )
    free = ~occupied
    gi, gj = goal
    cost = {start: 0.0}
    parent: dict[tuple[int, int], tuple[int, int]] = {}
    heap = [(math.hypot(start[0] - gi, start[1] - gj), 0, start)]
    closed: set[tuple[int, int]] = set()
    counter = expansions = 0
    while heap and expansions < MAX_EXPANSIONS:
        _, _, cell = heapq.heappop(heap)
        if cell in closed:
            continue
        if cell == goal:
            path = [cell]
            while path[-1] in parent:
                path.append(parent[path[-1]])
            return path[::-1]
        closed.add(cell)
        expansions += 1
        i, j = cell
        for di, dj in _NEIGHBOURS:
            a, b = i + di, j + dj
            if not (0 <= a < CELLS and 0 <= b < CELLS) or not free[a, b]:
                continue
            step = CELL * (math.sqrt(2.0) if di and dj else 1.0)
            new = cost[cell] + step + float(penalty[a, b])
            if new < cost.get((a, b), math.inf):
                cost[(a, b)] = new
                parent[(a, b)] = cell
                counter += 1
                # The heuristic in cells against a cost in metres: the authors' inadmissible mix.
                heapq.heappush(heap, (new + math.hypot(a - gi, b - gj), counter, (a, b)))
    return None


def _line_free(a: tuple[int, int], b: tuple[int, int], occupied: np.ndarray) -> bool:
    """Whether every cell of the Bresenham line from ``a`` to ``b`` is free."""
    (x0, y0), (x1, y1) = a, b
    dx, dy = abs(x1 - x0), -abs(y1 - y0)
    sx, sy = (1 if x0 < x1 else -1), (1 if y0 < y1 else -1)
    error = dx + dy
    while True:
        if occupied[x0, y0]:
            return False
        if (x0, y0) == (x1, y1):
            return True
        doubled = 2 * error
        if doubled >= dy:
            error += dy
            x0 += sx
        if doubled <= dx:
            error += dx
            y0 += sy


def _shortcut(path: list[tuple[int, int]], occupied: np.ndarray) -> list[tuple[int, int]]:
    kept, index = [path[0]], 0
    while index < len(path) - 1:
        farthest = len(path) - 1
        while farthest > index + 1 and not _line_free(path[index], path[farthest], occupied):
            farthest -= 1
        kept.append(path[farthest])
        index = farthest
    return kept


def authors_optimal_length(start: np.ndarray, goal: np.ndarray, obstacles: np.ndarray) -> float:
    """The authors' L* (m) from ``start`` (x, y[, yaw]) to ``goal`` (2,) among obstacle centres
    ``obstacles`` (N, 2): the shortcut A* path's length less the goal radius, or the straight
    line where A* fails."""
    start, goal = np.asarray(start, dtype=float)[:2], np.asarray(goal, dtype=float)[:2]
    straight = float(np.hypot(*(goal - start)))
    occupied = occupancy(obstacles)
    first, last = _snap(_cell_of(start), occupied), _snap(_cell_of(goal), occupied)
    path = None if first is None or last is None else _astar(first, last, occupied)
    if path is None:
        return straight
    points = np.array([(_CENTRES[i], _CENTRES[j]) for i, j in _shortcut(path, occupied)])
    length = float(np.hypot(*np.diff(points, axis=0).T).sum())
    return length - arena.GOAL_RADIUS
