"""MLflow tracking: what a job writes to the store, concurrent writers, and failures that stay
warnings (never a failed job, never a changed output)."""

import json
import logging
import multiprocessing
import os
import signal
import socket
from types import SimpleNamespace

import pandas as pd
import pytest
from mlflow.tracking import MlflowClient

from flynn import tracking
from flynn.jobrun import rulekit
from flynn.provenance import build_manifest, sidecar_path


def _target(tmp_path, experiment="flynn/test/abc"):
    return tracking.TrackingTarget(f"sqlite:///{tmp_path / 'mlflow.db'}", experiment)


def _runs(target):
    client = MlflowClient(tracking_uri=target.uri)
    experiment = client.get_experiment_by_name(target.experiment)
    return client, client.search_runs([experiment.experiment_id]) if experiment else []


def test_a_flushed_run_has_its_params_metric_history_and_tags(tmp_path):
    recorder = tracking.RunRecorder()
    recorder.log_params({"dagger": {"train_steps": 3, "beta": [1.0, 0.5]}, "seed": 0})
    train_log = pd.DataFrame({"step": [0, 1, 2], "loss": [0.9, 0.5, 0.4], "grad_norm": 1.0})
    tracking.log_training(recorder, train_log, {"iteration": 1, "success_after": 0.25})
    recorder.set_tags({"flynn.model": "flynn"})
    target = _target(tmp_path)
    outcome = tracking.flush(target, "train_dagger model=flynn", recorder, logging.getLogger())
    assert outcome.failures == 0 and outcome.run_id
    client, runs = _runs(target)
    (run,) = runs
    assert run.info.run_id == outcome.run_id and run.info.status == "FINISHED"
    assert run.data.params["dagger.train_steps"] == "3"
    assert json.loads(run.data.params["dagger.beta"]) == [1.0, 0.5]
    history = client.get_metric_history(run.info.run_id, "loss")
    assert [(m.step, m.value) for m in sorted(history, key=lambda m: m.step)] == [
        (0, 0.9),
        (1, 0.5),
        (2, 0.4),
    ]
    assert run.data.metrics["validation_success"] == 0.25
    assert run.data.tags["flynn.model"] == "flynn"
    assert run.data.tags["mlflow.runName"] == "train_dagger model=flynn"


def _flush_many(uri, experiment, worker, count):
    target = tracking.TrackingTarget(uri, experiment)
    for k in range(count):
        recorder = tracking.RunRecorder()
        recorder.log_metric("k", k)
        recorder.set_tags({"worker": worker})
        outcome = tracking.flush(target, f"{worker}-{k}", recorder, logging.getLogger())
        assert outcome.failures == 0, outcome.error


def test_concurrent_jobs_lose_no_runs_in_one_sqlite_store(tmp_path):
    # Two processes start on a store that does not exist yet (both would create its schema).
    target = _target(tmp_path)
    context = multiprocessing.get_context("spawn")
    workers = [
        context.Process(target=_flush_many, args=(target.uri, target.experiment, f"w{w}", 4))
        for w in range(2)
    ]
    for worker in workers:
        worker.start()
    for worker in workers:
        worker.join(timeout=180)
        assert worker.exitcode == 0
    _, runs = _runs(target)
    assert sorted(r.info.run_name for r in runs) == sorted(
        f"w{w}-{k}" for w in range(2) for k in range(4)
    )


def test_a_failing_store_is_one_warning_and_a_count(tmp_path, caplog):
    calls = []

    def broken(target, name, recorder, progress):
        calls.append(name)
        raise RuntimeError("database is locked\nsecond line")

    target = _target(tmp_path)
    with caplog.at_level(logging.WARNING):
        outcome = tracking.flush(
            target, "job", tracking.RunRecorder(), logging.getLogger("t"), write=broken, backoff_s=0
        )
    assert (outcome.run_id, outcome.failures) == (None, 1)
    assert outcome.error == "RuntimeError: database is locked"
    assert len(calls) == tracking.ATTEMPTS
    warnings = [r for r in caplog.records if r.levelno == logging.WARNING]
    assert len(warnings) == 1 and "results are unaffected" in warnings[0].getMessage()
    # Off: nothing is attempted.
    off = tracking.flush(tracking.TrackingTarget("", "x"), "job", tracking.RunRecorder(), None)
    assert (off.run_id, off.failures) == (None, 0)


