"""GPU check: the CUDA path against the CPU, full-size timings, one tiny training job on CUDA.

One prepared script for a CUDA machine (<= 8 minutes on one H100-class GPU); prints one JSON
object (and writes it with --json). Each part is recorded on its own: a failing part gives its
error in the JSON and the others still run.

1. ``sparse``: the custom CSR autograd (``flynn.models.sparse.csr_matmul``) on the device
   against the CPU: output, value gradient and input gradient (max relative error).
2. ``policies``: every model (FLYNN and SmallWorldNet on a small synthetic wiring, the two CNN
   baselines) built on the CPU and copied to the device: ``act`` commands over 5 environment
   steps and a training chunk's loss and gradients against the CPU.
3. ``full_chunk``: the connectome RNN at full size (139,255 neurons, ~5.3 M edges), forward +
   backward of 64 chunks x 130 steps: seconds, seconds per chunk-step, peak GPU memory (the
   authors' code needed a 32 GB card).
4. ``act``: ``act`` for 64 episodes at once vs 64 batch-1 calls at full size (per env step).
5. ``train_job``: the tiny preset's first FLYNN ``train_dagger`` job with ``device: cuda``
   through Snakemake (its connectome and collection jobs first), wall time and the device the
   job's provenance sidecar records.

    MUJOCO_GL=egl python benchmarks/gpu_check.py [--device cuda] [--json OUT]
    python benchmarks/gpu_check.py --device cpu --neurons 4000 --chunks 4 --skip-train-job
        (a quick run of the same code on a machine without a GPU)
"""

from __future__ import annotations

import argparse
import copy
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
import traceback
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch
from _measure import full_size_fly

from flynn import roster

REPO = Path(__file__).resolve().parents[1]
SMALL_WIRING_NEURONS = 4_000
# float32 on a GPU sums in another order than on the CPU: these bound the relative difference
# (max |a - b| / max |b|) a correct kernel shows.
TOLERANCE = {"sparse": 1e-4, "act": 1e-3, "loss": 1e-3, "gradient": 1e-2}


def relative_error(device_value: torch.Tensor, cpu_value: torch.Tensor) -> float:
    """max |a - b| / max |b| (0 when both are zero); a on any device, b on the CPU."""
    a, b = device_value.detach().float().cpu(), cpu_value.detach().float().cpu()
    scale = float(b.abs().max())
    return float((a - b).abs().max()) / scale if scale > 0 else float((a - b).abs().max())


