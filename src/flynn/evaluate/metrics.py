"""Per-episode metrics of the paper's Table 1: success, SPL, duration, collision events."""

from __future__ import annotations

import numpy as np
import pandas as pd

from flynn.config import schema_defaults
from flynn.env import arena
from flynn.env.optimal_path import shortest_path_length

EPISODE_COLUMNS = (
    "seed",
    "success",
    "steps",
    "duration_s",
    "path_length",
    "optimal_length",
    "spl",
    "collisions",
    "first_collision_step",
    "min_clearance",
    # Beyond the paper: what its explanations of the collision counts rest on (stall_and_recovery).
    "stalled",
    "ends_stalled",
    "collisions_recovered",
    "recovery_time_s",
)
# A stall is the authors' rule for ending an episode early (docs/sources.md#c10): the robot
# moves less than 2 mm in each of 50 consecutive steps while its command asks for a linear speed
# above 0.05 of theirs (0.05 / 0.7 of this project's wheel unit, 0.089 m/s).
STALL_STEPS = 50
STALL_MOVE = 0.002  # m per step
STALL_COMMAND = 0.05 / 0.7  # mean wheel command (1 = 1.25 m/s)
# A collision is recovered when the robot gets this far from where the contact began before
# the next contact or the episode's end: a robot's length and more, so a bounce or a pivot on
# the spot is not one.
RECOVERY_DISTANCE = 0.5  # m
# Beside them, from the policy's blind twin (flynn.lockstep.run_policy_alone): per step, the
# mean over the wheels of |command - the command with both eyes blanked| and of |command|.
VISION_COLUMNS = ("vision_change", "command_magnitude")


def vision_use(episodes: pd.DataFrame) -> float:
    """How much the commands depend on vision over ``episodes`` (rows of one model and
    condition): the mean absolute change of the command when both eyes are blanked, over the
    mean absolute command, both over all their steps. 0: blanking the eyes changes nothing;
    1: as large a change as the command itself (the blanked command is zero, say); above 1:
    without sight the policy drives harder or the other way. NaN when it never moved."""
    steps = episodes["steps"].to_numpy(dtype=float)
    change = float((episodes["vision_change"].to_numpy(dtype=float) * steps).sum())
    magnitude = float((episodes["command_magnitude"].to_numpy(dtype=float) * steps).sum())
    return change / magnitude if magnitude > 0 else float("nan")


def collision_events(touch: np.ndarray, merge_gap: int) -> np.ndarray:
    """First step of each collision event: steps with a touch flag set, where contacts fewer
    than ``merge_gap`` steps after the previous contact belong to the same event.

    touch: (T,) or (T, 2) booleans (left, right bristles)."""
    touch = np.asarray(touch, dtype=bool)
    hit = np.flatnonzero(touch.any(axis=1) if touch.ndim == 2 else touch)
    if hit.size == 0:
        return hit
    starts = np.concatenate([[True], np.diff(hit) >= merge_gap])
    return hit[starts]


def stall_runs(steps: pd.DataFrame) -> np.ndarray:
    """(K, 2) [first, end) step ranges of the stalls in a trajectory frame (columns x, y,
    command_left, command_right): at least STALL_STEPS consecutive steps that each move the
    robot less than STALL_MOVE while the mean wheel command exceeds STALL_COMMAND in size. A
    step's move is to the next step's pose, so the last step has none and never counts."""
    xy = steps[["x", "y"]].to_numpy(dtype=np.float64)
    command = steps[["command_left", "command_right"]].to_numpy(dtype=np.float64).mean(axis=1)
    moved = np.hypot(*np.diff(xy, axis=0).T) if len(xy) > 1 else np.zeros(0)
    stuck = (moved < STALL_MOVE) & (np.abs(command[:-1]) > STALL_COMMAND)
    edges = np.diff(np.concatenate([[0], stuck.astype(np.int8), [0]]))
    first, end = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    long = end - first >= STALL_STEPS
    return np.stack([first[long], end[long]], axis=1)


