"""The variants' table and the comparison with the paper, on planted numbers: each statistic
and verdict is set up to come out one way, and a wrong computation comes out another."""

import math

import pandas as pd
import pytest

from flynn.analysis import controls, paper_comparison
from flynn.analysis.paper_table import PAPER_COLUMNS, PAPER_TABLE_RELATIVE_PATH, read_paper_table
from flynn.errors import FlynnError

from ..conftest import REPO


def _episodes(plan, n=40, runs=(0,)):
    """plan: {(condition, model): set of successful episode seeds} -> per-episode rows."""
    return pd.DataFrame(
        [
            {
                "model": model,
                "condition": condition,
                "training_seed": run,
                "seed": seed,
                "success": seed in solved,
            }
            for (condition, model), solved in plan.items()
            for run in runs
            for seed in range(n)
        ]
    )


def test_the_variants_table_pairs_each_variant_with_its_base():
    everything, nothing, half = set(range(40)), set(), set(range(20))
    plan = {
        ("left_eye", "flynn"): half,
        ("left_eye", "efficientnet"): everything,
        ("left_eye", "efficientnet-nodrop"): nothing,  # 40 pairs only the base solved
        ("blind", "flynn"): half,
        ("blind", "efficientnet"): half,
        ("blind", "efficientnet-nodrop"): half,  # the same episodes: no discordant pair
    }
    summary = controls.summarise_variants(_episodes(plan), confidence=0.95, significance=0.05)
    rows = summary.set_index(["condition", "model"])
    assert list(summary["condition"].unique()) == ["left_eye", "blind"]
    assert list(summary["model"].unique()) == ["flynn", "efficientnet", "efficientnet-nodrop"]
    variant = rows.loc[("left_eye", "efficientnet-nodrop")]
    assert variant["base_model"] == "efficientnet" and variant["success_rate"] == 0.0
    assert (variant["only_base"], variant["only_variant"]) == (40, 0)
    assert variant["mcnemar_p"] == pytest.approx(2 * 0.5**40) and variant["differs"]
    assert variant["success_high"] < 0.1  # Wilson's upper bound at 0 of 40
    same = rows.loc[("blind", "efficientnet-nodrop")]
    assert same["mcnemar_p"] == 1.0 and not same["differs"]
    # The base and FLYNN carry no test of their own.
    assert math.isnan(rows.loc[("left_eye", "efficientnet"), "mcnemar_p"])
    latex = controls.render_latex(
        summary, caption=controls.caption(summary, "Preset x", "abc"), significance=0.05
    )
    assert r"\label{tab:variants}" in latex and "(40 / 0)" in latex and "$^{*}$" in latex
    assert "EfficientNet, no dropout" in latex


def test_the_variants_table_pairs_episodes_by_training_run():
    # Run 1 of the variant solves what run 0 of the base solved: pooled by seed alone, the
    # two would look identical; paired by (run, episode) they differ.
    rows = []
    for run in (0, 1):
        for seed in range(10):
            rows.append(("left_eye", "efficientnet", run, seed, run == 0))
            rows.append(("left_eye", "efficientnet-nodrop", run, seed, run == 1))
    episodes = pd.DataFrame(
        rows, columns=["condition", "model", "training_seed", "seed", "success"]
    )
    summary = controls.summarise_variants(episodes, confidence=0.95, significance=0.05)
    variant = summary.set_index("model").loc["efficientnet-nodrop"]
    assert (variant["only_base"], variant["only_variant"], variant["episodes"]) == (10, 10, 20)


def test_a_variant_without_its_base_is_one_line():
    plan = {("left_eye", "mobilenet-nodrop"): set()}
    with pytest.raises(FlynnError, match="mobilenet-nodrop is compared with mobilenet, which"):
        controls.summarise_variants(_episodes(plan), confidence=0.95, significance=0.05)


