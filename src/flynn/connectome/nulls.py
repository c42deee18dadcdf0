"""Null wirings: one draw of a null family, built from the fly's prepared wiring.

FLYNN against a single control says little about the wiring: one draw may be lucky or unlucky.
So each null family is drawn several times (connectome.nulls) and FLYNN is set against the
spread of its draws (flynn.analysis.nulls). Each family keeps some of the fly and destroys the
rest:

- ``rewired``: the fly's graph after degree-preserving double-edge swaps (every neuron's in-
  and out-degree and out-strength kept; which neuron a connection reaches shuffled);
- ``weight_shuffle``: the fly's graph itself, every connection where it is, with the synapse
  counts permuted among the connections (topology kept, strengths shuffled; the multiset of
  counts is the fly's);
- ``smallworld``: SmallWorldNet's Watts-Strogatz wiring with the fly's size and sparsity.

A draw's builder is the family's own (flynn.connectome.rewired, .smallworld, or
:func:`weight_shuffle` here) run with the draw's graph seed (flynn.config.NullDraw), so that
every draw is independent of the others and of the single control models, and adding a draw
changes none of the earlier ones.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
import scipy.sparse as sp

from flynn import seeding
from flynn.config import NullDraw, RewiredConfig, SmallWorldConfig, typed
from flynn.connectome import rewired, smallworld
from flynn.connectome.wiring import (
    PreparedConnectome,
    compared_graph_stats,
    spectral_radius,
    wiring_stats,
)
from flynn.io import Connectome

LOGGER = logging.getLogger("flynn.nulls")

# Where draws' graph figures sample from: streams 1 and 2 are the single controls'.
_GRAPH_STREAM = 3


def null_draw_of(job_config: Mapping[str, Any]) -> NullDraw:
    """The draw a make_null_wiring job builds, from its configuration's ``null_draw``."""
    entry = job_config["null_draw"]
    return NullDraw(entry["family"], int(entry["draw"]), int(entry["seed"]), ())


def weight_shuffle(
    fly: Connectome, seed: int, target_radius: float, graph_metrics: Mapping[str, int]
) -> PreparedConnectome:
    """The fly's graph with its synapse counts permuted among its connections.

    Every connection (autapses included) stays where it is and the counts are the fly's,
    reassigned by one uniform permutation of the draw's stream; neurons, ports and leak
    classes are the fly's tables. The result is scaled to ``target_radius``, like every wiring.
    """
    rng = seeding.rng(seed, "weight_shuffle")
    fly_syn = sp.csr_matrix(fly.syn_count, copy=True)
    fly_syn.sort_indices()
    syn = fly_syn.copy()
    syn.data = fly_syn.data[rng.permutation(syn.nnz)]
    moved = float(np.mean(syn.data != fly_syn.data))
    rho = spectral_radius(syn)
    stats: dict[str, Any] = {
        "source": "weight_shuffle",
        **wiring_stats(syn, fly.neurons, fly.ports, rho, target_radius),
        "weight_shuffle": {
            "move": "one permutation of the synapse counts among the fly's connections",
            "connections_with_another_count": round(moved, 6),
            "topology_identical": bool(
                np.array_equal(fly_syn.indptr, syn.indptr)
                and np.array_equal(fly_syn.indices, syn.indices)
            ),
            "count_multiset_identical": bool(
                np.array_equal(np.sort(fly.syn_count.data), np.sort(syn.data))
            ),
        },
        **compared_graph_stats(
            fly,
            syn,
            "weight_shuffle",
            rewired.GRAPH_COMPARISON_KEYS,
            seed=seed,
            stream=_GRAPH_STREAM,
            clustering_nodes=int(graph_metrics["clustering_nodes"]),
            path_sources=int(graph_metrics["path_sources"]),
        ),
    }
    return PreparedConnectome(
        fly.neurons.copy(), syn, target_radius / rho, rho, fly.ports.copy(), stats
    )


def build(
    fly: Connectome,
    draw: NullDraw,
    job_config: Mapping[str, Any],
    log: Callable[[str], None] = LOGGER.info,
) -> PreparedConnectome:
    """Draw ``draw`` of its family, from ``fly``, in the prepared format (no file written).

    ``job_config``: the make_null_wiring job's configuration (its ``connectome`` holds the
    spectral-radius target, the graph-figure sampling and the family's own section)."""
    started = time.monotonic()
    section = job_config["connectome"]
    seed = draw.graph_seed()
    shared = {**section["graph_metrics"], "spectral_radius": section["spectral_radius"]}
    if draw.family == "rewired":
        cfg = typed(RewiredConfig, {**section["rewired"], **shared, "seed": seed}, "rewired")
        prepared = rewired.build(fly, cfg, log=log)
    elif draw.family == "smallworld":
        values = {**section["smallworld"], **shared, "seed": seed}
        prepared = smallworld.build(fly, typed(SmallWorldConfig, values, "smallworld"), log=log)
    elif draw.family == "weight_shuffle":
        prepared = weight_shuffle(fly, seed, section["spectral_radius"], section["graph_metrics"])
    else:  # the schema's enum names the families; a new one needs its builder here
        raise ValueError(f"no builder for the null family {draw.family!r}")
    prepared.stats["wiring"] = draw.wiring
    prepared.stats["null_draw"] = {
        "family": draw.family,
        "draw": draw.draw,
        "family_seed": draw.seed,
        "graph_seed": seed,
    }
    log(
        f"{draw.model}: {prepared.stats['connections']:,} connections of "
        f"{prepared.stats['neurons']:,} neurons ({time.monotonic() - started:.1f} s)"
    )
    return prepared
