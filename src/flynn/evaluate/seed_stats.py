"""Statistics over several independent training runs ("training seeds") of a policy, each
evaluated on the same evaluation episodes: a two-level bootstrap of the mean over seeds, Holm
adjusted p-values, a McNemar test clustered by episode, and the aggregate metrics of Agarwal et al.
(2021, "Deep RL at the edge of the statistical precipice", the rliable library): interquartile
mean, stratified bootstrap intervals and the probability of improvement.

Shapes: ``values_by_seed`` is a sequence of one 1-D array per seed (per-episode values; lengths
may differ); ``scores`` is a (seeds, tasks) matrix, a task being one evaluation condition and a
score its success rate. Intervals are percentile intervals by ``np.quantile`` as in
:mod:`flynn.evaluate.stats`, and all randomness comes from the ``rng`` passed in."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
from scipy import stats

from flynn.evaluate.stats import percentile_interval

# Resampled values held at once by the two-level bootstrap (int64 indices plus float64 values,
# so about 16 bytes each): bounds memory for seeds with many episodes.
_MAX_DRAWS_PER_CHUNK = 1 << 21


def _non_empty_seeds(values_by_seed: Sequence[np.ndarray]) -> list[np.ndarray]:
    seeds = [np.asarray(values, dtype=np.float64).ravel() for values in values_by_seed]
    return [values for values in seeds if values.size]


def mean_of_seed_means(values_by_seed: Sequence[np.ndarray]) -> float:
    """Mean over seeds of each seed's mean; ``values_by_seed`` holds one (episodes_k,) array per
    seed. Seeds without values are dropped; nan when none is left.

    Each seed weighs the same however many episodes it has, unlike the mean of the pooled
    episodes."""
    seeds = _non_empty_seeds(values_by_seed)
    if not seeds:
        return math.nan
    return float(np.mean([values.mean() for values in seeds]))


def _two_level_bootstrap_means(
    seeds: list[np.ndarray], rng: np.random.Generator, samples: int
) -> np.ndarray:
    """(samples,) bootstrap distribution of the mean of seed means (seeds non-empty)."""
    count = len(seeds)
    drawn = rng.integers(0, count, size=(samples, count))
    seed_means = np.empty((samples, count))
    # One batch of episode draws per seed (not per bootstrap sample): every slot that drew
    # seed k needs a resample of seed k's episodes, all of the same length.
    for k, values in enumerate(seeds):
        slots = np.flatnonzero(drawn == k)
        rows = max(1, _MAX_DRAWS_PER_CHUNK // values.size)
        for start in range(0, slots.size, rows):
            chunk = slots[start : start + rows]
            episodes = rng.integers(0, values.size, size=(chunk.size, values.size))
            seed_means.flat[chunk] = values[episodes].mean(axis=1)
    return seed_means.mean(axis=1)


def two_level_bootstrap_interval(
    values_by_seed: Sequence[np.ndarray],
    rng: np.random.Generator,
    samples: int,
    confidence: float,
) -> tuple[float, float]:
    """Percentile-bootstrap interval of :func:`mean_of_seed_means`.

    ``values_by_seed`` holds one (episodes_k,) array per seed. Each bootstrap sample draws the
    seeds with replacement, then each drawn seed's episodes with replacement, so the interval
    carries the spread between training runs as well as between episodes. Seeds without
    values are dropped; (nan, nan) when none is left; nan among the values gives nan.

    With one seed the seed draw is always that seed, so the bootstrap distribution is the one
    :func:`flynn.evaluate.stats.bootstrap_mean_interval` resamples (episodes with replacement,
    their mean): the same interval in distribution, not bit for bit, since the random draws are
    not promised to be scipy's."""
    seeds = _non_empty_seeds(values_by_seed)
    if not seeds:
        return math.nan, math.nan
    return percentile_interval(_two_level_bootstrap_means(seeds, rng, samples), confidence)


