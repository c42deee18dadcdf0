import json
import re
import time

import pytest

from flynn.config import config_sha256
from flynn.errors import InputError
from flynn.jobrun.rulekit import Job, run_rule


def _job(tmp_path, outputs):
    source = tmp_path / "in.txt"
    source.write_text("data")
    return Job(
        rule="demo",
        input=[str(source)],
        output=[str(p) for p in outputs],
        params={"a": 1},
        wildcards={"model": "flynn"},
        log=[str(tmp_path / "logs" / "demo.log")],
        threads=1,
        config={"preset": "tiny", "seed": 0},
    )


def test_run_rule_logs_and_writes_a_sidecar_per_output(tmp_path):
    outputs = [tmp_path / "a.txt", tmp_path / "b.txt"]

    def body(job):
        job.logger.info("working on %s", job.wildcards["model"])
        busy = time.process_time() + 0.2
        while time.process_time() < busy:  # 0.2 CPU-s of work, which the log must count
            pass
        for path in job.output_paths:
            path.write_text("ok")
        return {"seed": 11}

    run_rule(None, body, job=_job(tmp_path, outputs))
    for path in outputs:
        record = json.loads((tmp_path / f"{path.name}.prov.json").read_text())
        assert record["rule"] == "demo" and record["seeds"] == {"seed": 11}
        assert record["preset"] == "tiny" and len(record["config_sha256"]) == 64
    log = (tmp_path / "logs" / "demo.log").read_text()
    assert "working on flynn" in log
    seconds, cpu = re.search(r"rule demo done in ([\d.]+) s, ([\d.]+) CPU-s", log).groups()
    assert float(cpu) >= 0.2 and float(seconds) >= 0.2


def test_flynn_errors_exit_with_one_line_and_no_sidecar(tmp_path, capsys):
    output = tmp_path / "a.txt"
    (tmp_path / "a.txt.prov.json").write_text("stale")

    def body(job):
        raise InputError("x.csv.gz: column syn_count: expected integer synapse counts")

    with pytest.raises(SystemExit) as stop:
        run_rule(None, body, job=_job(tmp_path, [output]))
    assert stop.value.code == 1
    assert "flynn error: x.csv.gz: column syn_count" in capsys.readouterr().err
    assert not (tmp_path / "a.txt.prov.json").exists()
    assert "expected integer synapse counts" in (tmp_path / "logs" / "demo.log").read_text()


def test_missing_output_is_an_error(tmp_path):
    with pytest.raises(Exception, match="outputs not written"):
        run_rule(
            None,
            lambda job: None,
            job=_job(tmp_path, [tmp_path / "never.txt"]),
            exit_on_error=False,
        )


def test_a_recorded_job_notes_the_config_keys_its_body_read(tmp_path, monkeypatch):
    folder = tmp_path / "reads"
    monkeypatch.setenv("FLYNN_RECORD_CONFIG_READS", str(folder))
    output = tmp_path / "a.txt"
    job = _job(tmp_path, [output])
    job.config = {"preset": "tiny", "seed": 0, "evaluation": {"episodes": 3, "max_steps": 9}}

    def body(job):
        assert isinstance(job.config, dict)
        output.write_text(str({**job.config["evaluation"]}["episodes"] + job.config["seed"]))

    run_rule(None, body, job=job)
    record = json.loads((folder / "demo" / "model=flynn.json").read_text())
    assert record == {
        "rule": "demo",
        "passed": ["evaluation.episodes", "evaluation.max_steps", "preset", "seed"],
        "read": ["evaluation.episodes", "evaluation.max_steps", "seed"],
    }
    # The sidecar hashes the plain configuration, not the recording one.
    sidecar = json.loads((tmp_path / "a.txt.prov.json").read_text())
    assert sidecar["config_sha256"] == config_sha256(job.config)
    assert type(job.config) is dict


def test_a_full_disk_in_a_job_is_one_line_naming_the_file_and_the_rule(full_disk, tmp_path):
    from flynn.errors import OutputError
    from flynn.io import write_bytes

    target = full_disk / "checkpoint.pt"

    def body(job):
        write_bytes(target, b"x" * 200_000)

    job = _job(tmp_path, [target])
    with pytest.raises(OutputError) as error:
        run_rule(None, body, job=job, exit_on_error=False)
    text = str(error.value)
    assert text.startswith(f"{target}: not written, no space left on device (")
    assert text.endswith(f" free in {full_disk}); rule demo writes it: free some space, then rerun")
    assert text in (tmp_path / "logs" / "demo.log").read_text()


def test_a_full_disk_outside_the_io_layer_is_the_same_one_line(tmp_path, capsys):
    import errno
    import os

    def body(job):  # e.g. a library writing on its own: its OSError carries the file name
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(job.output_paths[0]))

    job = _job(tmp_path, [tmp_path / "a.txt"])
    with pytest.raises(SystemExit) as code:
        run_rule(None, body, job=job)
    assert code.value.code == 1
    line = capsys.readouterr().err.strip().splitlines()[-1]
    assert line.startswith(f"flynn error: {tmp_path / 'a.txt'}: not written, no space left on")
    assert line.endswith("rule demo writes it: free some space, then rerun")


def test_an_unexpected_error_leaves_its_traceback_in_the_rule_log(tmp_path):
    def body(job):
        raise ValueError("a bug, not a bad input")

    job = _job(tmp_path, [tmp_path / "a.txt"])
    with pytest.raises(ValueError, match="a bug"):
        run_rule(None, body, job=job, exit_on_error=False)
    log = (tmp_path / "logs" / "demo.log").read_text()
    assert "rule demo failed" in log and "Traceback" in log
    assert "ValueError: a bug, not a bad input" in log


def test_a_bug_in_a_script_exits_1_with_its_traceback_once(tmp_path, capsys):
    def body(job):
        raise KeyError("no such column")

    with pytest.raises(SystemExit) as code:
        run_rule(None, body, job=_job(tmp_path, [tmp_path / "a.txt"]))
    assert code.value.code == 1
    err = capsys.readouterr().err
    assert err.count("Traceback") == 1 and "KeyError: 'no such column'" in err
    assert "KeyError: 'no such column'" in (tmp_path / "logs" / "demo.log").read_text()


def test_the_temp_file_of_a_killed_write_goes_with_the_next_run_of_its_job(tmp_path):
    import signal
    import subprocess
    import sys

    output = tmp_path / "checkpoint.pt"
    # A writer killed (SIGKILL) inside atomic_path: its temp file stays beside the output.
    writer = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import sys, time; from flynn.io import atomic_path\n"
            "with atomic_path(sys.argv[1]) as temp:\n"
            "    temp.write_bytes(b'x' * 1000); print('writing', flush=True); time.sleep(60)\n",
            str(output),
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    assert writer.stdout.readline().strip() == "writing"
    writer.send_signal(signal.SIGKILL)
    writer.wait(timeout=30)
    (left,) = list(tmp_path.glob(".tmp-checkpoint.pt.*"))
    other = tmp_path / ".tmp-other.pt.abc"  # another output's: not this job's to remove
    other.write_text("")

    def body(job):
        output.write_text("ok")

    run_rule(None, body, job=_job(tmp_path, [output]), exit_on_error=False)
    assert not left.exists() and other.exists()
    log = (tmp_path / "logs" / "demo.log").read_text()
    assert f"removed {left}, left by a killed write of checkpoint.pt" in log
