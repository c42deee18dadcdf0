"""benchmarks/slurm_requests.py: the profiles' requests as Snakemake would submit them, and
the bounds they are held to against measured use."""

import pytest

from .conftest import REPO, load_script

# With the unit tests, on one worker: its slow and unit tests share one dry run of the paper
# preset, built once.
pytestmark = pytest.mark.xdist_group("unit")

BENCHMARK_HEADER = (
    "s\th:m:s\tmax_rss\tmax_vms\tmax_uss\tmax_pss\tio_in\tio_out\tmean_load\tcpu_time\n"
)


# Session-wide: the unit tests run before the slow ones (tests/conftest.py), so a module's
# fixtures would be built twice.
@pytest.fixture(scope="session")
def slurm_requests():
    return load_script(REPO / "benchmarks/slurm_requests.py")


@pytest.fixture(scope="session")
def paper_requests(slurm_requests):
    """The paper preset's requests under the SLURM profiles (one dry run of 1,300 jobs, ~20 s,
    shared by the tests that read them)."""
    return slurm_requests.planned_requests(
        REPO / "profiles/slurm",
        [REPO / "config/paper.yaml"],
        workflow_profile=REPO / "profiles/slurm-paper",
    )


def write_benchmark(path, seconds, rss_mb, cpu_seconds):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(
        BENCHMARK_HEADER + f"{seconds}\t0:00:00\t{rss_mb}\t0\t0\t0\t0\t0\t0\t{cpu_seconds}\n"
    )


def test_peaks_are_the_largest_over_a_rules_jobs(slurm_requests, tmp_path):
    write_benchmark(tmp_path / "train_dagger/flynn/seed0/iter1.tsv", 100, 900, 90)
    write_benchmark(tmp_path / "train_dagger/flynn/seed0/iter2.tsv", 240, 700, 120)
    write_benchmark(tmp_path / "make_synthetic.tsv", 2, 200, 1)
    peaks = slurm_requests.measured_peaks(tmp_path)
    assert peaks["train_dagger"] == {"jobs": 2, "max_rss_mb": 900, "seconds": 240, "cores": 0.9}
    assert peaks["make_synthetic"]["jobs"] == 1


def test_requests_below_a_peak_or_far_above_it_are_problems(slurm_requests):
    peaks = {"train_dagger": {"jobs": 4, "max_rss_mb": 4500, "seconds": 240, "cores": 0.9}}

    def problems(**request):
        entry = {"mem_mb": 8000, "runtime_min": 40, "cpus": 1, "gpu": 0, **request}
        return slurm_requests.compare(peaks, {"train_dagger": entry})[0]["problems"]

    assert problems() == []
    assert problems(mem_mb=4000) == ["mem_mb 4000 below the peak 4500"]
    assert problems(mem_mb=64000) == ["mem_mb 64000 above 18000"]
    assert problems(runtime_min=3) == ["runtime 3 min below 240 s"]
    assert problems(runtime_min=720) == ["runtime 720 min above 40"]
    assert problems(cpus=8) == ["8 CPUs for 0.90 cores busy"]
    missing = slurm_requests.compare(peaks, {})[0]
    assert missing["problems"] == ["measured but not in the dry run's jobs"]


def test_the_profiles_requests_are_read_as_snakemake_merges_them(slurm_requests, paper_requests):
    default = slurm_requests.planned_requests(REPO / "profiles/slurm", [])
    assert default["train_dagger"] == {"mem_mb": 8000, "runtime_min": 35, "cpus": 1, "gpu": 0}
    # a rule the profile does not name gets its own request (8 GB) or the profile's defaults
    assert default["make_synthetic"]["runtime_min"] == 30
    assert default["make_smallworld"]["mem_mb"] == 2000
    assert paper_requests["train_dagger"] == {
        "mem_mb": 64000,
        "runtime_min": 2900,
        "cpus": 2,
        "gpu": 1,
    }


@pytest.fixture(scope="module")
def paper_size_run():
    """The paper-size run's measurements (benchmarks/paper_scale.py --json), as committed."""
    import json

    return json.loads((REPO / "docs/reference/paper-size-run.json").read_text())


@pytest.mark.slow
def test_the_paper_profile_covers_the_projected_paper_jobs(
    slurm_requests, paper_requests, paper_size_run, tmp_path
):
    import importlib.util
    import sys

    sys.path.insert(0, str(REPO / "benchmarks"))
    try:
        spec = importlib.util.spec_from_file_location(
            "paper_scale", REPO / "benchmarks/paper_scale.py"
        )
        paper_scale = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(paper_scale)
    finally:
        sys.path.remove(str(REPO / "benchmarks"))
    projected = paper_size_run["projected_paper_jobs"]
    paper_scale.write_projected(
        projected, tmp_path, paper_scale.cores_busy(paper_size_run["per_rule"])
    )
    peaks = slurm_requests.measured_peaks(tmp_path / "benchmarks")
    rows = slurm_requests.compare(peaks, paper_requests)
    assert {row["rule"] for row in rows} >= {"train_dagger", "collect_dagger", "evaluate_policy"}
    assert [(row["rule"], row["problems"]) for row in rows if row["problems"]] == []


def test_training_requests_cover_the_measured_paper_size_peaks(paper_size_run):
    from flynn import config
    from flynn.dagger import memory

    resolved = config.load(
        REPO / "config.yaml", REPO / "config/paper.yaml", REPO / "config/paper-size.yaml"
    )
    fly = paper_size_run["connectome"]
    for model, measured in paper_size_run["per_rule"]["train_dagger"]["per_model"].items():
        request = memory.training_request_mb(resolved, model, fly["neurons"], fly["connections"])
        estimate = memory.training_peak_mb(resolved, model, fly["neurons"], fly["connections"])
        assert request >= measured["peak_rss_mb"], model
        # The estimate is a fit to the measurements, not a bound pulled from the air.
        assert abs(estimate - measured["peak_rss_mb"]) <= 0.25 * measured["peak_rss_mb"], model


def test_the_published_requests_are_what_todays_profile_asks(slurm_requests):
    """docs/clusters.md's table is made from a record: a change to a profile or to a rule's
    resources that the record does not carry is caught here, not read as current."""
    import json

    record = json.loads((REPO / "docs/reference/benchmarks/slurm-requests.json").read_text())
    workflow_profile = record["workflow_profile"]
    planned = slurm_requests.planned_requests(
        REPO / record["profile"],
        [REPO / path for path in record["configfiles"]],
        workflow_profile=None if workflow_profile is None else REPO / workflow_profile,
    )
    fields = ("mem_mb", "runtime_min", "cpus", "gpu")
    published = {
        row["rule"]: {field: row[field] for field in fields}
        for row in record["rows"]
        if "jobs" in row
    }
    today = {rule: {field: planned[rule][field] for field in fields} for rule in published}
    assert published == today, (
        "docs/reference/benchmarks/slurm-requests.json is stale: rerun "
        "benchmarks/slurm_requests.py --results results --publish on a default run"
    )
