"""Published run numbers: reference records, and the doc blocks generated from them.

Every number the README and ``docs/`` quote from a run or a benchmark comes from a reference
record in ``docs/reference/`` (a JSON file with a ``reference`` header, written by the script
that measured it) through :func:`render_block`. A block in a Markdown file reads::

    <!-- generated: process-tricks docs/reference/benchmarks/process-tricks.json -->
    ...
    <!-- end generated -->

``flynn docs`` rewrites every block; ``flynn docs --check`` (and a unit test) fails where one is
stale. Each block names the commit and machine its numbers come from, and says so where the
code of today no longer makes that run's files: the record keeps the digest of the tiny
preset's Table 1 lineage at its commit (:func:`lineage_digest` of that commit's
``docs/reference/tiny-manifest.json``, which CI holds equal to what the code makes), and a
digest other than today's means today's code gives other bytes, if not other numbers.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import subprocess
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from flynn.errors import InputError
from flynn.io import write_text
from flynn.provenance import git_state

TINY_MANIFEST = "docs/reference/tiny-manifest.json"
LINEAGE_TARGET = "table1.csv"
BLOCK = re.compile(
    r"(?P<open><!-- generated: (?P<kind>[a-z0-9-]+) (?P<source>\S+) -->\n)"
    r"(?P<body>.*?)"
    r"(?P<close><!-- end generated -->)",
    re.S,
)
HEADER_KEYS = ("commit", "machine", "date_utc", "tiny_lineage_sha256")


def lineage_digest(manifest: Mapping[str, Any], target: str = LINEAGE_TARGET) -> str:
    """SHA-256 over the sorted ``path output_sha256`` lines of ``target`` and every file it was
    made from, as a reference manifest (``files``: path -> sidecar record) lists them."""
    from flynn.provenance.compare import lineage

    files = manifest.get("files")
    if not isinstance(files, Mapping) or target not in files:
        raise InputError(f"reference manifest: no 'files' entry for {target}")
    lines = sorted(f"{path} {files[path]['output_sha256']}" for path in lineage(files, [target]))
    return hashlib.sha256("\n".join(lines).encode()).hexdigest()


def tiny_digest_at(repo: str | Path, commit: str | None = None) -> str:
    """:func:`lineage_digest` of the tiny reference manifest at ``commit`` of ``repo`` (None:
    the file as it is in the work tree)."""
    if commit is None:
        text = (Path(repo) / TINY_MANIFEST).read_text()
    else:
        done = subprocess.run(
            ["git", "-C", str(repo), "show", f"{commit}:{TINY_MANIFEST}"],
            capture_output=True,
            text=True,
        )
        if done.returncode != 0:
            raise InputError(f"{TINY_MANIFEST}: not in commit {commit} of {repo}")
        text = done.stdout
    return lineage_digest(json.loads(text))


def machine_description(cpuinfo: str | Path = "/proc/cpuinfo") -> str:
    """The CPU as a reader compares machines: model name, cpu family, cores."""
    from flynn.numerics import cpu_info

    family = None
    try:
        for line in Path(cpuinfo).read_text(errors="replace").splitlines():
            if line.startswith("cpu family"):
                family = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    parts = [cpu_info(cpuinfo)["model"] or "unknown CPU"]
    if family:
        parts.append(f"cpu family {family}")
    parts.append(f"{os.cpu_count()} cores")
    return ", ".join(parts)


def reference_header(
    run_repo: str | Path,
    *,
    commit: str | None = None,
    date_utc: str | None = None,
    tiny_digest: str | None = None,
    **extra: Any,
) -> dict[str, Any]:
    """The ``reference`` header of a record measured on this machine with the code of checkout
    ``run_repo`` at its HEAD (a dirty checkout is refused: its numbers would have no commit),
    or at ``commit`` of it where the measurement was made earlier; this CPU, the date (now
    unless given) and the commit's tiny lineage digest (``tiny_digest``: a tiny run's own, which
    is what its code makes even where the commit's reference is regenerated after it). ``extra``
    (preset, command, jobs, wall_s, job_seconds, ...) is added as given."""
    state = git_state(run_repo)
    if state["commit"] is None:
        raise InputError(f"{run_repo}: not a git checkout (a reference needs its commit)")
    if commit is None and state["dirty"]:
        raise InputError(f"{run_repo}: uncommitted changes (commit them, then measure again)")
    if commit is not None:
        done = subprocess.run(
            ["git", "-C", str(run_repo), "rev-parse", "--verify", f"{commit}^{{commit}}"],
            capture_output=True,
            text=True,
        )
        if done.returncode != 0:
            raise InputError(f"{run_repo}: no commit {commit}")
        state["commit"] = done.stdout.strip()
    return {
        "commit": state["commit"],
        "machine": machine_description(),
        "date_utc": date_utc or datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "tiny_lineage_sha256": tiny_digest or tiny_digest_at(run_repo, state["commit"]),
        **extra,
    }


def read_reference(path: str | Path) -> dict[str, Any]:
    """A reference record; a file without a whole ``reference`` header is a one-line error."""
    path = Path(path)
    try:
        record = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as error:
        raise InputError(f"{path}: not a readable reference record ({error})") from error
    header = record.get("reference") if isinstance(record, dict) else None
    missing = [key for key in HEADER_KEYS if not isinstance(header, dict) or key not in header]
    if missing:
        raise InputError(f"{path}: reference header lacks {', '.join(missing)}")
    return record


def write_reference(path: str | Path, header: Mapping[str, Any], body: Mapping[str, Any]) -> None:
    """Write a reference record (header first), whole or not at all."""
    write_text(Path(path), json.dumps({"reference": dict(header), **body}, indent=2) + "\n")


# --- blocks -----------------------------------------------------------------------------------

# A renderer gets the record, the folder it lies in (for the files published beside it) and
# the checkout (for its presets).
Renderer = Callable[[Mapping[str, Any], Path, Path], list[str]]
RENDERERS: dict[str, Renderer] = {}


def renderer(kind: str) -> Callable[[Renderer], Renderer]:
    """Register the function that turns a reference record into the lines of a ``kind`` block."""

    def register(function: Renderer) -> Renderer:
        RENDERERS[kind] = function
        return function

    return register


def provenance_line(header: Mapping[str, Any], source: str, today_digest: str) -> list[str]:
    """Where a block's numbers come from, and whether today's code still makes that run."""
    lines = [
        f"*Measured at commit {header['commit'][:7]} on {header['machine']}, "
        f"{header['date_utc'][:10]} (`{source}`).*"
    ]
    if header["tiny_lineage_sha256"] != today_digest:
        lines.append(
            "*Today's code no longer makes that commit's files: its tiny-preset Table 1 "
            f"lineage differs from today's (`{TINY_MANIFEST}`), so these numbers may be out "
            "of date.*"
        )
    return lines


@dataclass(frozen=True)
class Block:
    """One generated block of a Markdown file."""

    file: Path
    kind: str
    source: str
    body: str
    expected: str

    @property
    def stale(self) -> bool:
        return self.body != self.expected


def blocks(repo: str | Path, files: Iterable[Path]) -> list[Block]:
    """Every generated block of ``files`` with what it should hold today; an unknown kind or a
    missing record is a one-line error naming the file."""
    repo = Path(repo)
    today = tiny_digest_at(repo)
    found = []
    for file in files:
        text = file.read_text()
        for match in BLOCK.finditer(text):
            kind, source = match["kind"], match["source"]
            if kind not in RENDERERS:
                raise InputError(
                    f"{file}: generated block of unknown kind {kind!r} "
                    f"(known: {', '.join(sorted(RENDERERS))})"
                )
            # "record.json#part": a block of one part of a record (a run of several).
            path, _, part = source.partition("#")
            record = read_reference(repo / path)
            if part:
                if not isinstance(record.get(part), Mapping):
                    raise InputError(f"{file}: {path} has no part {part!r}")
                record = {**record, "part": part}
            try:
                rendered = RENDERERS[kind](record, (repo / path).parent, repo)
            except KeyError as missing:
                raise InputError(
                    f"{file}: {path} is not a record a {kind} block is made from "
                    f"(it has no {missing})"
                ) from None
            lines = [*provenance_line(record["reference"], path, today), "", *rendered]
            found.append(Block(file, kind, source, match["body"], "\n".join(lines) + "\n"))
    return found


def rewrite(file: Path, generated: Iterable[Block]) -> bool:
    """Write ``file`` with its blocks as they should be; True when it changed."""
    expected = iter([block.expected for block in generated if block.file == file])
    text = file.read_text()
    new = BLOCK.sub(lambda m: m["open"] + next(expected) + m["close"], text)
    if new != text:
        write_text(file, new)
        return True
    return False


def documentation_files(repo: str | Path) -> list[Path]:
    """The Markdown files that may hold generated blocks: the README, docs/ and config/."""
    repo = Path(repo)
    return sorted(
        [repo / "README.md", *(repo / "docs").rglob("*.md"), *(repo / "config").glob("*.md")]
    )


# --- renderers --------------------------------------------------------------------------------


def _table(header: list[str], rows: Iterable[list[Any]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(cell) for cell in row) + " |" for row in rows]
    return lines


@renderer("process-tricks")
def _process_tricks(record: Mapping[str, Any], folder: Path, repo: Path) -> list[str]:
    floor = record["floor_percent"]
    rows = []
    for name, label in (
        ("exit_without_teardown", "ending a job with `os._exit` (no interpreter teardown)"),
        ("deterministic_switch_without_compiler", "the deterministic switch without the compiler"),
    ):
        row = record[name]
        share = row["percent_of_median_job"]
        verdict = "kept" if share >= floor else "removed"
        rows.append([label, f"{row['seconds_per_job']:.2f}", f"{share:.1f}", verdict])
    return _table(
        ["setting", "seconds saved per job", "% of the largest median job", f"at {floor} %"],
        rows,
    )


def _minutes(seconds: float | None) -> str:
    return "-" if seconds is None else f"{seconds / 60:.0f} min"


@renderer("learning-curves")
def _learning_curves(record: Mapping[str, Any], folder: Path, repo: Path) -> list[str]:
    from flynn import roster

    labels = {model.name: model.label for model in roster.ROSTER}
    summaries = record["summaries"]
    models = list(summaries[0]["models"])
    points = record["parity_points"]
    rows = []
    for summary in summaries:
        cells = []
        for model in models:
            checker = summary["models"][model]["checker"]
            cells.append(f"{checker['successes']}/{checker['episodes']} ({checker['rate']:.0%})")
        rows.append(
            [
                f"{summary['budget']:,}",
                *cells,
                len(summary["at_parity"]),
                f"{summary['estimated_dag_minutes']:.0f} min",
                _minutes(summary.get("wall_seconds")),
            ]
        )
    lines = _table(
        [
            "chunks per iteration",
            *(labels.get(m, m) for m in models),
            f"within {points:g} points of the best",
            "default DAG, estimated",
            "these chains, wall",
        ],
        rows,
    )
    return [*lines, "", _choice_sentence(record)]


@renderer("budget-choice")
def _budget_choice(record: Mapping[str, Any], folder: Path, repo: Path) -> list[str]:
    """The learning curves' choice of one training budget, as a sentence."""
    return [_choice_sentence(record)]


