"""Episode metrics on hand-made trajectories; intervals and the paired test."""

import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from flynn.env import arena
from flynn.env.optimal_path import shortest_path_length
from flynn.evaluate.metrics import (
    collision_count,
    collision_events,
    episode_metrics,
    spl,
    stall_and_recovery,
    stall_runs,
)
from flynn.evaluate.settings import evaluation_settings
from flynn.evaluate.stats import (
    bootstrap_mean_interval,
    mcnemar_exact,
    smallest_mcnemar_difference,
    widest_wilson_half_width,
    wilson_interval,
)

from ..conftest import SCHEMA_DEFAULTS

EVALUATION = SCHEMA_DEFAULTS["evaluation"]


def _steps(touch_steps, length=60):
    touch = np.zeros((length, 2), dtype=bool)
    for step, side in touch_steps:
        touch[step, side] = True
    return pd.DataFrame(
        {
            "step": np.arange(length),
            "x": np.linspace(0, 1, length),
            "y": np.zeros(length),
            "yaw": np.zeros(length),
            "command_left": np.ones(length),
            "command_right": np.ones(length),
            "collision_left": touch[:, 0],
            "collision_right": touch[:, 1],
            # Closing in on something, touching it (-2 mm) at the last step.
            "clearance": np.linspace(1.0, -0.002, length, dtype=np.float32),
        }
    )


def test_contacts_closer_than_the_gap_are_one_collision():
    # 3, 4 and 12 are within 10 steps of the previous contact; 22 is exactly 10 after 12.
    touch = [(3, 0), (4, 1), (12, 0), (22, 1), (40, 0), (41, 0)]
    flags = _steps(touch)[["collision_left", "collision_right"]]
    assert collision_events(flags, 10).tolist() == [3, 22, 40]
    assert collision_count(_steps(touch), merge_gap=10) == 3
    assert collision_count(_steps(touch), merge_gap=1) == 6
    assert collision_count(_steps([]), merge_gap=10) == 0


def test_expert_episodes_merge_contacts_with_the_schemas_gap():
    touch = [(3, 0), (4, 1), (12, 0), (22, 1), (40, 0), (41, 0)]
    gap = EVALUATION["collision_merge_steps"]
    assert collision_count(_steps(touch)) == collision_count(_steps(touch), gap)


def test_spl_is_success_weighted_and_bounded():
    assert spl(False, 5.0, 5.0) == 0.0
    assert spl(True, 5.0, 10.0) == 0.5
    # A path shorter than the optimum (the goal region is reached early) is capped at 1.
    assert spl(True, 5.0, 4.0) == 1.0
    assert spl(True, math.inf, 4.0) == 0.0
    assert spl(True, 0.0, 3.0) == 1.0
    rng = np.random.default_rng(0)
    for optimal, path in rng.uniform(0.1, 20, (200, 2)):
        assert 0.0 <= spl(True, optimal, path) <= 1.0


def test_episode_metrics_of_a_hand_made_episode():
    steps = _steps([(5, 0), (6, 0), (30, 1)], length=250)
    row = episode_metrics(7, True, steps, path_length=20.0, merge_gap=10)
    layout = arena.sample_layout(7)
    optimal = shortest_path_length(layout.start, layout.goal, layout.obstacles)
    assert row["optimal_length"] == pytest.approx(optimal)
    assert row["spl"] == pytest.approx(optimal / max(optimal, 20.0))
    assert row["duration_s"] == pytest.approx(250 * arena.CONTROL_DT) == pytest.approx(5.0)
    assert (row["collisions"], row["first_collision_step"]) == (2, 5)
    assert row["min_clearance"] == pytest.approx(-0.002)
    failed = episode_metrics(7, False, _steps([], length=600), path_length=3.0, merge_gap=10)
    assert failed["spl"] == 0.0 and failed["duration_s"] == pytest.approx(12.0)
    assert failed["first_collision_step"] == -1


