"""Retrain and re-evaluate one model: force its branch of the DAG, finish it after an
interruption, and prove the result with an audit of Table 1's lineage.

A branch is a model's DAgger files (``results/models/<model>/``) and its evaluation files
(``results/eval/<model>/``), of all its training runs or of one (``--training-seed K``:
``results/models/<model>/seed<K>/``, ``results/eval/<model>/seed<K>/``).
``flynn rerun MODEL`` leaves a marker when it starts; a branch output older than the marker
was not remade by this rerun and is stale. Each call forces the earliest stale stage (on the
first call: the iteration-1 collection shards), so everything after it reruns; after a kill,
the next call goes on from where the branch stopped instead of starting over. The marker goes
when no stale output is left and the audit passes.
"""

from __future__ import annotations

import math
import re
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from flynn.audit import audit, describe_break
from flynn.errors import FlynnError

TABLE = "results/table1.tex"
MARKERS = Path("results/.rerun")

# (pattern, stage within an iteration); evaluation comes after every iteration.
_RUN = r"[^/]+/seed\d+"
_RUN_FOLDER = re.compile(r"results/(?:models|eval)/[^/]+/seed(\d+)/")
_STAGES = (
    (re.compile(rf"results/models/{_RUN}/iter(\d+)/data/shard\d+\.parquet$"), 0),
    (
        re.compile(
            rf"results/models/{_RUN}/iter(\d+)/"
            r"(checkpoint\.pt|train_log\.parquet|validation\.json)$"
        ),
        1,
    ),
    (
        re.compile(
            rf"results/eval/{_RUN}/[^/]+/shard\d+\.(parquet|trajectories\.parquet|states\.npy)$"
        ),
        2,
    ),
    (re.compile(rf"results/eval/{_RUN}/[^/]+\.(parquet|trajectories\.parquet)$"), 3),
)


@dataclass(frozen=True)
class BranchFile:
    """One output of a model's branch and where it sits in the branch's order."""

    path: str  # relative to the workflow directory, as Snakemake names it
    order: tuple[float, int]
    mtime: float


def _run_part(model: str, training_seed: int | None) -> str:
    return model if training_seed is None else f"{model}/seed{training_seed}"


def branch_files(
    root: Path,
    model: str,
    training_seed: int | None = None,
    configured: Sequence[int] | None = None,
) -> list[BranchFile]:
    """Outputs of ``model``'s branch under ``root`` (every training run, or only
    ``training_seed``'s), in DAG order (collection of iteration 1 first, merged evaluation
    last). ``configured``: the runs of the configuration (dagger.training_seeds); folders of
    other runs are not part of the DAG and are left out. Provenance sidecars are not outputs."""
    found = []
    run = _run_part(model, training_seed)
    for folder in (root / "results/models" / run, root / "results/eval" / run):
        for file in folder.rglob("*") if folder.is_dir() else ():
            relative = file.relative_to(root).as_posix()
            if configured is not None and _run_of(relative) not in configured:
                continue
            for pattern, stage in _STAGES:
                match = pattern.search(relative)
                if match:
                    iteration = float(match.group(1)) if stage < 2 else math.inf
                    found.append(BranchFile(relative, (iteration, stage), file.stat().st_mtime))
                    break
    return sorted(found, key=lambda f: (f.order, f.path))


def _run_of(path: str) -> int | None:
    match = _RUN_FOLDER.search(path)
    return int(match.group(1)) if match else None


def stale_files(
    root: Path,
    model: str,
    since: float,
    training_seed: int | None = None,
    configured: Sequence[int] | None = None,
) -> list[BranchFile]:
    """Branch outputs older than ``since`` (not remade since the rerun started)."""
    files = branch_files(root, model, training_seed, configured)
    return [f for f in files if f.mtime < since]


def files_to_force(
    root: Path,
    model: str,
    since: float,
    training_seed: int | None = None,
    configured: Sequence[int] | None = None,
) -> list[str]:
    """The earliest stale stage of each training run of the branch: forcing it reruns
    everything after it (runs interrupted at different stages each go on from their own)."""
    earliest: dict[int | None, tuple[float, int]] = {}
    stale = stale_files(root, model, since, training_seed, configured)
    for file in stale:
        run = _run_of(file.path)
        earliest[run] = min(earliest.get(run, file.order), file.order)
    return [f.path for f in stale if f.order == earliest[_run_of(f.path)]]


