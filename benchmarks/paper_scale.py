"""Benchmark: what a paper-size run's jobs used, and what the paper's counts will need.

Reads a finished run of ``--configfile config/paper.yaml config/paper-size.yaml`` (the paper's
sizes, its counts cut) and reports, from Snakemake's benchmark files and the jobs' outputs:

1. **Per rule**: jobs, peak RSS, seconds (longest job and all jobs), seconds per unit
   (collection, validation and evaluation per episode-step; training per step, from the
   training logs; PCA per 1,000 hidden states) and bytes written.
2. **What grows with the counts**, measured at two sizes and extrapolated to the paper preset
   (``config/paper.yaml``):
   - the DAgger pool in memory: the collected shards of the first iteration and of all
     iterations are loaded as the training job loads them (fresh processes, VmHWM), bytes per
     stored step from the difference; chunks per category per episode from the training
     runs' ``validation.json``, up to the FIFO cap;
   - the stored hidden states (float16, every ``state_stride``-th step): bytes per episode
     from the evaluation's state files;
   - the evaluation files: bytes per episode;
   - the PCA's peak memory: ``benchmarks/pca.py`` at two row counts (``--pca-rows``).
3. **Projected jobs of the paper preset**: per rule the peak memory (measured, plus the
   growth above where a job holds what grows) and the runtime (seconds per unit x the paper's
   units per job; CPU, one thread, as measured), written as Snakemake benchmark files under
   ``--projected DIR/benchmarks`` so that ``benchmarks/slurm_requests.py --results DIR`` checks
   a profile's requests against them.

    python benchmarks/paper_scale.py --results results [--pca-rows 1000 4000 | --pca-json A B]
        [--json OUT] [--projected DIR] [--check]

``--check`` exits 1 when a projected job needs more than a typical GPU node (64 GB host
memory, 200 GB scratch for the run's files).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import statistics
import sys
import tempfile
from pathlib import Path

from _measure import in_fresh_process, peak_rss_gb

from flynn import roster

REPO = Path(__file__).resolve().parents[1]
NODE_MEMORY_GB, NODE_SCRATCH_GB = 64.0, 200.0
WIRED_MODELS = roster.wired_models()


def _number(value: str) -> float:
    """A benchmark field; Snakemake writes NA for a job shorter than its sampling interval."""
    return 0.0 if value in ("NA", "") else float(value)


def _benchmark_rows(results: Path) -> list[dict]:
    """One entry per Snakemake benchmark file: rule, the path's parts, its measured row."""
    rows = []
    root = results / "benchmarks"
    for path in sorted(root.rglob("*.tsv")):
        parts = path.relative_to(root).with_suffix("").parts
        with open(path, newline="") as stream:
            measured = list(csv.DictReader(stream, delimiter="\t"))[-1]
        rows.append(
            {
                "rule": parts[0],
                "parts": parts[1:],
                "seconds": _number(measured["s"]),
                "max_rss_mb": _number(measured["max_rss"]),
                "io_out_mb": _number(measured["io_out"]),
                "cpu_seconds": _number(measured["cpu_time"]),
            }
        )
    if not rows:
        raise SystemExit(f"{root}: no benchmark files (run the DAG first)")
    return rows


def _parquet_rows(path: Path) -> int:
    import pyarrow.parquet as pq

    return pq.ParquetFile(path).metadata.num_rows


def _episode_steps(path: Path) -> tuple[int, int]:
    """(episodes, steps) of an evaluation shard (one row per episode, its step count)."""
    import pandas as pd

    frame = pd.read_parquet(path)
    return len(frame), int(frame["steps"].sum())


