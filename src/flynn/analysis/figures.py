"""Figures: top views of the arena with trajectories (paper Figs. 4, 5, 7)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # headless; must precede pyplot
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from flynn.env import arena
from flynn.io import atomic_path


def draw_arena(ax: plt.Axes, layout: arena.Layout, show_goal_region: bool = True) -> None:
    """Walls, obstacles (in their episode colours), start pose and goal on ``ax``."""
    half = arena.WALL_INNER
    ax.add_patch(plt.Rectangle((-half, -half), 2 * half, 2 * half, fill=False, lw=1.5, color="0.3"))
    for centre, colour in zip(layout.obstacles, layout.colours, strict=True):
        ax.add_patch(plt.Circle(centre, arena.OBSTACLE_RADIUS, color=colour, ec="0.2", lw=0.5))
    x, y, yaw = layout.start
    ax.plot(x, y, "o", color="tab:blue", ms=7, label="start")
    ax.arrow(x, y, 0.6 * np.cos(yaw), 0.6 * np.sin(yaw), width=0.05, color="tab:blue")
    ax.plot(*layout.goal, "*", color="gold", mec="k", ms=14, label="goal")
    if show_goal_region:
        ax.add_patch(plt.Circle(layout.goal, arena.GOAL_RADIUS, fill=False, ls="--", color="0.4"))
    ax.set_xlim(-arena.ARENA_HALF, arena.ARENA_HALF)
    ax.set_ylim(-arena.ARENA_HALF, arena.ARENA_HALF)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def draw_trajectory(
    ax: plt.Axes, steps: pd.DataFrame, colour: str = "tab:green", label: str | None = None
) -> None:
    """The robot centre's path, collisions marked with crosses."""
    ax.plot(steps["x"], steps["y"], "-", color=colour, lw=1.8, label=label)
    hit = steps["collision_left"] | steps["collision_right"]
    onset = hit & ~hit.shift(1, fill_value=False)
    ax.plot(
        steps.loc[onset, "x"],
        steps.loc[onset, "y"],
        "x",
        color="red",
        ms=8,
        mew=2,
        label="collision" if onset.any() else None,
    )


def save_figure(fig: plt.Figure, path: str | Path, metadata: dict[str, str] | None = None) -> Path:
    """Save atomically (the format follows the suffix) and close the figure."""
    path = Path(path)
    with atomic_path(path) as temp:
        fig.savefig(
            temp,
            format=path.suffix.lstrip(".") or "png",
            dpi=150,
            bbox_inches="tight",
            metadata=metadata,
        )
    plt.close(fig)
    return path


def trajectory_figure(
    layout: arena.Layout, runs: Sequence[tuple[str, pd.DataFrame]], title: str = ""
) -> plt.Figure:
    """Top view of one layout with one or more labelled trajectories."""
    fig, ax = plt.subplots(figsize=(5.5, 5.5))
    draw_arena(ax, layout)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for k, (label, steps) in enumerate(runs):
        draw_trajectory(ax, steps, colours[(k + 2) % len(colours)], label)
    ax.legend(loc="upper right", fontsize=7, framealpha=0.8)
    ax.set_title(title, fontsize=9)
    return fig
