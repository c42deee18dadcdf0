"""Experiment tracking with MLflow: every training and evaluation job becomes one MLflow run.

By default the store is embedded, a SQLite file ``results/mlflow.db`` (no server); ``tracking.uri``
points the jobs at a team's MLflow server instead, which is what a cluster needs: SQLite's
locking is not safe on a shared (network) file system. One MLflow experiment per configuration
(the hash of the whole resolved configuration), so runs of one configuration sit together and
two configurations never mix; tags carry the commit, preset, model, training run, rule,
wildcards and the path of the job's provenance sidecar.

Who writes: a training job writes its own run when it ends (it imports MLflow only then).
Evaluation jobs import no MLflow: each leaves its episodes and their provenance sidecar, and one
later job (rule ``track_evaluations``, :func:`log_finished_jobs`) writes every evaluation
job's run from them, with the params, tags and metrics the job itself would have logged. So the
store has one writer for the evaluations, and a short job does not pay MLflow's import.

Tracking never changes results: a job records what it logs in memory and writes it in one go
after its outputs exist, and any failure (store locked past the retries, server down, MLflow
missing) is one warning in the job's log and a count in its provenance sidecar (summed by the
manifest), never a failed job. Several jobs share the SQLite file: each write holds an
exclusive lock on ``<db>.lock`` (MLflow's first write creates the schema, which two processes
must not do at once).

A job killed while it writes leaves its run RUNNING. Every write first closes such runs as
FAILED (tag ``flynn.closed_stale``), and ``flynn tracking close-stale`` does so on demand; the
job's sidecar counts them and the manifest sums the counts. A run is stale only when it was
started on this host by a process that no longer exists (the ``flynn.host`` and ``flynn.pid``
tags every run carries): a job retrying a failing write lets the SQLite store's lock go between
its tries, with its run still RUNNING, so holding the lock does not make every RUNNING run
another's leftover.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import logging
import os
import socket
import time
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

# MLflow's batch limits (REST API): metrics and params per log_batch call.
_METRICS_PER_BATCH = 1000
_PARAMS_PER_BATCH = 100
_PARAM_VALUE_LIMIT = 6000
ATTEMPTS = 4
LOCK_WAIT_S = 60.0
STALE_TAG = "flynn.closed_stale"
# The hash of the output a run was written from (the evaluation jobs' episodes): a run already
# in the store for the same bytes is not written twice.
OUTPUT_TAG = "flynn.output_sha256"
EXPERIMENT_PREFIX = "flynn"  # experiment_name's, and the default experiment's


@dataclass(frozen=True)
class TrackingTarget:
    """Where a job logs: an MLflow tracking URI ("" when tracking is off) and the experiment."""

    uri: str
    experiment: str

    @property
    def enabled(self) -> bool:
        return bool(self.uri)

    def sqlite_file(self) -> Path | None:
        """The database file of a ``sqlite:///`` URI (relative to the working folder)."""
        prefix = "sqlite:///"
        return Path(self.uri[len(prefix) :]) if self.uri.startswith(prefix) else None


def target_from_resources(resources: Any) -> TrackingTarget:
    """The target a rule passes in its resources (``tracking_uri``, ``tracking_experiment``);
    resources, not params, because where a job logs is not what it computes (changing the
    store must not rerun anything)."""
    get = resources.get if isinstance(resources, Mapping) else lambda k, d: getattr(resources, k, d)
    uri = get("tracking_uri", "") or ""
    return TrackingTarget(str(uri), str(get("tracking_experiment", "") or "flynn"))


def experiment_name(preset: str, config_sha256: str) -> str:
    """The MLflow experiment of one configuration."""
    return f"flynn/{preset}/{config_sha256[:12]}"


def flatten(values: Mapping[str, Any], prefix: str = "") -> dict[str, str]:
    """Nested mapping -> {"dagger.train_steps": "40", ...}; lists as JSON."""
    flat: dict[str, str] = {}
    for key, value in values.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            flat.update(flatten(value, f"{name}."))
        else:
            text = value if isinstance(value, str) else json.dumps(value)
            flat[name] = text[:_PARAM_VALUE_LIMIT]
    return flat


