"""Retrain and re-evaluate one model: force its branch of the DAG, finish it after an
interruption, and prove the result with an audit of Table 1's lineage.

A branch is the part of Table 1's lineage that is a model's own: the jobs with the model's
wildcard that the run's Table 1 (``results/table1.tex``, or a named run's under
``results/runs/``) is made from (its DAgger collections and trainings, its evaluations and
their merges), of all its training runs or of one (``--training-seed K``).
It is read from the workflow itself: Snakemake's dry run (``--dry-run --forceall``), with the
user's Snakefile, folder and configuration, plans every job of the DAG, and this module takes
each planned job's rule, wildcards, inputs and outputs from Snakemake's structured log records
(the ``job_info`` events its logger-plugin interface defines), not from the text it prints. So
the branch follows the rules' outputs and the configuration (dagger.models,
dagger.training_seeds, ``--config`` values) without restating them.

``flynn rerun MODEL`` leaves a marker when it starts; a branch output older than the marker
was not remade by this rerun and is stale. Each call forces the earliest stale stage (on the
first call: the iteration-1 collection shards), so everything after it reruns; after a kill,
the next call goes on from where the branch stopped instead of starting over. The marker goes
when no stale output is left and the audit passes.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from flynn import layout
from flynn.errors import FlynnError
from flynn.io import write_text
from flynn.provenance.audit import audit, describe_break

TABLE = layout.table(layout.RESULTS, "table1.tex")
# The event of a planned job's log record (snakemake_interface_logger_plugins' LogEvent).
JOB_INFO = "job_info"
MARKERS = Path(layout.RESULTS, ".rerun")


@dataclass(frozen=True)
class PlannedJob:
    """One job of the workflow's DAG, as Snakemake's dry run plans it."""

    rule: str
    wildcards: Mapping[str, str]
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]


@dataclass(frozen=True)
class BranchFile:
    """One output of a model's branch and where it sits in the branch's order."""

    path: str  # relative to the workflow directory, as Snakemake names it
    order: int  # its job's depth in the branch: 0 for the first collection
    training_seed: int
    mtime: float


def parse_plan(text: str) -> list[PlannedJob]:
    """The planned jobs in ``text``, one JSON object a line (:func:`print_planned_jobs`), in
    Snakemake's order."""
    jobs = []
    for number, line in enumerate(text.splitlines(), start=1):
        if not line.strip():
            continue
        try:
            job = json.loads(line)
            jobs.append(
                PlannedJob(
                    str(job["rule"]),
                    {str(k): str(v) for k, v in (job.get("wildcards") or {}).items()},
                    tuple(str(f) for f in job.get("input") or ()),
                    tuple(str(f) for f in job.get("output") or ()),
                )
            )
        except (ValueError, KeyError, TypeError, AttributeError):
            raise FlynnError(
                f"flynn rerun: line {number} of the planned jobs is not a job (expected a JSON "
                "object with rule, wildcards, input and output)"
            ) from None
    return jobs


def print_planned_jobs(out: str | Path, snakemake_args: Sequence[str]) -> int:
    """Run Snakemake's dry run of ``snakemake_args`` in this process and write each job it
    plans to ``out``, one JSON object a line (rule, wildcards, input, output), as Snakemake's
    ``job_info`` log records carry them; Snakemake's own lines go where they always go. Returns
    Snakemake's exit status."""
    import logging

    from snakemake.cli import main as snakemake_main

    planned: list[dict] = []

    class PlannedJobs(logging.Handler):
        def emit(self, record: logging.LogRecord) -> None:
            if str(getattr(record, "event", "")) == JOB_INFO:
                planned.append(
                    {
                        "rule": record.rule_name,
                        "wildcards": dict(getattr(record, "wildcards", None) or {}),
                        "input": list(getattr(record, "input", None) or []),
                        "output": list(getattr(record, "output", None) or []),
                    }
                )

    # Snakemake replaces the handlers of its own logger when it starts; its records reach the
    # parent logger's too.
    handler = PlannedJobs(level=logging.INFO)
    parent = logging.getLogger("snakemake")
    parent.addHandler(handler)
    try:
        snakemake_main(list(snakemake_args))
        status = 0
    except SystemExit as exit:
        status = exit.code if isinstance(exit.code, int) else int(exit.code is not None)
    finally:
        parent.removeHandler(handler)
    write_text(out, "".join(json.dumps(job, sort_keys=True) + "\n" for job in planned))
    return status


