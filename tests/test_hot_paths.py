"""benchmarks/hot_paths.py: the job-seconds it reads from a run's benchmark files."""

import pytest

from .conftest import REPO, load_script


@pytest.fixture
def hot_paths(monkeypatch):
    monkeypatch.syspath_prepend(str(REPO / "benchmarks"))  # its helper module _measure
    return load_script(REPO / "benchmarks/hot_paths.py")


def _tsv(path, *seconds):
    path.parent.mkdir(parents=True, exist_ok=True)
    rows = "".join(f"{s}\t0:00:01\t10\t0\t0\t0\t1\t1\t{s}\n" for s in seconds)
    path.write_text(
        "s\th:m:s\tmax_rss\tmax_vms\tmax_uss\tmax_pss\tio_in\tio_out\tcpu_time\n" + rows
    )


def test_job_seconds_are_summed_per_rule_and_model(hot_paths, tmp_path):
    root = tmp_path / "results/benchmarks"
    _tsv(root / "make_synthetic.tsv", 1.5)
    _tsv(root / "train_dagger/flynn/seed0/iter1.tsv", 10.0)
    _tsv(root / "train_dagger/flynn/seed0/iter2.tsv", 12.0, 1.0)  # a rerun adds a row
    _tsv(root / "train_dagger/mobilenet/seed0/iter1.tsv", 30.0)
    _tsv(root / "evaluate_policy/flynn/seed0/checker/shard0.tsv", 4.25)
    assert hot_paths.run_job_seconds(tmp_path) == {
        "make_synthetic": {"all": 1.5},
        "train_dagger": {"flynn": 23.0, "mobilenet": 30.0},
        "evaluate_policy": {"flynn": 4.25},
    }
