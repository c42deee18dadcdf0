"""Shared fixtures: the repository's schema, tiny hand-made FAFB files, a local HTTP server."""

from __future__ import annotations

import dataclasses
import gzip
import http.server
import importlib.util
import os
import shlex
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest
import torch

import flynn.env  # noqa: F401  (chooses the headless GL backend before anything imports mujoco)
from flynn import config as config_module
from flynn.jobs import RECORD_READS_VARIABLE
from flynn.models.policy import Policy

# One intra-op thread in the test process: the shared tiny run's two jobs keep both cores busy
# beside the unit tests, and two torch threads sharing a busy core wait on each other at every
# parallel region.
torch.set_num_threads(1)

REPO = Path(__file__).resolve().parents[1]
BASE_ID = 720_575_940_600_000_000  # adjacent ids differ by 1: beyond float64's resolution


@pytest.fixture(scope="session")
def schema() -> dict:
    return config_module.load_schema(REPO / config_module.SCHEMA_RELATIVE_PATH)


@pytest.fixture
def full_disk(tmp_path) -> Path:
    """A folder on a 64 KiB file system of its own (tmpfs), where a larger write fails with
    ENOSPC as on a full disk. Needs root (CI runs as root); skipped where mounting is not
    allowed, failed where FLYNN_REQUIRE_MOUNT is set."""
    folder = tmp_path / "disk"
    folder.mkdir()
    mounted = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(folder)], capture_output=True
    )
    if mounted.returncode != 0:
        if os.environ.get("FLYNN_REQUIRE_MOUNT"):
            pytest.fail(f"FLYNN_REQUIRE_MOUNT is set but tmpfs cannot be mounted: {mounted.stderr}")
        pytest.skip("cannot mount a small tmpfs here (not root)")
    try:
        yield folder
    finally:
        subprocess.run(["umount", str(folder)], check=True)


@pytest.fixture
def default_config(schema) -> dict:
    return config_module.resolve(config_module.load_yaml(REPO / "config.yaml"), schema)


def write_csv_gz(path: Path, header: str, rows: list[str]) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    with gzip.open(path, "wt", encoding="utf-8") as stream:
        stream.write(header + "\n")
        for row in rows:
            stream.write(row + "\n")
    return path


# A 16-neuron brain: (offset, super_class, class, sub_class, side, primary_type)
TINY_NEURONS = [
    (0, "optic", "", "", "left", "L1"),
    (1, "optic", "", "", "left", "L2"),
    (2, "optic", "", "", "left", "L3"),
    (3, "optic", "", "", "left", "L1"),
    (4, "optic", "", "", "left", "L2"),
    (5, "optic", "", "", "left", "L3"),
    (6, "optic", "", "", "right", "L1"),
    (7, "optic", "", "", "right", "L2"),
    (8, "optic", "", "", "right", "L3"),
    (9, "sensory", "mechanosensory", "wind_gravity", "left", "JO-CA"),
    (10, "sensory", "mechanosensory", "auditory", "left", "JO-A"),
    (11, "sensory", "mechanosensory", "head_bristle", "left", "BM_Vib"),
    (12, "sensory", "mechanosensory", "Head Bristle", "right", "BM_Ant"),
    (13, "descending", "", "", "left", "DNa01"),
    (14, "central", "", "", "center", "CB1"),
    (15, "central", "", "", "center", ""),  # untyped and isolated
]
# (pre, post, neuropil, syn_count): (0,14) totals 6 over two neuropils -> kept although no
# single row reaches 5; (1,14) 4 -> dropped; (13,14) 2+2 -> dropped.
TINY_EDGES = [
    (0, 14, "ME_L", 3),
    (0, 14, "LO_L", 3),
    (1, 14, "ME_L", 4),
    (14, 13, "GNG", 10),
    (9, 14, "AMMC_L", 5),
    (13, 14, "GNG", 2),
    (13, 14, "SAD", 2),
    (11, 13, "GNG", 7),
    (12, 13, "GNG", 8),
    (2, 6, "ME_L", 9),
    (6, 3, "ME_R", 12),
    (14, 0, "ME_L", 6),
    (14, 14, "FB", 5),
    (10, 14, "AMMC_L", 20),
]


