"""What the fly, SmallWorldNet and rewired wirings share: the prepared format and its figures.

A prepared wiring is N neurons, the (N, N) synapse-count matrix S (rows = post, cols = pre),
per-neuron labels and leak classes, and the port populations. Every wiring:

* scale the counts to a target spectral radius: W = (rho_target / rho(S)) * S, with
  rho(S) = max |lambda_i(S)| (ARPACK from a fixed start vector, so the same S gives the same
  scale);
* number leak classes from the cell types: the K sorted distinct non-empty types are classes
  1..K, untyped neurons class 0 ("unknown"), so a type's class depends only on the set of types;
* report the same stats.json figures (:func:`wiring_stats`) and write the same four files
  (:func:`write_prepared`), so every later stage reads any wiring without knowing which;
* is compared with the fly by the 15 mean hop distances between its sensory port
  populations and the descending neurons (:func:`matched_distances`): SmallWorldNet places
  its ports to match them, the rewired control reports how far its swaps moved them.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from flynn import seeding
from flynn.connectome import graph
from flynn.io import Connectome, write_connectome

UNKNOWN_CLASS = "unknown"

# The sensory modalities whose distances are compared, and the port populations of each.
MODALITIES = {
    "eye_left": ("L1_left", "L2_left", "L3_left"),
    "eye_right": ("L1_right", "L2_right", "L3_right"),
    "jo": ("jo",),
    "bristle_left": ("bristle_left",),
    "bristle_right": ("bristle_right",),
}
PAIRS = tuple(itertools.combinations(MODALITIES, 2))
DISTANCE_NAMES = tuple(f"{m}->descending" for m in MODALITIES) + tuple(
    f"{a}->{b}" for a, b in PAIRS
)

# Below this size a dense eigensolve is cheaper and exact; ARPACK also needs ncv < n.
DENSE_EIGEN_MAX = 64


@dataclass(frozen=True)
class PreparedConnectome:
    """Everything ``results/connectome/{wiring}/`` holds, in memory."""

    neurons: pd.DataFrame
    syn_count: sp.csr_matrix  # (n, n) int64, rows = post, cols = pre
    scale: float
    spectral_radius_raw: float
    ports: pd.DataFrame
    stats: dict[str, Any]


def spectral_radius(matrix: sp.spmatrix) -> float:
    """Largest |eigenvalue| of an (n, n) sparse matrix (ARPACK; deterministic start vector)."""
    n = matrix.shape[0]
    if matrix.nnz == 0:
        return 0.0
    operator = sp.csr_matrix(matrix, dtype=np.float64)
    if n < DENSE_EIGEN_MAX:
        return float(np.abs(np.linalg.eigvals(operator.toarray())).max())
    start = np.ones(n) / np.sqrt(n)
    try:
        values = spla.eigs(
            operator,
            k=1,
            which="LM",
            v0=start,
            tol=1e-9,
            maxiter=20 * n,
            ncv=min(n - 1, 40),
            return_eigenvectors=False,
        )
    except spla.ArpackNoConvergence as error:  # pragma: no cover - rare on these graphs
        values = error.eigenvalues
        if len(values) == 0:
            raise
    return float(np.abs(values).max())


def leak_classes(cell_type: np.ndarray) -> tuple[np.ndarray, list[str]]:
    """Class id per neuron, (n,) int64: sorted distinct non-empty types -> 1..K, untyped -> 0.

    Also returns the K + 1 class names, ``UNKNOWN_CLASS`` first.
    """
    cell_type = np.asarray(cell_type, dtype=object)
    typed = cell_type != ""
    names = sorted(set(cell_type[typed].tolist()))
    code = np.zeros(cell_type.size, dtype=np.int64)
    if names:
        code[typed] = np.searchsorted(np.asarray(names, dtype=object), cell_type[typed]) + 1
    return code, [UNKNOWN_CLASS, *names]


def _summary(values: np.ndarray) -> dict[str, float]:
    """Mean, median, std and max of a 1-d array (all 0 when it is empty)."""
    values = np.asarray(values)
    if values.size == 0:
        return {"mean": 0.0, "median": 0.0, "std": 0.0, "max": 0.0}
    return {
        "mean": round(float(values.mean()), 4),
        "median": float(np.median(values)),
        "std": round(float(values.std()), 4),
        "max": float(values.max()),
    }


def degrees(syn: sp.spmatrix) -> tuple[np.ndarray, np.ndarray]:
    """In- and out-degree of every neuron, (n,) each, of a rows = post synapse matrix."""
    csr = sp.csr_matrix(syn)
    return np.diff(csr.indptr), np.bincount(csr.indices, minlength=csr.shape[1])


def wiring_stats(
    syn: sp.csr_matrix,
    neurons: pd.DataFrame,
    ports: pd.DataFrame,
    spectral_radius_counts: float,
    spectral_radius_target: float,
) -> dict[str, Any]:
    """The figures every wiring's stats.json reports (fly and small-world alike).

    syn: (n, n) synapse counts, rows = post; neurons: n rows with leak_class and super_class;
    ports: one row per (population, neuron).
    """
    n = syn.shape[0]
    in_degree, out_degree = degrees(syn)
    return {
        "neurons": int(n),
        "connections": int(syn.nnz),
        "sparsity_percent": round(100.0 * (1.0 - syn.nnz / float(n) ** 2), 6),
        "synapses": int(syn.data.sum()),
        "isolated_neurons": int(((in_degree + out_degree) == 0).sum()),
        # A neuron's synapses onto itself (autapses) stay in the weights: h_i feeds h_i.
        "self_loops": {
            "connections": int(np.count_nonzero(syn.diagonal())),
            "synapses": int(syn.diagonal().sum()),
        },
        "degree": {
            "in": _summary(in_degree),
            "out": _summary(out_degree),
            "mean_total": round(float(2 * syn.nnz / n), 4),
        },
        "syn_count_per_connection": _summary(syn.data),
        "spectral_radius": {
            "counts": spectral_radius_counts,
            "target": spectral_radius_target,
            "scale": spectral_radius_target / spectral_radius_counts,
        },
        "leak_classes": int(neurons["leak_class"].max()) + 1,
        "untyped_neurons": int((neurons["leak_class"] == 0).sum()),
        "populations": {
            k: int(v) for k, v in ports.groupby("population", sort=False).size().items()
        },
        "super_class_counts": {
            k: int(v) for k, v in neurons["super_class"].value_counts().sort_index().items()
        },
    }


def write_prepared(prepared: PreparedConnectome, out_dir: str | Path, target: float) -> None:
    """Write a prepared wiring's four files (the format every later stage reads)."""
    write_connectome(
        out_dir,
        neurons=prepared.neurons,
        syn_count=prepared.syn_count,
        scale=prepared.scale,
        ports=prepared.ports,
        stats=prepared.stats,
        weight_meta={
            "spectral_radius_counts": prepared.spectral_radius_raw,
            "spectral_radius_target": target,
        },
    )


