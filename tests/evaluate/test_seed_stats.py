"""Statistics over training seeds: hand-worked values, the bootstraps' distributions and the
errors on mismatched inputs."""

import math

import numpy as np
import pytest
from scipy import stats

from flynn.evaluate import seed_stats
from flynn.evaluate.seed_stats import (
    holm_adjust,
    interquartile_mean,
    mean_of_seed_means,
    probability_of_improvement,
    probability_of_improvement_interval,
    stratified_bootstrap_interval,
    two_level_bootstrap_interval,
)
from flynn.evaluate.stats import bootstrap_mean_interval

from ..conftest import SCHEMA_DEFAULTS

# The table's bootstrap at the schema defaults, where a test does not choose its own size.
SAMPLES = SCHEMA_DEFAULTS["evaluation"]["bootstrap_samples"]
CONFIDENCE = SCHEMA_DEFAULTS["evaluation"]["confidence"]


def _is_nan_pair(interval):
    return len(interval) == 2 and all(math.isnan(v) for v in interval)


def _successes(count, episodes):
    return np.arange(episodes) < count


# --- two-level bootstrap -------------------------------------------------------------------


def test_mean_of_seed_means_weighs_seeds_not_episodes():
    # Pooled the five episodes would average 0.8; each seed weighs the same.
    assert mean_of_seed_means([np.ones(4), np.zeros(1)]) == 0.5
    assert mean_of_seed_means(
        [np.array([0.2, 0.4]), np.array([]), np.array([0.9])]
    ) == pytest.approx(0.6)
    assert math.isnan(mean_of_seed_means([]))
    assert math.isnan(mean_of_seed_means([np.array([]), np.array([])]))


def test_two_level_interval_of_seeds_constant_within():
    # Within-seed draws change nothing; the two drawn seeds average 0, 0.5 or 1 with
    # probabilities 1/4, 1/2, 1/4, so the 2.5 % and 97.5 % quantiles are 0 and 1.
    interval = two_level_bootstrap_interval(
        [np.ones(3), np.zeros(2)], np.random.default_rng(0), SAMPLES, CONFIDENCE
    )
    assert interval == (0.0, 1.0)
    same = [np.full(5, 0.3), np.full(2, 0.3)]
    assert two_level_bootstrap_interval(
        same, np.random.default_rng(0), SAMPLES, CONFIDENCE
    ) == pytest.approx((0.3, 0.3))


def test_two_level_interval_is_reproducible_and_covers_the_estimate():
    rng = np.random.default_rng(5)
    values = [rng.uniform(0, 1, size) for size in (30, 45, 12)]
    interval = two_level_bootstrap_interval(values, np.random.default_rng(11), 1000, CONFIDENCE)
    assert interval == two_level_bootstrap_interval(
        values, np.random.default_rng(11), 1000, CONFIDENCE
    )
    assert interval != two_level_bootstrap_interval(
        values, np.random.default_rng(12), 1000, CONFIDENCE
    )
    low, high = interval
    assert low < mean_of_seed_means(values) < high


def test_two_level_interval_drops_empty_seeds():
    values = [np.array([0.1, 0.5, 0.7]), np.array([0.9, 0.2])]
    with_empty = [values[0], np.array([]), values[1], np.array([])]
    assert two_level_bootstrap_interval(
        with_empty, np.random.default_rng(4), 500, CONFIDENCE
    ) == two_level_bootstrap_interval(values, np.random.default_rng(4), 500, CONFIDENCE)
    assert _is_nan_pair(
        two_level_bootstrap_interval([], np.random.default_rng(0), SAMPLES, CONFIDENCE)
    )
    assert _is_nan_pair(
        two_level_bootstrap_interval([np.array([])], np.random.default_rng(0), SAMPLES, CONFIDENCE)
    )


def test_two_level_interval_is_wider_when_the_seeds_disagree():
    seeds = [_successes(10, 100).astype(float), _successes(90, 100).astype(float)]
    one_low, one_high = bootstrap_mean_interval(
        np.concatenate(seeds), np.random.default_rng(0), SAMPLES, CONFIDENCE
    )
    two_low, two_high = two_level_bootstrap_interval(
        seeds, np.random.default_rng(0), SAMPLES, CONFIDENCE
    )
    # Pooled the 200 episodes look like a precise 0.5; two runs that disagree this much
    # leave the mean anywhere between about 0.1 and 0.9.
    assert two_high - two_low > 4 * (one_high - one_low)
    assert two_low < 0.2 and two_high > 0.8