@dataclass
class TinyFafb:
    folder: Path
    neurons: list = field(default_factory=lambda: list(TINY_NEURONS))
    edges: list = field(default_factory=lambda: list(TINY_EDGES))

    def write(self) -> Path:
        f = self.folder
        write_csv_gz(
            f / "connections.csv.gz",
            "pre_root_id,post_root_id,neuropil,syn_count,nt_type",
            [f"{BASE_ID + a},{BASE_ID + b},{n},{s},ACH" for a, b, n, s in self.edges],
        )
        write_csv_gz(
            f / "classification.csv.gz",
            "root_id,flow,super_class,class,sub_class,hemilineage,side,nerve",
            [
                f"{BASE_ID + o},intrinsic,{sc},{c},{sub},,{side},"
                for o, sc, c, sub, side, _ in self.neurons
            ][::-1],
        )
        write_csv_gz(
            f / "consolidated_cell_types.csv.gz",
            "root_id,primary_type,additional_type(s)",
            [f"{BASE_ID + o},{t}," for o, *_, t in self.neurons if t],
        )
        # Left-eye columns carry negative x and the right eye positive x on purpose: eyes must
        # come from the hemisphere label whatever the coordinates say.
        write_csv_gz(
            f / "column_assignment.csv.gz",
            "root_id,hemisphere,type,column_id,x,y,p,q",
            [
                f"{BASE_ID + 0},left,L1,1,5.0,0.0,0,0",
                f"{BASE_ID + 1},left,L2,1,5.0,0.0,0,0",
                f"{BASE_ID + 2},left,L3,1,5.0,0.0,0,0",
                f"{BASE_ID + 3},left,L1,2,7.0,3.0,1,0",
                f"{BASE_ID + 4},left,L2,2,7.0,3.0,1,0",
                f"{BASE_ID + 5},left,L3,2,7.0,3.0,1,0",
                f"{BASE_ID + 6},right,L1,3,-2.0,1.0,0,0",
                f"{BASE_ID + 7},right,L2,3,-2.0,1.0,0,0",
                f"{BASE_ID + 8},right,L3,3,-2.0,1.0,0,0",
            ],
        )
        return f


@pytest.fixture
def tiny_fafb(tmp_path) -> TinyFafb:
    fafb = TinyFafb(tmp_path / "raw")
    fafb.write()
    return fafb


@dataclass
class ServerState:
    files: dict = field(default_factory=dict)
    # name -> bytes after which the first response is cut off
    cut_after: dict = field(default_factory=dict)
    # name -> list of statuses to answer before serving the file
    fail_with: dict = field(default_factory=dict)
    requests: list = field(default_factory=list)


class _Handler(http.server.BaseHTTPRequestHandler):
    state: ServerState

    def log_message(self, *args) -> None:  # keep pytest output clean
        pass

    def do_GET(self) -> None:
        name = self.path.lstrip("/")
        self.state.requests.append((name, self.headers.get("Range")))
        if self.state.fail_with.get(name):
            self.send_error(self.state.fail_with[name].pop(0))
            return
        if name not in self.state.files:
            self.send_error(404)
            return
        data = self.state.files[name]
        start = 0
        header = self.headers.get("Range")
        if header and header.startswith("bytes="):
            start = int(header[6:].split("-")[0])
            self.send_response(206)
            self.send_header("Content-Range", f"bytes {start}-{len(data) - 1}/{len(data)}")
        else:
            self.send_response(200)
        body = data[start:]
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        cut = self.state.cut_after.pop(name, None)
        if cut is not None:
            self.wfile.write(body[:cut])
            self.wfile.flush()
            self.connection.shutdown(socket.SHUT_RDWR)
            self.close_connection = True
            return
        self.wfile.write(body)


@pytest.fixture
def http_server():
    """A local HTTP server with Range support; yields (base_url, state)."""
    state = ServerState()
    handler = type("Handler", (_Handler,), {"state": state})
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}/", state
    finally:
        server.shutdown()
        server.server_close()


