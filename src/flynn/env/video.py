"""Episode videos for a person to look at: the top view beside both eyes, as .mp4 or .gif."""

from __future__ import annotations

import os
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
    """RGB frames (H, W, 3) uint8 to ``path``, .mp4 (mp4v) or .gif (looping), atomically.

    The file is read back before it takes ``path``'s name: a video writer that fails quietly
    (OpenCV's, on a full disk) is an OutputError naming ``path``, never a film that does not
    play."""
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
        else:
            _write_mp4(temp, frames, fps)
        # Pillow merges identical consecutive frames into one of a longer duration: a whole
        # GIF reads back with at most as many frames as were given, every one of them readable.
        gif = path.suffix.lower() == ".gif"
        _check_whole(temp, path, len(frames), at_most=gif)


def _quiet_opencv() -> None:
    """A failed write is this module's one error line, not OpenCV's and FFmpeg's warnings
    (read when OpenCV is first imported; set only where the user has not chosen)."""
    os.environ.setdefault("OPENCV_LOG_LEVEL", "ERROR")
    os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", "-8")


def _write_mp4(temp: Path, frames: list[np.ndarray], fps: int) -> None:
    _quiet_opencv()
    import cv2

    height, width = frames[0].shape[:2]
    staging = Path(str(temp) + ".mp4")  # OpenCV picks the container by the extension
    try:
        writer = cv2.VideoWriter(
            str(staging), cv2.VideoWriter_fourcc(*"mp4v"), fps, (width, height)
        )
        for frame in frames:
            writer.write(cv2.cvtColor(frame, cv2.COLOR_RGB2BGR))
        writer.release()
        if staging.exists():
            staging.replace(temp)
    finally:
        staging.unlink(missing_ok=True)


def frames_readable(film: Path) -> int:
    """How many frames of the video ``film`` (.mp4 or .gif, whatever its name) can be read
    back: 0 for an empty, cut-off or unreadable file."""
    if not film.is_file() or film.stat().st_size == 0:
        return 0
    with open(film, "rb") as stream:
        gif = stream.read(6) in (b"GIF87a", b"GIF89a")
    if gif:
        from PIL import Image, ImageSequence

        try:
            with Image.open(film) as image:
                count = 0
                for frame in ImageSequence.Iterator(image):
                    frame.load()  # a cut-off file fails here, not at the header
                    count += 1
                return count
        except (OSError, ValueError, EOFError):
            return 0
    _quiet_opencv()
    import cv2

    capture = cv2.VideoCapture(str(film))
    try:
        count = 0
        while capture.isOpened():
            ok, _ = capture.read()
            if not ok:
                break
            count += 1
        return count
    finally:
        capture.release()


def _check_whole(written: Path, path: Path, expected: int, at_most: bool = False) -> None:
    """An OutputError naming ``path`` unless ``written`` reads back with ``expected`` frames
    (``at_most``: between one and ``expected``); the disk's free space in the message where it
    ran out."""
    from flynn.errors import OutputError
    from flynn.io import free_bytes, no_space_error

    readable = frames_readable(written)
    if readable == expected or (at_most and 0 < readable <= expected):
        return
    if free_bytes(path.parent) == 0 or not written.is_file() or written.stat().st_size == 0:
        raise no_space_error(path)
    raise OutputError(
        f"{path}: not written whole ({readable} of {expected} frames read back from what the "
        "video writer left); nothing was kept"
    )