def synchronise(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize(device)


def peak_memory_gb(device: torch.device) -> float | None:
    return torch.cuda.max_memory_allocated(device) / 1024**3 if device.type == "cuda" else None


def check_sparse(device: torch.device) -> dict:
    """csr_matmul and its gradients on ``device`` against the CPU (2,000 x 2,000, 2 %)."""
    import scipy.sparse as sp

    from flynn.models.sparse import CSRPattern, csr_matmul

    rng = np.random.default_rng(0)
    matrix = sp.random(2_000, 2_000, density=0.02, random_state=rng, format="csr")
    x = torch.as_tensor(rng.standard_normal((2_000, 16)), dtype=torch.float32)
    upstream = torch.as_tensor(rng.standard_normal((2_000, 16)), dtype=torch.float32)
    values = torch.as_tensor(matrix.data, dtype=torch.float32)
    results = {}
    for where in (torch.device("cpu"), device):
        pattern = CSRPattern.from_scipy(matrix, device=where)
        v = values.to(where).requires_grad_(True)
        inputs = x.to(where).requires_grad_(True)
        y = csr_matmul(v, inputs, pattern)
        (y * upstream.to(where)).sum().backward()
        results[where.type] = (y, v.grad, inputs.grad)
    cpu, dev = results["cpu"], results[device.type]
    errors = {
        name: relative_error(d, c)
        for name, d, c in zip(("output", "value_gradient", "input_gradient"), dev, cpu, strict=True)
    }
    return {"nnz": int(matrix.nnz), "relative_error": errors, "tolerance": TOLERANCE["sparse"]}


def _observation_stream(steps: int, batch: int) -> list[dict]:
    """``steps`` observation batches of ``batch`` episodes under one fixed gentle turn
    (layout seeds 1..batch)."""
    from flynn.env.robot_env import NavigationEnv
    from flynn.models.policy import observation_batch

    envs = [NavigationEnv() for _ in range(batch)]
    observations = [env.reset(seed=1 + i)[0] for i, env in enumerate(envs)]
    batches = []
    for _ in range(steps):
        batches.append(observation_batch(observations))
        observations = [env.step(np.array([0.3, 0.1], np.float32))[0] for env in envs]
    for env in envs:
        env.close()
    return batches


def train_without_randomness(policy: torch.nn.Module) -> None:
    """Training mode (batch statistics in the CNNs' BatchNorm) with dropout and stochastic
    depth off: their masks come from each device's own generator and never agree."""
    from torchvision.ops import StochasticDepth

    policy.train()
    for module in policy.modules():
        if isinstance(module, (torch.nn.Dropout, StochasticDepth)):
            module.eval()


def check_policies(device: torch.device, config: dict, connectome_root: Path) -> dict:
    """Every model on ``device`` against the same weights on the CPU."""
    from flynn.models.registry import build_policy

    observations = _observation_stream(steps=5, batch=4)
    results: dict = {}
    for name in roster.by_family():
        torch.manual_seed(0)
        cpu_policy = build_policy(name, config, connectome_root)
        device_policy = copy.deepcopy(cpu_policy).to(device)
        commands: dict[str, list[np.ndarray]] = {}
        for key, policy in (("cpu", cpu_policy), ("device", device_policy)):
            policy.eval()
            policy.reset(4)
            commands[key] = [policy.act(batch) for batch in observations]
        act_error = max(
            relative_error(torch.as_tensor(d), torch.as_tensor(c))
            for d, c in zip(commands["device"], commands["cpu"], strict=True)
        )
        generator = torch.Generator().manual_seed(1)
        compact = torch.rand(4, 24, cpu_policy.encoded_size, generator=generator)
        losses, gradients = {}, {}
        for key, policy in (("cpu", cpu_policy), ("device", device_policy)):
            train_without_randomness(policy)
            policy.zero_grad()
            loss = policy.forward_sequence(compact.to(policy.device)).pow(2).mean()
            loss.backward()
            losses[key] = loss.detach().cpu()
            gradients[key] = [p.grad for p in policy.parameters() if p.grad is not None]
        gradient_error = max(
            relative_error(d, c) for d, c in zip(gradients["device"], gradients["cpu"], strict=True)
        )
        results[name] = {
            "act_relative_error": act_error,
            "loss_relative_error": relative_error(losses["device"], losses["cpu"]),
            "gradient_relative_error": gradient_error,
        }
    results["tolerance"] = {k: TOLERANCE[k] for k in ("act", "loss", "gradient")}
    return results


def _full_size_model(wiring: Path, device: torch.device):
    from flynn.io import read_connectome
    from flynn.models.connectome_rnn import ConnectomeRNN, default_model_config

    torch.manual_seed(0)
    return ConnectomeRNN(read_connectome(wiring), default_model_config()).to(device)


def check_full_chunk(device: torch.device, wiring: Path, chunks: int, steps: int) -> dict:
    """Forward + backward of ``chunks`` x ``steps`` at full size (the second of two repeats)."""
    model = _full_size_model(wiring, device)
    compact = torch.rand(chunks, steps, model.encoded_size, device=device)
    compact[..., -2:] = 0.0
    if device.type == "cuda":
        torch.cuda.reset_peak_memory_stats(device)
    seconds = []
    for _ in range(2):
        model.zero_grad()
        synchronise(device)
        started = time.perf_counter()
        model.forward_sequence(compact).pow(2).mean().backward()
        synchronise(device)
        seconds.append(time.perf_counter() - started)
    return {
        "neurons": model.n_neurons,
        "edges": int(model.weight_values.numel()),
        "chunks": chunks,
        "steps": steps,
        "seconds": seconds[-1],
        "seconds_per_chunk_step": seconds[-1] / (chunks * steps),
        "peak_gpu_memory_gb": peak_memory_gb(device),
    }


def check_act(device: torch.device, wiring: Path, episodes: int) -> dict:
    """Batched ``act`` for ``episodes`` vs ``episodes`` batch-1 calls (median of 5 env steps)."""
    model = _full_size_model(wiring, device).eval()
    batch = _observation_stream(steps=1, batch=1)[0]
    together = {k: np.repeat(v, episodes, axis=0) for k, v in batch.items()}

    def per_env_step(calls: list[dict]) -> float:
        model.reset(len(calls[0]["wind"]))
        timings = []
        for repeat in range(8):  # 3 warm-up steps, then 5 timed
            synchronise(device)
            started = time.perf_counter()
            for call in calls:
                model.act(call)
            synchronise(device)
            if repeat >= 3:
                timings.append(time.perf_counter() - started)
        return statistics.median(timings)

    batched = per_env_step([together])
    single = per_env_step([batch] * episodes)
    return {
        "episodes": episodes,
        "batched_seconds_per_env_step": batched,
        "single_calls_seconds_per_env_step": single,
        "speedup": single / batched,
    }


def check_train_job(device_name: str, timeout_s: int) -> dict:
    """The tiny preset's first FLYNN training job with ``device: <device_name>``."""
    target = "results/models/flynn/seed0/iter1/checkpoint.pt"
    with tempfile.TemporaryDirectory(prefix="flynn-gpu-check-") as scratch:
        overlay = Path(scratch) / "device.yaml"
        overlay.write_text(f"device: {device_name}\ndagger: {{training_seeds: [0]}}\n")
        command = [
            sys.executable, "-m", "snakemake", "-s",
            str(REPO / "workflow/Snakefile"), "-d", scratch,
            "--cores", "4", target,
            "--configfile", str(REPO / "config/tiny.yaml"), str(overlay),
        ]  # fmt: skip
        env = {
            **os.environ,
            "PYTHONPATH": f"{REPO / 'src'}{os.pathsep}" + os.environ.get("PYTHONPATH", ""),
        }
        started = time.perf_counter()
        done = subprocess.run(command, capture_output=True, text=True, timeout=timeout_s, env=env)
        seconds = time.perf_counter() - started
        result: dict = {"returncode": done.returncode, "seconds_with_upstream_jobs": seconds}
        sidecar = Path(scratch) / f"{target}.prov.json"
        if done.returncode != 0 or not sidecar.exists():
            result["log_tail"] = (done.stdout + done.stderr)[-3000:]
            return result
        provenance = json.loads(sidecar.read_text())
        result["device"] = provenance["device"]
        benchmark = Path(scratch) / "results/benchmarks/train_dagger/flynn/seed0/iter1.tsv"
        if benchmark.exists():
            header, row = benchmark.read_text().splitlines()[:2]
            timings = dict(zip(header.split("\t"), row.split("\t"), strict=True))
            result["train_job_seconds"] = float(timings["s"])
        return result


def run_part(results: dict, name: str, part: Callable[[], dict]) -> None:
    """Record one part's result or its error, with its wall time."""
    started = time.perf_counter()
    try:
        results[name] = part()
    except Exception as error:  # the other parts still run; the JSON says what failed
        results[name] = {
            "error": f"{type(error).__name__}: {error}",
            "traceback": traceback.format_exc()[-2000:],
        }
    results[name]["wall_seconds"] = round(time.perf_counter() - started, 2)
    print(
        f"gpu_check: {name} done in {results[name]['wall_seconds']} s", file=sys.stderr, flush=True
    )


def verdict(results: dict) -> bool:
    """Every part ran and every CUDA-vs-CPU difference is inside its tolerance."""
    if any("error" in part for part in results.values() if isinstance(part, dict)):
        return False
    sparse = results.get("sparse", {}).get("relative_error", {})
    ok = all(e <= TOLERANCE["sparse"] for e in sparse.values())
    for name, entry in results.get("policies", {}).items():
        if not isinstance(entry, dict) or name == "tolerance":
            continue
        ok &= entry["act_relative_error"] <= TOLERANCE["act"]
        ok &= entry["loss_relative_error"] <= TOLERANCE["loss"]
        ok &= entry["gradient_relative_error"] <= TOLERANCE["gradient"]
    job = results.get("train_job")
    if job is not None and not job.get("skipped"):
        ok &= job.get("returncode") == 0 and job.get("device", "").startswith(results["device"])
    return bool(ok)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--device", default="cuda", help="cuda (default) or cpu for a dry run")
    parser.add_argument("--neurons", type=int, default=139_255)
    parser.add_argument("--wiring", type=Path, help="an existing prepared full-size fly wiring")
    parser.add_argument("--chunks", type=int, default=64)
    parser.add_argument("--steps", type=int, default=130)
    parser.add_argument("--episodes", type=int, default=64)
    parser.add_argument("--skip-train-job", action="store_true")
    parser.add_argument("--train-job-timeout", type=int, default=300)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()

    from flynn import config as config_module
    from flynn.jobrun.allocator import keep_freed_memory

    keep_freed_memory()
    device = torch.device(args.device)
    if device.type == "cuda" and not torch.cuda.is_available():
        sys.exit(f"gpu_check: --device cuda, but torch {torch.__version__} sees no GPU")
    torch.set_num_threads(min(8, os.cpu_count() or 1))
    results: dict = {
        "device": device.type,
        "gpu": torch.cuda.get_device_name(device) if device.type == "cuda" else None,
        "torch": torch.__version__,
        "cuda": torch.version.cuda,
    }
    started = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="flynn-gpu-check-") as scratch:
        root = Path(scratch)
        small = full_size_fly(root / "small", SMALL_WIRING_NEURONS)
        (root / "connectome").mkdir()
        for wiring in roster.wirings():  # one small wiring stands in for all
            (root / "connectome" / wiring).symlink_to(small)
        config = config_module.resolve(
            {"models": {"vision": {"pretrained": "random"}}}, config_module.load_schema()
        )
        run_part(results, "sparse", lambda: check_sparse(device))
        run_part(results, "policies", lambda: check_policies(device, config, root / "connectome"))
        wiring = args.wiring or full_size_fly(root / "full", args.neurons)
        run_part(
            results, "full_chunk", lambda: check_full_chunk(device, wiring, args.chunks, args.steps)
        )
        run_part(results, "act", lambda: check_act(device, wiring, args.episodes))
    if args.skip_train_job:
        results["train_job"] = {"skipped": True}
    else:
        run_part(results, "train_job", lambda: check_train_job(device.type, args.train_job_timeout))
    results["total_seconds"] = round(time.perf_counter() - started, 1)
    results["passed"] = verdict(results)
    text = json.dumps(results, indent=2)
    print(text)
    if args.json:
        args.json.write_text(text + "\n")
    sys.exit(0 if results["passed"] else 1)


if __name__ == "__main__":
    main()
