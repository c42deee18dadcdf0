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
    labels = _model_labels()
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
    labels = _model_labels()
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
    rows = _published_csv(record, folder, record["table1_csv"])
    lines = _condition_by_model(
        rows, "successes", lambda row: f"{row['successes']}/{row['episodes']}"
    )
    return [*lines, "", _run_time_line(record[record.get("part", "run")])]


def _model_labels() -> dict[str, str]:
    """The roster's label of each model name (FLYNN, EfficientNet, ...)."""
    from flynn import roster

    return {model.name: model.label for model in roster.ROSTER}


def _condition_by_model(
    rows: list[dict[str, str]], corner: str, text: Callable[[dict[str, str]], str]
) -> list[str]:
    """Table 1's rows as a table of conditions (rows) by models (columns, by their labels),
    each cell ``text(row)``, "-" where a model has no row."""
    labels = _model_labels()
    models = list(dict.fromkeys(row["model"] for row in rows))
    conditions = list(dict.fromkeys(row["condition"] for row in rows))
    cell = {(row["condition"], row["model"]): row for row in rows}
    body = [
        [condition, *("-" if (c := cell.get((condition, m))) is None else text(c) for m in models)]
        for condition in conditions
    ]
    return _table([corner, *(labels.get(m, m) for m in models)], body)


@renderer("run-time")
def _run_time(record: Mapping[str, Any], folder: Path, repo: Path) -> list[str]:
    """One run's wall time, jobs and job-seconds per rule."""
    return [_run_time_line(record[record.get("part", "run")])]


def _run_time_line(run: Mapping[str, Any]) -> str:
    per_rule = sorted(run["job_seconds_per_rule"].items(), key=lambda item: -item[1])
    largest = "; ".join(f"{rule} {seconds:,.0f}" for rule, seconds in per_rule[:5])
    line = (
        f"`{run['command']}`: {_duration(run['wall_s'])} of wall time ({run['wall_note']}), "
        f"{run['jobs']} jobs, {run['job_seconds']:,} job-seconds ({largest})."
    )
    if run.get("named_run"):
        reuse = run.get("reuse") or []
        read = sum(1 for entry in reuse if entry.endswith(": read from the default run"))
        line += (
            f" A named run ({run['named_run']}): {read} of its {len(reuse)} parts (a wiring, a "
            "training run's models or evaluations) were read from the default run of commit "
            f"{run['default_run_commit'][:7]}, the rest made in the run."
        )
    return line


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


@renderer("job-seconds")
def _job_seconds(record: Mapping[str, Any], folder: Path, repo: Path) -> list[str]:
    """A run's job-seconds per rule and model (Snakemake's benchmark files), the rules of no
    model summed in one row, and the cores the run kept busy."""
    run = record[record.get("part", "run")]
    per_model = run["job_seconds_per_model"]
    labels = _model_labels()
    models = list(dict.fromkeys(m for rule in per_model.values() for m in rule))
    rows = []
    of_no_model = 0.0
    for rule, seconds in run["job_seconds_per_rule"].items():
        if rule not in per_model:
            of_no_model += seconds
            continue
        cells = [per_model[rule].get(m) for m in models]
        rows.append([rule, *("-" if s is None else f"{s:,.0f}" for s in cells), f"{seconds:,.0f}"])
    rows.append(["the rest", *[""] * len(models), f"{of_no_model:,.0f}"])
    table = _table(["rule", *(labels.get(m, m) for m in models), "all"], rows)
    busy = run["job_seconds"] / run["wall_s"]
    return [
        *table,
        "",
        f"{run['job_seconds']:,} job-seconds in {_duration(run['wall_s'])} of wall time: "
        f"{busy:.2f} cores kept busy ({run['wall_note']}).",
    ]


def _published_csv(record: Mapping[str, Any], folder: Path, name: str) -> list[dict[str, str]]:
    """The rows of ``name``, a file published beside the record; a KeyError (a record of
    another kind) where the record did not publish it."""
    import csv

    if name not in record["files"]:
        raise KeyError(name)
    with open(folder / name, newline="") as stream:
        return list(csv.DictReader(stream))


def _percent(value: str) -> str:
    return f"{100 * float(value):.0f} %"


@renderer("nulls-table")
def _nulls_table(record: Mapping[str, Any], folder: Path, repo: Path) -> list[str]:
    """FLYNN against each null family (the ``nulls.csv`` published beside the record): per
    family and condition FLYNN's success, the draws' mean and range, the difference with its
    interval, FLYNN's rank and the two tests."""
    rows = []
    for row in _published_csv(record, folder, "nulls.csv"):
        rows.append(
            [
                row["family"],
                row["condition"],
                _percent(row["flynn_success"]),
                f"{_percent(row['null_mean'])} ({_percent(row['null_min'])}-"
                f"{_percent(row['null_max'])})",
                "{:+.0f} [{:+.0f}, {:+.0f}]".format(
                    *(
                        100 * float(row[k])
                        for k in ("difference", "difference_low", "difference_high")
                    )
                ),
                f"{row['rank']} of {int(row['draws']) + 1}",
                f"{float(row['p_draws']):.2f}",
                f"{float(row['p_episodes_holm']):.3f}",
            ]
        )
    header = [
        "family",
        "condition",
        "FLYNN",
        "draws' mean (range)",
        "difference, points [95 % interval]",
        "FLYNN's rank (1: above every draw)",
        "p (draws)",
        "p (episodes, Holm)",
    ]
    return _table(header, rows)


