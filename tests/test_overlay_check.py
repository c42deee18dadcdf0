"""A broken --configfile overlay is one line naming the file and the line, before Snakemake
reads it (flynn.overlay_check, through the .pth file scripts/bootstrap.sh installs)."""

import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

from flynn import overlay_check

from .conftest import REPO

BROKEN = "dagger:\n  models: [flynn\n  iterations: 2\n"


def test_the_overlay_files_are_read_off_snakemakes_command_line():
    assert overlay_check.snakemake_arguments([".venv/bin/snakemake", "-n"]) == ["-n"]
    assert overlay_check.snakemake_arguments(["python3", "-m", "snakemake", "-n"]) == ["-n"]
    assert overlay_check.snakemake_arguments(["python3", "/x/bin/snakemake"]) == []
    assert overlay_check.snakemake_arguments(["python3", "-c", "pass"]) is None
    assert overlay_check.snakemake_arguments(["flynn", "config"]) is None
    arguments = ["--cores", "2", "--configfile", "a.yaml", "b.yaml", "-n", "results/t.tex"]
    assert overlay_check.overlay_files(arguments) == ["a.yaml", "b.yaml"]
    assert overlay_check.overlay_files(["--configfiles=c.yaml", "t", "--configfile", "d"]) == [
        "c.yaml",
        "d",
    ]
    assert overlay_check.overlay_files(["--config", "seed=1", "results/t.tex"]) == []


def test_each_kind_of_broken_overlay_is_named_with_its_line(tmp_path):
    broken = tmp_path / "broken.yaml"
    broken.write_text(BROKEN)
    assert overlay_check.overlay_problem(broken) == (
        f"{broken}: line 3 not valid YAML (expected ',' or ']', but got ':')"
    )
    listed = tmp_path / "list.yaml"
    listed.write_text("- seed: 1\n")
    assert overlay_check.overlay_problem(listed) == (
        f"{listed}: expected a mapping of configuration keys at the top level, got a list"
    )
    empty = tmp_path / "empty.yaml"
    empty.write_text("")
    assert "got an empty file" in overlay_check.overlay_problem(empty)
    good = tmp_path / "good.yaml"
    good.write_text("seed: 3\n")
    assert overlay_check.overlay_problem(good) is None
    assert overlay_check.overlay_problem(tmp_path / "missing.yaml") is None  # Snakemake's to say
    command = ["snakemake", "--configfile", str(good), str(broken)]
    assert overlay_check.check(command).startswith(f"{broken}: line 3")


def test_the_environment_checks_overlays_as_every_python_starts():
    pth = Path(sysconfig.get_path("purelib")) / overlay_check.PTH_NAME
    assert pth.is_file(), f"{pth} missing: scripts/bootstrap.sh install writes it"
    assert pth.read_text() == overlay_check.PTH_LINE


@pytest.mark.parametrize("how", ["script", "module"])
def test_snakemake_names_the_broken_overlay_and_its_line(tmp_path, how):
    broken = tmp_path / "broken.yaml"
    broken.write_text(BROKEN)
    program = (
        [str(Path(sys.executable).with_name("snakemake"))]
        if how == "script"
        else [sys.executable, "-m", "snakemake"]
    )
    done = subprocess.run(
        [*program, "-n", "--cores", "1", "-d", str(tmp_path), "--configfile", str(broken)],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 1
    assert done.stderr.strip() == (
        f"flynn error: {broken}: line 3 not valid YAML (expected ',' or ']', but got ':') "
        "(fix the overlay given to --configfile)"
    )
    assert not (tmp_path / ".snakemake").exists()  # Snakemake never started


def test_a_good_overlay_goes_on_to_snakemake(tmp_path):
    good = tmp_path / "good.yaml"
    good.write_text("seed: 3\n")
    snakefile = str(REPO / "workflow/Snakefile")
    target = "results/connectome/fly/stats.json"  # before --configfile, which takes several
    done = subprocess.run(
        [
            *(sys.executable, "-m", "snakemake", target, "-n", "--cores", "1"),
            *("-d", str(tmp_path), "-s", snakefile, "--configfile", str(good)),
        ],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert "flynn error" not in done.stderr