def _units(results: Path, row: dict) -> tuple[str, float] | None:
    """The unit a job's seconds are divided by, and how many it did (None: no unit)."""
    rule, parts = row["rule"], row["parts"]
    if rule == "collect_dagger":  # <model>/seed<k>/iter<i>/shard<s>
        model, seed, iteration, shard = parts
        shard_file = results / "models" / model / seed / iteration / "data" / f"{shard}.parquet"
        return "episode-step", _parquet_rows(shard_file)
    if rule == "evaluate_policy":  # <model>/seed<k>/<condition>/shard<s>
        model, seed, condition, shard = parts
        episodes = results / "eval" / model / seed / condition / f"{shard}.parquet"
        return "episode-step", _episode_steps(episodes)[1]
    if rule == "train_dagger":  # <model>/seed<k>/iter<i>
        return "training step", len(_train_log(results, parts))
    if rule == "analyse_pca":  # <model>/seed<k>
        return "1,000 states", _state_rows(results, *parts) / 1000
    return None


def _train_log(results: Path, parts: tuple[str, ...]):
    import pandas as pd

    return pd.read_parquet(results / "models" / Path(*parts) / "train_log.parquet")


def _state_rows(results: Path, model: str, seed: str) -> int:
    import numpy as np

    return sum(
        np.load(path, mmap_mode="r").shape[0]
        for path in (results / "eval" / model / seed).glob("*/shard*.states.npy")
    )


def written_bytes(results: Path) -> dict[str, int]:
    """Bytes of every output per rule, from the provenance sidecars (one per output file)."""
    written: dict[str, int] = {}
    for sidecar in results.rglob("*.prov.json"):
        record = json.loads(sidecar.read_text())
        output = sidecar.with_name(sidecar.name.removesuffix(".prov.json"))
        if output.exists():
            rule = record.get("rule", "?")
            written[rule] = written.get(rule, 0) + output.stat().st_size
    return written


def per_rule(results: Path) -> dict[str, dict]:
    """Per rule: jobs, peak RSS, longest and total seconds, bytes written and, where a rule
    has a unit, seconds per unit (over all its jobs). Training's per-step seconds come from
    the training logs (the optimisation alone), its job seconds include loading and
    validation."""
    table: dict[str, dict] = {}
    for row in _benchmark_rows(results):
        entry = table.setdefault(
            row["rule"],
            {"jobs": 0, "peak_rss_mb": 0.0, "longest_s": 0.0, "total_s": 0.0},
        )
        entry["jobs"] += 1
        entry["peak_rss_mb"] = max(entry["peak_rss_mb"], row["max_rss_mb"])
        entry["longest_s"] = max(entry["longest_s"], row["seconds"])
        entry["total_s"] += row["seconds"]
        if row["seconds"] > 0:
            busy = row["cpu_seconds"] / row["seconds"]
            entry["cores_busy"] = round(max(entry.get("cores_busy", 0.0), busy), 3)
        units = _units(results, row)
        if units is None:
            continue
        name, count = units
        # Training's unit seconds are the optimisation's own (the log), not the job's.
        seconds = (
            float(_train_log(results, row["parts"])["seconds"].iloc[-1])
            if row["rule"] == "train_dagger"
            else row["seconds"]
        )
        entry["unit"] = name
        entry["units"] = entry.get("units", 0) + count
        entry["unit_s"] = entry.get("unit_s", 0.0) + seconds
        model = row["parts"][0]
        per_model = entry.setdefault("per_model", {})
        slot = per_model.setdefault(model, {"units": 0, "seconds": 0.0, "peak_rss_mb": 0.0})
        slot["units"] += count
        slot["seconds"] += seconds
        slot["peak_rss_mb"] = max(slot["peak_rss_mb"], row["max_rss_mb"])
    for rule, size in written_bytes(results).items():
        table.setdefault(rule, {"jobs": 0})["written_mb"] = size / 1e6
    for entry in table.values():
        if entry.get("units"):
            entry["seconds_per_unit"] = entry["unit_s"] / entry["units"]
        for slot in entry.get("per_model", {}).values():
            slot["seconds_per_unit"] = slot["seconds"] / slot["units"]
    return table


