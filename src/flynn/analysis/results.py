"""From evaluation files to Table 1 and the figures (what the workflow's last rules call)."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from flynn import roster, seeding
from flynn.analysis import figures, pca, runs
from flynn.analysis.table import (
    MODEL_LABELS,
    PLAIN_CONDITION_LABELS,
    REFERENCE_MODEL,
    ordered,
    render_latex,
    runs_per_model,
    summarise_runs,
)
from flynn.env.conditions import VISION_STUDY
from flynn.errors import FlynnError
from flynn.evaluate.frames import read_frames
from flynn.evaluate.settings import EvaluationSettings
from flynn.evaluate.stats import smallest_mcnemar_difference, widest_wilson_half_width
from flynn.io import atomic_path, read_json, reading, write_json, write_text
from flynn.provenance import figure_metadata

SOURCE_LABELS = {
    "synthetic": "synthetic FAFB-format connectome (not biological data)",
    "flywire": "FlyWire FAFB v783 connectome",
}


# Models beyond the paper's comparison, and what the caption says about each.
CONTROL_SENTENCES = {
    model.name: f"{model.label}: {model.caption_note} "
    for model in roster.ROSTER
    if model.caption_note
}


def table_caption(
    stamp: Mapping[str, Any],
    episodes_per_condition: int,
    training_runs: int | Mapping[str, int] = 1,
    models: Sequence[str] = (),
    confidence: float = 0.95,
    significance: float = 0.05,
    vision_use: Mapping[str, float] | None = None,
    no_vision_use_below: float = 0.05,
    run_spread: Mapping[str, Any] | None = None,
    checker_success: Mapping[str, float] | None = None,
) -> str:
    """The caption: what was compared (controls beyond the paper among ``models`` named), what
    each model trained on (``stamp["budgets"]``: chunks per iteration per family), which models
    are below parity (``checker_success``: checkerboard success rate per model), which
    models do not use vision (``vision_use`` on the checkerboard per model), what the
    episode count can resolve, how far training runs spread (``run_spread``, from
    :func:`largest_run_spread`), and which preset, connectome and commit made it.
    ``training_runs``: the runs of every model, or each model's where they differ."""
    source = SOURCE_LABELS.get(stamp.get("connectome_source", ""), stamp.get("connectome_source"))
    by_model = dict(training_runs) if isinstance(training_runs, Mapping) else {}
    distinct = set(by_model.values())
    most = max(distinct) if by_model else int(training_runs)  # type: ignore[arg-type]
    if most == 1:
        counts, spread = f"$n={episodes_per_condition}$ per condition", "Mean$\\pm$std. "
    else:
        if len(distinct) > 1:
            each = ", ".join(
                f"{MODEL_LABELS.get(m, m)} {by_model[m]}" for m in ordered(by_model, MODEL_LABELS)
            )
            counts = (
                f"$n={episodes_per_condition}$ per condition for each independently trained "
                f"run (runs per model: {each})"
            )
        else:
            counts = (
                f"$n={episodes_per_condition}$ per condition for each of {most} "
                "independently trained runs of every model"
            )
        single = "none for a model of one run; " if 1 in distinct else ""
        spread = (
            "Mean over the training runs$\\pm$standard deviation across runs "
            f"({single}every run's rows in table1\\_seeds.csv); $^{{*}}$: McNemar test over the "
            "(training run, episode) pairs with episodes as clusters, Holm-corrected. "
        )
    return (
        "Model performance comparisons across environment textures and vision conditions "
        f"(number of episodes {counts}; best values in bold). "
        "The full-vision rows use the checkerboard (training) and realistic-texture (OOD; "
        "open textures substituting for the authors' photographs) environments; the partial- "
        "and total-vision-loss conditions use the checkerboard "
        "environment with the indicated camera(s) disabled. "
        + "".join(
            CONTROL_SENTENCES[m] for m in ordered(models, MODEL_LABELS) if m in CONTROL_SENTENCES
        )
        + cnn_sentence(stamp.get("cnn_init"), models)
        + budget_sentence(stamp.get("budgets") or {}, models)
        + parity_sentence(checker_success or {})
        + vision_sentence(vision_use or {}, no_vision_use_below)
        + precision_sentence(episodes_per_condition, confidence, significance)
        + runs_sentence(most, run_spread)
        + spread
        + f"{run_phrase(stamp)}, {source}, "
        f"commit \\texttt{{{stamp.get('commit', 'unknown')[:12]}}}. "
        + protocol_sentence(stamp.get("protocol_deviations"))
    )


