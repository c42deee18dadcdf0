"""Benchmark: learning curves of every model at several equal training budgets.

For each budget (chunks per iteration, the same for every model; each family keeps its batch
of ``batch_chunks`` and its chunk length, so the budget sets ``train_steps``) this runs the
default run's DAgger chains and the checkerboard evaluation through Snakemake, in a folder of
its own (``<workdir>/budget-<N>/``, resumable: run the same command again), and records per
model

* held-out success after every iteration (``validation.json``; iteration 0 is the untrained
  model), with its Wilson interval;
* checkerboard success of the last checkpoint (the evaluation's episodes) with its interval;
* job-seconds (wall) and CPU-seconds of collection, training (with its validation) and the
  checkerboard evaluation (Snakemake's benchmarks).

Each budget's numbers go to ``budget-<N>/summary.json``; all of them to
``<workdir>/learning_curves.csv`` and ``results/figures/learning_curves.pdf`` (``--figure``).
From them the script names the budget that brings the most models to within
``--parity-points`` of the best model on the checkerboard among the budgets whose whole
default DAG is estimated to fit ``--wall-limit-minutes`` (45, the speed target of the default
DAG at one equal budget) on two cores. The estimate: measured CPU-seconds of collection and
training at that budget, plus five times the checkerboard evaluation for the five conditions,
plus the rest of the DAG as the published default run measured it (``--rest-from``), over the
cores that run kept busy. Only a run of the default DAG itself measures
its wall time; the estimate picks which budget to run.

    python benchmarks/learning_curves.py [--budgets 640 1280 2560] [--workdir DIR]
        [--summarise-only | --resummarise] [--figure PDF] [--json OUT]
        [--publish docs/reference/benchmarks/learning-curves.json [--run-repo CHECKOUT]]

A budget's wall time adds the Snakemake calls that worked on it (a stopped run goes on where
it was when the command is typed again); where a call went unrecorded (it was stopped, or
came before calls were counted) the wall time is unknown and the CPU-seconds are the measure.
``--publish`` writes the reference record that ``flynn docs`` turns into the table of
docs/training.md.

About 27 min (640), 41 min (1,280) and 70 min (2,560) on 2 cores.
"""

from __future__ import annotations

import argparse
import csv
import json
import re
import subprocess
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import NamedTuple

import yaml

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src"))

from flynn import config as flynn_config  # noqa: E402
from flynn.analysis.results import PARITY_POINTS  # noqa: E402
from flynn.config import family_value, model_family  # noqa: E402
from flynn.evaluate.stats import wilson_interval  # noqa: E402
from flynn.io import atomic_path, write_text  # noqa: E402

CONFIDENCE = 0.95
# Snakemake writes this line once per call at its start: how many calls made a budget's files.
CALL_LINE = "Building DAG of jobs"
# The published default run the estimate takes the rest of the DAG from.
DEFAULT_RUN_RECORD = REPO / "docs/reference/runs/default/run.json"
# The speed target of the default DAG at one equal budget: 45 minutes of wall time on two cores.
WALL_LIMIT_MINUTES = 45.0
CHAIN_RULES = ("collect_dagger", "train_dagger", "evaluate_policy")


class RestOfDag(NamedTuple):
    """What the default DAG runs besides the DAgger chains and the evaluations (PCA, films,
    merges, Table 1, the figures, provenance, the connectome stage), in job-seconds, and how
    many cores the run kept busy (its job-seconds over its wall time)."""

    seconds: float
    cores: float


def rest_of_dag(record_path: Path) -> RestOfDag:
    """:class:`RestOfDag` of a published default run's record (its ``default`` part)."""
    record = json.loads(record_path.read_text())
    run = record.get("default") or record["run"]
    chains = sum(run["job_seconds_per_rule"].get(rule, 0.0) for rule in CHAIN_RULES)
    return RestOfDag(run["job_seconds"] - chains, run["job_seconds"] / run["wall_s"])


def default_config() -> dict:
    """The default run's resolved configuration (config.yaml over the schema)."""
    return flynn_config.resolve(
        yaml.safe_load((REPO / "config.yaml").read_text()), flynn_config.load_schema()
    )


