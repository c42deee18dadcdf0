"""One expert episode for a person to look at: video (top view beside both eyes) and a PNG."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from flynn.env.robot_env import NavigationEnv
from flynn.evaluate.metrics import EpisodeOutcome, collision_count
from flynn.expert.policy import ExpertPolicy
from flynn.io import atomic_path

EYE_SCALE = 2  # 128 px eyes drawn at 256 px, the height of the top view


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
    """Drive the expert for one episode; write an mp4 (top view | left eye | right eye)."""
    import cv2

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
        video = Path(video)
        with atomic_path(video) as temp:
            height, width = frames[0].shape[:2]
            writer = cv2.VideoWriter(
                str(temp) + ".mp4",
                cv2.VideoWriter_fourcc(*"mp4v"),
                env.metadata["render_fps"],
                (width, height),
            )
            for frame in frames:
                writer.write(cv2.cvtColor(frame, cv2.COLOR_RGB2BGR))
            writer.release()
            Path(str(temp) + ".mp4").replace(temp)
    env.close()
    steps = env.trajectory.frame()
    return EpisodeOutcome(
        seed, bool(done), env.steps, collision_count(steps), env.trajectory.path_length(), steps
    )
