"""The variants' table (results/controls.csv and .tex): each variant model (roster.Model
.variant_of, the CNNs trained without camera dropout) beside its base model and FLYNN in the
vision conditions, with McNemar's exact test of the variant against its base.

The paper states that EfficientNet and MobileNet "would fail entirely without dropout
training, i.e., success rates were 0 %" (docs/sources.md, P28) and gives no table; this one
puts the claim's numbers on the same episodes as Table 1's.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from flynn import roster
from flynn.analysis.table import CONDITION_LABELS, MODEL_LABELS, REFERENCE_MODEL, ordered
from flynn.errors import FlynnError
from flynn.evaluate.stats import mcnemar_exact, wilson_interval

# The conditions the no-dropout claim is about, after the training arena for comparison.
CONDITIONS = ("checker", "left_eye", "right_eye", "blind")
COLUMNS = (
    "condition",
    "model",
    "base_model",
    "episodes",
    "successes",
    "success_rate",
    "success_low",
    "success_high",
    "mcnemar_p",
    "only_base",
    "only_variant",
    "differs",
)


def _paired(episodes: pd.DataFrame, model: str) -> pd.Series:
    """``model``'s success per (training run, episode seed)."""
    rows = episodes[episodes["model"] == model]
    runs = rows["training_seed"] if "training_seed" in rows else pd.Series(0, index=rows.index)
    return pd.Series(
        rows["success"].to_numpy(dtype=bool),
        index=pd.MultiIndex.from_arrays([runs.to_numpy(), rows["seed"].to_numpy()]),
    )


def summarise_variants(
    episodes: pd.DataFrame, *, confidence: float, significance: float
) -> pd.DataFrame:
    """One row per (condition, model) of FLYNN, every variant and its base in ``episodes``
    (per-episode rows: model, condition, seed, success, and training_seed where there are
    several runs): success with its Wilson interval; for a variant, McNemar's exact test
    against its base on the (training run, episode) pairs both ran."""
    variants = [m for m in ordered(episodes["model"], MODEL_LABELS) if roster.by_name(m).variant_of]
    if not variants:
        raise FlynnError("controls: no variant model among the evaluated models")
    shown: list[str] = [REFERENCE_MODEL] if REFERENCE_MODEL in set(episodes["model"]) else []
    for variant in variants:
        base = roster.by_name(variant).variant_of
        if base not in set(episodes["model"]):
            raise FlynnError(
                f"controls: {variant} is compared with {base}, which has no evaluation among "
                "the inputs (train both: dagger.models)"
            )
        shown += [base, variant]
    rows = []
    for condition in [c for c in CONDITIONS if c in set(episodes["condition"])]:
        in_condition = episodes[episodes["condition"] == condition]
        for model in dict.fromkeys(shown):
            success = _paired(in_condition, model)
            n, solved = len(success), int(success.sum())
            low, high = wilson_interval(solved, n, confidence)
            row: dict[str, Any] = {
                "condition": condition,
                "model": model,
                "base_model": roster.by_name(model).variant_of or "",
                "episodes": n,
                "successes": solved,
                "success_rate": solved / n if n else np.nan,
                "success_low": low,
                "success_high": high,
                "mcnemar_p": np.nan,
                "only_base": np.nan,
                "only_variant": np.nan,
                "differs": False,
            }
            if row["base_model"]:
                base = _paired(in_condition, row["base_model"])
                shared = success.index.intersection(base.index)
                p, only_base, only_variant = mcnemar_exact(
                    base.loc[shared].to_numpy(), success.loc[shared].to_numpy()
                )
                row.update(
                    mcnemar_p=p,
                    only_base=only_base,
                    only_variant=only_variant,
                    differs=bool(p < significance),
                )
            rows.append(row)
    return pd.DataFrame(rows, columns=list(COLUMNS))


def render_latex(
    summary: pd.DataFrame, *, caption: str, significance: float, header_comment: str = ""
) -> str:
    """The variants' table as a ``table`` fragment (needs booktabs and multirow)."""
    lines = [f"% {line}" for line in header_comment.splitlines()] if header_comment else []
    lines += [
        "% Needs \\usepackage{booktabs} and \\usepackage{multirow}.",
        r"\begin{table}[t]",
        r"\centering",
        rf"\caption[{caption.split('. ', 1)[0]}]{{\small{{}}{caption}}}",
        r"\label{tab:variants}",
        r"\small",
        r"\begin{tabular}{llcc}",
        r"\toprule",
        r"\textbf{Condition} & \textbf{Model} & \textbf{Success (\%)} & "
        r"\textbf{vs.\ base (only base / only variant)} \\",
    ]
    for condition, group in summary.groupby("condition", sort=False):
        lines.append(r"\midrule")
        name = CONDITION_LABELS.get(condition, condition).replace("\\\\ ", " ")
        for k, (_, row) in enumerate(group.iterrows()):
            first = rf"\multirow{{{len(group)}}}{{*}}{{{name}}}" if k == 0 else ""
            rate = (
                f"{100 * row['success_rate']:.1f} "
                f"[{100 * row['success_low']:.1f}, {100 * row['success_high']:.1f}]"
            )
            test = ""
            if row["base_model"]:
                mark = "$^{*}$" if row["differs"] else ""
                test = (
                    f"$p={row['mcnemar_p']:.2g}${mark} "
                    f"({int(row['only_base'])} / {int(row['only_variant'])})"
                )
            model = MODEL_LABELS.get(row["model"], row["model"])
            lines.append(f"{first} & {model} & {rate} & {test} \\\\")
    lines += [
        r"\bottomrule",
        r"\end{tabular}",
        r"\\[2pt]",
        r"{\footnotesize Success with its 95\,\% Wilson interval over the (training run, "
        r"episode) pairs; the test is McNemar's exact test of the variant against its base model "
        rf"on the pairs both ran, $^{{*}}$: $p<{significance:g}$.}}",
        r"\end{table}",
    ]
    return "\n".join(lines) + "\n"


def caption(summary: pd.DataFrame, run_phrase: str, commit: str) -> str:
    """What the table shows, the paper's statement it tests, and the run that made it."""
    variants = [m for m in dict.fromkeys(summary["model"]) if roster.by_name(m).variant_of]
    named = ", ".join(MODEL_LABELS.get(m, m) for m in variants)
    n = int(summary["episodes"].max()) if len(summary) else 0
    return (
        f"The CNNs trained without camera dropout ({named}) beside the same CNNs trained with "
        "it and FLYNN, on the same episodes as Table~\\ref{tab:performance} "
        f"($n={n}$ per row). The paper states that without dropout training the CNNs' success "
        f"with one eye or none is 0\\,\\%. {run_phrase}, commit \\texttt{{{commit[:12]}}}."
    )
