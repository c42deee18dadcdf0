"""Jobs of the tiny DAG through a real SLURM scheduler: a one-node cluster on this machine
(`scripts/slurm-local.sh`), `--profile profiles/slurm`, a job cancelled with scancel mid-run,
and the same bytes as the session's shared local run (tests/conftest.py).

Needs root and Debian's package archive (the script installs slurm-wlm and munge); skipped
elsewhere. Every Snakemake call has a timeout and a failure shows the daemons' logs.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from flynn.io import sha256_file

from .conftest import REPO, SESSION_PATH, copy_of_tiny_run

pytestmark = pytest.mark.slow

SCRIPT = REPO / "scripts/slurm-local.sh"
STATE = Path(os.environ.get("FLYNN_SLURM_DIR", "/var/tmp/flynn-slurm"))
DAG_TIMEOUT_S = 1200
# A cluster without an accounting daemon: jobs are followed with squeue (sacct would fail and
# the executor would retry it forever); the first status check after 5 s keeps the run quick.
LOCAL_CLUSTER_FLAGS = (
    "--slurm-status-command",
    "squeue",
    "--slurm-init-seconds-before-status-checks",
    "5",
    "--seconds-between-status-checks",
    "5",
)


def daemon_logs() -> str:
    """The last lines of the cluster's daemon logs, for a failure message."""
    tails = []
    for name in ("slurmctld.log", "slurmd.log"):
        path = STATE / name
        if path.exists():
            tails.append(f"--- {path}\n" + "\n".join(path.read_text().splitlines()[-30:]))
    return "\n".join(tails)


@pytest.fixture(scope="module")
def slurm_cluster():
    if os.geteuid() != 0 or shutil.which("apt-get") is None:
        pytest.skip("a local SLURM cluster needs root on Debian (scripts/slurm-local.sh)")
    up = subprocess.run(
        ["bash", str(SCRIPT), "up"],
        capture_output=True,
        text=True,
        timeout=600,
        env=job_environment(),
    )
    assert up.returncode == 0, f"slurm-local.sh up failed:\n{up.stderr[-3000:]}\n{daemon_logs()}"
    yield
    subprocess.run(
        ["bash", str(SCRIPT), "down"],
        capture_output=True,
        text=True,
        timeout=120,
        env=job_environment(),
    )


# One run's last training job and its evaluation in one condition, in a copy of the shared run
# with their outputs removed: the scheduler's path (submission, the profile's resources, a
# cancelled job's retry) is the same for every rule, and the shared run holds the same files
# to match, so the rest of the DAG need not go through SLURM again.
REMADE = (
    "results/models/flynn/seed0/iter2/checkpoint.pt",
    "results/eval/flynn/seed0/checker/shard0.parquet",
    "results/eval/flynn/seed0/checker.parquet",
)
TARGETS = ("results/eval/flynn/seed0/checker.parquet",)


def snakemake_command(workdir: Path, *flags: str) -> list[str]:
    workdir.mkdir(parents=True, exist_ok=True)
    return [
        sys.executable, "-m", "snakemake", "-s",
        str(REPO / "workflow/Snakefile"), "-d", str(workdir),
        *flags, *TARGETS, "--configfile", str(REPO / "config/tiny.yaml"),
    ]  # fmt: skip


def slurm_flags() -> list[str]:
    # The node's default partition takes every job (the default preset's profile asks for no
    # GPU); no account: the executor submits without one when none can be guessed.
    return ["--profile", str(REPO / "profiles/slurm"), *LOCAL_CLUSTER_FLAGS]


def job_environment() -> dict[str, str]:
    # sbatch hands the submitting environment to the job (--export=ALL): the jobs import this
    # checkout's flynn and render headless like the tests.
    return {
        **os.environ,
        # SLURM's own tools, not the other tests' stand-in (tests/conftest.py).
        "PATH": SESSION_PATH,
        "PYTHONPATH": f"{REPO / 'src'}{os.pathsep}{os.environ.get('PYTHONPATH', '')}",
        "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl"),
    }


def running_jobs(name_part: str) -> list[str]:
    """Ids of running SLURM jobs whose comment (Snakemake puts the rule there) has name_part."""
    listed = subprocess.run(
        ["squeue", "-h", "-t", "RUNNING", "-o", "%i|%k|%j"],
        env=job_environment(),
        capture_output=True,
        text=True,
        timeout=30,
    )
    rows = [line.split("|", 1) for line in listed.stdout.splitlines()]
    return [job_id for job_id, rest in rows if name_part in rest]


def test_jobs_through_slurm_match_the_local_run_after_a_scancel(slurm_cluster, tiny_run, tmp_path):
    work = copy_of_tiny_run(tiny_run, tmp_path / "slurm")
    for name in REMADE:
        (work / name).unlink()
    command = snakemake_command(work, *slurm_flags())
    log_path = tmp_path / "slurm-first.log"
    with open(log_path, "w") as log:
        first = subprocess.Popen(
            command, stdout=log, stderr=subprocess.STDOUT, env=job_environment()
        )
        cancelled: list[str] = []
        deadline = time.monotonic() + DAG_TIMEOUT_S
        try:
            # Cancel the first training job that is running, mid-run.
            while not cancelled and first.poll() is None and time.monotonic() < deadline:
                jobs = running_jobs("train_dagger")
                if jobs:
                    time.sleep(2)
                    subprocess.run(
                        ["scancel", jobs[0]], check=True, timeout=30, env=job_environment()
                    )
                    cancelled.append(jobs[0])
                time.sleep(1)
            first.wait(timeout=max(1.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            first.kill()
            first.wait()
            pytest.fail(f"the SLURM run hung:\n{log_path.read_text()[-3000:]}\n{daemon_logs()}")
    first_log = log_path.read_text()
    assert cancelled, f"no training job was seen running:\n{first_log[-3000:]}\n{daemon_logs()}"

    # The profile's `retries: 1` resubmits the cancelled job; if the first invocation gave up
    # anyway, a second one resumes from what is there.
    second = subprocess.run(
        command, capture_output=True, text=True, timeout=DAG_TIMEOUT_S, env=job_environment()
    )
    assert second.returncode == 0, (
        f"first run (rc {first.returncode}):\n{first_log[-2000:]}\nsecond run:\n"
        f"{second.stderr[-3000:]}\n{daemon_logs()}"
    )
    if first.returncode == 0:
        assert "Nothing to be done" in second.stdout + second.stderr

    for name in REMADE:
        assert sha256_file(work / name) == sha256_file(tiny_run / name), name
    # The jobs ran as SLURM jobs, not locally: the executor logged their SLURM ids; and only
    # the removed outputs' jobs ran, the copy being otherwise up to date.
    assert "SLURM run ID" in first_log, first_log[-2000:]
    assert "collect_dagger" not in first_log, first_log[-2000:]