def _choice_sentence(record: Mapping[str, Any]) -> str:
    from flynn import roster

    labels = {model.name: model.label for model in roster.ROSTER}
    points, limit = record["parity_points"], record["wall_limit_minutes"]
    choice = record["choice"]
    if choice is None:
        return f"No budget's default DAG is estimated within {limit:g} min."
    below = [labels.get(m, m) for m in choice["below_parity"]]
    return (
        f"The rule (the most models within {points:g} points of the best on the "
        f"checkerboard, among budgets whose default DAG is estimated within {limit:g} min; "
        f"ties to the smaller) picks **{choice['budget']:,}** chunks per iteration"
        + (f"; below parity there: {', '.join(below)}." if below else "; every model is at parity.")
    )


def _duration(seconds: float) -> str:
    minutes, second = divmod(round(seconds), 60)
    hours, minute = divmod(minutes, 60)
    return f"{hours} h {minute} min {second} s" if hours else f"{minute} min {second} s"


@renderer("default-run")
def _default_run(record: Mapping[str, Any], folder: Path, repo: Path) -> list[str]:
    """Table 1's successes per condition and model (the ``table1.csv`` published beside the
    record), then the run's wall time, jobs and job-seconds per rule."""
    import csv

    from flynn import roster

    table = folder / record["table1_csv"]
    with open(table, newline="") as stream:
        rows = list(csv.DictReader(stream))
    labels = {model.name: model.label for model in roster.ROSTER}
    models = list(dict.fromkeys(row["model"] for row in rows))
    conditions = list(dict.fromkeys(row["condition"] for row in rows))
    cell = {(row["condition"], row["model"]): row for row in rows}
    body = []
    for condition in conditions:
        cells = []
        for model in models:
            row = cell.get((condition, model))
            cells.append("-" if row is None else f"{row['successes']}/{row['episodes']}")
        body.append([condition, *cells])
    lines = _table(["successes", *(labels.get(m, m) for m in models)], body)
    return [*lines, "", _run_time_line(record[record.get("part", "run")])]


