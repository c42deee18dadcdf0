"""The numerical environment of a job: what it records, and what portable mode pins.

The same code, inputs and configuration can give different bits on another CPU: torch, oneDNN,
MKL, OpenBLAS, NumPy and Mesa's llvmpipe each pick kernels for the CPU they find (AVX-512 on
one machine, AVX2 on the next), and a kernel with another vector width sums in another order.
One bit in a weight after one DAgger iteration becomes another policy after four, since the
students collect their own data.

``reproducibility: portable`` (the default) pins each of those choices to a level every x86-64-v3
CPU (AVX2 + FMA, sold for about ten years) has: torch, oneDNN and OpenBLAS at AVX2, MKL at its
vendor-neutral path, NumPy at its baseline, llvmpipe at SSE4.1, one thread, deterministic torch
algorithms, so that two such machines give the same bytes (docs/reproducibility.md says how
that was shown). ``native`` lets every library use the best the CPU has.
The Snakefile sets the pinned variables (:func:`apply`) before any job starts, since NumPy and
MKL read them once, when they load; each job checks them (:func:`prepare_job`) and records
its :func:`fingerprint` in its provenance.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import platform
import re
import sys
from collections.abc import Mapping, MutableMapping
from pathlib import Path
from typing import Any

from flynn.errors import FlynnError

MODES = ("portable", "native")
PORTABLE_LEVEL = "x86-64-v3"
# What x86-64-v3 requires, as Linux names the CPU flags (/proc/cpuinfo).
PORTABLE_CPU_FLAGS = ("avx", "avx2", "bmi1", "bmi2", "f16c", "fma", "movbe")
# NumPy's dispatch targets from x86-64-v3 up, all switched off, so that NumPy runs its x86-64-v2
# baseline on every machine (its AVX2 and AVX-512 sorts order ties differently). NumPy ignores
# a listed feature the CPU lacks without a word.
NUMPY_DISPATCH_OFF = ("X86_V3", "X86_V4", "AVX512_ICL", "AVX512_SPR")
# OpenCV's dispatched code above x86-64-v3, by OpenCV's names, with the Linux CPU flags each
# needs: switched off where the CPU has them (OpenCV warns about the others).
_SKX = ("avx512f", "avx512cd", "avx512bw", "avx512dq", "avx512vl")
OPENCV_ABOVE_PORTABLE = {
    "AVX512F": ("avx512f",),
    "AVX512-COMMON": ("avx512f", "avx512cd"),
    "AVX512-SKX": _SKX,
    "AVX512-CLX": (*_SKX, "avx512_vnni"),
    "AVX512-CNL": (*_SKX, "avx512ifma", "avx512vbmi"),
    "AVX512-ICL": (
        *_SKX,
        "avx512ifma",
        "avx512vbmi",
        "avx512_vbmi2",
        "avx512_bitalg",
        "avx512_vpopcntdq",
        "avx512_vnni",
    ),
    "AVX_VNNI": ("avx_vnni",),
}
# Mesa's llvmpipe JIT-compiles its shaders for the CPU it finds. Capped at SSE4.1 its images
# are the same bytes on every CPU tried (AVX2 code did not agree between two), at most 1 of
# 255 away from the uncapped image in a few pixels.
LLVMPIPE_CPU_CAPS = "sse4.1"

# Variables that change a number or say where numbers came from; the fingerprint records
# every one that is set, whatever its mode.
RECORDED_VARIABLE = re.compile(
    r"^(ATEN_|ONEDNN_|DNNL_|MKL_|KMP_|OMP_|OPENBLAS_|GOTO|NPY_|LP_|GALLIUM_|MESA_|LIBGL_|"
    r"ARROW_|OPENCV_|"
    r"MUJOCO_GL$|PYOPENGL_PLATFORM$|EGL_|CUBLAS_|CUDA_VISIBLE_DEVICES$|CUDNN_|NVIDIA_TF32|"
    r"TORCH_|PYTORCH_|GLIBC_TUNABLES$|PYTHONHASHSEED$)"
)
THREAD_VARIABLES = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")
SIMD_FLAG = re.compile(r"^(sse|ssse|avx|fma|f16c|amx|bmi|popcnt|movbe|lzcnt|abm|vaes|vpclmul)")
LOGGER = logging.getLogger("flynn.numerics")


def cpu_info(cpuinfo: str | Path = "/proc/cpuinfo") -> dict[str, Any]:
    """Model, vendor and SIMD flags of the first CPU (Linux); the machine name elsewhere."""
    info: dict[str, Any] = {"machine": platform.machine(), "model": platform.processor() or None}
    try:
        text = Path(cpuinfo).read_text(encoding="utf-8", errors="replace")
    except OSError:
        return {**info, "vendor": None, "flags": []}
    fields: dict[str, str] = {}
    for line in text.split("\n\n", 1)[0].splitlines():
        key, _, value = line.partition(":")
        fields[key.strip()] = value.strip()
    flags = fields.get("flags", fields.get("Features", "")).split()
    return {
        **info,
        "model": fields.get("model name") or info["model"],
        "vendor": fields.get("vendor_id"),
        "flags": sorted(flag for flag in flags if SIMD_FLAG.match(flag)),
    }


def _numpy_features() -> tuple[list[str], list[str]]:
    """NumPy's enabled CPU features and its dispatch targets, as this process loaded it."""
    from numpy._core import _multiarray_umath as umath

    enabled = sorted(name for name, on in umath.__cpu_features__.items() if on)
    return enabled, list(umath.__cpu_dispatch__)


