"""The same jobs on another CPU: portable mode gives the same bytes, native mode does not.

The tiny preset's first training jobs of FLYNN and of MobileNetV3 + GRU (the CNNs' own
kernels, the per-tap depthwise weight gradient among them) and one evaluation shard run
natively through Snakemake,
then the very same job scripts (Snakemake's, kept with --skip-script-cleanup) run again under
qemu-user emulating an Intel Haswell: another vendor, no VAES or VPCLMULQDQ, and exact
results from the approximate reciprocal instructions that real CPUs round each their own way.
What the libraries detect changes with it (the sidecars' numerical environment says so).
A mode's emulated jobs run one after the other in one emulated Python: importing torch alone
takes about a minute under qemu, and a job's own work (seeded from its configuration, torch
set up by its own run_rule) does not depend on what ran before it in the process; leftover
state could only make the bytes differ, never make them agree.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import torch
import yaml

from flynn import numerics
from flynn.io import sha256_file
from flynn.provenance import read_sidecar

from .conftest import REPO

QEMU = shutil.which("qemu-x86_64")
# qemu 7.2's Haswell less the features its TCG cannot emulate (each would print a warning).
HASWELL = "Haswell,-pcid,-x2apic,-tsc-deadline,-hle,-invpcid,-rtm"
pytestmark = [
    pytest.mark.slow,
    # One worker for both tests: they share the emulated jobs (both_modes).
    pytest.mark.xdist_group("cross_cpu"),
    pytest.mark.skipif(
        QEMU is None and not os.environ.get("FLYNN_REQUIRE_QEMU"),
        reason="qemu-user is not installed (apt-get install qemu-user; CI installs it)",
    ),
]
# CPUID leaf 0 (vendor) and leaf 1 (family, model, stepping) as the running CPU answers them:
# a few bytes of machine code called through ctypes (push rbx; cpuid(esi) into rdi[0..3]).
CPUID_PROBE = """
import ctypes, mmap
code = bytes.fromhex("53 4989f8 89f0 31c9 0fa2 418900 41895804 41894808 4189500c 5b c3")
memory = mmap.mmap(-1, mmap.PAGESIZE, prot=mmap.PROT_READ | mmap.PROT_WRITE | mmap.PROT_EXEC)
memory.write(code)
address = ctypes.addressof(ctypes.c_char.from_buffer(memory))
cpuid = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_uint32)(address)
out = (ctypes.c_uint32 * 4)()
cpuid(ctypes.addressof(out), 0)
vendor = b"".join(v.to_bytes(4, "little") for v in (out[1], out[3], out[2])).decode()
cpuid(ctypes.addressof(out), 1)
print(vendor, hex(out[0]))
"""
RUN = "results/models/flynn/seed0"
TRAIN_OUTPUT = f"{RUN}/iter1/checkpoint.pt"
CNN_RUN = "results/models/mobilenet/seed0"
CNN_TRAIN_OUTPUT = f"{CNN_RUN}/iter1/checkpoint.pt"
SHARD_OUTPUT = "results/eval/flynn/seed0/checker/shard0.parquet"


def _job_script(workdir: Path, rule: str, marker: str) -> Path:
    """The script Snakemake generated for the job of ``rule`` whose text names ``marker``."""
    found = [
        path
        for path in (workdir / ".snakemake" / "scripts").glob(f"*.{rule}.py")
        if marker in path.read_text(errors="replace")
    ]
    assert len(found) == 1, f"{rule} scripts naming {marker}: {found}"
    return found[0]


# What each mode runs: portable mode must give the same bytes for a FLYNN and a CNN training job
# and an evaluation shard; native mode's training job alone shows that the check can fail.
EMULATED = {
    "portable": (TRAIN_OUTPUT, CNN_TRAIN_OUTPUT, SHARD_OUTPUT),
    "native": (TRAIN_OUTPUT,),
}
SCRIPTS = {
    TRAIN_OUTPUT: ("train_dagger", f"{RUN}/iter1/train_log.parquet"),
    CNN_TRAIN_OUTPUT: ("train_dagger", f"{CNN_RUN}/iter1/train_log.parquet"),
    SHARD_OUTPUT: ("evaluate_policy", SHARD_OUTPUT),
}


# Runs each script named on the command line, in order, as Python runs a script.
RUN_SCRIPTS = """
import runpy, sys
for script in sys.argv[1:]:
    runpy.run_path(script, run_name="__main__")