def _pool_child(paths: list[str]) -> None:
    """Load ``paths`` as a training job does (read_episodes) and print the arrays' bytes."""
    import gc

    from flynn.dagger.data import read_episodes

    gc.collect()
    before = peak_rss_gb()
    episodes = read_episodes(paths)
    steps = sum(len(e.compact) for e in episodes)
    array_bytes = sum(
        e.compact.nbytes + e.teacher.nbytes + e.touch.nbytes + e.xy.nbytes for e in episodes
    )
    print(
        json.dumps(
            {
                "episodes": len(episodes),
                "steps": steps,
                "array_bytes": array_bytes,
                "peak_gb_before": before,
                "peak_gb": peak_rss_gb(),
            }
        )
    )


def pool_growth(results: Path, paper: dict) -> dict[str, dict]:
    """Per model: the pool's bytes per stored step (arrays, and the process's peak at the first
    iteration's shards vs all iterations'), chunks per category per episode, and both
    extrapolated to the paper's episodes (iterations x episodes_per_iteration)."""
    dagger = paper["dagger"]
    paper_episodes = dagger["iterations"] * dagger["episodes_per_iteration"]
    capacity = dagger["buffer_capacity"]
    growth = {}
    for model_dir in sorted((results / "models").iterdir()):
        for run in sorted(model_dir.glob("seed*")):
            iterations = sorted(run.glob("iter*"), key=lambda p: int(p.name[4:]))
            if not iterations:
                continue
            first = sorted(str(p) for p in iterations[0].glob("data/shard*.parquet"))
            every = sorted(str(p) for it in iterations for p in it.glob("data/shard*.parquet"))
            small = in_fresh_process(__file__, "pool", *first)
            large = in_fresh_process(__file__, "pool", *every)
            step_bytes = large["array_bytes"] / large["steps"]
            rss_slope = (
                (large["peak_gb"] - small["peak_gb"]) * 1024**3 / (large["steps"] - small["steps"])
                if large["steps"] > small["steps"]
                else math.nan
            )
            disk = sum(Path(p).stat().st_size for p in every)
            last = json.loads((iterations[-1] / "validation.json").read_text())
            chunks_per_episode = {k: v / large["episodes"] for k, v in last["chunks"].items()}
            steps_per_episode = large["steps"] / large["episodes"]
            paper_steps = paper_episodes * steps_per_episode
            # The first training run of each model (later ones only repeat the sizes).
            if model_dir.name in growth:
                continue
            growth[model_dir.name] = {
                "episodes_measured": [small["episodes"], large["episodes"]],
                "steps_measured": [small["steps"], large["steps"]],
                "peak_gb_measured": [round(small["peak_gb"], 3), round(large["peak_gb"], 3)],
                "array_bytes_per_step": round(step_bytes, 1),
                "rss_bytes_per_step": round(rss_slope, 1),
                "disk_bytes_per_step": round(disk / large["steps"], 1),
                "steps_per_episode": round(steps_per_episode, 1),
                "chunks_per_episode": {k: round(v, 3) for k, v in chunks_per_episode.items()},
                "paper_episodes": paper_episodes,
                "paper_pool_gb": round(paper_steps * max(step_bytes, rss_slope) / 1e9, 2),
                "paper_disk_gb": round(paper_steps * disk / large["steps"] / 1e9, 2),
                "paper_chunks": {
                    k: min(capacity, round(v * paper_episodes))
                    for k, v in chunks_per_episode.items()
                },
            }
    return growth


