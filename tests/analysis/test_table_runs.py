"""Table 1 over several independent training runs: means over runs, two-level intervals,
pooled McNemar with Holm's correction, and the single-run table unchanged."""

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from flynn.analysis.results import largest_run_spread, table_caption
from flynn.analysis.table import render_latex, summarise, summarise_runs, training_seeds
from flynn.evaluate.stats import mcnemar_exact

from ..conftest import STATISTICS

EPISODES = 20
# (condition, model) -> successes in each of three training runs (episodes 1..k succeed).
RUNS = {
    ("checker", "flynn"): (18, 16, 17),
    ("checker", "mobilenet"): (4, 12, 8),
    ("blind", "flynn"): (2, 3, 1),
    ("blind", "mobilenet"): (2, 2, 3),
}


def _episodes(runs=RUNS, n=EPISODES):
    rows = []
    for (condition, model), per_run in runs.items():
        for training_seed, solved in enumerate(per_run):
            for seed in range(1, n + 1):
                # Different episodes fail in different runs (shifted by the run).
                success = (seed + 3 * training_seed) % n < solved
                rows.append(
                    {
                        "model": model,
                        "training_seed": training_seed,
                        "condition": condition,
                        "seed": seed,
                        "success": success,
                        "spl": 0.8 if success else 0.0,
                        "duration_s": 5.0 + training_seed if success else 12.0,
                        "collisions": training_seed,
                    }
                )
    return pd.DataFrame(rows)


def test_one_run_gives_the_single_run_table():
    one = _episodes({k: v[:1] for k, v in RUNS.items()})
    table, per_run = summarise_runs(one, seed=0, bootstrap_samples=200, **STATISTICS)
    pd.testing.assert_frame_equal(
        table, summarise(one, seed=0, bootstrap_samples=200, **STATISTICS)
    )
    assert list(per_run["training_seed"]) == [0] * 4
    # Files written before training runs existed have no training_seed column: run 0.
    legacy = one.drop(columns="training_seed")
    assert training_seeds(legacy) == [0]
    pd.testing.assert_frame_equal(
        summarise_runs(legacy, seed=0, bootstrap_samples=200, **STATISTICS)[0], table
    )


def test_a_model_of_fewer_runs_is_averaged_over_its_own_and_paired_on_the_shared_ones():
    # MobileNet trained once (run 0) beside FLYNN's three runs.
    uneven = _episodes()
    uneven = uneven[(uneven["model"] == "flynn") | (uneven["training_seed"] == 0)]
    table, per_run = summarise_runs(uneven, seed=0, bootstrap_samples=200, **STATISTICS)
    assert len(per_run) == 3 * 2 + 2
    rows = table.set_index(["condition", "model"])
    mobilenet, flynn = rows.loc[("checker", "mobilenet")], rows.loc[("checker", "flynn")]
    assert mobilenet["runs"] == 1 and flynn["runs"] == 3
    assert mobilenet["success_rate"] == pytest.approx(4 / EPISODES)
    assert mobilenet["successes"] == 4 and mobilenet["episodes_total"] == EPISODES
    assert np.isnan(mobilenet["success_std"]) and flynn["success_std"] > 0
    assert mobilenet["success_low"] < 4 / EPISODES < mobilenet["success_high"]
    # The McNemar test pairs run 0 of both: the discordant episodes of that run only.
    both = uneven[(uneven["training_seed"] == 0) & (uneven["condition"] == "checker")]
    ours = both[both["model"] == "mobilenet"].sort_values("seed")["success"].to_numpy()
    theirs = both[both["model"] == "flynn"].sort_values("seed")["success"].to_numpy()
    assert mobilenet["only_flynn"] == int((theirs & ~ours).sum())
    assert mobilenet["only_model"] == int((~theirs & ours).sum())
    latex = render_latex(table, caption="c", near_zero_success=0.05, significance=0.05)
    mobilenet_line = next(line for line in latex.splitlines() if "MobileNet" in line)
    assert "MobileNet & 20.0$^{*}$ & 0.16 &" in mobilenet_line
    assert r"$\pm$" not in mobilenet_line
    assert r"$\pm$" in next(line for line in latex.splitlines() if "& FLYNN &" in line)
    caption = table_caption({}, EPISODES, {"flynn": 3, "mobilenet": 1}, ["flynn", "mobilenet"])
    assert "runs per model: FLYNN 3, MobileNet 1" in caption
    assert "none for a model of one run" in caption