def stall_and_recovery(steps: pd.DataFrame, merge_gap: int) -> dict[str, float | int | bool]:
    """The episode's stalls (:func:`stall_runs`) and its recovered collisions.

    ``stalled``: any stall; ``ends_stalled``: a stall runs into the last step that has a move
    (the episode ended stuck); ``collisions_recovered``: collision events (:func:`collision_events`)
    after which the robot gets RECOVERY_DISTANCE from where the event began before the next
    event or the end; ``recovery_time_s``: their mean time to get that far (NaN with none)."""
    runs = stall_runs(steps)
    moves = max(len(steps) - 1, 0)
    touch = steps[["collision_left", "collision_right"]].to_numpy(dtype=bool)
    events = collision_events(touch, merge_gap)
    xy = steps[["x", "y"]].to_numpy(dtype=np.float64)
    times = []
    for k, start in enumerate(events):
        stop = events[k + 1] if k + 1 < len(events) else len(xy)
        away = np.hypot(*(xy[start:stop] - xy[start]).T) >= RECOVERY_DISTANCE
        if away.any():
            times.append(int(np.argmax(away)) * arena.CONTROL_DT)
    return {
        "stalled": bool(len(runs)),
        "ends_stalled": bool(len(runs)) and int(runs[-1, 1]) == moves,
        "collisions_recovered": len(times),
        "recovery_time_s": float(np.mean(times)) if times else float("nan"),
    }


def collision_count(steps: pd.DataFrame, merge_gap: int | None = None) -> int:
    """Collision events in a trajectory frame (columns collision_left, collision_right).

    ``merge_gap`` None: the schema's ``evaluation.collision_merge_steps``, for the expert's
    episodes (``flynn episode``, ``flynn expert-eval``), which run outside any configured run."""
    if merge_gap is None:
        merge_gap = int(schema_defaults()["evaluation"]["collision_merge_steps"])
    touch = steps[["collision_left", "collision_right"]].to_numpy(dtype=bool)
    return int(collision_events(touch, merge_gap).size)


def spl(success: bool, optimal_length: float, path_length: float) -> float:
    """Success weighted by path length (Anderson et al. 2018): S * L / max(L, P), in [0, 1].

    An unreachable goal (L = inf) or a start inside the goal region (L = 0) gives 0 and 1 for
    a success respectively, never NaN."""
    if not success:
        return 0.0
    if not np.isfinite(optimal_length):
        return 0.0
    if optimal_length <= 0.0:
        return 1.0
    return float(optimal_length / max(optimal_length, path_length))


def episode_metrics(
    seed: int, success: bool, steps: pd.DataFrame, path_length: float, merge_gap: int
) -> dict[str, float | int | bool]:
    """One Table 1 row for an episode on layout ``seed`` (trajectory frame ``steps``);
    contacts fewer than ``merge_gap`` steps apart are one collision (:func:`collision_events`)."""
    layout = arena.sample_layout(seed)
    optimal = shortest_path_length(layout.start, layout.goal, layout.obstacles)
    touch = steps[["collision_left", "collision_right"]].to_numpy(dtype=bool)
    events = collision_events(touch, merge_gap)
    return {
        "seed": int(seed),
        "success": bool(success),
        "steps": len(steps),
        "duration_s": len(steps) * arena.CONTROL_DT,
        "path_length": float(path_length),
        "optimal_length": float(optimal),
        "spl": spl(success, optimal, path_length),
        "collisions": int(events.size),
        "first_collision_step": int(events[0]) if events.size else -1,
        # The env raises past arena.MAX_PENETRATION; this keeps the margin on record.
        "min_clearance": float(steps["clearance"].min()) if len(steps) else float("inf"),
        **stall_and_recovery(steps, merge_gap),
    }