def controls_caption(stamp: Mapping[str, Any], controls: Sequence[str]) -> str:
    """The caption of the controls' table: what each control beyond the paper is, that FLYNN's
    rows are Table 1's, and which preset, connectome and commit made it ("" without
    controls)."""
    if not controls:
        return ""
    source = SOURCE_LABELS.get(stamp.get("connectome_source", ""), stamp.get("connectome_source"))
    return (
        "Controls beyond the paper beside FLYNN, on the same episodes and conditions as "
        "Table~\\ref{tab:performance}. "
        + "".join(CONTROL_SENTENCES[m] for m in ordered(controls, MODEL_LABELS))
        + budget_sentence(stamp.get("budgets") or {}, [REFERENCE_MODEL, *controls])
        + f"{run_phrase(stamp)}, {source}, "
        f"commit \\texttt{{{stamp.get('commit', 'unknown')[:12]}}}."
    )


def run_phrase(stamp: Mapping[str, Any]) -> str:
    """How a caption names the run that made it: its preset, and its name where it is a named
    run (flynn.variants)."""
    phrase = f"Preset \\texttt{{{stamp.get('preset', '')}}}"
    run = stamp.get("run", "default")
    return phrase if run == "default" else f"{phrase}, run \\texttt{{{run}}}"


def stamp_comment(what: str, stamp: Mapping[str, Any]) -> str:
    """The header comment of a LaTeX file: what it is, and the run that made it."""
    return (
        f"flynn {what}; commit {stamp.get('commit')}; config sha256 {stamp.get('config_sha256')}"
        f"; preset {stamp.get('preset')}; run {stamp.get('run', 'default')}; connectome "
        f"{stamp.get('connectome_source')}"
    )


# Parity: a model's checkerboard success within this many percentage points of the best
# model's. The learning curves choose the default budget by it (benchmarks/learning_curves.py),
# and Table 1's caption names the models below it.
PARITY_POINTS = 15.0


def models_below_parity(success: Mapping[str, float], points: float = PARITY_POINTS) -> list[str]:
    """The models whose success rate (0-1) is more than ``points`` percentage points below the
    best model's, in ``success``'s order."""
    if not success:
        return []
    best = max(success.values())
    return [model for model, rate in success.items() if best - rate > points / 100 + 1e-12]


def parity_sentence(checker_success: Mapping[str, float], points: float = PARITY_POINTS) -> str:
    """The caption's word on the models below parity on the checkerboard (``checker_success``:
    success rate per model), where training budgets alone may explain the gap."""
    below = models_below_parity(checker_success, points)
    if not below:
        return ""
    labels = [MODEL_LABELS.get(m, m) for m in ordered(below, MODEL_LABELS)]
    verb, their = ("is", "its") if len(labels) == 1 else ("are", "their")
    return (
        f"{_listed(labels)} {verb} below parity on the checkerboard (more than {points:g} "
        f"points under the best model's success), so at this budget {their} rows may say as "
        "much about training as about the model. "
    )


def budget_sentence(budgets: Mapping[str, int], models: Sequence[str]) -> str:
    """What the caption says about training: the chunks per DAgger iteration that every model
    among ``models`` trained on, or each one's where the families' ``budgets`` differ."""
    trained = [m for m in ordered(models, MODEL_LABELS) if roster.family(m) in budgets]
    by_budget: dict[int, list[str]] = {}
    for model in trained:
        by_budget.setdefault(int(budgets[roster.family(model)]), []).append(MODEL_LABELS[model])
    if not by_budget:
        return ""
    if len(by_budget) == 1:
        (chunks,) = by_budget
        return f"Every model trained on {chunks:,} chunks per DAgger iteration. "
    parts = [
        f"{_listed(labels)} on {chunks:,}"
        for chunks, labels in sorted(by_budget.items(), reverse=True)
    ]
    return (
        f"Training budgets differ: {'; '.join(parts)} chunks per DAgger iteration, so rows of "
        "models trained on fewer chunks do not compare like with like. "
    )