def evaluation_growth(results: Path, paper: dict) -> dict[str, dict]:
    """Per model: bytes per episode of the stored hidden states (the state conditions) and of
    the evaluation files, and both at the paper's episodes and conditions."""
    import numpy as np

    evaluation = paper["evaluation"]
    episodes_paper = evaluation["episodes"]
    growth = {}
    for model_dir in sorted((results / "eval").iterdir()):
        state_bytes = state_episodes = file_bytes = file_episodes = 0
        width = 0
        for condition_dir in sorted(p for p in model_dir.glob("seed*/*") if p.is_dir()):
            for shard in condition_dir.glob("shard*.parquet"):
                if shard.name.endswith(".trajectories.parquet"):
                    continue
                episodes, _ = _episode_steps(shard)
                trajectories = shard.with_name(shard.stem + ".trajectories.parquet")
                file_bytes += shard.stat().st_size + trajectories.stat().st_size
                file_episodes += episodes
                states = shard.with_name(shard.stem + ".states.npy")
                array = np.load(states, mmap_mode="r")
                if array.shape[0]:
                    state_bytes += states.stat().st_size
                    state_episodes += episodes
                    width = array.shape[1]
        if not file_episodes:
            continue
        per_episode_states = state_bytes / state_episodes if state_episodes else 0.0
        per_episode_files = file_bytes / file_episodes
        state_conditions = len(evaluation["state_conditions"])
        growth[model_dir.name] = {
            "state_width": width,
            "state_bytes_per_episode": round(per_episode_states),
            "file_bytes_per_episode": round(per_episode_files),
            "paper_states_gb": round(
                per_episode_states * episodes_paper * state_conditions / 1e9, 2
            ),
            "paper_files_gb": round(
                per_episode_files * episodes_paper * len(evaluation["conditions"]) / 1e9, 3
            ),
            "paper_shard_states_gb": round(
                per_episode_states * episodes_paper / evaluation["shards"] / 1e9, 3
            ),
        }
    return growth


def pca_growth(
    rows: list[int], units: int, paper_rows: int, measured: list[Path] | None = None
) -> dict:
    """benchmarks/pca.py at each row count (kept states per condition), fresh processes, or
    its ``--json`` files from an earlier measurement (``measured``); the peak and seconds
    fitted linearly in rows and evaluated at ``paper_rows``."""
    import subprocess

    records = [json.loads(path.read_text()) for path in measured or []]
    for count in [] if measured else rows:
        out = Path(tempfile.mkdtemp(prefix="flynn-pca-")) / f"pca-{count}.json"
        subprocess.run(
            [sys.executable, str(REPO / "benchmarks/pca.py"), "--units", str(units), "--rows",
             str(count), "--json", str(out)],
            check=True, capture_output=True, text=True,
        )  # fmt: skip
        records.append(json.loads(out.read_text()))
    runs = [
        {"rows": r["rows_per_condition"], "peak_gb": r["peak_gb"], "seconds": r["seconds"]}
        for r in sorted(records, key=lambda r: r["rows_per_condition"])
    ]
    units = records[0]["units"]
    (r0, r1) = runs[0], runs[-1]
    if r1["rows"] == r0["rows"]:
        raise SystemExit("--pca-rows: give two different row counts")
    slope = (r1["peak_gb"] - r0["peak_gb"]) / (r1["rows"] - r0["rows"])
    time_slope = (r1["seconds"] - r0["seconds"]) / (r1["rows"] - r0["rows"])
    return {
        "units": units,
        "measured": runs,
        "gb_per_1000_rows": round(slope * 1000, 4),
        "paper_rows_per_condition": paper_rows,
        "paper_peak_gb": round(r0["peak_gb"] + slope * (paper_rows - r0["rows"]), 2),
        "paper_seconds": round(r0["seconds"] + time_slope * (paper_rows - r0["rows"]), 1),
    }


def _paper_config() -> dict:
    from flynn import config

    return config.load(REPO / "config.yaml", REPO / "config/paper.yaml")


def projected_jobs(table: dict, pool: dict, evaluation: dict, pca: dict | None, paper) -> dict:
    """Per rule of the paper preset: the largest job's peak RSS (MB) and seconds, from the
    measured per-unit costs and the paper's units per job (CPU, one thread)."""
    dagger, ev = paper["dagger"], paper["evaluation"]
    per_shard = math.ceil(dagger["episodes_per_iteration"] / dagger["shards"])
    steps = max(m["steps_per_episode"] for m in pool.values())
    projected = {}
    for rule, entry in table.items():
        # The paper preset downloads FlyWire instead of generating a brain.
        if "peak_rss_mb" not in entry or rule == "make_synthetic":
            continue
        seconds, peak = entry["longest_s"], entry["peak_rss_mb"]
        if rule == "collect_dagger":
            seconds = entry["seconds_per_unit"] * per_shard * steps
        elif rule == "evaluate_policy":
            per_eval_shard = math.ceil(ev["episodes"] / ev["shards"])
            seconds = entry["seconds_per_unit"] * per_eval_shard * steps
            peak += 1000 * max(m["paper_shard_states_gb"] for m in evaluation.values())
        elif rule == "train_dagger":
            slowest = max(entry["per_model"].values(), key=lambda m: m["seconds_per_unit"])
            validation = table["collect_dagger"]["seconds_per_unit"] * steps
            seconds = (
                slowest["seconds_per_unit"] * dagger["train_steps"]
                + validation * dagger["validation_episodes"]
            )
            peak += 1000 * max(m["paper_pool_gb"] for m in pool.values())
        elif rule == "analyse_pca" and pca is not None:
            seconds, peak = (
                max(seconds, pca["paper_seconds"]),
                max(peak, pca["paper_peak_gb"] * 1e3),
            )
        projected[rule] = {"max_rss_mb": round(peak), "seconds": round(seconds)}
    return projected