def pinned_environment(cpu_flags: list[str] | tuple[str, ...]) -> dict[str, str]:
    """The variables portable mode sets on a CPU with ``cpu_flags`` (Linux's names).

    Raises FlynnError on an x86-64 CPU below x86-64-v3, where a kernel pinned to AVX2 would
    stop with an illegal instruction.
    """
    missing = [flag for flag in PORTABLE_CPU_FLAGS if flag not in cpu_flags]
    if missing:
        raise FlynnError(
            f"config key 'reproducibility': portable pins every library to {PORTABLE_LEVEL} "
            f"(AVX2 + FMA) and this CPU lacks {', '.join(missing)}; use "
            "reproducibility: native (its numbers are this CPU's own)"
        )
    pins = {
        "ATEN_CPU_CAPABILITY": "avx2",
        "ONEDNN_MAX_CPU_ISA": "AVX2",
        # Conditional numerical reproducibility: MKL's code path that gives the same bits on
        # Intel and other CPUs (its AVX2 path takes another branch on each vendor, which
        # changed torch's exp and tanh).
        "MKL_CBWR": "COMPATIBLE",
        "OPENBLAS_CORETYPE": "Haswell",
        # Arrow's compute kernels and Intel IPP inside OpenCV (the CNNs' image resize).
        "ARROW_USER_SIMD_LEVEL": "AVX2",
        "OPENCV_IPP": "avx2",
        "GALLIUM_OVERRIDE_CPU_CAPS": LLVMPIPE_CPU_CAPS,
        # llvmpipe rasterises in the rendering thread instead of handing each frame to a pool
        # of one thread per core: the same pixels, a 1.4x cheaper render of the lockstep's
        # eyes here, and no rasteriser threads contending with the job beside it.
        "LP_NUM_THREADS": "0",
        "NPY_DISABLE_CPU_FEATURES": " ".join(NUMPY_DISPATCH_OFF),
        # Parallel reductions split the work by thread count: one thread, one order.
        **dict.fromkeys(THREAD_VARIABLES, "1"),
        # cuBLAS is deterministic with a fixed workspace (torch's deterministic mode asks it).
        "CUBLAS_WORKSPACE_CONFIG": ":4096:8",
    }
    opencv = [
        name
        for name, needs in OPENCV_ABOVE_PORTABLE.items()
        if all(flag in cpu_flags for flag in needs)
    ]
    if opencv:
        pins["OPENCV_CPU_DISABLE"] = ",".join(opencv)
    return pins


def _is_x86_64() -> bool:
    return platform.machine().lower() in ("x86_64", "amd64")


def apply(mode: str, environ: MutableMapping[str, str] | None = None) -> dict[str, str]:
    """Set the variables of ``mode`` in ``environ`` (this process's environment) for the jobs
    it starts; returns what it set. Native sets nothing, and portable on a CPU that is not
    x86-64 pins only the thread counts (the ISA pins are x86's)."""
    environ = os.environ if environ is None else environ
    if mode not in MODES:
        raise FlynnError(f"config key 'reproducibility': {mode!r} (expected portable or native)")
    if mode == "native":
        return {}
    if _is_x86_64():
        pins = pinned_environment(cpu_info()["flags"])
    else:
        pins = dict.fromkeys(THREAD_VARIABLES, "1")
    environ.update(pins)
    return pins


