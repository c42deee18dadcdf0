"""Provenance sidecars: ``<file>.prov.json`` beside every output of the pipeline.

A sidecar records what made the file (rule, wildcards, params, seeds), from what (sha256 of
each input), with which code (sha256 of the src/flynn tree and of environment.lock, git commit
and dirty flag, package versions) and when (UTC). ``flynn audit`` walks these records back.
"""

from __future__ import annotations

import datetime as dt
import hashlib
import importlib.metadata
import json
import logging
import platform
import subprocess
import sys
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import flynn
from flynn.io import SIDECAR_SUFFIX, read_json, sha256_file, write_json
from flynn.numerics import fingerprint_sha256

# 2: the numerical environment (numerics, numerics_sha256); 3: started_utc, output_size.
# Readers take every version: a field a version lacks reads as absent (flynn.provenance.crate).
SIDECAR_VERSION = 3

# Distributions whose versions can change a number; read from metadata, nothing is imported.
TRACKED_PACKAGES = (
    "flynn",
    "numpy",
    "scipy",
    "pandas",
    "pyarrow",
    "torch",
    "torchvision",
    "mujoco",
    "gymnasium",
    "scikit-learn",
    "scikit-image",
    "networkx",
    "matplotlib",
    "opencv-python-headless",
    "snakemake",
    "jsonschema",
    "pyyaml",
)


# Libraries whose presence in a job's process the sidecar records (``extra.libraries_loaded``):
# what the job could have computed with, and what its start-up paid for.
LOADED_LIBRARIES = (
    "matplotlib",
    "mlflow",
    "mujoco",
    "numpy",
    "pandas",
    "pyarrow",
    "scipy",
    "sklearn",
    "torch",
)


def libraries_loaded(names: Iterable[str] = LOADED_LIBRARIES) -> list[str]:
    """Which of ``names`` this process has imported."""
    return [name for name in names if name in sys.modules]


def sidecar_path(path: str | Path) -> Path:
    """The sidecar of ``path``: the same name with ``.prov.json`` appended."""
    path = Path(path)
    return path.with_name(path.name + SIDECAR_SUFFIX)


def package_dir() -> Path:
    """Folder of the imported flynn package (the tree whose hash is recorded)."""
    return Path(flynn.__file__).resolve().parent


def code_root() -> Path:
    """The checkout the running flynn package comes from (editable install), else the cwd.

    Its git commit and environment.lock describe the code that ran, whatever the workdir.
    """
    for folder in package_dir().parents:
        if (folder / "environment.lock").is_file() and (folder / "pyproject.toml").is_file():
            return folder
    return Path.cwd()


def tree_sha256(root: str | Path, pattern: str = "*.py") -> str:
    """Hash over (relative path, content hash) of every file matching ``pattern`` under root."""
    root = Path(root)
    digest = hashlib.sha256()
    for path in sorted(p for p in root.rglob(pattern) if "__pycache__" not in p.parts):
        digest.update(path.relative_to(root).as_posix().encode("utf-8") + b"\0")
        digest.update(sha256_file(path).encode("ascii") + b"\n")
    return digest.hexdigest()


def git_state(repo: str | Path = ".") -> dict[str, Any]:
    """Commit and dirty flag of the checkout at ``repo``; nulls outside a git checkout."""

    def git(*args: str) -> str | None:
        try:
            done = subprocess.run(
                ["git", "-C", str(repo), *args], capture_output=True, text=True, timeout=20
            )
        except (OSError, subprocess.TimeoutExpired):
            return None
        return done.stdout.strip() if done.returncode == 0 else None

    commit = git("rev-parse", "HEAD")
    if commit is None:
        return {"commit": None, "dirty": None}
    status = git("status", "--porcelain", "--untracked-files=no")
    return {"commit": commit, "dirty": bool(status) if status is not None else None}