def test_two_level_interval_of_one_seed_is_the_one_level_interval():
    values = np.random.default_rng(8).normal(1.0, 0.5, 60)
    one = bootstrap_mean_interval(values, np.random.default_rng(1), SAMPLES, CONFIDENCE)
    two = two_level_bootstrap_interval([values], np.random.default_rng(2), SAMPLES, CONFIDENCE)
    assert two == pytest.approx(one, abs=0.05)
    # A single value: its only resample is itself, as in the one-level interval.
    assert two_level_bootstrap_interval(
        [np.array([0.7])], np.random.default_rng(0), SAMPLES, CONFIDENCE
    ) == (0.7, 0.7)


@pytest.mark.parametrize("chunk", [None, 7])
def test_two_level_bootstrap_distribution_has_the_two_level_variance(chunk, monkeypatch):
    if chunk is not None:
        # Tiny chunks: one bootstrap slot per batch of episode draws.
        monkeypatch.setattr(seed_stats, "_MAX_DRAWS_PER_CHUNK", chunk)
    rng = np.random.default_rng(3)
    seeds = [
        rng.normal(loc, scale, size) for loc, scale, size in [(0, 1, 20), (2, 3, 9), (1, 0.5, 40)]
    ]
    means = seed_stats._two_level_bootstrap_means(seeds, np.random.default_rng(9), 4000)
    seed_means = np.array([s.mean() for s in seeds])
    # One drawn seed: between-seed plug-in variance plus the expected within-seed variance of
    # a resampled mean; the mean of S draws divides that by S.
    expected = (seed_means.var() + np.mean([s.var() / s.size for s in seeds])) / len(seeds)
    assert means.shape == (4000,)
    assert means.mean() == pytest.approx(seed_means.mean(), abs=4 * math.sqrt(expected / 4000))
    assert means.var() == pytest.approx(expected, rel=0.1)


# --- Holm ----------------------------------------------------------------------------------


def test_holm_on_a_hand_worked_example():
    # m = 3 valid tests. Sorted 0.01, 0.03, 0.04 are scaled by 3, 2, 1 to 0.03, 0.06, 0.04;
    # the step-down maximum raises the last to 0.06.
    adjusted = holm_adjust([0.01, 0.04, 0.03, None])
    assert adjusted[:3] == pytest.approx([0.03, 0.06, 0.06])
    assert math.isnan(adjusted[3])
    # nan counts as missing too; 0.2 * 2 = 0.4 and max(0.4, 0.5 * 1) = 0.5.
    assert holm_adjust([0.5, math.nan, 0.2]) == pytest.approx([0.5, math.nan, 0.4], nan_ok=True)
    # Capped at 1: 0.6 * 2 = 1.2 -> 1, and 0.7 keeps the running maximum 1.
    assert holm_adjust([0.7, 0.6]).tolist() == [1.0, 1.0]
    assert holm_adjust([0.02]).tolist() == [0.02]


def test_holm_edge_cases():
    assert holm_adjust([]).shape == (0,)
    assert np.isnan(holm_adjust([None, math.nan])).all()
    # Tied p-values get the same adjusted value whichever comes first.
    assert holm_adjust([0.01, 0.01, 0.5]) == pytest.approx([0.03, 0.03, 0.5])
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        holm_adjust([0.1, 1.5])


def test_holm_matches_the_sequential_rejection_procedure():
    # scipy has no Holm (false_discovery_control is Benjamini-Hochberg/Yekutieli only), so
    # check against the procedure's definition: going up the sorted p-values, reject while
    # p_(i) <= alpha / (m - i + 1); the adjusted p-values must reject exactly those.
    rng = np.random.default_rng(0)
    for _ in range(50):
        p = rng.uniform(0, 0.2, rng.integers(1, 9))
        adjusted = holm_adjust(list(p))
        assert (adjusted >= p).all() and (adjusted <= 1).all()
        order = np.argsort(p)
        assert (np.diff(adjusted[order]) >= 0).all()
        for alpha in (0.01, 0.05, 0.1):
            rejected = np.zeros(p.size, dtype=bool)
            for i, index in enumerate(order):
                if p[index] > alpha / (p.size - i):
                    break
                rejected[index] = True
            assert ((adjusted <= alpha) == rejected).all()


# --- pooled McNemar ------------------------------------------------------------------------


def test_interquartile_mean_of_known_matrices():
    # 8 scores: the lowest two and highest two go, leaving 0, 0, 1, 1.
    assert interquartile_mean(np.array([[0, 0, 0, 10], [1, 1, 1, 0]])) == 0.5
    # 10 scores: int(2.5) = 2 from each end, leaving 2..7.
    assert interquartile_mean(np.arange(10.0).reshape(5, 2)) == 4.5
    assert interquartile_mean(np.array([[0.3]])) == pytest.approx(0.3)
    assert math.isnan(interquartile_mean(np.zeros((0, 3))))


