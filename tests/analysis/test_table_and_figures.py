"""Table 1 rules (bold, dagger, N.A., McNemar mark) on synthetic numbers; figure functions."""

import os
import shutil
import subprocess

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest

from flynn.analysis import figures
from flynn.analysis.results import build_table1, protocol_sentence, table_caption
from flynn.analysis.table import (
    MODEL_LABELS,
    PLAIN_CONDITION_LABELS,
    cell_marks,
    render_latex,
    summarise,
)
from flynn.evaluate.settings import evaluation_settings

from ..conftest import STATISTICS


def _episodes(plan, n=20):
    """plan: {(condition, model): (successes, collisions per episode)} -> per-episode rows."""
    rows = []
    for (condition, model), (solved, collisions) in plan.items():
        for seed in range(1, n + 1):
            success = seed <= solved
            rows.append(
                {
                    "model": model,
                    "condition": condition,
                    "seed": seed,
                    "success": success,
                    "spl": 0.5 + 0.02 * seed if success else 0.0,
                    "duration_s": 6.0 + 0.1 * seed if success else 12.0,
                    "collisions": collisions,
                    "path_length": 8.0 + 0.1 * seed,
                }
            )
    return pd.DataFrame(rows)


PLAN = {
    ("checker", "flynn"): (18, 1),
    ("checker", "efficientnet"): (10, 2),
    ("checker", "mobilenet"): (1, 0),  # 5 % success, no collisions: stalling, not skill
    ("checker", "smallworld"): (0, 3),
}


def test_summary_values_intervals_and_paired_test():
    summary = summarise(_episodes(PLAN), seed=0, bootstrap_samples=300, **STATISTICS)
    assert list(summary["model"]) == ["flynn", "efficientnet", "mobilenet", "smallworld"]
    row = summary.set_index("model").loc["efficientnet"]
    assert row["success_rate"] == 0.5 and row["successes"] == 10 and row["episodes"] == 20
    assert row["success_low"] < 0.5 < row["success_high"]
    durations = [6 + 0.1 * s for s in range(1, 11)] + [12.0] * 10
    assert row["duration_mean"] == pytest.approx(np.mean(durations))
    assert row["collisions_failed_share"] == pytest.approx(0.5)
    # FLYNN solved 8 episodes EfficientNet did not and never the reverse.
    assert (row["only_flynn"], row["only_model"]) == (8, 0) and row["differs"]
    flynn = summary.set_index("model").loc["flynn"]
    assert flynn["mcnemar_p"] is None or np.isnan(flynn["mcnemar_p"])
    assert np.isnan(summary.set_index("model").loc["smallworld", "spl_succ_mean"])


def test_bold_and_dagger_rules():
    summary = summarise(_episodes(PLAN), seed=0, bootstrap_samples=100, **STATISTICS)
    marks = cell_marks(summary, near_zero_success=0.05)
    index = {m: i for i, m in summary["model"].items()}
    assert marks[(index["flynn"], "success_rate")] == "bold"
    assert (index["efficientnet"], "success_rate") not in marks
    # MobileNet's 0 collisions beat FLYNN's 1 but come from stalling: dagger, FLYNN bold.
    assert marks[(index["mobilenet"], "collisions_mean")] == "dagger"
    assert marks[(index["flynn"], "collisions_mean")] == "bold"
    # SmallWorldNet is also near zero, but its 3 collisions are not better than FLYNN's.
    assert (index["smallworld"], "collisions_mean") not in marks
    # Lower is better for duration.
    assert marks[(index["flynn"], "duration_mean")] == "bold"


def test_ties_are_all_bold_and_no_eligible_model_daggers_the_lowest():
    models = ("flynn", "efficientnet", "mobilenet", "smallworld")
    plan = {("blind", m): (0, c) for m, c in zip(models, (2, 1, 1, 3), strict=True)}
    summary = summarise(_episodes(plan), seed=0, bootstrap_samples=100, **STATISTICS)
    marks = cell_marks(summary, near_zero_success=0.05)
    index = {m: i for i, m in summary["model"].items()}
    assert all(marks[(i, "success_rate")] == "bold" for i in index.values())
    daggered = {m for m, i in index.items() if marks.get((i, "collisions_mean")) == "dagger"}
    assert daggered == {"efficientnet", "mobilenet"}


