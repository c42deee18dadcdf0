"""What every workflow/scripts adapter shares: logging to the rule's log, one-line errors,
provenance sidecars for every output, and the job's MLflow run (flynn.tracking) for rules that
pass a tracking target in their resources.

An adapter is ~20 lines::

    from flynn.jobrun.rulekit import run_rule

    def body(job):
        ...  # one call into flynn, returns the seeds it used
        return {"seed": 3}

    run_rule(snakemake, body)
"""

from __future__ import annotations

import logging
import os
import sys
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from flynn import numerics, provenance, tracking
from flynn.config import config_sha256
from flynn.errors import FlynnError, OutputError
from flynn.io import is_no_space, leftover_temps, no_space_error, write_json
from flynn.jobrun import allocator
from flynn.jobs import RECORD_READS_VARIABLE, RecordingConfig, leaf_keys

LOG_FORMAT = "%(asctime)s %(levelname)s %(name)s: %(message)s"


@dataclass
class Job:
    """The parts of Snakemake's ``snakemake`` object an adapter uses, as plain Python."""

    rule: str
    input: Any
    output: Any
    params: Any
    wildcards: Mapping[str, Any]
    log: list[str]
    threads: int
    # The configuration this job reads: its params' ``config`` entry (flynn.jobs.job_config),
    # never Snakemake's whole config, so that what the job reads is what reruns it.
    config: Mapping[str, Any]
    logger: logging.Logger = field(default_factory=lambda: logging.getLogger("flynn"))
    # Where the job's MLflow run goes (off unless its rule passes tracking resources), and
    # what the body logs to it.
    tracking_target: tracking.TrackingTarget = field(
        default_factory=lambda: tracking.TrackingTarget("", "")
    )
    recorder: tracking.RunRecorder = field(default_factory=tracking.RunRecorder)
    tracking_errors: list[str] = field(default_factory=list)
    # What the body adds to the sidecars' ``extra`` entry (the evaluation runs the tracking
    # writer wrote, for instance).
    extra: dict[str, Any] = field(default_factory=dict)

    def track(self, record: Callable[[tracking.RunRecorder], None]) -> None:
        """Let ``record`` log to the job's MLflow run, only when the job is tracked; an error
        in it is a tracking failure (a warning and a count), never the job's."""
        if not self.tracking_target.enabled:
            return
        try:
            record(self.recorder)
        except Exception as error:  # whatever it was, it must not fail the job
            self.tracking_errors.append(f"{type(error).__name__}: {error}")
            self.logger.warning("tracking: part of the run not recorded (%s)", error)

    @property
    def input_paths(self) -> list[Path]:
        return [Path(p) for p in _flat(self.input)]

    @property
    def output_paths(self) -> list[Path]:
        return [Path(p) for p in _flat(self.output)]


def _flat(files: Any) -> list[str]:
    if files is None:
        return []
    if isinstance(files, (str, Path)):
        return [str(files)]
    flat: list[str] = []
    for item in files:
        flat.extend(_flat(item))
    return flat


def _params_dict(params: Any) -> dict[str, Any]:
    if params is None:
        return {}
    if isinstance(params, Mapping):
        return dict(params)
    items = getattr(params, "items", None)
    if callable(items):
        return dict(items())
    return {"params": list(params)}


def job_from_snakemake(smk: Any) -> Job:
    """Wrap the ``snakemake`` object a script receives."""
    return Job(
        rule=str(smk.rule),
        input=smk.input,
        output=smk.output,
        params=smk.params,
        wildcards=dict(smk.wildcards.items()) if hasattr(smk.wildcards, "items") else {},
        log=list(_flat(smk.log)),
        threads=int(getattr(smk, "threads", 1)),
        config=dict(_params_dict(smk.params).get("config") or {}),
        tracking_target=tracking.target_from_resources(getattr(smk, "resources", {})),
    )


def configure_logging(log_path: str | Path | None) -> logging.Logger:
    """Log to the rule's log file (and stderr), replacing handlers of a previous call."""
    root = logging.getLogger()
    for handler in list(root.handlers):
        root.removeHandler(handler)
        handler.close()
    root.setLevel(logging.INFO)
    formatter = logging.Formatter(LOG_FORMAT)
    handlers: list[logging.Handler] = [logging.StreamHandler(sys.stderr)]
    if log_path:
        Path(log_path).parent.mkdir(parents=True, exist_ok=True)
        handlers.append(logging.FileHandler(log_path, mode="w", encoding="utf-8"))
    for handler in handlers:
        handler.setFormatter(formatter)
        root.addHandler(handler)
    return logging.getLogger("flynn")


def _run_body(body: Callable[[Job], Mapping[str, Any] | None], job: Job) -> Mapping[str, Any]:
    """``body(job)``'s seeds; with FLYNN_RECORD_CONFIG_READS set, the keys of ``job.config``
    the body read go to a JSON file in that folder, beside the keys the rule passed."""
    folder = os.environ.get(RECORD_READS_VARIABLE)
    if not folder or not job.config:
        return body(job) or {}
    plain = job.config
    job.config = recording = RecordingConfig(plain)
    try:
        seeds = body(job) or {}
    finally:
        job.config = plain
    name = "-".join(f"{key}={value}" for key, value in sorted(dict(job.wildcards).items()))
    write_json(
        Path(folder) / job.rule / f"{name or 'job'}.json",
        {"rule": job.rule, "passed": sorted(leaf_keys(plain)), "read": sorted(recording.reads)},
    )
    return seeds


