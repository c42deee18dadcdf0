import itertools

import networkx as nx
import numpy as np
import pytest
import scipy.sparse as sp

from flynn.connectome import graph, rewired
from flynn.connectome.wiring import DISTANCE_NAMES, spectral_radius, write_prepared
from flynn.io import read_connectome

from ..conftest import rewired_cfg


def random_digraph(n, edges, seed, autapses=0):
    """(pre, post) of a simple random digraph with ``autapses`` self-loops among its edges."""
    rng = np.random.default_rng(seed)
    pre, post = rng.integers(0, n, 3 * edges), rng.integers(0, n, 3 * edges)
    keep = pre != post
    keys = rng.permutation(np.unique(pre[keep] * n + post[keep]))[:edges]
    loops = rng.choice(n, size=autapses, replace=False)
    keys = np.concatenate([keys, loops * n + loops])
    return keys // n, keys % n


def edge_set(pre, post):
    return set(zip(pre.tolist(), post.tolist(), strict=True))


@pytest.fixture(scope="module")
def built(fly, tmp_path_factory):
    cfg = rewired_cfg(seed=0, clustering_nodes=300)
    wiring = rewired.build(fly, cfg, log=lambda _: None)
    out = tmp_path_factory.mktemp("rewired")
    write_prepared(wiring, out, cfg.spectral_radius)
    return wiring, read_connectome(out)


def test_swaps_keep_every_degree_and_create_no_autapse_or_repeat():
    n = 300
    pre, post = random_digraph(n, 3000, seed=1, autapses=7)
    new_post, report = rewired.swap_connections(
        pre, post, n, 10 * pre.size, np.random.default_rng(0), log=lambda _: None
    )
    assert report.proposals == 10 * pre.size
    assert np.array_equal(np.sort(new_post), np.sort(post))  # every in-degree
    keys = pre * n + new_post
    assert np.unique(keys).size == keys.size  # no ordered pair twice
    loops = pre == new_post
    assert np.array_equal(loops, pre == post)  # the 7 autapses stay, none is created
    assert loops.sum() == 7
    assert 0.5 < report.acceptance <= 1.0
    assert len(edge_set(pre, new_post) & edge_set(pre, post)) < 0.2 * pre.size


def test_one_swap_of_two_connections_exchanges_their_targets():
    pre, post = np.array([0, 2]), np.array([1, 3])  # 0->1, 2->3
    new_post, report = rewired.swap_connections(
        pre, post, 4, 1, np.random.default_rng(0), log=lambda _: None
    )
    assert new_post.tolist() == [3, 1]  # 0->3, 2->1
    assert (report.swaps, report.proposals, report.rounds) == (1, 1, 1)


def test_a_few_swaps_move_exactly_two_connections_each():
    n = 2000
    pre, post = random_digraph(n, 20000, seed=2)
    for proposals in (1, 3):
        new_post, report = rewired.swap_connections(
            pre, post, n, proposals, np.random.default_rng(proposals), log=lambda _: None
        )
        assert report.proposals == proposals and report.swaps == proposals  # sparse: accepted
        # Two connections each: the proposals of one round are disjoint pairs.
        assert (new_post != post).sum() == 2 * report.swaps
        survived = len(edge_set(pre, new_post) & edge_set(pre, post)) / pre.size
        assert survived == pytest.approx(1 - 2 * report.swaps / pre.size)


def test_well_mixed_survival_is_the_configuration_models_chance():
    """After 10 x E swaps a fly connection a->b survives about as often as a random graph with
    the same degrees has it: out(a) in(b) / E on average over the fly's connections."""
    n = 1000
    pre, post = random_digraph(n, 30000, seed=3)
    new_post, _ = rewired.swap_connections(
        pre, post, n, 10 * pre.size, np.random.default_rng(4), log=lambda _: None
    )
    out_degree = np.bincount(pre, minlength=n)
    in_degree = np.bincount(post, minlength=n)
    expected = float(np.mean(out_degree[pre] * in_degree[post] / pre.size))
    fly = sp.csr_matrix((np.ones(pre.size), (post, pre)), shape=(n, n))
    rewired_matrix = sp.csr_matrix((np.ones(pre.size), (new_post, pre)), shape=(n, n))
    survived = rewired.surviving_share(fly, rewired_matrix)
    assert survived == pytest.approx(expected, rel=0.15)
    assert survived == len(edge_set(pre, new_post) & edge_set(pre, post)) / pre.size


SMALL_PRE = np.array([0, 0, 1, 2, 3, 3, 4, 1])
SMALL_POST = np.array([1, 2, 3, 4, 0, 4, 2, 0])


