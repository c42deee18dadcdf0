"""Aggregate metrics over training runs (IQM, P(improvement)) and the training curves."""

import json

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from flynn.analysis import runs
from flynn.errors import FlynnError

from ..conftest import STATISTICS

CONFIDENCE = STATISTICS["confidence"]


def _episodes(rates, n=10):
    """rates: {model: (runs, conditions) success rates} -> per-episode rows (n per cell)."""
    conditions = ("checker", "realistic", "left_eye", "right_eye", "blind")
    rows = []
    for model, matrix in rates.items():
        for run, per_condition in enumerate(np.asarray(matrix)):
            for condition, rate in zip(conditions, per_condition, strict=True):
                for seed in range(1, n + 1):
                    rows.append(
                        {
                            "model": model,
                            "training_seed": run,
                            "condition": condition,
                            "seed": seed,
                            "success": seed <= round(rate * n),
                        }
                    )
    return pd.DataFrame(rows)


FLYNN = [[0.9, 0.8, 0.6, 0.6, 0.2], [0.8, 0.7, 0.5, 0.6, 0.1], [0.9, 0.9, 0.7, 0.5, 0.3]]
WORSE = [[0.3, 0.1, 0.1, 0.0, 0.0], [0.4, 0.2, 0.0, 0.1, 0.0], [0.2, 0.1, 0.1, 0.0, 0.0]]


def test_aggregate_metrics_iqm_and_probability_of_improvement():
    metrics = runs.aggregate_metrics(
        _episodes({"flynn": FLYNN, "mobilenet": WORSE}),
        seed=0,
        bootstrap_samples=300,
        confidence=CONFIDENCE,
    ).set_index("model")
    flynn, mobilenet = metrics.loc["flynn"], metrics.loc["mobilenet"]
    assert flynn["runs"] == 3 and flynn["conditions"] == 5
    assert flynn["iqm"] == pytest.approx(stats.trim_mean(np.ravel(FLYNN), 0.25))
    assert flynn["iqm_low"] <= flynn["iqm"] <= flynn["iqm_high"]
    assert np.isnan(flynn["p_improvement"])
    # MobileNet's runs never beat FLYNN's in any condition (blind: 0.0 vs 0.1-0.3).
    assert mobilenet["p_improvement"] == pytest.approx(0.0)
    assert mobilenet["p_improvement_high"] <= 0.1
    assert mobilenet["iqm"] < flynn["iqm_low"]


def test_a_run_without_a_condition_is_an_error():
    episodes = _episodes({"flynn": FLYNN})
    episodes = episodes[~((episodes["training_seed"] == 1) & (episodes["condition"] == "blind"))]
    with pytest.raises(FlynnError, match="flynn has no episodes in blind"):
        runs.aggregate_metrics(episodes, seed=0, bootstrap_samples=10, confidence=CONFIDENCE)


def test_training_curves_read_every_run_in_order(tmp_path):
    logs, validations = [], []
    for run in (0, 1):
        for iteration in (1, 2):
            folder = tmp_path / f"results/models/flynn/seed{run}/iter{iteration}"
            folder.mkdir(parents=True)
            pd.DataFrame({"step": [0, 1, 2], "loss": [1.0, 0.5, 0.25 + run]}).to_parquet(
                folder / "train_log.parquet"
            )
            summary = {
                "model": "flynn",
                "training_seed": run,
                "iteration": iteration,
                "success_after": 0.5 * iteration,
            }
            if iteration == 1:
                summary["success_before"] = 0.0
            (folder / "validation.json").write_text(json.dumps(summary))
            logs.append(folder / "train_log.parquet")
            validations.append(folder / "validation.json")
    # The pairs in any order: each job's validation record says which run and iteration it was.
    loss, validation = runs.read_training_curves(logs[::-1], validations[::-1])
    first = loss[loss["training_seed"] == 0]
    assert list(first["cumulative_step"]) == list(range(6))
    assert list(first["iteration"]) == [1, 1, 1, 2, 2, 2]
    assert loss[loss["training_seed"] == 1]["loss"].iloc[2] == 1.25
    assert list(validation[validation["training_seed"] == 1]["success"]) == [0.0, 0.5, 1.0]
    fig = runs.training_figure(loss, validation)
    assert len(fig.axes) == 2 and len(fig.axes[0].lines) == 2 and len(fig.axes[1].lines) == 2
    with pytest.raises(FlynnError, match="1 training logs against 0 validation records"):
        runs.read_training_curves([tmp_path / "x.parquet"], [])
    (tmp_path / "bare.json").write_text("{}")
    with pytest.raises(FlynnError, match=r"bare\.json: not a training job's validation record"):
        runs.read_training_curves([logs[0]], [tmp_path / "bare.json"])


def test_aggregate_figure_draws_one_point_per_model_and_panel():
    metrics = runs.aggregate_metrics(
        _episodes({"flynn": FLYNN, "mobilenet": WORSE}),
        seed=0,
        bootstrap_samples=50,
        confidence=CONFIDENCE,
    )
    fig = runs.aggregate_figure(metrics)
    # (a) both models; (b) MobileNet only (FLYNN against itself is not drawn).
    assert len(fig.axes[0].containers) == 2 and len(fig.axes[1].containers) == 1


def test_one_run_per_model_gives_points_without_intervals():
    metrics = runs.aggregate_metrics(
        _episodes({"flynn": FLYNN[:1], "mobilenet": WORSE[:1]}),
        seed=0,
        bootstrap_samples=50,
        confidence=CONFIDENCE,
    ).set_index("model")
    assert metrics.loc["flynn", "iqm"] == pytest.approx(stats.trim_mean(FLYNN[0], 0.25))
    assert metrics.loc["mobilenet", "p_improvement"] == pytest.approx(0.0)
    assert metrics[["iqm_low", "iqm_high", "p_improvement_low"]].isna().all().all()
    fig = runs.aggregate_figure(metrics.reset_index())
    assert len(fig.axes[0].containers) == 2
