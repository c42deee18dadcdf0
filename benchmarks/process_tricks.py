"""Benchmark: what each process-level speed setting of a job saves, against a default-run job.

Two process-level settings of a job that are not plain library use were measured here:

1. **No interpreter teardown** (``os._exit(0)`` once every output was written and closed).
   Measured: a fresh process that imports what an evaluation job imports (torch, MuJoCo with
   its render context, flynn's environment and policies) and ends normally, against the same
   process ending through ``os._exit``. It saved 0.84 s per job, 1.0 % of the default run's
   median training job, and was removed: jobs end normally.
2. **torch's deterministic switch without the compiler import**
   (``flynn.numerics.deterministic_algorithms``): ``torch.use_deterministic_algorithms(True)``
   imports ``torch._inductor``. Measured: a fresh process that imports torch and sets the
   switch the public way, against the same through flynn's call. It saves 4.0 s per job (4.7 %
   of the median training job) and stays.

The numbers are ``docs/reference/benchmarks/process-tricks.json``.

The other two job settings of that kind are per-step, not per-process, and have benchmarks
of their own: the NaN fill of new tensors that deterministic mode would write
(``benchmarks/hot_paths.py``) and freed memory kept in the process (``flynn.jobrun.allocator``,
``benchmarks/policies.py``).

Each gain is set against the median job of the rules it applies to in the default run, from
the job-seconds of a reference run (``--reference``, a run.json with ``job_seconds_per_rule``)
and the number of jobs per rule of the default DAG (its dry run). A setting whose gain is under
``--floor-percent`` of such a job is a candidate for removal.

    python benchmarks/process_tricks.py [--repeats 5]
        [--reference docs/reference/runs/default-and-controls-1c0a9ad/run.json]
        [--json docs/reference/benchmarks/process-tricks.json]

Medians of fresh processes; about 3 minutes on 2 cores. Run it on a quiet machine.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src"))

DEFAULT_REFERENCE = REPO / "docs/reference/runs/default/run.json"
# The rules whose jobs load torch and MuJoCo: those where teardown and the deterministic
# switch cost most.
TORCH_RULES = ("collect_dagger", "train_dagger", "evaluate_policy", "film_examples")

_IMPORTS = """
import os, sys, time
started = time.perf_counter()
import torch
from flynn.env.robot_env import NavigationEnv
import flynn.models.registry  # the policies, as a job loads them
env = NavigationEnv("checker", "full", max_steps=5)
env.reset(seed=1)
env.step([0.0, 0.0])
print(f"ready {time.perf_counter() - started:.3f}", flush=True)
if sys.argv[1] == "exit":
    os._exit(0)
"""

_SWITCH = """
import sys, time
import torch
started = time.perf_counter()
if sys.argv[1] == "public":
    torch.use_deterministic_algorithms(True)
else:
    from flynn import numerics
    numerics.deterministic_algorithms(torch, warn_only=False, fill_uninitialized_memory=False)
print(f"switched {time.perf_counter() - started:.3f}", flush=True)
"""


def _environment() -> dict[str, str]:
    from flynn import numerics

    environ = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    numerics.apply("portable", environ)
    return environ


def _paired_walls(script: str, a: str, b: str, repeats: int) -> tuple[float, float]:
    """Median wall seconds of ``script`` run with argument ``a`` and with ``b`` in fresh
    processes, the two interleaved after one warm-up of each (so that the page cache and the
    machine's load drift alike for both)."""
    walls: dict[str, list[float]] = {a: [], b: []}
    for round_ in range(repeats + 1):
        for arg in (a, b):
            started = time.perf_counter()
            subprocess.run(
                [sys.executable, "-c", script, arg],
                env=_environment(),
                check=True,
                capture_output=True,
            )
            if round_:
                walls[arg].append(time.perf_counter() - started)
    return statistics.median(walls[a]), statistics.median(walls[b])


def _median_job_seconds(reference: Path) -> dict[str, float]:
    """Seconds of a median job of each rule in the default run: the reference run's
    job-seconds of the rule over its number of jobs in the default DAG."""
    from flynn import rerun

    record = json.loads(reference.read_text())
    per_rule = record["default"]["job_seconds_per_rule"]
    jobs = rerun.parse_plan(
        rerun.dry_run(rerun.plan_command(["-s", str(REPO / "workflow/Snakefile"), "-d", "/tmp"]))
    )
    counts = Counter(job.rule for job in jobs)
    seconds = {}
    for rule, value in per_rule.items():
        total = sum(value.values()) if isinstance(value, dict) else float(value)
        if counts.get(rule):
            seconds[rule] = total / counts[rule]
    return seconds


def measure(repeats: int, reference: Path) -> dict:
    """Each setting's gain in seconds per job, and as a percentage of the median job of the
    rules it applies to."""
    normal, exited = _paired_walls(_IMPORTS, "normal", "exit", repeats)
    public, flynns = _paired_walls(_SWITCH, "public", "flynn", repeats)
    teardown, switch = normal - exited, public - flynns
    jobs = _median_job_seconds(reference)
    rows = {
        "exit_without_teardown": {"seconds_per_job": teardown, "rules": list(TORCH_RULES)},
        "deterministic_switch_without_compiler": {
            "seconds_per_job": switch,
            "rules": list(TORCH_RULES),
        },
    }
    for row in rows.values():
        shares = [100 * row["seconds_per_job"] / jobs[r] for r in row["rules"] if r in jobs]
        row["percent_of_median_job"] = min(shares) if shares else None
    return {
        "repeats": repeats,
        "job_seconds_reference": str(reference.relative_to(REPO))
        if reference.is_relative_to(REPO)
        else str(reference),
        "median_job_seconds": jobs,
        **rows,
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--reference", type=Path, default=DEFAULT_REFERENCE)
    parser.add_argument("--floor-percent", type=float, default=2.0)
    parser.add_argument("--json", type=Path, help="write the reference record (flynn docs)")
    args = parser.parse_args()
    result = measure(args.repeats, args.reference)
    for name in ("exit_without_teardown", "deterministic_switch_without_compiler"):
        row = result[name]
        share = row["percent_of_median_job"]
        verdict = "keep" if share is not None and share >= args.floor_percent else "remove"
        print(
            f"{name}: {row['seconds_per_job']:+.2f} s per job, "
            f"{share if share is None else round(share, 1)} % of the smallest median job of "
            f"{', '.join(row['rules'])} ({verdict} at {args.floor_percent} %)"
        )
    if args.json:
        from flynn.provenance import published

        header = published.reference_header(REPO, command=" ".join(["python", *sys.argv]))
        published.write_reference(
            args.json, header, {**result, "floor_percent": args.floor_percent}
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
