"""The rewired fly wiring: the fly's own graph with its pairings shuffled, degrees kept.

SmallWorldNet differs from the fly in its degree distribution, reciprocity and synapse counts
as well as in its pairings, so FLYNN against SmallWorldNet cannot say which of these matters.
This control keeps everything but the pairing: every neuron keeps its in- and out-degree, its
outgoing synapse counts, its labels, leak class and port role; only which neuron each
connection reaches changes. The move is the directed double-edge swap: a->b and c->d become
a->d and c->b (Maslov & Sneppen 2002). A connection's synapse count travels with its pre end, so
each neuron's outgoing counts stay exactly as they were (out-strength), its incoming ones are
reshuffled. Autapses (a->a) are a neuron's own recurrence, not a pairing, and stay where they
are; no swap creates one, nor a second connection between the same ordered pair.

Vectorised: each round pairs up the swappable connections at random (a matching drawn
independently of the graph) and proposes every pair's swap at once. A proposal is accepted when

1. it creates no autapse,
2. neither new connection exists already,
3. no other proposal of the round creates the same connection, and
4. no other proposal of the round creates one of the connections it removes.

Rules 3 and 4 make each round an involution for a given matching: applying the same matching
to the result undoes exactly the accepted swaps. So the chain is symmetric and its stationary
distribution is uniform over the graphs it reaches, as for the one-swap-at-a-time chain; rules
1 and 2 alone would not give that. Double swaps do not reach every digraph of a degree sequence
in every case (a directed triangle can only be reversed by a triple swap); on a sparse graph
of 139k neurons that set is negligible, and stats.json reports how far the result is from the
fly (surviving connections, reciprocity, clustering, distances) so it can be judged.

The number of swaps is counted in proposals: ``swaps_per_edge`` times the number of
connections, the last round proposing only what is left; stats.json reports how many were
accepted. Counting accepted swaps instead (networkx's ``nswap``) stops the chain after a number
of moves, i.e. samples the jump chain, whose stationary distribution weights every graph by how
likely a proposal is to leave it.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp

from flynn import seeding
from flynn.config import RewiredConfig
from flynn.connectome import graph
from flynn.connectome.wiring import (
    PreparedConnectome,
    compared_graph_stats,
    degrees,
    matched_distances,
    modality_nodes,
    spectral_radius,
    wiring_stats,
)
from flynn.io import Connectome

LOGGER = logging.getLogger("flynn.rewired")

GRAPH_COMPARISON_KEYS = (
    "undirected_edges",
    "mean_degree",
    "clustering",
    "mean_shortest_path",
    "small_world_sigma",
)


@dataclass(frozen=True)
class SwapReport:
    """What the swap chain did: accepted swaps, proposals and rounds."""

    swaps: int
    proposals: int
    rounds: int

    @property
    def acceptance(self) -> float:
        """Accepted share of the proposed swaps."""
        return self.swaps / self.proposals if self.proposals else 0.0


def _contains(sorted_keys: np.ndarray, keys: np.ndarray) -> np.ndarray:
    """(len(keys),) bool: which ``keys`` occur in the ascending ``sorted_keys``."""
    if sorted_keys.size == 0:
        return np.zeros(keys.size, dtype=bool)
    position = np.searchsorted(sorted_keys, keys).clip(0, sorted_keys.size - 1)
    return sorted_keys[position] == keys


def _rejections(
    a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray, existing: np.ndarray, n: int
) -> np.ndarray:
    """(4, P) bool: which of the P proposed swaps a->b, c->d => a->d, c->b each acceptance rule
    (module doc, rules 1-4 in rows 0-3) rejects. ``existing``: the sorted keys pre * n + post of
    every connection of the graph before the round."""
    pairs = a.size
    created = np.concatenate([a * n + d, c * n + b])  # (2P,): pair p's at p and p + P
    removed = np.concatenate([a * n + b, c * n + d])
    order = np.argsort(created, kind="stable")
    ordered = created[order]
    repeated = np.zeros(created.size, dtype=bool)
    same = ordered[1:] == ordered[:-1]
    repeated[order[1:][same]] = True
    repeated[order[:-1][same]] = True
    return np.stack(
        [
            (a == d) | (c == b),
            _contains(existing, created).reshape(2, pairs).any(axis=0),
            repeated.reshape(2, pairs).any(axis=0),
            # A pair's created connection equals one it removes only when a == c or b == d,
            # which rule 2 rejects already, so matching against every pair's proposals is enough.
            _contains(ordered, removed).reshape(2, pairs).any(axis=0),
        ]
    )


def _round(
    pre: np.ndarray,
    post: np.ndarray,
    pool: np.ndarray,
    n: int,
    pairs: int,
    rng: np.random.Generator,
) -> int:
    """One parallel round over ``pairs`` random disjoint pairs of ``pool`` connections.

    pre, post: (E,) int64 endpoints of every connection; ``post`` is updated in place.
    pool: indices of the swappable connections. Returns the number of accepted swaps.
    """
    chosen = pool[rng.choice(pool.size, size=2 * pairs, replace=False)]
    first, second = chosen[:pairs], chosen[pairs:]
    existing = np.sort(pre * n + post)
    rejected = _rejections(pre[first], post[first], pre[second], post[second], existing, n)
    accepted = ~rejected.any(axis=0)
    i, j = first[accepted], second[accepted]
    post[i], post[j] = post[j], post[i].copy()
    return int(accepted.sum())


def swap_connections(
    pre: np.ndarray,
    post: np.ndarray,
    n: int,
    proposals: int,
    rng: np.random.Generator,
    log: Callable[[str], None] = LOGGER.info,
) -> tuple[np.ndarray, SwapReport]:
    """``proposals`` proposed directed double-edge swaps of the simple digraph pre -> post.

    pre, post: (E,) node indices in [0, n) of each connection (no repeated ordered pair).
    Returns the new post endpoint of every connection, (E,) int64 (pre is unchanged, so each
    connection keeps its index, its pre neuron and whatever data rides on it), and the report.
    Autapses (pre == post) are never swapped. Raises ValueError when the graph has fewer than
    two swappable connections, or when not one of the proposals could be accepted.
    """
    pre = np.asarray(pre, dtype=np.int64)
    post = np.array(post, dtype=np.int64)
    pool = np.flatnonzero(pre != post)
    if proposals and pool.size < 2:
        raise ValueError(
            f"rewired: {pool.size} swappable connection(s); a swap needs two (not autapses)"
        )
    swaps = proposed = rounds = 0
    started = time.monotonic()
    while proposed < proposals:
        pairs = min(pool.size // 2, proposals - proposed)
        accepted = _round(pre, post, pool, n, pairs, rng)
        swaps += accepted
        proposed += pairs
        rounds += 1
        if rounds % 5 == 0 or proposed == proposals:
            elapsed = time.monotonic() - started
            eta = elapsed / proposed * (proposals - proposed)
            log(
                f"rewired: round {rounds}: {proposed:,}/{proposals:,} swaps proposed "
                f"({100 * proposed / proposals:.0f} %), {swaps:,} accepted, "
                f"{proposed / max(elapsed, 1e-9):,.0f} proposals/s, {elapsed:.1f} s, "
                f"ETA {eta:.0f} s"
            )
    if proposals and not swaps:
        raise ValueError(
            f"rewired: none of {proposals} proposed swaps accepted: every swap of this graph "
            "would create an autapse or a repeated connection"
        )
    return post, SwapReport(swaps, proposed, rounds)


def reciprocity(matrix: sp.spmatrix) -> float:
    """Share of the connections (autapses excluded) whose reverse connection exists too."""
    pattern = sp.csr_matrix(matrix, copy=True)
    pattern.setdiag(0)
    pattern.eliminate_zeros()
    pattern.data = np.ones_like(pattern.data)
    if pattern.nnz == 0:
        return 0.0
    return float(pattern.multiply(pattern.T).nnz / pattern.nnz)


def _edges(syn: sp.csr_matrix) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(pre, post, synapse count) of every connection of a rows = post matrix, each (E,)."""
    coo = syn.tocoo()
    return coo.col.astype(np.int64), coo.row.astype(np.int64), coo.data