def compared_graph_stats(
    fly: Connectome,
    syn: sp.csr_matrix,
    name: str,
    keys: tuple[str, ...],
    *,
    seed: int,
    stream: int,
    clustering_nodes: int,
    path_sources: int,
) -> dict[str, Any]:
    """stats.json's "graph" of a control wiring ``name`` built from ``fly`` (synapse matrix
    ``syn``), and "graph_comparison": each of ``keys`` for the fly and the control. The fly's
    figures are its own stats.json's (recomputed from stream 0 if absent); the control's come
    from its own ``stream`` of the graph-metric samples."""
    fly_graph = fly.stats.get("graph") or graph.graph_summary(
        fly.syn_count,
        seeding.rng(seed, "graph_metrics", 0),
        clustering_nodes=clustering_nodes,
        path_sources=path_sources,
    )
    control = graph.graph_summary(
        syn,
        seeding.rng(seed, "graph_metrics", stream),
        clustering_nodes=clustering_nodes,
        path_sources=path_sources,
    )
    return {
        "graph": control,
        "graph_comparison": {key: {"fly": fly_graph[key], name: control[key]} for key in keys},
    }


def modality_nodes(ports: pd.DataFrame) -> dict[str, np.ndarray]:
    """Node indices (k,) int64 of each modality's port populations in a ports table (one row
    per population and neuron; an eye is its L1, L2 and L3 populations)."""
    nodes = {}
    for modality, populations in MODALITIES.items():
        rows = ports[ports["population"].isin(populations)]
        nodes[modality] = rows["idx"].to_numpy(dtype=np.int64)
    return nodes


def matched_distances(
    adjacency: sp.csr_matrix, populations: dict[str, np.ndarray], descending: np.ndarray
) -> dict[str, float]:
    """The 15 mean hop distances (:data:`DISTANCE_NAMES`) on the undirected (n, n)
    ``adjacency``: each modality to the descending set, and each modality pair; populations
    and descending hold node indices.

    Modality A -> B is the mean over B's nodes of their distance to the set A.
    """
    names = list(MODALITIES)
    distances = graph.bfs_distances(adjacency, [descending, *(populations[m] for m in names)])
    result = {
        f"{m}->descending": graph.mean_distance(distances[:, 0], populations[m]) for m in names
    }
    for a, b in PAIRS:
        result[f"{a}->{b}"] = graph.mean_distance(distances[:, 1 + names.index(a)], populations[b])
    return result
