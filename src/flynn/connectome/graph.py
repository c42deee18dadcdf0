"""Graph measurements on wiring matrices: batched BFS, clustering, path length, small-world sigma.

All distances are on the undirected version of a wiring (an edge either way counts), as in the
authors' path-length matching. BFS runs many sources at once: the frontier is a dense (n, B)
matrix and each level is one sparse-times-dense product, so the cost is O(levels * nnz * B)
with no Python loop over nodes or edges.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import scipy.sparse as sp

UNREACHABLE = -1


def undirected(matrix: sp.spmatrix) -> sp.csr_matrix:
    """Symmetric 0/1 float32 adjacency (n, n) of a directed wiring, without self-loops."""
    pattern = sp.csr_matrix(matrix, copy=True)
    pattern.data = np.ones_like(pattern.data, dtype=np.float32)
    sym = (pattern + pattern.T).tocsr()
    sym.setdiag(0)
    sym.eliminate_zeros()
    sym.data = np.ones_like(sym.data, dtype=np.float32)
    sym.sort_indices()
    return sym


def bfs_distances(
    adjacency: sp.csr_matrix, sources: Sequence[np.ndarray], batch_size: int = 64
) -> np.ndarray:
    """Hop distance of every node to each source set: (n, len(sources)) int16.

    Source set b is treated as one multi-source start (distance 0 on all its nodes);
    unreachable nodes get UNREACHABLE (-1).
    """
    n = adjacency.shape[0]
    out = np.full((n, len(sources)), UNREACHABLE, dtype=np.int16)
    for start in range(0, len(sources), batch_size):
        batch = sources[start : start + batch_size]
        frontier = np.zeros((n, len(batch)), dtype=np.float32)
        for column, nodes in enumerate(batch):
            frontier[np.asarray(nodes, dtype=np.int64), column] = 1.0
        distance = np.where(frontier > 0, 0, UNREACHABLE).astype(np.int16)
        level = 0
        while frontier.any():
            level += 1
            reached = (adjacency @ frontier) > 0
            new = reached & (distance == UNREACHABLE)
            distance[new] = level
            frontier = new.astype(np.float32)
        out[:, start : start + len(batch)] = distance
    return out


def mean_distance(distances: np.ndarray, nodes: np.ndarray) -> float:
    """Mean of a BFS distance column over ``nodes``, ignoring unreachable ones (nan if none)."""
    values = distances[np.asarray(nodes, dtype=np.int64)]
    values = values[values != UNREACHABLE]
    return float(values.mean()) if values.size else float("nan")


def mean_shortest_path(adjacency: sp.csr_matrix, n_sources: int, rng: np.random.Generator) -> float:
    """Mean shortest-path length from ``n_sources`` random nodes to every reachable node."""
    n = adjacency.shape[0]
    sources = rng.choice(n, size=min(n_sources, n), replace=False)
    distances = bfs_distances(adjacency, [np.array([s]) for s in sources])
    reachable = distances > 0
    return float(distances[reachable].mean()) if reachable.any() else float("nan")


def average_clustering(adjacency: sp.csr_matrix, n_nodes: int, rng: np.random.Generator) -> float:
    """Mean local clustering coefficient over ``n_nodes`` random nodes (degree < 2 count as 0)."""
    n = adjacency.shape[0]
    nodes = rng.choice(n, size=min(n_nodes, n), replace=False)
    indptr, indices = adjacency.indptr, adjacency.indices
    total = 0.0
    for node in nodes:
        neighbours = indices[indptr[node] : indptr[node + 1]]
        degree = neighbours.size
        if degree < 2:
            continue
        rows = adjacency[neighbours]
        links = np.isin(rows.indices, neighbours, assume_unique=False).sum() / 2
        total += 2.0 * links / (degree * (degree - 1))
    return total / len(nodes)


def graph_summary(
    matrix: sp.spmatrix,
    rng: np.random.Generator,
    *,
    clustering_nodes: int,
    path_sources: int,
) -> dict[str, float]:
    """Undirected graph figures: edges, mean degree, clustering, path length, small-world sigma.

    sigma = (C / C_random) / (L / L_random) against an Erdos-Renyi graph of the same size and
    mean degree k: C_random = k / (n - 1), L_random = ln(n) / ln(k).
    """
    adjacency = undirected(matrix)
    n = adjacency.shape[0]
    edges = adjacency.nnz // 2
    degree = 2.0 * edges / n
    clustering = average_clustering(adjacency, clustering_nodes, rng)
    path = mean_shortest_path(adjacency, path_sources, rng)
    c_random = degree / (n - 1)
    l_random = float(np.log(n) / np.log(degree)) if degree > 1 else float("nan")
    sigma = (clustering / c_random) / (path / l_random) if clustering > 0 else float("nan")
    return {
        "neurons": int(n),
        "undirected_edges": int(edges),
        "mean_degree": _finite(degree, 4),
        "clustering": _finite(clustering, 5),
        "clustering_random": _finite(c_random, 7),
        "mean_shortest_path": _finite(path, 4),
        "mean_shortest_path_random": _finite(l_random, 4),
        "small_world_sigma": _finite(sigma, 3),
        "clustering_sampled_nodes": int(min(clustering_nodes, n)),
        "path_sampled_sources": int(min(path_sources, n)),
    }


def _finite(value: float, digits: int) -> float | None:
    """Rounded value, or None (JSON null) where a tiny or disconnected graph leaves it undefined."""
    return round(float(value), digits) if np.isfinite(value) else None
