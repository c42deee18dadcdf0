"""One expert episode, filmed for a person to look at (``flynn episode``) or only scored
(``flynn expert-eval``)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from flynn import seeding
from flynn.dagger.noise import executed_command, steering_noise
from flynn.env.robot_env import NavigationEnv
from flynn.env.video import VIDEO_SUFFIXES, video_frame, write_video
from flynn.errors import InputError
from flynn.evaluate.metrics import collision_count
from flynn.expert.policy import ExpertPolicy
from flynn.expert.recovery import RECOVERIES

OUTPUT_SUFFIXES = (*VIDEO_SUFFIXES, ".png")  # .png: the trajectory picture alone


@dataclass(frozen=True)
class SteeringNoise:
    """DAgger's steering noise (``flynn.dagger.collect.steering_noise``): mean |steering|
    ``amplitude`` x the maximum wheel speed, each draw held ``hold`` of every ``period``
    steps."""

    amplitude: float
    hold: int
    period: int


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
    recovery: str = "authors",
    noise: SteeringNoise | None = None,
) -> EpisodeOutcome:
    """Drive the expert for one episode; write a video (top view | left eye | right eye) as
    the suffix of ``video`` says (.mp4 or .gif). ``wheel_actuation``: the env's (None: the
    arena's default); ``recovery``: a name of ``flynn.expert.recovery.RECOVERIES``;
    ``noise``: DAgger's held steering noise on the executed command (none while the teacher
    recovers, as in collection), which drives the robot into obstacles now and then."""
    if recovery not in RECOVERIES:
        raise InputError(f"recovery {recovery!r}: expected one of {', '.join(sorted(RECOVERIES))}")
    if video is not None and Path(video).suffix.lower() not in VIDEO_SUFFIXES:
        raise InputError(f"{video}: not a video format (expected {', '.join(VIDEO_SUFFIXES)})")
    env = NavigationEnv(
        texture,
        vision,
        render_mode="rgb_array",
        render_eyes=video is not None,
        wheel_actuation=wheel_actuation,
    )
    expert = ExpertPolicy(recovery=RECOVERIES[recovery])
    obs, info = env.reset(seed=seed)
    frames = []
    done = cut = False
    rng = None if noise is None else seeding.rng(seed, "expert_eval/noise")
    steering = 0.0
    while not (done or cut):
        if video is not None:
            frames.append(video_frame(env.render(), obs["left"], obs["right"]))
        command = expert.act(info, obs["collision"])
        if noise is not None and not expert.recovering:
            steering = steering_noise(
                rng, env.steps, noise.amplitude, noise.hold, noise.period, steering
            )
            command = executed_command(command, None, 1.0, steering)
        obs, _, done, cut, info = env.step(command)
    if video is not None:
        frames.append(video_frame(env.render(), obs["left"], obs["right"]))
        write_video(Path(video), frames, env.metadata["render_fps"])
    env.close()
    steps = env.trajectory.frame()
    return EpisodeOutcome(
        seed, bool(done), env.steps, collision_count(steps), env.trajectory.path_length(), steps
    )
