"""Internal-state analysis (paper Fig. 8): PCA of the hidden states over the evaluation
episodes of the four vision conditions, KDE of the first two components, and the linear
superposition test BF = BL + BR between the density peaks of blind (B), left-only (L),
right-only (R) and full (F) vision.

The states never sit in memory whole: the PCA is fitted by ``IncrementalPCA`` on batches read
from memory-mapped float16 .npy files (the evaluation keeps every ``state_stride``-th step), so
peak memory is a few batches plus the model (batches of ~64 MB, components x units).

Peaks. The 2-D peak (for the figure) is the maximum of the Gaussian KDE on a grid. The vector
test works in the first ``analysis.components`` components (the paper: 10), so its peaks are
the modes of the Gaussian KDE in as many dimensions, found by mean shift from the densest
sample. Both KDEs use Scott's rule, scipy's default and what seaborn's kdeplot (the authors'
figure) uses. Intervals come from resampling episodes (the same resampled episodes in every
condition: they share layouts), with the PCA basis fixed.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from scipy import stats
from sklearn.decomposition import IncrementalPCA

from flynn import roster
from flynn.analysis.table import MODEL_LABELS
from flynn.env.conditions import VISION_STUDY
from flynn.errors import FlynnError
from flynn.io import read_parquet, reading

FULL, LEFT, RIGHT, BLIND = VISION_STUDY
# float32 bytes of one IncrementalPCA batch. Each partial_fit costs O(units x (batch + k)^2),
# so the whole fit costs O(rows x units x (batch + k)): small batches are cheaper, down to the
# point where Python overhead shows (120 rows at 139,255 units, 4,000 rows at 4,000 units).
BATCH_BYTES = 64 * 2**20


@dataclass
class StateSource:
    """The kept hidden states of one (model, condition, shard) evaluation job."""

    condition: str
    states: np.ndarray  # (S, H) float16, memory-mapped
    seeds: np.ndarray  # (S,) episode seed of each row
    steps: np.ndarray  # (S,) step of each row


def open_sources(
    states_files: Sequence[str | Path], trajectory_files: Sequence[str | Path]
) -> list[StateSource]:
    """Pair each shard's states.npy with its trajectories (``state_row`` says which step a row
    is); states are memory-mapped, nothing is loaded."""
    if len(states_files) != len(trajectory_files):
        raise FlynnError(
            f"PCA inputs: {len(states_files)} states files but {len(trajectory_files)} "
            "trajectory files (expected one of each per shard)"
        )
    sources = []
    for states_path, steps_path in zip(states_files, trajectory_files, strict=True):
        with reading(states_path, "hidden-state array (npy)"):
            states = np.load(states_path, mmap_mode="r", allow_pickle=False)
        steps = read_parquet(
            steps_path,
            "trajectory table (parquet)",
            columns=["condition", "seed", "step", "state_row"],
        )
        kept = steps[steps["state_row"] >= 0].sort_values("state_row")
        if len(kept) != len(states) or (
            len(kept) and not np.array_equal(kept["state_row"], np.arange(len(states)))
        ):
            raise FlynnError(
                f"{states_path}: {len(states)} state rows but {steps_path} points at "
                f"{len(kept)} (expected the rows 0..{len(states) - 1} once each)"
            )
        if len(states) == 0:
            continue
        sources.append(
            StateSource(
                str(kept["condition"].iloc[0]),
                states,
                kept["seed"].to_numpy(dtype=np.int64),
                kept["step"].to_numpy(dtype=np.int64),
            )
        )
    return sources


def _batches(sources: Sequence[StateSource], rows: int) -> Iterator[np.ndarray]:
    for source in sources:
        for start in range(0, len(source.states), rows):
            yield np.asarray(source.states[start : start + rows], dtype=np.float32)


def fit_pca(
    sources: Sequence[StateSource], n_components: int, batch_rows: int | None = None
) -> IncrementalPCA:
    """IncrementalPCA of ``n_components`` (``analysis.components``; fewer when the states have
    fewer units or rows) over every kept row, streamed in batches (see the module docstring)."""
    width = sources[0].states.shape[1]
    total = sum(len(s.states) for s in sources)
    n_components = min(n_components, width, total)
    rows = batch_rows or max(4 * n_components, BATCH_BYTES // (4 * width))
    pca = IncrementalPCA(n_components=n_components)
    pending = None
    for batch in _batches(sources, rows):
        # IncrementalPCA needs >= n_components rows per call: carry short tails over.
        pending = batch if pending is None else np.concatenate([pending, batch])
        if len(pending) >= max(n_components, rows // 2):
            pca.partial_fit(pending)
            pending = None
    # A tail shorter than n_components after a fitted batch is left out of the fit (it is
    # still projected) rather than fitted alone.
    if pending is not None and (len(pending) >= n_components or pca.n_samples_seen_ == 0):
        pca.partial_fit(pending)
    return pca


def project(
    pca: IncrementalPCA, sources: Sequence[StateSource], rows: int | None = None
) -> pd.DataFrame:
    """Scores of every kept row: columns condition, seed, step, pc1..pcK (batches of the fit's
    size: sklearn works in float64 internally, so large batches would set the peak)."""
    rows = rows or max(1, BATCH_BYTES // (4 * sources[0].states.shape[1]))
    frames = []
    names = [f"pc{k + 1}" for k in range(pca.n_components_)]
    for source in sources:
        scores = np.concatenate([pca.transform(batch) for batch in _batches([source], rows)])
        frame = pd.DataFrame(scores, columns=names)
        frame.insert(0, "step", source.steps)
        frame.insert(0, "seed", source.seeds)
        frame.insert(0, "condition", source.condition)
        frames.append(frame)
    return pd.concat(frames, ignore_index=True)


def kde_mode(points: np.ndarray, max_starts: int = 500, iterations: int = 300) -> np.ndarray:
    """Mode of the Gaussian KDE (Scott's rule, full covariance) of ``points`` (N, D): mean shift
    from the densest of up to ``max_starts`` samples."""
    points = np.asarray(points, dtype=np.float64)
    if len(points) == 1:
        return points[0].copy()
    kde = stats.gaussian_kde(points.T)
    starts = points[np.linspace(0, len(points) - 1, min(max_starts, len(points))).astype(int)]
    x = starts[np.argmax(kde(starts.T))]
    precision = np.linalg.pinv(kde.covariance)
    scale = np.sqrt(np.trace(kde.covariance))
    for _ in range(iterations):
        delta = points - x
        weights = np.exp(-0.5 * np.einsum("nd,de,ne->n", delta, precision, delta))
        if weights.sum() <= 0:
            break
        moved = weights @ points / weights.sum()
        if np.linalg.norm(moved - x) < 1e-9 * max(scale, 1e-12):
            x = moved
            break
        x = moved
    return x


def kde_grid(
    points: np.ndarray, bounds: tuple[float, float, float, float], size: int = 200
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]:
    """2-D Gaussian KDE (Scott's rule) on a size x size grid: (xs, ys, density (size, size),
    peak (2,), bandwidth factor)."""
    xs = np.linspace(bounds[0], bounds[1], size)
    ys = np.linspace(bounds[2], bounds[3], size)
    grid_x, grid_y = np.meshgrid(xs, ys)
    kde = stats.gaussian_kde(np.asarray(points, dtype=np.float64).T)
    density = kde(np.vstack([grid_x.ravel(), grid_y.ravel()])).reshape(size, size)
    row, column = np.unravel_index(np.argmax(density), density.shape)
    return xs, ys, density, np.array([xs[column], ys[row]]), float(kde.factor)


def superposition(peaks: Mapping[str, np.ndarray]) -> dict[str, float]:
    """|BF|, |BL + BR|, their ratio and cosine, from the peaks of B, L, R and F."""
    b = np.asarray(peaks[BLIND])
    bf = np.asarray(peaks[FULL]) - b
    bl = np.asarray(peaks[LEFT]) - b
    br = np.asarray(peaks[RIGHT]) - b
    total = bl + br
    norm_bf, norm_total = float(np.linalg.norm(bf)), float(np.linalg.norm(total))
    cosine = (
        float(bf @ total / (norm_bf * norm_total)) if norm_bf * norm_total > 0 else float("nan")
    )
    return {
        "BF_norm": norm_bf,
        "BL_plus_BR_norm": norm_total,
        "BL_norm": float(np.linalg.norm(bl)),
        "BR_norm": float(np.linalg.norm(br)),
        "norm_ratio": norm_total / norm_bf if norm_bf > 0 else float("nan"),
        "cosine": cosine,
    }


def cosine_chance(
    scores: pd.DataFrame,
    columns: list[str],
    rng: np.random.Generator,
    samples: int,
    observed: float,
) -> dict[str, float]:
    """The cosine's chance level: the cosine of BF and BL + BR when each episode's four state
    sets get the four condition labels in a random order (the pairing by episode kept, what
    the condition did to the states destroyed), ``samples`` times. Returns the null's 95th
    percentile and the share of null cosines at least ``observed`` (+1 smoothing: never 0)."""
    by_episode = {
        seed: {
            condition: rows[columns].to_numpy() for condition, rows in group.groupby("condition")
        }
        for seed, group in scores.groupby("seed")
    }
    episodes = [sets for sets in by_episode.values() if set(sets) == set(VISION_STUDY)]
    conditions = list(VISION_STUDY)
    null = []
    for _ in range(samples):
        pooled: dict[str, list[np.ndarray]] = {c: [] for c in conditions}
        for sets in episodes:
            for condition, source in zip(conditions, rng.permutation(conditions), strict=True):
                pooled[condition].append(sets[source])
        peaks = {c: kde_mode(np.concatenate(parts)) for c, parts in pooled.items()}
        null.append(superposition(peaks)["cosine"])
    null = np.array([c for c in null if not np.isnan(c)])
    if not null.size:
        return {"samples": samples, "quantile_95": float("nan"), "p_value": float("nan")}
    return {
        "samples": samples,
        "quantile_95": float(np.quantile(null, 0.95)),
        "p_value": float((1 + (null >= observed).sum()) / (1 + null.size)),
    }


# The grid the distributions' overlap and entropy are integrated on: coarse, as their bootstrap
# evaluates four KDEs on it per draw; the figure's grid is finer.
DISTINCTNESS_GRID = 48


def distinctness(
    points: Mapping[str, np.ndarray], bounds: tuple[float, float, float, float]
) -> dict[str, dict[str, float]]:
    """How distinct the conditions' PC1-PC2 distributions are: ``overlap`` per pair "a|b",
    the Bhattacharyya coefficient of their KDEs (sum of sqrt(p_a p_b) dA: 1 for the same
    distribution, 0 for disjoint ones), and ``entropy`` per condition, the differential
    entropy -sum(p log p) dA of its KDE (nats; lower: more concentrated). points: {condition:
    (N, 2) PC1-PC2 scores}; each KDE is normalised on the common grid over ``bounds``."""
    xs = np.linspace(bounds[0], bounds[1], DISTINCTNESS_GRID)
    ys = np.linspace(bounds[2], bounds[3], DISTINCTNESS_GRID)
    area = (xs[1] - xs[0]) * (ys[1] - ys[0])
    grid = np.vstack([g.ravel() for g in np.meshgrid(xs, ys)])
    densities = {}
    for condition, xy in points.items():
        density = stats.gaussian_kde(np.asarray(xy, dtype=np.float64).T)(grid)
        densities[condition] = density / (density.sum() * area)
    conditions = [c for c in VISION_STUDY if c in densities]
    overlap = {
        f"{a}|{b}": float(np.sqrt(densities[a] * densities[b]).sum() * area)
        for i, a in enumerate(conditions)
        for b in conditions[i + 1 :]
    }
    entropy = {}
    for condition in conditions:
        p = densities[condition]
        positive = p > 0
        entropy[condition] = float(-(p[positive] * np.log(p[positive])).sum() * area)
    return {"overlap": overlap, "entropy": entropy}


def _resampled_episodes(
    scores: pd.DataFrame, columns: list[str], rng: np.random.Generator, samples: int
) -> Iterator[dict[str, np.ndarray]]:
    """``samples`` bootstrap draws of the episodes every condition has, with replacement and
    the same episodes in every condition: per draw, {condition: the drawn episodes' rows of
    ``columns``}."""
    seeds = np.array(
        sorted(set.intersection(*(set(g["seed"]) for _, g in scores.groupby("condition"))))
    )
    by_condition = {
        condition: {seed: rows[columns].to_numpy() for seed, rows in group.groupby("seed")}
        for condition, group in scores.groupby("condition")
    }
    for _ in range(samples):
        chosen = rng.choice(seeds, size=len(seeds), replace=True)
        yield {c: np.concatenate([rows[s] for s in chosen]) for c, rows in by_condition.items()}


def _percentile_interval(values: Sequence[float], confidence: float) -> list[float]:
    tail = (1 - confidence) / 2
    return [float(np.quantile(values, tail)), float(np.quantile(values, 1 - tail))]


def bootstrap_distinctness(
    scores: pd.DataFrame,
    bounds: tuple[float, float, float, float],
    rng: np.random.Generator,
    samples: int,
    confidence: float,
) -> dict[str, dict[str, list[float]]]:
    """Percentile intervals of :func:`distinctness` over episodes resampled with replacement
    (the same episodes in every condition)."""
    draws = [
        distinctness(points, bounds)
        for points in _resampled_episodes(scores, ["pc1", "pc2"], rng, samples)
    ]
    return {
        kind: {
            key: _percentile_interval([d[kind][key] for d in draws], confidence)
            for key in draws[0][kind]
        }
        for kind in draws[0]
    }


def _peaks(scores: pd.DataFrame, columns: list[str]) -> dict[str, np.ndarray]:
    return {
        condition: kde_mode(group[columns].to_numpy())
        for condition, group in scores.groupby("condition")
    }


def bootstrap_superposition(
    scores: pd.DataFrame,
    columns: list[str],
    rng: np.random.Generator,
    samples: int,
    confidence: float,
) -> dict[str, list[float]]:
    """Percentile intervals of :func:`superposition` over episodes resampled with replacement
    (the same resampled episodes in all four conditions)."""
    draws = [
        superposition({condition: kde_mode(rows) for condition, rows in points.items()})
        for points in _resampled_episodes(scores, columns, rng, samples)
    ]
    return {key: _percentile_interval([d[key] for d in draws], confidence) for key in draws[0]}


def analyse(
    model: str,
    sources: Sequence[StateSource],
    *,
    n_components: int,
    bootstrap_samples: int,
    confidence: float,
    rng: np.random.Generator,
    batch_rows: int | None = None,
    log: Callable[[str], None] = print,
) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """The whole analysis of one training run of a model: (summary for its pca.json, arrays
    for the figure). ``n_components``, ``bootstrap_samples`` and ``confidence`` are the
    configuration's ``analysis.components``, ``analysis.bootstrap_samples`` and
    ``analysis.confidence``."""
    present = {s.condition for s in sources}
    missing = [c for c in VISION_STUDY if c not in present]
    if missing:
        raise FlynnError(
            f"PCA of {model}: no kept hidden states for {', '.join(missing)} (expected the four "
            "vision conditions; check evaluation.state_stride and evaluation.state_conditions)"
        )
    rows = sum(len(s.states) for s in sources)
    log(
        f"pca {model}: fitting {n_components} components on {rows} states of "
        f"{sources[0].states.shape[1]} units"
    )
    pca = fit_pca(sources, n_components, batch_rows)
    scores = project(pca, sources)
    columns = [f"pc{k + 1}" for k in range(pca.n_components_)]
    peaks = _peaks(scores, columns)
    result = superposition(peaks)
    log(
        f"pca {model}: |BF| {result['BF_norm']:.3f}, |BL+BR| {result['BL_plus_BR_norm']:.3f}, "
        f"cosine {result['cosine']:.4f}; bootstrap x{bootstrap_samples}"
    )
    intervals = (
        bootstrap_superposition(scores, columns, rng, bootstrap_samples, confidence)
        if bootstrap_samples
        else {}
    )

    bounds = _plane_bounds(scores)
    arrays: dict[str, np.ndarray] = {"explained_variance_ratio": pca.explained_variance_ratio_}
    peaks_2d, factors = _densities(scores, bounds, arrays)
    chance = (
        cosine_chance(scores, columns, rng, bootstrap_samples, result["cosine"])
        if bootstrap_samples
        else {}
    )
    points_2d = {c: g[["pc1", "pc2"]].to_numpy() for c, g in scores.groupby("condition")}
    distinct = distinctness(points_2d, bounds)
    if bootstrap_samples:
        distinct["intervals"] = bootstrap_distinctness(
            scores, bounds, rng, bootstrap_samples, confidence
        )
    summary = _summary(model, sources, scores, pca, peaks, result, arrays, peaks_2d, factors)
    summary["distinctness"] = distinct
    summary["cosine_chance"] = chance
    summary["bootstrap"] = {
        "samples": bootstrap_samples,
        "confidence": confidence,
        "intervals": intervals,
    }
    return summary, arrays


def _plane_bounds(scores: pd.DataFrame) -> tuple[float, float, float, float]:
    """(x low, x high, y low, y high) of the PC1-PC2 plane the densities are drawn on: the
    scores' range with a tenth of it added each side."""
    xy = scores[["pc1", "pc2"]].to_numpy()
    span = xy.max(axis=0) - xy.min(axis=0)
    low, high = xy.min(axis=0) - 0.1 * span, xy.max(axis=0) + 0.1 * span
    return (low[0], high[0], low[1], high[1])


def _densities(
    scores: pd.DataFrame,
    bounds: tuple[float, float, float, float],
    arrays: dict[str, np.ndarray],
) -> tuple[dict[str, list[float]], dict[str, float]]:
    """Each condition's KDE on the plane's grid, its density and peak added to ``arrays`` (the
    figure's): (peaks, bandwidth factors) per condition."""
    peaks_2d, factors = {}, {}
    for condition, group in scores.groupby("condition"):
        xs, ys, density, peak, factor = kde_grid(group[["pc1", "pc2"]].to_numpy(), bounds)
        arrays[f"{condition}_density"] = density
        arrays[f"{condition}_peak"] = peak
        arrays["grid_x"], arrays["grid_y"] = xs, ys
        peaks_2d[condition] = peak.tolist()
        factors[condition] = factor
    return peaks_2d, factors


def _summary(
    model: str,
    sources: Sequence[StateSource],
    scores: pd.DataFrame,
    pca: Any,
    peaks: Mapping[str, np.ndarray],
    result: dict[str, Any],
    arrays: Mapping[str, np.ndarray],
    peaks_2d: Mapping[str, list[float]],
    factors: Mapping[str, float],
) -> dict[str, Any]:
    """pca.json's record of the analysis (its bootstrap sections are added by the caller)."""
    rows = sum(len(s.states) for s in sources)
    return {
        "model": model,
        "units": int(sources[0].states.shape[1]),
        "states": int(rows),
        "states_per_condition": {c: int(n) for c, n in scores["condition"].value_counts().items()},
        "episodes_per_condition": {
            c: int(g["seed"].nunique()) for c, g in scores.groupby("condition")
        },
        "pca": {
            "components": int(pca.n_components_),
            "explained_variance_ratio": pca.explained_variance_ratio_.tolist(),
            "explained_variance_total": float(pca.explained_variance_ratio_.sum()),
            "method": "sklearn IncrementalPCA on memory-mapped float16 states",
        },
        "kde": {
            "bandwidth": "Scott's rule (scipy.stats.gaussian_kde default; seaborn kdeplot's too)",
            "factor_2d": factors,
            "peaks_2d": peaks_2d,
            "grid": [len(arrays["grid_x"]), len(arrays["grid_y"])],
        },
        "peaks": {c: p.tolist() for c, p in peaks.items()},
        "superposition": result,
        "superposition_2d": superposition({c: np.asarray(p) for c, p in peaks_2d.items()}),
        # Beyond the paper (added by the caller): its "distinct clusters" and "broad,
        # overlapping distributions" (distinctness), and what cosine shuffled conditions give.
    }


def _interval(intervals: Mapping[str, Sequence[float]], key: str, digits: int) -> str:
    if key not in intervals:
        return ""
    low, high = intervals[key]
    return f" [{low:.{digits}f}, {high:.{digits}f}]"


# LaTeX command names take letters only (the roster's macro); the table rows use the labels.
MACRO_NAMES = {model.name: model.macro for model in roster.ROSTER}


# The pair whose overlap the summary quotes: full vision against blindness, the two ends.
OVERLAP_PAIR = f"{FULL}|{BLIND}"


def _run_values(summary: Mapping[str, Any]) -> dict[str, float]:
    """The quoted numbers of one training run's analysis: the paper's four, then the norm
    ratio |BL+BR| / |BF| and the full-blind overlap (NaN in an analysis from before it)."""
    result = summary["superposition"]
    overlap = summary.get("distinctness", {}).get("overlap", {}).get(OVERLAP_PAIR, float("nan"))
    return {
        "BF": result["BF_norm"],
        "BLBR": result["BL_plus_BR_norm"],
        "Cosine": result["cosine"],
        "Variance": 100 * summary["pca"]["explained_variance_total"],
        "Ratio": (
            result["BL_plus_BR_norm"] / result["BF_norm"] if result["BF_norm"] > 0 else float("nan")
        ),
        "OverlapBF": overlap,
        "CosineChance": summary.get("cosine_chance", {}).get("quantile_95", float("nan")),
    }


DIGITS = {
    "BF": 2,
    "BLBR": 2,
    "Cosine": 4,
    "Variance": 1,
    "Ratio": 3,
    "OverlapBF": 2,
    "CosineChance": 4,
}
INTERVAL_KEYS = {
    "BF": "BF_norm",
    "BLBR": "BL_plus_BR_norm",
    "Cosine": "cosine",
    "Ratio": "norm_ratio",
    "OverlapBF": "overlap_BF",
}


def _run_intervals(summary: Mapping[str, Any]) -> dict[str, list[float]]:
    """One run's bootstrap intervals, the full-blind overlap's among them."""
    intervals = dict(summary.get("bootstrap", {}).get("intervals", {}))
    overlap = summary.get("distinctness", {}).get("intervals", {}).get("overlap", {})
    if OVERLAP_PAIR in overlap:
        intervals["overlap_BF"] = overlap[OVERLAP_PAIR]
    return intervals


def _over_runs(summaries: Sequence[Mapping[str, Any]]) -> tuple[dict[str, float], dict]:
    """(values, intervals) of one model: its run's, or with several training runs the mean
    over the runs and, in place of the bootstrap interval, the range across runs."""
    if len(summaries) == 1:
        return _run_values(summaries[0]), _run_intervals(summaries[0])
    per_run = [_run_values(s) for s in summaries]
    values = {key: float(np.mean([v[key] for v in per_run])) for key in DIGITS}
    ranges = {
        INTERVAL_KEYS[key]: [min(v[key] for v in per_run), max(v[key] for v in per_run)]
        for key in INTERVAL_KEYS
    }
    return values, ranges


def summary_latex(summaries: Sequence[Mapping[str, Any]], comment: str = "") -> str:
    """The numbers the paper quotes, as macros (\\pcaFLYNNBF, \\pcaFLYNNBLBR, \\pcaFLYNNCosine,
    \\pcaFLYNNVariance, likewise for SmallWorldNet) and a small tabular, ready to \\input.

    One row per model. With one training run per model the intervals are that run's bootstrap
    intervals; with several the values are means over the runs and the brackets their range
    across runs (a comment line in the file says so)."""
    lines = [f"% {line}" for line in comment.splitlines()] if comment else []
    rows = []
    by_model: dict[str, list[Mapping[str, Any]]] = {}
    for summary in summaries:
        by_model.setdefault(summary["model"], []).append(summary)
    runs = max(len(group) for group in by_model.values()) if by_model else 1
    for model, group in by_model.items():
        name = MACRO_NAMES.get(model, model)
        numbers, intervals = _over_runs(group)
        if len(group) > 1:  # every run's numbers, and the ratio the vector test is about
            for summary in group:
                run = _run_values(summary)
                lines.append(
                    f"% {name} training run {summary.get('training_seed', '?')}: "
                    f"|BF| {run['BF']:.3f}, |BL+BR| {run['BLBR']:.3f}, "
                    f"ratio {run['BLBR'] / run['BF']:.3f}, cosine {run['Cosine']:.4f}"
                )
        values = {key: f"{numbers[key]:.{DIGITS[key]}f}" for key in DIGITS}
        for key, value in values.items():
            lines.append(rf"\providecommand{{\pca{name}{key}}}{{{value}}}")
        label = MODEL_LABELS.get(model, model)
        rows.append(
            f"{label} & {values['BF']}{_interval(intervals, 'BF_norm', 2)} & "
            f"{values['BLBR']}{_interval(intervals, 'BL_plus_BR_norm', 2)} & "
            f"{values['Ratio']}{_interval(intervals, 'norm_ratio', 3)} & "
            f"{values['Cosine']}{_interval(intervals, 'cosine', 4)} & "
            f"{values['CosineChance']} & "
            f"{values['OverlapBF']}{_interval(intervals, 'overlap_BF', 2)} & "
            f"{values['Variance']} \\\\"
        )
    if runs > 1:
        lines.append(
            f"% means over {runs} training runs per model; brackets: the range across the runs"
        )
    # The components the runs fitted: analysis.components, fewer where the states have fewer.
    fitted = "/".join(str(k) for k in sorted({int(s["pca"]["components"]) for s in summaries}))
    lines += [
        r"\begin{tabular}{l c c c c c c c}",
        r"\toprule",
        r"Model & $\vert\vec{BF}\vert$ & $\vert\vec{BL}+\vec{BR}\vert$ & ratio & cosine & "
        r"chance (95\,\%) & "
        rf"overlap F--B & variance of {fitted or 'the'} PCs (\%) \\",
        r"\midrule",
        *rows,
        r"\bottomrule",
        r"\end{tabular}",
    ]
    return "\n".join(lines) + "\n"
