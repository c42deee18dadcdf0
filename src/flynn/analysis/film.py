"""Frames of a replayed evaluation episode (flynn.evaluate.replay), for a person to watch.

One figure is drawn once and updated per step, then rasterised at a fixed size
(:data:`FRAME_SIZE`), so every frame has the same layout (:data:`PANELS`): the arena from
above, the two eyes as the model receives them, the wheel commands against the expert's, and
the population activity (connectome models) or the camera images (CNNs).
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from flynn import roster
from flynn.analysis.figures import draw_arena
from flynn.evaluate.replay import EpisodeFilm

FRAME_SIZE = (960, 540)  # (width, height) px of every frame
_DPI = 100
PANELS = ("arena", "left eye", "right eye", "wheels", "activity")
_POPULATION_COLOURS = {
    "left eye": "tab:blue",
    "right eye": "tab:cyan",
    "bristles": "tab:red",
    "JO": "tab:olive",
    "descending": "tab:purple",
}


def _blanked(film: EpisodeFilm, side: int) -> bool:
    return all(not eyes[side].any() for eyes in film.eyes)


class _Frames:
    """The figure and the artists a step updates."""

    def __init__(self, film: EpisodeFilm) -> None:
        self.film = film
        width, height = FRAME_SIZE
        self.figure = plt.figure(figsize=(width / _DPI, height / _DPI), dpi=_DPI)
        grid = self.figure.add_gridspec(2, 3, width_ratios=(1.25, 1, 1), hspace=0.45, wspace=0.3)
        self.axes = {
            "arena": self.figure.add_subplot(grid[:, 0]),
            "left eye": self.figure.add_subplot(grid[0, 1]),
            "right eye": self.figure.add_subplot(grid[0, 2]),
            "wheels": self.figure.add_subplot(grid[1, 1]),
            "activity": self.figure.add_subplot(grid[1, 2]),
        }
        steps = len(film.commands)
        self._arena(film)
        self._eyes(film)
        self._wheels(film, steps)
        self._activity(film, steps)
        # Blitting: the static figure is drawn once; a frame restores it and draws only what
        # moves (a full redraw took ~0.4 s a frame here).
        self.moving = [
            self.path,
            self.robot,
            self.touches,
            *self.eye_artists,
            *(line for _, model, expert in self.wheel_lines for line in (model, expert)),
            *(line for _, line in self.activity_lines),
            *([self.camera] if self.camera is not None else []),
        ]
        for artist in self.moving:
            artist.set_animated(True)
        self.figure.canvas.draw()
        self.background = self.figure.canvas.copy_from_bbox(self.figure.bbox)

    def _arena(self, film: EpisodeFilm) -> None:
        ax = self.axes["arena"]
        draw_arena(ax, film.layout)
        plan = film.plan
        outcome = "success" if film.success else "failure"
        ax.set_title(
            f"{roster.by_name(plan.model).label}, run {plan.training_seed}, iter "
            f"{plan.iteration}\n{plan.condition}, episode seed {plan.seed}: {outcome}",
            fontsize=8,
        )
        ax.tick_params(labelsize=6)
        ax.xaxis.label.set_size(7)
        ax.yaxis.label.set_size(7)
        (self.path,) = ax.plot([], [], "-", color="tab:green", lw=1.5)
        (self.robot,) = ax.plot([], [], "o", color="tab:green", mec="k", ms=6)
        (self.touches,) = ax.plot([], [], "x", color="red", ms=6, mew=1.5)
        trajectory = film.trajectory
        hit = (trajectory["collision_left"] | trajectory["collision_right"]).to_numpy()
        self.onsets = hit & ~np.concatenate([[False], hit[:-1]])

    def _eyes(self, film: EpisodeFilm) -> None:
        self.eye_artists = []
        layout = film.eye_input
        columns = "image_side" not in layout
        # One grey scale for the whole episode: the brightest column intensity it saw.
        top = 1.0
        if columns and film.inputs:
            count = self._column_count()
            top = max(max(float(inputs[:count].max()) for inputs in film.inputs), 1e-6)
        for side, name in enumerate(("left", "right")):
            ax = self.axes[f"{name} eye"]
            blanked = " (blanked)" if _blanked(film, side) else ""
            kind = "L-neuron columns" if columns else f"{layout.get('image_side')} px input"
            ax.set_title(f"{name} eye, {kind}{blanked}", fontsize=8)
            ax.set_xticks([])
            ax.set_yticks([])
            ax.set_facecolor("black")
            if columns:
                positions = layout[name]
                artist = ax.scatter(
                    positions[:, 0],
                    positions[:, 1],
                    c=np.zeros(len(positions)),
                    s=6,
                    cmap="gray",
                    vmin=0.0,
                    vmax=top,
                )
                ax.set_xlim(-1.05, 1.05)
                ax.set_ylim(-1.05, 1.05)
                ax.set_aspect("equal")
            else:
                side_px = int(layout["image_side"])
                artist = ax.imshow(
                    np.zeros((side_px, side_px)), cmap="gray", vmin=0, vmax=255, origin="upper"
                )
            self.eye_artists.append(artist)

    def _column_count(self) -> int:
        layout = self.film.eye_input
        return len(layout["left"]) + len(layout["right"])

    def _wheels(self, film: EpisodeFilm, steps: int) -> None:
        ax = self.axes["wheels"]
        ax.set_title("wheel commands: model (solid), expert (dashed)", fontsize=8)
        ax.set_xlim(0, max(steps, 1))
        ax.set_ylim(-1.1, 1.1)
        ax.tick_params(labelsize=6)
        ax.set_xlabel("step", fontsize=7)
        self.wheel_lines = []
        for wheel, colour in ((0, "tab:blue"), (1, "tab:orange")):
            label = ("left", "right")[wheel]
            (model,) = ax.plot([], [], "-", color=colour, lw=1.2, label=label)
            (expert,) = ax.plot([], [], "--", color=colour, lw=0.9)
            self.wheel_lines.append((wheel, model, expert))
        ax.legend(fontsize=6, loc="lower right")

    def _activity(self, film: EpisodeFilm, steps: int) -> None:
        ax = self.axes["activity"]
        self.activity_lines = []
        self.camera = None
        if film.activity:
            ax.set_title("population activity, mean |h|", fontsize=8)
            ax.set_xlim(0, max(steps, 1))
            top = max(float(max(v.max() for v in film.activity.values())), 1e-6)
            ax.set_ylim(0, 1.1 * top)
            ax.tick_params(labelsize=6)
            ax.set_xlabel("step", fontsize=7)
            for name, values in film.activity.items():
                colour = _POPULATION_COLOURS.get(name)
                (line,) = ax.plot([], [], "-", lw=1.0, color=colour, label=name)
                self.activity_lines.append((values, line))
            ax.legend(fontsize=5, loc="upper right", ncol=2)
        else:
            ax.set_title("cameras (128 px, both eyes)", fontsize=8)
            ax.set_xticks([])
            ax.set_yticks([])
            self.camera = ax.imshow(np.zeros((128, 256)), cmap="gray", vmin=0, vmax=255)

    def draw(self, step: int) -> np.ndarray:
        """The frame after ``step`` steps (0..T - 1) as (H, W, 3) uint8."""
        film = self.film
        poses = film.trajectory.iloc[: step + 1]
        self.path.set_data(poses["x"], poses["y"])
        self.robot.set_data([poses["x"].iloc[-1]], [poses["y"].iloc[-1]])
        onsets = self.onsets[: step + 1]
        self.touches.set_data(poses["x"][onsets], poses["y"][onsets])
        inputs = film.inputs[step]
        if "image_side" in film.eye_input:
            side = int(film.eye_input["image_side"])
            image = inputs[: side * 2 * side].reshape(side, 2 * side)
            self.eye_artists[0].set_data(image[:, :side])
            self.eye_artists[1].set_data(image[:, side:])
        else:
            count = len(film.eye_input["left"])
            self.eye_artists[0].set_array(inputs[:count])
            self.eye_artists[1].set_array(inputs[count : self._column_count()])
        time = np.arange(step + 1)
        for wheel, model, expert in self.wheel_lines:
            model.set_data(time, film.commands[: step + 1, wheel])
            expert.set_data(time, film.teacher[: step + 1, wheel])
        for values, line in self.activity_lines:
            line.set_data(time, values[: step + 1])
        if self.camera is not None:
            left, right = film.eyes[step]
            self.camera.set_data(np.concatenate([left, right], axis=1))
        canvas = self.figure.canvas
        canvas.restore_region(self.background)
        for artist in self.moving:
            artist.axes.draw_artist(artist)
        return np.asarray(canvas.buffer_rgba())[..., :3].copy()

    def close(self) -> None:
        plt.close(self.figure)


def frames(film: EpisodeFilm, stride: int = 1) -> Iterator[np.ndarray]:
    """Every ``stride``-th frame of the episode, and always the last, each (H, W, 3) uint8 of
    :data:`FRAME_SIZE`."""
    steps = len(film.commands)
    chosen = list(range(0, steps, stride))
    if steps and chosen[-1] != steps - 1:
        chosen.append(steps - 1)
    drawer = _Frames(film)
    try:
        for step in chosen:
            yield drawer.draw(step)
    finally:
        drawer.close()


def panel_titles(film: EpisodeFilm) -> dict[str, str]:
    """Each panel's title, as the frames show it (what the tests read)."""
    drawer = _Frames(film)
    try:
        return {name: ax.get_title() for name, ax in drawer.axes.items()}
    finally:
        drawer.close()


