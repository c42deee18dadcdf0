"""Table 1: per (condition, model) summaries with intervals and paired tests, and its LaTeX.

The LaTeX follows the paper's layout (rows grouped by condition, then model; Success %, SPL,
SPL|Succ., Episode Dur. (s), Avg. Coll., Avg. Coll.|Succ.), best value per condition in bold,
and the paper's dagger rule: a collision count of a model with near-zero success is not bolded
(stalling is not good driving) but marked when it would have been the best."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from flynn import roster, seeding
from flynn.evaluate.metrics import vision_use
from flynn.evaluate.seed_stats import (
    clustered_mcnemar,
    crossed_bootstrap_interval,
    holm_adjust,
    mean_of_seed_means,
)
from flynn.evaluate.stats import bootstrap_mean_interval, mcnemar_exact, wilson_interval

# The roster's labels in Table 1's order: ``ordered`` sorts rows (and their bootstrap streams)
# and the figures their bars by this dict's order.
MODEL_LABELS = {name: roster.by_name(name).label for name in roster.table_order()}
CONDITION_LABELS = {
    "checker": r"Checkerboard,\\ full vision",
    "realistic": r"Realistic image\\ (OOD), full vision",
    "left_eye": "Left eye only",
    "right_eye": "Right eye only",
    "blind": "Total blindness",
}
# The same labels on one line (figure legends).
PLAIN_CONDITION_LABELS = {k: v.replace("\\\\ ", " ") for k, v in CONDITION_LABELS.items()}
REFERENCE_MODEL = "flynn"
# Table 1 rows (condition x model) that still fit one page at \small, and the rows plus
# caption lines (at about 95 characters a line of a page's text width) that do: a caption over
# several training runs, with what it flags, can take a third of the page.
SMALL_FONT_MAX_ROWS = 20
SMALL_FONT_MAX_LINES = 36
CAPTION_CHARACTERS_PER_LINE = 95


@dataclass(frozen=True)
class Column:
    """One numeric column of the table: which summary it shows and what "best" means."""

    header: str
    mean: str
    std: str | None
    digits: int
    higher_is_better: bool
    collision: bool = False
    scale: float = 1.0


COLUMNS = (
    Column(r"Success \%", "success_rate", None, 1, True, scale=100.0),
    Column("SPL", "spl_mean", None, 2, True),
    Column(r"SPL$\vert$Succ.", "spl_succ_mean", "spl_succ_std", 2, True),
    Column("Episode Dur. (s)", "duration_mean", "duration_std", 1, False),
    Column("Avg. Coll.", "collisions_mean", "collisions_std", 2, False, collision=True),
    Column(
        r"Avg. Coll.$\vert$Succ.",
        "collisions_succ_mean",
        "collisions_succ_std",
        2,
        False,
        collision=True,
    ),
)
# (summary prefix, per-episode column, successes only)
MEANS = (
    ("spl", "spl", False),
    ("spl_succ", "spl", True),
    ("duration", "duration_s", False),
    ("collisions", "collisions", False),
    ("collisions_succ", "collisions", True),
    # The paper's SPL recipe (flynn.env.grid_path), beside the exact one; last, so that the
    # bootstrap streams of the columns before it stay as they were.
    ("spl_authors", "spl_authors", False),
    ("spl_authors_succ", "spl_authors", True),
)


def ordered(values: Sequence[str], order: Mapping[str, str]) -> list[str]:
    """``values`` in the paper's order (the keys of ``order``), unknown ones last."""
    rank = {name: k for k, name in enumerate(order)}
    return sorted(set(values), key=lambda v: (rank.get(v, len(rank)), v))


def _std(values: np.ndarray) -> float:
    return float(values.std(ddof=1)) if values.size > 1 else (0.0 if values.size else math.nan)


def _run_std(values: np.ndarray) -> float:
    """The spread across training runs: none (nan) for a row of one run, which shows no
    spread rather than a zero one."""
    return float(values.std(ddof=1)) if values.size > 1 else math.nan


def _collisions_failed_share(group: pd.DataFrame) -> float:
    """The share of a cell's collisions that happened in failed episodes (0 without any)."""
    collisions = group["collisions"].to_numpy(dtype=np.float64)
    total = collisions.sum()
    failed = ~group["success"].to_numpy(dtype=bool)
    return float(collisions[failed].sum() / total) if total > 0 else 0.0


# Per-episode flags and counts of stalls and recoveries (flynn.evaluate.metrics), where the
# episodes carry them: Table 1's companion columns in table1.csv, not in its paper layout.
BEHAVIOUR_COLUMNS = ("stalled", "ends_stalled", "collisions_recovered", "recovery_time_s")