def vision_sentence(vision_use: Mapping[str, float], below: float) -> str:
    """The caption's flag on models whose checkerboard ``vision_use`` is under ``below``: their
    commands hardly change when both eyes are blanked, so their vision rows say nothing about
    robustness to losing sight."""
    blind = [
        m
        for m in ordered(list(vision_use), MODEL_LABELS)
        if not math.isnan(vision_use[m]) and vision_use[m] < below
    ]
    if not blind:
        return ""
    values = ", ".join(f"{MODEL_LABELS[m]} {vision_use[m]:.2f}" for m in blind)
    verb, whose = ("does", "its") if len(blind) == 1 else ("do", "their")
    return (
        f"{_listed([MODEL_LABELS[m] for m in blind])} {verb} not use vision (blanking both eyes "
        f"changes the checkerboard command by under {below * 100:.0f}\\,\\%: {values}), so "
        f"{whose} vision-loss rows do not measure robustness. "
    )


def _listed(labels: Sequence[str]) -> str:
    return labels[0] if len(labels) == 1 else ", ".join(labels[:-1]) + " and " + labels[-1]


def precision_sentence(episodes: int, confidence: float, significance: float) -> str:
    """What ``episodes`` per condition can resolve: the widest interval of a success rate, and
    the smallest difference the exact McNemar test on those episodes can call significant."""
    half_width = widest_wilson_half_width(episodes, confidence)
    smallest = smallest_mcnemar_difference(episodes, significance)
    test = (
        f"an exact McNemar test on them calls no difference below {smallest[0] * 100:.0f} "
        f"points significant ({smallest[1]} episodes solved by one model only)"
        if smallest
        else "no difference between two models can be significant at this $n$"
    )
    return (
        f"With $n={episodes}$ episodes a condition, a success rate's "
        f"{confidence * 100:.0f}\\,\\% interval spans up to "
        f"$\\pm${half_width * 100:.0f} points, and {test}. "
    )


def largest_run_spread(summary: pd.DataFrame) -> dict[str, Any] | None:
    """The (condition, model) cell whose training runs differ most in success: its condition,
    model, lowest and highest run; None for a single-run summary."""
    if "success_run_min" not in summary or summary.empty:
        return None
    spread = summary["success_run_max"] - summary["success_run_min"]
    row = summary.loc[spread.idxmax()]
    return {
        "condition": row["condition"],
        "model": row["model"],
        "low": float(row["success_run_min"]),
        "high": float(row["success_run_max"]),
    }


def runs_sentence(training_runs: int, run_spread: Mapping[str, Any] | None) -> str:
    """What one training run hides: said for a single run, measured for several."""
    if training_runs == 1 or not run_spread:
        return "Each row is one training run; another run can differ by more than the interval. "
    points = (run_spread["high"] - run_spread["low"]) * 100
    where = (
        f"{MODEL_LABELS.get(run_spread['model'], run_spread['model'])}, "
        f"{PLAIN_CONDITION_LABELS.get(run_spread['condition'], run_spread['condition'])}"
    )
    return (
        f"Across the {training_runs} training runs a cell's success differed by up to "
        f"{points:.0f} points ({where}: {run_spread['low'] * 100:.0f}-"
        f"{run_spread['high'] * 100:.0f}\\,\\%). "
    )


def cnn_sentence(initialisation: str | None, models: Sequence[str]) -> str:
    """What the caption says about how the CNN baselines among ``models`` started (the
    paper's started from ImageNet weights)."""
    connectome = roster.wired_models()
    cnns = [MODEL_LABELS[m] for m in ordered(models, MODEL_LABELS) if m not in connectome]
    if initialisation != "random" or not cnns:
        return ""
    return (
        f"{' and '.join(cnns)} start from random weights (the paper's from ImageNet "
        "weights, not available to this run). "
    )


