"""One expert episode for a person to look at: video (top view beside both eyes) and a PNG."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from flynn.env.robot_env import NavigationEnv
from flynn.errors import InputError
from flynn.evaluate.metrics import EpisodeOutcome, collision_count
from flynn.expert.policy import ExpertPolicy
from flynn.io import atomic_path

EYE_SCALE = 2  # 128 px eyes drawn at 256 px, the height of the top view
VIDEO_SUFFIXES = (".mp4", ".gif")
OUTPUT_SUFFIXES = (*VIDEO_SUFFIXES, ".png")  # .png: the trajectory picture alone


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


def _frame(top: np.ndarray, left: np.ndarray, right: np.ndarray) -> np.ndarray:
    eyes = [np.kron(eye, np.ones((EYE_SCALE, EYE_SCALE), dtype=np.uint8)) for eye in (left, right)]
    eyes_rgb = [np.repeat(e[..., None], 3, axis=2) for e in eyes]
    return np.concatenate([top, *eyes_rgb], axis=1)


def run_expert_episode(
    seed: int,
    texture: str = "checker",
    vision: str = "full",
    video: str | Path | None = None,
) -> EpisodeOutcome:
    """Drive the expert for one episode; write a video (top view | left eye | right eye) as
    the suffix of ``video`` says (.mp4 or .gif)."""
    if video is not None and Path(video).suffix.lower() not in VIDEO_SUFFIXES:
        raise InputError(f"{video}: not a video format (expected {', '.join(VIDEO_SUFFIXES)})")
    env = NavigationEnv(texture, vision, render_mode="rgb_array", render_eyes=video is not None)
    expert = ExpertPolicy()
    obs, info = env.reset(seed=seed)
    frames = []
    done = cut = False
    while not (done or cut):
        if video is not None:
            frames.append(_frame(env.render(), obs["left"], obs["right"]))
        obs, _, done, cut, info = env.step(expert.act(info, obs["collision"]))
    if video is not None:
        frames.append(_frame(env.render(), obs["left"], obs["right"]))
        write_video(Path(video), frames, env.metadata["render_fps"])
    env.close()
    steps = env.trajectory.frame()
    return EpisodeOutcome(
        seed, bool(done), env.steps, collision_count(steps), env.trajectory.path_length(), steps
    )


def write_video(path: Path, frames: list[np.ndarray], fps: int) -> None:
    """RGB frames (H, W, 3) uint8 to ``path``, .mp4 (mp4v) or .gif (looping), atomically."""
    with atomic_path(path) as temp:
        if path.suffix.lower() == ".gif":
            from PIL import Image

            images = [Image.fromarray(frame) for frame in frames]
            images[0].save(
                temp,
                format="GIF",
                save_all=True,
                append_images=images[1:],
                duration=round(1000 / fps),
                loop=0,
            )
            return
        import cv2

        height, width = frames[0].shape[:2]
        staging = Path(str(temp) + ".mp4")  # OpenCV picks the container by the extension
        writer = cv2.VideoWriter(
            str(staging), cv2.VideoWriter_fourcc(*"mp4v"), fps, (width, height)
        )
        for frame in frames:
            writer.write(cv2.cvtColor(frame, cv2.COLOR_RGB2BGR))
        writer.release()
        staging.replace(temp)