@renderer("spread")
def _spread(record: Mapping[str, Any], folder: Path, repo: Path) -> list[str]:
    """How far one model's training runs differ (the ``table1.csv`` of a run of several training
    runs per model): per condition and model the mean over runs and the lowest and highest
    run's success, then in how many conditions the models' ranges of runs overlap."""
    rows = [
        row
        for row in _published_csv(record, folder, record["table1_csv"])
        if row.get("success_run_min")
    ]
    if not rows:
        raise KeyError("success_run_min")
    table = _condition_by_model(
        rows,
        "success: mean over runs (lowest-highest run)",
        lambda row: (
            f"{_percent(row['success_rate'])} ({_percent(row['success_run_min'])}-"
            f"{_percent(row['success_run_max'])})"
        ),
    )
    sentences = [*_overlap_sentence(rows), *_paired_test_sentence(rows)]
    return [*table, "", " ".join(sentences)] if sentences else table


def _overlap_sentence(rows: list[dict[str, str]]) -> list[str]:
    """Whether the models' ranges of runs overlap, condition by condition: where they do, one
    training run of each could have put either model first."""
    ranges: dict[str, list[tuple[float, float]]] = {}
    for row in rows:
        span = (float(row["success_run_min"]), float(row["success_run_max"]))
        ranges.setdefault(row["condition"], []).append(span)
    compared = {condition: spans for condition, spans in ranges.items() if len(spans) > 1}
    if not compared:
        return []
    overlapping = [
        condition
        for condition, spans in compared.items()
        if max(low for low, _ in spans) <= min(high for _, high in spans)
    ]
    apart = [condition for condition in compared if condition not in overlapping]
    line = f"The models' ranges of runs overlap in {len(overlapping)} of {len(compared)} conditions"
    if overlapping:
        line += (
            f" ({', '.join(overlapping)}): there, one training run of each could have put"
            " either model first"
        )
    if apart:
        line += f"; they are apart in {', '.join(apart)}"
    return [line + "."]


def _paired_test_sentence(rows: list[dict[str, str]]) -> list[str]:
    """Where McNemar's test over every run's paired episodes (Holm-corrected across the table,
    the ``differs`` column) finds a model apart from FLYNN, and which one succeeds more: the
    ranges' overlap says what one run could show, this what all the runs together do."""
    tested = [row for row in rows if row.get("mcnemar_p_holm")]
    if not tested:
        return []
    labels = _model_labels()
    apart = []
    for row in tested:
        if row["differs"] != "True":
            continue
        label = labels.get(row["model"], row["model"])
        ahead = "FLYNN" if int(row["only_flynn"]) > int(row["only_model"]) else label
        p_holm = float(row["mcnemar_p_holm"])
        apart.append(f"{label} in {row['condition']} (p = {p_holm:.3g}, {ahead} ahead)")
    line = (
        "Over all the runs' paired episodes (McNemar's test, episodes as clusters, Holm's "
        "correction over the table), "
    )
    if not apart:
        return [line + "no model's success differs significantly from FLYNN's."]
    return [
        line + f"these differ from FLYNN: {'; '.join(apart)}; no other difference is significant."
    ]


# A rule whose longest job is shorter than this is summed with the other light rules.
LIGHT_JOB_S = 15.0


def _per_unit(seconds: float, unit: str) -> str:
    return f"{seconds * 1000:.1f} ms / {unit}" if seconds < 1 else f"{seconds:,.0f} s / {unit}"


