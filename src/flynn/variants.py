"""Named runs side by side: a run's results folder, and the default run's files it may reuse.

The configuration's ``run`` names a run. The default run (``run: ""``) writes under
``results/``; a named run writes under ``results/runs/<run>/`` and never into ``results/``, so
a control or an overlay cannot overwrite the default's files.

A named run reads a file of the default run instead of making its own copy when that is
exact: when every file in the file's lineage (its provenance sidecar's inputs, and theirs,
down to the raw data) was made by the job this run would run for it. For each sidecar in the
lineage the check asks for the same rule and wildcards giving the same params (the job
configuration, ``config``, and the rest) under this run's rules, the same ``src/flynn`` tree and
``environment.lock``, the rule adapters in ``workflow/`` unchanged since the sidecar's commit,
and the file still of the size it was written at. The labels ``preset`` and ``run`` are left
out of the comparison: they name a run and change no number. Whatever fails the check, the
named run builds in its own folder; a reused file is an input of the named run's DAG, which
has no rule that writes it, so Snakemake never rebuilds it from there.

This module imports nothing heavier than the standard library and flynn.io, so that the
Snakefile reads it without loading torch.
"""

from __future__ import annotations

import json
import re
import subprocess
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from flynn import layout
from flynn.errors import FlynnError
from flynn.io import SIDECAR_SUFFIX, read_json, write_json

DEFAULT_RESULTS = layout.RESULTS
RUNS_FOLDER = "runs"
# A run's name is a folder name: lower-case letters, digits, '-' and '_'.
RUN_NAME = re.compile(r"^[a-z0-9][a-z0-9_-]*$")
# Keys of a job's configuration that label the run and change no number.
LABEL_KEYS = ("preset", "run")
# Rules whose files a named run may reuse: the chain from the raw data to a training run's
# evaluation. The tables, figures and analyses are the run's own.
REUSABLE_RULES = (
    "make_synthetic",
    "download_flywire",
    "prepare_connectome",
    "make_smallworld",
    "make_rewired",
    "make_null_wiring",
    "download_imagenet_weights",
    "collect_dagger",
    "train_dagger",
    "evaluate_policy",
    "merge_evaluation",
)
# Where the rule adapters and their environment live: a change there since a sidecar's commit
# may change what its job writes, which the src/flynn tree hash does not see.
ADAPTER_PATHS = ("workflow/scripts", "workflow/envs")


def results_folder(run: str) -> str:
    """The results folder of run ``run`` ("" is the default run): ``results`` or
    ``results/runs/<run>``; a one-line error for a name that is not a folder name."""
    if not run:
        return DEFAULT_RESULTS
    if not RUN_NAME.match(run):
        raise ValueError(
            f"config key 'run': {run!r} is not a run name (expected lower-case letters, digits, "
            "'-' and '_', starting with a letter or digit)"
        )
    return f"{DEFAULT_RESULTS}/{RUNS_FOLDER}/{run}"


def folder_stamp(results: str | Path) -> Path:
    """Where a results folder records the preset its files were made by: written when a run
    starts executing in it, read before the next run's DAG is built."""
    return Path(results) / layout.FOLDER_STAMP


def preset_chain(config: Mapping[str, Any], configfiles: Iterable[str | Path] = ()) -> list[str]:
    """The presets a run's configuration is made of, in order: the base's, each overlay's that
    names one, and the final one where ``--config`` set it. Overlays that name no preset (a
    user's changed keys) add nothing: within one preset a changed key reruns what reads it."""
    from flynn.config import find_repo_root, load_yaml

    chain = []
    for path in [find_repo_root() / "config.yaml", *configfiles]:
        try:
            named = (load_yaml(path) or {}).get("preset")
        except (FlynnError, OSError, AttributeError):
            named = None
        if named:
            chain.append(str(named))
    if not chain or chain[-1] != config["preset"]:
        chain.append(str(config["preset"]))
    return chain


def check_folder(
    results: str | Path, config: Mapping[str, Any], configfiles: Iterable[str | Path] = ()
) -> None:
    """Refuse, in one line naming both, a run whose presets (:func:`preset_chain`) are not
    those the files in ``results`` were made by: two presets in one folder (the tiny preset
    and then the default; ``tiny.yaml spread.yaml`` and then ``spread.yaml`` alone) would mix
    their files in its Table 1, figures, manifest and crate. A folder without a stamp takes
    any preset; the check runs before the DAG is built, dry runs included."""
    stamp = folder_stamp(results)
    if not stamp.is_file():
        return
    try:
        made_by = read_json(stamp)
    except (OSError, ValueError) as error:
        raise FlynnError(
            f"{stamp}: unreadable ({error}); delete it if {results} is empty"
        ) from None
    this = preset_chain(config, configfiles)
    folder = made_by.get("presets") or [made_by.get("preset")]
    if folder == this:
        return
    given = " ".join(made_by.get("configfiles") or []) or "no --configfile"
    raise FlynnError(
        f"{results}: holds the files of preset {' + '.join(map(str, folder))} ({given}; "
        f"{stamp}), not of this run's preset {' + '.join(this)}: give this run a folder of "
        f"its own (--config run=NAME writes under {DEFAULT_RESULTS}/{RUNS_FOLDER}/NAME, reading "
        "the files it shares with the default run), or empty the folder first"
    )


