"""SmallWorldNet wiring: a Watts-Strogatz graph matched to the fly connectome.

Shares everything with the fly wiring except the specific connections (paper, "Small-World
Model"): same N, mean degree matched (k = even round of 2E/N), rewiring p = 0.1, each
undirected edge given one random direction, synapse counts resampled from the fly's
distribution with the fly's total, then the same spectral-radius scaling.

Port populations: descending neurons drawn at random (the fly's count); the five sensory
modalities (left eye, right eye, JO, left and right head bristles) are sampled from
communities of the WS graph chosen so that the 15 mean shortest-path distances (each modality
to the descending set, and the 10 modality pairs) match the fly's in the least-squares sense.

Communities are Louvain communities of the undirected WS graph (networkx
``louvain_communities``, the seed from the config; the authors ran python-louvain's
``best_partition``, the same method). A community is a candidate for a modality when it has at
least the smallest modality's count of non-descending nodes (the authors' rule). A modality
takes a uniform sample of its count from the community; when the community is smaller than the
modality (the eyes, about 2,300 neurons each, outgrow most communities of a 139k-node graph),
it takes all of the community and the rest from the nearest nodes outside it (BFS rings, each
ring drawn in random order). stats.json reports each distance beside the fly's, its relative
error, and the range the candidates could reach, so a distance that no community choice can
match says so.
"""

from __future__ import annotations

import itertools
import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import networkx as nx
import numpy as np
import pandas as pd
import scipy.sparse as sp

from flynn import seeding
from flynn.config import SmallWorldConfig
from flynn.connectome import graph
from flynn.connectome.wiring import (
    DISTANCE_NAMES,
    MODALITIES,
    PAIRS,
    PreparedConnectome,
    compared_graph_stats,
    leak_classes,
    matched_distances,
    modality_nodes,
    spectral_radius,
    wiring_stats,
)
from flynn.io import Connectome

LOGGER = logging.getLogger("flynn.smallworld")

MOD_INDEX = {name: i for i, name in enumerate(MODALITIES)}
BRUTE_FORCE_MAX_ASSIGNMENTS = 200_000
# Distance table entry for a modality a community cannot supply: far above any hop distance,
# so that choice never wins.
UNSUPPLIED = 1e3
COMMUNITY_METHOD = "louvain"
# A matched distance within this relative error of the fly's counts as matched.
MATCH_TOLERANCE = 0.10
GRAPH_COMPARISON_KEYS = (
    "neurons",
    "undirected_edges",
    "mean_degree",
    "clustering",
    "mean_shortest_path",
    "small_world_sigma",
)


def even_degree(n_edges: int, n_nodes: int) -> int:
    """k = round(2E/N), bumped up to the next even number when odd (78 for FlyWire v783)."""
    k = max(2, round(2 * n_edges / n_nodes))
    return k + (k % 2)


