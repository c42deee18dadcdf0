"""benchmarks/published_run.py: what a published run's record counts from the run's files."""

import pytest

from .conftest import REPO, load_script


@pytest.fixture(scope="module")
def run_script():
    return load_script(REPO / "benchmarks/published_run.py")


def _benchmark(results, name, seconds):
    path = results / "benchmarks" / f"{name}.tsv"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(f"s\th:m:s\tmax_rss\n{seconds}\t0:00:01\t100\n")


def test_job_seconds_are_summed_per_rule_and_per_model(run_script, tmp_path):
    _benchmark(tmp_path, "train_dagger/flynn/seed0/iter1", 10.0)
    _benchmark(tmp_path, "train_dagger/flynn/seed0/iter2", 20.5)
    _benchmark(tmp_path, "film_examples/checker/mobilenet/seed0", 3.0)
    _benchmark(tmp_path, "evaluate_policy/rewired-draw2/seed0/checker/shard0", 4.0)
    _benchmark(tmp_path, "make_table1", 1.0)
    (tmp_path / "benchmarks/empty.tsv").write_text("s\th:m:s\n")  # a job still running
    jobs = run_script.benchmarked_jobs(tmp_path)
    assert run_script.job_seconds_per_rule(jobs) == {
        "train_dagger": 30.5,
        "evaluate_policy": 4.0,
        "film_examples": 3.0,
        "make_table1": 1.0,
    }
    # The model is whichever part of the path names one (a null draw included).
    assert run_script.job_seconds_per_model(jobs) == {
        "train_dagger": {"flynn": 30.5},
        "film_examples": {"mobilenet": 3.0},
        "evaluate_policy": {"rewired-draw2": 4.0},
    }


def test_the_job_count_is_snakemakes_last_finished_line(run_script, tmp_path):
    log = tmp_path / "published_run.log"
    text = "3 of 5 steps (60%) done\n155 of 155 steps (100%) done\n"
    assert run_script.jobs_done(text, log) == 155
    with pytest.raises(SystemExit, match=f"{log}: .*the run did not finish"):
        run_script.jobs_done("3 of 5 steps (60%) done\n", log)


def test_a_named_runs_reuse_lines_are_kept_once_in_order(run_script):
    text = (
        "Building DAG of jobs...\n"
        "run nulls: raw files: read from the default run\n"
        "run nulls: wiring rewired: made in this run (its sidecar's params differ)\n"
        "run other: raw files: read from the default run\n"
        "run nulls: raw files: read from the default run\n"
    )
    assert run_script.reuse_lines(text, "nulls") == [
        "run nulls: raw files: read from the default run",
        "run nulls: wiring rewired: made in this run (its sidecar's params differ)",
    ]