def _behaviour(group: pd.DataFrame) -> dict[str, float]:
    """Over ``group``'s episodes (every run's, pooled): the share that stalled, the share of
    failures that ended stalled, the share of collisions recovered, and the mean time to
    recover (s, over the episodes that recovered one); {} without the columns."""
    if not set(BEHAVIOUR_COLUMNS) <= set(group.columns):
        return {}
    success = group["success"].to_numpy(dtype=bool)
    ends = group["ends_stalled"].to_numpy(dtype=bool)[~success]
    collisions = float(group["collisions"].sum())
    times = group["recovery_time_s"].to_numpy(dtype=np.float64)
    times = times[~np.isnan(times)]
    return {
        "stalled_share": float(group["stalled"].to_numpy(dtype=bool).mean()),
        "failures_ending_stalled_share": float(ends.mean()) if ends.size else math.nan,
        "collisions_recovered_share": (
            float(group["collisions_recovered"].sum()) / collisions if collisions else math.nan
        ),
        "recovery_time_mean": float(times.mean()) if times.size else math.nan,
    }


def _vision_use(group: pd.DataFrame) -> float:
    """The cell's vision use (flynn.evaluate.metrics.vision_use); NaN for episode files
    written before the blind twin was measured."""
    if "vision_change" not in group:
        return math.nan
    return vision_use(group)


def summarise(
    episodes: pd.DataFrame,
    *,
    seed: int,
    bootstrap_samples: int,
    confidence: float,
    significance: float,
) -> pd.DataFrame:
    """One row per (condition, model) from per-episode rows (columns model, condition, seed,
    success, spl, duration_s, collisions, and vision_change / command_magnitude where
    measured): means, stds, intervals, vision use, McNemar against FLYNN."""
    rows = []
    conditions = ordered(episodes["condition"], CONDITION_LABELS)
    models = ordered(episodes["model"], MODEL_LABELS)
    for ci, condition in enumerate(conditions):
        in_condition = episodes[episodes["condition"] == condition]
        reference = in_condition[in_condition["model"] == REFERENCE_MODEL].set_index("seed")
        for mi, model in enumerate(models):
            group = in_condition[in_condition["model"] == model].sort_values("seed")
            if group.empty:
                continue
            success = group["success"].to_numpy(dtype=bool)
            n, solved = len(group), int(success.sum())
            low, high = wilson_interval(solved, n, confidence)
            row = {
                "condition": condition,
                "model": model,
                "episodes": n,
                "successes": solved,
                "success_rate": solved / n,
                "success_low": low,
                "success_high": high,
            }
            rng = seeding.rng(seed, "table1_bootstrap", ci, mi)
            for prefix, column, successes_only in MEANS:
                if column not in group:  # episodes summarised without the authors' SPL
                    continue
                values = group[column].to_numpy(dtype=np.float64)
                if successes_only:
                    values = values[success]
                row[f"{prefix}_mean"] = float(values.mean()) if values.size else math.nan
                row[f"{prefix}_std"] = _std(values)
                row[f"{prefix}_low"], row[f"{prefix}_high"] = bootstrap_mean_interval(
                    values, rng, bootstrap_samples, confidence
                )
            row["collisions_failed_share"] = _collisions_failed_share(group)
            row.update(_behaviour(group))
            row["vision_use"] = _vision_use(group)
            row.update(_paired_test(reference, group, model, significance))
            rows.append(row)
    return pd.DataFrame(rows)


def training_seeds(episodes: pd.DataFrame) -> list[int]:
    """The training runs in per-episode rows (files from before training runs: run 0)."""
    if "training_seed" not in episodes:
        return [0]
    return sorted(int(s) for s in episodes["training_seed"].unique())


def runs_per_model(episodes: pd.DataFrame) -> dict[str, int]:
    """{model: its number of training runs} in per-episode rows."""
    if "training_seed" not in episodes:
        return {str(model): 1 for model in episodes["model"].unique()}
    counts = episodes.groupby("model")["training_seed"].nunique()
    return {str(model): int(count) for model, count in counts.items()}