def test_the_papers_table_is_every_row_and_column_with_its_source():
    rows = read_paper_table(REPO / PAPER_TABLE_RELATIVE_PATH)
    assert len(rows) == 20 and tuple(rows[0]) == PAPER_COLUMNS
    cell = {(r["condition"], r["model"]): r for r in rows}
    assert cell[("checker", "flynn")]["success_pct"] == "92.9"
    assert cell[("blind", "smallworld")]["collisions_dagger"] == "1"
    assert cell[("realistic", "mobilenet")]["spl_succ_mean"] == ""  # the paper's N.A.
    first = (REPO / PAPER_TABLE_RELATIVE_PATH).read_text().splitlines()[0]
    assert first.startswith("# The paper's Table I")


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda lines: lines[1:], "expected a '# <source>' first line"),
        (lambda lines: [lines[0], lines[1].replace("spl,", "spl_x,"), *lines[2:]], "columns"),
        (lambda lines: lines[:-1], "one row per condition"),
        (lambda lines: [*lines[:3], lines[3].replace("90.3", "ninety"), *lines[4:]], "ninety"),
    ],
)
def test_a_broken_paper_table_is_one_line(tmp_path, change, message):
    lines = (REPO / PAPER_TABLE_RELATIVE_PATH).read_text().splitlines()
    broken = tmp_path / "table1.csv"
    broken.write_text("\n".join(change(lines)) + "\n")
    with pytest.raises(FlynnError, match=message) as error:
        read_paper_table(broken)
    assert str(error.value).startswith(str(broken)) and "\n" not in str(error.value)


def _run_row(condition, model, rate, low, high, **extra):
    row = {
        "condition": condition,
        "model": model,
        "episodes": 300,
        "episodes_total": 300,
        "success_rate": rate,
        "success_low": low,
        "success_high": high,
    }
    for prefix in ("spl_authors", "spl_authors_succ", "duration", "collisions", "collisions_succ"):
        row |= {f"{prefix}_mean": 0.5, f"{prefix}_low": 0.4, f"{prefix}_high": 0.6}
    return row | extra


def test_a_cell_is_inside_within_the_papers_rounding():
    paper = [dict.fromkeys(PAPER_COLUMNS, "") | {"condition": "checker", "model": "flynn"}]
    paper[0] |= {"success_pct": "92.9", "spl": "0.61", "duration_mean": "0.6", "spl_succ_mean": ""}
    # The run's interval ends at 92.86 %: 92.9 is inside by the paper's rounding (0.05).
    run = pd.DataFrame([_run_row("checker", "flynn", 0.9, 0.85, 0.9286)])
    cells = paper_comparison.compare_cells(paper, run).set_index("measure")
    assert cells.loc["success_pct", "inside"] == "yes"
    assert cells.loc["success_pct", "run"] == pytest.approx(90.0)
    assert cells.loc["spl", "inside"] == "no"  # 0.61 - 0.005 is past 0.6
    assert cells.loc["duration_mean", "inside"] == "yes"  # 0.6 is "0.55 to 0.65"
    assert cells.loc["spl_succ_mean", "inside"] == ""  # the paper's N.A.
    # The paper's SPL is set against this run's SPL computed the authors' way.
    assert cells.loc["spl", "run"] == 0.5
    missing = paper_comparison.compare_cells(paper, run.iloc[:0])
    assert (missing["inside"] == "").all() and missing["run"].isna().all()
    assert paper_comparison.half_unit("12") == 0.5 and paper_comparison.half_unit("0.00") == 0.005


def _claims_run(realistic, blind, one_eye):
    """FLYNN at 50 %; each other model's success and whether Table 1 marks it as differing."""
    rows = []
    for condition, others in (
        ("realistic", realistic),
        ("blind", blind),
        ("left_eye", one_eye),
        ("right_eye", one_eye),
    ):
        rows.append(_run_row(condition, "flynn", 0.5, 0.44, 0.56))
        for model, (rate, differs) in others.items():
            rows.append(
                _run_row(condition, model, rate, rate - 0.05, rate + 0.05, differs=differs)
                | {"mcnemar_p_holm": 0.001 if differs else 0.5}
            )
    return pd.DataFrame(rows)