def test_stratified_bootstrap_resamples_each_task_independently():
    # Each seed averages 0.5 over the two tasks: drawing whole rows would always give 0.5;
    # drawing each task's runs on their own lets the mean range over 0 .. 1.
    scores = np.array([[0.0, 1.0], [1.0, 0.0]])
    low, high = stratified_bootstrap_interval(
        scores, np.mean, np.random.default_rng(0), SAMPLES, CONFIDENCE
    )
    assert low <= 0.25 and high >= 0.75
    constant_tasks = np.array([[0.2, 0.9], [0.2, 0.9], [0.2, 0.9]])
    assert stratified_bootstrap_interval(
        constant_tasks, np.mean, np.random.default_rng(0), SAMPLES, CONFIDENCE
    ) == pytest.approx((0.55, 0.55))


def test_stratified_bootstrap_fast_iqm_equals_the_general_path():
    scores = np.random.default_rng(2).uniform(0, 1, (6, 5))
    fast = stratified_bootstrap_interval(
        scores, interquartile_mean, np.random.default_rng(3), SAMPLES, CONFIDENCE
    )
    slow = stratified_bootstrap_interval(
        scores,
        lambda matrix: interquartile_mean(matrix),
        np.random.default_rng(3),
        SAMPLES,
        CONFIDENCE,
    )
    assert fast == pytest.approx(slow, abs=1e-12)
    assert fast == stratified_bootstrap_interval(
        scores, interquartile_mean, np.random.default_rng(3), SAMPLES, CONFIDENCE
    )
    low, high = fast
    assert low < interquartile_mean(scores) < high


def test_stratified_bootstrap_edge_cases():
    rng = np.random.default_rng(0)
    assert _is_nan_pair(
        stratified_bootstrap_interval(np.zeros((0, 4)), np.mean, rng, SAMPLES, CONFIDENCE)
    )
    assert _is_nan_pair(
        stratified_bootstrap_interval(np.zeros((3, 0)), np.mean, rng, SAMPLES, CONFIDENCE)
    )
    with pytest.raises(ValueError, match="seeds, tasks"):
        stratified_bootstrap_interval(np.zeros(5), np.mean, rng, SAMPLES, CONFIDENCE)


def test_probability_of_improvement_hand_examples():
    x = np.array([[1.0, 0.6], [0.8, 0.7]])
    y = np.array([[0.2, 0.1], [0.5, 0.5], [0.0, 0.3]])
    assert probability_of_improvement(x, y) == 1.0
    assert probability_of_improvement(y, x) == 0.0
    assert probability_of_improvement(x, x) == 0.5
    # Task 1: pairs (0.5 v 0.5) tie = 1/2, the other three wins: 3.5 / 4. Task 2: x always
    # loses: 0. Mean 0.4375.
    ties_x = np.array([[0.5, 0.0], [1.0, 0.0]])
    ties_y = np.array([[0.5, 1.0], [0.0, 1.0]])
    assert probability_of_improvement(ties_x, ties_y) == pytest.approx(0.4375)


def test_probability_of_improvement_is_mann_whitney_u():
    rng = np.random.default_rng(4)
    # Success rates on 20 episodes: ties are common.
    x = rng.integers(0, 21, (5, 4)) / 20
    y = rng.integers(0, 21, (3, 4)) / 20
    by_task = [
        stats.mannwhitneyu(x[:, t], y[:, t], alternative="greater").statistic / (5 * 3)
        for t in range(4)
    ]
    pairwise = (x[:, None, :] > y[None, :, :]) + 0.5 * (x[:, None, :] == y[None, :, :])
    assert probability_of_improvement(x, y) == pytest.approx(np.mean(by_task))
    assert probability_of_improvement(x, y) == pytest.approx(pairwise.mean())


def test_probability_of_improvement_batched_matches_pairwise():
    rng = np.random.default_rng(6)
    x = rng.integers(0, 5, (7, 4, 3)) / 4
    y = rng.integers(0, 5, (7, 2, 3)) / 4
    batched = seed_stats._improvement_probability(x, y)
    pairwise = [
        ((a[:, None] > b[None]) + 0.5 * (a[:, None] == b[None])).mean()
        for a, b in zip(x, y, strict=True)
    ]
    assert batched == pytest.approx(pairwise)


def test_probability_of_improvement_interval():
    rng = np.random.default_rng(7)
    x = rng.uniform(0.3, 0.9, (5, 3))
    y = rng.uniform(0.2, 0.8, (4, 3))
    interval = probability_of_improvement_interval(x, y, np.random.default_rng(1), 1000, CONFIDENCE)
    assert interval == probability_of_improvement_interval(
        x, y, np.random.default_rng(1), 1000, CONFIDENCE
    )
    low, high = interval
    assert 0 <= low < probability_of_improvement(x, y) < high <= 1
    # Every run of x beats every run of y: every resample says so too.
    assert probability_of_improvement_interval(
        x + 1, y, np.random.default_rng(1), SAMPLES, CONFIDENCE
    ) == (1.0, 1.0)
    assert probability_of_improvement_interval(
        np.full((3, 2), 0.4), np.full((2, 2), 0.4), np.random.default_rng(1), SAMPLES, CONFIDENCE
    ) == (0.5, 0.5)


