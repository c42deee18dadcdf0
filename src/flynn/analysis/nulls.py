"""FLYNN against distributions of null wirings (connectome.nulls; docs/nulls.md).

Each null family has K draws, each trained and evaluated exactly as FLYNN on the same episodes.
Per family and condition this module reports FLYNN's success beside the draws' (each draw's,
their mean and range), FLYNN's rank among them, and two tests at the two levels the data have:

- **episodes** (``p_episodes``): a sign-flip test of d_e = FLYNN's success on episode e minus
  the draws' mean success on it, clustered by episode (an episode's draws and training runs
  move together). It asks whether FLYNN beats the mean of *these* draws by more than the luck
  of the episodes. Holm's step-down over the conditions of a family (``p_episodes_holm``).
- **draws** (``p_draws``): if FLYNN were one more draw of the family, each of the K + 1 ranks
  would be equally likely; ``p_draws`` = (1 + draws at least as good as FLYNN) / (K + 1), the
  exact one-sided rank p-value. It is never below 1 / (K + 1): five draws cannot rule out at 5 %
  that FLYNN's wiring is one more draw; nineteen can.

The interval of FLYNN minus the null mean resamples draws and episodes alike (a crossed
bootstrap), so it widens with the spread between draws as well as with the episodes. The
probability of improvement is P(FLYNN's episode outcome > a draw's on the same episode and
training run), ties counting one half, averaged over the draws.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from flynn import roster, seeding
from flynn.analysis import figures
from flynn.analysis.table import CONDITION_LABELS, PLAIN_CONDITION_LABELS
from flynn.errors import FlynnError
from flynn.evaluate.frames import read_frames
from flynn.evaluate.seed_stats import holm_adjust
from flynn.evaluate.settings import EvaluationSettings
from flynn.io import atomic_path, write_text
from flynn.provenance import figure_metadata

REFERENCE = roster.NULL_BASE_MODEL

COLUMNS = (
    "family",
    "condition",
    "draws",
    "training_runs",
    "episodes",
    "flynn_success",
    "null_mean",
    "null_min",
    "null_max",
    "draw_successes",
    "difference",
    "difference_low",
    "difference_high",
    "rank",
    "p_episodes",
    "p_episodes_holm",
    "p_draws",
    "p_improvement",
)


@dataclass(frozen=True)
class NullFamily:
    """One family's draws as the comparison reads them."""

    family: str
    models: tuple[str, ...]  # its draws' model names, draw 1 first
    training_seeds: tuple[int, ...]  # the training runs FLYNN and every draw are compared on


def _success_array(
    episodes: pd.DataFrame, model: str, condition: str, training_seeds: Sequence[int]
) -> tuple[np.ndarray, np.ndarray]:
    """(training runs, episodes) success of ``model`` in ``condition``, episodes in seed order,
    and the episode seeds (E,)."""
    rows = episodes[(episodes["model"] == model) & (episodes["condition"] == condition)]
    table = rows.pivot_table(
        index="training_seed", columns="seed", values="success", aggfunc="first"
    )
    missing = [seed for seed in training_seeds if seed not in table.index]
    if missing:
        raise FlynnError(
            f"nulls: no {condition} episodes of {model} training run(s) {missing} among the inputs"
        )
    table = table.loc[list(training_seeds)].sort_index(axis=1)
    if table.isna().to_numpy().any():
        raise FlynnError(f"nulls: {model}'s training runs in {condition} differ in their episodes")
    return table.to_numpy(dtype=np.float64), table.columns.to_numpy()


def sign_flip_p(differences: np.ndarray, rng: np.random.Generator, samples: int) -> float:
    """Two-sided sign-flip p-value of mean(differences) = 0, (E,) one value per cluster.

    Monte Carlo with ``samples`` flips, counting the observed one: (1 + hits) / (samples + 1)."""
    differences = np.asarray(differences, dtype=np.float64)
    observed = abs(differences.mean())
    if not np.any(differences):
        return 1.0
    signs = rng.choice(np.array([-1.0, 1.0]), size=(samples, differences.size))
    flipped = np.abs((signs * differences).mean(axis=1))
    hits = int(np.sum(flipped >= observed - 1e-12))
    return (1 + hits) / (samples + 1)


def rank_p(reference: float, draws: np.ndarray) -> tuple[int, float]:
    """FLYNN's rank among its K draws (1 = above every draw; ties count against it) and the
    exact one-sided p-value that it is one more draw: (1 + draws >= it) / (K + 1)."""
    draws = np.asarray(draws, dtype=np.float64)
    at_least = int(np.sum(draws >= reference))
    return 1 + at_least, (1 + at_least) / (draws.size + 1)


