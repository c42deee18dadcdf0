"""benchmarks/learning_curves.py: the overlays it runs, and how it reads and chooses a budget."""

import json

import pytest
import yaml

from flynn import config as cfg
from flynn.config import training_budget

from .conftest import REPO, load_script


@pytest.fixture(scope="module")
def curves():
    return load_script(REPO / "benchmarks/learning_curves.py")


@pytest.mark.parametrize("budget", [640, 1280, 2560])
def test_each_budget_trains_every_model_alike_in_the_default_run(curves, budget, tmp_path):
    resolved = curves.default_config()
    overlay = tmp_path / "budget.yaml"
    overlay.write_text(yaml.safe_dump(curves.budget_overlay(resolved, budget)))
    # As Snakemake resolves it: config.yaml, then the overlay; the equal-budget check passes.
    run = cfg.load(REPO / "config.yaml", overlay)
    assert run["dagger"]["unequal_budgets"] is False
    assert {training_budget(run["dagger"], f) for f in ("wired", "vision")} == {budget}
    # Each family keeps its batch; only the steps change.
    for family in ("wired", "vision"):
        assert cfg.family_value(run["dagger"], family, "batch_chunks") == cfg.family_value(
            resolved["dagger"], family, "batch_chunks"
        )


def test_a_budget_that_is_no_whole_number_of_batches_is_refused(curves):
    with pytest.raises(SystemExit, match=r"--budgets: 100 chunks is not a whole number of"):
        curves.budget_overlay(curves.default_config(), 100)


def _summary(budget, checker, seconds):
    return {
        "budget": budget,
        "wall_seconds": 1.0,
        "models": {
            model: {
                "checker": {"rate": rate},
                "job_seconds": {"collect": seconds, "train": seconds, "evaluate_checker": 10.0},
            }
            for model, rate in checker.items()
        },
    }


def test_the_choice_is_the_fitting_budget_with_most_models_at_parity(curves):
    REST = curves.RestOfDag(429.0, 1.95)
    small = _summary(640, {"flynn": 0.9, "efficientnet": 0.5, "mobilenet": 0.3}, 100.0)
    middle = _summary(1280, {"flynn": 0.9, "efficientnet": 0.8, "mobilenet": 0.4}, 200.0)
    large = _summary(2560, {"flynn": 0.9, "efficientnet": 0.85, "mobilenet": 0.8}, 5000.0)
    assert curves.models_at_parity(middle, 15) == ["flynn", "efficientnet"]
    # A difference of exactly 15 points is at parity.
    assert curves.models_at_parity(_summary(1, {"a": 0.95, "b": 0.80}, 1.0), 15) == ["a", "b"]
    # (3 x (200 + 200 + 50) + 429) / 1.95 / 60 = 15.2 minutes; 2,560 is 263 minutes.
    assert curves.estimated_dag_minutes(middle, REST) == pytest.approx(15.21, abs=0.01)
    # CPU-seconds, where recorded, count instead: the clock also ran while a job waited.
    on_cpu = {
        m: {**v, "cpu_seconds": {k: x / 2 for k, x in v["job_seconds"].items()}}
        for m, v in middle["models"].items()
    }
    assert curves.estimated_dag_minutes({**middle, "models": on_cpu}, REST) == pytest.approx(
        (3 * 225 + 429) / 1.95 / 60
    )
    choice = curves.choose_budget([small, middle, large], 15, 50, REST)
    assert choice["budget"] == 1280 and choice["below_parity"] == ["mobilenet"]
    # With room for the largest budget it wins; ties go to the smaller budget.
    assert curves.choose_budget([small, middle, large], 15, 300, REST)["budget"] == 2560
    tie = _summary(2560, {"flynn": 0.9, "efficientnet": 0.8, "mobilenet": 0.4}, 200.0)
    assert curves.choose_budget([middle, tie], 15, 300, REST)["budget"] == 1280
    assert curves.choose_budget([large], 15, 50, REST) is None


def test_the_csv_holds_every_iteration_and_the_checkerboard(curves, tmp_path):
    def rate(successes, episodes):
        return {"successes": successes, "episodes": episodes}

    held = [curves._rate(rate(k, 8)) for k in (0, 2, 5)]
    summary = {
        "budget": 640,
        "models": {
            "flynn": {
                "train_steps": 40,
                "held_out": held,
                "checker": curves._rate(rate(27, 30)),
                "job_seconds": {"collect": 1.0, "train": 2.0, "evaluate_checker": 3.0},
            }
        },
    }
    rows = curves.rows([summary])
    assert [r["iteration"] for r in rows] == ["0", "1", "2", "checker"]
    assert rows[-1]["rate"] == pytest.approx(0.9) and rows[-1]["low"] < 0.9 < rows[-1]["high"]
    assert rows[1]["successes"] == 2 and rows[1]["episodes"] == 8