def _reachable_graphs(pre, post):
    """Every digraph that double swaps reach from pre -> post: {edge set: one post array}."""

    def canonical(targets):
        return tuple(sorted(zip(pre.tolist(), targets, strict=True)))

    start = tuple(post.tolist())
    seen, frontier = {canonical(start): start}, [start]
    while frontier:
        state = frontier.pop()
        for i, j in itertools.combinations(range(len(state)), 2):
            new = list(state)
            new[i], new[j] = state[j], state[i]
            loops = pre[i] == new[i] or pre[j] == new[j]
            if loops or len(set(zip(pre.tolist(), new, strict=True))) < len(new):
                continue
            key = canonical(new)
            if key not in seen:
                seen[key] = tuple(new)
                frontier.append(tuple(new))
    return seen


def _matchings(items):
    """Every way to split ``items`` into unordered disjoint pairs."""
    if not items:
        yield []
        return
    first, rest = items[0], items[1:]
    for k, partner in enumerate(rest):
        for others in _matchings(rest[:k] + rest[k + 1 :]):
            yield [(first, partner), *others]


class _FixedMatching:
    """Stands in for the generator in one round: ``choice`` returns the given pairs' ends."""

    def __init__(self, pairs):
        self.pairs = pairs

    def choice(self, population, size=None, replace=False):
        return np.array([i for i, _ in self.pairs] + [j for _, j in self.pairs])


def _one_round_kernel(pairs):
    """(G, G) probabilities that one round of ``pairs`` pairs takes each reachable graph of the
    small digraph to each other, over every draw of the round."""
    states = _reachable_graphs(SMALL_PRE, SMALL_POST)
    index = {key: k for k, key in enumerate(states)}
    pool = np.arange(SMALL_PRE.size)
    # Every set of `pairs` disjoint pairs once: the round draws each equally often (the order
    # within and among pairs changes nothing).
    draws = sorted(
        {
            frozenset(chosen)
            for matching in _matchings(list(range(SMALL_PRE.size)))
            for chosen in itertools.combinations(matching, pairs)
        },
        key=sorted,
    )
    kernel = np.zeros((len(states), len(states)))
    for key, post in states.items():
        for draw in draws:
            targets = np.array(post)
            rewired._round(SMALL_PRE, targets, pool, 5, pairs, _FixedMatching(sorted(draw)))
            result = tuple(sorted(zip(SMALL_PRE.tolist(), targets.tolist(), strict=True)))
            kernel[index[key], index[result]] += 1 / len(draws)
    return kernel


@pytest.mark.parametrize("pairs", [4, 2])
def test_one_round_moves_between_graphs_symmetrically(pairs):
    """The exact one-round kernel on a small graph (86 digraphs reachable), over every matching
    the round can draw, is symmetric (P(G -> H) = P(H -> G)), so the uniform distribution over
    the reachable graphs is stationary."""
    kernel = _one_round_kernel(pairs)
    assert kernel.shape == (86, 86)
    assert np.allclose(kernel.sum(axis=1), 1.0)
    assert np.abs(kernel - kernel.T).max() < 1e-12
    assert (np.diag(kernel) < 1).all()  # every graph can be left in one round


def test_without_rule_4_the_round_is_not_symmetric(monkeypatch):
    """Rule 4 (no proposal may create a connection another pair removes) is what makes the
    round undo itself; accepting such proposals breaks the symmetry."""
    rejections = rewired._rejections

    def without_rule_4(*args):
        rules = rejections(*args)
        rules[3] = False
        return rules

    monkeypatch.setattr(rewired, "_rejections", without_rule_4)
    kernel = _one_round_kernel(4)
    assert np.abs(kernel - kernel.T).max() > 1e-3


def test_a_graph_without_a_possible_swap_is_an_error():
    pre, post = map(np.array, zip(*itertools.permutations(range(3), 2), strict=True))
    with pytest.raises(ValueError, match="none of 5 proposed swaps accepted"):
        rewired.swap_connections(pre, post, 3, 5, np.random.default_rng(0), log=lambda _: None)
    with pytest.raises(ValueError, match="1 swappable connection"):
        rewired.swap_connections(
            np.array([0, 1]), np.array([0, 2]), 3, 1, np.random.default_rng(0), log=lambda _: None
        )