def test_probability_of_improvement_edge_cases():
    with pytest.raises(ValueError, match="x has 2 tasks, y has 3"):
        probability_of_improvement(np.zeros((2, 2)), np.zeros((2, 3)))
    with pytest.raises(ValueError, match="x has 2 tasks, y has 3"):
        probability_of_improvement_interval(
            np.zeros((2, 2)), np.zeros((2, 3)), np.random.default_rng(0), SAMPLES, CONFIDENCE
        )
    with pytest.raises(ValueError, match="seeds, tasks"):
        probability_of_improvement(np.zeros(3), np.zeros((2, 3)))
    assert math.isnan(probability_of_improvement(np.zeros((0, 2)), np.zeros((2, 2))))
    assert _is_nan_pair(
        probability_of_improvement_interval(
            np.zeros((2, 0)), np.zeros((3, 0)), np.random.default_rng(0), SAMPLES, CONFIDENCE
        )
    )


def test_crossed_bootstrap_keeps_the_spread_of_shared_episodes():
    # Four identical runs on 40 episodes of very different difficulty: resampling the episodes
    # once for all runs keeps their spread; resampling them per run would shrink it ~1/sqrt(4).
    episode = np.random.default_rng(0).uniform(0, 1, 40)
    values = np.tile(episode, (4, 1))
    included = np.ones_like(values, dtype=bool)
    crossed = seed_stats.crossed_bootstrap_interval(
        values, included, np.random.default_rng(1), 2000, CONFIDENCE
    )
    nested = seed_stats.two_level_bootstrap_interval(
        list(values), np.random.default_rng(1), 2000, CONFIDENCE
    )
    one = bootstrap_mean_interval(episode, np.random.default_rng(1), 2000, CONFIDENCE)
    width = lambda interval: interval[1] - interval[0]  # noqa: E731
    assert crossed[0] < episode.mean() < crossed[1]
    assert width(crossed) == pytest.approx(width(one), rel=0.15)
    assert width(crossed) > 1.5 * width(nested)
    again = seed_stats.crossed_bootstrap_interval(
        values, included, np.random.default_rng(1), 2000, CONFIDENCE
    )
    assert again == crossed


def test_crossed_bootstrap_counts_only_the_included_values():
    values = np.array([[0.2, 0.4, 1e9], [0.3, 1e9, 0.5]])
    included = values < 1.0
    low, high = seed_stats.crossed_bootstrap_interval(
        values, included, np.random.default_rng(0), SAMPLES, CONFIDENCE
    )
    assert 0.2 <= low <= high <= 0.5
    assert seed_stats.crossed_bootstrap_interval(
        values, np.zeros_like(included), np.random.default_rng(0), SAMPLES, CONFIDENCE
    ) == pytest.approx((np.nan, np.nan), nan_ok=True)
    with pytest.raises(ValueError, match=r"expected one \(runs, episodes\) shape"):
        seed_stats.crossed_bootstrap_interval(
            values, included[:, :2], np.random.default_rng(0), SAMPLES, CONFIDENCE
        )


def test_clustered_mcnemar_by_hand_and_with_one_run():
    reference = np.array([[1, 1, 1, 0, 1], [1, 1, 0, 0, 1]], dtype=bool)
    other = np.array([[0, 1, 0, 0, 1], [0, 0, 0, 1, 1]], dtype=bool)
    # Episode 0: b=2, c=0; 1: b=1; 2: b=1; 3: c=1; 4: none. d = (2, 1, 1, -1, 0).
    p, only_reference, only_other = seed_stats.clustered_mcnemar(reference, other)
    assert (only_reference, only_other) == (4, 1)
    assert p == pytest.approx(stats.chi2.sf(3**2 / 7, 1))
    # One run: each episode is its own pair, the statistic is McNemar's (b - c)^2 / (b + c).
    p_one, b, c = seed_stats.clustered_mcnemar(reference[:1], other[:1])
    assert (b, c) == (2, 0) and p_one == pytest.approx(stats.chi2.sf(4 / 2, 1))
    assert seed_stats.clustered_mcnemar(reference, reference) == (1.0, 0, 0)
    with pytest.raises(ValueError, match="expected one"):
        seed_stats.clustered_mcnemar(reference, other[:1])
