"""One expert episode, filmed for a person to look at (``flynn episode``) or only scored
(``flynn expert-eval``)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from flynn.env.robot_env import NavigationEnv
from flynn.env.video import VIDEO_SUFFIXES, video_frame, write_video
from flynn.errors import InputError
from flynn.evaluate.metrics import collision_count
from flynn.expert.policy import ExpertPolicy

OUTPUT_SUFFIXES = (*VIDEO_SUFFIXES, ".png")  # .png: the trajectory picture alone


@dataclass
class EpisodeOutcome:
    """What one expert episode did."""

    seed: int
    success: bool
    steps: int
    collisions: int
    path_length: float
    trajectory: pd.DataFrame  # one row per step (``Trajectory.frame``)


def check_output_path(path: str | Path) -> Path:
    """``path`` if its extension names a format ``flynn episode`` writes, else a one-line
    error listing them."""
    path = Path(path)
    if path.suffix.lower() not in OUTPUT_SUFFIXES:
        raise InputError(
            f"{path}: cannot write {path.suffix or 'a file without an extension'!r} (expected "
            f"one of {', '.join(OUTPUT_SUFFIXES)})"
        )
    return path


def run_expert_episode(
    seed: int,
    texture: str = "checker",
    vision: str = "full",
    video: str | Path | None = None,
    wheel_actuation: str | None = None,
) -> EpisodeOutcome:
    """Drive the expert for one episode; write a video (top view | left eye | right eye) as
    the suffix of ``video`` says (.mp4 or .gif). ``wheel_actuation``: the env's (None: the
    arena's default)."""
    if video is not None and Path(video).suffix.lower() not in VIDEO_SUFFIXES:
        raise InputError(f"{video}: not a video format (expected {', '.join(VIDEO_SUFFIXES)})")
    env = NavigationEnv(
        texture,
        vision,
        render_mode="rgb_array",
        render_eyes=video is not None,
        wheel_actuation=wheel_actuation,
    )
    expert = ExpertPolicy()
    obs, info = env.reset(seed=seed)
    frames = []
    done = cut = False
    while not (done or cut):
        if video is not None:
            frames.append(video_frame(env.render(), obs["left"], obs["right"]))
        obs, _, done, cut, info = env.step(expert.act(info, obs["collision"]))
    if video is not None:
        frames.append(video_frame(env.render(), obs["left"], obs["right"]))
        write_video(Path(video), frames, env.metadata["render_fps"])
    env.close()
    steps = env.trajectory.frame()
    return EpisodeOutcome(
        seed, bool(done), env.steps, collision_count(steps), env.trajectory.path_length(), steps
    )
