"""Benchmark: one DAgger training step of the CNN baselines, channels_last (flynn) vs NCHW.

Both paths in the same process, same weights and chunks (the default preset's micro-batch:
8 chunks of 72 steps, 30 x 60 pixels), one torch thread as in the train rule; forward +
backward + Adam step, median of --repeats after one warm-up.

    python benchmarks/cnn_memory_format.py [--chunks 8] [--repeats 3] [--threads 1]
"""

from __future__ import annotations

import argparse
import statistics
import time

import torch

from flynn.models.vision_gru import IMAGE_MEAN, IMAGE_STD, VisionGRU


def nchw_copy(model: VisionGRU) -> VisionGRU:
    """The same model with its convolutions and input in the default (NCHW) layout."""
    plain = VisionGRU(model.name, model.cfg)
    plain.load_state_dict(model.state_dict())
    plain.features.to(memory_format=torch.contiguous_format)
    side = plain.cfg.image_side

    def embed(compact: torch.Tensor) -> torch.Tensor:
        image = compact[:, : plain.pixels].reshape(-1, 1, side, 2 * side) / 255.0
        features = plain.pool(plain.features((image - IMAGE_MEAN) / IMAGE_STD)).flatten(1)
        return torch.cat([features, compact[:, plain.pixels :]], dim=1)

    plain._embed = embed
    return plain


def step_seconds(model: VisionGRU, compact: torch.Tensor, repeats: int) -> float:
    optimiser = torch.optim.Adam(model.parameters(), 1e-3)
    times = []
    for _ in range(repeats + 1):
        started = time.perf_counter()
        optimiser.zero_grad(set_to_none=True)
        model.forward_sequence(compact).pow(2).mean().backward()
        optimiser.step()
        times.append(time.perf_counter() - started)
    return statistics.median(times[1:])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--chunks", type=int, default=8)
    parser.add_argument("--steps", type=int, default=72, help="chunk length (burn-in + unroll)")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    for backbone in ("efficientnet", "mobilenet"):
        torch.manual_seed(0)
        fast = VisionGRU(backbone).train()
        plain = nchw_copy(fast).train()
        compact = torch.rand(args.chunks, args.steps, fast.encoded_size) * 255
        nchw = step_seconds(plain, compact, args.repeats)
        nhwc = step_seconds(fast, compact, args.repeats)
        print(
            f"{backbone} training step: {nchw / nhwc:.1f}x faster than NCHW "
            f"({nhwc:.2f} s vs {nchw:.2f} s, {args.chunks} chunks x {args.steps} steps)"
        )


if __name__ == "__main__":
    main()
