"""Benchmark: analyse_pca at full size (139,255 units) on synthetic float16 states.

Writes --rows kept states per vision condition (4 conditions, one shard each) to memory-mapped
.npy files with their trajectory index, then runs the rule's code (IncrementalPCA streamed from
disk, KDE peaks, bootstrap) in this process and reports seconds and peak memory (VmHWM) against
the 8 GB target. The paper preset keeps ~300 episodes x 45 steps = 13,500 rows per condition.

    python benchmarks/pca.py [--units 139255] [--rows 4000] [--bootstrap 20] [--json OUT]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from _measure import peak_rss_gb

TARGET_PEAK_GB = 8.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--units", type=int, default=139_255)
    parser.add_argument("--rows", type=int, default=4000, help="kept states per condition")
    parser.add_argument("--bootstrap", type=int, default=20)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()

    import numpy as np
    import pandas as pd

    from flynn.analysis.results import build_pca

    rng = np.random.default_rng(0)
    per_episode = 45
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        states_files, steps_files = [], []
        centre = rng.normal(0, 0.3, args.units).astype(np.float32)
        for condition in ("checker", "left_eye", "right_eye", "blind"):
            shift = rng.normal(0, 0.3, args.units).astype(np.float32)
            path = folder / f"{condition}.states.npy"
            states = np.lib.format.open_memmap(
                path, mode="w+", dtype=np.float16, shape=(args.rows, args.units)
            )
            for start in range(0, args.rows, 500):  # written in blocks: never all in memory
                block = min(500, args.rows - start)
                noise = rng.normal(0, 0.5, (block, args.units)).astype(np.float32)
                states[start : start + block] = np.tanh(centre + shift + noise)
            states.flush()
            del states
            pd.DataFrame(
                {
                    "condition": condition,
                    "seed": 1 + np.arange(args.rows) // per_episode,
                    "step": (np.arange(args.rows) % per_episode) * 10,
                    "state_row": np.arange(args.rows),
                }
            ).to_parquet(folder / f"{condition}.trajectories.parquet")
            states_files.append(path)
            steps_files.append(folder / f"{condition}.trajectories.parquet")
        before = peak_rss_gb()
        started = time.perf_counter()
        summary = build_pca(
            "flynn",
            states_files,
            steps_files,
            {"components": 10, "bootstrap_samples": args.bootstrap, "confidence": 0.95},
            0,
            folder / "pca.json",
            folder / "pca.npz",
            log=lambda message: print(message, flush=True),
        )
        seconds = time.perf_counter() - started
    peak = peak_rss_gb()
    result = {
        "units": args.units,
        "rows_per_condition": args.rows,
        "states_gb_on_disk": round(4 * args.rows * args.units * 2 / 1e9, 2),
        "bootstrap_samples": args.bootstrap,
        "seconds": round(seconds, 1),
        "peak_gb": round(peak, 2),
        "peak_gb_before_analysis": round(before, 2),
        "explained_variance_total": summary["pca"]["explained_variance_total"],
        "meets_target": bool(peak <= TARGET_PEAK_GB),
        "target_peak_gb": TARGET_PEAK_GB,
    }
    print(json.dumps(result, indent=2))
    if args.json:
        args.json.write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
