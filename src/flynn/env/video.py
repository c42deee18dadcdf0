"""Episode videos for a person to look at: the top view beside both eyes, as .mp4 or .gif."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from flynn.io import atomic_path

EYE_SCALE = 2  # 128 px eyes drawn at 256 px, the height of the top view
VIDEO_SUFFIXES = (".mp4", ".gif")


def video_frame(top: np.ndarray, left: np.ndarray, right: np.ndarray) -> np.ndarray:
    """One RGB frame: the top view (H, W, 3) with the grey left and right eye images beside
    it, each enlarged ``EYE_SCALE`` times."""
    eyes = [np.kron(eye, np.ones((EYE_SCALE, EYE_SCALE), dtype=np.uint8)) for eye in (left, right)]
    eyes_rgb = [np.repeat(e[..., None], 3, axis=2) for e in eyes]
    return np.concatenate([top, *eyes_rgb], axis=1)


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