def _job_device(job: Job) -> str:
    """The torch device the job's models ran on: "cpu" for a job that loads no torch or
    reads no ``device`` key (nothing of it can have run elsewhere)."""
    if "torch" not in sys.modules or "device" not in (job.config or {}):
        return "cpu"
    from flynn.devices import resolve_device

    try:
        return str(resolve_device(job.config["device"]))
    except FlynnError:
        return "cpu"


def _track(job: Job, record: Mapping[str, Any]) -> dict[str, Any]:
    """Write the job's MLflow run (its config as params, the standard tags, what the body
    logged); the sidecar's ``tracking`` entry. Never raises."""
    target = job.tracking_target
    job.track(lambda recorder: recorder.log_params(job.config))
    outputs = job.output_paths
    sidecar = str(provenance.sidecar_path(outputs[0])) if outputs else ""
    job.track(lambda recorder: recorder.set_tags(tracking.standard_tags(record, sidecar)))
    name = tracking.run_name(job.rule, job.wildcards)
    outcome = tracking.flush(target, name, job.recorder, job.logger)
    entry = outcome.record(target)
    if job.tracking_errors:
        entry["failures"] += len(job.tracking_errors)
        entry["error"] = entry["error"] or job.tracking_errors[0]
    return entry


def run_rule(
    smk: Any,
    body: Callable[[Job], Mapping[str, Any] | None],
    *,
    job: Job | None = None,
    exit_on_error: bool = True,
    own_run: bool = True,
) -> None:
    """Run ``body`` for one Snakemake job: log set-up, one-line errors, sidecars for outputs.

    ``body`` returns the seeds it used (recorded in the sidecars) or None. With
    ``exit_on_error`` (the process is the job's own, a Snakemake script) a FlynnError exits
    with status 1. A job whose rule passes a tracking target gets an MLflow run of its own
    unless ``own_run`` is false (the tracking writer, which writes other jobs' runs).
    """
    job = job or job_from_snakemake(smk)
    job.logger = configure_logging(job.log[0] if job.log else None)
    mode = job.config.get("reproducibility") if job.config else None
    allocator.keep_freed_memory()
    provenance.remove_stale_sidecars(job.output_paths)
    # A job killed inside a write (kill -9, the OOM killer) left its temp file: only this
    # job writes it, so the next run of the job removes it.
    for output in job.output_paths:
        for leftover in leftover_temps(output):
            leftover.unlink(missing_ok=True)
            job.logger.info("removed %s, left by a killed write of %s", leftover, output.name)
    started = time.monotonic()
    job.logger.info("rule %s %s started", job.rule, dict(job.wildcards) or "")
    try:
        numerics.prepare_job(mode, job.threads, job.logger)
        seeds = _run_body(body, job)
        missing = [str(p) for p in job.output_paths if not p.exists()]
        if missing:
            raise FlynnError(f"rule {job.rule}: outputs not written: {', '.join(missing)}")
        device = _job_device(job)
        record = provenance.build_record(
            rule=job.rule,
            inputs=job.input_paths,
            wildcards=job.wildcards,
            params=_params_dict(job.params),
            seeds=seeds,
            config_sha256=config_sha256(job.config) if job.config else None,
            preset=job.config.get("preset") if job.config else None,
            device=device,
            numerics=numerics.fingerprint(mode, device),
            extra=job.extra,
        )
        if job.tracking_target.enabled and own_run:
            # The run's tags come from the record (one git query and config hash per job).
            record["extra"]["tracking"] = _track(job, record)
        # After the tracking write, which may have imported MLflow.
        record["extra"]["libraries_loaded"] = provenance.libraries_loaded()
        provenance.write_sidecars(job.output_paths, record)
    except Exception as error:
        problem = _one_line(job, error)
        if problem is None:
            # Not one of the pipeline's own errors (a bug): its traceback goes to the rule's
            # log as well as to the console, so that the log says why the job failed.
            job.logger.exception("rule %s failed", job.rule)
            if not exit_on_error:
                raise
            sys.exit(1)  # the traceback is on the console already, once
        job.logger.error("%s", problem)
        if not exit_on_error:
            if problem is error:
                raise
            raise problem from error
        print(f"flynn error: {problem}", file=sys.stderr)
        sys.exit(1)
    # CPU-seconds of the whole process, imports included: what the job cost however busy
    # the machine was (Snakemake's benchmark samples CPU time, and undercounts short jobs).
    job.logger.info(
        "rule %s done in %.1f s, %.1f CPU-s",
        job.rule,
        time.monotonic() - started,
        time.process_time(),
    )


def _one_line(job: Job, error: BaseException) -> FlynnError | None:
    """The one-line error a user sees for ``error``: a FlynnError as it is, a write on a full
    disk as an OutputError; an output not written also names the rule that writes it. None
    for anything else (a bug, shown with its traceback)."""
    if isinstance(error, OSError):
        if not is_no_space(error):
            return None
        error = no_space_error(error.filename or "an output")
    if isinstance(error, OutputError):
        return OutputError(f"{error}; rule {job.rule} writes it: free some space, then rerun")
    return error if isinstance(error, FlynnError) else None
