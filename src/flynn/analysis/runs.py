"""Comparisons over independent training runs: rliable-style aggregate metrics (Agarwal et al.
2021; the rliable library itself does not import under the lock's pandas, see docs/tracking.md) and
the training curves of every model and run.

Aggregate: each training run's success rate per evaluation condition is one score (runs x
conditions per model). The interquartile mean (IQM) of a model's scores with a stratified
bootstrap interval (runs resampled within each condition), and the probability that a run of
the model beats a run of FLYNN on a random condition, P(model > FLYNN), with its interval.
With one run per model the points still read (the IQM of the five condition scores), but a
stratified bootstrap has nothing to resample: the intervals are then NaN (not drawn) rather
than a zero-width interval that would look certain.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # headless; must precede pyplot
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from flynn import roster, seeding
from flynn.analysis.table import CONDITION_LABELS, MODEL_LABELS, REFERENCE_MODEL, ordered
from flynn.errors import FlynnError
from flynn.evaluate.seed_stats import (
    interquartile_mean,
    probability_of_improvement,
    probability_of_improvement_interval,
    stratified_bootstrap_interval,
)
from flynn.io import read_json, read_parquet

MODEL_COLOURS = {model.name: model.colour for model in roster.ROSTER}


def success_scores(episodes: pd.DataFrame, model: str, conditions: Sequence[str]) -> np.ndarray:
    """(runs, conditions) success rate of each training run of ``model`` in each condition,
    runs in ascending training seed. A (run, condition) without episodes is an error."""
    rows = episodes[episodes["model"] == model]
    if "training_seed" not in rows:
        rows = rows.assign(training_seed=0)
    rates = rows.groupby(["training_seed", "condition"])["success"].mean().unstack("condition")
    missing = [c for c in conditions if c not in rates.columns or rates[c].isna().any()]
    if missing:
        raise FlynnError(f"aggregate: {model} has no episodes in {', '.join(missing)} for a run")
    return rates[list(conditions)].sort_index().to_numpy(dtype=np.float64)


def aggregate_metrics(
    episodes: pd.DataFrame, *, seed: int, bootstrap_samples: int, confidence: float
) -> pd.DataFrame:
    """One row per model: runs, IQM of the success rates with its stratified-bootstrap
    interval, and P(model > FLYNN) with its interval (NaN for FLYNN itself or without it)."""
    conditions = ordered(episodes["condition"], CONDITION_LABELS)
    models = ordered(episodes["model"], MODEL_LABELS)
    scores = {model: success_scores(episodes, model, conditions) for model in models}
    reference = scores.get(REFERENCE_MODEL)
    rows = []
    for index, model in enumerate(models):
        own = scores[model]
        low, high = (
            stratified_bootstrap_interval(
                own,
                interquartile_mean,
                seeding.rng(seed, "aggregate_iqm", index),
                bootstrap_samples,
                confidence,
            )
            if own.shape[0] > 1
            else (np.nan, np.nan)
        )
        row = {
            "model": model,
            "runs": own.shape[0],
            "conditions": len(conditions),
            "iqm": interquartile_mean(own),
            "iqm_low": low,
            "iqm_high": high,
            "p_improvement": np.nan,
            "p_improvement_low": np.nan,
            "p_improvement_high": np.nan,
        }
        if reference is not None and model != REFERENCE_MODEL:
            row["p_improvement"] = probability_of_improvement(own, reference)
        if (
            reference is not None
            and model != REFERENCE_MODEL
            and min(own.shape[0], reference.shape[0]) > 1
        ):
            row["p_improvement_low"], row["p_improvement_high"] = (
                probability_of_improvement_interval(
                    own,
                    reference,
                    seeding.rng(seed, "aggregate_improvement", index),
                    bootstrap_samples,
                    confidence,
                )
            )
        rows.append(row)
    return pd.DataFrame(rows)


def aggregate_figure(metrics: pd.DataFrame) -> plt.Figure:
    """(a) IQM of the success rate per model, (b) P(model > FLYNN); points with intervals.

    metrics: rows of :func:`aggregate_metrics`."""
    fig, (left, right) = plt.subplots(1, 2, figsize=(8, 0.6 * len(metrics) + 1.6), sharey=True)
    y = np.arange(len(metrics))[::-1]
    colours = [MODEL_COLOURS.get(m, "0.4") for m in metrics["model"]]
    for ax, key, title in (
        (left, "iqm", "(a) IQM of the success rate"),
        (right, "p_improvement", f"(b) P(model > {MODEL_LABELS[REFERENCE_MODEL]})"),
    ):
        shown = metrics[key].notna().to_numpy()
        values = metrics[key].to_numpy(np.float64)
        errors = np.nan_to_num(  # no interval (one run): the point alone
            np.vstack(
                [
                    values - metrics[f"{key}_low"].to_numpy(np.float64),
                    metrics[f"{key}_high"].to_numpy(np.float64) - values,
                ]
            )
        )
        for k in np.flatnonzero(shown):
            ax.errorbar(
                values[k], y[k], xerr=errors[:, k : k + 1], fmt="o", color=colours[k], capsize=3
            )
        ax.set_xlim(-0.02, 1.02)
        ax.set_title(title, loc="left", fontsize=9)
        ax.grid(axis="x", lw=0.3, alpha=0.6)
    right.axvline(0.5, color="0.4", ls="--", lw=0.8)
    left.set_yticks(y, [MODEL_LABELS.get(m, m) for m in metrics["model"]])
    runs = sorted(set(metrics["runs"]))
    fig.suptitle(
        f"{'/'.join(map(str, runs))} training run(s) per model, "
        f"{int(metrics['conditions'].max())} conditions",
        fontsize=8,
    )
    fig.tight_layout()
    return fig


def read_training_curves(
    train_logs: Sequence[str | Path], validations: Sequence[str | Path]
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(losses, validation) of every model, training run and iteration.

    losses: model, training_seed, iteration, step, loss, cumulative step over the iterations.
    validation: model, training_seed, iteration, held-out success rate after the iteration
    (before training, iteration 0, where it was measured). ``train_logs[i]`` and
    ``validations[i]`` are one training job's files; which model, run and iteration that was
    is read from its validation record, which the job wrote."""
    if len(train_logs) != len(validations):
        raise FlynnError(
            f"training curves: {len(train_logs)} training logs against {len(validations)} "
            "validation records (expected one of each per training job)"
        )
    losses, rows = [], []
    for train_log, path in zip(train_logs, validations, strict=True):
        summary = read_json(path)
        try:
            model, run, iteration = (
                str(summary["model"]),
                int(summary["training_seed"]),
                int(summary["iteration"]),
            )
        except (KeyError, TypeError, ValueError):
            raise FlynnError(
                f"{path}: not a training job's validation record (expected model, "
                "training_seed and iteration)"
            ) from None
        log = read_parquet(train_log, "training log (parquet)", columns=["step", "loss"])
        losses.append(log.assign(model=model, training_seed=run, iteration=iteration))
        if iteration == 1 and summary.get("success_before") is not None:
            rows.append((model, run, 0, summary["success_before"]))
        rows.append((model, run, iteration, summary.get("success_after")))
    loss = pd.concat(losses, ignore_index=True) if losses else pd.DataFrame()
    if not loss.empty:
        loss = loss.sort_values(["model", "training_seed", "iteration", "step"], ignore_index=True)
        loss["cumulative_step"] = loss.groupby(["model", "training_seed"]).cumcount()
    validation = pd.DataFrame(rows, columns=["model", "training_seed", "iteration", "success"])
    return loss, validation.sort_values(["model", "training_seed", "iteration"], ignore_index=True)