def surviving_share(fly: sp.csr_matrix, rewired: sp.csr_matrix) -> float:
    """Share of the fly's non-autapse connections (ordered pairs) that the rewired graph has."""
    fly_pairs = sp.csr_matrix(fly, copy=True)
    fly_pairs.setdiag(0)
    fly_pairs.eliminate_zeros()
    if fly_pairs.nnz == 0:
        return 0.0
    both = fly_pairs.astype(bool).multiply(rewired.astype(bool))
    return float(both.nnz / fly_pairs.nnz)


def degree_check(fly: sp.csr_matrix, rewired: sp.csr_matrix) -> dict[str, bool]:
    """Whether in-degree, out-degree and out-strength (outgoing synapses) match per neuron."""
    fly_in, fly_out = degrees(fly)
    new_in, new_out = degrees(rewired)
    fly_strength = np.asarray(fly.sum(axis=0)).ravel()
    new_strength = np.asarray(rewired.sum(axis=0)).ravel()
    return {
        "in_degree_identical": bool(np.array_equal(fly_in, new_in)),
        "out_degree_identical": bool(np.array_equal(fly_out, new_out)),
        "out_strength_identical": bool(np.array_equal(fly_strength, new_strength)),
    }


def _distances(fly: Connectome, adjacency: sp.csr_matrix) -> dict[str, float]:
    """The 15 sensory distances of the fly's port populations on ``adjacency``."""
    return matched_distances(adjacency, modality_nodes(fly.ports), fly.population("descending"))