def cores_busy(table: dict) -> dict[str, float]:
    """The most cores a job of each rule kept busy (CPU seconds / wall seconds)."""
    return {rule: e["cores_busy"] for rule, e in table.items() if "cores_busy" in e}


def write_projected(projected: dict, folder: Path, cores: dict[str, float]) -> None:
    """One Snakemake-format benchmark file per rule under ``folder/benchmarks``."""
    header = "s\th:m:s\tmax_rss\tmax_vms\tmax_uss\tmax_pss\tio_in\tio_out\tmean_load\tcpu_time\n"
    root = folder / "benchmarks"
    root.mkdir(parents=True, exist_ok=True)
    for rule, job in projected.items():
        cpu = job["seconds"] * cores.get(rule, 1.0)
        line = f"{job['seconds']}\t0:00:00\t{job['max_rss_mb']}\t0\t0\t0\t0\t0\t0\t{cpu:.1f}\n"
        (root / f"{rule}.tsv").write_text(header + line)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--results", type=Path, default=Path("results"))
    parser.add_argument("--pca-rows", type=int, nargs="*", default=[1000, 4000])
    parser.add_argument(
        "--pca-json", type=Path, nargs="*", help="benchmarks/pca.py --json files to fit instead"
    )
    parser.add_argument("--projected", type=Path, help="write projected benchmark files here")
    parser.add_argument("--json", type=Path)
    parser.add_argument("--check", action="store_true", help="exit 1 above a GPU node's size")
    parser.add_argument("--child", help=argparse.SUPPRESS)
    args, rest = parser.parse_known_args()
    if args.child == "pool":
        _pool_child(rest)
        return
    paper = _paper_config()
    table = per_rule(args.results)
    pool = pool_growth(args.results, paper)
    evaluation = evaluation_growth(args.results, paper)
    stride = paper["evaluation"]["state_stride"]
    steps = statistics.mean(m["steps_per_episode"] for m in pool.values())
    paper_rows = round(paper["evaluation"]["episodes"] * steps / stride)
    if (args.pca_json and len(args.pca_json) >= 2) or len(args.pca_rows) >= 2:
        pca = pca_growth(args.pca_rows, 139_255, paper_rows, args.pca_json)
    else:
        pca = None
    projected = projected_jobs(table, pool, evaluation, pca, paper)
    scratch = sum(m["paper_states_gb"] + m["paper_files_gb"] for m in evaluation.values())
    scratch += sum(m["paper_disk_gb"] for m in pool.values())
    fly = json.loads((args.results / "connectome/fly/stats.json").read_text())
    result = {
        "connectome": {"neurons": fly["neurons"], "connections": fly["connections"]},
        "per_rule": table,
        "pool": pool,
        "evaluation": evaluation,
        "pca": pca,
        "projected_paper_jobs": projected,
        "paper_scratch_gb": round(scratch, 1),
    }
    _print(result)
    problems = [
        f"{rule}: {job['max_rss_mb'] / 1e3:.1f} GB > {NODE_MEMORY_GB:.0f} GB"
        for rule, job in projected.items()
        if job["max_rss_mb"] / 1e3 > NODE_MEMORY_GB
    ]
    if scratch > NODE_SCRATCH_GB:
        problems.append(f"run files {scratch:.0f} GB > {NODE_SCRATCH_GB:.0f} GB scratch")
    for problem in problems:
        print(f"PROBLEM {problem}")
    result["problems"] = problems
    if args.projected:
        write_projected(projected, args.projected, cores_busy(table))
    if args.json:
        args.json.write_text(json.dumps(result, indent=2, default=float) + "\n")
    sys.exit(1 if args.check and problems else 0)