def test_the_figure_has_a_panel_per_model_and_the_checkerboard_and_cost(curves, tmp_path):
    def model(successes):
        held = [curves._rate({"successes": k, "episodes": 8}) for k in (0, successes, successes)]
        return {
            "held_out": held,
            "checker": curves._rate({"successes": 3 * successes, "episodes": 30}),
            "job_seconds": {"collect": 10.0, "train": 20.0 * successes, "evaluate_checker": 5.0},
        }

    summaries = [
        {"budget": b, "models": {"flynn": model(k), "mobilenet": model(k - 1)}}
        for b, k in ((640, 4), (1280, 6))
    ]
    figure = curves.learning_curve_figure(summaries, {"flynn": "FLYNN"})
    axes = figure.axes
    assert [ax.get_title() for ax in axes] == ["FLYNN", "mobilenet", "last checkpoint", "cost"]
    assert [len(ax.get_lines()) for ax in axes[:2]] == [2, 2]  # one line per budget
    (line,) = axes[0].get_lines()[1:]
    assert list(line.get_ydata()) == [0.0, 0.75, 0.75]
    cost = axes[3].get_lines()[0]
    assert list(cost.get_xdata()) == [640, 1280] and list(cost.get_ydata()) == [90.0, 130.0]


def _write_job(folder, name, seconds, cpu):
    """A finished job as Snakemake and flynn.jobrun.rulekit leave it: benchmark and log."""
    tsv = folder / "results/benchmarks" / f"{name}.tsv"
    tsv.parent.mkdir(parents=True, exist_ok=True)
    tsv.write_text(f"s\th:m:s\tmax_rss\tcpu_time\n{seconds}\t0:00:01\t100\t1.0\n")
    log = folder / "results/logs" / f"{name}.log"
    log.parent.mkdir(parents=True, exist_ok=True)
    if cpu is not None:
        log.write_text(f"x INFO flynn: rule demo done in {seconds} s, {cpu} CPU-s\n")


def test_a_budget_is_read_from_the_files_its_jobs_left(curves, tmp_path):
    import pandas as pd

    resolved = curves.default_config()
    resolved["dagger"] = {**resolved["dagger"], "models": ["flynn", "mobilenet"], "iterations": 2}
    seeds = list(range(8))
    for model in ("flynn", "mobilenet"):
        run = tmp_path / f"results/models/{model}/seed0"
        for iteration, after in ((1, 0.25), (2, 0.5)):
            (run / f"iter{iteration}").mkdir(parents=True)
            record = {"success_after": after, "validation_seeds": seeds}
            if iteration == 1:
                record["success_before"] = 0.0
            (run / f"iter{iteration}/validation.json").write_text(json.dumps(record))
            _write_job(tmp_path, f"train_dagger/{model}/seed0/iter{iteration}", 100.0, 80.0)
            _write_job(tmp_path, f"collect_dagger/{model}/seed0/iter{iteration}/shard0", 30.0, 20.0)
        episodes = tmp_path / f"results/eval/{model}/seed0/checker.parquet"
        episodes.parent.mkdir(parents=True)
        pd.DataFrame({"success": [True] * 27 + [False] * 3}).to_parquet(episodes)
    _write_job(tmp_path, "evaluate_policy/flynn/seed0/checker/shard0", 50.0, 45.0)
    _write_job(tmp_path, "evaluate_policy/mobilenet/seed0/checker/shard0", 50.0, None)
    summary = curves.summarise_budget(tmp_path, resolved, 640, 3600.0)
    flynn = summary["models"]["flynn"]
    assert [(r["successes"], r["episodes"]) for r in flynn["held_out"]] == [(0, 8), (2, 8), (4, 8)]
    assert flynn["checker"]["successes"] == 27 and flynn["checker"]["episodes"] == 30
    assert flynn["job_seconds"] == {"collect": 60.0, "train": 200.0, "evaluate_checker": 50.0}
    assert flynn["cpu_seconds"] == {"collect": 40.0, "train": 160.0, "evaluate_checker": 45.0}
    assert flynn["train_steps"] == 40  # 640 chunks / 16 per batch
    # A job without its CPU line: the model's CPU-seconds are unknown, not undercounted.
    assert summary["models"]["mobilenet"]["cpu_seconds"] is None


