"""Benchmark: prepare_connectome on the full-size synthetic connectome.

Generates the FlyWire-sized synthetic FAFB files (139,255 neurons, ~5.3 M pairs, ~7 M rows),
then measures, each in a fresh process, wall time and peak memory of

* baseline: ``pandas.read_csv`` of the connections file alone (the I/O floor any preparation
  pays), and
* prepare: the pipeline's ``prepare.run`` (read, aggregate, threshold, spectral radius, ports,
  write),

and reports prepare as a ratio of the baseline, beside the issue's targets (<= 120 s, <= 6 GB).

    python benchmarks/prepare_connectome.py [--neurons 139255] [--raw DIR] [--json OUT]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from _measure import in_fresh_process, peak_rss_gb, report_targets

TARGET_SECONDS = 120.0
TARGET_GB = 6.0


def child(mode: str, raw: Path, out: Path) -> None:
    """Run one measured step in this process and print its time and peak RSS as JSON."""
    started = time.perf_counter()
    if mode == "baseline":
        import pandas as pd

        rows = len(pd.read_csv(raw / "connections.csv.gz"))
    else:
        from flynn import config
        from flynn.connectome import prepare

        resolved = config.resolve({}, config.load_schema())
        stats = prepare.run(
            prepare.FafbPaths.in_folder(raw),
            out,
            config.prepare_config(resolved),
            log=lambda _: None,
        )
        rows = stats["rows_read"]
    seconds = time.perf_counter() - started
    peak_gb = peak_rss_gb()
    print(json.dumps({"mode": mode, "seconds": seconds, "peak_gb": peak_gb, "rows": rows}))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--neurons", type=int, default=139_255)
    parser.add_argument("--mean-out-degree", type=float, default=38.4)
    parser.add_argument("--raw", type=Path, help="existing FAFB-format folder (skip generation)")
    parser.add_argument("--out", type=Path)
    parser.add_argument("--json", type=Path, help="also write the results here")
    parser.add_argument("--child", choices=["baseline", "prepare"], help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(args.child, args.raw, args.out)
        return

    with tempfile.TemporaryDirectory(prefix="flynn-bench-") as scratch:
        scratch = Path(scratch)
        raw = args.raw or scratch / "raw"
        if args.raw is None:
            from flynn.config import SyntheticConfig
            from flynn.connectome import synthetic

            started = time.perf_counter()
            cfg = SyntheticConfig(args.neurons, args.mean_out_degree, 5, 0)
            meta = synthetic.generate(cfg, raw, log=lambda _: None)
            seconds = time.perf_counter() - started
            print(
                f"generated {meta['n_neurons']} neurons, {meta['connected_pairs']} pairs, "
                f"{meta['connection_rows']} rows in {seconds:.1f} s"
            )
        baseline = in_fresh_process(
            __file__, "baseline", "--raw", str(raw), "--out", str(scratch / "out")
        )
        prepared = in_fresh_process(
            __file__, "prepare", "--raw", str(raw), "--out", str(scratch / "out")
        )
    result = {
        "neurons": args.neurons,
        "rows": prepared["rows"],
        "baseline_read_csv": baseline,
        "prepare": prepared,
        "time_ratio": prepared["seconds"] / baseline["seconds"],
        "memory_ratio": prepared["peak_gb"] / baseline["peak_gb"],
    }
    print(f"{'step':<22}{'seconds':>10}{'peak GB':>10}")
    print(f"{'pandas.read_csv':<22}{baseline['seconds']:>10.1f}{baseline['peak_gb']:>10.2f}")
    print(f"{'prepare_connectome':<22}{prepared['seconds']:>10.1f}{prepared['peak_gb']:>10.2f}")
    time_ratio, memory_ratio = result["time_ratio"], result["memory_ratio"]
    print(f"ratio prepare/baseline: time {time_ratio:.2f}x, memory {memory_ratio:.2f}x")
    report_targets(result, prepared, TARGET_SECONDS, TARGET_GB, args.json)


if __name__ == "__main__":
    main()
