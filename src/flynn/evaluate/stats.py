"""Intervals and paired tests for the evaluation: Wilson intervals for success rates,
percentile-bootstrap intervals for means, exact McNemar tests on shared episodes."""

from __future__ import annotations

import math
import warnings

import numpy as np
from scipy import stats


def wilson_interval(successes: int, trials: int, confidence: float) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion; (nan, nan) for no trials."""
    if trials <= 0:
        return math.nan, math.nan
    ci = stats.binomtest(successes, trials).proportion_ci(confidence, method="wilson")
    # At p = 0 or 1 the interval touches the bound exactly; do not leave rounding there.
    low = 0.0 if successes == 0 else max(0.0, float(ci.low))
    high = 1.0 if successes == trials else min(1.0, float(ci.high))
    return low, high


def bootstrap_mean_interval(
    values: np.ndarray, rng: np.random.Generator, samples: int, confidence: float
) -> tuple[float, float]:
    """Percentile-bootstrap interval of the mean of ``values`` (resampling episodes);
    (nan, nan) when empty."""
    values = np.asarray(values, dtype=np.float64)
    if values.size == 0:
        return math.nan, math.nan
    if values.size == 1:
        # scipy refuses one observation; its only resample is itself, and drawing from [0, 1)
        # takes nothing from rng, so the stream the next interval draws from is unchanged.
        means = np.full(samples, values[0])
    else:
        with warnings.catch_warnings():
            # nan among the values makes scipy's own interval nan and warn; ours is nan too.
            warnings.simplefilter("ignore", stats.DegenerateDataWarning)
            means = stats.bootstrap(
                (values,),
                np.mean,
                n_resamples=samples,
                method="percentile",
                confidence_level=confidence,
                rng=rng,
            ).bootstrap_distribution
    return percentile_interval(means, confidence)


def percentile_interval(distribution: np.ndarray, confidence: float) -> tuple[float, float]:
    """The central ``confidence`` interval of a bootstrap distribution (its percentiles).

    np.quantile, not scipy's confidence_interval: scipy.stats.quantile interpolates with other
    rounding (last bits differ) and the table's published numbers are np.quantile's."""
    tail = (1 - confidence) / 2
    low, high = np.quantile(distribution, [tail, 1 - tail])
    return float(low), float(high)


def mcnemar_exact(reference: np.ndarray, other: np.ndarray) -> tuple[float, int, int]:
    """Two-sided exact McNemar test on paired successes.

    Returns (p-value, episodes only ``reference`` solved, episodes only ``other`` solved); the
    p-value is 1 when the two never disagree."""
    reference = np.asarray(reference, dtype=bool)
    other = np.asarray(other, dtype=bool)
    if reference.shape != other.shape:
        raise ValueError(
            f"McNemar needs paired episodes: {reference.shape} vs {other.shape} outcomes"
        )
    only_reference = int((reference & ~other).sum())
    only_other = int((~reference & other).sum())
    discordant = only_reference + only_other
    if discordant == 0:
        return 1.0, 0, 0
    p = stats.binomtest(min(only_reference, only_other), discordant, 0.5).pvalue
    return float(min(1.0, p)), only_reference, only_other


def widest_wilson_half_width(trials: int, confidence: float) -> float:
    """Half the width of the widest Wilson interval over ``trials`` episodes, the most a success
    rate's interval spans either side at that n: the interval is widest at p = 1/2, so at half
    the episodes solved (the nearer count below it for an odd n; the two are mirror images)."""
    low, high = wilson_interval(trials // 2, trials, confidence)
    return (high - low) / 2


def smallest_mcnemar_difference(pairs: int, significance: float) -> tuple[float, int] | None:
    """The smallest difference in success rate the exact McNemar test can call significant on
    ``pairs`` shared episodes, and the discordant episodes it takes: every discordant episode
    won by one model, ``k`` of them with 2 x 0.5^k < ``significance``. None when even all
    ``pairs`` discordant would not do."""
    for discordant in range(1, pairs + 1):
        if stats.binomtest(0, discordant, 0.5).pvalue < significance:
            return discordant / pairs, discordant
    return None