def protocol_sentence(deviations: Mapping[str, Sequence[str]] | Sequence[str] | None) -> str:
    """What the caption says about the paper's protocol (``flynn protocol`` lists it):
    ``deviations`` holds the keys this preset changes (``preset``) and the deliberate
    deviations the protocol gives reasons for (``deliberate``); a plain list is the preset's."""
    if deviations is None:
        return ""
    if isinstance(deviations, Mapping):
        preset, chosen = list(deviations.get("preset", [])), list(deviations.get("deliberate", []))
    else:
        preset, chosen = list(deviations), []
    deliberate = f"{len(chosen)} deliberate deviation{'s' if len(chosen) != 1 else ''}"
    if not preset and not chosen:
        return "Every value of the paper's protocol is followed (\\texttt{flynn protocol})."
    if not preset:
        return f"{deliberate} from the paper's protocol (\\texttt{{flynn protocol}} lists them)."
    values = (
        "1 value of the paper's protocol differs"
        if len(preset) == 1
        else f"{len(preset)} values of the paper's protocol differ"
    )
    return (
        f"{values} in this preset"
        + (f", besides {deliberate}" if chosen else "")
        + "; \\texttt{flynn protocol} lists them."
    )


def build_table1(
    episode_files: Sequence[str | Path],
    settings: EvaluationSettings,
    stamp: Mapping[str, str],
    out_tex: str | Path,
    out_csv: str | Path,
    out_seeds_csv: str | Path,
) -> pd.DataFrame:
    """Summaries of every (condition, model) to CSV (over all training runs) and of every
    training run alone (``out_seeds_csv``), and the LaTeX table; returns the summary."""
    episodes = read_frames(episode_files)
    if episodes.empty:
        raise FlynnError("table1: no evaluation episodes among the inputs")
    episodes = with_authors_spl(episodes)
    summary, per_run = summarise_runs(
        episodes,
        seed=settings.seed,
        bootstrap_samples=settings.bootstrap_samples,
        confidence=settings.confidence,
        significance=settings.significance,
    )
    counts = summary["episodes"].unique()
    checker = summary[summary["condition"] == "checker"]
    models = list(summary["model"].unique())
    paper_models = [m for m in models if roster.by_name(m).in_paper]
    caption = table_caption(
        stamp,
        int(counts.max()),
        runs_per_model(episodes),
        paper_models,
        confidence=settings.confidence,
        significance=settings.significance,
        vision_use=dict(zip(checker["model"], checker["vision_use"], strict=True)),
        no_vision_use_below=settings.no_vision_use_below,
        run_spread=largest_run_spread(summary),
        checker_success={
            model: rate
            for model, rate in zip(checker["model"], checker["success_rate"], strict=True)
            if model in paper_models
        },
    )
    comment = stamp_comment("Table 1", stamp)
    latex = render_latex(
        summary,
        caption=caption,
        near_zero_success=settings.near_zero_success,
        significance=settings.significance,
        header_comment=comment,
        controls_caption=controls_caption(stamp, [m for m in models if m not in paper_models]),
    )
    with atomic_path(out_csv) as temp:
        summary.to_csv(temp, index=False, float_format="%.6g")
    with atomic_path(out_seeds_csv) as temp:
        per_run.to_csv(temp, index=False, float_format="%.6g")
    write_text(out_tex, latex)
    return summary


def build_variants_table(
    episode_files: Sequence[str | Path],
    stamp: Mapping[str, str],
    out_tex: str | Path,
    out_csv: str | Path,
    *,
    confidence: float,
    significance: float,
) -> pd.DataFrame:
    """results/controls.csv and .tex: every variant beside its base model and FLYNN
    (flynn.analysis.controls); returns the summary."""
    from flynn.analysis import controls

    episodes = read_frames(episode_files)
    summary = controls.summarise_variants(
        episodes, confidence=confidence, significance=significance
    )
    latex = controls.render_latex(
        summary,
        caption=controls.caption(summary, run_phrase(stamp), stamp.get("commit", "unknown")),
        significance=significance,
        header_comment=stamp_comment("variants' table", stamp),
    )
    with atomic_path(out_csv) as temp:
        summary.to_csv(temp, index=False, float_format="%.6g")
    write_text(out_tex, latex)
    return summary


