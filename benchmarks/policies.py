"""Benchmark: the four policies at full size (139,255 neurons, ~5.3 M edges).

Each measurement runs in a fresh process (peak memory = that process's VmHWM):

1. Training step of the connectome RNN: forward + backward of a chunk at batch 16, with the
   custom sparse autograd (CSR forward, transposed CSR, sampled dense-dense value gradient;
   checkpointed segments) vs the straightforward autograd baseline (message passing with
   ``index_add_``: gather h[:, pre] * w, scatter into post). The baseline keeps B x nnz
   activations per step (~0.7 GB at batch 16), so both are compared on a short chunk
   (--compare-steps, default 8); ours is also measured on the full 130-step chunk.
2. ``act`` for 64 episodes at once vs 64 separate batch-1 calls (per environment step).
3. CNN + GRU baselines: ``act`` cost per step at batch 64.

    python benchmarks/policies.py [--neurons 139255] [--json OUT]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from _measure import full_size_fly, in_fresh_process, peak_rss_gb

TARGET_SPEEDUP = 3.0
TARGET_MEMORY_RATIO = 1 / 3
TARGET_BATCHED_ACT = 4.0


def _observations(batch: int) -> dict:
    from flynn.env.robot_env import NavigationEnv
    from flynn.models.policy import observation_batch

    env = NavigationEnv()
    obs, _ = env.reset(seed=1)
    env.close()
    return observation_batch([obs] * batch)


def _connectome_model(wiring: Path, baseline: bool):
    import dataclasses

    import torch

    from flynn.io import read_connectome
    from flynn.models.connectome_rnn import ConnectomeRNN, default_model_config

    class MessagePassingRNN(ConnectomeRNN):
        """The straightforward version: autograd through gather / index_add_."""

        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            counts = self._pattern_crow[1:] - self._pattern_crow[:-1]
            self.register_buffer(
                "_post",
                torch.repeat_interleave(torch.arange(self.n_neurons), counts.long()),
                persistent=False,
            )

        def _advance(self, h, drive):  # h (n, B), drive (B, M)
            messages = h[self._pattern_col.long()] * self.weight_values.unsqueeze(1)
            recurrent = torch.zeros_like(h).index_add_(0, self._post, messages)
            x = torch.zeros_like(h).index_add_(0, self.port_idx, drive.t())
            alpha = self.alpha().unsqueeze(1)
            return alpha * h + (1 - alpha) * torch.tanh(recurrent + x + self.bias.unsqueeze(1))

    cfg = dataclasses.replace(
        default_model_config(), checkpoint_segment=1_000_000 if baseline else 10
    )
    cls = MessagePassingRNN if baseline else ConnectomeRNN
    torch.manual_seed(0)
    return cls(read_connectome(wiring), cfg)


def child(mode: str, wiring: Path, batch: int, steps: int) -> None:
    import torch

    torch.set_num_threads(2)
    result: dict = {"mode": mode, "batch": batch, "steps": steps}
    if mode in ("train_ours", "train_baseline"):
        model = _connectome_model(wiring, baseline=mode == "train_baseline")
        compact = torch.rand(batch, steps, model.encoded_size)
        compact[..., -2:] = 0.0
        started = time.perf_counter()
        model.forward_sequence(compact).pow(2).mean().backward()
        result["seconds_per_step"] = (time.perf_counter() - started) / steps
    elif mode in ("act_batched", "act_single"):
        model = _connectome_model(wiring, baseline=False).eval()
        obs = _observations(batch)
        calls = [obs] if mode == "act_batched" else [{k: v[:1] for k, v in obs.items()}] * batch
        model.reset(len(calls[0]["wind"]))
        timings = []
        for repeat in range(8):  # the median of 5 timed env steps after 3 warm-up ones
            started = time.perf_counter()
            for call in calls:
                model.act(call)
            if repeat >= 3:
                timings.append(time.perf_counter() - started)
        result["seconds_per_env_step"] = float(sorted(timings)[len(timings) // 2])
    else:
        from flynn.models.vision_gru import VisionGRU

        torch.manual_seed(0)
        model = VisionGRU(mode.removeprefix("cnn_")).eval()
        obs = _observations(batch)
        model.reset(batch)
        model.act(obs)
        started = time.perf_counter()
        for _ in range(5):
            model.act(obs)
        result["seconds_per_env_step"] = (time.perf_counter() - started) / 5
    result["peak_gb"] = peak_rss_gb()
    print(json.dumps(result))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--neurons", type=int, default=139_255)
    parser.add_argument("--wiring", type=Path, help="existing prepared fly wiring folder")
    parser.add_argument("--compare-steps", type=int, default=8)
    parser.add_argument("--chunk", type=int, default=130)
    parser.add_argument("--json", type=Path)
    parser.add_argument("--child", help=argparse.SUPPRESS)
    parser.add_argument("--batch", type=int, default=16, help=argparse.SUPPRESS)
    parser.add_argument("--steps", type=int, default=8, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(args.child, args.wiring, args.batch, args.steps)
        return
    with tempfile.TemporaryDirectory(prefix="flynn-bench-") as scratch:
        wiring = args.wiring or full_size_fly(Path(scratch), args.neurons)

        def run(mode: str, batch: int, steps: int = 1) -> dict:
            sizes = ("--batch", str(batch), "--steps", str(steps))
            record = in_fresh_process(__file__, mode, "--wiring", str(wiring), *sizes)
            figures = {k: round(v, 4) for k, v in record.items() if isinstance(v, float)}
            print(f"  {mode:<16} batch {batch:>2} steps {steps:>3}: {json.dumps(figures)}")
            return record

        ours = run("train_ours", 16, args.compare_steps)
        baseline = run("train_baseline", 16, args.compare_steps)
        full_chunk = run("train_ours", 16, args.chunk)
        batched = run("act_batched", 64)
        single = run("act_single", 64)
        cnn = {name: run(f"cnn_{name}", 64) for name in ("efficientnet", "mobilenet")}
    result = {
        "neurons": args.neurons,
        "train_compare_steps": args.compare_steps,
        "train_ours": ours,
        "train_baseline": baseline,
        "train_speedup": baseline["seconds_per_step"] / ours["seconds_per_step"],
        "train_memory_ratio": ours["peak_gb"] / baseline["peak_gb"],
        "train_full_chunk": full_chunk,
        "act_batched": batched,
        "act_single": single,
        "act_speedup": single["seconds_per_env_step"] / batched["seconds_per_env_step"],
        "cnn_act_batch64": cnn,
    }
    result["meets_targets"] = (
        result["train_speedup"] >= TARGET_SPEEDUP
        and result["train_memory_ratio"] <= TARGET_MEMORY_RATIO
        and result["act_speedup"] >= TARGET_BATCHED_ACT
    )
    print(
        f"training step (batch 16, {args.compare_steps} steps): "
        f"{result['train_speedup']:.1f}x faster, {result['train_memory_ratio']:.2f}x the memory "
        f"of the index_add_ baseline (targets >= {TARGET_SPEEDUP}x, <= {TARGET_MEMORY_RATIO:.2f}x)"
    )
    ms, gb = full_chunk["seconds_per_step"] * 1e3, full_chunk["peak_gb"]
    print(f"{args.chunk}-step chunk at batch 16: {ms:.0f} ms/step, {gb:.2f} GB peak")
    ours_ms, theirs_ms = (r["seconds_per_env_step"] * 1e3 for r in (batched, single))
    print(
        f"act, 64 episodes: batched {ours_ms:.0f} ms vs 64 x batch-1 {theirs_ms:.0f} ms per env "
        f"step: {result['act_speedup']:.1f}x (target >= {TARGET_BATCHED_ACT}x)"
    )
    for name, record in cnn.items():
        print(f"{name} act at batch 64: {record['seconds_per_env_step'] * 1e3:.0f} ms per env step")
    print(f"targets: {'met' if result['meets_targets'] else 'NOT met'}")
    if args.json:
        args.json.write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