@dataclass
class RunRecorder:
    """What one job logs, held in memory until :func:`flush`."""

    params: dict[str, str] = field(default_factory=dict)
    metrics: list[tuple[str, float, int]] = field(default_factory=list)
    tags: dict[str, str] = field(default_factory=dict)

    def log_params(self, values: Mapping[str, Any]) -> None:
        """Nested values, flattened to dotted keys."""
        self.params.update(flatten(values))

    def log_metric(self, key: str, value: float, step: int = 0) -> None:
        self.metrics.append((key, float(value), int(step)))

    def log_metrics(self, values: Mapping[str, float], step: int = 0) -> None:
        for key, value in values.items():
            self.log_metric(key, value, step)

    def set_tags(self, values: Mapping[str, Any]) -> None:
        self.tags.update({k: str(v) for k, v in values.items()})


def log_training(recorder: RunRecorder, train_log: Any, summary: Mapping[str, Any]) -> None:
    """A training job's metrics: loss and gradient norm per step (the rows of its
    train_log.parquet) and the held-out validation success of the iteration."""
    for row in train_log.itertuples():
        recorder.log_metric("loss", row.loss, int(row.step))
        recorder.log_metric("grad_norm", row.grad_norm, int(row.step))
    iteration = int(summary["iteration"])
    for key, name in (("success_before", "validation_success_before"), ("success_after", None)):
        value = summary.get(key)
        if value is not None:
            recorder.log_metric(name or "validation_success", value, iteration)


def evaluation_metrics(episodes: Any) -> dict[str, float]:
    """An evaluation job's metrics over its episodes (one condition, one shard; a DataFrame
    with ``success``, ``spl``, ``duration_s`` and ``collisions`` per episode)."""
    solved = episodes["success"].astype(bool)
    return {
        "episodes": len(episodes),
        "success_rate": float(solved.mean()) if len(episodes) else float("nan"),
        "spl_mean": float(episodes["spl"].mean()),
        "duration_mean_s": float(episodes["duration_s"].mean()),
        "collisions_mean": float(episodes["collisions"].mean()),
    }


def run_name(rule: str, wildcards: Mapping[str, Any]) -> str:
    """A job's run name: the rule and its wildcards, ``evaluate_policy model=flynn ...``."""
    return " ".join([rule, *(f"{k}={v}" for k, v in wildcards.items())])


def standard_tags(record: Mapping[str, Any], sidecar: str) -> dict[str, str]:
    """Tags every tracked run carries (what made it, and where its provenance is), from the
    job's provenance ``record`` and the path of its first output's sidecar."""
    wildcards = dict(record.get("wildcards") or {})
    return {
        "flynn.rule": str(record["rule"]),
        "flynn.wildcards": json.dumps(wildcards, sort_keys=True),
        "flynn.commit": (record.get("git") or {}).get("commit") or "unknown",
        "flynn.config_sha256": record.get("config_sha256") or "",
        "flynn.preset": str(record.get("preset") or ""),
        "flynn.sidecar": sidecar,
        **{f"flynn.{k}": str(v) for k, v in wildcards.items()},
    }


@dataclass(frozen=True)
class TrackingOutcome:
    """What became of a job's tracking: its MLflow run id, or the failure; and how many runs
    left RUNNING by killed jobs its write closed as FAILED."""

    run_id: str | None
    failures: int
    error: str | None = None
    stale_closed: int = 0

    def record(self, target: TrackingTarget) -> dict[str, Any]:
        """The entry for the job's provenance sidecar."""
        return {
            "uri": target.uri,
            "experiment": target.experiment,
            "run_id": self.run_id,
            "failures": self.failures,
            "error": self.error,
            "stale_closed": self.stale_closed,
        }


def first_line(error: BaseException, limit: int = 300) -> str:
    """The first line of an error's message, cut at ``limit`` characters: MLflow wraps whole
    tracebacks and SQL statements into its messages."""
    text = str(error).strip().splitlines()
    line = text[0] if text else ""
    return line if len(line) <= limit else line[: limit - 3] + "..."


def _process_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process: alive
        return True
    return True


