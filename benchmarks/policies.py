"""Benchmark: the four policies at full size (139,255 neurons, ~5.3 M edges).

Each measurement runs in a fresh process (peak memory = that process's VmHWM; the allocator
setting is per process):

1. Training step of the connectome RNN: forward + backward of a chunk at batch 16, with the
   custom sparse autograd (CSR forward, transposed CSR, sampled dense-dense value gradient;
   checkpointed segments) vs the straightforward autograd baseline (message passing with
   ``index_add_``: gather h[:, pre] * w, scatter into post). The baseline keeps B x nnz
   activations per step (~0.7 GB at batch 16), so both are compared on a short chunk
   (--compare-steps, default 8); ours is also measured on the full 130-step chunk.
2. The full 130-step chunk against the micro-batch (16, 32, 64, 128 chunks): cost per
   chunk-step and peak memory, against micro-batch 16 on the earlier path: the retina, wind
   MLP and readout stepped with the recurrence inside the recomputed segments, and glibc's
   default mmap thresholds, which hand every freed buffer back to the kernel
   (``FLYNN_KEEP_FREED_MEMORY=0``).
3. ``act`` for 64 episodes at once vs 64 separate batch-1 calls (per environment step), with
   the neurons in the wiring's order and in reverse Cuthill-McKee order inside the model
   (``models.wired.neuron_order``); ``--only act`` measures this part alone, each pair
   interleaved over ``--act-repeats`` rounds (medians).
4. CNN + GRU baselines: ``act`` cost per step at batch 64, and one DAgger training step (forward
   + backward + Adam over micro-batch x 72 frames of 30 x 60, one torch thread as in the train
   rule) at the default (8 chunks) and the paper (64) micro-batch, flynn's path (channels_last,
   the fused GRU sequence kernel, freed memory kept) vs the earlier path (NCHW convolutions, a
   Python GRUCell loop, glibc's default thresholds) and, at the default micro-batch, vs
   channels_last alone (still the GRUCell loop and glibc's defaults); the losses of the steps
   must agree.

    python benchmarks/policies.py [--neurons 139255] [--wiring DIR] [--json OUT]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
import time
from pathlib import Path

from _measure import full_size_fly, in_fresh_process, peak_rss_gb

from flynn import roster

TARGET_SPEEDUP = 10.0
TARGET_MEMORY_RATIO = 1 / 5
TARGET_BATCHED_ACT = 6.0
TARGET_CHUNK_STEP = 2.0  # micro-batch 16 on the earlier path / the chosen micro-batch
TARGET_CNN_STEP = 1.7
CHUNK_MEMORY_GB = 12.0  # at 64 chunks x 130 steps
MICRO_BATCHES = (16, 32, 64, 128)
CNN_MICRO_BATCHES = {"default": 8, "paper": 64}  # chunks: 8 x 1; 128 / accumulation 2
CNN_CHUNK_STEPS, CNN_BURN_IN = 72, 32
CNN_PATHS = {
    "nchw_loop": "NCHW + GRUCell loop, glibc defaults (the earlier path)",
    "channels_last_loop": "channels_last + GRUCell loop, glibc defaults",
}


def _observations(batch: int) -> dict:
    from flynn.env.robot_env import NavigationEnv
    from flynn.models.policy import observation_batch

    env = NavigationEnv()
    obs, _ = env.reset(seed=1)
    env.close()
    return observation_batch([obs] * batch)


def _connectome_model(wiring: Path, variant: str, neuron_order: str = "file"):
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

        def _advance(self, h, drive, alpha=None):  # h (n, B), drive (B, M), alpha (n, 1)
            messages = h[self._pattern_col.long()] * self.weight_values.unsqueeze(1)
            recurrent = torch.zeros_like(h).index_add_(0, self._post, messages)
            x = torch.zeros_like(h).index_add_(0, self.port_idx, drive.t())
            alpha = self.alpha().unsqueeze(1) if alpha is None else alpha
            return alpha * h + (1 - alpha) * torch.tanh(recurrent + x + self.bias.unsqueeze(1))

    class SteppedInputsRNN(ConnectomeRNN):
        """Training chunks on the earlier path: the retina, the wind MLP and the readout step
        with the recurrence, inside the recomputed segments."""

        def forward_sequence(self, compact):  # (B, T, D) -> (B, T, 2)
            compact = compact.to(torch.float32)
            h, retina, outputs = self.initial_state(compact.shape[0])["h"], None, []
            parameters = [p for p in self.parameters() if p.requires_grad]
            for start in range(0, compact.shape[1], self.cfg.checkpoint_segment):
                chunk = compact[:, start : start + self.cfg.checkpoint_segment]
                commands, h, retina = _SteppedSegment.apply(self, h, retina, chunk, *parameters)
                outputs.append(commands)
            return torch.cat(outputs, dim=1)

        def stepped(self, h, retina, chunk):
            commands = []
            for t in range(chunk.shape[1]):
                drive, retina = self.port_drive(chunk[:, t], retina)
                h = self._advance(h, drive)
                commands.append(self.command(h))
            return torch.stack(commands, dim=1), h, retina

    class _SteppedSegment(torch.autograd.Function):
        @staticmethod
        def forward(ctx, model, h, retina, chunk, *parameters):
            ctx.model, ctx.first = model, retina is None
            retina = h.new_zeros(0) if retina is None else retina
            ctx.save_for_backward(h, retina, chunk)
            with torch.no_grad():
                return model.stepped(h, None if ctx.first else retina, chunk)

        @staticmethod
        def backward(ctx, *grads):
            h, retina, chunk = (t.detach() for t in ctx.saved_tensors)
            h.requires_grad_(True)
            retina.requires_grad_(not ctx.first)
            with torch.enable_grad():
                outputs = ctx.model.stepped(h, None if ctx.first else retina, chunk)
            pairs = [(o, g) for o, g in zip(outputs, grads, strict=True) if g is not None]
            torch.autograd.backward([o for o, _ in pairs], [g for _, g in pairs])
            retina_grad = None if ctx.first else retina.grad
            return (None, h.grad, retina_grad, None, *([None] * (len(ctx.needs_input_grad) - 4)))

    cfg = dataclasses.replace(
        default_model_config(),
        checkpoint_segment=1_000_000 if variant == "baseline" else 10,
        neuron_order=neuron_order,
    )
    cls = {"ours": ConnectomeRNN, "baseline": MessagePassingRNN, "before": SteppedInputsRNN}[
        variant
    ]
    torch.manual_seed(0)
    return cls(read_connectome(wiring), cfg)


def _cnn_on_path(backbone: str, path: str):
    """A CNN + GRU baseline computing as flynn does now, or on an earlier path (CNN_PATHS)."""
    import torch

    from flynn.models.vision_gru import IMAGE_MEAN, IMAGE_STD, VisionGRU

    torch.manual_seed(0)
    model = VisionGRU(backbone)
    if path == "flynn":
        return model

    def cell_loop(compact: torch.Tensor) -> torch.Tensor:  # one GRUCell call per step
        batch, steps, _ = compact.shape
        embedded = model._embed(compact.reshape(batch * steps, -1)).reshape(batch, steps, -1)
        h, outputs = model.initial_state(batch)["h"], []
        for t in range(steps):
            h = model.gru(embedded[:, t], h)
            outputs.append(torch.tanh(model.head(h)))
        return torch.stack(outputs, dim=1)

    model.forward_sequence = cell_loop
    if path == "nchw_loop":
        model.features.to(memory_format=torch.contiguous_format)
        side = model.cfg.image_side

        def embed(compact: torch.Tensor) -> torch.Tensor:
            image = compact[:, : model.pixels].reshape(-1, 1, side, 2 * side) / 255.0
            features = model.pool(model.features((image - IMAGE_MEAN) / IMAGE_STD)).flatten(1)
            return torch.cat([features, compact[:, model.pixels :]], dim=1)

        model._embed = embed
    return model


def _cnn_training(backbone: str, path: str, chunks: int, repeats: int) -> dict:
    """Seconds and losses of 1 + ``repeats`` training steps on fixed random chunks."""
    import torch

    model = _cnn_on_path(backbone, path).train()
    generator = torch.Generator().manual_seed(1)
    compact = torch.rand(chunks, CNN_CHUNK_STEPS, model.encoded_size, generator=generator) * 255
    teacher = torch.rand(chunks, CNN_CHUNK_STEPS, 2, generator=generator) * 2 - 1
    optimiser = torch.optim.Adam(model.parameters(), 1e-3)
    seconds, losses = [], []
    for _ in range(repeats + 1):  # the first step warms up (allocations, kernel choice)
        started = time.perf_counter()
        optimiser.zero_grad(set_to_none=True)
        predicted = model.forward_sequence(compact)
        loss = (predicted[:, CNN_BURN_IN:] - teacher[:, CNN_BURN_IN:]).pow(2).mean()
        loss.backward()
        optimiser.step()
        seconds.append(time.perf_counter() - started)
        losses.append(float(loss.detach()))
    return {"seconds_per_step": statistics.median(seconds[1:]), "losses": losses}


def child(mode: str, wiring: Path, batch: int, steps: int) -> None:
    import torch

    from flynn.jobrun.allocator import keep_freed_memory

    # FLYNN_KEEP_FREED_MEMORY=0 in the environment gives glibc's defaults (the earlier path).
    kept = keep_freed_memory()
    result: dict = {"mode": mode, "batch": batch, "steps": steps, "freed_memory_kept": kept}
    if mode.startswith("cnn_train:"):
        torch.set_num_threads(1)
        _, backbone, path = mode.split(":")
        result.update(_cnn_training(backbone, path, batch, steps))
        result["peak_gb"] = peak_rss_gb()
        print(json.dumps(result))
        return
    torch.set_num_threads(2)
    if mode in ("train_ours", "train_baseline", "train_before"):
        model = _connectome_model(wiring, mode.removeprefix("train_"))
        compact = torch.rand(batch, steps, model.encoded_size)
        compact[..., -2:] = 0.0
        started = time.perf_counter()
        model.forward_sequence(compact).pow(2).mean().backward()
        result["seconds_per_step"] = (time.perf_counter() - started) / steps
        result["seconds_per_chunk_step"] = result["seconds_per_step"] / batch
    elif mode.split(":")[0] in ("act_batched", "act_single"):
        # act_batched[:ORDER]: ORDER is models.wired.neuron_order (file by default).
        kind, _, order = mode.partition(":")
        model = _connectome_model(wiring, "ours", order or "file").eval()
        obs = _observations(batch)
        calls = [obs] if kind == "act_batched" else [{k: v[:1] for k, v in obs.items()}] * batch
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


def _act_orders(run, repeats: int) -> dict:
    """Batched vs single-call act for both neuron orders, interleaved (medians of
    ``repeats``), printed and returned with the ratios."""
    modes = [
        f"{kind}:{order}" for order in ("file", "rcm") for kind in ("act_batched", "act_single")
    ]
    seconds: dict[str, list[float]] = {mode: [] for mode in modes}
    for _ in range(repeats):
        for mode in modes:
            seconds[mode].append(run(mode, 64)["seconds_per_env_step"])
    median = {mode: statistics.median(values) for mode, values in seconds.items()}
    result: dict = {"repeats": repeats, "seconds_per_env_step": seconds, "median": median}
    for order in ("file", "rcm"):
        batched, single = median[f"act_batched:{order}"], median[f"act_single:{order}"]
        result[f"speedup_{order}"] = single / batched
        print(
            f"act, 64 episodes, {order} order: batched {batched * 1e3:.1f} ms vs 64 x batch-1 "
            f"{single * 1e3:.1f} ms per env step: {single / batched:.2f}x "
            f"(target >= {TARGET_BATCHED_ACT}x)"
        )
    result["rcm_vs_file_batched"] = median["act_batched:file"] / median["act_batched:rcm"]
    result["rcm_vs_file_single"] = median["act_single:file"] / median["act_single:rcm"]
    result["rcm_batched_vs_file_single"] = median["act_single:file"] / median["act_batched:rcm"]
    print(
        f"rcm order against the file order: batched {result['rcm_vs_file_batched']:.2f}x, "
        f"single calls {result['rcm_vs_file_single']:.2f}x faster; batched rcm against 64 "
        f"single file-order calls: {result['rcm_batched_vs_file_single']:.2f}x"
    )
    return result


def _cnn_comparison(run, repeats: int, micro_batches: dict[str, int]) -> dict:
    """Training-step ratios of each CNN against the earlier paths, both measured here."""
    results: dict = {}
    for backbone in roster.vision_models():
        for preset, chunks in micro_batches.items():
            paths = ["flynn", "nchw_loop"] + (["channels_last_loop"] if preset == "default" else [])
            timed = 1 if preset == "paper" else repeats  # a paper-size step takes ~20-60 s
            records = {p: run(f"cnn_train:{backbone}:{p}", chunks, timed) for p in paths}
            ours = records["flynn"]
            entry: dict = {"chunks": chunks, "paths": records}
            for path in paths[1:]:
                entry[f"speedup_vs_{path}"] = (
                    records[path]["seconds_per_step"] / ours["seconds_per_step"]
                )
                entry[f"memory_vs_{path}"] = ours["peak_gb"] / records[path]["peak_gb"]
                entry[f"loss_difference_vs_{path}"] = max(
                    abs(a - b) / abs(b)
                    for a, b in zip(ours["losses"], records[path]["losses"], strict=True)
                )
            results[f"{backbone}/{preset}"] = entry
    return results


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--neurons", type=int, default=139_255)
    parser.add_argument("--wiring", type=Path, help="existing prepared fly wiring folder")
    parser.add_argument("--compare-steps", type=int, default=8)
    parser.add_argument("--chunk", type=int, default=130)
    parser.add_argument("--cnn-repeats", type=int, default=3, help="0 skips the CNN steps")
    parser.add_argument(
        "--paper-cnn-chunks",
        type=int,
        default=64,
        help="the paper micro-batch (fewer: a quick run)",
    )
    parser.add_argument("--json", type=Path)
    parser.add_argument("--only", choices=("act",), help="measure only this part")
    parser.add_argument("--act-repeats", type=int, default=3)
    parser.add_argument("--child", help=argparse.SUPPRESS)
    parser.add_argument("--batch", type=int, default=16, help=argparse.SUPPRESS)
    parser.add_argument("--steps", type=int, default=8, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(args.child, args.wiring, args.batch, args.steps)
        return
    with tempfile.TemporaryDirectory(prefix="flynn-bench-") as scratch:
        wiring = args.wiring or full_size_fly(Path(scratch), args.neurons)

        def run(mode: str, batch: int, steps: int = 1, before: bool = False) -> dict:
            sizes = ("--batch", str(batch), "--steps", str(steps))
            earlier_cnn = mode.startswith("cnn_train:") and not mode.endswith(":flynn")
            env = {**os.environ, "FLYNN_KEEP_FREED_MEMORY": "0"} if before or earlier_cnn else None
            record = in_fresh_process(__file__, mode, "--wiring", str(wiring), *sizes, env=env)
            figures = {k: round(v, 4) for k, v in record.items() if isinstance(v, float)}
            label = mode + (" (before)" if before else "")
            print(f"  {label:<34} batch {batch:>3} steps {steps:>3}: {json.dumps(figures)}")
            return record

        if args.only == "act":
            result = _act_orders(run, args.act_repeats)
            if args.json:
                args.json.write_text(json.dumps(result, indent=2) + "\n")
            return
        ours = run("train_ours", 16, args.compare_steps)
        baseline = run("train_baseline", 16, args.compare_steps)
        # The baseline as the earlier benchmark ran it: glibc's defaults cost it most (its B x
        # nnz buffers are mapped and faulted in afresh every step).
        baseline_before = run("train_baseline", 16, args.compare_steps, before=True)
        before_chunk = run("train_before", 16, args.chunk, before=True)
        sweep = {b: run("train_ours", b, args.chunk) for b in MICRO_BATCHES}
        batched = run("act_batched", 64)
        single = run("act_single", 64)
        cnn_act = {name: run(f"cnn_{name}", 64) for name in roster.vision_models()}
        micro = {**CNN_MICRO_BATCHES, "paper": args.paper_cnn_chunks}
        cnn_train = _cnn_comparison(run, args.cnn_repeats, micro) if args.cnn_repeats else {}
    fitting = {b: r for b, r in sweep.items() if b < 64 or r["peak_gb"] <= CHUNK_MEMORY_GB}
    chosen = min(fitting, key=lambda b: fitting[b]["seconds_per_chunk_step"])
    result = {
        "neurons": args.neurons,
        "train_compare_steps": args.compare_steps,
        "train_ours": ours,
        "train_baseline": baseline,
        "train_speedup": baseline["seconds_per_step"] / ours["seconds_per_step"],
        "train_memory_ratio": ours["peak_gb"] / baseline["peak_gb"],
        "train_baseline_before": baseline_before,
        "train_speedup_vs_baseline_before": baseline_before["seconds_per_step"]
        / ours["seconds_per_step"],
        "chunk_before": before_chunk,
        "micro_batch_sweep": {str(b): r for b, r in sweep.items()},
        "chosen_micro_batch": chosen,
        "chunk_step_gain": before_chunk["seconds_per_chunk_step"]
        / sweep[chosen]["seconds_per_chunk_step"],
        "act_batched": batched,
        "act_single": single,
        "act_speedup": single["seconds_per_env_step"] / batched["seconds_per_env_step"],
        "cnn_act_batch64": cnn_act,
        "cnn_train": cnn_train,
    }
    cnn_met = all(entry["speedup_vs_nchw_loop"] >= TARGET_CNN_STEP for entry in cnn_train.values())
    result["meets_targets"] = (
        result["train_speedup"] >= TARGET_SPEEDUP
        and result["train_memory_ratio"] <= TARGET_MEMORY_RATIO
        and result["chunk_step_gain"] >= TARGET_CHUNK_STEP
        and sweep[64]["peak_gb"] <= CHUNK_MEMORY_GB
        and result["act_speedup"] >= TARGET_BATCHED_ACT
        and cnn_met
    )
    print(
        f"training step (batch 16, {args.compare_steps} steps): "
        f"{result['train_speedup']:.1f}x faster, {result['train_memory_ratio']:.2f}x the memory "
        f"of the index_add_ baseline (targets >= {TARGET_SPEEDUP}x, <= {TARGET_MEMORY_RATIO:.2f}x)"
    )
    print(
        f"  against the baseline with glibc's defaults (freed memory handed back): "
        f"{result['train_speedup_vs_baseline_before']:.1f}x faster, "
        f"{ours['peak_gb'] / baseline_before['peak_gb']:.2f}x the memory"
    )
    before_ms = before_chunk["seconds_per_chunk_step"] * 1e3
    print(f"{args.chunk}-step chunk, micro-batch 16, earlier path: {before_ms:.1f} ms/chunk-step")
    for b, record in sweep.items():
        ms, gb = record["seconds_per_chunk_step"] * 1e3, record["peak_gb"]
        gain = before_chunk["seconds_per_chunk_step"] / record["seconds_per_chunk_step"]
        print(f"  micro-batch {b:>3}: {ms:.1f} ms per chunk-step, {gb:.2f} GB peak, {gain:.2f}x")
    print(
        f"chosen micro-batch {chosen} (cheapest within {CHUNK_MEMORY_GB:.0f} GB): "
        f"{result['chunk_step_gain']:.1f}x cheaper per chunk-step than micro-batch 16 on the "
        f"earlier path (target >= {TARGET_CHUNK_STEP}x)"
    )
    ours_ms, theirs_ms = (r["seconds_per_env_step"] * 1e3 for r in (batched, single))
    print(
        f"act, 64 episodes: batched {ours_ms:.0f} ms vs 64 x batch-1 {theirs_ms:.0f} ms per env "
        f"step: {result['act_speedup']:.1f}x (target >= {TARGET_BATCHED_ACT}x)"
    )
    for name, record in cnn_act.items():
        ms = record["seconds_per_env_step"] * 1e3
        print(f"{name} act at batch 64: {ms:.0f} ms per env step")
    for key, entry in cnn_train.items():
        backbone, preset = key.split("/")
        for path, description in CNN_PATHS.items():
            if f"speedup_vs_{path}" not in entry:
                continue
            print(
                f"{backbone} training step: {entry[f'speedup_vs_{path}']:.1f}x faster than "
                f"{description} ({preset} micro-batch, {entry['chunks']} chunks; "
                f"{entry[f'memory_vs_{path}']:.2f}x the peak memory; losses within "
                f"{entry[f'loss_difference_vs_{path}']:.1e})"
            )
    print(f"targets: {'met' if result['meets_targets'] else 'NOT met'}")
    if args.json:
        args.json.write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