def watts_strogatz(
    n: int, k: int, p: float, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """Undirected Watts-Strogatz edges (u, v), exactly n*k/2 of them, no self-loops or repeats.

    Ring lattice: each node joined to its k/2 successors; each such edge keeps u and, with
    probability p, gets a new endpoint drawn uniformly among nodes not already joined to u
    (as networkx does; rejected draws are redrawn). Vectorised over edges.
    """
    if k % 2 or not 2 <= k < n:
        raise ValueError(f"Watts-Strogatz needs an even k with 2 <= k < n, got k={k}, n={n}")
    u = np.repeat(np.arange(n, dtype=np.int64), k // 2)
    v = (u + np.tile(np.arange(1, k // 2 + 1, dtype=np.int64), n)) % n
    rewire = rng.random(u.size) < p

    def key(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return np.minimum(a, b) * n + np.maximum(a, b)

    kept = np.sort(key(u[~rewire], v[~rewire]))
    pending_u = u[rewire]
    new_u, new_v = [], []
    while pending_u.size:
        w = rng.integers(0, n, pending_u.size)
        candidate = key(pending_u, w)
        _, first = np.unique(candidate, return_index=True)
        unique_in_draw = np.zeros(candidate.size, dtype=bool)
        unique_in_draw[first] = True
        position = np.searchsorted(kept, candidate).clip(0, kept.size - 1)
        ok = (pending_u != w) & unique_in_draw & (kept[position] != candidate)
        new_u.append(pending_u[ok])
        new_v.append(w[ok])
        accepted = np.sort(candidate[ok])
        # A sorted insert: np.union1d re-sorts (hashes, in numpy 2.4) all n*k/2 keys each round.
        kept = np.insert(kept, np.searchsorted(kept, accepted), accepted)
        pending_u = pending_u[~ok]
    edges_u = np.concatenate([u[~rewire], *new_u])
    edges_v = np.concatenate([v[~rewire], *new_v])
    return edges_u, edges_v


def resample_counts(fly_counts: np.ndarray, n_edges: int, rng: np.random.Generator) -> np.ndarray:
    """``n_edges`` synapse counts drawn from the fly's, adjusted by +-1 to the fly's exact total.

    Adjustments go to random edges above the fly's minimum count, so no edge falls below it.
    """
    fly_counts = np.asarray(fly_counts, dtype=np.int64)
    counts = rng.choice(fly_counts, size=n_edges, replace=True)
    floor = int(fly_counts.min())
    residual = int(fly_counts.sum() - counts.sum())
    while residual:
        step = 1 if residual > 0 else -1
        eligible = np.arange(n_edges) if step > 0 else np.flatnonzero(counts > floor)
        if eligible.size == 0:
            raise ValueError("cannot match the fly's synapse total: every count at its minimum")
        chosen = rng.choice(eligible, size=min(abs(residual), eligible.size), replace=False)
        counts[chosen] += step
        residual -= step * chosen.size
    return counts


def objective(distances: dict[str, float], target: dict[str, float]) -> float:
    """Sum of squared differences over the 15 matched distances."""
    return float(sum((distances[name] - target[name]) ** 2 for name in DISTANCE_NAMES))


def louvain_labels(adjacency: sp.csr_matrix, resolution: float, seed: int) -> np.ndarray:
    """Louvain community per node of an undirected 0/1 graph: (n,) int64 labels.

    Communities are numbered by their smallest node, so the labels depend on the partition
    only, not on the order networkx returns it in.
    """
    n = adjacency.shape[0]
    upper = sp.triu(adjacency, k=1).tocoo()
    network = nx.Graph()
    network.add_nodes_from(range(n))
    network.add_edges_from(zip(upper.row.tolist(), upper.col.tolist(), strict=True))
    communities = nx.community.louvain_communities(network, resolution=resolution, seed=seed)
    labels = np.empty(n, dtype=np.int64)
    for label, members in enumerate(sorted(communities, key=min)):
        labels[np.fromiter(members, dtype=np.int64)] = label
    return labels


def community_sample(
    members: np.ndarray,
    ring: np.ndarray,
    count: int,
    excluded: np.ndarray,
    rng: np.random.Generator,
) -> np.ndarray:
    """``count`` nodes for a modality seeded in one community, sorted.

    members: the community's nodes; ring: (n,) hop distance of every node to the community;
    excluded: (n,) bool, nodes no modality may take (descending, already taken). A uniform
    sample when the community has ``count`` free members, else all of them plus the nearest
    free nodes outside it, ring by ring, each ring in random order.
    """
    free = members[~excluded[members]]
    if free.size >= count:
        return np.sort(rng.choice(free, size=count, replace=False))
    outside = np.flatnonzero((ring > 0) & ~excluded)
    order = np.lexsort((rng.random(outside.size), ring[outside]))
    return np.sort(np.concatenate([free, outside[order[: count - free.size]]]))


def modularity(adjacency: sp.csr_matrix, labels: np.ndarray) -> float:
    """Newman modularity of a partition of an undirected 0/1 graph."""
    coo = adjacency.tocoo()
    two_m = float(coo.data.size)
    inside = np.bincount(
        labels[coo.row][labels[coo.row] == labels[coo.col]], minlength=labels.max() + 1
    )
    degree = np.asarray(adjacency.sum(axis=1)).ravel()
    total = np.bincount(labels, weights=degree, minlength=labels.max() + 1)
    return float((inside / two_m - (total / two_m) ** 2).sum())


def _search(
    to_dn: np.ndarray,
    pair: np.ndarray,
    target_dn: np.ndarray,
    target_pair: np.ndarray,
    restarts: int,
    rng: np.random.Generator,
) -> tuple[np.ndarray, float]:
    """Distinct community per modality minimising the 15-term squared error.

    to_dn: (M, C) modality-sample -> DN distance; pair: (P, C, C) distance of pair p between
    the samples of its two modalities in communities (ca, cb). Brute force when small, else
    random-restart coordinate descent with pairwise swaps.
    """
    n_mod, n_com = to_dn.shape
    pair_index = [(MOD_INDEX[a], MOD_INDEX[b]) for a, b in PAIRS]

    def cost(assign: np.ndarray) -> np.ndarray:
        # assign: (A, M) community per modality -> (A,) costs
        total = ((to_dn[np.arange(n_mod), assign] - target_dn) ** 2).sum(axis=1)
        for p, (a, b) in enumerate(pair_index):
            total += (pair[p, assign[:, a], assign[:, b]] - target_pair[p]) ** 2
        return total

    n_assignments = math.perm(n_com, n_mod)
    if n_assignments <= BRUTE_FORCE_MAX_ASSIGNMENTS:
        every = np.array(list(itertools.permutations(range(n_com), n_mod)), dtype=np.int64)
        costs = cost(every)
        best = int(np.argmin(costs))
        return every[best], float(costs[best])

    best_assign, best_cost = None, np.inf
    for _ in range(restarts):
        assign = rng.choice(n_com, size=n_mod, replace=False)
        current = float(cost(assign[None])[0])
        improved = True
        while improved:
            improved = False
            for m in range(n_mod):
                options = np.setdiff1d(np.arange(n_com), np.delete(assign, m))
                trial = np.repeat(assign[None], options.size, axis=0)
                trial[:, m] = options
                costs = cost(trial)
                k = int(np.argmin(costs))
                if costs[k] < current - 1e-12:
                    assign, current, improved = trial[k], float(costs[k]), True
            for a, b in itertools.combinations(range(n_mod), 2):
                swapped = assign.copy()
                swapped[[a, b]] = swapped[[b, a]]
                value = float(cost(swapped[None])[0])
                if value < current - 1e-12:
                    assign, current, improved = swapped, value, True
        if current < best_cost:
            best_assign, best_cost = assign.copy(), current
    return best_assign, best_cost


def deal_cell_types(
    fly_types: np.ndarray, fly_to_dn: np.ndarray, ws_to_dn: np.ndarray, rng: np.random.Generator
) -> np.ndarray:
    """WS cell types: the fly's type counts dealt out by rank of distance to the descending set.

    Fly types are ordered by their members' mean distance to the DNs; WS nodes by their own
    distance (random tie-break). The closest WS nodes get the closest type, and so on.
    """
    frame = pd.DataFrame({"type": fly_types, "distance": np.where(fly_to_dn < 0, 1e6, fly_to_dn)})
    summary = frame.groupby("type", sort=True)["distance"].agg(["mean", "size"])
    summary = summary.sort_values(["mean"], kind="stable")
    ws_distance = np.where(ws_to_dn < 0, 1e6, ws_to_dn)
    order = np.lexsort((rng.random(ws_to_dn.size), ws_distance))
    dealt = np.repeat(summary.index.to_numpy(dtype=object), summary["size"].to_numpy())
    types = np.empty(ws_to_dn.size, dtype=object)
    types[order] = dealt
    return types


def ws_synapses(
    fly_counts: np.ndarray, n: int, k: int, rewire_p: float, rng: np.random.Generator
) -> tuple[sp.csr_matrix, int]:
    """The directed WS synapse matrix (n, n), rows = post, and its number of undirected edges.

    Each undirected edge gets one random direction and a count resampled from ``fly_counts``.
    """
    u, v = watts_strogatz(n, k, rewire_p, rng)
    flip = rng.random(u.size) < 0.5
    pre, post = np.where(flip, v, u), np.where(flip, u, v)
    counts = resample_counts(fly_counts, u.size, rng)
    syn = sp.csr_matrix((counts, (post, pre)), shape=(n, n))
    syn.sort_indices()
    return syn, int(u.size)


@dataclass(frozen=True)
class _Communities:
    """Louvain communities of the WS graph and the candidates a modality may be seeded in."""

    labels: np.ndarray  # (n,) community per node
    members: list[np.ndarray]  # nodes of each community
    free_size: np.ndarray  # (C,) non-descending nodes per community
    candidates: np.ndarray  # communities with room for the smallest modality
    ring_of: dict[int, np.ndarray]  # candidate -> (n,) hop distance of every node to it

    @property
    def count(self) -> int:
        """Number of communities, C."""
        return len(self.members)


@dataclass(frozen=True)
class _Placement:
    """Where the descending set and the five modalities sit on the WS graph, and why."""

    ws_dn: np.ndarray  # sorted descending nodes
    is_dn: np.ndarray  # (n,) bool
    ws_to_dn: np.ndarray  # (n,) hop distance to the descending set
    communities: _Communities
    to_dn: np.ndarray  # (M, C) candidate sample -> DN distance, UNSUPPLIED elsewhere
    pair: np.ndarray  # (P, C, C) distance between two candidate samples, UNSUPPLIED elsewhere
    assign: np.ndarray  # (M,) community chosen per modality
    squared_error: float
    chosen: dict[str, np.ndarray]  # modality -> its sorted nodes


def _louvain_candidates(
    ws_adj: sp.csr_matrix, is_dn: np.ndarray, min_size: int, cfg: SmallWorldConfig
) -> _Communities:
    """Communities with at least ``min_size`` non-descending nodes, and their BFS rings."""
    labels = louvain_labels(
        ws_adj, cfg.louvain_resolution, seeding.derived_seed(cfg.seed, "louvain")
    )
    n_com = int(labels.max()) + 1
    members = [np.flatnonzero(labels == c) for c in range(n_com)]
    free_size = np.array([int((~is_dn[m]).sum()) for m in members])
    candidates = np.flatnonzero(free_size >= min_size)
    if candidates.size < len(MODALITIES):
        raise ValueError(
            f"smallworld: Louvain (resolution {cfg.louvain_resolution}) gave {candidates.size} "
            f"communities of at least {min_size} nodes; {len(MODALITIES)} needed"
        )
    rings = graph.bfs_distances(ws_adj, [members[c] for c in candidates])
    ring_of = {int(c): rings[:, i] for i, c in enumerate(candidates)}
    return _Communities(labels, members, free_size, candidates, ring_of)


def _candidate_samples(
    communities: _Communities,
    sizes: dict[str, int],
    is_dn: np.ndarray,
    rng: np.random.Generator,
) -> dict[tuple[int, int], np.ndarray]:
    """One sample per (modality, candidate): the population that community would supply."""
    samples: dict[tuple[int, int], np.ndarray] = {}
    for m, modality in enumerate(MODALITIES):
        for c in map(int, communities.candidates):
            samples[m, c] = community_sample(
                communities.members[c], communities.ring_of[c], sizes[modality], is_dn, rng
            )
    return samples


def _distance_tables(
    ws_adj: sp.csr_matrix,
    ws_dn: np.ndarray,
    samples: dict[tuple[int, int], np.ndarray],
    n_com: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(n,) distance to the DNs, (M, C) sample -> DN and (P, C, C) sample pair distances.

    Entries of modality-community combinations without a sample are ``UNSUPPLIED``.
    """
    keys = list(samples)
    distances = graph.bfs_distances(ws_adj, [ws_dn, *(samples[key] for key in keys)])
    column = {key: i + 1 for i, key in enumerate(keys)}
    to_dn = np.full((len(MODALITIES), n_com), UNSUPPLIED)
    for (m, c), nodes in samples.items():
        to_dn[m, c] = graph.mean_distance(distances[:, 0], nodes)
    pair = np.full((len(PAIRS), n_com, n_com), UNSUPPLIED)
    for p, (a, b) in enumerate(PAIRS):
        ma, mb = MOD_INDEX[a], MOD_INDEX[b]
        for ca in range(n_com):
            if (ma, ca) not in samples:
                continue
            source = distances[:, column[ma, ca]]
            for cb in range(n_com):
                if (mb, cb) in samples and ca != cb:
                    pair[p, ca, cb] = graph.mean_distance(source, samples[mb, cb])
    return distances[:, 0], to_dn, pair


def _final_populations(
    communities: _Communities,
    assign: np.ndarray,
    sizes: dict[str, int],
    is_dn: np.ndarray,
    rng: np.random.Generator,
) -> dict[str, np.ndarray]:
    """Each modality's nodes from its chosen community: disjoint, none in another chosen one."""
    members = communities.members
    used = is_dn.copy()
    reserved = np.zeros(is_dn.size, dtype=bool)
    for c in assign:
        reserved[members[int(c)]] = True
    chosen = {}
    for m, modality in enumerate(MODALITIES):
        c = int(assign[m])
        excluded = used | reserved
        excluded[members[c]] = used[members[c]]
        chosen[modality] = community_sample(
            members[c], communities.ring_of[c], sizes[modality], excluded, rng
        )
        used[chosen[modality]] = True
    return chosen


def _place_modalities(
    ws_adj: sp.csr_matrix,
    n_descending: int,
    sizes: dict[str, int],
    target: dict[str, float],
    cfg: SmallWorldConfig,
    rng: np.random.Generator,
    log: Callable[[str], None],
    started: float,
) -> _Placement:
    """Random descending set, then the communities whose samples best match ``target``."""
    n = ws_adj.shape[0]
    ws_dn = np.sort(rng.choice(n, size=n_descending, replace=False))
    is_dn = np.zeros(n, dtype=bool)
    is_dn[ws_dn] = True
    communities = _louvain_candidates(ws_adj, is_dn, min(sizes.values()), cfg)
    free_size = communities.free_size
    log(
        f"smallworld: {communities.count} Louvain communities of "
        f"{free_size.min()}-{free_size.max()} nodes, "
        f"{communities.candidates.size} candidates ({time.monotonic() - started:.1f} s)"
    )
    samples = _candidate_samples(communities, sizes, is_dn, rng)
    ws_to_dn, to_dn, pair = _distance_tables(ws_adj, ws_dn, samples, communities.count)
    target_dn = np.array([target[f"{m}->descending"] for m in MODALITIES])
    target_pair = np.array([target[f"{a}->{b}"] for a, b in PAIRS])
    assign, best = _search(to_dn, pair, target_dn, target_pair, cfg.restarts, rng)
    chosen = _final_populations(communities, assign, sizes, is_dn, rng)
    log(
        f"smallworld: chosen communities {assign.tolist()} with squared error {best:.4f} "
        f"({time.monotonic() - started:.1f} s)"
    )
    return _Placement(ws_dn, is_dn, ws_to_dn, communities, to_dn, pair, assign, best, chosen)


def _random_baseline(
    is_dn: np.ndarray, sizes: dict[str, int], rng: np.random.Generator
) -> dict[str, np.ndarray]:
    """The modalities' sizes drawn uniformly, disjoint, from all non-descending nodes."""
    pool = rng.permutation(np.flatnonzero(~is_dn))
    offsets = np.cumsum([0, *sizes.values()])
    return {m: np.sort(pool[offsets[i] : offsets[i + 1]]) for i, m in enumerate(MODALITIES)}


def _typed_tables(
    fly: Connectome,
    fly_adj: sp.csr_matrix,
    fly_dn: np.ndarray,
    placement: _Placement,
    rng: np.random.Generator,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """WS neuron and port tables, cell types dealt by distance to the DNs (see deal_cell_types)."""
    fly_to_dn = graph.bfs_distances(fly_adj, [fly_dn])[:, 0]
    cell_type = deal_cell_types(
        fly.neurons["cell_type"].to_numpy(dtype=object), fly_to_dn, placement.ws_to_dn, rng
    )
    leak, _ = leak_classes(cell_type)
    return _neurons_and_ports(
        fly, fly.n_neurons, cell_type, leak, placement.chosen, placement.ws_dn
    )


def _community_stats(
    placement: _Placement, ws_adj: sp.csr_matrix, resolution: float
) -> dict[str, Any]:
    """stats.json "communities": the partition, its candidates and each modality's choice."""
    communities, assign, chosen = placement.communities, placement.assign, placement.chosen
    free_size = communities.free_size
    return {
        "method": COMMUNITY_METHOD,
        "resolution": resolution,
        "count": communities.count,
        "candidates": int(communities.candidates.size),
        "size": {
            "min": int(free_size.min()),
            "median": float(np.median(free_size)),
            "max": int(free_size.max()),
        },
        "modularity": round(modularity(ws_adj, communities.labels), 4),
        "chosen": {
            modality: {
                "community": int(assign[m]),
                "community_nodes": int(free_size[int(assign[m])]),
                "from_community": int(
                    np.isin(chosen[modality], communities.members[int(assign[m])]).sum()
                ),
                "population": int(chosen[modality].size),
            }
            for m, modality in enumerate(MODALITIES)
        },
    }


def _matching_stats(
    ws_adj: sp.csr_matrix,
    target: dict[str, float],
    placement: _Placement,
    random_sets: dict[str, np.ndarray],
) -> dict[str, Any]:
    """stats.json's matched distances, squared errors and summary, beside a random choice."""
    chosen_distances = matched_distances(ws_adj, placement.chosen, placement.ws_dn)
    random_distances = matched_distances(ws_adj, random_sets, placement.ws_dn)
    report = _distance_report(
        target, chosen_distances, random_distances, placement.to_dn, placement.pair, UNSUPPLIED
    )
    return {
        "matched_distances": report,
        "matching_squared_error": {
            "smallworld": round(objective(chosen_distances, target), 5),
            "random_baseline": round(objective(random_distances, target), 5),
        },
        "matching_summary": {
            "within_10_percent": sorted(k for k, v in report.items() if v["within_10_percent"]),
            "matchable_within_10_percent": sorted(
                k for k, v in report.items() if v["matchable_within_10_percent"]
            ),
        },
    }


def build(
    fly: Connectome, cfg: SmallWorldConfig, log: Callable[[str], None] = LOGGER.info
) -> PreparedConnectome:
    """The small-world wiring for ``fly``, in the prepared format (no file is written here).

    Every draw comes from one generator, in a fixed order: the WS graph and its counts, the
    descending set, the candidate samples, the search, the final populations, the random
    baseline, then the cell types.
    """
    started = time.monotonic()
    rng = seeding.rng(cfg.seed, "smallworld")
    n = fly.n_neurons
    fly_pairs = int(fly.syn_count.nnz)
    k = even_degree(fly_pairs, n)
    syn, n_undirected = ws_synapses(fly.syn_count.data, n, k, cfg.rewire_p, rng)
    log(
        f"smallworld: WS graph n={n} k={k} p={cfg.rewire_p}: {syn.nnz} directed edges, "
        f"{int(syn.data.sum())} synapses ({time.monotonic() - started:.1f} s)"
    )
    fly_adj, ws_adj = graph.undirected(fly.syn_count), graph.undirected(syn)
    fly_dn = fly.population("descending")
    fly_sets = modality_nodes(fly.ports)
    target = matched_distances(fly_adj, fly_sets, fly_dn)
    log(f"smallworld: fly distances {', '.join(f'{k}={v:.3f}' for k, v in target.items())}")

    sizes = {m: nodes.size for m, nodes in fly_sets.items()}
    placement = _place_modalities(ws_adj, fly_dn.size, sizes, target, cfg, rng, log, started)
    random_sets = _random_baseline(placement.is_dn, sizes, rng)
    neurons, ports = _typed_tables(fly, fly_adj, fly_dn, placement, rng)

    rho = spectral_radius(syn)
    stats: dict[str, Any] = {
        "source": "smallworld",
        "wiring": "smallworld",
        "derived_from": {"source": fly.stats.get("source"), "neurons": n, "connections": fly_pairs},
        **wiring_stats(syn, neurons, ports, rho, cfg.spectral_radius),
        "watts_strogatz": {"k": k, "rewire_p": cfg.rewire_p, "undirected_edges": n_undirected},
        "communities": _community_stats(placement, ws_adj, cfg.louvain_resolution),
        **_matching_stats(ws_adj, target, placement, random_sets),
    }
    summary = stats["matching_summary"]
    log(
        f"smallworld: {len(summary['within_10_percent'])} of {len(DISTANCE_NAMES)} distances "
        f"within 10 % of the fly's; {len(summary['matchable_within_10_percent'])} could be on "
        "this graph"
    )
    stats.update(
        compared_graph_stats(
            fly,
            syn,
            "smallworld",
            GRAPH_COMPARISON_KEYS,
            seed=cfg.seed,
            stream=1,
            clustering_nodes=cfg.clustering_nodes,
            path_sources=cfg.path_sources,
        )
    )
    log(
        f"smallworld: done ({time.monotonic() - started:.1f} s); squared error "
        f"{stats['matching_squared_error']}"
    )
    return PreparedConnectome(neurons, syn, cfg.spectral_radius / rho, rho, ports, stats)


def _distance_report(
    target: dict[str, float],
    chosen: dict[str, float],
    random: dict[str, float],
    to_dn: np.ndarray,
    pair: np.ndarray,
    missing: float,
) -> dict[str, dict[str, Any]]:
    """Each matched distance: fly, small-world, random choice, and what the candidates reach.

    ``reachable`` is the [min, max] of that distance over every candidate community (to_dn:
    (M, C), pair: (P, C, C), ``missing`` where a community cannot supply the modality); where it
    misses the fly's value +-10 % no choice of communities on this graph matches that distance.
    """
    ranges = {}
    for m, modality in enumerate(MODALITIES):
        ranges[f"{modality}->descending"] = to_dn[m][to_dn[m] < missing]
    for p, (a, b) in enumerate(PAIRS):
        ranges[f"{a}->{b}"] = pair[p][pair[p] < missing]
    report = {}
    for name in DISTANCE_NAMES:
        fly, ours = target[name], chosen[name]
        low, high = float(np.nanmin(ranges[name])), float(np.nanmax(ranges[name]))
        error = abs(ours - fly) / fly if fly else float("inf")
        report[name] = {
            "fly": round(fly, 4),
            "smallworld": round(ours, 4),
            "random_baseline": round(random[name], 4),
            "relative_error": round(error, 4),
            "within_10_percent": bool(error <= MATCH_TOLERANCE),
            "reachable": [round(low, 4), round(high, 4)],
            "matchable_within_10_percent": bool(
                low <= (1 + MATCH_TOLERANCE) * fly and high >= (1 - MATCH_TOLERANCE) * fly
            ),
        }
    return report


def _neurons_and_ports(
    fly: Connectome,
    n: int,
    cell_type: np.ndarray,
    leak: np.ndarray,
    chosen: dict[str, np.ndarray],
    ws_dn: np.ndarray,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Neuron and port tables in the fly's format; port rows map one to one onto the fly's.

    The k-th WS node of a modality takes the k-th fly row of that modality (fly port order):
    the eye's L1/L2/L3 labels and column positions carry over, so the retina needs no special
    case. Labels of mapped neurons (super_class, sub_class, side) come from their fly twin.
    """
    fly_neurons = fly.neurons.set_index("idx")
    super_class = np.full(n, "", dtype=object)
    sub_class = np.full(n, "", dtype=object)
    side = np.full(n, "", dtype=object)
    rows = []
    for modality, populations in MODALITIES.items():
        fly_rows = fly.ports[fly.ports["population"].isin(populations)]
        nodes = chosen[modality]
        rows.append(fly_rows.assign(idx=nodes, root_id=nodes))
        twins = fly_neurons.loc[fly_rows["idx"].to_numpy()]
        super_class[nodes] = twins["super_class"].to_numpy()
        sub_class[nodes] = twins["sub_class"].to_numpy()
        side[nodes] = twins["side"].to_numpy()
    fly_dn_rows = fly.ports[fly.ports["population"] == "descending"]
    rows.append(fly_dn_rows.assign(idx=ws_dn, root_id=ws_dn))
    super_class[ws_dn] = "descending"
    ports = pd.concat(rows, ignore_index=True)
    order = {name: i for i, name in enumerate(fly.ports["population"].unique())}
    ports = ports.sort_values("population", key=lambda s: s.map(order), kind="stable").reset_index(
        drop=True
    )
    ports = ports.astype(fly.ports.dtypes.to_dict())
    index = np.arange(n, dtype=np.int64)
    neurons = pd.DataFrame(
        {
            "idx": index,
            "root_id": index,
            "cell_type": cell_type,
            "leak_class": leak,
            "super_class": super_class,
            "sub_class": sub_class,
            "side": side,
        }
    )
    return neurons, ports
