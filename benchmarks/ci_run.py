"""Run CI as the landing check does, on a fresh clone of this checkout's HEAD, and record it.

    python benchmarks/ci_run.py --out docs/reference/benchmarks/ci.json [--beside TEXT]
    python benchmarks/ci_run.py --out ... --log CI.LOG --commit SHA --date 2026-12-24T00:00:00Z

Clones the committed HEAD into a temporary folder, runs ``.ci/run`` there (its output in
``CI.LOG`` beside the record's folder, ``ci.log``), and writes a reference record: the header
(commit, machine, date, the commit's tiny Table 1 lineage digest), CI's wall time, each of its
steps' seconds (from its ``=== STEP (Ns)`` lines), the tests passed and pytest's own seconds,
and pytest's slowest tests. ``--log`` records a finished CI run's log instead (its commit and
start given; run it on the machine that ran CI, which the header names). ``flynn docs`` turns
the record into the docs' blocks (``ci-times``).
"""

from __future__ import annotations

import argparse
import itertools
import re
import subprocess
import sys
import tempfile
import time
from datetime import UTC, datetime
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src"))

from flynn.provenance import published  # noqa: E402

STEP = re.compile(r"^=== (?P<name>.+) \((?P<at>\d+)s\)$", re.M)
SUMMARY = re.compile(
    r"^=+ (?P<passed>\d+) passed(?P<rest>[^=]*?) in (?P<seconds>[\d.]+)s(?: \([\d:]+\))? =+$",
    re.M,
)
SLOW = re.compile(r"^(?P<seconds>[\d.]+)s (?P<phase>setup|call|teardown) +(?P<test>\S+)$", re.M)
SLOWEST_KEPT = 10


def parse_log(text: str, log: Path) -> dict:
    """CI's steps (name, seconds from start to the next step), its total, the tests passed and
    pytest's seconds, and the slowest tests; a one-line error naming ``log`` where CI did not
    get to its end."""
    marks = [(m["name"], int(m["at"])) for m in STEP.finditer(text)]
    if not marks or marks[-1][0] != "done":
        raise SystemExit(f"{log}: no '=== done' line: CI did not finish")
    steps = {name: at_next - at for (name, at), (_, at_next) in itertools.pairwise(marks)}
    summary = SUMMARY.search(text)
    if summary is None:
        raise SystemExit(f"{log}: no pytest summary line ('N passed in S s')")
    if "failed" in summary["rest"] or "error" in summary["rest"]:
        raise SystemExit(f"{log}: CI's tests did not all pass ({summary.group(0).strip('= ')})")
    slowest = [
        {"test": m["test"], "phase": m["phase"], "seconds": float(m["seconds"])}
        for m in SLOW.finditer(text)
    ][:SLOWEST_KEPT]
    return {
        "wall_s": marks[-1][1],
        "steps_s": steps,
        "tests_passed": int(summary["passed"]),
        "pytest_s": float(summary["seconds"]),
        "slowest_tests": slowest,
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True, help="the record (a JSON file)")
    parser.add_argument("--beside", default="nothing ran beside it", help="what ran beside it")
    parser.add_argument("--log", type=Path, help="record this finished CI log instead")
    parser.add_argument("--commit", help="with --log: the commit CI ran")
    parser.add_argument("--date", help="with --log: when CI started (UTC, ISO 8601)")
    args = parser.parse_args()
    if args.log is not None:
        if not (args.commit and args.date):
            raise SystemExit("--log needs --commit and --date (the run's commit and start)")
        log, commit, started_utc = args.log, args.commit, args.date
    else:
        header = published.reference_header(REPO)  # a dirty checkout is refused here
        commit = header["commit"]
        log = args.out.parent / "ci.log"
        started_utc = datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ")
        with tempfile.TemporaryDirectory(prefix="flynn-ci-") as folder:
            clone = Path(folder) / "flynn"
            subprocess.run(["git", "clone", "-q", str(REPO), str(clone)], check=True)
            subprocess.run(["git", "-C", str(clone), "checkout", "-q", commit], check=True)
            started = time.perf_counter()
            with open(log, "w") as stream:
                done = subprocess.run(
                    ["bash", ".ci/run"], cwd=clone, stdout=stream, stderr=subprocess.STDOUT
                )
            print(f"CI: exit {done.returncode} after {time.perf_counter() - started:.0f} s")
            if done.returncode != 0:
                raise SystemExit(f"CI failed: see {log}")
    ci = parse_log(log.read_text(errors="replace"), log)
    header = published.reference_header(
        REPO, commit=commit, date_utc=started_utc, command="bash .ci/run", wall_note=args.beside
    )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    published.write_reference(args.out, header, {"ci": ci})
    print(f"{args.out}: {ci['tests_passed']} passed, {ci['wall_s']} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
