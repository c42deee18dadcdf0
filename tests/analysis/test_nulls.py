"""The comparison with null distributions on planted data: a model better than every draw by a
known margin, and one inside the distribution."""

import numpy as np
import pandas as pd
import pytest

from flynn.analysis import nulls
from flynn.errors import FlynnError

EPISODES = 200
CONDITIONS = ("checker", "blind")


def _records(model, success, condition, training_seed=0):
    return pd.DataFrame(
        {
            "model": model,
            "training_seed": training_seed,
            "condition": condition,
            "seed": np.arange(1, success.size + 1),
            "success": success.astype(bool),
        }
    )


def _planted(flynn_rates, draw_rates, seed=0):
    """Episodes of FLYNN and K draws; per condition each succeeds on a random share."""
    rng = np.random.default_rng(seed)
    frames = []
    for condition, flynn_rate in zip(CONDITIONS, flynn_rates, strict=True):
        frames.append(_records("flynn", rng.random(EPISODES) < flynn_rate, condition))
        for k, rate in enumerate(draw_rates, start=1):
            success = rng.random(EPISODES) < rate
            frames.append(_records(f"rewired-draw{k}", success, condition))
    return pd.concat(frames, ignore_index=True)


def _compare(episodes, draws=5, samples=2000):
    family = nulls.families_of([{"family": "rewired", "draws": draws, "training_seeds": [0]}])
    return nulls.compare(
        episodes, family, CONDITIONS, seed=0, samples=samples, confidence=0.95
    ).set_index("condition")


def test_a_model_better_than_every_draw_by_a_known_margin():
    draw_rates = [0.30, 0.35, 0.40, 0.32, 0.38]
    # checker: FLYNN 0.35 above the draws; blind: FLYNN one more draw.
    table = _compare(_planted([0.70, 0.35], draw_rates))
    checker, blind = table.loc["checker"], table.loc["blind"]
    assert checker["rank"] == 1 and checker["p_draws"] == pytest.approx(1 / 6)
    assert checker["difference"] == pytest.approx(0.35, abs=0.06)
    assert checker["difference_low"] > 0.15 and checker["difference_high"] < 0.5
    assert checker["p_episodes"] < 0.001 and checker["p_episodes_holm"] < 0.002
    assert checker["p_improvement"] > 0.6
    assert checker["null_min"] <= checker["null_mean"] <= checker["null_max"] < 0.5
    assert len(checker["draw_successes"].split(";")) == 5
    # Inside the distribution: no test can tell it from a draw.
    assert 2 <= blind["rank"] <= 5 and blind["p_draws"] > 0.3
    assert blind["p_episodes"] > 0.05
    assert blind["difference_low"] < 0 < blind["difference_high"]
    assert abs(blind["p_improvement"] - 0.5) < 0.08
    # Holm over the family's two conditions: the larger p is at least the raw larger one.
    assert blind["p_episodes_holm"] >= blind["p_episodes"]
    assert checker["p_episodes_holm"] == pytest.approx(min(1, 2 * checker["p_episodes"]))


def test_identical_outcomes_give_no_evidence():
    episodes = _planted([0.5, 0.5], [0.5] * 3, seed=1)
    same = episodes[episodes["model"] == "flynn"]
    copies = [same.assign(model=f"rewired-draw{k}") for k in (1, 2, 3)]
    table = _compare(pd.concat([same, *copies]), draws=3)
    assert (table["p_episodes"] == 1.0).all() and (table["difference"] == 0).all()
    # Ties count against FLYNN: rank last of four, p at the draw level 1.
    assert (table["rank"] == 4).all() and (table["p_draws"] == 1.0).all()
    assert (table["p_improvement"] == 0.5).all()


def test_the_interval_widens_with_the_spread_between_draws():
    narrow = _compare(_planted([0.6, 0.6], [0.40] * 5, seed=2))
    wide = _compare(_planted([0.6, 0.6], [0.15, 0.25, 0.40, 0.55, 0.65], seed=2))
    width = lambda t: (t["difference_high"] - t["difference_low"]).loc["checker"]  # noqa: E731
    assert width(wide) > 1.5 * width(narrow)


def test_the_same_inputs_give_the_same_numbers():
    episodes = _planted([0.6, 0.4], [0.4, 0.5, 0.45], seed=3)
    assert _compare(episodes, draws=3, samples=300).equals(_compare(episodes, draws=3, samples=300))


def test_inputs_that_cannot_be_compared_are_one_line_errors():
    episodes = _planted([0.6, 0.4], [0.4, 0.5], seed=4)
    with pytest.raises(FlynnError, match="rewired has 1 draw"):
        _compare(episodes, draws=1)
    with pytest.raises(FlynnError, match=r"no checker episodes of rewired-draw3 training run"):
        _compare(episodes, draws=3)
    shifted = episodes.copy()
    shifted.loc[shifted["model"] == "rewired-draw2", "seed"] += 1000
    with pytest.raises(FlynnError, match="rewired-draw2 and flynn were evaluated on different"):
        _compare(shifted, draws=2)


def test_the_latex_table_and_figure_carry_every_family_and_condition():
    table = _compare(_planted([0.7, 0.35], [0.3, 0.35, 0.4, 0.32, 0.38])).reset_index()
    tex = nulls.latex_table(table, 0.95, 0.05)
    assert tex.count(r"\\") == 1 + len(CONDITIONS)  # header and one row per condition
    assert "Rewired fly (5)" in tex and "1/6" in tex and r"\label{tab:nulls}" in tex
    figure = nulls.figure(table)
    (ax,) = figure.axes
    labels = [t.get_text() for t in ax.get_xticklabels()]
    assert labels == ["Checkerboard, full vision", "Total blindness"]
    assert len(ax.collections) == 2 * len(CONDITIONS)  # the draws' dots and FLYNN's line
