"""Run a preset's DAG from an empty ``results/`` and publish it: a reference record and files.

    python benchmarks/published_run.py --out docs/reference/runs/tiny \\
        [--manifest docs/reference/tiny-manifest.json] [--note TEXT] [--beside TEXT] \\
        -- bash scripts/bootstrap.sh pipeline --configfile config/tiny.yaml

Runs the command after ``--`` in this checkout (which must be committed: the record names its
commit), timing it, with Snakemake's output in ``results/published_run.log``. Then writes
``OUT/run.json``: the reference header (commit, machine, date, the commit's tiny Table 1
lineage digest, preset, command, jobs, wall time, job-seconds) and the job-seconds per rule
(Snakemake's benchmark files, the default run's only: named runs under ``results/runs/`` are
left out), beside copies of the run's ``table1.csv``, ``paper_comparison.csv`` and
``paper_claims.csv`` where it wrote them. ``--manifest`` also writes the run's reference
manifest (``flynn manifest``). ``flynn docs`` turns the record into the docs' blocks.

``--publish-only`` publishes a finished run in ``results/`` without running it again, where the
publishing step failed (its wall time is then the log's life, creation to last write).

``--beside`` says what ran beside the run (its wall time means little without it); the
default says nothing did.

``--run NAME`` publishes a named run (``results/runs/NAME``, the ``run`` key) instead: it starts
from an absent or empty ``results/runs/NAME`` beside a finished default run in ``results/``,
whose files it reads where they are exactly its own (flynn.variants). The record then counts
the named run's jobs and benchmarks only, names the default run's commit, and keeps the run's
"read from the default run" / "made in this run" lines. ``--checkout DIR`` runs and publishes
the checkout in DIR (another commit's, say, whose code made the default run's files) while the
record is written here.
"""

from __future__ import annotations

import argparse
import csv
import re
import shutil
import subprocess
import sys
import time
from datetime import UTC, datetime
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src"))

from flynn.provenance import published  # noqa: E402

COPIED = ("table1.csv", "paper_comparison.csv", "paper_claims.csv", "nulls.csv")
DONE_LINE = re.compile(r"^(\d+) of \1 steps \(100%\) done$", re.M)
LOG_NAME = "published_run.log"


def reuse_lines(log_text: str, run: str) -> list[str]:
    """A named run's start lines, in order: what it reads from the default run and what it
    makes itself (flynn.variants.describe); Snakemake prints them once per DAG build, so
    repeats go."""
    prefix = f"run {run}: "
    lines = [line.strip() for line in log_text.splitlines() if line.startswith(prefix)]
    return list(dict.fromkeys(lines))


def benchmarked_jobs(results: Path) -> list[tuple[tuple[str, ...], float]]:
    """Every job Snakemake benchmarked under ``results/benchmarks`` (the named runs keep their
    own): its benchmark path's parts (rule first, no suffix) and its wall seconds."""
    jobs = []
    root = results / "benchmarks"
    for path in sorted(root.rglob("*.tsv")):
        with open(path, newline="") as stream:
            rows = list(csv.DictReader(stream, delimiter="\t"))
        if rows:
            jobs.append((path.relative_to(root).with_suffix("").parts, float(rows[-1]["s"])))
    return jobs


def job_seconds_per_rule(jobs: list[tuple[tuple[str, ...], float]]) -> dict[str, float]:
    """The jobs' seconds summed per rule, largest first."""
    per_rule: dict[str, float] = {}
    for parts, seconds in jobs:
        per_rule[parts[0]] = per_rule.get(parts[0], 0.0) + seconds
    return {rule: round(s, 1) for rule, s in sorted(per_rule.items(), key=lambda kv: -kv[1])}


def job_seconds_per_model(
    jobs: list[tuple[tuple[str, ...], float]],
) -> dict[str, dict[str, float]]:
    """Per rule, the seconds of each model's jobs (a model's name, or a null draw's, is one
    part of a job's benchmark path); rules of no model are left out."""
    from flynn import roster

    names = {model.name for model in roster.ROSTER}
    per: dict[str, dict[str, float]] = {}
    for parts, seconds in jobs:
        models = [p for p in parts[1:] if p in names or roster.parse_null_draw(p) is not None]
        if not models:
            continue
        rule = per.setdefault(parts[0], {})
        rule[models[0]] = round(rule.get(models[0], 0.0) + seconds, 1)
    return per


def jobs_done(log_text: str, log: Path) -> int:
    """The job count of Snakemake's last "N of N steps (100%) done" line; an error naming
    ``log`` where the run did not finish."""
    found = DONE_LINE.findall(log_text)
    if not found:
        raise SystemExit(f"{log}: no 'N of N steps (100%) done' line: the run did not finish")
    return int(found[-1])