def test_latex_layout(tmp_path):
    plan = {**PLAN, **{("blind", m): v for (_, m), v in PLAN.items()}}
    summary = summarise(_episodes(plan), seed=0, bootstrap_samples=100, **STATISTICS)
    latex = render_latex(
        summary, caption="cap", near_zero_success=0.05, significance=0.05, header_comment="c"
    )
    assert latex.startswith("% c\n") and r"\begin{tabular}{ll c c c c c c}" in latex
    assert latex.count(r"\multirow{4}{*}") == 2 and latex.count(r"\midrule") == 2
    assert r"\shortstack[l]{Checkerboard,\\ full vision}" in latex
    assert r"Total blindness" in latex
    flynn_row = next(line for line in latex.splitlines() if "& FLYNN &" in line)
    assert r"\textbf{90.0}" in flynn_row and r"\textbf{1.00$\pm$0.00}" in flynn_row
    mobilenet_row = next(line for line in latex.splitlines() if "& MobileNet &" in line)
    assert r"0.00$\pm$0.00$^{\dagger}$" in mobilenet_row
    smallworld_row = next(line for line in latex.splitlines() if "& SmallWorldNet &" in line)
    assert "N.A." in smallworld_row and r"0.0$^{*}$" in smallworld_row
    if shutil.which("pdflatex") is None:
        if os.environ.get("FLYNN_REQUIRE_TEX"):  # CI installs TeX and sets this
            pytest.fail("FLYNN_REQUIRE_TEX is set but pdflatex is not on PATH")
        pytest.skip("no TeX engine here; the layout was checked textually")
    document = (
        "\\documentclass{article}\\usepackage{booktabs}\\usepackage{multirow}"
        "\\begin{document}\\input{table1.tex}\\end{document}\n"
    )
    (tmp_path / "table1.tex").write_text(latex)
    (tmp_path / "main.tex").write_text(document)
    done = subprocess.run(
        ["pdflatex", "-interaction=nonstopmode", "main.tex"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stdout[-2000:]


def test_build_table1_writes_csv_and_tex_with_caption(tmp_path, default_config):
    episodes = tmp_path / "episodes.parquet"
    _episodes(PLAN).to_parquet(episodes)
    stamp = {
        "commit": "0123456789abcdef",
        "config_sha256": "f" * 64,
        "preset": "default",
        "connectome_source": "synthetic",
    }
    settings = evaluation_settings(default_config)
    build_table1(
        [episodes], settings, stamp, tmp_path / "t.tex", tmp_path / "t.csv", tmp_path / "s.csv"
    )
    text = (tmp_path / "t.tex").read_text()
    assert "commit 0123456789abcdef; config sha256 " + "f" * 64 in text.splitlines()[0]
    assert r"$n=20$" in text and "synthetic FAFB-format" in text and r"\texttt{default}" in text
    table = pd.read_csv(tmp_path / "t.csv")
    assert len(table) == 4 and {"success_low", "mcnemar_p", "spl_succ_high"} <= set(table)
    assert "FlyWire FAFB v783" in table_caption({**stamp, "connectome_source": "flywire"}, 300)
    # A named run's tables say which run made them; the default run's say the preset alone.
    assert "; run default; " in text.splitlines()[0] and ", run " not in text
    named = table_caption({**stamp, "run": "nodrop"}, 300)
    assert r"Preset \texttt{default}, run \texttt{nodrop}, synthetic" in named
    # The CNNs' start is said when it is not the paper's (ImageNet weights).
    models = ["flynn", "efficientnet", "mobilenet"]
    random_start = table_caption({**stamp, "cnn_init": "random"}, 300, models=models)
    assert "EfficientNet and MobileNet start from random weights (the paper's from" in random_start
    assert "random weights" not in table_caption(
        {**stamp, "cnn_init": "imagenet"}, 300, models=models
    )
    assert "random weights" not in table_caption(
        {**stamp, "cnn_init": "random"}, 300, models=["flynn"]
    )
    # Files from one training run: the per-run file is the table with the run's column.
    per_run = pd.read_csv(tmp_path / "s.csv")
    assert list(per_run["training_seed"]) == [0] * 4
    pd.testing.assert_frame_equal(per_run.drop(columns="training_seed"), table)


def test_table1_csv_counts_stalls_and_recoveries_beside_the_papers_columns():
    episodes = _episodes({("checker", "flynn"): (2, 1), ("checker", "mobilenet"): (0, 2)}, n=4)
    # FLYNN: seeds 1-2 succeed; seed 3 fails stalled at the end, seed 4 stalled on the way.
    # MobileNet (no success): seed 1 ends stalled, the others do not stall.
    episodes["stalled"] = [False, False, True, True, True, False, False, False]
    episodes["ends_stalled"] = [False, False, True, False, True, False, False, False]
    episodes["collisions_recovered"] = [1, 1, 0, 1, 0, 1, 2, 0]
    episodes["recovery_time_s"] = [0.5, 1.5, np.nan, 1.0, np.nan, 2.0, 3.0, np.nan]
    summary = summarise(episodes, seed=0, bootstrap_samples=20, **STATISTICS)
    flynn, mobilenet = summary.iloc[0], summary.iloc[1]
    assert flynn["stalled_share"] == 0.5 and flynn["failures_ending_stalled_share"] == 0.5
    assert flynn["collisions_recovered_share"] == 3 / 4
    assert flynn["recovery_time_mean"] == pytest.approx(1.0)
    assert mobilenet["stalled_share"] == 0.25 and mobilenet["failures_ending_stalled_share"] == 0.25
    assert mobilenet["collisions_recovered_share"] == 3 / 8
    assert mobilenet["recovery_time_mean"] == pytest.approx(2.5)
    # Not in the paper-layout table.
    latex = render_latex(summary, caption="cap", near_zero_success=0.05, significance=0.05)
    header = next(line for line in latex.splitlines() if line.startswith(r"\textbf{Condition}"))
    assert header.count("&") == 7 and "recover" not in latex.lower()  # the paper's 6 columns
    # Episodes without the columns (older files) give none of them.
    assert "stalled_share" not in summarise(
        _episodes({("checker", "flynn"): (2, 1)}), seed=0, bootstrap_samples=20, **STATISTICS
    )


def test_the_performance_figure_sets_a_control_apart_after_the_papers_models():
    plan = {("checker", m): (2, 1) for m in ("rewired", "mobilenet", "flynn")}
    summary = summarise(_episodes(plan), seed=0, bootstrap_samples=20, **STATISTICS)
    fig = figures.performance_figure(summary, MODEL_LABELS, PLAIN_CONDITION_LABELS)
    labels = [tick.get_text() for tick in fig.axes[-1].get_xticklabels()]
    assert labels == ["FLYNN", "MobileNet", "Rewired fly\n(control)"]
    bands = [p for p in fig.axes[0].patches if p.get_width() == 1.0]  # the grey axvspan
    assert len(bands) == 1 and bands[0].get_x() == 1.5
    plt.close("all")


def test_figure_functions_return_figures(tmp_path):
    summary = summarise(
        _episodes({**PLAN, **{("blind", m): (2, 4) for (_, m) in PLAN}}),
        seed=0,
        bootstrap_samples=100,
        **STATISTICS,
    )
    fig = figures.performance_figure(summary, MODEL_LABELS, PLAIN_CONDITION_LABELS)
    assert len(fig.axes) == 6
    titles = ["(a)", "(b)", "(c)", "(d)", "(e)", "(f)"]
    assert [ax.get_title(loc="left") for ax in fig.axes] == titles
    # 2 conditions x 4 models of bars per panel, plus the hatched failed share in (e).
    assert len(fig.axes[0].patches) == 8 and len(fig.axes[4].patches) == 16
    # (f) vision use: these episodes carry no blind-twin columns, so there is none to draw.
    assert summary["vision_use"].isna().all()
    assert [bar.get_height() for bar in fig.axes[5].patches] == [0.0] * 8
    paths = tmp_path / "f.pdf", tmp_path / "f.png"
    figures.save_pdf_png(fig, *paths, {"pdf": {"Keywords": "commit=abc"}, "png": {"k": "v"}})
    assert paths[0].read_bytes().startswith(b"%PDF") and b"commit=abc" in paths[0].read_bytes()
    assert paths[1].read_bytes()[:4] == b"\x89PNG"

    steps = pd.DataFrame(
        {
            "model": "flynn",
            "condition": "checker",
            "seed": 1,
            "step": np.arange(5),
            "x": np.linspace(0, 1, 5),
            "y": np.zeros(5),
            "collision_left": [False, True, True, False, False],
            "collision_right": False,
        }
    )
    grid = figures.trajectory_grid(
        steps, [(1, "a", [("FLYNN", {"model": "flynn"}, "g")]), (2, "b", [])], columns=3
    )
    line = grid.axes[0].lines[-2]  # the path, then the collision onsets
    np.testing.assert_allclose(line.get_xdata(), np.linspace(0, 1, 5))
    assert len(grid.axes[0].lines[-1].get_xdata()) == 1  # one contact onset
    assert not grid.axes[2].axison  # the unused third panel is blank
    image = np.zeros((8, 8), dtype=np.uint8)
    arena_fig = figures.arena_figure([("checker", np.zeros((8, 8, 3), np.uint8), image, image)])
    assert len(arena_fig.axes) == 3
    plt.close("all")


def test_the_rewired_control_gets_its_own_rows_and_a_caption_sentence(tmp_path, default_config):
    plan = {("checker", "flynn"): (4, 1), ("checker", "rewired"): (2, 3)}
    episodes = tmp_path / "e.parquet"
    _episodes(plan).to_parquet(episodes)
    settings = evaluation_settings(default_config)
    stamp = {"preset": "default", "connectome_source": "synthetic", "commit": "0" * 40}
    summary = build_table1(
        [episodes], settings, stamp, tmp_path / "t.tex", tmp_path / "t.csv", tmp_path / "s.csv"
    )
    assert list(summary["model"]) == ["flynn", "rewired"]
    text = (tmp_path / "t.tex").read_text()
    performance, controls = text.split(r"\end{table*}")[:2]
    assert "& Rewired fly &" in controls and "Rewired fly" not in performance
    assert "Rewired fly: a control beyond the paper" in controls
    assert r"\small" in text  # few rows: the paper's font size
    assert "control beyond the paper" not in table_caption(stamp, 20, 1, ["flynn", "smallworld"])


def test_the_papers_models_fill_table_1_and_the_controls_get_a_table_of_their_own():
    models = ("flynn", "efficientnet", "mobilenet", "smallworld", "rewired")
    # The rewired control succeeds best everywhere: it must take no bold mark from the paper's.
    plan = {(c, m): (1, 3) for c in PLAIN_CONDITION_LABELS for m in models}
    plan.update({(c, "rewired"): (4, 0) for c in PLAIN_CONDITION_LABELS})
    summary = summarise(_episodes(plan), seed=0, bootstrap_samples=20, **STATISTICS)
    assert len(summary) == 25
    latex = render_latex(
        summary, caption="cap", near_zero_success=0.05, significance=0.05, controls_caption="ctl"
    )
    performance, controls = latex.split(r"\end{table*}")[:2]
    rows = [line for line in performance.splitlines() if line.endswith(r"\\")][1:]
    assert len(rows) == 20 and not any("Rewired" in row for row in rows)
    assert r"\label{tab:performance}" in performance and r"\small" in performance
    success = [row.split(" & ")[2] for row in rows]
    assert all(cell.startswith(r"\textbf{") for cell in success)  # the four tie: all bold
    rows = [line for line in controls.splitlines() if line.endswith(r"\\")][1:]
    assert len(rows) == 10 and sum("& Rewired fly &" in row for row in rows) == 5
    assert sum("& FLYNN &" in row for row in rows) == 5
    assert r"\label{tab:controls}" in controls and r"\caption[ctl]" in controls
    assert r"\textbf{" not in "".join(row.split(" & ", 2)[2] for row in rows)  # unmarked
    # Without a control there is one table.
    paper_only = summary[summary["model"] != "rewired"]
    latex = render_latex(paper_only, caption="cap", near_zero_success=0.05, significance=0.05)
    assert latex.count(r"\begin{table*}") == 1 and "tab:controls" not in latex


def test_the_caption_names_the_training_budgets_and_what_n_resolves():
    stamp = {"preset": "default", "connectome_source": "synthetic", "commit": "abc"}
    models = ["flynn", "smallworld", "efficientnet", "mobilenet"]
    alike = table_caption({**stamp, "budgets": {"wired": 1280, "vision": 1280}}, 30, 1, models)
    assert "Every model trained on 1,280 chunks per DAgger iteration." in alike
    assert "budgets differ" not in alike
    unlike = table_caption({**stamp, "budgets": {"wired": 2560, "vision": 640}}, 30, 1, models)
    assert (
        "Training budgets differ: FLYNN and SmallWorldNet on 2,560; EfficientNet and MobileNet "
        "on 640 chunks per DAgger iteration, so rows of models trained on fewer chunks do not "
        "compare like with like."
    ) in unlike
    # What 30 episodes resolve: Wilson at 15/30, and 6 one-sided wins for McNemar at 0.05.
    assert "interval spans up to $\\pm$17 points" in alike
    assert "calls no difference below 20 points significant (6 episodes" in alike
    assert "no difference between two models can be significant" in table_caption(stamp, 4)


def test_the_caption_names_the_models_below_parity_on_the_checkerboard():
    stamp = {"preset": "default", "connectome_source": "synthetic", "commit": "abc"}
    success = {"flynn": 0.50, "smallworld": 0.0, "efficientnet": 0.35, "mobilenet": 0.34}
    caption = table_caption(stamp, 30, 1, list(success), checker_success=success)
    # Exactly 15 points under FLYNN's 50 % is at parity (the learning curves' rule).
    assert (
        "MobileNet and SmallWorldNet are below parity on the checkerboard (more than 15 points "
        "under the best model's success), so at this budget their rows"
    ) in caption
    assert "EfficientNet" not in caption.split("below parity")[0].rsplit(".", 1)[-1]
    alone = table_caption(stamp, 30, 1, list(success), checker_success={"flynn": 0.5, "a": 0.1})
    assert "a is below parity" in alone and "its rows" in alone
    level = {model: 0.5 for model in success}
    assert "parity" not in table_caption(stamp, 30, 1, list(success), checker_success=level)
    assert "parity" not in table_caption(stamp, 30, 1, list(success))


def test_the_caption_counts_the_protocol_deviations():
    deliberate = ["models.wired.alpha_min", "open.spl_optimal_length"]
    # The paper preset: only the deliberate deviations, which the protocol gives reasons for.
    assert protocol_sentence({"preset": [], "deliberate": deliberate}) == (
        r"2 deliberate deviations from the paper's protocol (\texttt{flynn protocol} lists them)."
    )
    assert protocol_sentence({"preset": [], "deliberate": deliberate[:1]}).startswith(
        "1 deliberate deviation from"
    )
    # Another preset: today's sentence, with the deliberate count beside it.
    laptop = {"preset": ["connectome.source", "evaluation.episodes"], "deliberate": deliberate}
    assert protocol_sentence(laptop) == (
        "2 values of the paper's protocol differ in this preset, besides 2 deliberate "
        r"deviations; \texttt{flynn protocol} lists them."
    )
    assert protocol_sentence({"preset": ["evaluation.episodes"], "deliberate": []}) == (
        "1 value of the paper's protocol differs in this preset; "
        r"\texttt{flynn protocol} lists them."
    )
    assert protocol_sentence({"preset": [], "deliberate": []}) == (
        r"Every value of the paper's protocol is followed (\texttt{flynn protocol})."
    )
    # A stamp of before the deliberate deviations (a plain list) and one with none at all.
    assert protocol_sentence(["a", "b"]).startswith("2 values of the paper's protocol differ")
    assert protocol_sentence(None) == ""
    stamp = {"preset": "paper", "commit": "0" * 40, "protocol_deviations": laptop}
    caption = table_caption(stamp, 300)
    assert caption.endswith(protocol_sentence(laptop))