def test_a_retry_goes_on_with_the_same_run_without_logging_twice(tmp_path):
    target = _target(tmp_path)
    recorder = tracking.RunRecorder()
    for step in range(2500):  # three metric batches
        recorder.log_metric("loss", 1.0 / (step + 1), step)
    calls = []

    def flaky(target, name, recorder, progress):
        calls.append(dict(progress))
        if len(calls) == 1:  # the run and its first batch exist, then the store goes away
            tracking._write(
                target, name, tracking.RunRecorder(metrics=recorder.metrics[:1000]), progress
            )
            raise OSError("disk I/O error")
        return tracking._write(target, name, recorder, progress)

    outcome = tracking.flush(target, "job", recorder, logging.getLogger(), write=flaky, backoff_s=0)
    assert outcome.failures == 0 and len(calls) == 2 and calls[1]["metrics"] == 1000
    client, runs = _runs(target)
    assert len(runs) == 1 and runs[0].info.status == "FINISHED"
    assert len(client.get_metric_history(outcome.run_id, "loss")) == 2500


def test_a_held_lock_times_out_as_a_failure_not_a_hang(tmp_path):
    import fcntl

    target = _target(tmp_path)
    with open(f"{target.sqlite_file()}.lock", "a") as holder:
        fcntl.flock(holder, fcntl.LOCK_EX)
        with (
            pytest.raises(TimeoutError, match="held for more than"),
            tracking._store_lock(target, wait_s=0.2),
        ):
            pass


def _job(tmp_path, uri):
    output = tmp_path / "out.txt"
    smk = SimpleNamespace(
        rule="evaluate_policy",
        input=[],
        output=[str(output)],
        params=SimpleNamespace(items=lambda: [("config", {"preset": "tiny", "seed": 0})]),
        wildcards={"model": "flynn", "training_seed": "1", "condition": "blind", "shard": "0"},
        log=[str(tmp_path / "job.log")],
        threads=1,
        resources=SimpleNamespace(tracking_uri=uri, tracking_experiment="flynn/tiny/abc"),
    )
    return smk, output


def _body(job):
    job.output_paths[0].write_text("same bytes either way")
    job.recorder.log_metric("success_rate", 0.5)


def test_a_tracked_job_records_its_run_in_the_sidecar_and_the_manifest(tmp_path):
    smk, output = _job(tmp_path, f"sqlite:///{tmp_path / 'mlflow.db'}")
    rulekit.run_rule(smk, _body, exit_on_error=False)
    entry = json.loads(sidecar_path(output).read_text())["extra"]["tracking"]
    assert entry["failures"] == 0 and entry["experiment"] == "flynn/tiny/abc"
    client = MlflowClient(tracking_uri=entry["uri"])
    run = client.get_run(entry["run_id"])
    assert run.data.metrics["success_rate"] == 0.5
    assert run.data.params["preset"] == "tiny"
    tags = run.data.tags
    assert tags["flynn.rule"] == "evaluate_policy" and tags["flynn.training_seed"] == "1"
    assert tags["flynn.sidecar"] == str(sidecar_path(output))
    assert json.loads(tags["flynn.wildcards"])["condition"] == "blind"
    assert build_manifest(tmp_path)["tracking"] == {
        "jobs": 1,
        "recorded": 1,
        "failures": 0,
        "stale_closed": 0,
        "experiments": ["flynn/tiny/abc"],
    }


def _evaluation_job(tmp_path, shard, success):
    """An evaluation job as the workflow runs it now: no tracking target of its own."""
    smk, _ = _job(tmp_path, "")
    output = tmp_path / f"shard{shard}.parquet"
    smk.output = [str(output)]
    smk.wildcards = {**smk.wildcards, "shard": str(shard)}
    smk.log = [str(tmp_path / f"shard{shard}.log")]

    def body(job):
        frame = pd.DataFrame(
            {"success": success, "spl": 0.5, "duration_s": 3.0, "collisions": [0, 2]}
        )
        frame.to_parquet(job.output_paths[0], index=False)

    rulekit.run_rule(smk, body, exit_on_error=False)
    return output


