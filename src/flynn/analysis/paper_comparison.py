"""This run against the paper: every cell of the paper's Table I beside this run's value and
95 % interval, and a verdict on each of the paper's claims (results/paper_comparison.csv and
results/paper_claims.csv; docs/evaluation.md states the rules).

The paper's table is data (resources/paper/table1.csv, its source in its first line). A cell
is *inside* when the paper's value, widened by half a unit of its last printed digit (the
paper rounds), meets this run's interval. The paper's SPL is compared with this run's SPL
computed the authors' way (an A* path length on their grid, ``spl_authors``), like with like.

A claim is *supported* when the direction the paper states holds with significance in every
comparison it makes (McNemar as Table 1 marks it, Holm-corrected where there are several
training runs; for the internal states, bootstrap intervals that do not overlap),
*contradicted* when the opposite direction holds with significance in at least one comparison
and the stated direction in none, and *cannot tell* otherwise; each line gives its numbers and,
for success rates, the smallest difference this run's number of episodes resolves.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import pandas as pd

from flynn.analysis.paper_table import PAPER_MODELS
from flynn.analysis.table import MODEL_LABELS, PLAIN_CONDITION_LABELS, REFERENCE_MODEL


@dataclass(frozen=True)
class Measure:
    """One column of the paper's table and where this run's value and interval are."""

    paper_column: str
    run_prefix: str  # table1.csv's <prefix>_mean / _low / _high (success: success_rate ...)
    scale: float = 1.0  # the paper's unit per this run's (percent for success)


MEASURES = (
    Measure("success_pct", "success", 100.0),
    Measure("spl", "spl_authors"),
    Measure("spl_succ_mean", "spl_authors_succ"),
    Measure("duration_mean", "duration"),
    Measure("collisions_mean", "collisions"),
    Measure("collisions_succ_mean", "collisions_succ"),
)


def half_unit(printed: str) -> float:
    """Half a unit of the last digit ``printed`` shows ("0.83" -> 0.005, "12" -> 0.5)."""
    decimals = len(printed.split(".", 1)[1]) if "." in printed else 0
    return 0.5 * 10.0**-decimals


def compare_cells(paper: Sequence[Mapping[str, str]], run: pd.DataFrame) -> pd.DataFrame:
    """Per cell of the paper's table: its value, this run's mean and interval (``run``:
    table1.csv's rows), and whether the paper's value lies inside (``inside``: empty where
    either side has no value, the paper's N.A. or a model this run did not evaluate)."""
    by_cell = {(r["condition"], r["model"]): r for r in run.to_dict("records")}
    rows = []
    for cell in paper:
        ours = by_cell.get((cell["condition"], cell["model"]))
        for measure in MEASURES:
            printed = cell[measure.paper_column]
            row: dict[str, Any] = {
                "condition": cell["condition"],
                "model": cell["model"],
                "measure": measure.paper_column,
                "paper": float(printed) if printed else math.nan,
                "paper_rounding": half_unit(printed) if printed else math.nan,
                "run": math.nan,
                "run_low": math.nan,
                "run_high": math.nan,
                "run_episodes": math.nan,
                "inside": "",
            }
            prefix = measure.run_prefix
            mean = f"{prefix}_rate" if prefix == "success" else f"{prefix}_mean"
            if ours is not None and mean in ours:
                row["run"] = float(ours[mean]) * measure.scale
                row["run_low"] = float(ours[f"{prefix}_low"]) * measure.scale
                row["run_high"] = float(ours[f"{prefix}_high"]) * measure.scale
                row["run_episodes"] = int(ours.get("episodes_total", ours["episodes"]))
            known = not any(math.isnan(row[k]) for k in ("paper", "run_low", "run_high"))
            if known:
                low = row["run_low"] - row["paper_rounding"]
                high = row["run_high"] + row["paper_rounding"]
                row["inside"] = "yes" if low <= row["paper"] <= high else "no"
            rows.append(row)
    return pd.DataFrame(rows)


def resolvable_difference(episodes: int) -> float:
    """Success points (%) two models' rates must differ by before a paired test at this many
    episodes can tell them apart, roughly: twice the 95 % half-width at 50 %."""
    return 2 * 1.96 * math.sqrt(0.25 / episodes) * 100 if episodes > 0 else math.nan


def _label(model: str) -> str:
    return MODEL_LABELS.get(model, model)


def _rate(row: Mapping[str, Any]) -> str:
    return f"{100 * float(row['success_rate']):.1f} %"


def _verdict(stated: int, opposite: int, comparisons: int) -> str:
    if comparisons and stated == comparisons:
        return "supports"
    if opposite and not stated:
        return "contradicts"
    return "cannot tell"


def _beats(run: pd.DataFrame, condition: str, others: Sequence[str]) -> tuple[str, str]:
    """Whether FLYNN's success in ``condition`` exceeds each of ``others``' (Table 1's
    McNemar, Holm): (verdict, the numbers)."""
    rows = run[run["condition"] == condition].set_index("model")
    if REFERENCE_MODEL not in rows.index:
        return "cannot tell", f"FLYNN was not evaluated in {condition}"
    present = [m for m in others if m in rows.index]
    if not present:
        return "cannot tell", f"no model to compare with FLYNN in {condition}"
    stated = opposite = 0
    parts = [f"FLYNN {_rate(rows.loc[REFERENCE_MODEL])}"]
    for model in present:
        row = rows.loc[model]
        significant = bool(row.get("differs", False))
        higher = float(rows.loc[REFERENCE_MODEL, "success_rate"]) > float(row["success_rate"])
        stated += significant and higher
        opposite += significant and not higher
        # Holm-corrected over training runs where there are several (table1.csv has it then);
        # with one run Table 1 marks the per-comparison p.
        p = row.get("mcnemar_p_holm", row.get("mcnemar_p"))
        p_text = f"p={float(p):.2g}" if p is not None and not pd.isna(p) else "no test"
        parts.append(f"{_label(model)} {_rate(row)} ({p_text})")
    return _verdict(stated, opposite, len(present)), "; ".join(parts)


def claims(
    run: pd.DataFrame,
    pca_summaries: Sequence[Mapping[str, Any]] = (),
    variants: pd.DataFrame | None = None,
) -> pd.DataFrame:
    """One row per claim of the paper (claim, paper, verdict, detail) from this run's
    table1.csv rows, its first training runs' pca.json (FLYNN's and SmallWorldNet's) and, where
    the run has them, the variants' table (controls.csv)."""
    column = "episodes_total" if "episodes_total" in run else "episodes"
    episodes = int(run[column].max()) if len(run) else 0
    smallest = resolvable_difference(episodes)
    resolves = (
        f" At n={episodes} per condition no success difference can be resolved."
        if not smallest < 100
        else f" At n={episodes} per condition a success difference below about "
        f"{smallest:.0f} points cannot be resolved."
    )
    others = [m for m in PAPER_MODELS if m != REFERENCE_MODEL]
    rows = []
    verdict, detail = _beats(run, "realistic", others)
    rows.append(
        {
            "claim": "ood",
            "paper": "FLYNN succeeds more often than every other model in the realistic "
            "(out-of-distribution) arena (42.1 % against 17.2, 0.0 and 3.2 %)",
            "verdict": verdict,
            "detail": detail + "." + resolves,
        }
    )
    one_eye = [
        f"{condition}: " + _beats(run, condition, ("efficientnet", "mobilenet"))[1]
        for condition in ("left_eye", "right_eye")
    ]
    lower = _significantly_lower(run, ("left_eye", "right_eye"), ("efficientnet", "mobilenet"))
    verdict = "contradicts" if lower else "cannot tell"
    detail = " | ".join(one_eye)
    if variants is not None and len(variants):
        verdict, variant_detail = _no_dropout_verdict(variants, lower)
        detail += " | " + variant_detail + "."
    else:
        detail += (
            ". Without the no-dropout CNNs (config/controls.yaml) only a CNN above FLYNN could "
            "decide it (it contradicts)."
        )
    rows.append(
        {
            "claim": "one_eye",
            "paper": "FLYNN, trained without camera dropout, keeps working with one eye about "
            "as well as the CNNs trained with it (77.4 / 69.6 % against 78.6 / 46.6 and "
            "73.5 / 58.3 %), and the CNNs without dropout fail (0 %)",
            "verdict": verdict,
            "detail": detail + resolves,
        }
    )
    verdict, detail = _beats(run, "blind", others)
    rows.append(
        {
            "claim": "blind",
            "paper": "FLYNN succeeds more often than every other model when blind (44.3 % "
            "against 3.9, 16.5 and 2.6 %)",
            "verdict": verdict,
            "detail": detail + "." + resolves,
        }
    )
    verdict, detail = _states_verdict(pca_summaries)
    rows.append(
        {
            "claim": "internal_states",
            "paper": "FLYNN's internal states form distinct clusters per vision condition, "
            "SmallWorldNet's broad, overlapping distributions",
            "verdict": verdict,
            "detail": detail,
        }
    )
    return pd.DataFrame(rows, columns=["claim", "paper", "verdict", "detail"])


def _significantly_lower(
    run: pd.DataFrame, conditions: Sequence[str], models: Sequence[str]
) -> list[str]:
    """The (condition, model) where FLYNN's success is significantly below the model's."""
    found = []
    for condition in conditions:
        rows = run[run["condition"] == condition].set_index("model")
        if REFERENCE_MODEL not in rows.index:
            continue
        for model in [m for m in models if m in rows.index]:
            row = rows.loc[model]
            below = float(rows.loc[REFERENCE_MODEL, "success_rate"]) < float(row["success_rate"])
            if bool(row.get("differs", False)) and below:
                found.append(f"{condition}/{model}")
    return found


def _no_dropout_verdict(variants: pd.DataFrame, flynn_lower: Sequence[str]) -> tuple[str, str]:
    """The one-eye claim with the no-dropout CNNs: each variant's success with one eye or none
    significantly below its base model's (McNemar), and FLYNN below no dropout CNN."""
    # One eye: the base CNNs' blind success is near zero already (3.9 and 16.5 % in the paper).
    # controls.csv read back has NaN where a row has no base model.
    is_variant = variants["base_model"].fillna("").astype(str) != ""
    loss = variants[is_variant & variants["condition"].isin(("left_eye", "right_eye"))]
    if loss.empty:
        return "cannot tell", "the variants' table has no one-eye rows"
    below = loss[loss["differs"].astype(bool) & (loss["only_base"] > loss["only_variant"])]
    above = loss[loss["differs"].astype(bool) & (loss["only_base"] < loss["only_variant"])]
    parts = [
        f"{_label(r['model'])} {PLAIN_CONDITION_LABELS.get(r['condition'], r['condition'])} "
        f"{100 * float(r['success_rate']):.1f} % (p={float(r['mcnemar_p']):.2g} against "
        f"{_label(r['base_model'])})"
        for r in loss.to_dict("records")
    ]
    if len(below) == len(loss) and not flynn_lower:
        verdict = "supports"
    elif len(above) or flynn_lower:
        verdict = "contradicts"
    else:
        verdict = "cannot tell"
    return verdict, "; ".join(parts)


def _mean_overlap(summary: Mapping[str, Any]) -> tuple[dict[str, float], dict[str, list[float]]]:
    distinctness = summary.get("distinctness") or {}
    return distinctness.get("overlap") or {}, (distinctness.get("intervals") or {}).get(
        "overlap"
    ) or {}


def _states_verdict(pca_summaries: Sequence[Mapping[str, Any]]) -> tuple[str, str]:
    """FLYNN's condition pairs overlap less than SmallWorldNet's: per pair, whether their
    bootstrap intervals of the Bhattacharyya overlap are apart, and in which direction."""
    by_model = {s.get("model"): s for s in pca_summaries}
    if REFERENCE_MODEL not in by_model or "smallworld" not in by_model:
        return (
            "cannot tell",
            "the run analysed the internal states of FLYNN and SmallWorldNet not both",
        )
    ours, our_intervals = _mean_overlap(by_model[REFERENCE_MODEL])
    theirs, their_intervals = _mean_overlap(by_model["smallworld"])
    pairs = sorted(set(our_intervals) & set(their_intervals))
    if not pairs:
        return "cannot tell", "no overlap intervals in the PCA summaries"
    apart_below = sum(our_intervals[p][1] < their_intervals[p][0] for p in pairs)
    apart_above = sum(our_intervals[p][0] > their_intervals[p][1] for p in pairs)
    verdict = _verdict(apart_below, apart_above, len(pairs))
    detail = "; ".join(
        f"{p.replace('|', ' vs ')}: FLYNN {ours[p]:.2f} [{our_intervals[p][0]:.2f}, "
        f"{our_intervals[p][1]:.2f}], SmallWorldNet {theirs[p]:.2f} [{their_intervals[p][0]:.2f}, "
        f"{their_intervals[p][1]:.2f}]"
        for p in pairs
    )
    return verdict, (
        f"Bhattacharyya overlap of each condition pair's PC1-PC2 distribution (1 = the same), "
        f"FLYNN below SmallWorldNet with intervals apart in {apart_below} of {len(pairs)} pairs, "
        f"above in {apart_above}: {detail}"
    )