def crossed_bootstrap_interval(
    values: np.ndarray,
    included: np.ndarray,
    rng: np.random.Generator,
    samples: int,
    confidence: float,
    chunk: int = 256,
) -> tuple[float, float]:
    """Percentile interval of the mean over runs of each run's mean, when every run was
    evaluated on the same episodes: runs and episodes are resampled independently, and one
    draw of episodes serves every drawn run (the episodes are shared, so a hard layout is hard
    for all runs alike; resampling them per run would shrink that part of the spread).

    values: (runs, episodes), column j the same episode in every run. included: (runs,
    episodes) bool, which values count (e.g. successful episodes for SPL|Succ.). A drawn run
    with no included drawn episode is left out of that sample; (nan, nan) without any."""
    values = np.asarray(values, dtype=np.float64)
    included = np.asarray(included, dtype=bool)
    if values.shape != included.shape or values.ndim != 2:
        raise ValueError(
            f"values {values.shape} and included {included.shape}: "
            "expected one (runs, episodes) shape"
        )
    runs, episodes = values.shape
    if runs == 0 or episodes == 0 or samples <= 0 or not included.any():
        return (math.nan, math.nan)
    weighted = np.where(included, values, 0.0)
    statistics = []
    for start in range(0, samples, chunk):
        count = min(chunk, samples - start)
        # Multiplicities of each episode and each run in a bootstrap sample.
        episode_weights = rng.multinomial(episodes, np.full(episodes, 1.0 / episodes), size=count)
        run_weights = rng.multinomial(runs, np.full(runs, 1.0 / runs), size=count)
        sums = episode_weights @ weighted.T  # (count, runs)
        counts = episode_weights @ included.T.astype(np.float64)
        with np.errstate(invalid="ignore", divide="ignore"):
            run_means = np.where(counts > 0, sums / np.where(counts > 0, counts, 1.0), 0.0)
        used = run_weights * (counts > 0)
        total = used.sum(axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            statistics.append(np.where(total > 0, (used * run_means).sum(axis=1) / total, np.nan))
    distribution = np.concatenate(statistics)
    distribution = distribution[~np.isnan(distribution)]
    return (
        percentile_interval(distribution, confidence) if distribution.size else (math.nan, math.nan)
    )


def clustered_mcnemar(reference: np.ndarray, other: np.ndarray) -> tuple[float, int, int]:
    """McNemar test of paired successes over (run, episode) pairs with the episodes as
    clusters (Durkalski et al. 2003, Stat. Med. 22:2417): run k of one model is paired with
    run k of the reference on the same episode, and the pairs of one episode across runs are
    allowed to be correlated. X^2 = (sum_j (b_j - c_j))^2 / sum_j (b_j - c_j)^2, b_j / c_j the
    pairs of episode j where only the reference / only the other succeeded; chi-square, 1 df.

    reference, other: (runs, episodes) bool. Returns (p, only_reference, only_other) with the
    discordant counts over all pairs; p = 1 without discordant pairs."""
    reference = np.asarray(reference, dtype=bool)
    other = np.asarray(other, dtype=bool)
    if reference.shape != other.shape or reference.ndim != 2:
        raise ValueError(
            f"reference {reference.shape} vs other {other.shape}: "
            "expected one (runs, episodes) shape"
        )
    only_reference = (reference & ~other).sum(axis=0)
    only_other = (~reference & other).sum(axis=0)
    difference = only_reference - only_other
    denominator = float((difference**2).sum())
    if denominator == 0.0:
        return 1.0, int(only_reference.sum()), int(only_other.sum())
    statistic = float(difference.sum()) ** 2 / denominator
    return float(stats.chi2.sf(statistic, 1)), int(only_reference.sum()), int(only_other.sum())


def holm_adjust(p_values: Sequence[float | None]) -> np.ndarray:
    """Holm-Bonferroni step-down adjusted p-values, (tests,) in the input order.

    The i-th smallest of m p-values becomes max over j <= i of (m - j + 1) p_(j), capped at 1,
    so the adjusted values keep the order of the raw ones. None or nan entries (comparisons
    that could not be made) stay nan and do not count towards m."""
    p = np.array([math.nan if value is None else value for value in p_values], dtype=np.float64)
    valid = ~np.isnan(p)
    if np.any((p[valid] < 0) | (p[valid] > 1)):
        raise ValueError(f"p-values must lie in [0, 1], got {p[valid].tolist()}")
    adjusted = np.full(p.shape, math.nan)
    raw = p[valid]
    tests = raw.size
    if tests == 0:
        return adjusted
    order = np.argsort(raw, kind="stable")
    scaled = np.minimum(1.0, (tests - np.arange(tests)) * raw[order])
    step_down = np.empty(tests)
    step_down[order] = np.maximum.accumulate(scaled)
    adjusted[valid] = step_down
    return adjusted


def _check_scores(scores: np.ndarray, name: str = "scores") -> np.ndarray:
    scores = np.asarray(scores, dtype=np.float64)
    if scores.ndim != 2:
        raise ValueError(f"{name} must be a (seeds, tasks) matrix, got shape {scores.shape}")
    return scores


def interquartile_mean(scores: np.ndarray) -> float:
    """Interquartile mean (IQM) of a (seeds, tasks) score matrix: the mean of the middle 50 % of
    all its scores pooled (``scipy.stats.trim_mean(scores.ravel(), 0.25)``, as rliable); nan
    when empty."""
    scores = np.asarray(scores, dtype=np.float64)
    if scores.size == 0:
        return math.nan
    return float(stats.trim_mean(scores.ravel(), 0.25))


def _batched_interquartile_mean(resampled: np.ndarray) -> np.ndarray:
    # trim_mean partitions along an axis, so all bootstrap samples go through one call.
    return stats.trim_mean(resampled.reshape(resampled.shape[0], -1), 0.25, axis=1)


def _stratified_resample(scores: np.ndarray, rng: np.random.Generator, samples: int) -> np.ndarray:
    """(samples, seeds, tasks): each task's runs drawn with replacement, independently."""
    seeds, tasks = scores.shape
    rows = rng.integers(0, seeds, size=(samples, seeds, tasks))
    return scores[rows, np.arange(tasks)]


def stratified_bootstrap_interval(
    scores: np.ndarray,
    statistic: Callable[[np.ndarray], float],
    rng: np.random.Generator,
    samples: int,
    confidence: float,
) -> tuple[float, float]:
    """Percentile interval of ``statistic`` of a (seeds, tasks) score matrix by the stratified
    bootstrap (rliable's StratifiedBootstrap): within each task (column) the runs (rows) are
    drawn with replacement, independently of the other tasks. (nan, nan) when empty.

    ``statistic`` maps a (seeds, tasks) matrix to a number; :func:`interquartile_mean` is
    evaluated on all samples at once, any other callable once per sample."""
    scores = _check_scores(scores)
    if scores.size == 0:
        return math.nan, math.nan
    resampled = _stratified_resample(scores, rng, samples)
    # Compared by identity, not looked up in a dict: a callable need not be hashable.
    if statistic is interquartile_mean:
        distribution = _batched_interquartile_mean(resampled)
    else:
        distribution = np.array([statistic(matrix) for matrix in resampled], dtype=np.float64)
    return percentile_interval(distribution, confidence)


def _check_pair(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    x = _check_scores(x, "x")
    y = _check_scores(y, "y")
    if x.shape[1] != y.shape[1]:
        raise ValueError(
            f"probability of improvement needs the same tasks: x has {x.shape[1]} tasks, "
            f"y has {y.shape[1]}"
        )
    return x, y


def _improvement_probability(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """P(X > Y) + P(X = Y) / 2 per task, averaged over tasks, from x (..., seeds_x, tasks) and
    y (..., seeds_y, tasks); shape (...)."""
    runs_x, runs_y = x.shape[-2], y.shape[-2]
    # Mann-Whitney U from midranks of the pooled runs: ties count 1/2 and memory grows with
    # seeds_x + seeds_y, not with seeds_x * seeds_y as all pairwise comparisons would.
    ranks = stats.rankdata(np.concatenate([x, y], axis=-2), axis=-2)
    u = ranks[..., :runs_x, :].sum(axis=-2) - runs_x * (runs_x + 1) / 2
    return (u / (runs_x * runs_y)).mean(axis=-1)


def probability_of_improvement(x: np.ndarray, y: np.ndarray) -> float:
    """Probability that a random run of x beats a random run of y on a task, ties counting 1/2,
    averaged over tasks (rliable's probability of improvement; per task the Mann-Whitney U
    statistic over seeds_x * seeds_y). x is (seeds_x, tasks), y is (seeds_y, tasks); the seed
    counts may differ. nan when either has no runs or there are no tasks."""
    x, y = _check_pair(x, y)
    if x.size == 0 or y.size == 0:
        return math.nan
    return float(_improvement_probability(x, y))


def probability_of_improvement_interval(
    x: np.ndarray,
    y: np.ndarray,
    rng: np.random.Generator,
    samples: int,
    confidence: float,
) -> tuple[float, float]:
    """Percentile interval of :func:`probability_of_improvement` by the stratified bootstrap:
    x's runs and y's runs are drawn with replacement independently within each task (x first,
    then y, from ``rng``). x is (seeds_x, tasks), y is (seeds_y, tasks); (nan, nan) when either
    has no runs or there are no tasks."""
    x, y = _check_pair(x, y)
    if x.size == 0 or y.size == 0:
        return math.nan, math.nan
    resampled_x = _stratified_resample(x, rng, samples)
    resampled_y = _stratified_resample(y, rng, samples)
    return percentile_interval(_improvement_probability(resampled_x, resampled_y), confidence)