def _finished(outputs):
    from flynn.provenance import read_sidecar

    return [
        tracking.FinishedJob(
            str(path),
            read_sidecar(path),
            tracking.evaluation_metrics(pd.read_parquet(path)),
            ("model", "training_seed", "condition", "shard"),
        )
        for path in outputs
    ]


def test_one_writer_logs_each_evaluation_job_as_the_job_would_have_once(tmp_path):
    outputs = [_evaluation_job(tmp_path, 0, [True, False]), _evaluation_job(tmp_path, 1, True)]
    record = json.loads(sidecar_path(outputs[0]).read_text())
    assert "tracking" not in record["extra"]  # the job wrote no run of its own
    target = _target(tmp_path, "flynn/tiny/abc")
    writer, _ = _job(tmp_path, target.uri)
    writer.rule, writer.wildcards = "track_evaluations", {}
    writer.output = [str(tmp_path / "evaluations.csv")]

    def body(job):
        job.output_paths[0].write_text("table")
        job.extra["tracked_jobs"] = tracking.log_finished_jobs(
            job.tracking_target, _finished(outputs), job.logger
        )

    rulekit.run_rule(writer, body, exit_on_error=False, own_run=False)
    _client, runs = _runs(target)
    by_name = {run.info.run_name: run for run in runs}
    assert sorted(by_name) == [
        f"evaluate_policy model=flynn training_seed=1 condition=blind shard={k}" for k in (0, 1)
    ]  # the writer has no run of its own
    run = by_name["evaluate_policy model=flynn training_seed=1 condition=blind shard=0"]
    assert run.data.metrics["success_rate"] == 0.5 and run.data.metrics["collisions_mean"] == 1
    assert run.data.metrics["episodes"] == 2 and run.data.params["preset"] == "tiny"
    tags = run.data.tags
    assert tags["flynn.rule"] == "evaluate_policy" and tags["flynn.shard"] == "0"
    assert tags["flynn.sidecar"] == str(sidecar_path(outputs[0]))
    assert tags["flynn.commit"] == (record["git"]["commit"] or "unknown")
    assert tags[tracking.OUTPUT_TAG] == record["output_sha256"]
    assert json.loads(tags["flynn.wildcards"])["condition"] == "blind"
    assert build_manifest(tmp_path)["tracking"] == {
        "jobs": 2,
        "recorded": 2,
        "failures": 0,
        "stale_closed": 0,
        "experiments": ["flynn/tiny/abc"],
    }
    # Written again (the writer reruns when any evaluation does): the runs already there for
    # the same bytes are reused; a shard whose episodes changed gets a run of its new bytes.
    first = {e["wildcards"]["shard"]: e["run_id"] for e in _tracked(tmp_path / "evaluations.csv")}
    again = tracking.log_finished_jobs(target, _finished(outputs), logging.getLogger())
    assert {e["wildcards"]["shard"]: e["run_id"] for e in again} == first
    assert len(_runs(target)[1]) == 2
    _evaluation_job(tmp_path, 1, False)
    third = tracking.log_finished_jobs(target, _finished(outputs), logging.getLogger())
    assert third[0]["run_id"] == first["0"] and third[1]["run_id"] != first["1"]
    assert len(_runs(target)[1]) == 3
    # Tracking off: nothing written, nothing to record.
    off = tracking.TrackingTarget("", "flynn/tiny/abc")
    assert tracking.log_finished_jobs(off, _finished(outputs), logging.getLogger()) == []


