import numpy as np
import pandas as pd
import pytest
import scipy.sparse as sp

from flynn.connectome import graph, wiring
from flynn.io import read_connectome, read_weights


def test_spectral_radius_of_known_matrices():
    # A directed 3-cycle with weight 2 on each edge: eigenvalues 2 * cube roots of unity.
    cycle = sp.csr_matrix(2.0 * np.roll(np.eye(3), 1, axis=1))
    assert wiring.spectral_radius(cycle) == pytest.approx(2.0)
    # Large enough for ARPACK: a diagonal matrix's radius is its largest |entry|.
    diagonal = sp.diags(np.linspace(-3.0, 1.0, 200)).tocsr()
    assert wiring.spectral_radius(diagonal) == pytest.approx(3.0, rel=1e-6)
    assert wiring.spectral_radius(sp.csr_matrix((5, 5))) == 0.0


def test_leak_classes_number_sorted_types_and_untyped_is_zero():
    code, names = wiring.leak_classes(np.array(["T4a", "", "L1", "T4a", "Mi1", ""], dtype=object))
    assert names == [wiring.UNKNOWN_CLASS, "L1", "Mi1", "T4a"]
    assert code.tolist() == [3, 0, 1, 3, 2, 0]
    assert code.dtype == np.int64
    code, names = wiring.leak_classes(np.array(["", ""], dtype=object))
    assert code.tolist() == [0, 0] and names == [wiring.UNKNOWN_CLASS]


def _tiny_wiring() -> wiring.PreparedConnectome:
    # rows = post, cols = pre: 0 -> 1 (5 synapses), 1 -> 2 (7), 2 -> 2 (6, an autapse); 3 isolated.
    syn = sp.csr_matrix(
        (np.array([5, 7, 6], dtype=np.int64), (np.array([1, 2, 2]), np.array([0, 1, 2]))),
        shape=(4, 4),
    )
    syn.sort_indices()
    cell_type = np.array(["A", "", "B", "A"], dtype=object)
    leak, _ = wiring.leak_classes(cell_type)
    neurons = pd.DataFrame(
        {
            "idx": np.arange(4, dtype=np.int64),
            "root_id": np.arange(4, dtype=np.int64),
            "cell_type": cell_type,
            "leak_class": leak,
            "super_class": np.array(["optic", "central", "central", "descending"], dtype=object),
        }
    )
    ports = pd.DataFrame(
        {
            "population": ["jo", "descending"],
            "idx": np.array([0, 3], dtype=np.int64),
            "root_id": np.array([0, 3], dtype=np.int64),
            "x": np.full(2, np.nan),
            "y": np.full(2, np.nan),
        }
    )
    rho = wiring.spectral_radius(syn)
    stats = wiring.wiring_stats(syn, neurons, ports, rho, 0.9)
    return wiring.PreparedConnectome(neurons, syn, 0.9 / rho, rho, ports, stats)


def test_wiring_stats_of_a_tiny_wiring():
    stats = _tiny_wiring().stats
    assert stats["neurons"] == 4 and stats["connections"] == 3 and stats["synapses"] == 18
    assert stats["isolated_neurons"] == 1
    assert stats["self_loops"] == {"connections": 1, "synapses": 6}
    assert stats["spectral_radius"]["counts"] == pytest.approx(6.0)  # the autapse's weight
    assert stats["leak_classes"] == 3 and stats["untyped_neurons"] == 1
    assert stats["populations"] == {"jo": 1, "descending": 1}
    assert stats["super_class_counts"] == {"central": 2, "descending": 1, "optic": 1}


def test_write_prepared_round_trips_through_read_connectome(tmp_path):
    prepared = _tiny_wiring()
    wiring.write_prepared(prepared, tmp_path / "tiny", 0.9)
    back = read_connectome(tmp_path / "tiny")
    assert (back.syn_count != prepared.syn_count).nnz == 0
    np.testing.assert_allclose(
        back.weight.toarray(), prepared.syn_count.toarray() * prepared.scale, rtol=1e-6
    )
    pd.testing.assert_frame_equal(back.neurons, prepared.neurons)
    pd.testing.assert_frame_equal(back.ports, prepared.ports)
    assert back.stats == prepared.stats
    assert back.population("descending").tolist() == [3]
    _, _, meta = read_weights(tmp_path / "tiny" / "weights.npz")
    assert meta["spectral_radius_counts"] == pytest.approx(6.0)
    assert meta["spectral_radius_target"] == 0.9 and meta["scale"] == pytest.approx(0.15)


def test_matched_distances_on_a_path_graph():
    # 0-1-2-3-4-5-6-7-8-9: descending {9}, eyes {0} {2}, jo {4}, bristles {6} {7}
    n = 10
    matrix = sp.csr_matrix((np.ones(n - 1), (np.arange(n - 1), np.arange(1, n))), shape=(n, n))
    sets = {
        "eye_left": np.array([0]),
        "eye_right": np.array([2]),
        "jo": np.array([4]),
        "bristle_left": np.array([6]),
        "bristle_right": np.array([7]),
    }
    d = wiring.matched_distances(graph.undirected(matrix), sets, np.array([9]))
    assert d["eye_left->descending"] == 9 and d["jo->descending"] == 5
    assert d["eye_left->jo"] == 4 and d["bristle_left->bristle_right"] == 1
    assert len(d) == 15


def test_modality_nodes_gather_each_modalitys_port_populations():
    ports = pd.DataFrame(
        {
            "population": ["L1_left", "L3_left", "jo", "L2_right", "descending", "bristle_left"],
            "idx": [4, 7, 1, 9, 3, 5],
        }
    )
    nodes = wiring.modality_nodes(ports)
    assert list(nodes) == list(wiring.MODALITIES)
    assert {name: idx.tolist() for name, idx in nodes.items()} == {
        "eye_left": [4, 7],
        "eye_right": [9],
        "jo": [1],
        "bristle_left": [5],
        "bristle_right": [],
    }
    assert len(wiring.DISTANCE_NAMES) == 5 + 10  # to the descending set, and the pairs