def test_each_claim_supports_contradicts_or_cannot_tell():
    below = {"efficientnet": (0.1, True), "mobilenet": (0.2, True), "smallworld": (0.1, True)}
    mixed = {"efficientnet": (0.1, True), "mobilenet": (0.45, False), "smallworld": (0.1, True)}
    above = {"efficientnet": (0.9, True), "mobilenet": (0.45, False), "smallworld": (0.1, False)}
    cnns_below = {"efficientnet": (0.4, False), "mobilenet": (0.45, False)}
    run = _claims_run(below, mixed, cnns_below)
    # One training run: table1.csv has the per-comparison p alone, and the lines give it.
    single = run.drop(columns="mcnemar_p_holm").assign(mcnemar_p=run["mcnemar_p_holm"])
    line = paper_comparison.claims(single).set_index("claim").loc["ood", "detail"]
    assert "EfficientNet 10.0 % (p=0.001)" in line and "no test" not in line
    verdicts = paper_comparison.claims(run).set_index("claim")
    assert verdicts.loc["ood", "verdict"] == "supports"
    assert verdicts.loc["blind", "verdict"] == "cannot tell"  # MobileNet not resolved
    assert verdicts.loc["one_eye", "verdict"] == "cannot tell"  # similarity, no variants
    assert verdicts.loc["internal_states", "verdict"] == "cannot tell"  # no PCA given
    assert "a success difference below about 11 points" in verdicts.loc["ood", "detail"]
    cnn_above = {"efficientnet": (0.9, True), "mobilenet": (0.45, False)}
    verdicts = paper_comparison.claims(_claims_run(above, below, cnn_above)).set_index("claim")
    assert verdicts.loc["ood", "verdict"] == "contradicts"
    assert verdicts.loc["blind", "verdict"] == "supports"
    assert verdicts.loc["one_eye", "verdict"] == "contradicts"


def test_the_one_eye_claim_reads_the_no_dropout_variants(tmp_path):
    run = _claims_run({}, {}, {"efficientnet": (0.5, False), "mobilenet": (0.5, False)})
    plan = {}
    for condition in ("left_eye", "right_eye", "blind"):
        plan[(condition, "flynn")] = set(range(20))
        plan[(condition, "efficientnet")] = set(range(30))
        plan[(condition, "efficientnet-nodrop")] = set()
    variants = controls.summarise_variants(_episodes(plan), confidence=0.95, significance=0.05)
    # As the rule reads it: controls.csv from disk, empty cells NaN.
    path = tmp_path / "controls.csv"
    variants.to_csv(path, index=False)
    variants = pd.read_csv(path)
    verdict = paper_comparison.claims(run, (), variants).set_index("claim").loc["one_eye"]
    assert verdict["verdict"] == "supports"
    assert "EfficientNet, no dropout Left eye only 0.0 %" in verdict["detail"]
    assert "nan" not in verdict["detail"] and "Without the no-dropout CNNs" not in verdict["detail"]
    # A variant as good as its base with one eye is against the paper.
    for condition in ("left_eye", "right_eye"):
        plan[(condition, "efficientnet-nodrop")] = set(range(40))
    variants = controls.summarise_variants(_episodes(plan), confidence=0.95, significance=0.05)
    verdict = paper_comparison.claims(run, (), variants).set_index("claim").loc["one_eye"]
    assert verdict["verdict"] == "contradicts"


def _pca(model, intervals):
    return {
        "model": model,
        "distinctness": {
            "overlap": {pair: sum(bounds) / 2 for pair, bounds in intervals.items()},
            "intervals": {"overlap": intervals},
        },
    }


def test_the_internal_state_claim_sets_flynns_overlaps_against_smallworldnets():
    low = {"checker|blind": [0.0, 0.1], "left_eye|right_eye": [0.05, 0.15]}
    high = {"checker|blind": [0.5, 0.7], "left_eye|right_eye": [0.4, 0.6]}
    straddling = {"checker|blind": [0.0, 0.1], "left_eye|right_eye": [0.4, 0.6]}
    run = _claims_run({}, {}, {})

    def verdict(flynn, smallworld):
        summaries = [_pca("flynn", flynn), _pca("smallworld", smallworld)]
        rows = paper_comparison.claims(run, summaries).set_index("claim")
        return rows.loc["internal_states", "verdict"]

    assert verdict(low, high) == "supports"
    assert verdict(high, low) == "contradicts"
    assert verdict(straddling, high) == "cannot tell"  # one pair apart, the other not