def _drive(points, command=(1.0, 1.0), touch_steps=()):
    """A scripted trajectory frame through ``points`` (T, 2), one pose per step."""
    points = np.asarray(points, dtype=float)
    frame = _steps(touch_steps, length=len(points))
    frame["x"], frame["y"] = points[:, 0], points[:, 1]
    frame["command_left"], frame["command_right"] = command
    return frame


def test_a_robot_parked_against_an_obstacle_is_stalled_and_never_recovers():
    # 20 steps driving in at 2 cm a step, a contact, then 80 steps pushing without moving.
    path = [(0.02 * k, 0.0) for k in range(20)] + [(0.4, 0.0)] * 80
    frame = _drive(path, touch_steps=[(20, 0), (50, 0), (90, 1)])
    assert stall_runs(frame).tolist() == [[20, 99]]
    row = stall_and_recovery(frame, merge_gap=10)
    assert row["stalled"] and row["ends_stalled"]
    assert row["collisions_recovered"] == 0 and math.isnan(row["recovery_time_s"])
    # 49 steps stuck is not yet a stall; the authors' 50 are.
    assert stall_runs(_drive([(0.0, 0.0)] * 50)).tolist() == []
    assert stall_runs(_drive([(0.0, 0.0)] * 51)).tolist() == [[0, 50]]
    # Turning on the spot asks for no linear speed: no stall.
    assert stall_runs(_drive([(0.0, 0.0)] * 80, command=(-1.0, 1.0))).tolist() == []


def test_a_robot_that_backs_up_and_drives_around_recovers():
    contact = [(0.02 * k, 0.0) for k in range(11)]  # reaches (0.2, 0) at step 10
    back = [(0.2 - 0.02 * k, 0.0) for k in range(1, 16)]  # 0.3 m back over 15 steps
    around = [(-0.1, 0.03 * k) for k in range(1, 31)]  # then sideways, 0.03 m a step
    frame = _drive(contact + back + around, touch_steps=[(10, 0)])
    row = stall_and_recovery(frame, merge_gap=10)
    assert not row["stalled"] and not row["ends_stalled"]
    assert row["collisions_recovered"] == 1
    # The first pose 0.5 m from (0.2, 0): (-0.1, 0.03 k) with 0.09 + 0.0009 k^2 >= 0.25, k = 14.
    assert row["recovery_time_s"] == pytest.approx((15 + 14) * arena.CONTROL_DT)
    # A second contact before it got away: that event is not recovered, the next one is.
    frame = _drive(contact + back + around, touch_steps=[(10, 0), (22, 1)])
    assert stall_and_recovery(frame, merge_gap=10)["collisions_recovered"] == 1


def test_a_robot_that_never_touches_has_nothing_to_recover():
    row = stall_and_recovery(_drive([(0.02 * k, 0.0) for k in range(100)]), merge_gap=10)
    assert row == {
        "stalled": False,
        "ends_stalled": False,
        "collisions_recovered": 0,
        "recovery_time_s": row["recovery_time_s"],
    }
    assert math.isnan(row["recovery_time_s"])


def test_wilson_interval_matches_the_closed_form():
    low, high = wilson_interval(5, 10, 0.95)
    assert (low, high) == pytest.approx((0.2366, 0.7634), abs=1e-4)
    assert wilson_interval(0, 20, 0.95)[0] == 0.0 and wilson_interval(20, 20, 0.95)[1] == 1.0
    assert wilson_interval(0, 20, 0.95)[1] == pytest.approx(0.1611, abs=1e-4)
    narrow, wide = wilson_interval(50, 100, 0.9), wilson_interval(50, 100, 0.99)
    assert wide[0] < narrow[0] < 0.5 < narrow[1] < wide[1]
    assert all(math.isnan(v) for v in wilson_interval(0, 0, 0.95))