def test_the_degree_check_names_what_a_moved_connection_changed():
    fly = sp.csr_matrix(([2, 3, 4], ([1, 2, 0], [0, 0, 1])), shape=(3, 3))  # 0->1, 0->2, 1->0
    assert all(rewired.degree_check(fly, fly).values())
    moved = sp.csr_matrix(([2, 3, 4], ([1, 2, 2], [0, 0, 1])), shape=(3, 3))  # 1->0 to 1->2
    assert rewired.degree_check(fly, moved) == {
        "in_degree_identical": False,
        "out_degree_identical": True,
        "out_strength_identical": True,
    }
    heavier = sp.csr_matrix(([2, 3, 5], ([1, 2, 0], [0, 0, 1])), shape=(3, 3))
    assert not rewired.degree_check(fly, heavier)["out_strength_identical"]


def test_reciprocity_counts_connections_whose_reverse_exists():
    matrix = sp.csr_matrix(([1, 1, 1, 1], ([1, 0, 2, 0], [0, 1, 0, 0])), shape=(3, 3))
    # 0->1, 1->0 reciprocal; 0->2 not; the autapse 0->0 is left out.
    assert rewired.reciprocity(matrix) == pytest.approx(2 / 3)


def test_the_rewired_wiring_keeps_the_fly_but_its_pairings(fly, built):
    wiring, on_disk = built
    stats = wiring.stats
    assert np.array_equal(np.diff(wiring.syn_count.indptr), np.diff(fly.syn_count.indptr))
    assert np.array_equal(
        np.bincount(wiring.syn_count.indices, minlength=fly.n_neurons),
        np.bincount(fly.syn_count.indices, minlength=fly.n_neurons),
    )
    # Counts travel with their pre neuron: its outgoing synapses are the fly's.
    for column in (0, 17, 801):
        assert sorted(wiring.syn_count[:, column].data) == sorted(fly.syn_count[:, column].data)
    assert np.array_equal(np.diag(wiring.syn_count.toarray()), np.diag(fly.syn_count.toarray()))
    assert on_disk.ports.equals(fly.ports)
    assert on_disk.neurons.equals(fly.neurons)
    rho = spectral_radius(on_disk.weight)
    assert rho == pytest.approx(0.9, rel=1e-4)
    rewiring = stats["rewiring"]
    assert rewiring["proposals"] == round(10 * fly.syn_count.nnz)
    assert 0.5 * rewiring["proposals"] < rewiring["swaps"] <= rewiring["proposals"]
    assert rewiring["in_degree_identical"] and rewiring["out_degree_identical"]
    assert rewiring["out_strength_identical"]
    fly_pairs = set(zip(*fly.syn_count.nonzero(), strict=True))
    new_pairs = set(zip(*wiring.syn_count.nonzero(), strict=True))
    loops = int(np.count_nonzero(fly.syn_count.diagonal()))
    share = (len(fly_pairs & new_pairs) - loops) / (len(fly_pairs) - loops)
    assert rewiring["surviving_connection_share"] == pytest.approx(share, abs=1e-6)
    assert share < 0.1
    assert stats["populations"] == fly.stats["populations"]
    assert set(stats["sensory_distances"]) == set(DISTANCE_NAMES)
    fly_reciprocity = rewired.reciprocity(fly.syn_count)
    assert stats["reciprocity"]["fly"] == pytest.approx(fly_reciprocity, abs=1e-6)
    assert stats["reciprocity"]["rewired"] < fly_reciprocity
    assert stats["graph_comparison"]["undirected_edges"]["rewired"] == (
        graph.undirected(wiring.syn_count).nnz // 2
    )


def test_the_same_seed_gives_the_same_wiring_and_another_seed_another(fly, built):
    wiring, _ = built
    again = rewired.build(fly, rewired_cfg(seed=0, clustering_nodes=300), log=lambda _: None)
    other = rewired.build(fly, rewired_cfg(seed=1, clustering_nodes=300), log=lambda _: None)
    assert (wiring.syn_count != again.syn_count).nnz == 0
    assert (wiring.syn_count != other.syn_count).nnz > 0


def test_networkx_agrees_that_the_degrees_are_the_fly_s(fly, built):
    wiring, _ = built
    fly_graph = nx.from_scipy_sparse_array(fly.syn_count.T, create_using=nx.DiGraph)
    new_graph = nx.from_scipy_sparse_array(wiring.syn_count.T, create_using=nx.DiGraph)
    assert dict(fly_graph.in_degree()) == dict(new_graph.in_degree())
    assert dict(fly_graph.out_degree()) == dict(new_graph.out_degree())
    assert nx.number_of_selfloops(new_graph) == nx.number_of_selfloops(fly_graph)
