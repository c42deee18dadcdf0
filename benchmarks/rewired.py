"""Benchmark: make_rewired at full size (139,255 neurons, ~5.3 M connections) and the swap chain
against networkx.

Builds the full-size synthetic fly wiring, then measures in fresh processes:

* the whole ``rewired.build`` (10 x E proposed swaps, degree check, spectral radius, graph
  figures, the 15 sensory distances) at full size, against the issue's targets (<= 600 s,
  <= 8 GB);
* the vectorised swap chain against ``networkx.directed_edge_swap`` (the usual tool; a triple
  swap) on the same induced subgraph of the full-size fly (default 20,000 nodes), each doing the
  same number of accepted swaps, as a ratio of swaps per second; both results are checked for
  identical in- and out-degrees and for no self-loop or repeated connection.

    python benchmarks/rewired.py [--neurons 139255] [--sample-nodes 20000] [--json OUT]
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


def _write_sample(fly: Path, nodes: int, target: Path) -> int:
    """The fly's connections among ``nodes`` random neurons (seed 0) as pre/post arrays in
    ``target`` (npz), autapses left out (ours keeps them fixed, networkx's would move them);
    returns their number."""
    import numpy as np

    from flynn.io import read_connectome

    matrix = read_connectome(fly).syn_count
    keep = np.sort(np.random.default_rng(0).choice(matrix.shape[0], nodes, replace=False))
    coo = matrix[keep][:, keep].tocoo()
    off_diagonal = coo.row != coo.col
    pre, post = coo.col[off_diagonal].astype(np.int64), coo.row[off_diagonal].astype(np.int64)
    np.savez(target, pre=pre, post=post, n=np.int64(nodes))
    return int(pre.size)


def _degree_report(pre_before, post_before, pre_after, post_after, n) -> dict:
    """Whether in/out degrees are equal per node, and no self-loop or repeated pair appears."""
    import numpy as np

    def degrees(pre, post):
        return np.bincount(pre, minlength=n), np.bincount(post, minlength=n)

    (out_a, in_a), (out_b, in_b) = degrees(pre_before, post_before), degrees(pre_after, post_after)
    keys = pre_after * n + post_after
    return {
        "degrees_identical": bool(np.array_equal(out_a, out_b) and np.array_equal(in_a, in_b)),
        "self_loops": int((pre_after == post_after).sum()),
        "repeated_connections": int(keys.size - np.unique(keys).size),
    }


def child(mode: str, fly: Path, sample: Path, swaps: int) -> None:
    """One measured step in this process; prints time and peak memory as JSON."""
    import networkx as nx
    import numpy as np

    from flynn.config import rewired_config, schema_defaults
    from flynn.connectome import rewired
    from flynn.io import read_connectome

    if mode == "build":
        connectome = read_connectome(fly)
        started = time.perf_counter()  # the work only, not the imports or the file reading
        wiring = rewired.build(connectome, rewired_config(schema_defaults()), log=lambda _: None)
        extra = {
            "connections": int(wiring.syn_count.nnz),
            "rewiring": wiring.stats["rewiring"],
            "reciprocity": wiring.stats["reciprocity"],
            "graph_comparison": wiring.stats["graph_comparison"],
            "sensory_distances": wiring.stats["sensory_distances"],
        }
    else:
        arrays = np.load(sample)
        pre, post, n = arrays["pre"], arrays["post"], int(arrays["n"])
        if mode == "swap_flynn":
            # Proposals that give `swaps` accepted swaps: rerun with more until they do.
            rng = np.random.default_rng(0)
            started = time.perf_counter()
            new_post, report = rewired.swap_connections(pre, post, n, swaps, rng, lambda _: None)
            accepted = report.swaps
            while accepted < swaps:
                new_post, more = rewired.swap_connections(
                    pre, new_post, n, swaps - accepted, rng, lambda _: None
                )
                accepted += more.swaps
            after = (pre, new_post)
        else:
            digraph = nx.DiGraph()
            digraph.add_nodes_from(range(n))
            digraph.add_edges_from(zip(pre.tolist(), post.tolist(), strict=True))
            started = time.perf_counter()
            nx.directed_edge_swap(digraph, nswap=swaps, max_tries=100 * swaps, seed=0)
            edges = np.array(list(digraph.edges()), dtype=np.int64)
            after = (edges[:, 0], edges[:, 1])
            accepted = swaps
        extra = {"connections": int(pre.size), "swaps": accepted}
        extra.update(_degree_report(pre, post, *after, n))
    seconds = time.perf_counter() - started
    print(json.dumps({"mode": mode, "seconds": seconds, "peak_gb": peak_rss_gb(), **extra}))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--neurons", type=int, default=139_255)
    parser.add_argument("--sample-nodes", type=int, default=20_000)
    parser.add_argument(
        "--sample-swaps-per-edge",
        type=float,
        default=1.0,
        help="accepted swaps per connection in the networkx comparison (networkx is slow)",
    )
    parser.add_argument("--fly", type=Path, help="an existing prepared fly folder")
    parser.add_argument("--json", type=Path)
    parser.add_argument("--child", help=argparse.SUPPRESS)
    parser.add_argument("--sample", type=Path, help=argparse.SUPPRESS)
    parser.add_argument("--swaps", type=int, default=0, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(args.child, args.fly, args.sample, args.swaps)
        return
    with tempfile.TemporaryDirectory(prefix="flynn-bench-") as scratch:
        fly = args.fly or full_size_fly(Path(scratch), args.neurons)
        build = in_fresh_process(__file__, "build", "--fly", str(fly))
        sample_file = Path(scratch) / "sample.npz"
        connections = _write_sample(fly, args.sample_nodes, sample_file)
        swaps = round(args.sample_swaps_per_edge * connections)
        sample = ("--sample", str(sample_file), "--swaps", str(swaps))
        ours = in_fresh_process(__file__, "swap_flynn", *sample)
        networkx = in_fresh_process(__file__, "swap_networkx", *sample)
    speedup = (ours["swaps"] / ours["seconds"]) / (networkx["swaps"] / networkx["seconds"])
    result = {
        "neurons": args.neurons,
        "build": build,
        "swap_chain": {"nodes": args.sample_nodes, "flynn": ours, "networkx": networkx},
        "swaps_per_second_ratio_vs_networkx": speedup,
        "memory_ratio_vs_networkx": ours["peak_gb"] / networkx["peak_gb"],
    }
    rewiring = build["rewiring"]
    print(
        f"full-size make_rewired: {build['seconds']:.1f} s, {build['peak_gb']:.2f} GB peak, "
        f"{build['connections']:,} connections, {rewiring['swaps']:,} of "
        f"{rewiring['proposals']:,} proposed swaps accepted in {rewiring['rounds']} rounds, "
        f"{100 * rewiring['surviving_connection_share']:.2f} % of the fly's connections kept, "
        f"reciprocity {build['reciprocity']['fly']} -> {build['reciprocity']['rewired']}"
    )
    for name, row in build["sensory_distances"].items():
        print(f"  {name:28} fly {row['fly']:6.3f}  rewired {row['rewired']:6.3f}")
    for label, row in (("flynn", ours), ("networkx", networkx)):
        print(
            f"{label:9} {args.sample_nodes} nodes, {row['connections']:,} connections: "
            f"{row['swaps']:,} swaps in {row['seconds']:.2f} s, {row['peak_gb']:.2f} GB; degrees "
            f"identical {row['degrees_identical']}, self-loops {row['self_loops']}, repeated "
            f"{row['repeated_connections']}"
        )
    print(f"swaps per second: {speedup:.1f}x networkx")
    report_targets(result, build, TARGET_SECONDS, TARGET_GB, args.json)


if __name__ == "__main__":
    main()
