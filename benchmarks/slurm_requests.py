"""Benchmark: a SLURM profile's per-rule requests against what the jobs used.

Reads Snakemake's benchmark files of a finished run (``results/benchmarks/<rule>/...tsv``:
wall seconds, peak RSS, CPU seconds) and the requests every job of the same run would be
submitted with under the profile (a dry run: ``snakemake -n --profile PROFILE`` prints each
job's threads and resources, the rules' own and the profile's overrides merged as Snakemake
merges them). For each rule: the largest measured peak over its jobs, the request, the ratio.

A request below its measured peak fails (the job would be killed or would oversubscribe its
cores). One far above it fails too: memory above max(4 x peak, peak + 2 GB), runtime above
max(10 x the longest job, 30 minutes), more CPUs than 2 x the cores the job kept busy plus one.

    python benchmarks/slurm_requests.py --results results [--profile profiles/slurm]
        [--workflow-profile DIR] [--configfile FILE ...] [--json OUT] [--publish OUT]

``--publish OUT`` writes the rows as a reference record: the header names the run's commit (its
Table 1 sidecar's), this machine and the run's start, and the body the profile and this
checkout's commit, whose requests were read; ``flynn docs`` makes the docs' table from it
(``slurm-requests``).
"""

from __future__ import annotations

import argparse
import csv
import json
import re
import subprocess
import sys
import tempfile
from collections import defaultdict
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
MEMORY_FACTOR, MEMORY_SLACK_MB = 4.0, 2_000
RUNTIME_FACTOR, RUNTIME_FLOOR_MIN = 10.0, 30
CPU_FACTOR = 2.0


def measured_peaks(benchmarks: Path) -> dict[str, dict[str, float]]:
    """Per rule, over its jobs: the peak RSS (MB), the longest wall time (s), the most cores
    kept busy (CPU seconds / wall seconds)."""
    peaks: dict[str, dict[str, float]] = defaultdict(
        lambda: {"jobs": 0, "max_rss_mb": 0.0, "seconds": 0.0, "cores": 0.0}
    )
    for path in sorted(benchmarks.rglob("*.tsv")):
        rule = path.relative_to(benchmarks).parts[0].removesuffix(".tsv")
        with open(path, newline="") as stream:
            rows = list(csv.DictReader(stream, delimiter="\t"))
        if not rows:
            raise SystemExit(f"{path}: no benchmark row (expected Snakemake's benchmark format)")
        row = rows[-1]
        seconds = float(row["s"])
        entry = peaks[rule]
        entry["jobs"] += 1
        entry["max_rss_mb"] = max(entry["max_rss_mb"], float(row["max_rss"]))
        entry["seconds"] = max(entry["seconds"], seconds)
        if seconds > 0:
            entry["cores"] = max(entry["cores"], float(row["cpu_time"]) / seconds)
    if not peaks:
        raise SystemExit(f"{benchmarks}: no benchmark files (run the DAG first)")
    return dict(peaks)


_RULE = re.compile(r"^(?:local)?rule (\w+):")
_RESOURCES = re.compile(r"^\s+resources: (.*)$")
_THREADS = re.compile(r"^\s+threads: (\d+)")


def planned_requests(
    profile: Path, configfiles: list[Path], workflow_profile: Path | None = None
) -> dict[str, dict]:
    """Per rule, the largest request over its jobs in a dry run of the whole DAG under
    ``profile`` (and ``workflow_profile`` on top): memory MB, runtime minutes, CPUs, GPUs."""
    with tempfile.TemporaryDirectory(prefix="flynn-requests-") as workdir:
        command = [
            sys.executable, "-m", "snakemake", "-s",
            str(REPO / "workflow/Snakefile"), "-d", workdir,
            "-n", "--forceall", "--profile", str(profile),
        ]  # fmt: skip
        if workflow_profile is not None:
            command += ["--workflow-profile", str(workflow_profile)]
        if configfiles:
            command += ["--configfile", *map(str, configfiles)]
        done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f"dry run under {profile} failed:\n{done.stderr[-2000:]}")
    requests: dict[str, dict] = {}
    rule = None
    for line in (done.stdout + done.stderr).splitlines():
        if match := _RULE.match(line):
            rule = match.group(1)
            requests.setdefault(rule, {"mem_mb": 0, "runtime_min": 0, "cpus": 1, "gpu": 0})
        elif rule and (match := _THREADS.match(line)):
            requests[rule]["cpus"] = max(requests[rule]["cpus"], int(match.group(1)))
        elif rule and (match := _RESOURCES.match(line)):
            values = dict(item.split("=", 1) for item in match.group(1).split(", ") if "=" in item)
            entry = requests[rule]
            entry["mem_mb"] = max(entry["mem_mb"], int(float(values.get("mem_mb", 0))))
            entry["runtime_min"] = max(entry["runtime_min"], int(float(values.get("runtime", 0))))
            entry["cpus"] = max(entry["cpus"], int(values.get("cpus_per_task", 1)))
            entry["gpu"] = max(entry["gpu"], int(values.get("gpu", 0)))
    return requests


