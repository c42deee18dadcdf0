"""Nothing of flynn runs as a Python process of its environment starts, and a broken overlay
still gets a message: Snakemake's own, and the file and line from `flynn config`."""

import subprocess
import sys
import sysconfig
from pathlib import Path

from .conftest import REPO


def test_no_startup_hook_of_flynn_is_installed():
    site_packages = Path(sysconfig.get_path("purelib"))
    hooks = [
        path.name
        for path in site_packages.glob("*.pth")
        if "flynn" in path.read_text(errors="replace") and not path.name.startswith("__editable__")
    ]
    assert hooks == []


def test_a_broken_overlay_stops_snakemake_and_flynn_config_names_its_line(tmp_path):
    broken = tmp_path / "bad.yaml"
    broken.write_text("dagger:\n  models: [flynn\n  iterations: 1\n")
    snakefile = str(REPO / "workflow/Snakefile")
    snakemake = subprocess.run(
        [
            sys.executable,
            "-m",
            "snakemake",
            "-s",
            snakefile,
            "-n",
            "-d",
            str(tmp_path),
            "--configfile",
            str(broken),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert snakemake.returncode != 0
    assert "Config file is not valid JSON or YAML" in snakemake.stdout + snakemake.stderr
    assert not (tmp_path / "results").exists()
    flynn = subprocess.run(
        [sys.executable, "-m", "flynn.cli", "config", "--configfile", str(broken)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert flynn.returncode == 2
    assert flynn.stderr.strip().endswith(
        f"{broken}: line 3 not valid YAML (expected ',' or ']', but got ':')"
    )