# The Snakemake options that choose the workflow, its folder and its configuration: one value,
# or several (up to the next option).
# Where Snakemake looks for the workflow when no -s is given (this checkout: workflow/Snakefile).
SNAKEFILE_LOCATIONS = ("Snakefile", "snakefile", "workflow/Snakefile", "workflow/snakefile")
_WORKFLOW_OPTIONS = ("-s", "--snakefile", "-d", "--directory", "--profile", "--workflow-profile")
_CONFIG_OPTIONS = ("--configfile", "--configfiles", "-C", "--config")


def _workflow_arguments(extra: Sequence[str]) -> list[str]:
    """The arguments among ``extra`` that choose the workflow, its folder and configuration."""
    kept: list[str] = []
    several = False
    for k, arg in enumerate(extra):
        if several and not arg.startswith("-"):
            kept.append(arg)
            continue
        several = arg in _CONFIG_OPTIONS
        if several or arg.startswith(tuple(f"{o}=" for o in _WORKFLOW_OPTIONS + _CONFIG_OPTIONS)):
            kept.append(arg)
        elif arg in _WORKFLOW_OPTIONS and k + 1 < len(extra):
            kept += [arg, extra[k + 1]]
    return kept


def plan_command(extra: Sequence[str]) -> list[str]:
    """The Snakemake arguments of the dry run that plans every job of the DAG: the user's
    workflow, folder and configuration, and nothing else of their arguments, since a target,
    --omit-from or --until limits what the rerun runs, not what the branch is. The outputs a
    killed run left incomplete would stop a plain dry run; the rerun remakes them."""
    return ["--dry-run", "--forceall", "--rerun-incomplete", *_workflow_arguments(extra)]


def dry_run(snakemake_args: list[str]) -> str:
    """The jobs Snakemake's dry run of ``snakemake_args`` plans, one JSON object a line (run in
    a process of its own, :func:`print_planned_jobs`); a one-line error when it fails."""
    with tempfile.TemporaryDirectory(prefix="flynn-rerun-") as folder:
        out = Path(folder) / "planned.jsonl"
        command = [sys.executable, "-m", "flynn.rerun", str(out), *snakemake_args]
        result = subprocess.run(command, capture_output=True, text=True, check=False)
        if result.returncode != 0:
            lines = [line for line in (result.stderr + result.stdout).splitlines() if line.strip()]
            raise FlynnError(
                f"flynn rerun: snakemake --dry-run exited with {result.returncode}"
                + (f": {lines[-1].strip()}" if lines else "")
            )
        return out.read_text()


def _producers(jobs: Sequence[PlannedJob]) -> dict[str, int]:
    return {path: k for k, job in enumerate(jobs) for path in job.outputs}


def _lineage(jobs: Sequence[PlannedJob], target: str) -> set[int]:
    """The jobs ``target`` is made from, and its own."""
    producers = _producers(jobs)
    if target not in producers:
        raise FlynnError(f"flynn rerun: no job of the workflow makes {target}")
    found, todo = set(), [producers[target]]
    while todo:
        k = todo.pop()
        if k not in found:
            found.add(k)
            todo.extend(producers[path] for path in jobs[k].inputs if path in producers)
    return found


def model_runs(jobs: Sequence[PlannedJob], model: str) -> list[int]:
    """The training runs of ``model`` in the DAG (its jobs' ``training_seed`` wildcards)."""
    return sorted(
        {
            int(job.wildcards["training_seed"])
            for job in jobs
            if job.wildcards.get("model") == model and "training_seed" in job.wildcards
        }
    )


def run_table(jobs: Sequence[PlannedJob]) -> str:
    """The Table 1 the planned DAG makes: ``results/table1.tex``, or a named run's
    ``results/runs/<run>/table1.tex`` (flynn.variants)."""
    for job in jobs:
        for output in job.outputs:
            if job.rule == "make_table1" and Path(output).name == Path(TABLE).name:
                return output
    return TABLE