def crossed_interval(
    reference: np.ndarray,
    draws: np.ndarray,
    rng: np.random.Generator,
    samples: int,
    confidence: float,
) -> tuple[float, float]:
    """Percentile interval of mean(reference) - mean(draws), resampling the K draws and the E
    episodes with replacement (reference (E,), draws (K, E))."""
    n_draws, n_episodes = draws.shape
    pick_draws = rng.integers(n_draws, size=(samples, n_draws))
    pick_episodes = rng.integers(n_episodes, size=(samples, n_episodes))
    reference_means = reference[pick_episodes].mean(axis=1)
    draw_means = np.array(
        [draws[pick_draws[b]][:, pick_episodes[b]].mean() for b in range(samples)]
    )
    tail = 100 * (1 - confidence) / 2
    low, high = np.percentile(reference_means - draw_means, [tail, 100 - tail])
    return float(low), float(high)


def improvement_probability(reference: np.ndarray, draws: np.ndarray) -> float:
    """P(reference's outcome > a draw's on the same training run and episode), ties one half:
    reference (T, E), draws (K, T, E)."""
    wins = (reference[None] > draws).mean()
    ties = (reference[None] == draws).mean()
    return float(wins + 0.5 * ties)


def compare(
    episodes: pd.DataFrame,
    families: Sequence[NullFamily],
    conditions: Sequence[str],
    *,
    seed: int,
    samples: int,
    confidence: float,
) -> pd.DataFrame:
    """One row per (family, condition): FLYNN against the family's draws (columns
    :data:`COLUMNS`). ``episodes``: the evaluation records (model, training_seed, condition,
    seed, success) of FLYNN and of every draw."""
    rows = []
    for family_index, family in enumerate(families):
        if len(family.models) < 2:
            raise FlynnError(
                f"nulls: {family.family} has {len(family.models)} draw (expected at least 2 "
                "for a distribution)"
            )
        for condition_index, condition in enumerate(conditions):
            runs = family.training_seeds
            reference, episode_seeds = _success_array(episodes, REFERENCE, condition, runs)
            draws = []
            for model in family.models:
                values, seeds = _success_array(episodes, model, condition, runs)
                if not np.array_equal(seeds, episode_seeds):
                    raise FlynnError(
                        f"nulls: {model} and {REFERENCE} were evaluated on different "
                        f"{condition} episodes (expected the same seeds)"
                    )
                draws.append(values)
            draw_array = np.stack(draws)  # (K, T, E)
            per_episode_reference = reference.mean(axis=0)  # (E,)
            per_episode_draws = draw_array.mean(axis=1)  # (K, E)
            draw_successes = per_episode_draws.mean(axis=1)  # (K,)
            flynn_success = float(per_episode_reference.mean())
            stream = seeding.rng(seed, "nulls", family_index, condition_index)
            low, high = crossed_interval(
                per_episode_reference, per_episode_draws, stream, samples, confidence
            )
            differences = per_episode_reference - per_episode_draws.mean(axis=0)
            rank, p_draws = rank_p(flynn_success, draw_successes)
            rows.append(
                {
                    "family": family.family,
                    "condition": condition,
                    "draws": len(family.models),
                    "training_runs": len(runs),
                    "episodes": int(episode_seeds.size),
                    "flynn_success": flynn_success,
                    "null_mean": float(draw_successes.mean()),
                    "null_min": float(draw_successes.min()),
                    "null_max": float(draw_successes.max()),
                    "draw_successes": ";".join(f"{value:.6g}" for value in draw_successes),
                    "difference": float(differences.mean()),
                    "difference_low": low,
                    "difference_high": high,
                    "rank": rank,
                    "p_episodes": sign_flip_p(differences, stream, samples),
                    "p_draws": p_draws,
                    "p_improvement": improvement_probability(reference, draw_array),
                }
            )
    table = pd.DataFrame(rows)
    table["p_episodes_holm"] = np.nan
    for family in dict.fromkeys(table["family"]):
        own = table["family"] == family
        table.loc[own, "p_episodes_holm"] = holm_adjust(table.loc[own, "p_episodes"].tolist())
    return table[list(COLUMNS)]


