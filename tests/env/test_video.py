"""Episode videos: written whole and read back, or not at all."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from flynn.env import video
from flynn.errors import OutputError

FRAMES = [np.full((32, 48, 3), 20 * i, dtype=np.uint8) for i in range(6)]


@pytest.mark.parametrize("suffix", [".mp4", ".gif"])
def test_a_film_is_read_back_with_every_frame(tmp_path, suffix):
    out = tmp_path / f"film{suffix}"
    video.write_video(out, FRAMES, 10)
    assert video.frames_readable(out) == len(FRAMES)
    assert [p.name for p in tmp_path.iterdir()] == [out.name]


def test_a_video_writer_that_fails_quietly_is_an_error_and_leaves_nothing(tmp_path, monkeypatch):
    import cv2

    class Quiet:
        """OpenCV's writer on a full disk: every call returns, nothing playable is left."""

        def __init__(self, name, *args):
            self.name = name
            Path(name).write_bytes(b"\x00\x00\x00\x18ftypmp42")  # a header, no frames

        def write(self, frame):
            pass

        def release(self):
            pass

    monkeypatch.setattr(cv2, "VideoWriter", Quiet)
    out = tmp_path / "film.mp4"
    with pytest.raises(OutputError) as error:
        video.write_video(out, FRAMES, 10)
    assert str(error.value).startswith(f"{out}: not written whole (0 of 6 frames read back")
    assert list(tmp_path.iterdir()) == []


def test_a_film_cut_off_reads_back_fewer_frames(tmp_path):
    out = tmp_path / "film.gif"
    video.write_video(out, FRAMES, 10)
    out.write_bytes(out.read_bytes()[:40])
    assert video.frames_readable(out) < len(FRAMES)
    assert video.frames_readable(tmp_path / "absent.mp4") == 0


def test_a_gif_of_repeated_frames_is_whole_though_pillow_merges_them(tmp_path):
    out = tmp_path / "still.gif"
    video.write_video(out, [FRAMES[0]] * 5, 10)
    assert 1 <= video.frames_readable(out) <= 5
