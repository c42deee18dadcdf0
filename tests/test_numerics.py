"""flynn.numerics: what portable mode pins, what a job checks, and what its sidecar records."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import pytest

from flynn import numerics
from flynn.errors import FlynnError

from .conftest import REPO

V3 = ["avx", "avx2", "bmi1", "bmi2", "f16c", "fma", "movbe", "sse4_2"]


def test_portable_pins_every_library_at_x86_64_v3():
    pins = numerics.pinned_environment(V3)
    assert pins["ATEN_CPU_CAPABILITY"] == "avx2"
    assert pins["ONEDNN_MAX_CPU_ISA"] == "AVX2"
    assert pins["MKL_CBWR"] == "COMPATIBLE"
    assert pins["OPENBLAS_CORETYPE"] == "Haswell"
    assert pins["GALLIUM_OVERRIDE_CPU_CAPS"] == "sse4.1"
    assert pins["NPY_DISABLE_CPU_FEATURES"] == "X86_V3 X86_V4 AVX512_ICL AVX512_SPR"
    assert pins["OMP_NUM_THREADS"] == pins["MKL_NUM_THREADS"] == "1"
    assert "OPENCV_CPU_DISABLE" not in pins
    assert pins["OPENCV_IPP"] == "avx2" and pins["ARROW_USER_SIMD_LEVEL"] == "AVX2"
    skylake_x = [*V3, "avx512f", "avx512cd", "avx512bw", "avx512dq", "avx512vl"]
    avx512 = numerics.pinned_environment(skylake_x)
    # OpenCV is told to drop only what this CPU has (it warns about the others).
    assert avx512["OPENCV_CPU_DISABLE"] == "AVX512F,AVX512-COMMON,AVX512-SKX"


def test_portable_on_a_cpu_below_the_level_is_one_line_naming_the_key():
    with pytest.raises(FlynnError, match=r"'reproducibility'.*lacks avx2, bmi1, bmi2, f16c, fma"):
        numerics.pinned_environment(["avx", "movbe", "sse4_2"])


def test_apply_sets_the_pins_in_portable_mode_only():
    environ: dict[str, str] = {}
    assert numerics.apply("native", environ) == {} and environ == {}
    pins = numerics.apply("portable", environ)
    assert environ == pins and environ["OMP_NUM_THREADS"] == "1"
    with pytest.raises(
        FlynnError, match="'reproducibility': 'fast' \\(expected portable or native\\)"
    ):
        numerics.apply("fast", {})


def test_a_portable_job_without_the_pins_is_an_error(monkeypatch):
    expected = numerics.apply("portable", {})
    for name in expected:
        monkeypatch.delenv(name, raising=False)
    with pytest.raises(FlynnError, match=r"portable, but this job's environment has \w+=\(unset\)"):
        numerics.prepare_job("portable", 1)


def test_cpu_info_reads_model_vendor_and_simd_flags(tmp_path):
    cpuinfo = tmp_path / "cpuinfo"
    cpuinfo.write_text(
        "processor\t: 0\nvendor_id\t: GenuineIntel\nmodel name\t: Test CPU @ 2GHz\n"
        "flags\t\t: fpu sse sse2 avx avx2 fma avx512f amx_tile pdpe1gb\n\n"
        "processor\t: 1\nmodel name\t: second\n"
    )
    info = numerics.cpu_info(cpuinfo)
    assert info["model"] == "Test CPU @ 2GHz" and info["vendor"] == "GenuineIntel"
    assert info["flags"] == ["amx_tile", "avx", "avx2", "avx512f", "fma", "sse", "sse2"]


def _job_in_subprocess(tmp_path, mode: str, environ: dict[str, str]) -> dict:
    """One job through rulekit.run_rule in a fresh process with ``environ`` added; its sidecar."""
    script = textwrap.dedent(
        f"""
        import torch
        from pathlib import Path
        from flynn.jobrun.rulekit import Job, run_rule

        out = Path({str(tmp_path / "out.txt")!r})

        def body(job):
            out.write_text(str(float((torch.ones(64, 64) @ torch.ones(64, 64)).sum())))

        job = Job(rule="demo", input=[], output=[str(out)], params={{}}, wildcards={{}},
                  log=[], threads=2, config={{"preset": "tiny", "reproducibility": {mode!r}}})
        run_rule(None, body, job=job)
        """
    )
    env = {k: v for k, v in os.environ.items() if not numerics.RECORDED_VARIABLE.match(k)}
    done = subprocess.run(
        [sys.executable, "-c", script],
        env={**env, **environ},
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    return json.loads((tmp_path / "out.txt.prov.json").read_text())


def test_a_sidecar_written_under_a_capped_isa_says_so(tmp_path):
    record = _job_in_subprocess(tmp_path, "native", {"ATEN_CPU_CAPABILITY": "default"})
    fingerprint = record["numerics"]
    assert fingerprint["mode"] == "native"
    assert fingerprint["torch"]["cpu_capability"] == "DEFAULT"
    assert fingerprint["environment"]["ATEN_CPU_CAPABILITY"] == "default"
    assert fingerprint["torch"]["threads"] == 2  # native keeps the job's threads
    assert record["numerics_sha256"] == numerics.fingerprint_sha256(fingerprint)


@pytest.mark.skipif(
    not set(numerics.PORTABLE_CPU_FLAGS) <= set(numerics.cpu_info()["flags"]),
    reason="portable mode needs an x86-64-v3 CPU",
)
def test_a_portable_job_records_its_pins_one_thread_and_deterministic_torch(tmp_path):
    # Snakemake sets the thread variables to the rule's threads (2 here): still one thread.
    threads = dict.fromkeys(numerics.THREAD_VARIABLES, "2")
    record = _job_in_subprocess(tmp_path, "portable", {**numerics.apply("portable", {}), **threads})
    fingerprint = record["numerics"]
    assert fingerprint["mode"] == "portable"
    assert fingerprint["torch"]["cpu_capability"] == "AVX2"
    assert fingerprint["torch"]["threads"] == 1
    assert fingerprint["torch"]["deterministic_algorithms"] is True
    assert fingerprint["torch"]["fill_uninitialized_memory"] is False
    assert fingerprint["environment"]["MKL_CBWR"] == "COMPATIBLE"
    assert "X86_V3" not in fingerprint["numpy"]["cpu_features"]
    openblas = [lib for lib in fingerprint["blas"] if lib["internal_api"] == "openblas"]
    assert all(lib["architecture"] == "Haswell" and lib["num_threads"] == 1 for lib in openblas)


@pytest.mark.parametrize("compiler_loaded", [False, True])
def test_deterministic_algorithms_is_what_the_public_call_sets(compiler_loaded):
    # In a fresh process: the test process's own torch must stay as it is.
    script = textwrap.dedent(
        f"""
        import json, sys
        import torch
        if {compiler_loaded!r}:
            import torch._inductor.config
        from flynn.numerics import deterministic_algorithms

        seen = []
        for warn_only in (False, True):
            deterministic_algorithms(torch, warn_only=warn_only)
            seen.append([torch.are_deterministic_algorithms_enabled(),
                         torch.is_deterministic_algorithms_warn_only_enabled()])
        inductor = sys.modules.get("torch._inductor.config")
        print(json.dumps({{"seen": seen, "compiler": getattr(inductor, "deterministic", None)}}))
        """
    )
    done = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=300, cwd=REPO
    )
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)
    assert result["seen"] == [[True, False], [True, True]]
    # Not loaded for the flag alone; set where it was loaded.
    assert result["compiler"] == (True if compiler_loaded else None)


@pytest.mark.parametrize("backbone", ["efficientnet", "mobilenet"])
def test_training_without_the_nan_fill_of_new_tensors_gives_the_same_bits(backbone):
    """Portable jobs turn off deterministic mode's NaN fill of new tensors: no kernel of a CNN
    training step (forward, backward, Adam) reads memory it has not written."""
    import torch

    from flynn.models.vision_gru import VisionGRU

    def train() -> list[torch.Tensor]:
        torch.manual_seed(0)
        policy = VisionGRU(backbone).train()
        generator = torch.Generator().manual_seed(1)
        compact = torch.randint(0, 256, (2, 6, policy.encoded_size), generator=generator)
        target = torch.rand(2, 6, 2, generator=generator)
        optimizer = torch.optim.Adam(policy.parameters(), 1e-3)
        for _ in range(2):
            optimizer.zero_grad(set_to_none=True)
            (policy.forward_sequence(compact.float()) - target).pow(2).mean().backward()
            optimizer.step()
        return [value.clone() for value in policy.state_dict().values()]

    saved = (
        torch.are_deterministic_algorithms_enabled(),
        torch.is_deterministic_algorithms_warn_only_enabled(),
        torch._C._get_deterministic_fill_uninitialized_memory(),
    )
    try:
        numerics.deterministic_algorithms(torch, warn_only=False, fill_uninitialized_memory=True)
        filled = train()
        numerics.deterministic_algorithms(torch, warn_only=False, fill_uninitialized_memory=False)
        unfilled = train()
    finally:
        torch._C._set_deterministic_algorithms(saved[0], warn_only=saved[1])
        torch._C._set_deterministic_fill_uninitialized_memory(saved[2])
    assert all(torch.equal(a, b) for a, b in zip(filled, unfilled, strict=True))