def test_bootstrap_interval_covers_the_mean_and_is_reproducible():
    values = np.random.default_rng(1).normal(3.0, 1.0, 200)
    low, high = bootstrap_mean_interval(values, np.random.default_rng(2), 2000, 0.95)
    assert low < values.mean() < high and high - low < 0.5
    assert (low, high) == bootstrap_mean_interval(values, np.random.default_rng(2), 2000, 0.95)
    constant = bootstrap_mean_interval(np.full(10, 4.0), np.random.default_rng(0), 2000, 0.95)
    assert constant == (4.0, 4.0)
    assert all(math.isnan(v) for v in bootstrap_mean_interval(np.array([]), None, 2000, 0.95))


# Frozen copies of the hand-written implementations that scipy replaced (kept verbatim so the
# published numbers can be checked to stay bit-identical).
def _reference_wilson(successes, trials, confidence=0.95):
    if trials <= 0:
        return math.nan, math.nan
    z = float(stats.norm.ppf(0.5 + confidence / 2))
    p = successes / trials
    denominator = 1 + z * z / trials
    centre = (p + z * z / (2 * trials)) / denominator
    half = z * math.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / denominator
    low = 0.0 if successes == 0 else max(0.0, centre - half)
    high = 1.0 if successes == trials else min(1.0, centre + half)
    return low, high


def _reference_bootstrap_mean_interval(values, rng, samples=2000, confidence=0.95):
    values = np.asarray(values, dtype=np.float64)
    if values.size == 0:
        return math.nan, math.nan
    draws = rng.integers(0, values.size, size=(samples, values.size))
    means = values[draws].mean(axis=1)
    tail = (1 - confidence) / 2
    low, high = np.quantile(means, [tail, 1 - tail])
    return float(low), float(high)


def _same(a, b):
    """Bit-identical pairs of floats (nan equal to nan)."""
    return all(x == y or (math.isnan(x) and math.isnan(y)) for x, y in zip(a, b, strict=True))