def build(
    fly: Connectome, cfg: RewiredConfig, log: Callable[[str], None] = LOGGER.info
) -> PreparedConnectome:
    """The rewired wiring of ``fly`` in the prepared format (no file is written here).

    Neurons, ports and leak classes are the fly's own tables; the synapse matrix is the fly's
    after ``cfg.swaps_per_edge`` x E proposed swaps, then scaled to the same spectral radius.
    Raises RuntimeError if a degree or out-strength differs afterwards (a bug, never expected).
    """
    started = time.monotonic()
    rng = seeding.rng(cfg.seed, "rewired")
    n = fly.n_neurons
    pre, post, counts = _edges(fly.syn_count)
    proposals = round(cfg.swaps_per_edge * pre.size)
    autapses = int((pre == post).sum())
    log(
        f"rewired: {pre.size:,} connections of {n:,} neurons, {autapses} autapses kept; "
        f"{proposals:,} swaps to propose"
    )
    new_post, report = swap_connections(pre, post, n, proposals, rng, log)
    syn = sp.csr_matrix((counts, (new_post, pre)), shape=(n, n))
    syn.sort_indices()
    check = degree_check(fly.syn_count, syn)
    if not all(check.values()):
        raise RuntimeError(f"rewired: the swaps changed the degrees: {check}")

    rho = spectral_radius(syn)
    fly_adjacency, adjacency = graph.undirected(fly.syn_count), graph.undirected(syn)
    fly_distances = _distances(fly, fly_adjacency)
    distances = _distances(fly, adjacency)
    survived = surviving_share(fly.syn_count, syn)
    stats: dict[str, Any] = {
        "source": "rewired",
        "wiring": "rewired",
        "derived_from": {
            "source": fly.stats.get("source"),
            "neurons": n,
            "connections": int(fly.syn_count.nnz),
        },
        **wiring_stats(syn, fly.neurons, fly.ports, rho, cfg.spectral_radius),
        "rewiring": {
            "move": "directed double-edge swap (a->b, c->d to a->d, c->b)",
            "swaps_per_edge": cfg.swaps_per_edge,
            "proposals": report.proposals,
            "swaps": report.swaps,
            "rounds": report.rounds,
            "acceptance": round(report.acceptance, 4),
            "autapses_kept": autapses,
            "surviving_connection_share": round(survived, 6),
            **check,
        },
        "reciprocity": {
            "fly": round(reciprocity(fly.syn_count), 6),
            "rewired": round(reciprocity(syn), 6),
        },
        **compared_graph_stats(
            fly,
            syn,
            "rewired",
            GRAPH_COMPARISON_KEYS,
            seed=cfg.seed,
            stream=2,  # SmallWorldNet's graph figures draw stream 1
            clustering_nodes=cfg.clustering_nodes,
            path_sources=cfg.path_sources,
        ),
        "sensory_distances": {
            name: {"fly": round(fly_distances[name], 4), "rewired": round(distances[name], 4)}
            for name in fly_distances
        },
    }
    log(
        f"rewired: done ({time.monotonic() - started:.1f} s): {report.swaps:,} swaps in "
        f"{report.rounds} rounds (acceptance {report.acceptance:.3f}), "
        f"{100 * survived:.2f} % of the fly's connections kept, reciprocity "
        f"{stats['reciprocity']['fly']} -> {stats['reciprocity']['rewired']}"
    )
    return PreparedConnectome(
        fly.neurons.copy(), syn, cfg.spectral_radius / rho, rho, fly.ports.copy(), stats
    )