def _is_stale(run: Any, target: TrackingTarget, keep: str | None, every_host: bool = False) -> bool:
    """Whether ``run`` (RUNNING) was left by a killed job: one started on this host by a
    process that no longer exists, on any store. A writer between two tries of a failing write
    has let the SQLite store's lock go with its run still RUNNING, so the lock alone cannot
    tell; its process can. A run without the owner tags (written before flynn tagged them) is
    stale only under the SQLite store's lock, as then no writer holds it."""
    if run.info.run_id == keep:
        return False
    tags = run.data.tags
    pid = tags.get("flynn.pid", "")
    if "flynn.host" not in tags or not pid.isdigit():
        return target.sqlite_file() is not None
    if tags["flynn.host"] != socket.gethostname():
        # Another node's process cannot be asked from here: only a user who knows that no
        # job runs anywhere says so (flynn tracking close-stale --every-host).
        return every_host
    return not _process_alive(int(pid))


def close_stale_runs(
    client: Any, target: TrackingTarget, keep: str | None = None, every_host: bool = False
) -> int:
    """Close the runs of flynn's experiments left RUNNING by killed jobs as FAILED, tagged
    ``flynn.closed_stale``; how many. For the SQLite store, call it holding the store's lock."""
    from mlflow.entities import RunStatus

    experiments = [
        e.experiment_id
        for e in client.search_experiments()
        if e.name == EXPERIMENT_PREFIX or e.name.startswith(f"{EXPERIMENT_PREFIX}/")
    ]
    if not experiments:
        return 0
    running = client.search_runs(experiments, filter_string="attributes.status = 'RUNNING'")
    closed = 0
    for run in running:
        if _is_stale(run, target, keep, every_host):
            client.set_tag(run.info.run_id, STALE_TAG, "left RUNNING by a killed job")
            client.set_terminated(run.info.run_id, RunStatus.to_string(RunStatus.FAILED))
            closed += 1
    return closed


@contextlib.contextmanager
def _store_lock(target: TrackingTarget, wait_s: float = LOCK_WAIT_S) -> Iterator[None]:
    """An exclusive lock beside a SQLite store (no lock for a server); TimeoutError after
    ``wait_s`` (a holder stuck on a slow file system must not stall every job)."""
    database = target.sqlite_file()
    if database is None:
        yield
        return
    database.parent.mkdir(parents=True, exist_ok=True)
    with open(f"{database}.lock", "a") as handle:
        deadline = time.monotonic() + wait_s
        while True:
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                if time.monotonic() > deadline:
                    raise TimeoutError(f"{database}.lock held for more than {wait_s:g} s") from None
                time.sleep(0.05)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def _quiet_mlflow() -> None:
    """A server that is down must cost a job seconds, not MLflow's default minutes of HTTP
    retries (flush retries on its own); and an offline pipeline does not send MLflow's usage
    telemetry. Set only where the user has not chosen otherwise."""
    os.environ.setdefault("MLFLOW_HTTP_REQUEST_MAX_RETRIES", "1")
    os.environ.setdefault("MLFLOW_HTTP_REQUEST_TIMEOUT", "20")
    os.environ.setdefault("MLFLOW_DISABLE_TELEMETRY", "true")
    # Each HTTP retry is a warning of urllib3's; the failure, if it comes, is flynn's one line.
    logging.getLogger("urllib3.connectionpool").setLevel(logging.ERROR)


