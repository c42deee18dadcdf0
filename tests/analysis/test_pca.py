"""PCA / KDE / superposition on synthetic states where BF = BL + BR holds, and where not."""

import json

import numpy as np
import pandas as pd
import pytest

from flynn.analysis import pca
from flynn.analysis.results import build_pca, build_pca_figure, build_pca_summary
from flynn.errors import FlynnError

UNITS = 40


def _write_states(folder, centres, episodes=12, steps=30, noise=0.05, seed=0):
    """One shard per condition: states = centre + noise (+ a per-episode offset shared by all
    conditions, as a layout would), with the trajectory rows that point at them."""
    rng = np.random.default_rng(seed)
    layout = rng.normal(0, 0.03, (episodes, UNITS))
    states_files, trajectory_files = [], []
    for condition, centre in centres.items():
        rows = []
        for e in range(episodes):
            rows.append(centre + layout[e] + rng.normal(0, noise, (steps, UNITS)))
        states = np.concatenate(rows).astype(np.float16)
        kept_steps = np.tile(np.arange(steps) * 5, episodes)
        frame = pd.DataFrame(
            {
                "condition": condition,
                "seed": np.repeat(np.arange(1, episodes + 1), steps),
                "step": kept_steps,
                "state_row": np.arange(len(states)),
            }
        )
        # An unkept step between kept ones, as the evaluation writes them.
        frame = pd.concat([frame, frame.head(1).assign(step=1, state_row=-1)], ignore_index=True)
        states_path = folder / f"{condition}.states.npy"
        np.save(states_path, states)
        frame.to_parquet(folder / f"{condition}.trajectories.parquet")
        states_files.append(states_path)
        trajectory_files.append(folder / f"{condition}.trajectories.parquet")
    return states_files, trajectory_files


def _centres(additive, seed=3):
    rng = np.random.default_rng(seed)
    blind, left, right = (rng.normal(0, 1, UNITS) for _ in range(3))
    full = left + right - blind
    if not additive:
        full = full + 2.5 * rng.normal(0, 1, UNITS)  # F pushed away from L + R - B
    return {"blind": blind, "left_eye": left, "right_eye": right, "checker": full}


def _analyse(tmp_path, additive, bootstrap=0):
    states, steps = _write_states(tmp_path, _centres(additive))
    sources = pca.open_sources(states, steps)
    return pca.analyse(
        "flynn",
        sources,
        n_components=10,
        bootstrap_samples=bootstrap,
        confidence=0.95,
        rng=np.random.default_rng(0),
        batch_rows=64,  # several IncrementalPCA batches, and a short tail
        log=lambda _: None,
    )


def test_exact_superposition_gives_cosine_one_and_equal_magnitudes(tmp_path):
    summary, arrays = _analyse(tmp_path, additive=True, bootstrap=20)
    result = summary["superposition"]
    assert result["cosine"] == pytest.approx(1.0, abs=2e-3)
    assert result["BL_plus_BR_norm"] == pytest.approx(result["BF_norm"], rel=0.03)
    assert summary["pca"]["components"] == 10
    assert 0.9 < summary["pca"]["explained_variance_total"] <= 1.0 + 1e-9
    low, high = summary["bootstrap"]["intervals"]["cosine"]
    assert low <= result["cosine"] + 1e-9 and high <= 1.0 + 1e-9 and low > 0.99
    assert arrays["checker_density"].shape == (200, 200)
    assert set(summary["peaks"]) == {"blind", "left_eye", "right_eye", "checker"}
    assert summary["states_per_condition"]["blind"] == 12 * 30


def test_broken_superposition_is_detected(tmp_path):
    result = _analyse(tmp_path, additive=False)[0]["superposition"]
    # The peaks sit at the planted centres (noise and layout offsets average out), so the test
    # recovers the planted geometry, not merely "something is off": cosine 0.749, ratio 0.734.
    centres = _centres(additive=False)
    bf = centres["checker"] - centres["blind"]
    total = centres["left_eye"] + centres["right_eye"] - 2 * centres["blind"]
    cosine = bf @ total / (np.linalg.norm(bf) * np.linalg.norm(total))
    assert result["cosine"] == pytest.approx(cosine, abs=0.005)
    assert result["BF_norm"] == pytest.approx(np.linalg.norm(bf), rel=0.02)
    assert result["BL_plus_BR_norm"] == pytest.approx(np.linalg.norm(total), rel=0.02)
    assert result["norm_ratio"] == pytest.approx(
        np.linalg.norm(total) / np.linalg.norm(bf), rel=0.01
    )
    assert result["cosine"] < 0.9 and result["norm_ratio"] < 0.8