def package_versions(names: Iterable[str] = TRACKED_PACKAGES) -> dict[str, str | None]:
    """Installed versions of ``names`` (None when a distribution is absent)."""
    versions: dict[str, str | None] = {}
    for name in names:
        try:
            versions[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            versions[name] = None
    return versions


def process_started_utc() -> str | None:
    """When this process started (UTC, seconds), or None where that cannot be read.

    Snakemake runs each job's script in a process of its own, so this is when the job
    started, its imports included (what Snakemake's benchmark times too)."""
    try:
        import psutil  # a dependency of Snakemake, present wherever a job runs

        started = psutil.Process().create_time()
    except Exception:  # no psutil, or no /proc: the start is then simply not recorded
        return None
    return dt.datetime.fromtimestamp(started, dt.UTC).isoformat(timespec="seconds")


def _jsonable(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, (str, int, float, bool)) or value is None:
        return value
    if hasattr(value, "item"):
        return value.item()
    return str(value)


def code_identity(repo: str | Path | None = None) -> dict[str, Any]:
    """The code and environment that ran: tree hash, lock hash, git state, versions, platform."""
    repo = Path(repo) if repo is not None else code_root()
    lock = repo / "environment.lock"
    return {
        "src_flynn_sha256": tree_sha256(package_dir()),
        "environment_lock_sha256": sha256_file(lock) if lock.is_file() else None,
        "git": git_state(repo),
        "packages": package_versions(),
        "python": platform.python_version(),
        "platform": platform.platform(),
    }


def build_record(
    *,
    rule: str,
    inputs: Iterable[str | Path],
    wildcards: Mapping[str, Any] | None = None,
    params: Mapping[str, Any] | None = None,
    seeds: Mapping[str, Any] | None = None,
    config_sha256: str | None = None,
    preset: str | None = None,
    device: str = "cpu",
    repo: str | Path | None = None,
    extra: Mapping[str, Any] | None = None,
    numerics: Mapping[str, Any] | None = None,
    started_utc: str | None = None,
) -> dict[str, Any]:
    """The provenance record shared by all outputs of one job (outputs add their own hash).

    ``numerics`` is the job's numerical environment (flynn.numerics.fingerprint), recorded
    with its hash so that two records can be told apart by it alone. ``started_utc`` is when
    the job started (default: when this process did, :func:`process_started_utc`).

    An input whose bytes are not those its own sidecar recorded (changed by hand since its job
    wrote it) is still read, as Snakemake asks, and named in the record
    (``inputs_changed_since_sidecar``) and in a warning."""
    input_hashes = {str(Path(p)): sha256_file(p) for p in inputs}
    changed = inputs_changed_since_sidecar(input_hashes)
    for path in changed:
        logging.getLogger("flynn").warning(
            "%s: its bytes are not those its sidecar recorded (changed by hand?); "
            "rule %s reads it as it is",
            path,
            rule,
        )
    return {
        "sidecar_version": SIDECAR_VERSION,
        "rule": rule,
        "wildcards": _jsonable(dict(wildcards or {})),
        "params": _jsonable(dict(params or {})),
        "seeds": _jsonable(dict(seeds or {})),
        "inputs": input_hashes,
        "config_sha256": config_sha256,
        "preset": preset,
        "device": device,
        **code_identity(repo),
        "numerics": _jsonable(dict(numerics)) if numerics is not None else None,
        "numerics_sha256": fingerprint_sha256(numerics) if numerics is not None else None,
        "extra": _jsonable(dict(extra or {})),
        "started_utc": started_utc or process_started_utc(),
        "created_utc": dt.datetime.now(dt.UTC).isoformat(timespec="seconds"),
        **({"inputs_changed_since_sidecar": changed} if changed else {}),
    }


def inputs_changed_since_sidecar(input_hashes: Mapping[str, str]) -> list[str]:
    """The inputs (path -> sha256 now) whose own sidecar recorded other bytes; inputs without
    a sidecar (raw data, files of no rule) are not judged."""
    changed = []
    for path, digest in input_hashes.items():
        sidecar = sidecar_path(path)
        if not sidecar.is_file():
            continue
        try:
            recorded = read_json(sidecar).get("output_sha256")
        except (OSError, ValueError):
            continue  # an unreadable sidecar is the audit's to name
        if recorded is not None and recorded != digest:
            changed.append(path)
    return changed


def write_sidecars(outputs: Iterable[str | Path], record: Mapping[str, Any]) -> list[Path]:
    """Write one sidecar per output: the shared record plus the output's own path, sha256 and
    size in bytes."""
    written = []
    for output in outputs:
        output = Path(output)
        entry = {
            **record,
            "output": str(output),
            "output_sha256": sha256_file(output),
            "output_size": output.stat().st_size,
        }
        target = sidecar_path(output)
        write_json(target, entry)
        written.append(target)
    return written


def read_sidecar(path: str | Path) -> dict[str, Any]:
    """The sidecar of ``path`` (pass the data file, not the sidecar)."""
    return read_json(sidecar_path(path))


def remove_stale_sidecars(outputs: Iterable[str | Path]) -> None:
    """Delete sidecars of outputs about to be rebuilt, so a failed job leaves none behind."""
    for output in outputs:
        sidecar_path(output).unlink(missing_ok=True)


def run_stamp(config: Mapping[str, Any], repo: str | Path | None = None) -> dict[str, str]:
    """What a figure or table carries about the run that made it: commit, the hash of the
    configuration its job read (``config``, its params' subset), preset, run name ("default"
    for the default run) and connectome source."""
    from flynn.config import config_sha256  # flynn.config stays free of provenance imports

    state = git_state(Path(repo) if repo is not None else code_root())
    commit = state["commit"] or "unknown"
    if state["dirty"]:
        commit += "-dirty"
    return {
        "commit": commit,
        "config_sha256": config_sha256(config),
        "preset": str(config.get("preset", "")),
        "run": str(config.get("run") or "default"),
        "connectome_source": str(config.get("connectome", {}).get("source", "")),
    }


def figure_metadata(stamp: Mapping[str, str], title: str) -> dict[str, dict[str, Any]]:
    """Metadata for :func:`flynn.analysis.figures.save_figure`, per file format: the PDF info
    dictionary allows only its standard keys; PNG text chunks take any."""
    keywords = "; ".join(f"{k}={v}" for k, v in stamp.items())
    return {
        # No CreationDate: the same inputs then give the same PDF bytes.
        "pdf": {"Title": title, "Creator": "flynn", "Keywords": keywords, "CreationDate": None},
        "png": {"Title": title, "Software": "flynn", **{f"flynn_{k}": v for k, v in stamp.items()}},
    }


def build_manifest(
    results: str | Path,
    exclude: Iterable[str | Path] = (),
    roots: Iterable[str | Path] | None = None,
    preset: str | None = None,
) -> dict[str, Any]:
    """Every sidecar under ``results`` whose file still exists, keyed by the file's path, and
    those of the files outside it they were made from (a named run's inputs from the default
    run, flynn.variants), so that every file traces back to its raw data. The default run's
    manifest leaves out the named runs under ``results/runs/``.

    With ``roots`` (a run's targets) it holds only those files and what they were made from:
    the files of that DAG, not whatever else lies in the folder. ``preset`` names the
    configuration that made them."""
    results = Path(results)
    skipped = {str(Path(p)) for p in exclude}
    named_runs = results / "runs"
    files = {}
    if roots is not None:
        for data in sorted(Path(p) for p in roots):
            if str(data) not in skipped and data.is_file() and sidecar_path(data).is_file():
                files[str(data)] = read_json(sidecar_path(data))
    else:
        for sidecar in sorted(results.rglob(f"*{SIDECAR_SUFFIX}")):
            data = Path(str(sidecar)[: -len(SIDECAR_SUFFIX)])
            if str(data) in skipped or not data.is_file() or named_runs in data.parents:
                continue
            files[str(data)] = read_json(sidecar)
    seen = {Path(p).resolve() for p in files}
    upstream = [p for record in files.values() for p in record.get("inputs") or {}]
    while upstream:
        path = upstream.pop()
        if Path(path).resolve() in seen or not Path(path).is_file():
            continue
        if not sidecar_path(path).is_file():
            continue
        seen.add(Path(path).resolve())
        files[path] = read_json(sidecar_path(path))
        upstream += list(files[path].get("inputs") or {})
    files = dict(sorted(files.items()))
    rules: dict[str, int] = {}
    tracked: dict[tuple[str, str], Mapping[str, Any]] = {}
    for record in files.values():
        rules[record.get("rule", "?")] = rules.get(record.get("rule", "?"), 0) + 1
        extra = record.get("extra") or {}
        entry = extra.get("tracking")
        if entry is not None:  # one per job, however many outputs carry it
            job = (record.get("rule", "?"), json.dumps(record.get("wildcards"), sort_keys=True))
            tracked[job] = entry
        # The runs a tracking writer wrote for other jobs (flynn.tracking.log_finished_jobs).
        for written in extra.get("tracked_jobs") or ():
            job = (written.get("rule", "?"), json.dumps(written.get("wildcards"), sort_keys=True))
            tracked[job] = written
    changed = [
        {"file": path, "inputs": record["inputs_changed_since_sidecar"]}
        for path, record in files.items()
        if record.get("inputs_changed_since_sidecar")
    ]
    return {
        "manifest_version": 1,
        "created_utc": dt.datetime.now(dt.UTC).isoformat(timespec="seconds"),
        **({"preset": preset} if preset is not None else {}),
        "files_per_rule": dict(sorted(rules.items())),
        # Files whose job read an input whose bytes were not those its sidecar recorded.
        "made_from_inputs_changed_since_sidecar": changed,
        # MLflow runs of the jobs (flynn.tracking): how many were tracked, how many failed.
        "tracking": {
            "jobs": len(tracked),
            "recorded": sum(1 for e in tracked.values() if e.get("run_id")),
            "failures": sum(int(e.get("failures") or 0) for e in tracked.values()),
            # Runs that killed jobs left RUNNING, closed as FAILED by a later job's write.
            "stale_closed": sum(int(e.get("stale_closed") or 0) for e in tracked.values()),
            "experiments": sorted({str(e.get("experiment")) for e in tracked.values()}),
        },
        "files": files,
    }


def changed_input_lines(results: str | Path, shown: int = 3) -> list[str]:
    """What a run's manifest (``results/provenance/manifest.json``) lists as made from inputs
    changed since their sidecars, as the lines said once at a run's end ([] when none, or
    when the run made no manifest)."""
    from flynn.errors import FlynnError
    from flynn.layout import MANIFEST

    manifest = Path(results) / MANIFEST
    if not manifest.is_file():  # a run of other targets, or one that failed before it
        return []
    try:
        changed = read_json(manifest).get("made_from_inputs_changed_since_sidecar") or []
    except (OSError, ValueError, FlynnError):
        return []
    if not changed:
        return []
    examples = "; ".join(f"{e['file']} <- {', '.join(e['inputs'])}" for e in changed[:shown])
    more = f" and {len(changed) - shown} more" if len(changed) > shown else ""
    return [
        f"flynn: {len(changed)} file(s) of this run were made from inputs whose bytes are not "
        f"those their sidecars recorded (changed by hand?): {examples}{more}; {manifest} lists "
        "them, `flynn audit` traces each"
    ]