def _write(
    target: TrackingTarget, run_name: str, recorder: RunRecorder, progress: dict[str, Any]
) -> str:
    """Write (the rest of) the run; ``progress`` remembers the run and what is already logged,
    so that a retry neither creates a second run nor logs a metric twice."""
    from mlflow.entities import Metric, Param, RunStatus
    from mlflow.tracking import MlflowClient

    client = MlflowClient(tracking_uri=target.uri)
    if "stale_closed" not in progress:
        progress["stale_closed"] = close_stale_runs(client, target)
    if "run_id" not in progress:
        experiment = client.get_experiment_by_name(target.experiment)
        experiment_id = (
            experiment.experiment_id if experiment else client.create_experiment(target.experiment)
        )
        owner = {"flynn.host": socket.gethostname(), "flynn.pid": str(os.getpid())}
        run = client.create_run(experiment_id, run_name=run_name, tags={**recorder.tags, **owner})
        progress.update(run_id=run.info.run_id, params=0, metrics=0)
    run_id = progress["run_id"]
    now = int(time.time() * 1000)
    params = [Param(k, v) for k, v in sorted(recorder.params.items())]
    metrics = [Metric(k, v, now, step) for k, v, step in recorder.metrics]
    while progress["params"] < len(params):
        start = progress["params"]
        client.log_batch(run_id, params=params[start : start + _PARAMS_PER_BATCH])
        progress["params"] = start + _PARAMS_PER_BATCH
    while progress["metrics"] < len(metrics):
        start = progress["metrics"]
        client.log_batch(run_id, metrics=metrics[start : start + _METRICS_PER_BATCH])
        progress["metrics"] = start + _METRICS_PER_BATCH
    client.set_terminated(run_id, RunStatus.to_string(RunStatus.FINISHED))
    return run_id


def _mark_failed(target: TrackingTarget, run_id: str) -> None:
    """Best effort: a run left half-written is marked FAILED, not left RUNNING."""
    with contextlib.suppress(Exception):
        from mlflow.entities import RunStatus
        from mlflow.tracking import MlflowClient

        with _store_lock(target):
            MlflowClient(tracking_uri=target.uri).set_terminated(
                run_id, RunStatus.to_string(RunStatus.FAILED)
            )


def close_stale(target: TrackingTarget, every_host: bool = False) -> int:
    """:func:`close_stale_runs` on ``target``'s store, holding its lock (``flynn tracking
    close-stale``); a store that does not exist yet holds none. ``every_host``: the RUNNING
    runs of other hosts too (a shared store, no job running anywhere)."""
    database = target.sqlite_file()
    if database is not None and not database.exists():
        return 0
    _quiet_mlflow()
    from mlflow.tracking import MlflowClient

    with _store_lock(target):
        return close_stale_runs(
            MlflowClient(tracking_uri=target.uri), target, every_host=every_host
        )


def flush(
    target: TrackingTarget,
    run_name: str,
    recorder: RunRecorder,
    log: logging.Logger,
    *,
    write: Callable[[TrackingTarget, str, RunRecorder, dict[str, Any]], str] = _write,
    attempts: int = ATTEMPTS,
    backoff_s: float = 0.5,
) -> TrackingOutcome:
    """Write the recorded run to the store; never raises. Retries a failing write (a locked
    store, a server restarting) ``attempts`` times with growing pauses, going on with the same
    run; a run that never completes is marked FAILED and counted."""
    if not target.enabled:
        return TrackingOutcome(None, 0)
    error = None
    progress: dict[str, Any] = {}
    for attempt in range(attempts):
        try:
            _quiet_mlflow()
            import mlflow  # noqa: F401  (outside the lock: importing takes seconds)

            with _store_lock(target):
                run_id = write(target, run_name, recorder, progress)
            log.info("tracking: MLflow run %s in %s (%s)", run_id, target.experiment, target.uri)
            stale = int(progress.get("stale_closed", 0))
            if stale:
                log.warning("tracking: %d run(s) left RUNNING by killed jobs now FAILED", stale)
            return TrackingOutcome(run_id, 0, stale_closed=stale)
        except Exception as exc:  # tracking must never fail the job, whatever went wrong
            error = f"{type(exc).__name__}: {first_line(exc)}"
            if attempt + 1 < attempts:
                time.sleep(backoff_s * 2**attempt)
    if "run_id" in progress:
        _mark_failed(target, progress["run_id"])
    log.warning(
        "tracking: not recorded in %s after %d attempts (%s); results are unaffected",
        target.uri,
        attempts,
        error,
    )
    return TrackingOutcome(None, 1, error, stale_closed=int(progress.get("stale_closed", 0)))