def configured_training_seeds(extra: Sequence[str], snakefile_dir: Path) -> list[int]:
    """dagger.training_seeds of the configuration Snakemake will run: config.yaml beside the
    Snakefile plus the ``--configfile`` overlays among ``extra`` (``--config`` values on the
    command line are not read)."""
    from flynn import config as config_module

    files = [
        snakefile_dir / "config.yaml",
        *_option_values(extra, ("--configfile", "--configfiles")),
    ]
    try:
        resolved = config_module.load(*files)
    except (config_module.ConfigError, OSError) as error:
        raise FlynnError(f"flynn rerun: cannot read the configuration: {error}") from None
    return [int(seed) for seed in resolved["dagger"]["training_seeds"]]


def _option_values(args: Sequence[str], names: tuple[str, ...]) -> list[str]:
    """Every value of a Snakemake option that takes several (``--configfile a.yaml b.yaml``)."""
    values: list[str] = []
    for k, arg in enumerate(args):
        if arg in names:
            for value in args[k + 1 :]:
                if value.startswith("-"):
                    break
                values.append(value)
        else:
            values.extend(arg.split("=", 1)[1] for n in names if arg.startswith(n + "="))
    return values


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
) -> int:
    """Rerun ``model``'s branch (all its training runs, or ``training_seed``'s alone) and
    Table 1; 0 when the branch is complete and Table 1's lineage audits clean, 1 otherwise (run
    it again to go on). ``root`` is where Snakemake runs: Snakemake's ``-d/--directory`` in
    ``extra``, else the current folder."""
    root = Path(root or _option(extra, ("-d", "--directory")) or ".")
    has_snakefile = _option(extra, ("-s", "--snakefile")) is not None
    if not has_snakefile and not (root / "Snakefile").is_file():
        raise FlynnError(f"{root.resolve()}: no Snakefile here (run flynn rerun from the checkout)")
    locks = root / ".snakemake/locks"
    if locks.is_dir() and any(locks.iterdir()):
        raise FlynnError(
            f"{locks}: Snakemake's lock is held: another run is going in this folder, or one was "
            "killed; if none is running, release it with: snakemake --unlock"
        )
    snakefile = _option(extra, ("-s", "--snakefile"))
    configured = configured_training_seeds(extra, Path(snakefile).parent if snakefile else root)
    if training_seed is not None and training_seed not in configured:
        raise FlynnError(
            f"--training-seed {training_seed}: not a training run of this configuration "
            f"(dagger.training_seeds: {configured})"
        )
    name = model if training_seed is None else f"{model} --training-seed {training_seed}"
    marker = root / MARKERS / f"{_run_part(model, training_seed).replace('/', '.')}.started"
    if marker.is_file():
        log(f"rerun {name}: going on with the rerun begun at {time.ctime(marker.stat().st_mtime)}")
    else:
        marker.parent.mkdir(parents=True, exist_ok=True)
        marker.write_text(f"flynn rerun {name} started {time.strftime('%Y-%m-%dT%H:%M:%S')}\n")
    since = marker.stat().st_mtime
    forced = files_to_force(root, model, since, training_seed, configured)
    log(f"rerun {name}: forcing {len(forced)} file(s) of its branch: {' '.join(forced) or '-'}")
    code = run(snakemake_command(forced, extra))
    if code != 0:
        log(f"rerun {name}: snakemake exited with {code}; run flynn rerun {name} again to go on")
        return 1
    left = stale_files(root, model, since, training_seed, configured)
    if left:
        log(
            f"rerun {name}: {len(left)} output(s) of the branch were not remade (first: "
            f"{left[0].path}); run flynn rerun {name} again to go on"
        )
        return 1
    report = audit(TABLE, root)
    if not report.ok:
        log(f"rerun {name}: {TABLE} does not audit clean: {describe_break(report)}")
        return 1
    marker.unlink()
    log(f"rerun {name}: branch remade and {TABLE} audits clean ({len(report.order)} files)")
    return 0