"""


def _overlay(workdir: Path, mode: str) -> Path:
    overlay = workdir / "mode.yaml"
    overlay.write_text(
        yaml.safe_dump(
            {
                "reproducibility": mode,
                "evaluation": {"max_steps": 60},
                "tracking": {"enabled": False},
                # One Adam step on one chunk still runs every CNN kernel forward and backward
                # (the per-tap depthwise weight gradient too); under qemu the tiny preset's
                # 3 x 4 chunks took MobileNet's job past 15 minutes on a Zen 2 EPYC host.
                # The first iteration's policy is the one evaluated: the jobs emulated are the
                # same, and the native runs skip a collection and a training job per model.
                # A CNN chunk of 4 + 8 steps rather than 32 + 40 still runs the burn-in's
                # no-grad pass and the unroll's backward; alone on a Zen 3 EPYC host, MobileNet's
                # emulated job took 251 s at 32 + 40 (about 70 s of it imports), its own work
                # 37 s at 4 + 8.
                "dagger": {
                    "iterations": 1,
                    "unequal_budgets": True,
                    "vision": {"train_steps": 1, "batch_chunks": 1, "burn_in": 4, "unroll": 8},
                },
            }
        )
    )
    return overlay


def _wait_all(processes: dict[str, tuple[subprocess.Popen, Path]]) -> None:
    """Wait for every process; each one's stderr (a file: a pipe waited on after another
    process could fill and block) names a failure."""
    try:
        for name, (process, errors) in processes.items():
            # A guard against a hung job only: the portable mode's three emulated jobs, one
            # after another beside the other tests, take several minutes.
            process.wait(timeout=2400)
            assert process.returncode == 0, f"{name}: {errors.read_text()[-3000:]}"
    finally:
        for process, _ in processes.values():
            process.kill()


def _start(
    command: list[str], workdir: Path, name: str, **options
) -> tuple[subprocess.Popen, Path]:
    errors = workdir / f"{name}.stderr"
    with errors.open("w") as stream:
        process = subprocess.Popen(
            command, cwd=workdir, stdout=subprocess.DEVNULL, stderr=stream, **options
        )
    return process, errors


def _snapshot(workdir: Path, output: str) -> tuple:
    """(sha256, state dict or None, sidecar) of one output."""
    path = workdir / output
    state = (
        torch.load(path, map_location="cpu", weights_only=True) if path.suffix == ".pt" else None
    )
    return sha256_file(path), state, read_sidecar(path)


def _native_then_emulated(workdirs: dict[str, Path]) -> dict[str, dict[str, tuple]]:
    """Per mode (a folder each), run the jobs making EMULATED[mode] natively through Snakemake,
    then the very same job scripts under qemu; per mode and output, (native, emulated)
    snapshots. Both modes' runs go side by side: every job is one thread, and under qemu each
    takes minutes (a mode's emulated jobs share one process)."""
    assert QEMU is not None, "FLYNN_REQUIRE_QEMU is set but qemu-x86_64 is not installed"
    natives = {}
    for mode, workdir in workdirs.items():
        command = [
            sys.executable, "-m", "snakemake", "-s",
            str(REPO / "workflow/Snakefile"), "-d", str(workdir),
            "--cores", "2", "--skip-script-cleanup", *EMULATED[mode],
            "--configfile", str(REPO / "config/tiny.yaml"), str(_overlay(workdir, mode)),
        ]  # fmt: skip
        natives[f"{mode} mode's Snakemake run"] = _start(command, workdir, "snakemake")
    _wait_all(natives)
    native = {
        mode: {output: _snapshot(workdir, output) for output in EMULATED[mode]}
        for mode, workdir in workdirs.items()
    }
    emulated = {}
    for mode, workdir in workdirs.items():
        # The job's environment as Snakemake gave it: the mode's pins, one thread per job.
        environment = {
            k: v for k, v in os.environ.items() if not numerics.RECORDED_VARIABLE.match(k)
        }
        numerics.apply(mode, environment)
        environment.update(MUJOCO_GL="egl", **dict.fromkeys(numerics.THREAD_VARIABLES, "1"))
        scripts = [str(_job_script(workdir, *SCRIPTS[output])) for output in EMULATED[mode]]
        command = [QEMU, "-cpu", HASWELL, sys.executable, "-c", RUN_SCRIPTS, *scripts]
        emulated[f"{mode} mode's {len(scripts)} job(s) under qemu"] = _start(
            command, workdir, "emulated", env=environment
        )
    _wait_all(emulated)
    return {
        mode: {
            output: (native[mode][output], _snapshot(workdir, output)) for output in EMULATED[mode]
        }
        for mode, workdir in workdirs.items()
    }


@pytest.fixture(scope="module")
def both_modes(tmp_path_factory) -> dict[str, dict[str, tuple]]:
    return _native_then_emulated({mode: tmp_path_factory.mktemp(mode) for mode in EMULATED})


def _cpuid(*emulator: str) -> str:
    """ "<vendor> <leaf-1 signature>" of the CPU this Python runs on (under ``emulator``)."""
    done = subprocess.run(
        [*emulator, sys.executable, "-c", CPUID_PROBE], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout.strip()


def _same_weights(a: dict, b: dict) -> list[str]:
    """Names of the tensors of two checkpoints that differ in any bit."""
    flat_a, flat_b = _tensors(a), _tensors(b)
    assert flat_a.keys() == flat_b.keys()
    return [name for name in flat_a if not torch.equal(flat_a[name], flat_b[name])]


def _tensors(value, prefix: str = "") -> dict[str, torch.Tensor]:
    if isinstance(value, torch.Tensor):
        return {prefix: value}
    if isinstance(value, dict):
        found: dict[str, torch.Tensor] = {}
        for key, item in value.items():
            found.update(_tensors(item, f"{prefix}.{key}" if prefix else str(key)))
        return found
    return {}


def test_portable_mode_gives_the_same_bytes_on_another_cpu(both_modes):
    results = both_modes["portable"]
    (native_ckpt, emulated_ckpt) = results[TRAIN_OUTPUT]
    (native_cnn, emulated_cnn) = results[CNN_TRAIN_OUTPUT]
    (native_shard, emulated_shard) = results[SHARD_OUTPUT]
    # It really ran on another CPU: CPUID answers with another vendor or processor there. (The
    # sidecars' NumPy features differ too on a CPU with features a Haswell lacks, AVX-512 say,
    # but not on an AVX2-only one, and /proc/cpuinfo, which they name the CPU from, is the host's.)
    here, there = _cpuid(), _cpuid(QEMU, "-cpu", HASWELL)
    assert here != there, f"the emulated CPU answered CPUID as this one: {here}"
    assert there.startswith("GenuineIntel ")
    assert emulated_shard[2]["numerics"]["mujoco"]["gl"]["renderer"].startswith("llvmpipe")
    assert _same_weights(native_ckpt[1], emulated_ckpt[1]) == []
    assert _same_weights(native_cnn[1], emulated_cnn[1]) == []
    assert native_shard[0] == emulated_shard[0], "evaluation shard bytes differ"


def test_native_mode_differs_on_another_cpu(both_modes):
    # The training job alone: emulating the evaluation too would double the test's time.
    results = both_modes["native"]
    (native_ckpt, emulated_ckpt) = results[TRAIN_OUTPUT]
    # The check above can fail: without the pins, the same job gives other weights there.
    assert _same_weights(native_ckpt[1], emulated_ckpt[1]) != []
