"""Each null family keeps what it claims on every draw, and its draws differ from each other."""

import numpy as np
import pytest
import scipy.sparse as sp

from flynn import config as config_module
from flynn import jobs
from flynn.connectome import nulls, rewired, smallworld
from flynn.connectome.wiring import degrees, spectral_radius, write_prepared
from flynn.io import read_connectome

DRAWS = 2


def _config(draws=DRAWS):
    return config_module.resolve(
        {
            "connectome": {
                "nulls": [
                    {"family": family, "draws": draws, "seed": 4}
                    for family in ("rewired", "weight_shuffle", "smallworld")
                ],
                "smallworld": {"restarts": 20},
                "graph_metrics": {"clustering_nodes": 300},
            }
        }
    )


@pytest.fixture(scope="module")
def draws(fly, tmp_path_factory):
    """family -> [(job config, written wiring read back)] for draws 1 and 2."""
    config = _config()
    built = {}
    for draw in config_module.null_draws(config):
        job = jobs.null_wiring_job_config(config, draw.family, draw.draw)
        prepared = nulls.build(fly, nulls.null_draw_of(job), job, log=lambda _: None)
        out = tmp_path_factory.mktemp(draw.family) / draw.wiring
        write_prepared(prepared, out, job["connectome"]["spectral_radius"])
        built.setdefault(draw.family, []).append((job, read_connectome(out)))
    return built


def _pattern(matrix):
    csr = sp.csr_matrix(matrix, copy=True)
    csr.sort_indices()
    return csr.indptr, csr.indices, csr.data


def test_rewired_draws_keep_every_degree_and_differ(fly, draws):
    fly_in, fly_out = degrees(fly.syn_count)
    for _, wiring in draws["rewired"]:
        new_in, new_out = degrees(wiring.syn_count)
        assert np.array_equal(new_in, fly_in) and np.array_equal(new_out, fly_out)
        assert np.array_equal(wiring.syn_count.sum(axis=0), fly.syn_count.sum(axis=0))
        assert wiring.stats["rewiring"]["surviving_connection_share"] < 0.5
        assert wiring.ports.equals(fly.ports)
    first, second = (w.syn_count for _, w in draws["rewired"])
    assert (first != second).nnz > 0.5 * first.nnz


def test_weight_shuffle_keeps_the_topology_and_the_counts_and_moves_them(fly, draws):
    _, fly_indices, fly_counts = _pattern(fly.syn_count)
    shuffled = []
    for _, wiring in draws["weight_shuffle"]:
        indptr, indices, counts = _pattern(wiring.syn_count)
        assert np.array_equal(indptr, _pattern(fly.syn_count)[0])
        assert np.array_equal(indices, fly_indices)
        assert np.array_equal(np.sort(counts), np.sort(fly_counts))  # the multiset of counts
        assert not np.array_equal(counts, fly_counts)
        stats = wiring.stats["weight_shuffle"]
        assert stats["topology_identical"] and stats["count_multiset_identical"]
        assert 0.3 < stats["connections_with_another_count"] < 1.0
        # Scaled to the same spectral radius as every wiring.
        assert spectral_radius(wiring.weight) == pytest.approx(
            wiring.stats["spectral_radius"]["target"], rel=1e-6
        )
        shuffled.append(counts)
    assert not np.array_equal(*shuffled)


def test_smallworld_draws_are_watts_strogatz_with_the_fly_size_and_differ(fly, draws):
    k = smallworld.even_degree(fly.syn_count.nnz, fly.n_neurons)
    matrices = []
    for job, wiring in draws["smallworld"]:
        ws = wiring.stats["watts_strogatz"]
        assert ws["k"] == k and ws["rewire_p"] == job["connectome"]["smallworld"]["rewire_p"]
        assert ws["undirected_edges"] == fly.n_neurons * k // 2
        assert wiring.n_neurons == fly.n_neurons
        assert set(wiring.ports["population"]) == set(fly.ports["population"])
        matrices.append(wiring.syn_count)
    assert (matrices[0] != matrices[1]).nnz > 0


def test_each_draw_records_its_own_seed_apart_from_the_single_controls(draws):
    seeds = set()
    for family, built in draws.items():
        for number, (_, wiring) in enumerate(built, start=1):
            record = wiring.stats["null_draw"]
            assert record["family"] == family and record["draw"] == number
            assert wiring.stats["wiring"] == f"{family}/draw{number}"
            seeds.add(record["graph_seed"])
    assert len(seeds) == 3 * DRAWS
    # The single controls draw from the run's seed (0): no draw shares it.
    assert rewired_cfg_seed() not in seeds


def rewired_cfg_seed():
    return config_module.rewired_config(_config()).seed


def test_adding_a_draw_leaves_every_earlier_draws_job_as_it_was():
    before, after = _config(draws=2), _config(draws=3)
    for family in ("rewired", "weight_shuffle", "smallworld"):
        for draw in (1, 2):
            assert jobs.null_wiring_job_config(before, family, draw) == jobs.null_wiring_job_config(
                after, family, draw
            )
    # What a draw's job reads is the family's own section, not the other families'.
    job = jobs.null_wiring_job_config(after, "weight_shuffle", 3)
    assert set(job["connectome"]) == {"spectral_radius", "graph_metrics"}
    with pytest.raises(KeyError, match="no draw 4 of 'rewired'"):
        jobs.null_wiring_job_config(after, "rewired", 4)


def test_the_rewired_family_is_the_single_controls_builder_on_the_draws_seed(fly, draws):
    job, wiring = draws["rewired"][0]
    seed = nulls.null_draw_of(job).graph_seed()
    cfg = config_module.rewired_config(_config())
    again = rewired.build(
        fly,
        config_module.RewiredConfig(
            cfg.swaps_per_edge, seed, cfg.spectral_radius, 300, cfg.path_sources
        ),
        log=lambda _: None,
    )
    assert (again.syn_count != wiring.syn_count).nnz == 0
