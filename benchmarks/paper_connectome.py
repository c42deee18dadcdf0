"""Benchmark: the paper-size overlay's connectome stage, through Snakemake, checked.

Runs ``make_synthetic``, ``prepare_connectome``, ``make_smallworld`` and ``make_rewired`` of
``--configfile config/paper.yaml config/paper-size.yaml`` (the synthetic FAFB-format brain at
FlyWire's size) in a scratch working directory, then checks what the rest of the paper-size
DAG rests on and reports each job's seconds and peak memory (Snakemake's benchmarks):

* the fly wiring has 139,255 neurons and its connections are within 1 % of the paper's
  5,342,445; the port populations are the authors' (L neurons 2,208 / 2,310, JO 222, anterior
  head bristles 37 / 40, descending 1,303);
* SmallWorldNet and the rewired wiring have the fly's neurons and ports, within 3 % of its
  edges (the rewired wiring exactly its edge count);
* no job took more memory than its rule's request under ``profiles/slurm-paper``.

    python benchmarks/paper_connectome.py [--keep DIR | --existing DIR] [--json OUT] [--check]

``--check`` exits 1 when a check fails. About 8 minutes and 2 GB on 2 cores.
"""

from __future__ import annotations

import argparse
import csv
import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import yaml

from flynn import roster
from flynn.connectome.prepare import AUTHORS_POPULATIONS as AUTHORS
from flynn.connectome.prepare import PAPER_V783, port_counts

REPO = Path(__file__).resolve().parents[1]
OVERLAYS = ("config/paper.yaml", "config/paper-size.yaml")
TARGETS = roster.wirings()
RULES = ("make_synthetic", "prepare_connectome", "make_smallworld", "make_rewired")
PAPER_NEURONS = PAPER_V783["neurons"]
PAPER_CONNECTIONS = PAPER_V783["connections"]


def _benchmarks(workdir: Path) -> dict[str, dict]:
    jobs = {}
    for path in sorted((workdir / "results/benchmarks").glob("*.tsv")):
        if path.stem not in RULES:
            continue
        with open(path, newline="") as stream:
            row = list(csv.DictReader(stream, delimiter="\t"))[-1]
        number = {key: 0.0 if row[key] == "NA" else float(row[key]) for key in ("s", "max_rss")}
        jobs[path.stem] = {"seconds": number["s"], "peak_mb": number["max_rss"]}
    return jobs


def _requests() -> dict[str, int]:
    profile = yaml.safe_load((REPO / "profiles/slurm-paper/config.yaml").read_text())
    return {
        rule: int(values.get("mem_mb", 0))
        for rule, values in (profile.get("set-resources") or {}).items()
    }


def run(workdir: Path, execute: bool = True) -> dict:
    """Run the connectome stage in ``workdir`` (``execute`` False: check a run that is
    there already) and return the stats, jobs and problems."""
    if execute:
        _execute(workdir)
    return check(workdir)


def _execute(workdir: Path) -> None:
    shutil.copy(REPO / "config.yaml", workdir)
    command = [
        sys.executable, "-m", "snakemake", "-s",
        str(REPO / "workflow/Snakefile"), "-d", str(workdir),
        "--cores", "2", "--configfile", *(str(REPO / o) for o in OVERLAYS), "--",
        *(f"results/connectome/{t}/stats.json" for t in TARGETS),
    ]  # fmt: skip
    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f"the connectome stage failed:\n{done.stderr[-3000:]}")


def check(workdir: Path) -> dict:
    """The checks above on the connectome stage's outputs under ``workdir/results``."""
    stats = {
        t: json.loads((workdir / f"results/connectome/{t}/stats.json").read_text()) for t in TARGETS
    }
    fly = stats["fly"]
    problems = []
    if fly["neurons"] != PAPER_NEURONS:
        problems.append(f"fly: {fly['neurons']} neurons, the paper has {PAPER_NEURONS}")
    apart = abs(fly["connections"] - PAPER_CONNECTIONS) / PAPER_CONNECTIONS
    if apart > 0.01:
        problems.append(f"fly: {fly['connections']} connections, {apart:.1%} from the paper's")
    ports = {
        t: {k: port_counts(s["populations"]).get(k, 0) for k in AUTHORS} for t, s in stats.items()
    }
    for key, value in AUTHORS.items():
        if ports["fly"][key] != value:
            problems.append(f"fly: {key} {ports['fly'][key]}, the authors' {value}")
    for name in ("smallworld", "rewired"):
        if stats[name]["neurons"] != fly["neurons"]:
            problems.append(f"{name}: {stats[name]['neurons']} neurons, the fly {fly['neurons']}")
        if ports[name] != ports["fly"]:
            problems.append(f"{name}: ports {ports[name]}, the fly's {ports['fly']}")
        edges = abs(stats[name]["connections"] - fly["connections"]) / fly["connections"]
        if edges > 0.03 or (name == "rewired" and edges):
            problems.append(f"{name}: {stats[name]['connections']} edges vs {fly['connections']}")
    jobs = _benchmarks(workdir)
    for rule, request in _requests().items():
        if rule in jobs and request and jobs[rule]["peak_mb"] > request:
            problems.append(f"{rule}: peak {jobs[rule]['peak_mb']:.0f} MB > request {request}")
    return {
        "neurons": fly["neurons"],
        "connections": {t: s["connections"] for t, s in stats.items()},
        "ports": ports,
        "jobs": jobs,
        "problems": problems,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--keep", type=Path, help="run in this folder and keep it")
    parser.add_argument("--existing", type=Path, help="only check this finished run's folder")
    parser.add_argument("--json", type=Path)
    parser.add_argument("--check", action="store_true", help="exit 1 when a check fails")
    args = parser.parse_args()
    if args.existing:
        result = run(args.existing, execute=False)
    elif args.keep:
        args.keep.mkdir(parents=True, exist_ok=True)
        result = run(args.keep)
    else:
        with tempfile.TemporaryDirectory(prefix="flynn-paper-connectome-") as scratch:
            result = run(Path(scratch))
    for rule, job in result["jobs"].items():
        print(f"{rule}: {job['seconds']:.0f} s, {job['peak_mb']:,.0f} MB peak")
    print(f"connections: {result['connections']}; ports: {result['ports']['fly']}")
    for problem in result["problems"]:
        print(f"PROBLEM {problem}")
    print(f"checks: {'passed' if not result['problems'] else 'FAILED'}")
    if args.json:
        args.json.write_text(json.dumps(result, indent=2) + "\n")
    sys.exit(1 if args.check and result["problems"] else 0)


if __name__ == "__main__":
    main()
