"""The authors' L* for SPL (flynn.env.grid_path): an A* path on a 0.1 m grid around obstacles
inflated to 0.5 m, shortcut by line of sight, less the goal radius."""

import math

import numpy as np
import pytest

from flynn.analysis.results import with_authors_spl
from flynn.env import arena, grid_path
from flynn.env.optimal_path import shortest_path_length
from flynn.evaluate.metrics import spl

FAR = np.array([[100.0, 100.0]])  # an obstacle outside the arena: occupies nothing


def test_the_grid_blocks_the_inflated_obstacles_and_the_border():
    occupied = grid_path.occupancy(np.array([[0.0, 0.0]]))
    assert occupied.shape == (140, 140)
    centre = grid_path.CELLS // 2
    # Cell centres 0.05 m and 0.45 m from the obstacle's centre are inside its 0.5 m, 0.55 m not.
    assert occupied[centre, centre] and occupied[centre + 4, centre]
    assert not occupied[centre + 5, centre]
    # The border: centres at +-6.95 m are within 0.1 m of it, those at +-6.85 m are not.
    assert occupied[0, centre] and occupied[-1, centre] and occupied[centre, 0]
    assert not occupied[1, centre]
    assert not grid_path.occupancy(FAR)[1:-1, 1:-1].any()


def test_an_open_arena_gives_the_straight_line_less_the_goal_radius():
    start, goal = np.array([-3.02, 0.03]), np.array([3.04, 0.01])
    length = grid_path.authors_optimal_length(start, goal, FAR)
    # Between the two cells' centres (-3.05 and 3.05 m, at y 0.05), in one straight line once
    # shortcut.
    assert length == pytest.approx(6.1 - arena.GOAL_RADIUS, abs=1e-9)


def test_an_obstacle_on_the_line_is_passed_outside_its_inflated_disc():
    start, goal = np.array([-3.0, 0.05]), np.array([3.0, 0.05])
    length = grid_path.authors_optimal_length(start, goal, np.array([[0.0, 0.05]]))
    exact_around = 2 * math.sqrt(3.0**2 - 0.5**2) + 0.5 * 2 * math.asin(0.5 / 3.0)
    # Longer than the straight line, near the tangent-arc-tangent way round the 0.5 m disc
    # (the shortcut polyline cuts no occupied cell, so it runs a little outside the circle).
    assert 6.0 < length + arena.GOAL_RADIUS < exact_around + 0.2


def test_a_goal_that_cannot_be_reached_falls_back_to_the_straight_line():
    # A ring of 16 obstacles 1.5 m round the goal, 0.59 m apart: their 0.5 m discs close it.
    angles = np.linspace(0, 2 * math.pi, 16, endpoint=False)
    ring = np.stack([2.0 + 1.5 * np.cos(angles), 1.5 * np.sin(angles)], axis=1)
    start, goal = np.array([-3.0, 0.0]), np.array([2.0, 0.0])
    occupied = grid_path.occupancy(ring)
    assert grid_path._snap(grid_path._cell_of(goal), occupied) is not None  # free inside
    assert grid_path.authors_optimal_length(start, goal, ring) == pytest.approx(5.0)


def test_on_real_layouts_it_is_near_the_exact_length_and_its_spl_uses_it():
    ratios = []
    for seed in range(1, 11):
        layout = arena.sample_layout(seed)
        authors = grid_path.authors_optimal_length(layout.start, layout.goal, layout.obstacles)
        exact = shortest_path_length(layout.start, layout.goal, layout.obstacles)
        ratios.append(authors / exact)
    # A 0.5 m inflation against the exact 0.6 m, cell centres and the clearance penalty.
    assert min(ratios) > 0.9 and max(ratios) < 1.2
    import pandas as pd

    episodes = pd.DataFrame(
        {"seed": [3, 3, 4], "success": [True, False, True], "path_length": [9.0, 4.0, 30.0]}
    )
    scored = with_authors_spl(episodes)
    layout = arena.sample_layout(3)
    length = grid_path.authors_optimal_length(layout.start, layout.goal, layout.obstacles)
    assert scored["optimal_length_authors"].iloc[0] == length
    assert scored["spl_authors"].tolist()[:2] == [spl(True, length, 9.0), 0.0]
    assert 0 < scored["spl_authors"].iloc[2] < 1
