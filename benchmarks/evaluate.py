"""Benchmark: batched lockstep evaluation vs one episode at a time (same process, same run).

Both modes drive the same untrained policy over the same layouts with rendering, physics and
the policy in the loop, exactly as the ``evaluate`` rule does (one torch thread, like the rule).
Reports episodes/s and steps/s per mode, the speed-up (target >= 3x for the connectome
models), and checks that both modes produce identical trajectories.

    python benchmarks/evaluate.py [--neurons 139255] [--episodes 16] [--max-steps 150]
        [--models flynn smallworld] [--json OUT]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from _measure import full_size_fly

from flynn import roster

TARGET_SPEEDUP = 3.0


def _wirings(folder: Path, neurons: int, models: list[str]) -> Path:
    """results/connectome-like root with the fly (and, if asked, smallworld and rewired)
    wiring."""
    from flynn import config
    from flynn.connectome import rewired, smallworld
    from flynn.connectome.wiring import write_prepared
    from flynn.io import read_connectome

    degree = 38.4 if neurons > 50_000 else 24.0
    fly = full_size_fly(folder, neurons, degree)
    if "smallworld" in models:
        resolved = config.resolve({}, config.load_schema())
        cfg = config.smallworld_config(resolved)
        wiring = smallworld.build(read_connectome(fly), cfg, log=lambda _: None)
        write_prepared(wiring, folder / "smallworld", cfg.spectral_radius)
    if "rewired" in models:
        cfg = config.rewired_config(config.resolve({}, config.load_schema()))
        wiring = rewired.build(read_connectome(fly), cfg, log=lambda _: None)
        write_prepared(wiring, folder / "rewired", cfg.spectral_radius)
    return folder


def _run(policy, seeds: list[int], max_steps: int, lockstep: bool) -> tuple[float, list]:
    """Seconds for the episodes of ``seeds`` and their finished envs."""
    from flynn.lockstep import run_policy_alone

    def episodes(batch: list[int]) -> list:
        return run_policy_alone(
            policy, batch, texture="checker", vision="full", max_steps=max_steps
        ).envs

    started = time.perf_counter()
    envs = episodes(seeds) if lockstep else [episodes([s])[0] for s in seeds]
    return time.perf_counter() - started, envs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--neurons", type=int, default=139_255)
    parser.add_argument("--episodes", type=int, default=16)
    parser.add_argument("--max-steps", type=int, default=150)
    parser.add_argument(
        "--models",
        nargs="+",
        default=["flynn", "smallworld"],
        choices=roster.by_family(),
    )
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()

    import numpy as np
    import torch

    from flynn import config
    from flynn.models.registry import build_policy

    torch.set_num_threads(1)
    resolved = config.resolve({}, config.load_schema())
    seeds = list(range(1, args.episodes + 1))
    result = {
        "neurons": args.neurons,
        "episodes": args.episodes,
        "max_steps": args.max_steps,
        "torch_threads": 1,
        "models": {},
    }
    with tempfile.TemporaryDirectory() as tmp:
        root = _wirings(Path(tmp), args.neurons, args.models)
        for name in args.models:
            policy = build_policy(name, resolved, connectome_root=root)
            _run(policy, seeds[:1], 5, lockstep=True)  # warm-up (first render context, caches)
            figures = {}
            outcomes = {}
            for mode, lockstep in (("one_at_a_time", False), ("lockstep", True)):
                seconds, outcomes[mode] = _run(policy, seeds, args.max_steps, lockstep)
                steps = sum(env.steps for env in outcomes[mode])
                figures[mode] = {
                    "seconds": round(seconds, 2),
                    "episodes_per_s": round(len(seeds) / seconds, 3),
                    "steps_per_s": round(steps / seconds, 1),
                }
            same = all(
                np.allclose(
                    a.trajectory.frame()[["x", "y", "yaw"]], b.trajectory.frame()[["x", "y", "yaw"]]
                )
                for a, b in zip(outcomes["lockstep"], outcomes["one_at_a_time"], strict=True)
            )
            speedup = figures["one_at_a_time"]["seconds"] / figures["lockstep"]["seconds"]
            figures.update(
                speedup=round(speedup, 2),
                identical_trajectories=bool(same),
                meets_target=bool(speedup >= TARGET_SPEEDUP),
            )
            result["models"][name] = figures
            print(name, json.dumps(figures), flush=True)
    result["target_speedup"] = TARGET_SPEEDUP
    if args.json:
        args.json.write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