def write_film(film: EpisodeFilm, out: str | Path, stride: int = 1) -> int:
    """The episode as .mp4 or .gif (every ``stride``-th step) or its last frame as .png;
    returns the number of frames written. Written atomically."""
    from flynn.env.arena import CONTROL_DT
    from flynn.env.video import write_video
    from flynn.io import atomic_path

    out = Path(out)
    if out.suffix.lower() == ".png":
        from PIL import Image

        last = list(frames(film, stride=max(len(film.commands), 1)))[-1]
        with atomic_path(out) as temp:
            Image.fromarray(last).save(temp, format="PNG")
        return 1
    shown = list(frames(film, stride))
    fps = max(1, round(1 / (CONTROL_DT * stride)))
    write_video(out, shown, fps)
    return len(shown)


# The report's example episodes: short and small, so that filming every model and condition
# stays a small part of the run (docs/evaluation.md, "Example episodes").
EXAMPLE_MAX_FRAMES = 40  # per episode, the last step always among them
EXAMPLE_SCALE = 2  # frames shrunk by this factor (480 x 270 px)


def example_seeds(episodes: pd.DataFrame) -> dict[str, int | None]:
    """The lowest-seed success and the lowest-seed failure of one evaluation's episodes
    (None where there is none)."""
    ordered = episodes.sort_values("seed")
    successes = ordered.loc[ordered["success"], "seed"]
    failures = ordered.loc[~ordered["success"], "seed"]
    return {
        "success_seed": int(successes.iloc[0]) if len(successes) else None,
        "failure_seed": int(failures.iloc[0]) if len(failures) else None,
    }