def deterministic_algorithms(
    torch: Any, *, warn_only: bool, fill_uninitialized_memory: bool = True
) -> None:
    """What ``torch.use_deterministic_algorithms(True)`` does, without importing the compiler
    only to set its flag: that import (torch._inductor, dynamo, sympy) costs 4.0 s of every
    job that loads torch (``benchmarks/process_tricks.py``, fresh processes on a 2-core AMD
    EPYC: 4.7 % of the default run's median training job, 22 % of its median collection job),
    and no flynn job compiles. Where the compiler is already loaded, its flag is set too, as
    the public call would.

    ``fill_uninitialized_memory`` False stops deterministic mode from writing NaN into every
    tensor ``torch.empty`` returns, a guard against kernels that read memory they have not
    written: no CPU kernel flynn uses does (a training step gives the same bits either way,
    tested, and so does the tiny preset's whole run), and the fill was 10 % of a CNN training
    step here (``aten::fill_``, 2,795 calls a step)."""
    inductor_config = sys.modules.get("torch._inductor.config")
    if inductor_config is not None:
        inductor_config.deterministic = True
    torch._C._set_deterministic_algorithms(True, warn_only=warn_only)
    torch._C._set_deterministic_fill_uninitialized_memory(fill_uninitialized_memory)


def prepare_job(
    mode: str | None, threads: int, logger: logging.Logger | None = None
) -> dict[str, Any]:
    """Check that this job runs in ``mode``'s environment and set torch up for it (threads,
    deterministic algorithms); call before the job computes. Returns what it decided.

    In portable mode a variable the Snakefile should have set and did not (a script run by
    hand, an executor that drops the environment) is an error: the numbers would be this
    CPU's own while the sidecar said portable.
    """
    logger = logger or LOGGER
    if mode is not None and mode not in MODES:
        raise FlynnError(f"config key 'reproducibility': {mode!r} (expected portable or native)")
    # Adapters import their torch-using modules before the job starts, so sys.modules tells.
    torch = sys.modules.get("torch")
    if mode != "portable":  # native, or a job whose configuration does not say (tests')
        if torch is not None:
            # torch takes every core by default: two one-thread jobs would oversubscribe two.
            torch.set_num_threads(max(1, threads))
        return {"mode": mode, "threads": max(1, threads)}
    if _is_x86_64():
        expected = pinned_environment(cpu_info()["flags"])
        # Snakemake sets the thread variables to the rule's threads; one thread is enforced
        # below, inside the process, instead.
        wrong = {
            k: v
            for k, v in expected.items()
            if k not in THREAD_VARIABLES and os.environ.get(k) != v
        }
        if wrong:
            name, value = next(iter(wrong.items()))
            raise FlynnError(
                f"reproducibility: portable, but this job's environment has {name}="
                f"{os.environ.get(name, '(unset)')} (expected {value}); run it through "
                "Snakemake, whose Snakefile sets these, or set reproducibility: native"
            )
    _one_blas_thread()
    if torch is not None:
        if threads > 1:
            logger.info(
                "portable mode: computing on 1 thread of the %d given (the thread count "
                "changes the order of parallel sums); reproducibility: native uses all",
                threads,
            )
        torch.set_num_threads(1)
        # warn_only where a GPU is visible: an op with no deterministic CUDA kernel logs a
        # warning there rather than failing the job (every CPU op used here has one). The
        # NaN fill of new tensors stays on there: the CUDA kernels are untested here.
        on_gpu = torch.cuda.is_available()
        deterministic_algorithms(torch, warn_only=on_gpu, fill_uninitialized_memory=on_gpu)
        if _is_x86_64():
            capability = torch.backends.cpu.get_cpu_capability()
            if capability != "AVX2":
                raise FlynnError(
                    f"reproducibility: portable, but torch runs its {capability} kernels "
                    "(expected AVX2): ATEN_CPU_CAPABILITY was set after torch chose"
                )
    return {"mode": mode, "threads": 1}


def _one_blas_thread() -> None:
    """Limit the BLAS and OpenMP pools already loaded (NumPy's and SciPy's OpenBLAS) to one
    thread for the rest of the process."""
    try:
        import threadpoolctl
    except ImportError:  # pragma: no cover - installed with scikit-learn
        return
    threadpoolctl.threadpool_limits(limits=1)