def test_incremental_pca_matches_the_full_decomposition(tmp_path):
    states, steps = _write_states(tmp_path, _centres(True), episodes=4)
    sources = pca.open_sources(states, steps)
    streamed = pca.fit_pca(sources, 5, batch_rows=50)
    everything = np.concatenate([np.asarray(s.states, dtype=np.float64) for s in sources])
    centred = everything - everything.mean(axis=0)
    singular = np.linalg.svd(centred, compute_uv=False)
    exact = singular[:5] ** 2 / (singular**2).sum()
    # The leading components match; the noise floor is only approximated by a streamed fit.
    np.testing.assert_allclose(streamed.explained_variance_ratio_, exact, rtol=0.02, atol=2e-5)


def test_kde_mode_finds_the_densest_cluster():
    rng = np.random.default_rng(0)
    points = np.concatenate([rng.normal(3.0, 0.2, (400, 3)), rng.normal(-2.0, 0.2, (100, 3))])
    np.testing.assert_allclose(pca.kde_mode(points), [3.0, 3.0, 3.0], atol=0.1)


def test_mismatched_state_rows_and_missing_conditions_fail_clearly(tmp_path):
    states, steps = _write_states(tmp_path, _centres(True), episodes=2)
    with pytest.raises(FlynnError, match="3 states files but 4 trajectory files"):
        pca.open_sources(states[:1] + states[2:], steps)
    sources = pca.open_sources(states[1:], steps[1:])
    with pytest.raises(FlynnError, match="no kept hidden states for blind"):
        pca.analyse(
            "flynn",
            sources,
            n_components=10,
            bootstrap_samples=0,
            confidence=0.95,
            rng=np.random.default_rng(0),
            log=lambda _: None,
        )
    # Every shard is checked, not only the first: here the last has too few rows.
    np.save(states[-1], np.zeros((3, UNITS), dtype=np.float16))
    with pytest.raises(FlynnError, match=r"checker\.states\.npy: 3 state rows but .* points at 60"):
        pca.open_sources(states, steps)
    # The right number of rows, pointed at wrongly (row 1 never, row 0 twice), is caught too.
    frame = pd.read_parquet(steps[0])
    frame.loc[frame["state_row"] == 1, "state_row"] = 0
    frame.to_parquet(steps[0])
    with pytest.raises(FlynnError, match=r"60 state rows but .* \(expected the rows 0\.\.59 once"):
        pca.open_sources(states[:1], steps[:1])


def test_outputs_json_npz_figure_and_latex(tmp_path):
    states, steps = _write_states(tmp_path, _centres(True), episodes=4)
    analysis = {"components": 10, "bootstrap_samples": 5, "confidence": 0.9}
    outputs = {}
    for model in ("flynn", "smallworld"):
        outputs[model] = (tmp_path / f"pca_{model}.json", tmp_path / f"{model}.npz")
        build_pca(model, states, steps, analysis, 0, *outputs[model], log=lambda _: None)
    summary = json.loads(outputs["flynn"][0].read_text())
    assert summary["bootstrap"]["samples"] == 5 and "Scott" in summary["kde"]["bandwidth"]
    stamp = {"commit": "abc", "config_sha256": "123", "preset": "tiny", "connectome_source": "x"}
    npz = [outputs[m][1] for m in ("flynn", "smallworld")]
    build_pca_figure(npz, ["flynn", "smallworld"], stamp, tmp_path / "f.pdf", tmp_path / "f.png")
    assert (tmp_path / "f.png").stat().st_size > 10_000
    tex = tmp_path / "pca_summary.tex"
    build_pca_summary([outputs[m][0] for m in ("flynn", "smallworld")], stamp, tex)
    text = tex.read_text()
    cosine = summary["superposition"]["cosine"]
    assert rf"\providecommand{{\pcaFLYNNCosine}}{{{cosine:.4f}}}" in text
    # Beyond the paper's four: the norm ratio and the full-blind overlap, with intervals.
    ratio = summary["superposition"]["BL_plus_BR_norm"] / summary["superposition"]["BF_norm"]
    assert rf"\providecommand{{\pcaFLYNNRatio}}{{{ratio:.3f}}}" in text
    overlap = summary["distinctness"]["overlap"]["checker|blind"]
    assert rf"\providecommand{{\pcaFLYNNOverlapBF}}{{{overlap:.2f}}}" in text
    low, high = summary["distinctness"]["intervals"]["overlap"]["checker|blind"]
    assert f"{overlap:.2f} [{low:.2f}, {high:.2f}]" in text
    assert set(summary["distinctness"]["entropy"]) == {"checker", "left_eye", "right_eye", "blind"}
    chance = summary["cosine_chance"]
    assert chance["samples"] == 5 and 0 < chance["p_value"] <= 1
    assert rf"\providecommand{{\pcaFLYNNCosineChance}}{{{chance['quantile_95']:.4f}}}" in text
    assert r"\pcaSmallWorldNetBF" in text and r"\begin{tabular}" in text
    assert text.startswith("% flynn PCA summary; commit abc")