@pytest.fixture
def closed_port_url() -> str:
    """A URL on a local port nobody listens on."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    return f"http://127.0.0.1:{port}/"


# Typed settings at the schema's defaults (the one place defaults live), changed per test.
SCHEMA_DEFAULTS = config_module.schema_defaults()
# The evaluation's interval level and test threshold, for the statistics' keyword arguments.
STATISTICS = {key: SCHEMA_DEFAULTS["evaluation"][key] for key in ("confidence", "significance")}


def prepare_cfg(**changes):
    """PrepareConfig at the schema defaults, with ``changes``."""
    return dataclasses.replace(config_module.prepare_config(SCHEMA_DEFAULTS), **changes)


def ports_cfg(**changes):
    """PortsConfig at the schema defaults, with ``changes``."""
    ports = config_module.ports_config(SCHEMA_DEFAULTS["connectome"]["ports"])
    return dataclasses.replace(ports, **changes)


def smallworld_cfg(**changes):
    """SmallWorldConfig at the schema defaults, with ``changes``."""
    return dataclasses.replace(config_module.smallworld_config(SCHEMA_DEFAULTS), **changes)


def rewired_cfg(**changes):
    """RewiredConfig at the schema defaults, with ``changes``."""
    return dataclasses.replace(config_module.rewired_config(SCHEMA_DEFAULTS), **changes)


class BearingPolicy(Policy):
    """A scripted policy steering by the goal bearing, the stand-in of the rollout tests.
    Encoding (B, 4) = [cos, sin of the bearing, left touch, right touch]; state h (B, 1);
    subclasses write ``step``."""

    encoded_size = 4

    def __init__(self, gain: float):
        super().__init__()
        self.gain = torch.nn.Parameter(torch.tensor(gain))

    def encode(self, observation):
        wind, touch = observation["wind"], observation["collision"]
        return np.concatenate([wind, touch], axis=1).astype(np.float32)

    def initial_state(self, batch_size):
        return {"h": torch.zeros(batch_size, 1)}


class Homing(BearingPolicy):
    """Steers towards the goal bearing, backs off on contact: touches obstacles now and then.
    Its state sums the bearing's cosine, a different number in every episode, so that a row a
    batched loop misaligns shows."""

    name = "homing"

    def __init__(self):
        super().__init__(gain=1.5)

    def step(self, compact, state):
        turn = self.gain * compact[:, 1:2]
        forward = 0.3 + 0.5 * torch.clamp(compact[:, 0:1], min=0)
        touching = (compact[:, 2:3] + compact[:, 3:4]) > 0
        forward = torch.where(touching, torch.full_like(forward, -0.5), forward)
        command = torch.cat([forward - turn, forward + turn], dim=1).clamp(-1, 1)
        return command, {"h": state["h"] + compact[:, 0:1]}


def load_script(path: Path, name: str | None = None):
    """The module of a script outside the package (``benchmarks/``, ``scripts/``), imported
    from its file."""
    spec = importlib.util.spec_from_file_location(name or path.stem, path)
    module = importlib.util.module_from_spec(spec)
    # Registered first: dataclasses look their module up in sys.modules while it executes.
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def tiny_snakemake(workdir, *flags, targets=(), configs=(), timeout=900):
    """Snakemake on the tiny preset (plus ``configs``, which win) in ``workdir``.

    Targets come before --configfile: that option takes several values and would swallow them.
    """
    command = [
        sys.executable, "-m", "snakemake", "-s",
        str(REPO / "workflow/Snakefile"), "-d", str(workdir),
        "--cores", "2", *flags, *targets,
        "--configfile", str(REPO / "config/tiny.yaml"), *map(str, configs),
    ]  # fmt: skip
    return subprocess.run(command, capture_output=True, text=True, timeout=timeout)


# The tiny preset's whole DAG, run once per test session and shared by the end-to-end tests
# (each used to run its own). It starts in the background when collection ends, so that the
# unit tests run while it does; the slow tests go last and wait for it. A failed run is kept.
# Under pytest-xdist (pyproject.toml runs two workers) every worker collects the same tests: the
# first to take the lock starts the run, in a folder that the controller chose and handed down
# in the environment, and each worker waits for the exit status the run writes there.
TINY_RUN_TIMEOUT_S = 3600
TINY_RUN_FOLDER_VARIABLE = "FLYNN_TESTS_TINY_RUN"


@dataclass
class TinyRun:
    """The session's tiny-preset run: ``workdir`` holds its results/ and .snakemake/."""

    workdir: Path

    @property
    def log_path(self) -> Path:
        return self.workdir / "tiny-run.log"

    @property
    def reads_folder(self) -> Path:
        return self.workdir / "config-reads"

    @property
    def _status_path(self) -> Path:
        return self.workdir / "tiny-run.returncode"

    @property
    def _pid_path(self) -> Path:
        return self.workdir / "tiny-run.pid"

    def start_once(self) -> None:
        """Start the run unless another process of this test session has."""
        import fcntl

        self.workdir.mkdir(parents=True, exist_ok=True)
        with open(self.workdir / "tiny-run.lock", "w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            if self._pid_path.exists():
                return
            command = [
                sys.executable, "-m", "snakemake", "-s", str(REPO / "workflow/Snakefile"),
                "-d", str(self.workdir), "--cores", "2",
                "--configfile", str(REPO / "config/tiny.yaml"),
            ]  # fmt: skip
            # The exit status goes to a file (written whole, then renamed): the process that
            # started the run may not be the one that waits for it.
            status = shlex.quote(str(self._status_path))
            wrapper = f'"$@"; echo $? > {status}.part && mv {status}.part {status}'
            # Every job notes the keys of its configuration it read (tests/test_tiny_run.py).
            environment = {**os.environ, RECORD_READS_VARIABLE: str(self.reads_folder)}
            with open(self.log_path, "w") as log:
                # Its own session: the whole job tree can be stopped with the run.
                process = subprocess.Popen(
                    ["sh", "-c", wrapper, "sh", *command],
                    stdout=log,
                    stderr=subprocess.STDOUT,
                    start_new_session=True,
                    env=environment,
                )
            self._pid_path.write_text(f"{process.pid} {time.time()}\n")

    def returncode(self) -> int | None:
        """The run's exit status; None while it runs (or if it never started)."""
        try:
            return int(self._status_path.read_text())
        except FileNotFoundError:
            return None

    def wait(self) -> Path:
        """The run's workdir once the run has finished; fails the test if the run did."""
        _, started = self._pid_path.read_text().split()
        deadline = float(started) + TINY_RUN_TIMEOUT_S
        while (returncode := self.returncode()) is None:
            if time.time() > deadline:
                self.stop()
                pytest.fail(
                    f"the shared tiny run took over {TINY_RUN_TIMEOUT_S} s ({self.log_path})"
                )
            time.sleep(1.0)
        if returncode != 0:
            tail = self.log_path.read_text()[-3000:]
            pytest.fail(f"the shared tiny run failed (rc {returncode}, {self.log_path}):\n{tail}")
        return self.workdir

    def stop(self) -> None:
        """Stop the run's whole process tree if it still runs."""
        if not self._pid_path.exists() or self.returncode() is not None:
            return
        group = int(self._pid_path.read_text().split()[0])
        try:
            os.killpg(group, signal.SIGTERM)
            for _ in range(60):
                time.sleep(1.0)
                os.killpg(group, 0)
            os.killpg(group, signal.SIGKILL)
        except ProcessLookupError:
            pass


# The PATH the session started with, for the SLURM test (tests/test_slurm.py): the other
# tests run with a stand-in `scontrol` first on PATH. Snakemake's SLURM executor plugin runs
# `scontrol show config` when it is imported, that is at every Snakemake start; where SLURM's
# tools are installed but no controller runs, that call waits 9 s before it fails, 9 s of
# nothing in each of the suite's dozens of Snakemake calls. The stand-in fails at once, as a
# machine without SLURM does. It goes on PATH even where there is no scontrol yet: the SLURM
# test installs SLURM mid-session, and every Snakemake call after it would wait.
# Under xdist the controller, whose configuration puts the stand-in first, starts the workers:
# they take the PATH it started with from the environment.
SESSION_PATH = os.environ.setdefault("FLYNN_TESTS_SESSION_PATH", os.environ.get("PATH", ""))


def _is_xdist_worker(config) -> bool:
    return hasattr(config, "workerinput")


def pytest_configure(config) -> None:
    stand_in = Path(tempfile.mkdtemp(prefix="flynn-no-slurm-"))
    script = stand_in / "scontrol"
    script.write_text("#!/bin/sh\n# tests/conftest.py: no SLURM controller for this test\nexit 1\n")
    script.chmod(0o755)
    os.environ["PATH"] = f"{stand_in}{os.pathsep}{SESSION_PATH}"
    config.stash[_STAND_IN] = stand_in
    if not _is_xdist_worker(config):
        # The controller (or a run without workers) owns the shared run's folder; workers,
        # started after this, inherit its name.
        os.environ[TINY_RUN_FOLDER_VARIABLE] = tempfile.mkdtemp(prefix="flynn-tiny-run-")


def pytest_collection_modifyitems(config, items) -> None:
    # The unit tests first, then the end-to-end tests that run their own jobs, and last those
    # that read the shared run (each group in its order): the unit tests' answer comes first,
    # and the shared run has all that time to finish beside them. Among the last, the SLURM
    # test goes first: its cluster's set-up (a minute of apt and daemons) overlaps the run.
    items.sort(
        key=lambda item: (
            item.get_closest_marker("slow") is not None,
            "tiny_run" in getattr(item, "fixturenames", ()),
            "slurm_cluster" not in getattr(item, "fixturenames", ()),
        )
    )
    # Under xdist (--dist=loadgroup) one worker runs every unit test, in one process as
    # without workers: their session fixtures are built once, and the shared run gets the
    # same share of the cores as without workers. The other worker starts on the end-to-end
    # tests at once, and the tests that read the shared run go to whichever worker is free.
    # A slow test that shares a module fixture with unit tests carries xdist_group("unit").
    for item in items:
        if item.get_closest_marker("slow") is None and not item.get_closest_marker("xdist_group"):
            item.add_marker(pytest.mark.xdist_group("unit"))


def pytest_collection_finish(session) -> None:
    if any("tiny_run" in getattr(item, "fixturenames", ()) for item in session.items):
        TinyRun(Path(os.environ[TINY_RUN_FOLDER_VARIABLE])).start_once()


def pytest_unconfigure(config) -> None:
    stand_in = config.stash.get(_STAND_IN, None)
    if stand_in is not None:
        os.environ["PATH"] = SESSION_PATH
        shutil.rmtree(stand_in, ignore_errors=True)
    if _is_xdist_worker(config) or TINY_RUN_FOLDER_VARIABLE not in os.environ:
        return
    run = TinyRun(Path(os.environ.pop(TINY_RUN_FOLDER_VARIABLE)))
    run.stop()
    if run.returncode() in (0, None):
        shutil.rmtree(run.workdir, ignore_errors=True)


_STAND_IN = pytest.StashKey[Path]()


@pytest.fixture(scope="session")
def tiny_run(request) -> Path:
    """The workdir of the session's tiny-preset run (``snakemake --cores 2 --configfile
    config/tiny.yaml``), finished. Tests that change files work on :func:`copy_of_tiny_run`."""
    return TinyRun(Path(os.environ[TINY_RUN_FOLDER_VARIABLE])).wait()


def copy_of_tiny_run(tiny_run: Path, destination: Path) -> Path:
    """A copy of the shared run (results/, .snakemake/ metadata, file times kept), for a test
    that reruns or changes things; Snakemake sees it as up to date, as the original."""
    for name in ("results", ".snakemake"):
        shutil.copytree(tiny_run / name, destination / name, symlinks=True)
    return destination
