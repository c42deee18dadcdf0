"""How good is the teacher (``flynn expert-eval``): success, collisions and SPL of the expert over
random layouts."""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Iterable

import numpy as np

from flynn.env.arena import check_actuation, sample_layout
from flynn.env.optimal_path import shortest_path_length
from flynn.evaluate.expert_episode import SteeringNoise, run_expert_episode


def evaluate_expert(
    seeds: Iterable[int],
    log: Callable[[str], None] = print,
    wheel_actuation: str | None = None,
    recovery: str = "authors",
    noise: SteeringNoise | None = None,
) -> dict:
    """Run the expert (no rendering) on each layout seed; success rate, collisions, SPL.
    ``wheel_actuation``: the env's (None: the arena's default); ``recovery`` and ``noise`` as
    :func:`run_expert_episode` takes them."""
    seeds = list(seeds)
    started = time.monotonic()
    rows = []
    for k, seed in enumerate(seeds, start=1):
        result = run_expert_episode(
            seed, wheel_actuation=wheel_actuation, recovery=recovery, noise=noise
        )
        layout = sample_layout(seed)
        optimal = shortest_path_length(layout.start, layout.goal, layout.obstacles)
        spl = float(result.success) * optimal / max(optimal, result.path_length)
        clearance = float(result.trajectory["clearance"].min())
        rows.append((seed, result.success, result.collisions, result.steps, spl, clearance))
        if k % 20 == 0 or k == len(seeds):
            elapsed = time.monotonic() - started
            eta = elapsed / k * (len(seeds) - k)
            done = sum(r[1] for r in rows)
            rate = sum(r[3] for r in rows) / elapsed
            log(
                f"expert: {k}/{len(seeds)} episodes, {done} successes, {rate:.0f} steps/s, "
                f"ETA {eta:.0f} s"
            )
    success = np.array([r[1] for r in rows], dtype=bool)
    collisions = np.array([r[2] for r in rows], dtype=float)
    # The recovery's share: how the episodes that met an obstacle ended.
    collided = collisions > 0
    return {
        "episodes": len(rows),
        "seeds": [seeds[0], seeds[-1]] if seeds else [],
        "success_rate": float(success.mean()),
        "collisions_per_episode": float(collisions.mean()),
        "episodes_with_collision": int((collisions > 0).sum()),
        "mean_steps": float(np.mean([r[3] for r in rows])),
        "mean_spl": float(np.mean([r[4] for r in rows])),
        # Closest the robot's disc came to an obstacle or wall surface (m; < 0 = contact).
        "min_clearance": float(min(r[5] for r in rows)),
        "failed_seeds": [r[0] for r in rows if not r[1]],
        "success_rate_with_collision": float(success[collided].mean()) if collided.any() else None,
        "collisions_per_colliding_episode": (
            float(collisions[collided].mean()) if collided.any() else None
        ),
        "wheel_actuation": check_actuation(wheel_actuation),
        "recovery": recovery,
        "noise": None if noise is None else dataclasses.asdict(noise),
    }