@renderer("run-time")
def _run_time(record: Mapping[str, Any], folder: Path, repo: Path) -> list[str]:
    """One run's wall time, jobs and job-seconds per rule."""
    return [_run_time_line(record[record.get("part", "run")])]


def _run_time_line(run: Mapping[str, Any]) -> str:
    per_rule = sorted(run["job_seconds_per_rule"].items(), key=lambda item: -item[1])
    largest = "; ".join(f"{rule} {seconds:,.0f}" for rule, seconds in per_rule[:5])
    return (
        f"`{run['command']}`: {_duration(run['wall_s'])} of wall time ({run['wall_note']}), "
        f"{run['jobs']} jobs, {run['job_seconds']:,} job-seconds ({largest})."
    )


# What one null draw runs: FLYNN's chain (the same model on another wiring), without the PCA
# and films that only the named models get.
NULL_DRAW_RULES = ("collect_dagger", "train_dagger", "evaluate_policy", "merge_evaluation")


@renderer("nulls-estimate")
def _nulls_estimate(record: Mapping[str, Any], folder: Path, repo: Path) -> list[str]:
    """The nulls preset's cost, estimated from a default run: each draw of
    ``config/nulls.yaml`` costs FLYNN's chain in that run, on the cores the run kept busy."""
    from flynn import config

    run = record[record.get("part", "run")]
    nulls = config.load(repo / "config.yaml", repo / "config/nulls.yaml")
    draws = len(config.null_draws(nulls))
    per_model = run["job_seconds_per_model"]
    chain = sum(per_model.get(rule, {}).get("flynn", 0.0) for rule in NULL_DRAW_RULES)
    cores = run["job_seconds"] / run["wall_s"]
    added = draws * chain
    return [
        "*An estimate, not a measurement:* in that run FLYNN's chain ("
        + ", ".join(NULL_DRAW_RULES)
        + f") took {chain:,.0f} job-seconds, and the run kept {cores:.2f} cores busy. The "
        f"{draws} draws of `config/nulls.yaml` then add about {added:,.0f} job-seconds, "
        f"{_duration(added / cores)} on two cores, to the default run's {run['job_seconds']:,} "
        f"({_duration((added + run['job_seconds']) / cores)} for the two together)."
    ]