@pytest.mark.parametrize("confidence", [0.9, 0.95])
def test_wilson_interval_matches_the_hand_written_one_at_table_precision(confidence):
    # scipy's algebra rounds differently from the formula this replaced (up to ~6e-15
    # relative); table1.csv writes 6 significant digits, where the two are the same.
    rng = np.random.default_rng(7)
    for trials in range(0, 301):
        if trials <= 40:
            cases = range(trials + 1)
        else:
            drawn = rng.integers(0, trials + 1, 12).tolist()
            cases = sorted({0, 1, trials // 2, trials - 1, trials, *drawn})
        for successes in cases:
            expected = _reference_wilson(successes, trials, confidence)
            got = wilson_interval(successes, trials, confidence)
            assert all(type(v) is float for v in got)
            if trials == 0:
                assert _same(got, expected)
                continue
            np.testing.assert_allclose(got, expected, rtol=1e-13, atol=1e-15)
            assert [f"{v:.6g}" for v in got] == [f"{v:.6g}" for v in expected]
            if successes == 0:  # the bound itself, not a rounding of it
                assert got[0] == 0.0
            if successes == trials:
                assert got[1] == 1.0


def _bootstrap_cases():
    for seed in range(3):
        for size in (1, 2, 3, 10, 57, 300):
            for confidence in (0.9, 0.95):
                yield seed, size, confidence


@pytest.mark.parametrize(("seed", "size", "confidence"), list(_bootstrap_cases()))
def test_bootstrap_interval_is_bit_identical_to_the_reference(seed, size, confidence):
    values = np.random.default_rng(seed).normal(3.0, 1.0, size)
    for samples in (100, 2000):
        ours, theirs = np.random.default_rng(seed + 10), np.random.default_rng(seed + 10)
        got = bootstrap_mean_interval(values, ours, samples, confidence)
        expected = _reference_bootstrap_mean_interval(values, theirs, samples, confidence)
        assert _same(got, expected), (got, expected)
        assert all(type(v) is float for v in got)
        # table.py draws several columns from one generator: it must be left where it was.
        assert ours.bit_generator.state == theirs.bit_generator.state
        assert ours.random() == theirs.random()


@pytest.mark.parametrize(
    "values",
    [
        np.full(10, 4.0),
        np.full(7, 0.1),
        [2.5],
        [0, 1, 0, 0, 1],  # integers, as collisions are counted
        np.array([1.0, np.nan, 2.0]),
        np.array([np.inf]),
        np.array([1.0, np.inf]),
        np.array([1e300, -1e300, 5.0]),
    ],
)
def test_bootstrap_edge_cases_match_the_reference(values, recwarn):
    got = bootstrap_mean_interval(values, np.random.default_rng(3), 500, 0.95)
    expected = _reference_bootstrap_mean_interval(values, np.random.default_rng(3), 500, 0.95)
    assert _same(got, expected), (got, expected)
    assert not [w for w in recwarn if issubclass(w.category, stats.DegenerateDataWarning)]


def test_mcnemar_exact_on_paired_outcomes():
    flynn = np.array([True] * 12 + [False] * 8)
    other = np.array([False] * 10 + [True] * 2 + [False] * 8)
    p, only_flynn, only_other = mcnemar_exact(flynn, other)
    assert (only_flynn, only_other) == (10, 0)
    assert p == pytest.approx(2 * 0.5**10)  # two-sided exact binomial on 10 discordant pairs
    assert mcnemar_exact(flynn, flynn) == (1.0, 0, 0)
    swapped = mcnemar_exact(other, flynn)
    assert swapped[0] == pytest.approx(p) and swapped[1:] == (0, 10)
    with pytest.raises(ValueError, match="paired episodes"):
        mcnemar_exact(flynn, other[:5])


def test_evaluation_seeds_are_fixed_shared_and_split_into_shards(default_config):
    config = {**default_config, "evaluation": {**default_config["evaluation"], "episodes": 10}}
    config["evaluation"]["shards"] = 3
    settings = evaluation_settings(config)
    shards = [settings.shard_seeds(k) for k in range(3)]
    assert [s for shard in shards for s in shard] == list(range(1, 11)) == settings.seeds()
    assert [len(s) for s in shards] == [4, 4, 2]
    assert max(settings.seeds()) < 1_000_000_000  # never a DAgger seed
    with pytest.raises(ValueError, match="shard 3 out of range"):
        settings.shard_seeds(3)
    assert settings.condition("blind").vision == "blind"
    config["evaluation"]["shards"] = 11
    with pytest.raises(ValueError, match=r"evaluation\.shards"):
        evaluation_settings(config)


@pytest.mark.parametrize("trials", [2, 7, 30, 300])
def test_the_widest_wilson_interval_is_that_of_half_the_episodes(trials):
    widest = widest_wilson_half_width(trials, 0.95)
    halves = [
        (high - low) / 2
        for low, high in (wilson_interval(k, trials, 0.95) for k in range(trials + 1))
    ]
    assert widest == pytest.approx(max(halves), abs=1e-12)
    # The textbook bound at p = 1/2 (Wilson's is a little narrower): 0.98 / sqrt(n).
    assert widest <= 1.96 * math.sqrt(0.25 / trials)


@pytest.mark.parametrize(("significance", "discordant"), [(0.05, 6), (0.01, 8)])
def test_the_smallest_mcnemar_difference_is_the_fewest_one_sided_wins_that_test_significant(
    significance, discordant
):
    pairs = 30
    assert smallest_mcnemar_difference(pairs, significance) == (discordant / pairs, discordant)

    # The same counts through the table's own test: k wins of one model, none of the other.
    def p_value(wins):
        reference = np.zeros(pairs, dtype=bool)
        reference[:wins] = True
        return mcnemar_exact(reference, np.zeros(pairs, dtype=bool))[0]

    assert p_value(discordant) < significance <= p_value(discordant - 1)
    # Too few episodes: no outcome at all can be significant.
    assert smallest_mcnemar_difference(discordant - 1, significance) is None