def summarise_runs(
    episodes: pd.DataFrame,
    *,
    seed: int,
    bootstrap_samples: int,
    confidence: float,
    significance: float,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(table, per_run): Table 1's rows and every training run's own rows.

    per_run: :func:`summarise` of each training run alone (its McNemar against FLYNN's run of
    the same training seed), with a ``training_seed`` column.
    table: with one training run, that run's rows (the single-run table). With several, one row
    per (condition, model) over that model's own runs (``runs``; models may have fewer runs
    than others): each value the mean over the runs of the run's value, ``*_std`` the
    standard deviation across runs (nan for a row of one run), intervals from a two-level
    bootstrap (runs, then episodes; one draw of episodes for all drawn runs, since every run
    drove the same episodes), ``episodes`` per run and ``episodes_total`` over the runs, and a
    McNemar test against FLYNN over the (run, episode) pairs of the runs both have, with the
    episodes as clusters (Durkalski et al. 2003), with Holm's correction over all the table's
    tests (``mcnemar_p_holm``, which ``differs`` reads)."""
    runs = training_seeds(episodes)
    if "training_seed" not in episodes:
        episodes = episodes.assign(training_seed=0)
    options = dict(
        seed=seed,
        bootstrap_samples=bootstrap_samples,
        confidence=confidence,
        significance=significance,
    )
    per_run = pd.concat(
        [
            summarise(episodes[episodes["training_seed"] == run], **options).assign(
                training_seed=run
            )
            for run in runs
        ],
        ignore_index=True,
    )
    per_run.insert(2, "training_seed", per_run.pop("training_seed"))
    if len(runs) == 1:
        return per_run.drop(columns="training_seed"), per_run
    return _summarise_over_runs(episodes, runs, per_run, **options), per_run


def _run_matrix(group: pd.DataFrame, runs: Sequence[int], column: str) -> np.ndarray:
    """(runs, episodes) values of ``column``, column j the same episode (layout seed) in every
    run; only the episodes every run has."""
    table = group.pivot(index="training_seed", columns="seed", values=column)
    table = table.reindex(list(runs)).dropna(axis=1)
    return table.to_numpy(dtype=np.float64)


def _summarise_over_runs(
    episodes: pd.DataFrame,
    runs: Sequence[int],
    per_run: pd.DataFrame,
    *,
    seed: int,
    bootstrap_samples: int,
    confidence: float,
    significance: float,
) -> pd.DataFrame:
    rows = []
    conditions = ordered(episodes["condition"], CONDITION_LABELS)
    models = ordered(episodes["model"], MODEL_LABELS)
    for ci, condition in enumerate(conditions):
        in_condition = episodes[episodes["condition"] == condition]
        reference = in_condition[in_condition["model"] == REFERENCE_MODEL]
        for mi, model in enumerate(models):
            group = in_condition[in_condition["model"] == model]
            if group.empty:
                continue
            own = per_run[(per_run["condition"] == condition) & (per_run["model"] == model)]
            model_runs = [run for run in runs if run in set(own["training_seed"])]
            rng = seeding.rng(seed, "table1_run_bootstrap", ci, mi)
            success = _run_matrix(group, model_runs, "success") > 0.5
            everywhere = np.ones_like(success)
            rates = success.mean(axis=1)
            low, high = crossed_bootstrap_interval(
                success, everywhere, rng, bootstrap_samples, confidence
            )
            row = {
                "condition": condition,
                "model": model,
                "runs": len(own),
                "episodes": int(success.shape[1]),
                "episodes_total": int(own["episodes"].sum()),
                "successes": int(own["successes"].sum()),
                "success_rate": float(rates.mean()),
                "success_std": _run_std(rates),
                "success_low": low,
                "success_high": high,
                # What one training run can hide: the lowest and highest run.
                "success_run_min": float(rates.min()),
                "success_run_max": float(rates.max()),
            }
            for prefix, column, successes_only in MEANS:
                if column not in group:
                    continue
                values = _run_matrix(group, model_runs, column)
                included = success if successes_only else everywhere
                run_means = own[f"{prefix}_mean"].to_numpy(np.float64)
                row[f"{prefix}_mean"] = mean_of_seed_means(
                    [v[m] for v, m in zip(values, included, strict=True)]
                )
                row[f"{prefix}_std"] = _run_std(run_means[~np.isnan(run_means)])
                row[f"{prefix}_low"], row[f"{prefix}_high"] = crossed_bootstrap_interval(
                    values, included, rng, bootstrap_samples, confidence
                )
            row["collisions_failed_share"] = _collisions_failed_share(group)
            row.update(_behaviour(group))
            # The mean over runs of each run's vision use, and its spread.
            run_vision = own["vision_use"].to_numpy(np.float64)
            run_vision = run_vision[~np.isnan(run_vision)]
            row["vision_use"] = float(run_vision.mean()) if run_vision.size else math.nan
            row["vision_use_std"] = _run_std(run_vision)
            row.update(_clustered_test(reference, group, model, model_runs))
            rows.append(row)
    table = pd.DataFrame(rows)
    table["mcnemar_p_holm"] = holm_adjust(table["mcnemar_p"].tolist())
    table["differs"] = table["mcnemar_p_holm"] < significance
    return table


def _clustered_test(
    reference: pd.DataFrame, group: pd.DataFrame, model: str, runs: Sequence[int]
) -> dict[str, float | int | None]:
    """McNemar of ``model`` against FLYNN over the (training run, episode) pairs both ran (of
    ``runs``, the model's, those FLYNN has too), episodes as clusters
    (seed_stats.clustered_mcnemar)."""
    empty = {"mcnemar_p": None, "only_flynn": None, "only_model": None}
    if model == REFERENCE_MODEL or reference.empty:
        return empty
    runs = [run for run in runs if run in set(reference["training_seed"])]
    if not runs:
        return empty
    both = pd.concat([reference.assign(side=0), group.assign(side=1)])
    table = both.pivot_table(
        index=["side", "training_seed"], columns="seed", values="success", aggfunc="first"
    )
    table = table.reindex(pd.MultiIndex.from_product([[0, 1], list(runs)])).dropna(axis=1)
    if table.shape[1] == 0:
        return empty
    pairs = table.to_numpy(dtype=np.float64) > 0.5
    p, only_flynn, only_model = clustered_mcnemar(pairs[: len(runs)], pairs[len(runs) :])
    return {"mcnemar_p": p, "only_flynn": only_flynn, "only_model": only_model}


def _paired_test(
    reference: pd.DataFrame, group: pd.DataFrame, model: str, significance: float
) -> dict[str, float | int | bool | None]:
    """McNemar of ``model`` against FLYNN on the episodes both ran (None: not applicable)."""
    empty = {"mcnemar_p": None, "only_flynn": None, "only_model": None, "differs": False}
    if model == REFERENCE_MODEL or reference.empty:
        return empty
    shared = group["seed"][group["seed"].isin(reference.index)]
    if shared.empty:
        return empty
    ours = group.set_index("seed").loc[shared, "success"].to_numpy(dtype=bool)
    theirs = reference.loc[shared, "success"].to_numpy(dtype=bool)
    p, only_flynn, only_model = mcnemar_exact(theirs, ours)
    return {
        "mcnemar_p": p,
        "only_flynn": only_flynn,
        "only_model": only_model,
        "differs": bool(p < significance),
    }


def _rounded(value: float, column: Column) -> float:
    return round(value * column.scale, column.digits)


def cell_marks(summary: pd.DataFrame, near_zero_success: float) -> dict[tuple[int, str], str]:
    """{(row index, column mean key): "bold" | "dagger"} under the paper's rules.

    Best = highest or lowest displayed value per condition (ties all bold). In collision
    columns models with success <= ``near_zero_success`` are not eligible; such a value is
    marked with a dagger when it beats the best eligible one (or, when no model is eligible,
    when it is the lowest)."""
    marks: dict[tuple[int, str], str] = {}
    for _, group in summary.groupby("condition", sort=False):
        for column in COLUMNS:
            values = {
                index: _rounded(value, column)
                for index, value in group[column.mean].items()
                if not math.isnan(value)
            }
            if not values:
                continue
            eligible = {
                index: value
                for index, value in values.items()
                if not column.collision or group.at[index, "success_rate"] > near_zero_success
            }
            pick = max if column.higher_is_better else min
            best = pick(eligible.values()) if eligible else None
            # With no eligible model the dagger goes to the would-be best values only.
            excluded_best = pick(values.values()) if best is None else None
            for index, value in values.items():
                if index in eligible and value == best:
                    marks[(index, column.mean)] = "bold"
                elif index not in eligible and (
                    value == excluded_best
                    or (
                        best is not None
                        and (value > best if column.higher_is_better else value < best)
                    )
                ):
                    marks[(index, column.mean)] = "dagger"
    return marks


def _cell(row: pd.Series, column: Column, mark: str | None) -> str:
    mean = row[column.mean]
    if math.isnan(mean):
        return "N.A."
    text = f"{mean * column.scale:.{column.digits}f}"
    # A row of one training run in a table over several has no spread across runs to show.
    if column.std is not None and not math.isnan(row[column.std]):
        text += rf"$\pm${row[column.std] * column.scale:.{column.digits}f}"
    if column.mean == "success_rate" and row.get("differs"):
        text += r"$^{*}$"
    if mark == "bold":
        return rf"\textbf{{{text}}}"
    if mark == "dagger":
        return text + r"$^{\dagger}$"
    return text


def _test_note(summary: pd.DataFrame) -> str:
    """Which test the table's marks come from."""
    if "mcnemar_p_holm" not in summary:
        return "exact McNemar test"
    tests = int(summary["mcnemar_p"].notna().sum())
    return (
        "McNemar test on the (training run, episode) pairs with episodes as clusters, "
        f"Holm-corrected over the table's {tests} tests"
    )


def _is_paper_model(name: str) -> bool:
    return roster.by_name(name).in_paper


def render_latex(
    summary: pd.DataFrame,
    *,
    caption: str,
    near_zero_success: float,
    significance: float,
    header_comment: str = "",
    controls_caption: str = "",
) -> str:
    """The table as ``table*`` fragments (need booktabs and multirow) for ``\\input``: Table 1
    of the paper's models, the best marked among them alone, then, where the run has controls
    beyond the paper, a table of FLYNN's rows beside theirs (``controls_caption``), unmarked."""
    paper = summary[summary["model"].map(_is_paper_model)]
    controls = summary[~summary["model"].map(_is_paper_model)]
    lines = [f"% {line}" for line in header_comment.splitlines()] if header_comment else []
    lines += ["% Needs \\usepackage{booktabs} and \\usepackage{multirow}."]
    lines += _table_lines(
        paper,
        cell_marks(paper, near_zero_success),
        caption=caption,
        label="tab:performance",
        footnote=(
            r"{\footnotesize $^{\dagger}$Low collision counts for models with near-zero success "
            r"rates (at most "
            rf"{near_zero_success * 100:.0f}\,\%) reflect stalling rather than effective "
            r"navigation, and are therefore not highlighted in bold. "
            rf"$^{{*}}$Success differs from FLYNN's on the same episodes ({_test_note(summary)}, "
            rf"$p<{significance:g}$). 95\,\% intervals of every value are in table1.csv.}}"
        ),
    )
    if not controls.empty:
        beside = summary[summary["model"].isin([REFERENCE_MODEL, *controls["model"].unique()])]
        lines += _table_lines(
            beside,
            {},
            caption=controls_caption,
            label="tab:controls",
            footnote=(
                r"{\footnotesize FLYNN's rows repeat Table~\ref{tab:performance}'s; no value is "
                r"marked (the best are chosen among the paper's models). "
                rf"$^{{*}}$Success differs from FLYNN's on the same episodes "
                rf"({_test_note(summary)}, $p<{significance:g}$).}}"
            ),
        )
    return "\n".join(lines) + "\n"


def _table_lines(
    rows: pd.DataFrame,
    marks: Mapping[tuple[int, str], str],
    *,
    caption: str,
    label: str,
    footnote: str,
) -> list[str]:
    """One ``table*`` of ``rows`` (grouped by condition, in their order)."""
    headers = " & ".join(rf"\textbf{{{c.header}}}" for c in COLUMNS)
    lines_needed = len(rows) + len(caption) / CAPTION_CHARACTERS_PER_LINE
    fits = len(rows) <= SMALL_FONT_MAX_ROWS and lines_needed <= SMALL_FONT_MAX_LINES
    font = r"\small" if fits else r"\footnotesize"
    lines = [
        r"\begin{table*}[t]",
        r"\centering",
        # The caption takes the table's size (inside its argument: \caption sets its text
        # apart): it says what the run can and cannot show, and grows with what it flags.
        rf"\caption[{caption.split('. ', 1)[0]}]{{{font}{{}}{caption}}}",
        rf"\label{{{label}}}",
        font,
        r"\begin{tabular}{ll" + " c" * len(COLUMNS) + "}",
        r"\toprule",
        rf"\textbf{{Condition}} & \textbf{{Model}} & {headers} \\",
    ]
    for condition, group in rows.groupby("condition", sort=False):
        lines.append(r"\midrule")
        name = CONDITION_LABELS.get(condition, condition.replace("_", r"\_"))
        if r"\\" in name:
            name = rf"\shortstack[l]{{{name}}}"
        for k, (index, row) in enumerate(group.iterrows()):
            first = rf"\multirow{{{len(group)}}}{{*}}{{{name}}}" if k == 0 else ""
            cells = [_cell(row, column, marks.get((index, column.mean))) for column in COLUMNS]
            model = MODEL_LABELS.get(row["model"], row["model"])
            lines.append(f"{first} & {model} & " + " & ".join(cells) + r" \\")
    lines += [r"\bottomrule", r"\end{tabular}", r"\\[2pt]", footnote, r"\end{table*}"]
    return lines