def branch_jobs(
    jobs: Sequence[PlannedJob], model: str, training_seed: int | None = None
) -> dict[int, int]:
    """{job index: depth} of ``model``'s branch (every training run, or only
    ``training_seed``'s): its jobs that Table 1 is made from, each at the length of the
    longest chain of branch jobs before it (DAG order: the first collection 0, the merged
    evaluations last)."""

    def own(job: PlannedJob) -> bool:
        return job.wildcards.get("model") == model and (
            training_seed is None or job.wildcards.get("training_seed") == str(training_seed)
        )

    members = {k for k in _lineage(jobs, run_table(jobs)) if own(jobs[k])}
    producers = _producers(jobs)
    before = {
        k: {producers[p] for p in jobs[k].inputs if producers.get(p) in members} for k in members
    }
    depth: dict[int, int] = {}
    while len(depth) < len(members):
        ready = [k for k in members if k not in depth and before[k] <= depth.keys()]
        if not ready:  # a DAG always has one; a listing that is no DAG must not hang
            raise FlynnError(f"flynn rerun: the jobs of {model}'s branch depend on each other")
        for k in ready:
            depth[k] = 1 + max((depth[d] for d in before[k]), default=-1)
    return depth


def branch_files(
    root: Path, jobs: Sequence[PlannedJob], model: str, training_seed: int | None = None
) -> list[BranchFile]:
    """Outputs of ``model``'s branch (every training run, or only ``training_seed``'s) that
    exist under ``root``, in DAG order (collection of iteration 1 first, merged evaluation
    last). ``jobs``: the workflow's DAG (:func:`parse_plan`); files of runs or models it
    does not hold are not part of any branch."""
    found = []
    for k, order in branch_jobs(jobs, model, training_seed).items():
        run = int(jobs[k].wildcards["training_seed"])
        for path in jobs[k].outputs:
            file = root / path
            if file.is_file():
                found.append(BranchFile(path, order, run, file.stat().st_mtime))
    return sorted(found, key=lambda f: (f.order, f.path))


def stale_files(
    root: Path,
    jobs: Sequence[PlannedJob],
    model: str,
    since: float,
    training_seed: int | None = None,
) -> list[BranchFile]:
    """Branch outputs older than ``since`` (not remade since the rerun started)."""
    return [f for f in branch_files(root, jobs, model, training_seed) if f.mtime < since]


def files_to_force(
    root: Path,
    jobs: Sequence[PlannedJob],
    model: str,
    since: float,
    training_seed: int | None = None,
) -> list[str]:
    """The earliest stale stage of each training run of the branch: forcing it reruns
    everything after it (runs interrupted at different stages each go on from their own)."""
    earliest: dict[int, int] = {}
    stale = stale_files(root, jobs, model, since, training_seed)
    for file in stale:
        earliest[file.training_seed] = min(earliest.get(file.training_seed, file.order), file.order)
    return [f.path for f in stale if f.order == earliest[f.training_seed]]


def _option(args: Sequence[str], names: tuple[str, ...]) -> str | None:
    """The value of the first of the options ``names`` in ``args`` (``-d DIR`` or ``--d=DIR``)."""
    for k, arg in enumerate(args):
        if arg in names and k + 1 < len(args):
            return args[k + 1]
        for name in names:
            if arg.startswith(name + "="):
                return arg.split("=", 1)[1]
    return None


def take_training_seed(args: Sequence[str]) -> tuple[int | None, list[str]]:
    """(K, the other arguments) for ``--training-seed K`` (or ``--training-seed=K``) among
    arguments otherwise meant for Snakemake; (None, args) without it."""
    if args and args[-1] == "--training-seed":
        raise FlynnError("--training-seed: expected a non-negative integer after it")
    value = _option(args, ("--training-seed",))
    if value is None:
        return None, list(args)
    if not value.isdigit():
        raise FlynnError(f"--training-seed: expected a non-negative integer, got {value!r}")
    rest, skip = [], False
    for k, arg in enumerate(args):
        if skip:
            skip = False
            continue
        if arg == "--training-seed" and k + 1 < len(args):
            skip = True
            continue
        if arg.startswith("--training-seed="):
            continue
        rest.append(arg)
    return int(value), rest


def _has_cores(args: Sequence[str]) -> bool:
    return any(
        a in {"-c", "-j", "--cores", "--jobs"} or a.startswith(("--cores=", "--jobs="))
        for a in args
    )