def test_a_store_that_fails_twice_in_a_row_is_not_tried_for_the_other_runs(tmp_path):
    outputs = [_evaluation_job(tmp_path, k, True) for k in range(3)]
    (tmp_path / "not-a-folder").write_text("")  # the store's folder cannot be made
    target = tracking.TrackingTarget(f"sqlite:///{tmp_path / 'not-a-folder/mlflow.db'}", "flynn")
    records = []
    log = logging.getLogger("flynn.test.writer")
    handler = logging.Handler(logging.WARNING)
    handler.emit = records.append
    log.addHandler(handler)
    try:
        entries = tracking.log_finished_jobs(target, _finished(outputs), log)
    finally:
        log.removeHandler(handler)
    assert [e["failures"] for e in entries] == [1, 1, 1]
    assert len({e["error"] for e in entries}) == 1
    warnings = [r.getMessage() for r in records]
    assert sum("not recorded in" in w for w in warnings) == 2, warnings
    assert "tracking: the 1 other run(s) of this job not tried after those failures" in warnings
    assert all("\n" not in w for w in warnings)


def _tracked(output):
    return json.loads(sidecar_path(output).read_text())["extra"]["tracked_jobs"]


def test_a_store_that_cannot_be_written_leaves_the_job_and_its_output_alone(tmp_path):
    blocker = tmp_path / "not_a_folder"
    blocker.write_text("")
    # The database's folder is a file: every attempt fails.
    smk, output = _job(tmp_path, f"sqlite:///{blocker / 'mlflow.db'}")
    rulekit.run_rule(smk, _body, exit_on_error=False)
    assert output.read_text() == "same bytes either way"
    entry = json.loads(sidecar_path(output).read_text())["extra"]["tracking"]
    assert entry["failures"] == 1 and entry["run_id"] is None
    log = (tmp_path / "job.log").read_text()
    assert log.count("tracking: not recorded") == 1
    assert build_manifest(tmp_path)["tracking"]["failures"] == 1


def test_an_error_while_recording_is_a_tracking_failure_not_the_jobs(tmp_path):
    smk, output = _job(tmp_path, f"sqlite:///{tmp_path / 'mlflow.db'}")

    def body(job):
        _body(job)
        job.track(lambda run: run.log_metric("bad", float("not a number")))

    rulekit.run_rule(smk, body, exit_on_error=False)
    entry = json.loads(sidecar_path(output).read_text())["extra"]["tracking"]
    assert entry["failures"] == 1 and entry["run_id"] and "ValueError" in entry["error"]
    assert "part of the run not recorded" in (tmp_path / "job.log").read_text()


def test_the_target_comes_from_the_rule_resources():
    target = tracking.target_from_resources({"tracking_uri": "http://x:5000"})
    assert target.enabled and target.sqlite_file() is None and target.experiment == "flynn"
    assert not tracking.target_from_resources(SimpleNamespace()).enabled
    assert tracking.TrackingTarget("sqlite:///results/mlflow.db", "e").sqlite_file().as_posix() == (
        "results/mlflow.db"
    )
    assert tracking.experiment_name("paper", "0123456789abcdef") == "flynn/paper/0123456789ab"