def stamp_folder(
    results: str | Path, config: Mapping[str, Any], configfiles: Iterable[str | Path]
) -> None:
    """Record in ``results`` the presets of the run starting there, its name and the
    ``--configfile`` options that gave it (the rebuild commands the jobs print repeat them;
    Snakemake's own record of ``--config`` values holds the overlays' keys too, so only the
    run's name is kept of those)."""
    configfiles = [str(path) for path in configfiles]
    write_json(
        folder_stamp(results),
        {
            "preset": config["preset"],
            "presets": preset_chain(config, configfiles),
            "run": config.get("run") or "",
            "configfiles": configfiles,
        },
    )


def current_code() -> dict[str, str | None]:
    """This checkout's ``src_flynn_sha256`` and ``environment_lock_sha256``, as the sidecars
    record them (flynn.provenance.code_identity)."""
    from flynn import provenance

    lock = provenance.code_root() / "environment.lock"
    return {
        "src_flynn_sha256": provenance.tree_sha256(provenance.package_dir()),
        "environment_lock_sha256": provenance.sha256_file(lock) if lock.is_file() else None,
    }


def without_labels(job_config: Mapping[str, Any]) -> dict[str, Any]:
    """A job's configuration without the keys that only name its run."""
    return {key: value for key, value in job_config.items() if key not in LABEL_KEYS}


@dataclass
class Reuse:
    """Which of the default run's files a named run may read as its own.

    ``params_of(rule, wildcards)``: the params this run's ``rule`` gives its job with those
    wildcards (a mapping with attribute access), ``config`` included; KeyError or
    AttributeError when the run has no such rule. ``code``: the current ``src_flynn_sha256``
    and ``environment_lock_sha256``. ``repo``: the checkout, for the adapters' git history.
    """

    params_of: Callable[[str, Any], Mapping[str, Any]]
    code: Mapping[str, str | None]
    repo: Path
    _verdicts: dict[str, str | None] = field(default_factory=dict)
    _adapters_unchanged: dict[str, bool] = field(default_factory=dict)

    def why_not(self, path: str | Path) -> str | None:
        """None when ``path`` (a file of the default run) and its whole lineage may be reused;
        otherwise the first reason found, naming the file."""
        key = str(Path(path))
        if key not in self._verdicts:
            self._verdicts[key] = None  # a cycle cannot occur; this stops one anyway
            self._verdicts[key] = self._check(key)
        return self._verdicts[key]

    def all_reusable(self, paths: Iterable[str | Path]) -> bool:
        """Whether every one of ``paths`` may be reused."""
        return all(self.why_not(path) is None for path in paths)

    def _check(self, path: str) -> str | None:
        data = Path(path)
        sidecar = Path(path + SIDECAR_SUFFIX)
        if not data.is_file() or not sidecar.is_file():
            return f"{path}: not built by the default run"
        try:
            record = read_json(sidecar)
        except (OSError, ValueError) as error:
            return f"{sidecar}: unreadable ({error})"
        rule = record.get("rule")
        if rule not in REUSABLE_RULES:
            return f"{path}: made by rule {rule!r}, which a named run does not reuse"
        if record.get("output_size") != data.stat().st_size:
            return f"{path}: changed since its job wrote it"
        for name in ("src_flynn_sha256", "environment_lock_sha256"):
            if record.get(name) != self.code.get(name):
                return f"{path}: made by other code ({name})"
        if not self._adapters_unchanged_since(record.get("git") or {}):
            return f"{path}: the rule adapters changed since the commit that made it"
        wildcards = record.get("wildcards") or {}
        recorded = dict(record.get("params") or {})
        try:
            ours = json.loads(json.dumps(dict(self.params_of(rule, _Wildcards(wildcards)))))
        except (KeyError, AttributeError) as error:
            return f"{path}: this run has no such job ({error})"
        if without_labels(ours.pop("config", {})) != without_labels(recorded.pop("config", {})):
            return f"{path}: this run configures rule {rule} otherwise"
        for name in sorted({*ours, *recorded}):
            if ours.get(name) != recorded.get(name):
                return f"{path}: this run gives rule {rule} another {name}"
        for upstream in record.get("inputs") or {}:
            reason = self.why_not(upstream)
            if reason is not None:
                return reason
        return None

    def _adapters_unchanged_since(self, git: Mapping[str, Any]) -> bool:
        commit = git.get("commit")
        if not commit or git.get("dirty") is not False:
            return False
        if commit not in self._adapters_unchanged:
            done = subprocess.run(
                ["git", "-C", str(self.repo), "diff", "--quiet", commit, "--", *ADAPTER_PATHS],
                capture_output=True,
                timeout=60,
                check=False,
            )
            self._adapters_unchanged[commit] = done.returncode == 0
        return self._adapters_unchanged[commit]


def describe(run: str, what: str, files: Iterable[str | Path], reuse: Reuse) -> str:
    """One line of a named run's start: whether it reads ``what`` (its ``files``) from the
    default run, or why it makes its own."""
    reason = next((r for r in map(reuse.why_not, files) if r), None)
    if reason is None:
        return f"run {run}: {what}: read from the default run"
    return f"run {run}: {what}: made in this run ({reason})"


class _Wildcards(dict):
    """A sidecar's wildcards with the attribute access of Snakemake's."""

    def __getattr__(self, name: str) -> Any:
        try:
            return self[name]
        except KeyError:
            raise AttributeError(name) from None