def pose_deviation(film: EpisodeFilm, record: pd.DataFrame) -> float | None:
    """Largest distance (m) between the film's and the record's robot positions, step by
    step; None when the two episodes differ in length."""
    own = film.trajectory
    if len(own) != len(record):
        return None
    dx = own["x"].to_numpy(np.float64) - record["x"].to_numpy(np.float64)
    dy = own["y"].to_numpy(np.float64) - record["y"].to_numpy(np.float64)
    return float(np.hypot(dx, dy).max()) if len(own) else 0.0


def write_examples(films: list[EpisodeFilm], out: str | Path) -> int:
    """The films one after another as one looping GIF of small frames; returns its frames."""
    from PIL import Image

    from flynn.env.arena import CONTROL_DT
    from flynn.env.video import write_video

    shown, stride = [], 1
    for film in films:
        stride = max(1, -(-len(film.commands) // EXAMPLE_MAX_FRAMES))
        for frame in frames(film, stride):
            image = Image.fromarray(frame)
            size = (image.width // EXAMPLE_SCALE, image.height // EXAMPLE_SCALE)
            shown.append(np.asarray(image.resize(size, Image.BILINEAR)))
    write_video(Path(out), shown, max(1, round(1 / (CONTROL_DT * stride))))
    return len(shown)