def _summary(model, run, bf, blbr, cosine, variance, components=10):
    return {
        "model": model,
        "training_seed": run,
        "superposition": {"BF_norm": bf, "BL_plus_BR_norm": blbr, "cosine": cosine},
        "pca": {"explained_variance_total": variance, "components": components},
        "bootstrap": {"intervals": {"BF_norm": [bf - 0.1, bf + 0.1]}},
    }


def test_the_summary_of_several_runs_averages_them_and_lists_each():
    runs = [_summary("flynn", 0, 1.0, 0.8, 0.90, 0.5), _summary("flynn", 1, 2.0, 1.2, 0.70, 0.7)]
    text = pca.summary_latex([*runs, _summary("smallworld", 0, 3.0, 1.0, 0.5, 0.4)])
    assert r"\providecommand{\pcaFLYNNBF}{1.50}" in text
    assert r"\providecommand{\pcaFLYNNCosine}{0.8000}" in text
    assert r"\providecommand{\pcaFLYNNVariance}{60.0}" in text
    # Brackets: the range across runs, not one run's bootstrap interval.
    assert "FLYNN & 1.50 [1.00, 2.00] & 1.00 [0.80, 1.20]" in text
    assert "% FLYNN training run 1: |BF| 2.000, |BL+BR| 1.200, ratio 0.600" in text
    assert "means over 2 training runs per model" in text
    # One run of SmallWorldNet: its own bootstrap interval, as with a single run.
    assert "SmallWorldNet & 3.00 [2.90, 3.10]" in text
    single = pca.summary_latex(runs[:1])
    assert "training run" not in single and "FLYNN & 1.00 [0.90, 1.10]" in single
    assert r"variance of 10 PCs (\%)" in text


def test_the_summary_names_the_components_the_runs_fitted():
    # analysis.components: 5, and a model whose states have only 3 units.
    text = pca.summary_latex(
        [
            _summary("flynn", 0, 1.0, 0.8, 0.9, 0.5, 5),
            _summary("mobilenet", 0, 1.0, 0.8, 0.9, 0.5, 3),
        ]
    )
    assert r"variance of 3/5 PCs (\%)" in text and "10 PCs" not in text
    assert r"\providecommand{\pcamobilenetBF}{1.00}" in text  # CNNs: their names as macros


def test_the_rewired_control_has_letter_only_macros_and_its_label_in_the_table():
    text = pca.summary_latex([_summary("rewired", 0, 2.0, 1.9, 0.98, 0.9)])
    assert r"\providecommand{\pcaRewiredFlyBF}{2.00}" in text
    assert "Rewired fly & 2.00 [1.90, 2.10]" in text


def test_fig8_draws_bl_plus_br_dashed_from_the_blind_peak():
    import matplotlib.pyplot as plt

    from flynn.analysis import figures

    grid = np.linspace(-3, 3, 5)
    arrays = {"grid_x": grid, "grid_y": grid, "explained_variance_ratio": np.array([0.5, 0.2])}
    peaks = {"blind": (0.0, 0.0), "left_eye": (1.0, 0.5), "right_eye": (0.5, 1.0)}
    peaks["checker"] = (1.4, 1.6)
    for condition, peak in peaks.items():
        arrays[f"{condition}_peak"] = np.array(peak)
        centre = np.array(peak)[:, None, None]
        mesh = np.stack(np.meshgrid(grid, grid))
        arrays[f"{condition}_density"] = np.exp(-((mesh - centre) ** 2).sum(axis=0))
    fig = figures.pca_figure([("FLYNN", arrays)])
    (ax,) = fig.axes
    arrows = [(a.xy, a.xyann, a.arrow_patch.get_linestyle()) for a in ax.texts]
    assert len(arrows) == 4  # BL, BR, BF and their sum
    tip, tail, style = arrows[-1]
    assert np.allclose(tip, (1.5, 1.5)) and np.allclose(tail, (0.0, 0.0))  # L + R - B
    assert style == "--" and all(s != "--" for _, _, s in arrows[:3])
    assert "BL + BR" in [text.get_text() for text in ax.get_legend().get_texts()]
    plt.close(fig)


