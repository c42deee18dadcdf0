import networkx as nx
import numpy as np
import pytest
import scipy.sparse as sp

from flynn.connectome import graph, smallworld
from flynn.connectome.wiring import DISTANCE_NAMES, MODALITIES, write_prepared
from flynn.io import read_connectome

from ..conftest import smallworld_cfg


def ws_matrix(n, k, p, seed=0):
    u, v = smallworld.watts_strogatz(n, k, p, np.random.default_rng(seed))
    return u, v, sp.csr_matrix((np.ones(u.size, np.float32), (u, v)), shape=(n, n))


@pytest.fixture(scope="module")
def built(fly, tmp_path_factory):
    cfg = smallworld_cfg(seed=0, clustering_nodes=300, restarts=20)
    wiring = smallworld.build(fly, cfg, log=lambda _: None)
    out = tmp_path_factory.mktemp("smallworld")
    write_prepared(wiring, out, cfg.spectral_radius)
    return wiring, read_connectome(out)


def test_even_degree_follows_the_authors_rounding():
    assert smallworld.even_degree(5_342_445, 139_255) == 78  # round(76.7) = 77 -> 78
    assert smallworld.even_degree(100, 10) == 20
    assert smallworld.even_degree(95, 10) == 20  # 19 -> 20


def test_ring_lattice_at_p0_and_edge_counts():
    n, k = 500, 10
    u, v, matrix = ws_matrix(n, k, 0.0)
    assert u.size == n * k // 2
    degree = np.asarray(graph.undirected(matrix).sum(axis=1)).ravel()
    assert (degree == k).all()
    assert set(((v - u) % n).tolist()) == set(range(1, k // 2 + 1))


def test_rewired_graph_keeps_its_size_and_has_no_loops_or_repeats():
    n, k, p = 3000, 20, 0.1
    u, v, matrix = ws_matrix(n, k, p)
    assert u.size == n * k // 2 and not (u == v).any()
    keys = np.minimum(u, v) * n + np.maximum(u, v)
    assert np.unique(keys).size == keys.size
    ring = np.minimum((v - u) % n, (u - v) % n)
    long_range = (ring > k // 2).mean()
    assert 0.08 < long_range < 0.11  # ~p of the edges leave the lattice
    assert graph.undirected(matrix).nnz == n * k


def test_same_seed_same_graph():
    a = ws_matrix(800, 8, 0.2, seed=3)[2]
    b = ws_matrix(800, 8, 0.2, seed=3)[2]
    c = ws_matrix(800, 8, 0.2, seed=4)[2]
    assert (a != b).nnz == 0 and (a != c).nnz > 0


def test_invalid_k_is_refused():
    with pytest.raises(ValueError, match="even k"):
        smallworld.watts_strogatz(10, 3, 0.1, np.random.default_rng(0))


def test_clustering_matches_networkx_and_beats_erdos_renyi():
    n, k = 1000, 12
    u, v, matrix = ws_matrix(n, k, 0.1)
    nx_graph = nx.Graph()
    nx_graph.add_nodes_from(range(n))
    nx_graph.add_edges_from(zip(u.tolist(), v.tolist(), strict=True))
    ours = graph.average_clustering(graph.undirected(matrix), n, np.random.default_rng(0))
    assert ours == pytest.approx(nx.average_clustering(nx_graph), rel=1e-9)
    erdos = nx.gnm_random_graph(n, u.size, seed=1)
    assert ours > 10 * nx.average_clustering(erdos)


def test_bfs_distances_match_networkx():
    g = nx.gnm_random_graph(300, 700, seed=2)
    matrix = nx.to_scipy_sparse_array(g, format="csr", dtype=np.float32)
    sources = [np.array([0]), np.array([5, 17, 200])]
    distances = graph.bfs_distances(graph.undirected(sp.csr_matrix(matrix)), sources, batch_size=1)
    for column, nodes in enumerate(sources):
        lengths = nx.multi_source_dijkstra_path_length(g, set(nodes.tolist()))
        for node in range(300):
            assert distances[node, column] == lengths.get(node, graph.UNREACHABLE)


def test_resampled_counts_keep_the_fly_total_and_floor():
    rng = np.random.default_rng(0)
    fly_counts = 5 + np.floor(rng.pareto(1.7, 5000) * 3).astype(np.int64)
    for n_edges in (4000, 5000, 6500):
        counts = smallworld.resample_counts(fly_counts, n_edges, np.random.default_rng(1))
        assert counts.size == n_edges and counts.sum() == fly_counts.sum()
        assert counts.min() >= fly_counts.min()


def test_louvain_partition_is_modular_seeded_and_numbered_by_smallest_node():
    n, k = 3000, 20
    adjacency = graph.undirected(ws_matrix(n, k, 0.1)[2])
    labels = smallworld.louvain_labels(adjacency, 1.0, seed=7)
    assert labels.shape == (n,) and labels.min() == 0
    first = [int(np.flatnonzero(labels == c)[0]) for c in range(labels.max() + 1)]
    assert first == sorted(first)
    network = nx.from_scipy_sparse_array(adjacency)
    communities = [set(np.flatnonzero(labels == c).tolist()) for c in range(labels.max() + 1)]
    ours = smallworld.modularity(adjacency, labels)
    assert ours == pytest.approx(nx.community.modularity(network, communities), abs=1e-9)
    assert ours > 0.7
    shuffled = np.random.default_rng(0).permutation(labels)
    assert abs(smallworld.modularity(adjacency, shuffled)) < 0.02
    np.testing.assert_array_equal(smallworld.louvain_labels(adjacency, 1.0, seed=7), labels)
    coarse = smallworld.louvain_labels(adjacency, 0.2, seed=7)
    assert coarse.max() < labels.max()  # a lower resolution gives fewer communities


def test_community_sample_fills_from_the_nearest_rings():
    # Path 0-1-...-9, community {4, 5}; node 3 is excluded (say, a descending neuron).
    n = 10
    matrix = sp.csr_matrix((np.ones(n - 1), (np.arange(n - 1), np.arange(1, n))), shape=(n, n))
    members = np.array([4, 5])
    ring = graph.bfs_distances(graph.undirected(matrix), [members])[:, 0]
    excluded = np.zeros(n, dtype=bool)
    excluded[3] = True
    rng = np.random.default_rng(0)
    assert smallworld.community_sample(members, ring, 1, excluded, rng).tolist() in ([4], [5])
    assert smallworld.community_sample(members, ring, 3, excluded, rng).tolist() == [4, 5, 6]
    # Ring 1 holds only 6 (3 is excluded); ring 2 holds 2 and 7: both before ring 3.
    assert smallworld.community_sample(members, ring, 5, excluded, rng).tolist() == [2, 4, 5, 6, 7]
    excluded[4] = True
    assert smallworld.community_sample(members, ring, 2, excluded, rng).tolist() == [5, 6]


def test_format_is_identical_to_the_fly(fly, built):
    _, ws = built
    assert list(ws.neurons.columns) == list(fly.neurons.columns)
    assert ws.neurons.dtypes.to_dict() == fly.neurons.dtypes.to_dict()
    assert list(ws.ports.columns) == list(fly.ports.columns)
    assert ws.ports.dtypes.to_dict() == fly.ports.dtypes.to_dict()
    sizes = lambda c: c.ports.groupby("population", sort=False).size().to_dict()  # noqa: E731
    assert sizes(ws) == sizes(fly)
    assert list(ws.ports["population"].unique()) == list(fly.ports["population"].unique())
    assert ws.n_neurons == fly.n_neurons
    assert not ws.ports["idx"].duplicated().any()


def test_degree_synapses_and_spectral_radius(fly, built):
    wiring, ws = built
    k = smallworld.even_degree(fly.syn_count.nnz, fly.n_neurons)
    assert ws.syn_count.nnz == fly.n_neurons * k // 2
    assert ws.syn_count.sum() == fly.syn_count.sum()
    radius = np.abs(np.linalg.eigvals(ws.weight.toarray().astype(np.float64))).max()
    assert radius == pytest.approx(0.9, rel=1e-4)
    assert wiring.stats["graph"]["clustering"] > 5 * wiring.stats["graph"]["clustering_random"]


def test_eyes_keep_the_fly_labels_and_positions(fly, built):
    _, ws = built
    for population in ("L1_left", "L2_right", "L3_left"):
        ours = ws.ports[ws.ports["population"] == population]
        theirs = fly.ports[fly.ports["population"] == population]
        np.testing.assert_array_equal(ours[["x", "y"]].to_numpy(), theirs[["x", "y"]].to_numpy())


def test_cell_type_counts_are_the_flys(fly, built):
    _, ws = built
    assert (
        ws.neurons["cell_type"].value_counts().to_dict()
        == fly.neurons["cell_type"].value_counts().to_dict()
    )
    assert ws.stats["leak_classes"] == fly.stats["leak_classes"]
    descending = ws.population("descending")
    assert (ws.neurons.loc[descending, "super_class"] == "descending").all()


def test_matching_beats_random_populations(built):
    wiring, _ = built
    error = wiring.stats["matching_squared_error"]
    assert error["smallworld"] < 0.7 * error["random_baseline"]
    assert set(wiring.stats["matched_distances"]) == set(DISTANCE_NAMES)
    communities = wiring.stats["communities"]
    assert communities["method"] == "louvain" and communities["modularity"] > 0.5
    chosen = communities["chosen"]
    assert len({row["community"] for row in chosen.values()}) == len(MODALITIES)
    for row in chosen.values():
        assert row["from_community"] == min(row["community_nodes"], row["population"])
    for name, row in wiring.stats["matched_distances"].items():
        low, high = row["reachable"]
        assert low <= high, name
        assert row["within_10_percent"] == (abs(row["smallworld"] - row["fly"]) <= 0.1 * row["fly"])


def test_deterministic_for_a_seed(fly, built):
    wiring, _ = built
    again = smallworld.build(
        fly, smallworld_cfg(seed=0, clustering_nodes=300, restarts=20), log=lambda _: None
    )
    assert (again.syn_count != wiring.syn_count).nnz == 0
    assert again.ports.equals(wiring.ports) and again.neurons.equals(wiring.neurons)
    other = smallworld.build(
        fly, smallworld_cfg(seed=1, clustering_nodes=300, restarts=20), log=lambda _: None
    )
    assert (other.syn_count != wiring.syn_count).nnz > 0


def test_graph_summary_small_world_sigma():
    summary = graph.graph_summary(
        ws_matrix(1000, 12, 0.1)[2],
        np.random.default_rng(0),
        clustering_nodes=1000,
        path_sources=50,
    )
    assert summary["undirected_edges"] == 6000 and summary["mean_degree"] == 12.0
    assert summary["small_world_sigma"] > 3
    assert 2.5 < summary["mean_shortest_path"] < 5
    path = sp.csr_matrix((np.ones(2), ([0, 1], [1, 2])), shape=(3, 3))
    tiny = graph.graph_summary(
        path, np.random.default_rng(0), clustering_nodes=2000, path_sources=32
    )
    assert tiny["clustering"] == 0 and tiny["small_world_sigma"] is None
