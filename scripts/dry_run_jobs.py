"""The jobs a preset's DAG holds, per rule, from a Snakemake dry run (the job tables of
config/README.md and docs/paper-scale.md).

Runs ``snakemake -n`` on the whole DAG (every job, as from an empty ``results/``) in a scratch
working directory, reads Snakemake's "Job stats" and prints them as a Markdown table. With
``--update FILE`` it replaces the table between ``<!-- jobs:NAME -->`` and ``<!-- /jobs -->``
in FILE instead (NAME is ``--name``), so those tables are regenerated, never typed
(tests/test_readme_jobs.py fails when one is stale).

    python scripts/dry_run_jobs.py [--configfile FILE ...]
    python scripts/dry_run_jobs.py --configfile config/paper.yaml \\
        --update docs/paper-scale.md --name paper
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
_STATS = re.compile(r"^Job stats:\s*$")
_ROW = re.compile(r"^(\w+)\s+(\d+)\s*$")


def job_counts(configfiles: list[Path]) -> dict[str, int]:
    """Jobs per rule of the whole DAG under ``configfiles`` (on top of config.yaml), with
    Snakemake's ``total``."""
    with tempfile.TemporaryDirectory(prefix="flynn-dry-run-") as workdir:
        command = [
            sys.executable, "-m", "snakemake", "-s",
            str(REPO / "workflow/Snakefile"), "-d", workdir,
            "-n", "--forceall", "--quiet", "rules", "--cores", "1",
        ]  # fmt: skip
        if configfiles:
            command += ["--configfile", *map(str, configfiles)]
        done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f"snakemake -n failed:\n{done.stderr[-2000:]}")
    counts: dict[str, int] = {}
    inside = False
    for line in (done.stdout + done.stderr).splitlines():
        if _STATS.match(line):
            inside = True
        elif inside and (match := _ROW.match(line)):
            counts[match.group(1)] = int(match.group(2))
    if "total" not in counts:
        raise SystemExit("snakemake -n printed no job stats")
    return counts


def markdown(counts: dict[str, int]) -> str:
    """``counts`` as a two-column Markdown table (rule | jobs) by rule name, the total last."""
    lines = ["| rule | jobs |", "|---|---|"]
    lines += [
        f"| {rule} | {count:,} |" for rule, count in sorted(counts.items()) if rule != "total"
    ]
    lines.append(f"| **total** | **{counts['total']:,}** |")
    return "\n".join(lines)


def update(path: Path, name: str, table: str) -> bool:
    """Replace the table between the ``jobs:name`` markers of ``path``; True when it changed.
    Raises SystemExit when the markers are missing."""
    text = path.read_text()
    pattern = re.compile(rf"(<!-- jobs:{re.escape(name)} -->\n)(?:[^<]*\n)?(<!-- /jobs -->)")
    if not pattern.search(text):
        raise SystemExit(f"{path}: no '<!-- jobs:{name} -->' ... '<!-- /jobs -->' block")
    new = pattern.sub(lambda m: m.group(1) + table + "\n" + m.group(2), text, count=1)
    if new != text:
        temp = path.with_name(f".{path.name}.tmp")
        temp.write_text(new)
        temp.replace(path)
    return new != text


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--configfile", type=Path, nargs="*", default=[])
    parser.add_argument(
        "--update", type=Path, help="rewrite this file's table in place (docs/paper-scale.md)"
    )
    parser.add_argument("--name", default="paper", help="the table's marker name")
    args = parser.parse_args()
    table = markdown(job_counts(args.configfile))
    if args.update:
        changed = update(args.update, args.name, table)
        print(f"{args.update}: jobs:{args.name} {'updated' if changed else 'unchanged'}")
    else:
        print(table)


if __name__ == "__main__":
    main()