@renderer("paper-size-rules")
def _paper_size_rules(record: Mapping[str, Any], folder: Path, repo: Path) -> list[str]:
    """The paper-size run per rule (``benchmarks/paper_scale.py``'s record): jobs, peak memory,
    longest job, all jobs' seconds, seconds per unit of work and bytes written; the rules of no
    job of :data:`LIGHT_JOB_S` seconds or more summed in one row; then each model's training
    step and peak."""
    header = record["reference"]
    per_rule = record["per_rule"]
    heavy = {rule: row for rule, row in per_rule.items() if row["longest_s"] >= LIGHT_JOB_S}
    light = {rule: row for rule, row in per_rule.items() if rule not in heavy}
    order = sorted(heavy, key=lambda rule: -heavy[rule]["total_s"])
    rows = [
        [
            rule,
            row["jobs"],
            f"{row['peak_rss_mb']:,.0f} MB",
            f"{row['longest_s']:,.0f} s",
            f"{row['total_s']:,.0f} s",
            _per_unit(row["seconds_per_unit"], row["unit"]) if "unit" in row else "",
            f"{row['written_mb']:,.1f} MB",
        ]
        for rule, row in ((rule, heavy[rule]) for rule in order)
    ]
    if light:
        rows.append(
            [
                f"the {len(light)} light rules ({', '.join(sorted(light))})",
                sum(row["jobs"] for row in light.values()),
                f"{max(row['peak_rss_mb'] for row in light.values()):,.0f} MB",
                f"{max(row['longest_s'] for row in light.values()):,.0f} s",
                f"{sum(row['total_s'] for row in light.values()):,.0f} s",
                "",
                f"{sum(row['written_mb'] for row in light.values()):,.1f} MB",
            ]
        )
    table = _table(
        ["rule", "jobs", "peak RSS", "longest job", "all jobs", "per unit", "written"], rows
    )
    labels = _model_labels()
    training = per_rule["train_dagger"]["per_model"]
    steps = "; ".join(
        f"{labels.get(model, model)} {row['seconds_per_unit']:,.0f} s, "
        f"{row['peak_rss_mb'] / 1000:.1f} GB"
        for model, row in training.items()
    )
    return [
        f"`{header['command']}`: {header['jobs']} jobs in {_duration(header['wall_s'])} of wall "
        f"time ({header['wall_note']}).",
        "",
        *table,
        "",
        f"Training per step and the job's peak: {steps}.",
    ]


@renderer("ci-times")
def _ci_times(record: Mapping[str, Any], folder: Path, repo: Path) -> list[str]:
    """One run of ``.ci/run`` on a fresh clone (``benchmarks/ci_run.py``'s record): its wall
    time, its steps, the tests and their slowest."""
    header, ci = record["reference"], record["ci"]
    steps = "; ".join(f"{name} {seconds:,} s" for name, seconds in ci["steps_s"].items())
    slowest = "; ".join(
        f"`{test['test']}` ({test['phase']}) {test['seconds']:,.0f} s"
        for test in ci["slowest_tests"][:5]
    )
    return [
        f"`{header['command']}` on a fresh clone: {_duration(ci['wall_s'])} of wall time "
        f"({header['wall_note']}); {ci['tests_passed']:,} tests passed in "
        f"{_duration(ci['pytest_s'])} of pytest's two workers.",
        "",
        f"Its steps: {steps}.",
        "",
        f"The slowest tests: {slowest}.",
    ]


@renderer("slurm-requests")
def _slurm_requests(record: Mapping[str, Any], folder: Path, repo: Path) -> list[str]:
    """A SLURM profile's requests against a run's measured use (``benchmarks/slurm_requests.py
    --publish``): per rule, the peak and the request, and their ratio."""
    rows = []
    for row in record["rows"]:
        if "jobs" not in row:
            rows.append([row["rule"], "; ".join(row["problems"]), *[""] * 8])
            continue
        rows.append(
            [
                row["rule"],
                row["jobs"],
                f"{row['peak_rss_mb']:,} MB",
                f"{row['mem_mb']:,}",
                f"{row['memory_ratio']:.1f}x",
                f"{row['longest_s']:,} s",
                f"{row['runtime_min']} min",
                f"{row['runtime_ratio']:.0f}x",
                f"{row['cores_busy']:.2f}",
                row["cpus"],
            ]
        )
    header = [
        "rule",
        "jobs",
        "peak RSS",
        "mem_mb",
        "ratio",
        "longest job",
        "runtime",
        "ratio",
        "cores busy",
        "cpus",
    ]
    problems = sum(len(row["problems"]) for row in record["rows"])
    verdict = "every request within bounds" if not problems else f"{problems} problems"
    return [
        f"`{record['profile']}` at commit {record['requests_commit'][:7]}: {verdict}.",
        "",
        *_table(header, rows),
    ]


@renderer("paper-claims")
def _paper_claims(record: Mapping[str, Any], folder: Path, repo: Path) -> list[str]:
    """A run against the paper (its ``paper_claims.csv`` and ``paper_comparison.csv``
    published beside the record): each claim's verdict, then how many of the paper's cells
    lie inside the run's 95 % intervals, per measure."""
    claims = _published_csv(record, folder, "paper_claims.csv")
    cells = _published_csv(record, folder, "paper_comparison.csv")
    lines = _table(["the paper's claim", "verdict"], [[c["paper"], c["verdict"]] for c in claims])
    measures: dict[str, list[int]] = {}
    for cell in cells:
        counts = measures.setdefault(cell["measure"], [0, 0, 0])
        counts[{"yes": 0, "no": 1}.get(cell["inside"], 2)] += 1
    inside = "; ".join(
        f"{measure} {yes} of {yes + no}" + (f" ({none} with no value here)" if none else "")
        for measure, (yes, no, none) in measures.items()
    )
    return [*lines, "", f"The paper's cells inside this run's 95 % interval: {inside}."]