def latex_table(table: pd.DataFrame, confidence: float, significance: float) -> str:
    """The comparison as a booktabs table (one block of rows per family)."""
    lines = [
        r"\begin{table}[t]",
        r"\centering",
        r"\small",
        r"\begin{tabular}{llrrrrrr}",
        r"\toprule",
        r"Null family & Condition & FLYNN \% & Draws \% (min--max) & Rank & "
        r"$\Delta$ \% [CI] & $p$ (Holm) & $P(\mathrm{FLYNN}>\mathrm{draw})$ \\",
        r"\midrule",
    ]
    for position, (family, rows) in enumerate(table.groupby("family", sort=False)):
        if position:
            lines.append(r"\midrule")
        label = roster.NULL_FAMILY_LABELS[family]
        for first, row in zip([True] + [False] * (len(rows) - 1), rows.itertuples(), strict=True):
            condition = CONDITION_LABELS.get(row.condition, row.condition).replace(r"\\ ", " ")
            star = "*" if row.p_episodes_holm < significance else ""
            lines.append(
                f"{label + f' ({row.draws})' if first else ''} & {condition} & "
                f"{100 * row.flynn_success:.1f} & {100 * row.null_mean:.1f} "
                f"({100 * row.null_min:.1f}--{100 * row.null_max:.1f}) & "
                f"{row.rank}/{row.draws + 1} & {100 * row.difference:+.1f} "
                f"[{100 * row.difference_low:+.1f}, {100 * row.difference_high:+.1f}] & "
                f"{row.p_episodes_holm:.3f}{star} & {row.p_improvement:.2f} \\\\"
            )
    lines += [
        r"\bottomrule",
        r"\end{tabular}",
        (
            r"\caption{FLYNN against distributions of null wirings, each draw trained and "
            r"evaluated exactly as FLYNN on the same episodes. Rank: FLYNN's among the draws "
            r"and itself (ties count against it). $\Delta$: FLYNN minus the draws' mean, with "
            rf"its {100 * confidence:.0f}\,\% interval over draws and episodes. $p$: sign-flip "
            r"test over episodes of FLYNN minus the draws' mean, Holm over a family's "
            rf"conditions (* below {significance}); at the draw level no $p$ is below "
            r"1/(draws + 1) (results/nulls.csv, p\_draws).}"
        ),
        r"\label{tab:nulls}",
        r"\end{table}",
        "",
    ]
    return "\n".join(lines)


def figure(table: pd.DataFrame) -> plt.Figure:
    """One panel per family: each draw's success (dots) per condition, FLYNN a line across."""
    families = list(dict.fromkeys(table["family"]))
    fig, axes = plt.subplots(
        1, len(families), figsize=(4.2 * len(families), 3.4), sharey=True, squeeze=False
    )
    for ax, family in zip(axes[0], families, strict=True):
        rows = table[table["family"] == family].reset_index(drop=True)
        for x, row in rows.iterrows():
            values = 100 * np.array([float(v) for v in row["draw_successes"].split(";")])
            offsets = np.linspace(-0.18, 0.18, values.size) if values.size > 1 else [0.0]
            ax.scatter(
                x + np.asarray(offsets),
                values,
                s=18,
                color="tab:gray",
                zorder=3,  # above FLYNN's line, which a draw as good as FLYNN sits on
                label="null draws" if x == 0 else None,
            )
            ax.hlines(
                100 * row["flynn_success"],
                x - 0.32,
                x + 0.32,
                color=roster.by_name(REFERENCE).colour,
                linewidth=2.2,
                label="FLYNN" if x == 0 else None,
            )
        ax.set_xticks(range(len(rows)))
        ax.set_xticklabels(
            [PLAIN_CONDITION_LABELS.get(c, c) for c in rows["condition"]],
            rotation=30,
            ha="right",
            fontsize=7,
        )
        ax.set_title(f"{roster.NULL_FAMILY_LABELS[family]} ({int(rows['draws'][0])} draws)")
        ax.set_ylim(-3, 103)
        ax.grid(axis="y", alpha=0.3)
    axes[0][0].set_ylabel("success %")
    axes[0][0].legend(fontsize=7, loc="best")
    fig.tight_layout()
    return fig


def families_of(nulls: Sequence[Mapping]) -> list[NullFamily]:
    """The families to compare, from ``connectome.nulls``."""
    return [
        NullFamily(
            entry["family"],
            tuple(
                roster.null_draw_name(entry["family"], draw)
                for draw in range(1, int(entry["draws"]) + 1)
            ),
            tuple(int(seed) for seed in entry["training_seeds"]),
        )
        for entry in nulls
    ]


def build(
    episode_files: Sequence[str | Path],
    nulls: Sequence[Mapping],
    settings: EvaluationSettings,
    stamp: Mapping[str, str],
    out_csv: str | Path,
    out_tex: str | Path,
    out_pdf: str | Path,
    out_png: str | Path,
) -> pd.DataFrame:
    """results/nulls.csv, its LaTeX table and figure from the evaluation files of FLYNN and
    every draw; returns the table."""
    episodes = read_frames(episode_files)
    if episodes.empty:
        raise FlynnError("nulls: no evaluation episodes among the inputs")
    table = compare(
        episodes,
        families_of(nulls),
        list(settings.conditions),
        seed=settings.seed,
        samples=settings.bootstrap_samples,
        confidence=settings.confidence,
    )
    with atomic_path(out_csv) as temp:
        table.to_csv(temp, index=False, float_format="%.6g")
    write_text(out_tex, latex_table(table, settings.confidence, settings.significance))
    figures.save_pdf_png(
        figure(table), out_pdf, out_png, figure_metadata(stamp, "FLYNN against null wirings")
    )
    return table