def with_authors_spl(episodes: pd.DataFrame) -> pd.DataFrame:
    """``episodes`` with ``optimal_length_authors`` and ``spl_authors``: SPL with the authors'
    L* (flynn.env.grid_path), one A* per layout, so the paper's SPL values compare like with
    like; ``spl`` stays the exact one."""
    from flynn.env.arena import sample_layout
    from flynn.env.grid_path import authors_optimal_length
    from flynn.evaluate.metrics import spl

    lengths = {}
    for seed in sorted(episodes["seed"].unique()):
        layout = sample_layout(int(seed))
        lengths[seed] = authors_optimal_length(layout.start, layout.goal, layout.obstacles)
    optimal = episodes["seed"].map(lengths).to_numpy(dtype=np.float64)
    scores = [
        spl(bool(success), length, float(path))
        for success, length, path in zip(
            episodes["success"], optimal, episodes["path_length"], strict=True
        )
    ]
    return episodes.assign(optimal_length_authors=optimal, spl_authors=scores)


def build_aggregate(
    episode_files: Sequence[str | Path],
    settings: EvaluationSettings,
    stamp: Mapping[str, str],
    out_pdf: str | Path,
    out_png: str | Path,
    out_csv: str | Path,
) -> pd.DataFrame:
    """The aggregate comparison over training runs (flynn.analysis.runs): its numbers to CSV
    and the figure; returns the numbers."""
    episodes = read_frames(episode_files)
    if episodes.empty:
        raise FlynnError("aggregate: no evaluation episodes among the inputs")
    metrics = runs.aggregate_metrics(
        episodes,
        seed=settings.seed,
        bootstrap_samples=settings.bootstrap_samples,
        confidence=settings.confidence,
    )
    with atomic_path(out_csv) as temp:
        metrics.to_csv(temp, index=False, float_format="%.6g")
    fig = runs.aggregate_figure(metrics)
    figures.save_pdf_png(fig, out_pdf, out_png, figure_metadata(stamp, "FLYNN aggregate"))
    return metrics