def _print(result: dict) -> None:
    print("| rule | jobs | peak RSS | longest job | all jobs | per unit | written |")
    print("|---|---|---|---|---|---|---|")
    for rule, e in sorted(result["per_rule"].items()):
        unit = (
            f"{e['seconds_per_unit'] * 1e3:.2f} ms / {e['unit']}"
            if e.get("unit") != "training step" and "seconds_per_unit" in e
            else (f"{e['seconds_per_unit']:.0f} s / step" if "seconds_per_unit" in e else "")
        )
        if "peak_rss_mb" not in e:  # no benchmark directive: outputs only
            print(f"| {rule} | | | | | | {e['written_mb']:,.1f} MB |")
            continue
        print(
            f"| {rule} | {e['jobs']} | {e['peak_rss_mb']:,.0f} MB | {e['longest_s']:,.0f} s | "
            f"{e['total_s']:,.0f} s | {unit} | {e.get('written_mb', 0):,.1f} MB |"
        )
    for rule in ("collect_dagger", "train_dagger", "evaluate_policy"):
        entry = result["per_rule"].get(rule, {})
        for model, m in entry.get("per_model", {}).items():
            print(
                f"  {rule} {model}: {m['seconds_per_unit']:.4g} s per {entry['unit']}, "
                f"peak {m['peak_rss_mb']:,.0f} MB"
            )
    print()
    print(
        "| per model | pool bytes / step (arrays, RSS slope, disk) | steps / episode | "
        "paper pool | hidden states / episode | paper states | paper eval files |"
    )
    print("|---|---|---|---|---|---|---|")
    for model, m in result["pool"].items():
        ev = result["evaluation"].get(model, {})
        print(
            f"| {model} | {m['array_bytes_per_step']:,.0f} / {m['rss_bytes_per_step']:,.0f} / "
            f"{m['disk_bytes_per_step']:,.0f} B | {m['steps_per_episode']:.0f} | "
            f"{m['paper_pool_gb']:.1f} GB ({m['paper_disk_gb']:.1f} GB on disk) | "
            f"{ev.get('state_bytes_per_episode', 0) / 1e6:.2f} MB | "
            f"{ev.get('paper_states_gb', 0):.1f} GB | {ev.get('paper_files_gb', 0):.2f} GB |"
        )
    print()
    for model, m in result["pool"].items():
        print(
            f"  pool {model}: chunks at the paper's {m['paper_episodes']} episodes "
            f"{m['paper_chunks']} (measured per episode {m['chunks_per_episode']})"
        )
    if result["pca"]:
        pca = result["pca"]
        measured = ", ".join(
            f"{r['rows']} rows: {r['peak_gb']:.2f} GB, {r['seconds']:.0f} s"
            for r in pca["measured"]
        )
        print(
            f"  pca ({pca['units']:,} units, per condition) {measured} -> "
            f"{pca['paper_rows_per_condition']:,} rows: {pca['paper_peak_gb']:.2f} GB, "
            f"{pca['paper_seconds']:.0f} s"
        )
    print()
    print("| paper preset, largest job | peak memory | runtime (CPU, 1 thread) |")
    print("|---|---|---|")
    for rule, job in sorted(result["projected_paper_jobs"].items()):
        print(f"| {rule} | {job['max_rss_mb'] / 1e3:,.1f} GB | {job['seconds'] / 3600:,.2f} h |")
    print(f"paper run files (pools, hidden states, evaluation): {result['paper_scratch_gb']} GB")


if __name__ == "__main__":
    main()