def test_a_budgets_wall_time_adds_its_calls_and_is_unknown_where_one_went_unrecorded(
    curves, tmp_path
):
    assert curves.snakemake_calls(tmp_path) == 0
    (tmp_path / "snakemake.log").write_text(f"{curves.CALL_LINE}...\nwork\n{curves.CALL_LINE}\n")
    assert curves.snakemake_calls(tmp_path) == 2
    # The first call: its own wall time.
    assert curves.budget_wall(None, 100.0, 1) == 100.0
    # A second call after a summary that covered the first: the two added.
    assert curves.budget_wall({"snakemake_calls": 1, "wall_seconds": 100.0}, 5.0, 2) == 105.0
    # A call that was stopped before it wrote a summary, or a summary that did not count its
    # calls: the time of the earlier calls is unknown, and so is the budget's.
    assert curves.budget_wall({"snakemake_calls": 1, "wall_seconds": 100.0}, 5.0, 3) is None
    assert curves.budget_wall({"wall_seconds": 14.0}, 5.0, 2) is None
    assert curves.budget_wall({"wall_seconds": 14.0}, None, 2) is None
    # ... unless there was one call in all: then the summary is that call's.
    assert curves.budget_wall({"wall_seconds": 3600.0}, None, 1) == 3600.0
    # Summarising again (nothing runs) keeps what the summary recorded for the same calls.
    assert curves.budget_wall({"snakemake_calls": 2, "wall_seconds": 105.0}, None, 2) == 105.0
    assert curves.budget_wall({"snakemake_calls": 1, "wall_seconds": 100.0}, None, 2) is None


def test_the_published_record_renders_the_budgets_and_the_choice(curves):
    from flynn.provenance import published

    def summary(budget, rates, wall):
        models = {
            m: {"checker": {"successes": round(30 * r), "episodes": 30, "rate": r}}
            for m, r in rates.items()
        }
        return {
            "budget": budget,
            "wall_seconds": wall,
            "models": models,
            "estimated_dag_minutes": budget / 32,
            "at_parity": curves.models_at_parity({"models": models}, 15),
        }

    record = {
        "parity_points": 15.0,
        "wall_limit_minutes": 50.0,
        "summaries": [
            summary(640, {"flynn": 0.5, "mobilenet": 0.2}, None),
            summary(1280, {"flynn": 0.7, "mobilenet": 0.6}, 2400.0),
        ],
        "choice": {"budget": 1280, "below_parity": []},
    }
    lines = published.RENDERERS["learning-curves"](record, None, None)
    assert lines[0].startswith("| chunks per iteration | FLYNN | MobileNet |")
    assert lines[2] == "| 640 | 15/30 (50%) | 6/30 (20%) | 1 | 20 min | - |"
    assert lines[3] == "| 1,280 | 21/30 (70%) | 18/30 (60%) | 2 | 40 min | 40 min |"
    assert "picks **1,280** chunks per iteration; every model is at parity." in lines[-1]
    record["choice"] = {"budget": 640, "below_parity": ["mobilenet"]}
    assert lines[-1] != published.RENDERERS["learning-curves"](record, None, None)[-1]
    assert (
        "below parity there: MobileNet."
        in published.RENDERERS["learning-curves"](record, None, None)[-1]
    )
    record["choice"] = None
    assert published.RENDERERS["learning-curves"](record, None, None)[-1] == (
        "No budget's default DAG is estimated within 50 min."
    )


def test_the_rest_of_the_dag_comes_from_the_published_default_run(curves, tmp_path):
    record = tmp_path / "run.json"
    per_rule = {"collect_dagger": 700.0, "train_dagger": 1700.0, "evaluate_policy": 800.0}
    per_rule["analyse_pca"] = 500.0
    run = {"job_seconds": 4000, "wall_s": 2000, "job_seconds_per_rule": per_rule}
    record.write_text(json.dumps({"reference": {}, "default": run}))
    assert curves.rest_of_dag(record) == (800.0, 2.0)
    # The record the script reads by default is a published one, and gives a positive rest.
    rest = curves.rest_of_dag(curves.DEFAULT_RUN_RECORD)
    assert rest.seconds > 0 and 1 < rest.cores <= 2
