"""Benchmark: what the null wirings cost, per family, at the size a user runs them.

Runs, through Snakemake in ``--workdir`` (resumable: run the same command again), the first
``--draws`` draws of each family of ``connectome.nulls`` as the given presets configure it (the
default: config.yaml plus config/nulls.yaml), with FLYNN's run 0 beside them: each draw's wiring,
its DAgger chain and its evaluations in every condition. It then sums Snakemake's benchmarks
per family and kind of job (wiring, collection, training, evaluation with the merges) and
prints them with FLYNN's own chain as the baseline measured in the same run: a draw's chain
is the same work as FLYNN's on another wiring, so the ratio should be near 1, and a family of K
draws costs K times one draw.

    python benchmarks/nulls_cost.py [--draws 1] [--workdir DIR] [--configfile FILE ...]
        [--json OUT] [--summarise-only]
"""

from __future__ import annotations

import argparse
import csv
import json
import subprocess
import sys
import time
from collections import defaultdict
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src"))

from flynn import config as flynn_config  # noqa: E402
from flynn import roster  # noqa: E402
from flynn.io import write_json  # noqa: E402

KINDS = {
    "make_null_wiring": "wiring",
    "collect_dagger": "collection",
    "train_dagger": "training",
    "evaluate_policy": "evaluation",
    "merge_evaluation": "evaluation",
}


def targets(config: dict, draws: int) -> list[str]:
    """The merged evaluations of FLYNN's run 0 and of the first ``draws`` draws per family."""
    models = [roster.NULL_BASE_MODEL] + [
        roster.null_draw_name(entry["family"], draw)
        for entry in config["connectome"]["nulls"]
        for draw in range(1, min(draws, entry["draws"]) + 1)
    ]
    return [
        f"results/eval/{model}/seed0/{condition}.parquet"
        for model in models
        for condition in config["evaluation"]["conditions"]
    ]


def job_seconds(workdir: Path) -> dict[str, dict[str, float]]:
    """{model or family: {kind: job-seconds}} from the run's benchmark files."""
    totals: dict[str, dict[str, float]] = defaultdict(lambda: defaultdict(float))
    root = workdir / "results/benchmarks"
    for rule, kind in KINDS.items():
        for path in (root / rule).rglob("*.tsv"):
            parts = path.relative_to(root / rule).parts
            owner = parts[0]
            parsed = roster.parse_null_draw(owner)
            if parsed is not None:
                owner = parsed[0]
            elif owner not in (*roster.NULL_FAMILIES, roster.NULL_BASE_MODEL):
                continue
            with path.open() as handle:
                rows = list(csv.DictReader(handle, delimiter="\t"))
            totals[owner][kind] += sum(float(row["s"]) for row in rows)
    return {owner: dict(kinds) for owner, kinds in totals.items()}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--draws", type=int, default=1, help="draws run per family")
    parser.add_argument("--workdir", type=Path, default=REPO / "benchmarks/out/nulls")
    parser.add_argument(
        "--configfile", nargs="+", default=[str(REPO / "config/nulls.yaml")], type=str
    )
    parser.add_argument("--json", type=Path, help="write the summary here too")
    parser.add_argument("--summarise-only", action="store_true")
    args = parser.parse_args(argv)
    config = flynn_config.load(REPO / "config.yaml", *args.configfile)
    started = time.monotonic()
    if not args.summarise_only:
        args.workdir.mkdir(parents=True, exist_ok=True)
        command = [
            sys.executable, "-m", "snakemake", "-s", str(REPO / "workflow/Snakefile"),
            "-d", str(args.workdir), "--cores", "2", *targets(config, args.draws),
            "--configfile", *args.configfile,
        ]  # fmt: skip
        subprocess.run(command, check=True)
    wall = time.monotonic() - started
    seconds = job_seconds(args.workdir)
    baseline = sum(v for k, v in seconds.get(roster.NULL_BASE_MODEL, {}).items() if k != "wiring")
    summary = {
        "draws_per_family": args.draws,
        "wall_s_this_call": round(wall, 1),
        "flynn_chain_job_s": round(baseline, 1),
        "families": {},
    }
    for entry in config["connectome"]["nulls"]:
        family = entry["family"]
        kinds = seconds.get(family, {})
        per_draw = {kind: value / args.draws for kind, value in kinds.items()}
        chain = sum(v for k, v in per_draw.items() if k != "wiring")
        summary["families"][family] = {
            "per_draw_job_s": {k: round(v, 1) for k, v in sorted(per_draw.items())},
            "chain_over_flynn": round(chain / baseline, 3) if baseline else None,
            "configured_draws": entry["draws"],
            "family_job_s_extrapolated": round(sum(per_draw.values()) * entry["draws"], 1),
        }
    print(json.dumps(summary, indent=2))
    if args.json:
        write_json(args.json, summary)
    return 0


if __name__ == "__main__":
    sys.exit(main())