def budget_overlay(resolved: Mapping, budget: int) -> dict:
    """The overlay that trains every model on ``budget`` chunks per iteration: each family's
    ``train_steps`` = budget / its ``batch_chunks``."""
    dagger = resolved["dagger"]
    overlay: dict = {"dagger": {"unequal_budgets": False}}
    for family in flynn_config.FAMILIES:
        batch = int(family_value(dagger, family, "batch_chunks"))
        if budget % batch:
            raise SystemExit(
                f"--budgets: {budget} chunks is not a whole number of {family} batches "
                f"of {batch} chunks"
            )
        overlay["dagger"][family] = {"train_steps": budget // batch, "batch_chunks": batch}
    return overlay


def targets(resolved: Mapping) -> list[str]:
    """What Snakemake makes per budget: every model's last checkpoint (and with it every
    iteration's validation) and its checkerboard evaluation."""
    seed = resolved["dagger"]["training_seeds"][0]
    final = resolved["dagger"]["iterations"]
    return [
        path
        for model in resolved["dagger"]["models"]
        for path in (
            f"results/models/{model}/seed{seed}/iter{final}/validation.json",
            f"results/eval/{model}/seed{seed}/checker.parquet",
        )
    ]


def run_budget(folder: Path, resolved: Mapping, budget: int, cores: int) -> float:
    """Run (or finish) one budget's chains in ``folder``; returns the wall seconds of this call."""
    folder.mkdir(parents=True, exist_ok=True)
    overlay = folder / "budget.yaml"
    write_text(overlay, yaml.safe_dump(budget_overlay(resolved, budget), sort_keys=True))
    command = [
        sys.executable, "-m", "snakemake", "-s",
        str(REPO / "workflow/Snakefile"), "-d", str(folder),
        "--cores", str(cores), "--configfile", str(overlay), "--", *targets(resolved),
    ]  # fmt: skip
    start = time.perf_counter()
    with open(folder / "snakemake.log", "a") as log:
        done = subprocess.run(command, stdout=log, stderr=subprocess.STDOUT)
    if done.returncode != 0:
        raise SystemExit(f"budget {budget}: Snakemake failed, see {folder / 'snakemake.log'}")
    return time.perf_counter() - start


def _job_seconds(folder: Path) -> dict[str, float]:
    """Wall seconds of every finished job (Snakemake's benchmarks), by file name relative to
    results/benchmarks."""
    seconds = {}
    root = folder / "results/benchmarks"
    for path in sorted(root.rglob("*.tsv")):
        with open(path, newline="") as stream:
            row = list(csv.DictReader(stream, delimiter="\t"))[-1]
        seconds[str(path.relative_to(root))] = float(row["s"])
    return seconds


CPU_LINE = re.compile(r"rule \w+ done in [\d.]+ s, ([\d.]+) CPU-s")


def _cpu_seconds(folder: Path) -> dict[str, float]:
    """CPU-seconds of every finished job, from the last line its log ends with
    (flynn.jobrun.rulekit), by log name relative to results/logs; jobs whose logs predate that
    line are left out."""
    seconds = {}
    root = folder / "results/logs"
    for path in sorted(root.rglob("*.log")):
        found = CPU_LINE.findall(path.read_text())
        if found:
            seconds[str(path.relative_to(root))] = float(found[-1])
    return seconds


def _rule_seconds(jobs: Mapping[str, float], rule: str, model: str) -> float:
    return sum(s for name, s in jobs.items() if name.startswith(f"{rule}/{model}/"))


def _all_logged(jobs: Mapping[str, float], cpu: Mapping[str, float], model: str) -> bool:
    """Whether every job of ``model`` that has a benchmark also logged its CPU-seconds."""
    own = [name for name in jobs if f"/{model}/" in f"/{name}"]
    return all(name.removesuffix(".tsv") + ".log" in cpu for name in own)


def _per_rule(jobs: Mapping[str, float], model: str) -> dict[str, float]:
    return {
        "collect": _rule_seconds(jobs, "collect_dagger", model),
        "train": _rule_seconds(jobs, "train_dagger", model),
        "evaluate_checker": _rule_seconds(jobs, "evaluate_policy", model),
    }


def summarise_budget(
    folder: Path, resolved: Mapping, budget: int, wall_seconds: float | None
) -> dict:
    """The numbers of one finished budget (see the module docstring)."""
    import pandas as pd

    seed = resolved["dagger"]["training_seeds"][0]
    jobs, cpu = _job_seconds(folder), _cpu_seconds(folder)
    overlay = budget_overlay(resolved, budget)
    models = {}
    for model in resolved["dagger"]["models"]:
        run = folder / f"results/models/{model}/seed{seed}"
        held_out = []
        for iteration in range(1, resolved["dagger"]["iterations"] + 1):
            validation = json.loads((run / f"iter{iteration}/validation.json").read_text())
            if iteration == 1:
                held_out.append(_held_out(validation, "success_before"))
            held_out.append(_held_out(validation, "success_after"))
        episodes = pd.read_parquet(folder / f"results/eval/{model}/seed{seed}/checker.parquet")
        family = model_family(model)
        models[model] = {
            "family": family,
            "train_steps": overlay["dagger"][family]["train_steps"],
            "held_out": held_out,
            "checker": _rate(
                {"successes": int(episodes["success"].sum()), "episodes": len(episodes)}
            ),
            "job_seconds": _per_rule(jobs, model),
            # Only where every job of the model logged its CPU time.
            "cpu_seconds": _per_rule(cpu, model) if _all_logged(jobs, cpu, model) else None,
        }
    return {
        "budget": budget,
        "wall_seconds": wall_seconds,
        "snakemake_calls": snakemake_calls(folder),
        "models": models,
    }


def snakemake_calls(folder: Path) -> int:
    """How many Snakemake calls worked on a budget's folder (its snakemake.log)."""
    log = folder / "snakemake.log"
    return log.read_text(errors="replace").count(CALL_LINE) if log.exists() else 0


def budget_wall(previous: Mapping | None, call_seconds: float | None, calls: int) -> float | None:
    """A budget's wall seconds over every Snakemake call that worked on it: the previous
    summary's plus this call's (``call_seconds``, None where nothing ran now) where that
    summary covered every call so far; None (unknown) where it did not, as for a summary
    written before calls were counted, or by a call that was stopped."""
    earlier_calls = calls - (call_seconds is not None)
    # A summary is written at the end of a call that finished: one that did not count calls
    # covers every call only where there was one call in all.
    recorded = (
        None if previous is None else previous.get("snakemake_calls", 1 if calls == 1 else None)
    )
    if earlier_calls == 0:
        earlier = 0.0
    elif previous is not None and recorded == earlier_calls:
        earlier = previous.get("wall_seconds")
    else:
        earlier = None
    if earlier is None:
        return None
    return earlier + (call_seconds or 0.0)


def _held_out(validation: Mapping, key: str) -> dict:
    """A rate of validation.json (``success_before``: the untrained model, iteration 1 only;
    ``success_after``) as successes of its held-out layouts."""
    episodes = len(validation["validation_seeds"])
    return _rate({"successes": round(validation[key] * episodes), "episodes": episodes})


def _rate(record: Mapping) -> dict:
    """``{"successes", "episodes"}`` with its rate and Wilson interval added."""
    successes, trials = int(record["successes"]), int(record["episodes"])
    low, high = wilson_interval(successes, trials, CONFIDENCE)
    return {
        "successes": successes,
        "episodes": trials,
        "rate": successes / trials,
        "low": low,
        "high": high,
    }


def estimated_dag_minutes(summary: Mapping, rest: RestOfDag) -> float:
    """The whole default DAG's wall time at this budget, estimated (module docstring)."""
    work = rest.seconds
    for model in summary["models"].values():
        # CPU-seconds where recorded: one-thread jobs that shared the cores with other work
        # took longer on the clock, not on the CPU.
        seconds = model.get("cpu_seconds") or model["job_seconds"]
        work += seconds["collect"] + seconds["train"] + 5 * seconds["evaluate_checker"]
    return work / rest.cores / 60


def models_at_parity(summary: Mapping, points: float) -> list[str]:
    """Models whose checkerboard success is within ``points`` (percentage points) of the best
    (Table 1's caption names the others by the same rule)."""
    from flynn.analysis.results import models_below_parity

    rates = {m: v["checker"]["rate"] for m, v in summary["models"].items()}
    below = models_below_parity(rates, points)
    return [m for m in rates if m not in below]


def choose_budget(
    summaries: Sequence[Mapping], points: float, wall_limit_minutes: float, rest: RestOfDag
) -> dict | None:
    """The budget with the most models at parity among those estimated within the wall limit
    (ties: the smaller budget); None when no budget fits."""
    fitting = [s for s in summaries if estimated_dag_minutes(s, rest) <= wall_limit_minutes]
    if not fitting:
        return None
    best = max(fitting, key=lambda s: (len(models_at_parity(s, points)), -s["budget"]))
    return {
        "budget": best["budget"],
        "at_parity": models_at_parity(best, points),
        "below_parity": sorted(set(best["models"]) - set(models_at_parity(best, points))),
        "estimated_dag_minutes": estimated_dag_minutes(best, rest),
    }


def rows(summaries: Sequence[Mapping]) -> list[dict]:
    """One row per (budget, model, iteration) for the CSV; iteration 'checker' is the final
    evaluation."""
    table = []
    for summary in summaries:
        for model, values in summary["models"].items():
            seconds = values["job_seconds"]
            common = {
                "budget": summary["budget"],
                "model": model,
                "train_steps": values["train_steps"],
                "collect_s": round(seconds["collect"], 1),
                "train_s": round(seconds["train"], 1),
                "evaluate_checker_s": round(seconds["evaluate_checker"], 1),
            }
            points = [(str(i), r) for i, r in enumerate(values["held_out"])]
            for label, rate in [*points, ("checker", values["checker"])]:
                table.append(
                    {
                        **common,
                        "iteration": label,
                        **{k: rate[k] for k in ("successes", "episodes", "rate", "low", "high")},
                    }
                )
    return table


def learning_curve_figure(summaries: Sequence[Mapping], labels: Mapping[str, str]):
    """Held-out success per iteration (one panel per model, one line per budget), checkerboard
    success against budget, and job-seconds against budget."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    models = list(summaries[0]["models"])
    budgets = [s["budget"] for s in summaries]
    figure, axes = plt.subplots(1, len(models) + 2, figsize=(3.0 * (len(models) + 2), 3.0))
    for ax, model in zip(axes, models, strict=False):
        for summary in summaries:
            held = summary["models"][model]["held_out"]
            x = range(len(held))
            rate = [r["rate"] for r in held]
            ax.plot(x, rate, marker="o", label=f"{summary['budget']:,}")
            ax.fill_between(x, [r["low"] for r in held], [r["high"] for r in held], alpha=0.15)
        ax.set_title(labels.get(model, model))
        ax.set_xlabel("DAgger iteration")
        ax.set_ylim(-0.02, 1.02)
    axes[0].set_ylabel("held-out success")
    axes[0].legend(title="chunks / iteration", fontsize=7)
    checker, cost = axes[-2], axes[-1]
    for model in models:
        rates = [s["models"][model]["checker"] for s in summaries]
        rate = [r["rate"] for r in rates]
        error = [
            [a - r["low"] for a, r in zip(rate, rates, strict=True)],
            [r["high"] - a for a, r in zip(rate, rates, strict=True)],
        ]
        checker.errorbar(
            budgets, rate, yerr=error, marker="o", capsize=3, label=labels.get(model, model)
        )
        seconds = [
            s["models"][model]["job_seconds"]["collect"]
            + s["models"][model]["job_seconds"]["train"]
            for s in summaries
        ]
        cost.plot(budgets, seconds, marker="o", label=labels.get(model, model))
    checker.set(xscale="log", xlabel="chunks per iteration", ylabel="checkerboard success")
    checker.set_title("last checkpoint")
    checker.set_ylim(-0.02, 1.02)
    cost.set(xscale="log", xlabel="chunks per iteration", ylabel="job-seconds (collect + train)")
    cost.set_title("cost")
    checker.legend(fontsize=7)
    for ax in (checker, cost):
        ax.set_xticks(budgets, [f"{b:,}" for b in budgets])
    figure.tight_layout()
    return figure


def _load(workdir: Path, budgets: Sequence[int]) -> list[dict]:
    summaries = []
    for budget in budgets:
        path = workdir / f"budget-{budget}/summary.json"
        if path.exists():
            summaries.append(json.loads(path.read_text()))
    return summaries


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--budgets", type=int, nargs="+", default=[640, 1280, 2560])
    parser.add_argument("--workdir", type=Path, default=REPO / "results/learning_curves")
    parser.add_argument("--figure", type=Path, default=REPO / "results/figures/learning_curves.pdf")
    parser.add_argument("--cores", type=int, default=2)
    parser.add_argument("--parity-points", type=float, default=PARITY_POINTS)
    parser.add_argument("--wall-limit-minutes", type=float, default=WALL_LIMIT_MINUTES)
    parser.add_argument(
        "--rest-from",
        type=Path,
        default=DEFAULT_RUN_RECORD,
        help="the published default run whose other jobs and busy cores the estimate uses",
    )
    parser.add_argument("--summarise-only", action="store_true", help="run nothing; gather")
    parser.add_argument(
        "--resummarise",
        action="store_true",
        help="run nothing; rebuild each finished budget's summary.json from its folder "
        "(keeping the wall time it recorded)",
    )
    parser.add_argument("--json", type=Path)
    parser.add_argument(
        "--publish",
        type=Path,
        help="write the summaries, the rule and the choice as a reference record (flynn docs)",
    )
    parser.add_argument(
        "--run-repo",
        type=Path,
        default=REPO,
        help="with --publish: the checkout whose code made the budgets' files (default: this)",
    )
    args = parser.parse_args()
    resolved = default_config()
    for budget in args.budgets:
        budget_overlay(resolved, budget)  # refuse a bad budget before hours of work
    if args.resummarise:
        for budget in args.budgets:
            path = args.workdir / f"budget-{budget}/summary.json"
            if (path.parent / "results").is_dir():
                # A summary written earlier keeps the wall time of its calls; None: unknown.
                previous = json.loads(path.read_text()) if path.exists() else None
                wall = budget_wall(previous, None, snakemake_calls(path.parent))
                summary = summarise_budget(path.parent, resolved, budget, wall)
                write_text(path, json.dumps(summary, indent=2) + "\n")
    elif not args.summarise_only:
        for budget in args.budgets:
            folder = args.workdir / f"budget-{budget}"
            path = folder / "summary.json"
            previous = json.loads(path.read_text()) if path.exists() else None
            call = run_budget(folder, resolved, budget, args.cores)
            wall = budget_wall(previous, call, snakemake_calls(folder))
            summary = summarise_budget(folder, resolved, budget, wall)
            write_text(path, json.dumps(summary, indent=2) + "\n")
            print(f"budget {budget:,}: this call {call / 60:.1f} min", flush=True)
    summaries = _load(args.workdir, args.budgets)
    rest = rest_of_dag(args.rest_from)
    if not summaries:
        raise SystemExit(f"no budget-<N>/summary.json under {args.workdir}")
    table = rows(summaries)
    with (
        atomic_path(args.workdir / "learning_curves.csv") as temp,
        open(temp, "w", newline="") as stream,
    ):
        writer = csv.DictWriter(stream, fieldnames=list(table[0]))
        writer.writeheader()
        writer.writerows(table)
    from flynn import roster
    from flynn.analysis.figures import save_figure

    labels = {model.name: model.label for model in roster.ROSTER}
    args.figure.parent.mkdir(parents=True, exist_ok=True)
    save_figure(learning_curve_figure(summaries, labels), args.figure)
    for summary in summaries:
        checker = {m: f"{v['checker']['rate']:.0%}" for m, v in summary["models"].items()}
        print(
            f"budget {summary['budget']:,}: checkerboard {checker}; estimated default DAG "
            f"{estimated_dag_minutes(summary, rest):.0f} min"
        )
    choice = choose_budget(summaries, args.parity_points, args.wall_limit_minutes, rest)
    print(f"choice: {choice}")
    if args.json:
        write_text(args.json, json.dumps({"summaries": summaries, "choice": choice}, indent=2))
    if args.publish:
        publish(args, summaries, choice, rest)


def publish(
    args: argparse.Namespace,
    summaries: Sequence[Mapping],
    choice: Mapping | None,
    rest: RestOfDag,
) -> None:
    """The reference record of these summaries: the header of the checkout that made them
    (dated when the last budget's summary was written), the rule, the choice, and per budget
    its estimate and the models at parity."""
    from datetime import UTC, datetime

    from flynn.provenance import published

    written = max(
        (args.workdir / f"budget-{s['budget']}/summary.json").stat().st_mtime for s in summaries
    )
    budgets = " ".join(str(s["budget"]) for s in summaries)
    header = published.reference_header(
        args.run_repo,
        date_utc=datetime.fromtimestamp(written, UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
        command=f"python benchmarks/learning_curves.py --budgets {budgets}",
        preset="default",
    )
    body = {
        "parity_points": args.parity_points,
        "wall_limit_minutes": args.wall_limit_minutes,
        "rest_of_dag": {
            "record": str(args.rest_from.resolve().relative_to(REPO)),
            "job_seconds": rest.seconds,
            "cores_busy": rest.cores,
        },
        "choice": choice,
        "summaries": [
            {
                **summary,
                "estimated_dag_minutes": estimated_dag_minutes(summary, rest),
                "at_parity": models_at_parity(summary, args.parity_points),
            }
            for summary in summaries
        ],
    }
    published.write_reference(args.publish, header, body)


if __name__ == "__main__":
    main()
