"""Figures: the arena (Fig. 3), example trajectories (Figs. 4, 5, 7) and the performance bars
(Fig. 6)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")  # headless; must precede pyplot
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from flynn import roster
from flynn.env import arena
from flynn.env.conditions import VISION_STUDY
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


def save_figure(
    fig: plt.Figure,
    path: str | Path,
    metadata: Mapping[str, Mapping[str, Any]] | None = None,
    *,
    close: bool = True,
) -> Path:
    """Save atomically (the format follows the suffix) and close the figure unless asked not
    to. ``metadata`` holds one dict per format ({"pdf": {...}, "png": {...}}): the PDF info
    dictionary takes only its standard keys, PNG text chunks any."""
    path = Path(path)
    fmt = path.suffix.lstrip(".") or "png"
    chosen = (metadata or {}).get(fmt)
    with atomic_path(path) as temp:
        fig.savefig(
            temp,
            format=fmt,
            dpi=150,
            bbox_inches="tight",
            metadata=dict(chosen) if chosen else None,
        )
    if close:
        plt.close(fig)
    return path


def save_pdf_png(
    fig: plt.Figure,
    pdf: str | Path,
    png: str | Path,
    metadata: Mapping[str, Mapping[str, Any]] | None = None,
) -> None:
    """Write the figure as PDF and PNG (same drawing), then close it."""
    save_figure(fig, pdf, metadata, close=False)
    save_figure(fig, png, metadata)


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


# Colours of the paper's Fig. 6 (green full vision, blue left, orange right, red blind); the
# realistic arena, not in that figure, gets purple.
CONDITION_COLOURS = {
    "checker": "tab:green",
    "realistic": "tab:purple",
    "left_eye": "tab:blue",
    "right_eye": "tab:orange",
    "blind": "tab:red",
}
PERFORMANCE_PANELS = (
    # (letter, title, mean column, low, high, scale)
    ("a", "Success rate (%)", "success_rate", "success_low", "success_high", 100.0),
    ("b", "Episode duration (s)", "duration_mean", "duration_low", "duration_high", 1.0),
    ("c", "SPL", "spl_mean", "spl_low", "spl_high", 1.0),
    ("d", "SPL of successful episodes", "spl_succ_mean", "spl_succ_low", "spl_succ_high", 1.0),
    ("e", "Collisions per episode", "collisions_mean", "collisions_low", "collisions_high", 1.0),
    # How much the command changes when both eyes are blanked, over its size (no interval).
    ("f", "Vision use", "vision_use", "vision_use", "vision_use", 1.0),
)


def performance_figure(
    summary: pd.DataFrame,
    model_labels: Mapping[str, str],
    condition_labels: Mapping[str, str],
) -> plt.Figure:
    """Fig. 6: one panel per metric, bars per model grouped by condition, 95 % intervals as
    error bars (Wilson for success, bootstrap for means); in (e) the hatched part of each bar
    is the share of collisions that happened in failed episodes; (f) is the vision use. The
    paper's models come first; controls beyond the paper stand apart on a grey band.

    summary: rows of :func:`flynn.analysis.table.summarise`."""
    present = set(summary["model"])
    paper = [m for m in model_labels if m in present and roster.by_name(m).in_paper]
    controls = [m for m in model_labels if m in present and not roster.by_name(m).in_paper]
    models = paper + controls
    conditions = [c for c in condition_labels if c in set(summary["condition"])]
    fig, axes = plt.subplots(
        len(PERFORMANCE_PANELS), 1, figsize=(6.5, 2.4 * len(PERFORMANCE_PANELS)), sharex=True
    )
    width = 0.8 / max(len(conditions), 1)
    indexed = summary.set_index(["model", "condition"])
    for ax, (letter, title, mean, low, high, scale) in zip(axes, PERFORMANCE_PANELS, strict=True):
        for k, condition in enumerate(conditions):
            x = np.arange(len(models)) + (k - (len(conditions) - 1) / 2) * width
            rows = [
                indexed.loc[(m, condition)] if (m, condition) in indexed.index else None
                for m in models
            ]
            values = np.array([np.nan if r is None else r[mean] * scale for r in rows])
            lows = np.array([np.nan if r is None else r[low] * scale for r in rows])
            highs = np.array([np.nan if r is None else r[high] * scale for r in rows])
            shown = np.nan_to_num(values)
            errors = np.vstack(
                [
                    np.clip(shown - np.nan_to_num(lows, nan=0.0), 0, None),
                    np.clip(np.nan_to_num(highs, nan=0.0) - shown, 0, None),
                ]
            )
            colour = CONDITION_COLOURS.get(condition, "0.5")
            ax.bar(
                x,
                shown,
                width,
                color=colour,
                label=condition_labels[condition],
                yerr=errors,
                capsize=2,
                error_kw={"lw": 0.8},
            )
            if mean == "collisions_mean":
                failed = np.array(
                    [0.0 if r is None else r["collisions_failed_share"] for r in rows]
                )
                ax.bar(x, shown * failed, width, color="none", edgecolor="0.15", hatch="///", lw=0)
        ax.set_ylabel(title, fontsize=8)
        ax.set_title(f"({letter})", loc="left", fontsize=9)
        ax.grid(axis="y", lw=0.3, alpha=0.6)
        if controls:
            # The paper's models first; the controls beyond the paper apart, on grey.
            ax.axvspan(len(models) - len(controls) - 0.5, len(models) - 0.5, color="0.92", zorder=0)
    axes[-1].set_xticks(
        np.arange(len(models)),
        [model_labels[m] + ("\n(control)" if m in controls else "") for m in models],
    )
    handles, labels = axes[0].get_legend_handles_labels()
    handles.append(plt.Rectangle((0, 0), 1, 1, fc="white", ec="0.15", hatch="///"))
    labels.append("collisions in failed episodes")
    fig.legend(handles, labels, loc="upper center", ncol=3, fontsize=7, frameon=False)
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    return fig


def _steps_of(trajectories: pd.DataFrame, **match: Any) -> pd.DataFrame:
    mask = np.ones(len(trajectories), dtype=bool)
    for column, value in match.items():
        mask &= (trajectories[column] == value).to_numpy()
    return trajectories[mask].sort_values("step")


def trajectory_grid(
    trajectories: pd.DataFrame,
    panels: Sequence[tuple[int | None, str, Sequence[tuple[str, dict[str, Any], str]]]],
    columns: int,
) -> plt.Figure:
    """Top views in a grid. Each panel: (layout seed, title, [(label, match, colour)]), where
    ``match`` selects a trajectory by column values (e.g. model, condition, seed); a seed of
    None is a panel that says there is no such episode.

    trajectories: per-step rows (model, condition, seed, step, x, y, collision_left/right)."""
    rows = -(-len(panels) // columns)
    fig, axes = plt.subplots(rows, columns, figsize=(3.6 * columns, 3.6 * rows), squeeze=False)
    for ax in axes.flat[len(panels) :]:
        ax.axis("off")
    for ax, (seed, title, runs) in zip(list(axes.flat)[: len(panels)], panels, strict=True):
        if seed is None:  # a case the run does not have: said, not drawn
            ax.axis("off")
            ax.set_title(title, fontsize=8)
            ax.text(0.5, 0.5, "none in this run", ha="center", va="center", fontsize=9)
            continue
        draw_arena(ax, arena.sample_layout(seed))
        for label, match, colour in runs:
            steps = _steps_of(trajectories, seed=seed, **match)
            if not steps.empty:
                draw_trajectory(ax, steps, colour, label)
        ax.set_title(title, fontsize=8)
        ax.tick_params(labelsize=6)
        ax.xaxis.label.set_size(7)
        ax.yaxis.label.set_size(7)
        ax.legend(loc="best", fontsize=5, framealpha=0.7)
    fig.tight_layout()
    return fig


def arena_figure(
    views: Sequence[tuple[str, np.ndarray, np.ndarray, np.ndarray]],
) -> plt.Figure:
    """Fig. 3: per texture set a top view beside the left and right eye images.

    views: (label, top view (H, W, 3) uint8, left eye (h, w) uint8, right eye (h, w) uint8)."""
    fig, axes = plt.subplots(len(views), 3, figsize=(9, 3.1 * len(views)), squeeze=False)
    for row, (label, top, left, right) in zip(axes, views, strict=True):
        for ax, image, title in zip(
            row, (top, left, right), (f"{label}: top view", "left eye", "right eye"), strict=True
        ):
            ax.imshow(image, cmap=None if image.ndim == 3 else "gray", vmin=0, vmax=255)
            ax.set_title(title, fontsize=9)
            ax.axis("off")
    fig.tight_layout()
    return fig


def pca_figure(panels: Sequence[tuple[str, Mapping[str, np.ndarray]]]) -> plt.Figure:
    """Fig. 8: per model, KDE contours of PC1-PC2 per vision condition (6 levels) with the
    arrows from the blind peak B to the left-only, right-only and full-vision peaks, and BL +
    BR dashed from B (where it ends near F, the vision-loss states superpose).

    panels: (title, arrays of :func:`flynn.analysis.pca.analyse`)."""
    labels = {
        "checker": "F (full)",
        "left_eye": "L (left only)",
        "right_eye": "R (right only)",
        "blind": "B (blind)",
    }
    fig, axes = plt.subplots(1, len(panels), figsize=(5.2 * len(panels), 4.6), squeeze=False)
    for ax, (title, arrays) in zip(axes[0], panels, strict=True):
        xs, ys = arrays["grid_x"], arrays["grid_y"]
        for condition in VISION_STUDY:
            colour = CONDITION_COLOURS[condition]
            ax.contour(
                xs, ys, arrays[f"{condition}_density"], levels=6, colors=colour, linewidths=0.9
            )
            ax.plot([], [], color=colour, label=labels[condition])
        blind = arrays["blind_peak"]
        for condition in ("left_eye", "right_eye", "checker"):
            target = arrays[f"{condition}_peak"]
            ax.annotate(
                "",
                xy=target,
                xytext=blind,
                arrowprops={"arrowstyle": "-|>", "color": CONDITION_COLOURS[condition], "lw": 1.6},
            )
        # The paper's point: BF is about BL + BR. The sum, dashed, from the same blind peak.
        total = arrays["left_eye_peak"] + arrays["right_eye_peak"] - blind
        ax.annotate(
            "",
            xy=total,
            xytext=blind,
            arrowprops={"arrowstyle": "-|>", "color": "0.2", "lw": 1.4, "linestyle": "--"},
        )
        ax.plot([], [], color="0.2", linestyle="--", label="BL + BR")
        variance = 100 * arrays["explained_variance_ratio"]
        ax.set_xlabel(f"PC1 ({variance[0]:.1f} % variance)")
        ax.set_ylabel(f"PC2 ({variance[1]:.1f} % variance)" if len(variance) > 1 else "PC2")
        ax.set_title(title, fontsize=10)
        ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    return fig
