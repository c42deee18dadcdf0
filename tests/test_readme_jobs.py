"""The dry-run job tables of config/README.md and docs/paper-scale.md are Snakemake's, for the
DAG as it stands."""

import importlib.util

import pytest

from .conftest import REPO

PAGE = "docs/paper-scale.md"  # the page holding the jobs:paper and jobs:paper-size blocks
PRESETS_PAGE = "config/README.md"  # the default, tiny and nulls presets' blocks


@pytest.fixture(scope="module")
def dry_run_jobs():
    spec = importlib.util.spec_from_file_location("dry_run_jobs", REPO / "scripts/dry_run_jobs.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.slow
@pytest.mark.parametrize(
    ("page_name", "name", "configfiles"),
    [
        (PAGE, "paper", ["config/paper.yaml"]),
        (PAGE, "paper-size", ["config/paper.yaml", "config/paper-size.yaml"]),
        (PRESETS_PAGE, "default", []),
        (PRESETS_PAGE, "tiny", ["config/tiny.yaml"]),
        (PRESETS_PAGE, "nulls", ["config/nulls.yaml"]),
    ],
)
def test_the_job_table_is_the_dry_runs(dry_run_jobs, tmp_path, page_name, name, configfiles):
    counts = dry_run_jobs.job_counts([REPO / f for f in configfiles])
    page = tmp_path / "page.md"
    page.write_text((REPO / page_name).read_text())
    changed = dry_run_jobs.update(page, name, dry_run_jobs.markdown(counts))
    option = f"--configfile {' '.join(configfiles)} " if configfiles else ""
    assert not changed, (
        f"{page_name}'s jobs:{name} table is stale; regenerate it with "
        f"scripts/dry_run_jobs.py {option}--update {page_name} --name {name}"
    )


def test_the_paper_preset_runs_seven_models(dry_run_jobs):
    # Parsed from the page's table: the paper's four, the rewired control and the two CNNs
    # without dropout, 7 models x 4 iterations x 50 shards, x 5 conditions x 10.
    text = (REPO / PAGE).read_text()
    block = text.split("<!-- jobs:paper -->\n", 1)[1].split("<!-- /jobs -->", 1)[0]
    rows = dict(line.strip("|").replace(" ", "").split("|") for line in block.splitlines()[2:])
    assert rows["collect_dagger"] == "1,400" and rows["train_dagger"] == "28"
    assert rows["evaluate_policy"] == "350" and rows["merge_evaluation"] == "35"
    assert rows["make_controls"] == "1" and rows["compare_with_paper"] == "1"


def test_update_replaces_only_its_own_block(dry_run_jobs, tmp_path):
    page = tmp_path / "page.md"
    page.write_text("a\n<!-- jobs:x -->\n<!-- /jobs -->\nb\n<!-- jobs:y -->\nold\n<!-- /jobs -->\n")
    assert dry_run_jobs.update(page, "y", "| new |")
    assert page.read_text() == (
        "a\n<!-- jobs:x -->\n<!-- /jobs -->\nb\n<!-- jobs:y -->\n| new |\n<!-- /jobs -->\n"
    )
    assert not dry_run_jobs.update(page, "y", "| new |")
    with pytest.raises(SystemExit, match="no '<!-- jobs:z -->'"):
        dry_run_jobs.update(page, "z", "| t |")