def test_distinctness_tells_one_distribution_from_two_far_apart():
    rng = np.random.default_rng(0)
    same = rng.normal(size=(2000, 2))
    points = {
        "checker": same,
        "left_eye": rng.normal(size=(2000, 2)),  # the same distribution, other draws
        "right_eye": rng.normal(size=(2000, 2)) + np.array([12.0, 0.0]),  # far away
        "blind": 0.5 * rng.normal(size=(2000, 2)),  # narrower, inside the first
    }
    result = pca.distinctness(points, (-6.0, 16.0, -6.0, 6.0))
    overlap, entropy = result["overlap"], result["entropy"]
    assert set(overlap) == {
        "checker|left_eye", "checker|right_eye", "checker|blind",
        "left_eye|right_eye", "left_eye|blind", "right_eye|blind",
    }  # fmt: skip
    assert overlap["checker|left_eye"] > 0.97 and overlap["checker|right_eye"] < 1e-3
    assert 0.6 < overlap["checker|blind"] < 0.97
    # N(0, I) in 2-D has entropy log(2 pi e) = 2.84 nats; the KDE's bandwidth widens it a bit.
    assert 2.84 < entropy["checker"] < 3.1
    assert entropy["blind"] < entropy["checker"] - 1.0  # half the width: log 4 = 1.39 less


def test_distinctness_intervals_cover_the_estimate_and_repeat_with_the_seed():
    rng = np.random.default_rng(1)
    rows = []
    for condition, shift in (("checker", 0.0), ("left_eye", 1.0), ("right_eye", 2.0)):
        for seed in range(8):
            for xy in rng.normal(size=(30, 2)) + shift:
                rows.append({"condition": condition, "seed": seed, "pc1": xy[0], "pc2": xy[1]})
    scores = pd.DataFrame(rows)
    bounds = (-4.0, 6.0, -4.0, 4.0)
    points = {c: g[["pc1", "pc2"]].to_numpy() for c, g in scores.groupby("condition")}
    estimate = pca.distinctness(points, bounds)
    first = pca.bootstrap_distinctness(scores, bounds, np.random.default_rng(5), 40, 0.9)
    again = pca.bootstrap_distinctness(scores, bounds, np.random.default_rng(5), 40, 0.9)
    assert first == again
    for kind in ("overlap", "entropy"):
        for key, (low, high) in first[kind].items():
            assert low <= estimate[kind][key] <= high, (kind, key)
    assert first["overlap"]["checker|right_eye"][1] < first["overlap"]["checker|left_eye"][0]


def test_the_cosines_chance_level_comes_from_shuffled_conditions():
    rng = np.random.default_rng(2)
    centres = {"blind": (0, 0), "left_eye": (3, 0), "right_eye": (0, 3), "checker": (3, 3)}
    rows = []
    for seed in range(10):
        for condition, (x, y) in centres.items():
            for point in rng.normal(scale=0.4, size=(25, 3)) + np.array([x, y, 0.0]):
                rows.append({"condition": condition, "seed": seed, "pc1": point[0],
                             "pc2": point[1], "pc3": point[2]})  # fmt: skip
    scores = pd.DataFrame(rows)
    columns = ["pc1", "pc2", "pc3"]
    observed = pca.superposition(pca._peaks(scores, columns))["cosine"]
    assert observed > 0.99  # BF = BL + BR by construction
    chance = pca.cosine_chance(scores, columns, np.random.default_rng(3), 30, observed)
    assert chance["samples"] == 30 and chance["quantile_95"] < observed
    assert chance["p_value"] <= 0.2
    # Every null cosine is at least -1: the smallest cosine has p = 1.
    assert pca.cosine_chance(scores, columns, np.random.default_rng(3), 5, -1.0)["p_value"] == 1.0