@dataclass(frozen=True)
class FinishedJob:
    """What a finished job left for its MLflow run: the path of its first output, that
    output's provenance record (its sidecar), the metrics of the output, and the order of the
    job's wildcards in its rule (the sidecar keeps them sorted; the run's name lists them as
    Snakemake gave them to the job)."""

    output: str
    record: Mapping[str, Any]
    metrics: Mapping[str, float]
    wildcard_order: tuple[str, ...] = ()

    @property
    def wildcards(self) -> dict[str, Any]:
        recorded = dict(self.record.get("wildcards") or {})
        first = [key for key in self.wildcard_order if key in recorded]
        return {key: recorded[key] for key in [*first, *sorted(set(recorded) - set(first))]}

    @property
    def sidecar(self) -> str:
        from flynn.provenance import sidecar_path

        return str(sidecar_path(self.output))


def _written_outputs(target: TrackingTarget) -> dict[tuple[str, str], str]:
    """(sidecar, output sha256) -> run id, for the FINISHED runs of ``target``'s experiment
    that were written from a job's output (:data:`OUTPUT_TAG`); empty for a new experiment."""
    from mlflow.tracking import MlflowClient

    client = MlflowClient(tracking_uri=target.uri)
    experiment = client.get_experiment_by_name(target.experiment)
    if experiment is None:
        return {}
    written: dict[tuple[str, str], str] = {}
    token = None
    while True:
        page = client.search_runs(
            [experiment.experiment_id],
            filter_string="attributes.status = 'FINISHED'",
            max_results=5000,
            page_token=token,
        )
        for run in page:
            tags = run.data.tags
            if OUTPUT_TAG in tags:
                written[(tags.get("flynn.sidecar", ""), tags[OUTPUT_TAG])] = run.info.run_id
        token = page.token
        if not token:
            return written


def log_finished_jobs(
    target: TrackingTarget, jobs: list[FinishedJob], log: logging.Logger
) -> list[dict[str, Any]]:
    """Write the MLflow run of each finished job in ``jobs`` as the job would have written it
    itself (its configuration as params, :func:`standard_tags`, its metrics) plus the hash of
    its output (:data:`OUTPUT_TAG`). A job whose run for the same output bytes is already in
    the store is not written again. Returns one entry per job for the writer's sidecar (the
    job's rule and wildcards and :meth:`TrackingOutcome.record`); never raises."""
    if not target.enabled:
        return []
    try:
        _quiet_mlflow()
        import mlflow  # noqa: F401  (outside the lock: importing takes seconds)

        with _store_lock(target):
            written = _written_outputs(target)
    except Exception as exc:  # the runs are then written again: a duplicate, not a loss
        log.warning(
            "tracking: could not list the runs already in %s (%s: %s)",
            target.uri,
            type(exc).__name__,
            first_line(exc),
        )
        written = {}
    entries = []
    failed: TrackingOutcome | None = None
    failures_in_a_row = skipped = 0
    for job in jobs:
        record = job.record
        identity = {"rule": record["rule"], "wildcards": job.wildcards}
        known = written.get((job.sidecar, str(record.get("output_sha256"))))
        if known is not None:
            entries.append({**identity, **TrackingOutcome(known, 0).record(target)})
            continue
        if failed is not None:
            # The store failed every try of the last two writes (a full disk, a server down):
            # the others would fail alike, each after its retries; they are counted, not tried.
            entries.append({**identity, **failed.record(target)})
            skipped += 1
            continue
        recorder = RunRecorder()
        recorder.log_params((record.get("params") or {}).get("config") or {})
        recorder.set_tags(
            {**standard_tags(record, job.sidecar), OUTPUT_TAG: str(record.get("output_sha256"))}
        )
        recorder.log_metrics(job.metrics)
        outcome = flush(target, run_name(record["rule"], identity["wildcards"]), recorder, log)
        entries.append({**identity, **outcome.record(target)})
        # One failure may be the run's own; two in a row, after every retry, are the store.
        failures_in_a_row = failures_in_a_row + 1 if outcome.failures else 0
        if failures_in_a_row == 2:
            failed = TrackingOutcome(None, 1, outcome.error)
    if skipped:
        log.warning(
            "tracking: the %d other run(s) of this job not tried after those failures", skipped
        )
    return entries