def table1_record(results: Path) -> dict:
    """Table 1's sidecar: the preset and the commit that made the run."""
    from flynn.provenance import read_sidecar

    if not (results / "table1.csv").exists():
        raise SystemExit(f"{results}/table1.csv: absent (the run did not make Table 1)")
    return read_sidecar(results / "table1.csv")


def logged_wall(log: Path) -> tuple[str, float]:
    """When the run's log was created and how long it was written to (creation to last write):
    the wall time of a run whose publishing step failed after it."""
    status = log.stat()
    born = getattr(status, "st_birthtime", None)
    if born is None:
        done = subprocess.run(["stat", "-c", "%W", str(log)], capture_output=True, text=True)
        born = float(done.stdout.strip() or 0)
    if not born:
        raise SystemExit(f"{log}: this file system does not record when the log was created")
    started = datetime.fromtimestamp(born, UTC).strftime("%Y-%m-%dT%H:%M:%SZ")
    return started, status.st_mtime - born


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True, help="the folder of the record")
    parser.add_argument("--manifest", type=Path, help="also write the run's reference manifest")
    parser.add_argument("--note", default="", help="the manifest's note (what the run was)")
    parser.add_argument("--beside", default="nothing ran beside it", help="what ran beside it")
    parser.add_argument(
        "--publish-only",
        action="store_true",
        help="run nothing: publish the finished run in results/ (its log gives the wall time)",
    )
    parser.add_argument(
        "--run", default="", help="publish the named run results/runs/RUN (see above)"
    )
    parser.add_argument(
        "--checkout", type=Path, default=REPO, help="the checkout that runs (default: this one)"
    )
    parser.add_argument("command", nargs=argparse.REMAINDER, help="-- the pipeline command")
    args = parser.parse_args()
    command = args.command[1:] if args.command[:1] == ["--"] else args.command
    if not command:
        raise SystemExit("no command after --")
    checkout = args.checkout.resolve()
    default_results = checkout / "results"
    results = default_results / "runs" / args.run if args.run else default_results
    log_path = results / LOG_NAME
    default_run = None
    if args.run:
        default_run = table1_record(default_results)
    if args.publish_only:
        started_utc, wall = logged_wall(log_path)
    else:
        if results.exists() and any(results.iterdir()):
            raise SystemExit(f"{results}: not empty (a published run starts from an empty folder)")
        # Refuse a dirty checkout before the hours of work, not after.
        published.reference_header(checkout)
        started_utc = datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ")
        results.mkdir(parents=True, exist_ok=True)
        started = time.perf_counter()
        with open(log_path, "w") as log:
            done = subprocess.run(command, cwd=checkout, stdout=log, stderr=subprocess.STDOUT)
        wall = time.perf_counter() - started
        if done.returncode != 0:
            raise SystemExit(f"{' '.join(command)}: exit {done.returncode}, see {log_path}")
    jobs = benchmarked_jobs(results)
    per_rule = job_seconds_per_rule(jobs)
    table1 = table1_record(results)
    own_digest = None
    if table1.get("preset") == "tiny":
        from flynn.provenance.compare import reference_manifest

        own_digest = published.lineage_digest(reference_manifest(results))
    log_text = log_path.read_text(errors="replace")
    header = published.reference_header(
        checkout,
        # The commit the jobs ran (their sidecars say), whatever was edited since.
        commit=table1["git"]["commit"],
        tiny_digest=own_digest,
        date_utc=started_utc,
        preset=table1.get("preset"),
        # Whether the checkout had uncommitted edits while the jobs ran (the docs, say).
        edited_during_run=bool(table1["git"].get("dirty")),
        command=" ".join(command),
        jobs=jobs_done(log_text, log_path),
        wall_s=round(wall),
        job_seconds=round(sum(per_rule.values())),
    )
    args.out.mkdir(parents=True, exist_ok=True)
    copied = [name for name in COPIED if (results / name).exists()]
    for name in copied:
        shutil.copyfile(results / name, args.out / name)
    run = {
        "command": header["command"],
        "jobs": header["jobs"],
        "wall_s": header["wall_s"],
        "wall_note": args.beside,
        "job_seconds": header["job_seconds"],
        "job_seconds_per_rule": per_rule,
        "job_seconds_per_model": job_seconds_per_model(jobs),
    }
    if default_run is not None:
        run["named_run"] = args.run
        run["default_run_commit"] = default_run["git"]["commit"]
        run["reuse"] = reuse_lines(log_text, args.run)
    body = {"run": run, "files": copied}
    if "table1.csv" in copied:
        body["table1_csv"] = "table1.csv"
    published.write_reference(args.out / "run.json", header, body)
    if args.manifest:
        from flynn.provenance.compare import write_reference

        write_reference(results, args.manifest, note=args.note)
    print(f"{args.out / 'run.json'}: {header['jobs']} jobs, {wall / 60:.1f} min")
    return 0


if __name__ == "__main__":
    sys.exit(main())