def snakemake_command(forced: Sequence[str], extra: Sequence[str]) -> list[str]:
    """The Snakemake call: the default target (Table 1, the figures and the analysis, so
    nothing that gathers all models is left stale), the forced files, incomplete outputs of a
    killed run remade, then the user's arguments."""
    command = [sys.executable, "-m", "snakemake", "--rerun-incomplete"]
    if forced:
        command += ["--forcerun", *forced]
    if not _has_cores(extra):
        command += ["--cores", "2"]
    return [*command, *extra]


def rerun(
    model: str,
    extra: Sequence[str] = (),
    root: str | Path | None = None,
    run: Callable[[list[str]], int] = lambda command: subprocess.call(command),
    log: Callable[[str], None] = print,
    training_seed: int | None = None,
    plan: Callable[[list[str]], str] = dry_run,
) -> int:
    """Rerun ``model``'s branch (all its training runs, or ``training_seed``'s alone) and
    Table 1; 0 when the branch is complete and Table 1's lineage audits clean, 1 otherwise (run
    it again to go on). ``root`` is where Snakemake runs: Snakemake's ``-d/--directory`` in
    ``extra``, else the current folder. ``plan`` runs the dry run that plans the DAG's jobs
    (:func:`plan_command`) and returns them as :func:`parse_plan` reads them; ``run`` runs the
    rerun itself."""
    root = Path(root or _option(extra, ("-d", "--directory")) or ".")
    has_snakefile = _option(extra, ("-s", "--snakefile")) is not None
    if not has_snakefile and not any((root / name).is_file() for name in SNAKEFILE_LOCATIONS):
        raise FlynnError(f"{root.resolve()}: no Snakefile here (run flynn rerun from the checkout)")
    locks = root / ".snakemake/locks"
    if locks.is_dir() and any(locks.iterdir()):
        raise FlynnError(
            f"{locks}: Snakemake's lock is held: another run is going in this folder, or one was "
            "killed; if none is running, release it with: snakemake --unlock"
        )
    name = model if training_seed is None else f"{model} --training-seed {training_seed}"
    log(f"rerun {name}: reading its branch from the workflow (snakemake --dry-run)")
    jobs = parse_plan(plan(plan_command(extra)))
    configured = model_runs(jobs, model)
    if not configured:
        raise FlynnError(
            f"flynn rerun: this configuration's workflow has no job of {model} "
            "(is it among dagger.models?)"
        )
    if training_seed is not None and training_seed not in configured:
        raise FlynnError(
            f"--training-seed {training_seed}: not a training run of this configuration "
            f"(dagger.training_seeds: {configured})"
        )
    marker_name = model if training_seed is None else f"{model}.seed{training_seed}"
    table = run_table(jobs)
    if table != TABLE:  # a named run's rerun of the model is not the default run's
        marker_name = f"{Path(table).parent.name}.{marker_name}"
    marker = root / MARKERS / f"{marker_name}.started"
    if marker.is_file():
        log(f"rerun {name}: going on with the rerun begun at {time.ctime(marker.stat().st_mtime)}")
    else:
        marker.parent.mkdir(parents=True, exist_ok=True)
        marker.write_text(f"flynn rerun {name} started {time.strftime('%Y-%m-%dT%H:%M:%S')}\n")
    since = marker.stat().st_mtime
    forced = files_to_force(root, jobs, model, since, training_seed)
    log(f"rerun {name}: forcing {len(forced)} file(s) of its branch: {' '.join(forced) or '-'}")
    code = run(snakemake_command(forced, extra))
    if code != 0:
        log(f"rerun {name}: snakemake exited with {code}; run flynn rerun {name} again to go on")
        return 1
    left = stale_files(root, jobs, model, since, training_seed)
    if left:
        log(
            f"rerun {name}: {len(left)} output(s) of the branch were not remade (first: "
            f"{left[0].path}); run flynn rerun {name} again to go on"
        )
        return 1
    report = audit(table, root)
    if not report.ok:
        log(f"rerun {name}: {table} does not audit clean: {describe_break(report)}")
        return 1
    marker.unlink()
    log(f"rerun {name}: branch remade and {table} audits clean ({len(report.order)} files)")
    return 0


if __name__ == "__main__":
    sys.exit(print_planned_jobs(sys.argv[1], sys.argv[2:]))