def test_several_runs_average_over_runs_with_run_level_spread():
    table, per_run = summarise_runs(_episodes(), seed=0, bootstrap_samples=400, **STATISTICS)
    assert len(per_run) == 12 and sorted(per_run["training_seed"].unique()) == [0, 1, 2]
    row = table.set_index(["condition", "model"]).loc[("checker", "mobilenet")]
    rates = np.array([4, 12, 8]) / EPISODES
    assert row["runs"] == 3 and row["episodes"] == EPISODES and row["successes"] == 24
    assert row["success_rate"] == pytest.approx(rates.mean())
    assert row["success_std"] == pytest.approx(rates.std(ddof=1))
    assert row["success_low"] < rates.mean() < row["success_high"]
    # The run-to-run spread widens the interval beyond what 60 pooled episodes would give.
    pooled = summarise(
        _episodes().assign(seed=lambda f: f["seed"] + 100 * f["training_seed"]),
        seed=0,
        bootstrap_samples=400,
        **STATISTICS,
    ).set_index(["condition", "model"])
    width = row["success_high"] - row["success_low"]
    pooled_row = pooled.loc[("checker", "mobilenet")]
    assert width > 1.2 * (pooled_row["success_high"] - pooled_row["success_low"])
    # Durations: per-run means of 5, 6, 7 s on successes (plus 12 s failures) averaged.
    durations = [np.mean([5.0 + k] * s + [12.0] * (EPISODES - s)) for k, s in enumerate((4, 12, 8))]
    assert row["duration_mean"] == pytest.approx(np.mean(durations))
    assert row["duration_std"] == pytest.approx(np.std(durations, ddof=1))
    assert row["collisions_mean"] == pytest.approx(1.0)
    assert pooled.loc[("checker", "mobilenet"), "episodes"] == 3 * EPISODES


def test_runs_are_compared_on_clustered_pairs_with_holm():
    episodes = _episodes()
    table, per_run = summarise_runs(episodes, seed=0, bootstrap_samples=100, **STATISTICS)
    row = table.set_index(["condition", "model"]).loc[("checker", "mobilenet")]

    def pick(model, run):
        rows = episodes[
            (episodes["model"] == model)
            & (episodes["condition"] == "checker")
            & (episodes["training_seed"] == run)
        ]
        return rows.sort_values("seed")["success"].to_numpy()

    ours = np.array([pick("mobilenet", run) for run in range(3)])
    theirs = np.array([pick("flynn", run) for run in range(3)])
    # Durkalski's clustered McNemar by hand: per episode, pairs only FLYNN / only MobileNet won.
    b, c = (theirs & ~ours).sum(axis=0), (~theirs & ours).sum(axis=0)
    statistic = (b - c).sum() ** 2 / ((b - c) ** 2).sum()
    assert row["mcnemar_p"] == pytest.approx(stats.chi2.sf(statistic, 1))
    assert (row["only_flynn"], row["only_model"]) == (b.sum(), c.sum())
    # Clustering matters: the pooled exact test, which takes the 60 pairs as independent, is
    # far more confident.
    assert mcnemar_exact(theirs.ravel(), ours.ravel())[0] < row["mcnemar_p"] / 100
    tests = table["mcnemar_p"].dropna()
    assert len(tests) == 2  # FLYNN is not tested against itself
    low, high = sorted(tests)
    expected = {low: min(1.0, 2 * low), high: max(min(1.0, 2 * low), high)}
    assert row["mcnemar_p_holm"] == pytest.approx(expected[row["mcnemar_p"]])
    assert bool(row["differs"]) == (row["mcnemar_p_holm"] < 0.05)
    assert pd.isna(table.set_index(["condition", "model"]).loc[("checker", "flynn"), "mcnemar_p"])
    # The per-run rows keep their own, uncorrected test against FLYNN's run of the same seed.
    assert "mcnemar_p_holm" not in per_run


def test_latex_and_caption_say_what_several_runs_mean():
    table, _ = summarise_runs(_episodes(), seed=0, bootstrap_samples=100, **STATISTICS)
    latex = render_latex(table, caption="c", near_zero_success=0.05, significance=0.05)
    assert "Holm-corrected over the table's 2 tests" in latex and "episodes as clusters" in latex
    single, _ = summarise_runs(
        _episodes({k: v[:1] for k, v in RUNS.items()}), seed=0, bootstrap_samples=100, **STATISTICS
    )
    assert "Holm" not in render_latex(
        single, caption="c", near_zero_success=0.05, significance=0.05
    )
    stamp = {"preset": "seeds", "connectome_source": "synthetic", "commit": "abc"}
    assert "each of 3 independently trained runs" in table_caption(stamp, 20, 3)
    assert "standard deviation across runs" in table_caption(stamp, 20, 3)
    assert "Mean$\\pm$std." in table_caption(stamp, 20, 1)


def test_the_caption_says_how_far_training_runs_spread():
    table, _ = summarise_runs(_episodes(), seed=0, bootstrap_samples=100, **STATISTICS)
    cells = table.set_index(["condition", "model"])
    assert (
        cells.loc[("checker", "mobilenet"), ["success_run_min", "success_run_max"]]
    ).tolist() == [
        0.2,
        0.6,
    ]
    widest = largest_run_spread(table)
    assert widest == {"condition": "checker", "model": "mobilenet", "low": 0.2, "high": 0.6}
    stamp = {"preset": "seeds", "connectome_source": "synthetic", "commit": "abc"}
    caption = table_caption(stamp, 20, 3, run_spread=widest)
    assert (
        "Across the 3 training runs a cell's success differed by up to 40 points (MobileNet, "
        "Checkerboard, full vision: 20-60\\,\\%)" in caption
    )
    # One run: the caption says what it cannot show, and the table has no run range.
    single, _ = summarise_runs(
        _episodes({k: v[:1] for k, v in RUNS.items()}), seed=0, bootstrap_samples=100, **STATISTICS
    )
    assert largest_run_spread(single) is None
    assert "Each row is one training run" in table_caption(stamp, 20, 1)
    assert "Each row is one training run" not in caption