def _torch_fingerprint(device: str) -> dict[str, Any] | None:
    torch = sys.modules.get("torch")
    if torch is None:
        return None
    config = torch.__config__.show()

    def line(pattern: str) -> str | None:
        found = re.search(pattern, config)
        return found.group(1).strip() if found else None

    entry: dict[str, Any] = {
        "version": torch.__version__,
        "cpu_capability": torch.backends.cpu.get_cpu_capability(),
        "mkl": line(r"Math Kernel Library Version ([^\n]*?) for") if "MKL" in config else None,
        "onednn": line(r"MKL-DNN (v[0-9.]+)"),
        "threads": torch.get_num_threads(),
        "deterministic_algorithms": torch.are_deterministic_algorithms_enabled(),
        "fill_uninitialized_memory": torch._C._get_deterministic_fill_uninitialized_memory(),
        "device": device,
    }
    if device.startswith("cuda") and torch.cuda.is_available():
        index = torch.cuda.current_device()
        entry["cuda"] = {
            "gpu": torch.cuda.get_device_name(index),
            "compute_capability": ".".join(map(str, torch.cuda.get_device_capability(index))),
            "cuda_runtime": torch.version.cuda,
            "cudnn": torch.backends.cudnn.version(),
            "cudnn_deterministic": torch.backends.cudnn.deterministic,
            "cudnn_benchmark": torch.backends.cudnn.benchmark,
            "tf32_matmul": torch.backends.cuda.matmul.allow_tf32,
        }
    return entry


def _blas_libraries() -> list[dict[str, Any]]:
    """BLAS and OpenMP libraries loaded in this process (threadpoolctl), without file paths
    (a venv's location is not part of the numbers)."""
    try:
        import threadpoolctl
    except ImportError:  # pragma: no cover - installed with scikit-learn
        return []
    keys = ("user_api", "internal_api", "prefix", "version", "architecture", "num_threads")
    return sorted(
        ({k: lib.get(k) for k in keys} for lib in threadpoolctl.threadpool_info()),
        key=lambda lib: (str(lib["user_api"]), str(lib["prefix"])),
    )


def _mujoco_fingerprint() -> dict[str, Any] | None:
    mujoco = sys.modules.get("mujoco")
    if mujoco is None:
        return None
    render = sys.modules.get("flynn.env.render")
    gl = getattr(render, "GL_STRINGS", None) if render is not None else None
    return {"version": mujoco.__version__, "gl": dict(gl) if gl else None}


def fingerprint(mode: str | None, device: str = "cpu") -> dict[str, Any]:
    """What decided this process's numbers beyond code, inputs and configuration: the CPU,
    the kernels each library chose, thread counts, the variables that steer them, MuJoCo and
    the GL renderer (when the job rendered), and the device. Libraries the job did not load
    are null."""
    import numpy

    enabled, dispatch = _numpy_features()
    scipy = sys.modules.get("scipy")
    return {
        "mode": mode,
        "cpu": cpu_info(),
        "python": platform.python_version(),
        "libc": "-".join(platform.libc_ver()),
        "numpy": {"version": numpy.__version__, "cpu_features": enabled, "dispatch": dispatch},
        "scipy": scipy.__version__ if scipy is not None else None,
        "blas": _blas_libraries(),
        "torch": _torch_fingerprint(device),
        "mujoco": _mujoco_fingerprint(),
        "environment": {k: v for k, v in sorted(os.environ.items()) if RECORDED_VARIABLE.match(k)},
    }


def fingerprint_sha256(entry: Mapping[str, Any]) -> str:
    """Hash of a fingerprint (canonical JSON)."""
    text = json.dumps(entry, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def differences(a: Mapping[str, Any], b: Mapping[str, Any], prefix: str = "") -> list[str]:
    """Dotted fields where two fingerprints (or any nested records) differ, with both values."""
    found: list[str] = []
    for key in sorted(set(a) | set(b), key=str):
        name = f"{prefix}{key}"
        left, right = a.get(key), b.get(key)
        if isinstance(left, Mapping) and isinstance(right, Mapping):
            found.extend(differences(left, right, f"{name}."))
        elif left != right:
            found.append(f"{name}: {_short(left)} vs {_short(right)}")
    return found


def _short(value: Any, limit: int = 80) -> str:
    text = json.dumps(value, sort_keys=True, default=str)
    return text if len(text) <= limit else text[: limit - 3] + "..."
