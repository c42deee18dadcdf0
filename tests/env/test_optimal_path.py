import math

import numpy as np
import pytest

from flynn.env import arena
from flynn.env.optimal_path import shortest_path_length

NONE = np.empty((0, 2))
R = arena.OBSTACLE_RADIUS + arena.ROBOT_RADIUS  # 0.6: discs inflated by the robot radius


def around_one_disc(distance: float, radius: float = R) -> float:
    """Tangent-arc-tangent length between points on opposite sides of a disc at ``distance``."""
    tangent = math.sqrt(distance**2 - radius**2)
    return 2 * tangent + radius * (math.pi - 2 * math.acos(radius / distance))


def test_no_obstacle_is_a_straight_line_to_the_goal_region():
    assert shortest_path_length([0, 0], [3, 4], NONE, goal_radius=0.0) == pytest.approx(5.0)
    assert shortest_path_length([0, 0], [3, 4], NONE) == pytest.approx(5.0 - arena.GOAL_RADIUS)
    assert shortest_path_length([0, 0], [0.5, 0], NONE) == 0.0


@pytest.mark.parametrize("distance", [1.0, 3.0, 5.0])
def test_one_disc_in_the_way_is_tangent_arc_tangent(distance):
    length = shortest_path_length(
        [-distance, 0], [distance, 0], np.array([[0.0, 0.0]]), goal_radius=0.0
    )
    assert length == pytest.approx(around_one_disc(distance), rel=1e-9)


def test_one_disc_then_the_goal_region_is_cut_off_the_last_straight():
    length = shortest_path_length([-3, 0], [3, 0], np.array([[0.0, 0.0]]))
    assert length == pytest.approx(around_one_disc(3.0) - arena.GOAL_RADIUS, rel=1e-9)


def test_disc_off_the_line_changes_nothing():
    length = shortest_path_length([-3, 0], [3, 0], np.array([[0.0, 1.0]]), goal_radius=0.0)
    assert length == pytest.approx(6.0)


def test_two_overlapping_discs_force_the_way_around_both():
    # Discs at (0, +-0.55) overlap: no gap between them, so the path goes over the top one.
    discs = np.array([[0.0, 0.55], [0.0, -0.55]])
    length = shortest_path_length([-3, 0], [3, 0], discs, goal_radius=0.0)
    reach = math.hypot(3.0, 0.55)
    alpha = math.acos(R / reach)
    theta_start, theta_goal = math.atan2(-0.55, -3.0), math.atan2(-0.55, 3.0)
    arc = (theta_start - alpha) % (2 * math.pi) - (theta_goal + alpha) % (2 * math.pi)
    assert length == pytest.approx(2 * math.sqrt(reach**2 - R**2) + R * arc, rel=1e-9)


def test_walls_bound_the_path():
    # Start and goal hugging the north wall with a disc between them: the path cannot go
    # round the wall side, so it is longer than the unbounded detour would be on that side.
    limit = arena.WALL_INNER - arena.ROBOT_RADIUS
    start, goal = [-3, limit - 0.1], [3, limit - 0.1]
    disc = np.array([[0.0, limit - 0.1]])
    length = shortest_path_length(start, goal, disc, goal_radius=0.0)
    assert length == pytest.approx(around_one_disc(3.0), rel=1e-9)  # below the disc only


def test_never_shorter_than_the_straight_line_on_real_layouts():
    for seed in range(5):
        layout = arena.sample_layout(seed)
        straight = float(np.hypot(*(layout.goal - layout.start[:2]))) - arena.GOAL_RADIUS
        length = shortest_path_length(layout.start, layout.goal, layout.obstacles)
        assert straight - 1e-9 <= length < straight * 1.5