def training_figure(
    loss: pd.DataFrame, validation: pd.DataFrame, model_labels: Mapping[str, str] = MODEL_LABELS
) -> plt.Figure:
    """(a) training loss per step over the DAgger iterations, (b) held-out success per
    iteration; one colour per model, one line per training run."""
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7, 7))
    for (model, run), curve in loss.groupby(["model", "training_seed"], sort=True):
        first = run == loss.loc[loss["model"] == model, "training_seed"].min()
        top.plot(
            curve["cumulative_step"],
            curve["loss"],
            lw=0.8,
            alpha=0.8,
            color=MODEL_COLOURS.get(model, "0.4"),
            label=model_labels.get(model, model) if first else None,
        )
    top.set_yscale("log")
    top.set_xlabel("training step (all DAgger iterations)")
    top.set_ylabel("loss")
    top.set_title("(a) training loss", loc="left", fontsize=9)
    top.legend(fontsize=7, frameon=False)
    for (model, _), curve in validation.dropna().groupby(["model", "training_seed"], sort=True):
        bottom.plot(
            curve["iteration"],
            100 * curve["success"].astype(float),
            "o-",
            lw=1,
            alpha=0.8,
            color=MODEL_COLOURS.get(model, "0.4"),
        )
    bottom.set_xlabel("DAgger iteration (0: before training)")
    bottom.set_ylabel("held-out success (%)")
    bottom.set_ylim(-3, 103)
    bottom.set_title("(b) held-out validation after each iteration", loc="left", fontsize=9)
    for ax in (top, bottom):
        ax.grid(lw=0.3, alpha=0.6)
    fig.tight_layout()
    return fig
