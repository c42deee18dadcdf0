"""Shared by the benchmark scripts: peak memory of a process and running a step in a fresh one."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path


def peak_rss_gb() -> float:
    """This process's peak resident memory (VmHWM, GiB).

    Not getrusage: on Linux ru_maxrss survives fork+exec, so a child would report the
    parent's peak.
    """
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024**2
    raise RuntimeError("no VmHWM in /proc/self/status (Linux only)")


def in_fresh_process(script: str, *args: str, env: dict[str, str] | None = None) -> dict:
    """Run ``script --child ...`` (in ``env``, else this environment) and return the JSON
    object it prints last."""
    done = subprocess.run(
        [sys.executable, script, "--child", *args],
        capture_output=True,
        text=True,
        check=True,
        env=env,
    )
    return json.loads(done.stdout.strip().splitlines()[-1])


def full_size_fly(folder: Path, n_neurons: int = 139_255, mean_out_degree: float = 38.4) -> Path:
    """Generate and prepare the full-size synthetic fly wiring in ``folder``; returns its path."""
    from flynn import config
    from flynn.config import SyntheticConfig
    from flynn.connectome import prepare, synthetic

    raw, fly = folder / "raw", folder / "fly"
    synthetic.generate(SyntheticConfig(n_neurons, mean_out_degree, 5, 0), raw, log=lambda _: None)
    resolved = config.resolve({}, config.load_schema())
    prepare.run(
        prepare.FafbPaths.in_folder(raw), fly, config.prepare_config(resolved), log=lambda _: None
    )
    return fly


def report_targets(
    result: dict, measured: dict, seconds: float, peak_gb: float, json_path: Path | None
) -> None:
    """Add the verdict against the targets to ``result``, print it, and write the JSON file."""
    result["targets"] = {"seconds": seconds, "peak_gb": peak_gb}
    result["meets_targets"] = measured["seconds"] <= seconds and measured["peak_gb"] <= peak_gb
    verdict = "met" if result["meets_targets"] else "NOT met"
    print(f"targets (<= {seconds:.0f} s, <= {peak_gb:.0f} GB): {verdict}")
    if json_path:
        json_path.write_text(json.dumps(result, indent=2) + "\n")