def build_training_figure(
    train_logs: Sequence[str | Path],
    validations: Sequence[str | Path],
    stamp: Mapping[str, str],
    out_pdf: str | Path,
    out_png: str | Path,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Training curves of every model and run; returns (losses, validation)."""
    loss, validation = runs.read_training_curves(train_logs, validations)
    fig = runs.training_figure(loss, validation)
    figures.save_pdf_png(fig, out_pdf, out_png, figure_metadata(stamp, "FLYNN training"))
    return loss, validation


def build_performance_figure(
    table_csv: str | Path, stamp: Mapping[str, str], out_pdf: str | Path, out_png: str | Path
) -> None:
    """Fig. 6 from table1.csv (so the bars and the table cannot disagree)."""
    with reading(table_csv, "Table 1 (csv)"):
        summary = pd.read_csv(table_csv)
    fig = figures.performance_figure(summary, MODEL_LABELS, PLAIN_CONDITION_LABELS)
    figures.save_pdf_png(fig, out_pdf, out_png, figure_metadata(stamp, "FLYNN Fig. 6"))


def _first_seeds(episodes: pd.DataFrame, count: int, prefer: pd.Series | None = None) -> list[int]:
    """``count`` layout seeds in ascending order, those where ``prefer`` holds first."""
    seeds = sorted(episodes["seed"].unique())
    if prefer is not None:
        good = set(episodes.loc[prefer, "seed"])
        seeds = [s for s in seeds if s in good] + [s for s in seeds if s not in good]
    return [int(s) for s in seeds[:count]]


# Fig. 4's three cases, as the paper's panels (a)-(c) show them: a success without a collision,
# a success after exactly one collision (the Z-shaped recovery), a failure with several.
FIG4_CASES = {
    "success, no collision": lambda success, collisions: success & (collisions == 0),
    "success after one collision": lambda success, collisions: success & (collisions == 1),
    "failure, 2 or more collisions": lambda success, collisions: ~success & (collisions >= 2),
}


def fig4_cases(episodes: pd.DataFrame) -> dict[str, tuple[int | None, int]]:
    """{case: (the lowest layout seed of FLYNN's checkerboard episodes in that case, or None;
    how many episodes are in it)} over the first training run's episodes (the one filmed)."""
    mine = episodes[(episodes["model"] == REFERENCE_MODEL) & (episodes["condition"] == "checker")]
    if "training_seed" in mine and not mine.empty:
        mine = mine[mine["training_seed"] == mine["training_seed"].min()]
    success = mine["success"].to_numpy(dtype=bool)
    collisions = mine["collisions"].to_numpy(dtype=np.int64)
    seeds = mine["seed"].to_numpy(dtype=np.int64)
    found = {}
    for case, rule in FIG4_CASES.items():
        matching = np.sort(seeds[rule(success, collisions)])
        found[case] = (int(matching[0]) if matching.size else None, int(matching.size))
    return found


def _choose(episodes: pd.DataFrame, model: str, condition: str, count: int) -> list[int]:
    """Layouts for an example figure: where ``model`` succeeded under ``condition`` first."""
    mine = episodes[(episodes["model"] == model) & (episodes["condition"] == condition)]
    if mine.empty:  # the model or condition is not part of this run
        return _first_seeds(episodes, count)
    return _first_seeds(mine, count, mine["success"].astype(bool))


def build_trajectory_figures(
    episode_files: Sequence[str | Path],
    trajectory_files: Sequence[str | Path],
    settings: EvaluationSettings,
    stamp: Mapping[str, str],
    outputs: Mapping[str, tuple[str | Path, str | Path]],
) -> dict[str, list[int]]:
    """Figs. 4, 5 and 7 (keys ``flynn``, ``realistic``, ``vision_loss`` of ``outputs``: (pdf,
    png)). Fig. 4: the paper's three cases (:func:`fig4_cases`), a panel saying so where a case
    did not occur. Figs. 5 and 7: the lowest seed where FLYNN succeeded under the figure's
    condition (realistic; blind), else the lowest. Returns the seeds drawn (None: none)."""
    episodes = read_frames(episode_files)
    paths = read_frames(trajectory_files)
    models = ordered(episodes["model"], MODEL_LABELS)
    colours = figures.CONDITION_COLOURS
    chosen: dict[str, list[int]] = {}

    cases = fig4_cases(episodes)
    chosen["flynn"] = [seed for seed, _ in cases.values()]
    panels = [
        (
            seed,
            f"FLYNN, checkerboard: {case}, layout {seed}"
            if seed is not None
            else f"FLYNN, checkerboard: {case}: none in this run",
            [("FLYNN", {"model": "flynn", "condition": "checker"}, colours["checker"])],
        )
        for case, (seed, _) in cases.items()
    ]
    _save_grid(paths, panels, len(panels), outputs["flynn"], stamp, "FLYNN Fig. 4")

    seeds = _choose(episodes, REFERENCE_MODEL, "realistic", 1)
    chosen["realistic"] = seeds
    # The paper's layout: a row of the paper's models per layout; controls beyond the paper
    # on rows of their own below.
    paper = [m for m in models if roster.by_name(m).in_paper]
    controls = [m for m in models if m not in paper]
    panels = [
        (
            s,
            f"{MODEL_LABELS.get(m, m)}, realistic textures, layout {s}",
            [
                (
                    MODEL_LABELS.get(m, m),
                    {"model": m, "condition": "realistic"},
                    colours["realistic"],
                )
            ],
        )
        for group in (paper, controls)
        for s in seeds
        for m in group
    ]
    columns = min(len(panels), len(paper) or 4)
    _save_grid(paths, panels, columns, outputs["realistic"], stamp, "FLYNN Fig. 5")

    seeds = _choose(episodes, REFERENCE_MODEL, "blind", 1)
    chosen["vision_loss"] = seeds
    present = set(episodes["condition"])
    panels = [
        (
            s,
            f"{MODEL_LABELS.get(m, m)}, vision conditions, layout {s}",
            [
                (PLAIN_CONDITION_LABELS[c], {"model": m, "condition": c}, colours[c])
                for c in VISION_STUDY
                if c in present
            ],
        )
        for s in seeds
        for m in models
    ]
    _save_grid(paths, panels, min(len(panels), 4), outputs["vision_loss"], stamp, "FLYNN Fig. 7")
    return chosen


def _save_grid(
    paths: pd.DataFrame,
    panels: list,
    columns: int,
    output: tuple[str | Path, str | Path],
    stamp: Mapping[str, str],
    title: str,
) -> None:
    fig = figures.trajectory_grid(paths, panels, max(columns, 1))
    figures.save_pdf_png(fig, output[0], output[1], figure_metadata(stamp, title))


def build_arena_figure(
    seed: int, stamp: Mapping[str, str], out_pdf: str | Path, out_png: str | Path
) -> None:
    """Fig. 3: layout ``seed`` in the checker and realistic arenas, top view and both eyes at
    the start pose."""
    from flynn.env.robot_env import NavigationEnv

    views = []
    for texture, label in (("checker", "Checkerboard"), ("realistic", "Realistic textures")):
        env = NavigationEnv(texture, "full", render_mode="rgb_array")
        observation, _ = env.reset(seed=seed)
        views.append((label, env.render(), observation["left"], observation["right"]))
        env.close()
    fig = figures.arena_figure(views)
    figures.save_pdf_png(fig, out_pdf, out_png, figure_metadata(stamp, "FLYNN Fig. 3"))


def build_pca(
    model: str,
    states_files: Sequence[str | Path],
    trajectory_files: Sequence[str | Path],
    analysis: Mapping[str, Any],
    seed: int,
    out_json: str | Path,
    out_npz: str | Path,
    log: Callable[[str], None] = print,
    training_seed: int = 0,
) -> dict[str, Any]:
    """analysis/<model>/seed<k>/pca.json (numbers) and pca.npz (the KDE grids for the figure)
    of one training run."""
    sources = pca.open_sources(states_files, trajectory_files)
    summary, arrays = pca.analyse(
        model,
        sources,
        n_components=int(analysis["components"]),
        bootstrap_samples=int(analysis["bootstrap_samples"]),
        confidence=float(analysis["confidence"]),
        rng=seeding.rng(seed, seeding.training_purpose(f"pca_bootstrap/{model}", training_seed)),
        log=log,
    )
    summary = {"model": summary["model"], "training_seed": training_seed, **summary}
    with atomic_path(out_npz) as temp, open(temp, "wb") as stream:
        np.savez(stream, **arrays)
    write_json(out_json, summary)
    return summary


def build_pca_figure(
    npz_files: Sequence[str | Path],
    models: Sequence[str],
    stamp: Mapping[str, str],
    out_pdf: str | Path,
    out_png: str | Path,
) -> None:
    """Fig. 8 for the analysed models side by side."""
    panels = []
    for model, path in zip(models, npz_files, strict=True):
        with reading(path, "PCA arrays (npz)"), np.load(path, allow_pickle=False) as arrays:
            panels.append((MODEL_LABELS.get(model, model), dict(arrays)))
    fig = figures.pca_figure(panels)
    figures.save_pdf_png(fig, out_pdf, out_png, figure_metadata(stamp, "FLYNN Fig. 8"))


def build_pca_summary(
    json_files: Sequence[str | Path], stamp: Mapping[str, str], out_tex: str | Path
) -> None:
    """results/analysis/pca_summary.tex from every training run's pca.json."""
    summaries = [read_json(path) for path in json_files]
    comment = stamp_comment("PCA summary", stamp)
    write_text(out_tex, pca.summary_latex(summaries, comment))
