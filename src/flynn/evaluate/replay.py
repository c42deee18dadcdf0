"""Watch a trained model drive one evaluation episode (``flynn episode --model``).

The episode is driven exactly as its evaluation job drove it: the checkpoint the DAG trained,
the job's own configuration (flynn.jobs), and the whole evaluation shard that holds the
episode stepping together in lockstep, since the batch an episode ran in changes the last bits
of the policy's arithmetic. Run under the run's numerics (``reproducibility``), the filmed
trajectory is then the evaluation's record, step for step; tests/test_tiny_run.py checks it.

Each frame (:class:`FrameLayout`) shows the arena from above with the path so far, the
obstacles, the goal and the touch events; both eyes as the model receives them (the CNNs'
30 x 30 inputs, FLYNN's intensities at its L-neuron columns; a blanked eye is black); the
commanded wheel speeds against the expert's for the same state; and, for the connectome models,
the mean activity of the sensory and descending populations over time.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from flynn import jobs, layout, roster
from flynn.config import null_draws, training_seeds_of
from flynn.errors import FlynnError
from flynn.evaluate.settings import EvaluationSettings, evaluation_settings, shard_settings
from flynn.models import imagenet

# The rule that writes each wiring folder, for the error that names a missing one (a null
# draw's folder is make_null_wiring's).
WIRING_RULES = {
    "fly": "prepare_connectome",
    "smallworld": "make_smallworld",
    "rewired": "make_rewired",
}


@dataclass(frozen=True)
class EpisodePlan:
    """Which evaluation episode to drive, and the files and settings its job used."""

    model: str
    training_seed: int
    iteration: int
    condition: str
    seed: int  # the episode's layout seed (1..evaluation.episodes)
    shard_seeds: tuple[int, ...]  # the seeds of the evaluation shard that holds it
    checkpoint: Path
    wiring: tuple[Path, ...]
    job_config: Mapping[str, Any] = field(repr=False)
    settings: EvaluationSettings = field(repr=False)
    weights: tuple[Path, ...] = ()  # a CNN's ImageNet file, where it starts from one


def _trained_runs(config: Mapping[str, Any], model: str) -> tuple[int, ...]:
    """The training runs of ``model`` this configuration trains (none: it trains no such
    model)."""
    if model in config["dagger"]["models"]:
        return training_seeds_of(config, model)
    draws = {draw.model: draw for draw in null_draws(config)}
    return draws[model].training_seeds if model in draws else ()


def plan_episode(
    config: Mapping[str, Any],
    results: str | Path,
    model: str,
    *,
    training_seed: int | None = None,
    iteration: int | None = None,
    condition: str = "checker",
    seed: int | None = None,
    eval_episode: int | None = None,
    rebuild_hint: str = ".venv/bin/snakemake --cores 2",
) -> EpisodePlan:
    """The episode to drive, from the resolved run configuration and its results folder.

    ``seed``: the layout seed; ``eval_episode``: the N-th evaluation episode (1-based); neither:
    the first. Each mistake is a one-line FlynnError naming the option or the missing file and
    the command that makes it (``rebuild_hint`` and the file as its target)."""
    results = Path(results)
    row = roster.by_name(model)  # a one-line error naming the known models
    runs = _trained_runs(config, model)
    if not runs:
        raise FlynnError(
            f"--model {model}: not trained by this configuration (dagger.models: "
            f"{', '.join(config['dagger']['models'])}; null draws from connectome.nulls)"
        )
    training_seed = runs[0] if training_seed is None else training_seed
    if training_seed not in runs:
        raise FlynnError(
            f"--training-seed {training_seed}: {model} is trained as run(s) "
            f"{', '.join(map(str, runs))} by this configuration"
        )
    iterations = int(config["dagger"]["iterations"])
    iteration = iterations if iteration is None else iteration
    if not 1 <= iteration <= iterations:
        raise FlynnError(f"--iteration {iteration}: expected 1..{iterations} (dagger.iterations)")
    run_settings = evaluation_settings(config)
    if condition not in run_settings.conditions:
        raise FlynnError(
            f"--condition {condition}: expected one of {', '.join(run_settings.conditions)} "
            "(evaluation.conditions)"
        )
    seed = _episode_seed(run_settings.seeds(), seed, eval_episode)
    shard = next(k for k in range(run_settings.shards) if seed in run_settings.shard_seeds(k))
    checkpoint = Path(layout.checkpoint(results, model, training_seed, iteration))
    _require(checkpoint, "train_dagger", rebuild_hint)
    wiring: tuple[Path, ...] = ()
    if row.wiring is not None:
        wiring = tuple(Path(p) for p in layout.wiring_files(results, row.wiring))
        rule = WIRING_RULES.get(row.wiring, "make_null_wiring")
        for path in wiring:
            _require(path, rule, rebuild_hint)
    weights: tuple[Path, ...] = ()
    if not row.is_wired and config["models"]["vision"]["pretrained"] == "imagenet":
        folder = layout.imagenet_folder(results)
        weights = (imagenet.weights_path(roster.base_name(model), folder),)
        _require(weights[0], "download_imagenet_weights", rebuild_hint)
    job_config = jobs.evaluation_job_config(config, model, training_seed)
    settings = shard_settings(job_config, condition, run_settings.state_stride_for(condition))
    return EpisodePlan(
        model,
        training_seed,
        iteration,
        condition,
        int(seed),
        tuple(settings.shard_seeds(shard)),
        checkpoint,
        wiring,
        job_config,
        settings,
        weights,
    )


def _episode_seed(episodes: Sequence[int], seed: int | None, eval_episode: int | None) -> int:
    """The layout seed of ``--seed`` or ``--eval-episode`` (1-based) among the evaluation's
    ``episodes``, else the first; a one-line FlynnError naming the option otherwise."""
    if seed is not None and eval_episode is not None:
        raise FlynnError("--seed and --eval-episode: give one of them")
    if eval_episode is not None:
        if not 1 <= eval_episode <= len(episodes):
            raise FlynnError(
                f"--eval-episode {eval_episode}: expected 1..{len(episodes)} (evaluation.episodes)"
            )
        seed = episodes[eval_episode - 1]
    seed = episodes[0] if seed is None else seed
    if seed not in episodes:
        raise FlynnError(
            f"--seed {seed}: not an evaluation episode (the layout seeds are "
            f"{episodes[0]}..{episodes[-1]}, evaluation.episodes)"
        )
    return seed


def _require(path: Path, rule: str, hint: str) -> None:
    if not path.is_file():
        raise FlynnError(f"{path}: missing (rule {rule} makes it: {hint} {path})")


@dataclass
class EpisodeFilm:
    """What one replayed episode did and showed, step by step (T steps)."""

    plan: EpisodePlan
    success: bool
    trajectory: pd.DataFrame  # the env's record (Trajectory.frame), T + 1 poses
    layout: Any  # flynn.env.arena.Layout
    eyes: list[tuple[np.ndarray, np.ndarray]]  # (left, right) (128, 128) uint8 as delivered
    inputs: list[np.ndarray]  # the model's encoded input (D,) float32 per step
    commands: np.ndarray  # (T, 2) the model's wheel commands
    teacher: np.ndarray  # (T, 2) the expert's for the same state (never executed)
    activity: dict[str, np.ndarray]  # population -> (T,) mean |h| (connectome models)
    # How the encoded input holds the eyes: {"image_side": s} for the CNNs (two s x s images
    # first), {"left": (P_l, 2), "right": (P_r, 2)} column positions for the connectome models.
    eye_input: dict[str, Any]


def replay(plan: EpisodePlan, log: Callable[[str], None] | None = None) -> EpisodeFilm:
    """Drive the planned episode as its evaluation job did (its whole shard in lockstep, one
    thread) and record what it saw and did."""
    import torch

    from flynn.models.checkpoint import policy_for_iteration

    torch.set_num_threads(1)  # the evaluation rule's one thread
    policy = policy_for_iteration(
        plan.model,
        plan.job_config,
        plan.checkpoint,
        [str(p) for p in plan.wiring],
        [str(p) for p in plan.weights],
    )
    (film,) = drive_and_film(policy, plan, list(plan.shard_seeds), [plan.seed], log)
    return film


def drive_and_film(
    policy: Any,
    plan: EpisodePlan,
    batch_seeds: Sequence[int],
    filmed_seeds: Sequence[int],
    log: Callable[[str], None] | None = None,
    blind_twin: bool = True,
) -> list[EpisodeFilm]:
    """Drive ``batch_seeds`` together as an evaluation does, under ``plan``'s condition and
    settings, and film those of ``filmed_seeds`` (each one of them): one film per filmed seed,
    in their order. ``plan`` names the model, run and checkpoint; its ``seed`` is ignored.
    ``blind_twin``: run the policy's blind twin beside it as the evaluation does (it changes no
    command; an exact replay keeps it so that every computation is the evaluation's)."""
    from flynn.expert.policy import ExpertPolicy
    from flynn.lockstep import run_policy_alone

    batch_seeds = list(batch_seeds)
    rows = [batch_seeds.index(seed) for seed in filmed_seeds]
    experts = {row: ExpertPolicy() for row in rows}
    records: dict[int, dict[str, list]] = {
        row: {"eyes": [], "inputs": [], "commands": [], "teacher": [], "activity": {}}
        for row in rows
    }
    population_activity = getattr(policy, "population_activity", None)

    def watch(batch, chosen: np.ndarray) -> None:
        for index in rows:
            if index not in batch.episodes:
                continue
            row = batch.episodes.index(index)
            record = records[index]
            observation = batch.observations[row]
            record["eyes"].append((observation["left"].copy(), observation["right"].copy()))
            record["inputs"].append(batch.compact[row].copy())
            record["commands"].append(np.asarray(chosen[row], dtype=np.float32))
            teacher = experts[index].act(batch.infos[row], observation["collision"])
            record["teacher"].append(np.asarray(teacher, dtype=np.float32))
            if population_activity is not None:
                for name, value in population_activity(row).items():
                    record["activity"].setdefault(name, []).append(value)

    spec = plan.settings.condition(plan.condition)
    rollouts = run_policy_alone(
        policy,
        batch_seeds,
        texture=spec.texture,
        vision=spec.vision,
        max_steps=plan.settings.max_steps,
        state_stride=plan.settings.state_stride_for(plan.condition),
        blind_twin=blind_twin,
        log=log,
        label=f"episode {plan.model} {plan.condition} seed(s) {list(filmed_seeds)}",
        watch=watch,
    )
    films = []
    for seed, index in zip(filmed_seeds, rows, strict=True):
        env, record = rollouts.envs[index], records[index]
        films.append(
            EpisodeFilm(
                replace(plan, seed=int(seed), shard_seeds=tuple(batch_seeds)),
                bool(rollouts.success[index]),
                env.trajectory.frame(),
                env.layout,
                record["eyes"],
                record["inputs"],
                np.asarray(record["commands"], dtype=np.float32).reshape(-1, 2),
                np.asarray(record["teacher"], dtype=np.float32).reshape(-1, 2),
                {name: np.asarray(values) for name, values in record["activity"].items()},
                _eye_input(policy),
            )
        )
    return films


def _eye_input(policy: Any) -> dict[str, Any]:
    if hasattr(policy, "eye_columns"):
        return policy.eye_columns()
    return {"image_side": int(policy.cfg.image_side)}


def evaluation_record(plan: EpisodePlan, results: str | Path) -> pd.DataFrame | None:
    """The evaluation's trajectory of the planned episode (its shard's trajectories file),
    or None where the run has not evaluated it yet."""
    from flynn.evaluate.frames import read_frames

    run = f"{plan.model}/seed{plan.training_seed}/{plan.condition}"
    folder = Path(results) / "eval" / run
    shards = sorted(folder.glob("shard*.trajectories.parquet"))
    if not shards:
        return None
    frames = read_frames(shards)
    return frames[frames["seed"] == plan.seed].reset_index(drop=True)


def trajectory_matches(film: EpisodeFilm, record: pd.DataFrame) -> bool:
    """Whether the film's path is the evaluation's record of the same episode, every step's
    pose as the record stores it (float32)."""
    own = film.trajectory
    if len(own) != len(record):
        return False
    return all(
        np.array_equal(own[key].to_numpy(np.float32), record[key].to_numpy(np.float32))
        for key in ("x", "y", "yaw")
    )