@pytest.mark.slow
def test_the_ui_server_serves_the_runs_over_its_rest_api(tmp_path):
    import socket
    import subprocess
    import sys
    import time
    import urllib.request

    target = _target(tmp_path)
    _flush_many(target.uri, target.experiment, "w", 2)
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    command = [sys.executable, "-m", "mlflow", "ui", "--backend-store-uri", target.uri]
    server = subprocess.Popen(
        [*command, "--host", "127.0.0.1", "--port", str(port), "--workers", "1"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        cwd=tmp_path,
        # Without MLflow's job runner (GenAI jobs, not what is read here): its four consumer
        # processes each import MLflow, seconds of CPU, and outlive a stopped server.
        env={**os.environ, "MLFLOW_SERVER_ENABLE_JOB_EXECUTION": "false"},
        # Its own session: the server's whole process tree stops with it.
        start_new_session=True,
    )
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 90
        while True:
            try:
                with urllib.request.urlopen(f"{base}/health", timeout=2) as answer:
                    if answer.status == 200:
                        break
            except OSError:
                pass
            assert server.poll() is None, server.stderr.read().decode()[-2000:]
            assert time.monotonic() < deadline, "mlflow ui did not answer within 90 s"
            time.sleep(0.5)
        experiment = _runs(target)[1][0].info.experiment_id
        request = urllib.request.Request(
            f"{base}/api/2.0/mlflow/runs/search",
            data=json.dumps({"experiment_ids": [experiment]}).encode(),
            headers={"Content-Type": "application/json"},
        )
        with urllib.request.urlopen(request, timeout=20) as answer:
            runs = json.loads(answer.read())["runs"]
        assert sorted(r["info"]["run_name"] for r in runs) == ["w-0", "w-1"]
    finally:
        os.killpg(server.pid, signal.SIGTERM)
        server.wait(timeout=30)


# A job writing its run, killed (SIGKILL) between creating the run and ending it: MLflow's
# log_batch blocks, so the run stays RUNNING while the process holds the store's lock.
_KILLED_WRITER = """
import logging, sys, time
from mlflow.tracking import MlflowClient
from flynn import tracking

def blocked(self, *args, **kwargs):
    print("writing", flush=True)
    time.sleep(600)

MlflowClient.log_batch = blocked
recorder = tracking.RunRecorder()
recorder.log_params({"seed": 0})
tracking.flush(tracking.TrackingTarget(sys.argv[1], sys.argv[2]), "killed job", recorder,
               logging.getLogger())
"""


def _killed_run(target):
    """A run left RUNNING by a job killed while it wrote it; its id."""
    import subprocess
    import sys

    writer = subprocess.Popen(
        [sys.executable, "-c", _KILLED_WRITER, target.uri, target.experiment],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert writer.stdout.readline().strip() == "writing"
    finally:
        writer.kill()
        writer.wait(timeout=30)
    _client, runs = _runs(target)
    (run,) = runs
    assert run.info.status == "RUNNING" and run.data.tags["flynn.pid"] == str(writer.pid)
    return run.info.run_id


def test_a_run_left_running_by_a_killed_job_is_closed_by_the_next_write(tmp_path, caplog):
    target = _target(tmp_path)
    stale = _killed_run(target)
    recorder = tracking.RunRecorder()
    recorder.log_metric("k", 1.0)
    with caplog.at_level(logging.WARNING):
        outcome = tracking.flush(target, "next job", recorder, logging.getLogger())
    assert outcome.failures == 0 and outcome.stale_closed == 1
    assert "1 run(s) left RUNNING by killed jobs now FAILED" in caplog.text
    client, runs = _runs(target)
    status = {run.info.run_id: run.info.status for run in runs}
    assert status == {stale: "FAILED", outcome.run_id: "FINISHED"}
    assert client.get_run(stale).data.tags[tracking.STALE_TAG] == "left RUNNING by a killed job"
    # Closed once: the write after that finds none.
    again = tracking.flush(target, "third job", tracking.RunRecorder(), logging.getLogger())
    assert again.stale_closed == 0


def test_a_write_that_fails_between_tries_keeps_its_run_from_another_jobs_stale_check(
    tmp_path, monkeypatch
):
    target = _target(tmp_path)
    first = tracking.RunRecorder()
    first.log_metric("k", 1.0)
    tries = []

    def failing_once(target, run_name, recorder, progress):
        tries.append(run_name)
        if len(tries) == 1:
            # The first try creates its run (RUNNING), then its write fails.
            client = MlflowClient(tracking_uri=target.uri)
            experiment = client.create_experiment(target.experiment)
            owner = {"flynn.host": socket.gethostname(), "flynn.pid": str(os.getpid())}
            progress.update(
                stale_closed=0,
                run_id=client.create_run(experiment, tags=owner).info.run_id,
                params=0,
                metrics=0,
            )
            raise OSError("disk I/O error")
        return tracking._write(target, run_name, recorder, progress)

    others = []
    pause = tracking.time.sleep

    def another_job_writes_meanwhile(seconds):
        # Between the two tries the store's lock is free: another job writes, and checks for
        # runs left RUNNING by killed jobs.
        others.append(tracking.flush(target, "other", tracking.RunRecorder(), logging.getLogger()))
        pause(0)

    monkeypatch.setattr(tracking.time, "sleep", another_job_writes_meanwhile)
    outcome = tracking.flush(target, "first job", first, logging.getLogger(), write=failing_once)
    (other,) = others
    assert other.failures == 0
    assert other.stale_closed == 0  # the first job's run was live, not left by a killed job
    assert outcome.failures == 0 and len(tries) == 2
    _client, runs = _runs(target)
    assert sorted(run.info.status for run in runs) == ["FINISHED", "FINISHED"]
    assert not any(tracking.STALE_TAG in run.data.tags for run in runs)


def test_the_manifest_counts_the_runs_of_killed_jobs_closed(tmp_path):
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    _killed_run(tracking.TrackingTarget(uri, "flynn/tiny/abc"))
    smk, output = _job(tmp_path, uri)
    rulekit.run_rule(smk, _body, exit_on_error=False)
    assert json.loads(sidecar_path(output).read_text())["extra"]["tracking"]["stale_closed"] == 1
    figures = build_manifest(tmp_path)["tracking"]
    assert figures["recorded"] == 1 and figures["stale_closed"] == 1
    assert "1 run(s) left RUNNING by killed jobs now FAILED" in (tmp_path / "job.log").read_text()


def test_flynn_closes_stale_runs_on_demand_and_leaves_other_projects_alone(tmp_path, capsys):
    from flynn import cli

    target = _target(tmp_path)
    stale = _killed_run(target)
    client = MlflowClient(tracking_uri=target.uri)
    other = client.create_run(client.create_experiment("someone-else")).info.run_id
    assert cli.main(["tracking", "close-stale", "--uri", target.uri]) == 0
    assert capsys.readouterr().out.startswith("1 run(s) left RUNNING by killed jobs closed")
    assert client.get_run(stale).info.status == "FAILED"
    assert client.get_run(other).info.status == "RUNNING"  # not one of flynn's experiments


def test_on_a_server_only_a_dead_process_on_this_host_makes_a_run_stale():
    import socket

    def run(host, pid):
        tags = {"flynn.host": host, "flynn.pid": str(pid)}
        return SimpleNamespace(info=SimpleNamespace(run_id="r"), data=SimpleNamespace(tags=tags))

    server = tracking.TrackingTarget("http://mlflow.example:5000", "flynn")
    here = socket.gethostname()
    assert not tracking._is_stale(run(here, os.getpid()), server, None)  # alive
    assert not tracking._is_stale(run("another-host", 2**22 + 1), server, None)
    # Another node's run, where the user says no job runs anywhere (close-stale --every-host).
    assert tracking._is_stale(run("another-host", 2**22 + 1), server, None, every_host=True)
    assert tracking._is_stale(run(here, 2**22 + 1), server, None)  # beyond pid_max: gone
    sqlite = tracking.TrackingTarget("sqlite:///x.db", "flynn")
    # The SQLite store's lock does not make a live writer's run stale, only a dead one's.
    assert not tracking._is_stale(run(here, os.getpid()), sqlite, None)
    assert tracking._is_stale(run(here, 2**22 + 1), sqlite, None)
    untagged = SimpleNamespace(info=SimpleNamespace(run_id="r"), data=SimpleNamespace(tags={}))
    assert tracking._is_stale(untagged, sqlite, None)  # an older flynn's, under the lock
    assert not tracking._is_stale(untagged, server, None)


def test_a_tracking_store_outside_the_results_folder_is_named_once(tmp_path):
    from flynn import config as flynn_config
    from flynn.runplan import tracking_notice

    from .conftest import REPO

    config = flynn_config.load(REPO / "config.yaml")
    assert tracking_notice(config, "results", tmp_path) is None  # results/mlflow.db
    inside = {**config, "tracking": {**config["tracking"], "uri": "sqlite:///results/x.db"}}
    assert tracking_notice(inside, "results", tmp_path) is None
    for uri in ("sqlite:////var/tmp/mlflow.db", "http://mlflow.example:5000"):
        elsewhere = {**config, "tracking": {**config["tracking"], "uri": uri}}
        assert tracking_notice(elsewhere, "results", tmp_path) == (
            f"tracking: MLflow runs go to {uri}, outside results/ (config key tracking.uri); "
            "results/ then holds every file of the run but those runs"
        )
    off = {**config, "tracking": {**config["tracking"], "enabled": False}}
    assert tracking_notice(off, "results", tmp_path) is None
