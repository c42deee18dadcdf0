"""Benchmark: make_smallworld at full size (139,255 neurons, ~5.4 M edges, with the matching).

Builds the full-size synthetic fly wiring, then measures in fresh processes:

* the whole ``smallworld.build`` (WS graph, counts, Louvain communities, BFS matching, cell
  types, graph figures) at full size, against the issue's targets (<= 600 s, <= 8 GB), with
  the 15 matched distances (fly, SmallWorldNet, a random choice, the range the candidate
  communities reach);
* the vectorised Watts-Strogatz generator against ``networkx.watts_strogatz_graph`` (the
  usual tool) on the same reduced graph (default 20,000 nodes, k = 78), as a speed ratio.

    python benchmarks/smallworld.py [--neurons 139255] [--baseline-nodes 20000] [--json OUT]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from _measure import full_size_fly, in_fresh_process, peak_rss_gb, report_targets

TARGET_SECONDS = 600.0
TARGET_GB = 8.0


def child(mode: str, fly: Path | None, nodes: int, k: int) -> None:
    """One measured step in this process; prints time and peak memory as JSON."""
    import networkx as nx
    import numpy as np

    from flynn.config import schema_defaults, smallworld_config
    from flynn.connectome import smallworld
    from flynn.io import read_connectome

    # Imports happen before the clock starts: only the work itself is timed.
    started = time.perf_counter()
    if mode == "build":
        wiring = smallworld.build(
            read_connectome(fly), smallworld_config(schema_defaults()), log=lambda _: None
        )
        extra = {
            "edges": int(wiring.syn_count.nnz),
            "squared_error": wiring.stats["matching_squared_error"],
            "communities": wiring.stats["communities"],
            "matched_distances": wiring.stats["matched_distances"],
            "matching_summary": wiring.stats["matching_summary"],
        }
    elif mode == "ws_flynn":
        u, _ = smallworld.watts_strogatz(nodes, k, 0.1, np.random.default_rng(0))
        extra = {"edges": int(u.size)}
    else:
        extra = {"edges": nx.watts_strogatz_graph(nodes, k, 0.1, seed=0).number_of_edges()}
    seconds = time.perf_counter() - started
    print(json.dumps({"mode": mode, "seconds": seconds, "peak_gb": peak_rss_gb(), **extra}))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--neurons", type=int, default=139_255)
    parser.add_argument("--baseline-nodes", type=int, default=20_000)
    parser.add_argument("--k", type=int, default=78)
    parser.add_argument("--fly", type=Path, help="an existing prepared fly folder")
    parser.add_argument("--json", type=Path)
    parser.add_argument("--child", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(args.child, args.fly, args.baseline_nodes, args.k)
        return
    with tempfile.TemporaryDirectory(prefix="flynn-bench-") as scratch:
        fly = args.fly or full_size_fly(Path(scratch), args.neurons)
        build = in_fresh_process(__file__, "build", "--fly", str(fly))
    sizes = ("--baseline-nodes", str(args.baseline_nodes), "--k", str(args.k))
    ours = in_fresh_process(__file__, "ws_flynn", *sizes)
    networkx = in_fresh_process(__file__, "ws_networkx", *sizes)
    result = {
        "neurons": args.neurons,
        "build": build,
        "ws_generator": {
            "nodes": args.baseline_nodes,
            "k": args.k,
            "flynn": ours,
            "networkx": networkx,
        },
        "ws_speedup_vs_networkx": networkx["seconds"] / ours["seconds"],
        "ws_memory_ratio_vs_networkx": ours["peak_gb"] / networkx["peak_gb"],
    }
    print(
        f"full-size make_smallworld: {build['seconds']:.1f} s, {build['peak_gb']:.2f} GB peak, "
        f"{build['edges']} edges, squared error {build['squared_error']}"
    )
    print(f"{'distance':28} {'fly':>6} {'ours':>6} {'random':>6} {'rel.err':>7}  reachable")
    for name, row in build["matched_distances"].items():
        low, high = row["reachable"]
        flag = "ok" if row["within_10_percent"] else "-"
        if not row["matchable_within_10_percent"]:
            flag = "not matchable on this graph"
        print(
            f"{name:28} {row['fly']:6.3f} {row['smallworld']:6.3f} {row['random_baseline']:6.3f} "
            f"{row['relative_error']:7.1%}  [{low:.3f}, {high:.3f}] {flag}"
        )
    print(
        f"WS generator at {args.baseline_nodes} nodes, k={args.k}: flynn {ours['seconds']:.2f} s, "
        f"networkx {networkx['seconds']:.2f} s -> {result['ws_speedup_vs_networkx']:.1f}x faster, "
        f"memory {result['ws_memory_ratio_vs_networkx']:.2f}x"
    )
    report_targets(result, build, TARGET_SECONDS, TARGET_GB, args.json)


if __name__ == "__main__":
    main()
