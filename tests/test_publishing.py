"""What others need to cite and reuse the workflow: citation, catalog layout, preset guide."""

import tomllib

import yaml

from .conftest import REPO

PAPER_TITLE = "FLYNN: Robust Neural Network for Robot Navigation using Fly Brain Topology"


def test_the_citation_file_agrees_with_the_package_and_cites_the_paper():
    citation = yaml.safe_load((REPO / "CITATION.cff").read_text())
    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    assert citation["cff-version"] == "1.2.0" and citation["type"] == "software"
    assert citation["version"] == project["version"]
    assert citation["license"] == project["license"] == "MIT"
    (paper,) = [r for r in citation["references"] if r["title"] == PAPER_TITLE]
    assert [a["family-names"] for a in paper["authors"]] == ["Wang", "Chen"]


def test_the_workflow_follows_the_catalogs_layout():
    assert (REPO / "workflow/Snakefile").is_file()
    # Snakemake finds workflow/Snakefile by itself; a second top-level entry point would hide
    # rule all's default_target (an included file's default target is not the run's default).
    assert not (REPO / "Snakefile").exists()
    usage = yaml.safe_load((REPO / ".snakemake-workflow-catalog.yml").read_text())["usage"]
    assert set(usage) <= {"mandatory-flags", "software-stack-deployment", "report"}
    assert usage["mandatory-flags"]["flags"] == "--cores 2"
    assert usage["mandatory-flags"]["desc"].strip()
    stack = usage["software-stack-deployment"]
    assert set(stack) <= {"conda", "apptainer", "apptainer+conda"}
    assert all(isinstance(value, bool) for value in stack.values())
    assert stack["conda"] == (REPO / "workflow/envs/flynn.yaml").is_file()
    assert isinstance(usage["report"], bool)


def test_the_preset_guide_describes_every_preset():
    guide = (REPO / "config/README.md").read_text()
    presets = ["config.yaml", *(f"config/{p.name}" for p in sorted(REPO.glob("config/*.yaml")))]
    assert len(presets) >= 6
    missing = [preset for preset in presets if f"`{preset}`" not in guide]
    assert not missing, f"config/README.md does not describe {missing}"
