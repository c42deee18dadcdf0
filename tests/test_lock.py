"""The lock installs from a clone at any path: exact pins from the package index only."""

import re

from .conftest import REPO

PIN = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]*(\[[a-z0-9,_-]+\])?==[A-Za-z0-9.+!_-]+$")


def test_every_lock_line_is_an_exact_pin_from_the_index():
    lines = (REPO / "environment.lock").read_text(encoding="utf-8").splitlines()
    pins = [line for line in lines if line.strip() and not line.startswith("#")]
    assert len(pins) > 50
    bad = [line for line in pins if not PIN.match(line)]
    assert not bad, f"environment.lock: not an exact index pin (no '@ file:', URLs or paths): {bad}"
    assert not [line for line in pins if line.lower().startswith(("flynn==", "flynn @"))]


def test_the_pin_check_catches_what_pip_freeze_writes_for_a_checkout():
    assert not PIN.match("flynn @ file:///work/main")
    assert not PIN.match("torch @ https://download.pytorch.org/whl/torch-2.14.1.whl")
    assert not PIN.match("/abs/path/pkg.whl")
    assert PIN.match("torch==2.14.1") and PIN.match("nvidia-cublas-cu12==12.8.4.1")


def test_conda_env_uses_the_lock_and_a_relative_checkout():
    env = (REPO / "workflow/envs/flynn.yaml").read_text(encoding="utf-8")
    assert "-r ../../environment.lock" in env and "-e ../.." in env
    assert "file://" not in env