def compare(peaks: dict[str, dict], requests: dict[str, dict]) -> list[dict]:
    """One row per measured rule: request, peak, ratio and what is wrong with it (if anything)."""
    rows = []
    for rule, peak in sorted(peaks.items()):
        if rule not in requests:
            rows.append({"rule": rule, "problems": ["measured but not in the dry run's jobs"]})
            continue
        request = requests[rule]
        memory_limit = max(MEMORY_FACTOR * peak["max_rss_mb"], peak["max_rss_mb"] + MEMORY_SLACK_MB)
        runtime_limit_min = max(RUNTIME_FACTOR * peak["seconds"] / 60, RUNTIME_FLOOR_MIN)
        cpu_limit = CPU_FACTOR * peak["cores"] + 1
        problems = []
        if request["mem_mb"] < peak["max_rss_mb"]:
            problems.append(f"mem_mb {request['mem_mb']} below the peak {peak['max_rss_mb']:.0f}")
        if request["mem_mb"] > memory_limit:
            problems.append(f"mem_mb {request['mem_mb']} above {memory_limit:.0f}")
        if request["runtime_min"] * 60 < peak["seconds"]:
            problems.append(f"runtime {request['runtime_min']} min below {peak['seconds']:.0f} s")
        if request["runtime_min"] > runtime_limit_min:
            problems.append(f"runtime {request['runtime_min']} min above {runtime_limit_min:.0f}")
        if request["cpus"] > cpu_limit:
            problems.append(f"{request['cpus']} CPUs for {peak['cores']:.2f} cores busy")
        rows.append(
            {
                "rule": rule,
                "jobs": peak["jobs"],
                "peak_rss_mb": round(peak["max_rss_mb"]),
                "mem_mb": request["mem_mb"],
                "memory_ratio": round(request["mem_mb"] / max(peak["max_rss_mb"], 1), 2),
                "longest_s": round(peak["seconds"]),
                "runtime_min": request["runtime_min"],
                "runtime_ratio": round(request["runtime_min"] * 60 / max(peak["seconds"], 1), 1),
                "cores_busy": round(peak["cores"], 2),
                "cpus": request["cpus"],
                "gpu": request["gpu"],
                "problems": problems,
            }
        )
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--results", type=Path, default=Path("results"))
    parser.add_argument("--profile", type=Path, default=REPO / "profiles/slurm")
    parser.add_argument("--workflow-profile", type=Path, help="e.g. profiles/slurm-paper")
    parser.add_argument("--configfile", type=Path, nargs="*", default=[])
    parser.add_argument("--json", type=Path)
    parser.add_argument("--publish", type=Path, help="write the rows as a reference record")
    args = parser.parse_args()
    peaks = measured_peaks(args.results / "benchmarks")
    requests = planned_requests(args.profile, args.configfile, args.workflow_profile)
    rows = compare(peaks, requests)
    columns = "rule, jobs, peak RSS, mem_mb, ratio, longest job, runtime, ratio, cores busy, cpus"
    print("| " + " | ".join(columns.split(", ")) + " |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for row in rows:
        if "jobs" not in row:
            print(f"| {row['rule']} | {'; '.join(row['problems'])} |")
            continue
        print(
            f"| {row['rule']} | {row['jobs']} | {row['peak_rss_mb']} MB | {row['mem_mb']} | "
            f"{row['memory_ratio']:.1f}x | {row['longest_s']} s | {row['runtime_min']} min | "
            f"{row['runtime_ratio']:.1f}x | {row['cores_busy']:.2f} | {row['cpus']} |"
        )
    problems = [f"{row['rule']}: {p}" for row in rows for p in row["problems"]]
    for problem in problems:
        print(f"PROBLEM {problem}")
    print(f"requests: {'all within bounds' if not problems else f'{len(problems)} problems'}")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=2) + "\n")
    if args.publish:
        publish(
            args.publish, args.results, args.profile, rows, args.configfile, args.workflow_profile
        )
    sys.exit(1 if problems else 0)


def publish(
    out: Path,
    results: Path,
    profile: Path,
    rows: list[dict],
    configfiles: list[Path],
    workflow_profile: Path | None,
) -> None:
    """``rows`` as a reference record of the run in ``results`` (its Table 1 sidecar names the
    commit and preset) and of the profile's requests at this checkout's commit, with the
    profiles and config files that dry run used, so that a test can plan them again."""
    sys.path.insert(0, str(REPO / "src"))
    from flynn.provenance import published, read_sidecar

    table1 = read_sidecar(results / "table1.csv")
    checkout = published.reference_header(REPO)
    header = published.reference_header(
        REPO,
        commit=table1["git"]["commit"],
        date_utc=table1.get("created_utc") or checkout["date_utc"],
        preset=table1.get("preset"),
    )
    body = {
        "profile": _relative(profile),
        "workflow_profile": None if workflow_profile is None else _relative(workflow_profile),
        "configfiles": [_relative(path) for path in configfiles],
        "requests_commit": checkout["commit"],
        "rows": rows,
    }
    published.write_reference(out, header, body)


def _relative(path: Path) -> str:
    return path.resolve().relative_to(REPO).as_posix()


if __name__ == "__main__":
    main()
