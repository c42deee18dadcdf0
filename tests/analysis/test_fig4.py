"""Fig. 4 as the paper's: FLYNN on the checkerboard, the lowest layout of each case (a success
with no collision, a success after exactly one, a failure with two or more), or a panel saying
that the run has none."""

import matplotlib.pyplot as plt
import pandas as pd

from flynn.analysis import figures
from flynn.analysis.results import fig4_cases


def _episodes(rows):
    columns = ["model", "condition", "training_seed", "seed", "success", "collisions"]
    return pd.DataFrame(rows, columns=columns)


def test_each_case_takes_its_lowest_layout_of_flynns_first_run_on_the_checkerboard():
    rows = [
        ("flynn", "checker", 0, 9, True, 0),
        ("flynn", "checker", 0, 4, True, 0),  # the lowest clean success
        ("flynn", "checker", 0, 7, True, 1),
        ("flynn", "checker", 0, 3, False, 1),  # a failure with one collision: no case
        ("flynn", "checker", 0, 8, False, 3),
        ("flynn", "checker", 0, 5, True, 2),  # a success after two: no case
        ("flynn", "checker", 1, 1, True, 1),  # another training run: not filmed
        ("flynn", "blind", 0, 2, False, 5),  # another condition
        ("mobilenet", "checker", 0, 1, False, 4),  # another model
    ]
    assert fig4_cases(_episodes(rows)) == {
        "success, no collision": (4, 2),
        "success after one collision": (7, 1),
        "failure, 2 or more collisions": (8, 1),
    }


def test_a_case_the_run_lacks_is_none_and_its_panel_says_so():
    rows = [("flynn", "checker", 0, 1, True, 0), ("flynn", "checker", 0, 2, True, 0)]
    cases = fig4_cases(_episodes(rows))
    assert cases["success after one collision"] == (None, 0)
    assert cases["failure, 2 or more collisions"] == (None, 0)
    steps = pd.DataFrame(
        {
            "model": "flynn",
            "condition": "checker",
            "seed": 1,
            "step": range(3),
            "x": [0.0, 0.1, 0.2],
            "y": [0.0, 0.0, 0.0],
            "collision_left": False,
            "collision_right": False,
        }
    )
    match = [("FLYNN", {"model": "flynn", "condition": "checker"}, "tab:green")]
    panels = [(1, "clean, layout 1", match), (None, "one collision: none in this run", match)]
    fig = figures.trajectory_grid(steps, panels, columns=2)
    drawn, empty = fig.axes
    assert drawn.axison and drawn.lines and not empty.axison
    assert [t.get_text() for t in empty.texts] == ["none in this run"]
    assert empty.get_title() == "one collision: none in this run"
    plt.close("all")
