"""flynn rerun: which files of a model's branch it forces, and when it calls the branch done."""

import os
import time

import pytest

from flynn import rerun as rerun_module
from flynn.errors import FlynnError
from flynn.rerun import (
    branch_files,
    files_to_force,
    rerun,
    snakemake_command,
    take_training_seed,
)

BRANCH = [
    "results/models/flynn/seed0/iter1/data/shard0.parquet",
    "results/models/flynn/seed0/iter1/data/shard1.parquet",
    "results/models/flynn/seed0/iter1/checkpoint.pt",
    "results/models/flynn/seed0/iter1/validation.json",
    "results/models/flynn/seed0/iter2/data/shard0.parquet",
    "results/models/flynn/seed0/iter2/checkpoint.pt",
    "results/eval/flynn/seed0/blind/shard0.parquet",
    "results/eval/flynn/seed0/blind/shard0.states.npy",
    "results/eval/flynn/seed0/blind.parquet",
]


def _make(root, paths, mtime):
    for path in paths:
        file = root / path
        file.parent.mkdir(parents=True, exist_ok=True)
        file.write_text("x")
        os.utime(file, (mtime, mtime))


def test_branch_files_come_in_dag_order_without_sidecars(tmp_path):
    _make(tmp_path, BRANCH[::-1], 1000.0)
    _make(tmp_path, ["results/models/flynn/seed0/iter1/checkpoint.pt.prov.json"], 1000.0)
    _make(tmp_path, ["results/models/mobilenet/seed0/iter1/checkpoint.pt"], 1000.0)
    order = [f.path for f in branch_files(tmp_path, "flynn")]
    assert sorted(order) == sorted(BRANCH)
    assert order.index(BRANCH[0]) < order.index(BRANCH[2]) < order.index(BRANCH[4])
    assert order.index(BRANCH[5]) < order.index(BRANCH[6]) < order.index(BRANCH[8])
    assert all("mobilenet" not in p and not p.endswith(".prov.json") for p in order)


def test_first_call_forces_the_first_collection_shards(tmp_path):
    _make(tmp_path, BRANCH, 1000.0)
    assert files_to_force(tmp_path, "flynn", since=2000.0) == BRANCH[:2]


def test_after_an_interruption_it_forces_where_the_branch_stopped(tmp_path):
    _make(tmp_path, BRANCH, 1000.0)
    _make(tmp_path, BRANCH[:3], 3000.0)  # iteration 1 was remade before the kill
    assert files_to_force(tmp_path, "flynn", since=2000.0) == [BRANCH[3]]  # validation.json
    _make(tmp_path, BRANCH[:6], 3000.0)  # training finished, evaluation was killed
    assert files_to_force(tmp_path, "flynn", since=2000.0) == BRANCH[6:8]
    _make(tmp_path, BRANCH, 3000.0)
    assert files_to_force(tmp_path, "flynn", since=2000.0) == []


def test_one_training_run_is_a_branch_of_its_own(tmp_path):
    second = [p.replace("/seed0/", "/seed1/") for p in BRANCH]
    _make(tmp_path, BRANCH + second, 1000.0)
    assert [f.path for f in branch_files(tmp_path, "flynn", 1)] == sorted(
        second, key=[f.path for f in branch_files(tmp_path, "flynn")].index
    )
    # All runs: iteration 1's shards of both runs first; one run: only its own.
    assert files_to_force(tmp_path, "flynn", since=2000.0) == sorted(BRANCH[:2] + second[:2])
    assert files_to_force(tmp_path, "flynn", since=2000.0, training_seed=1) == second[:2]


def test_runs_outside_the_configuration_are_not_part_of_the_branch(tmp_path):
    (tmp_path / "Snakefile").write_text("")
    (tmp_path / "config.yaml").write_text("{}\n")
    (tmp_path / "seeds.yaml").write_text("dagger: {training_seeds: [0, 1]}\n")
    second = [p.replace("/seed0/", "/seed1/") for p in BRANCH]
    _make(tmp_path, BRANCH + second, 1000.0)
    # config.yaml trains run 0 only: run 1's files (a config/seeds.yaml run) are left out.
    configured = rerun_module.configured_training_seeds([], tmp_path)
    assert configured == [0]
    assert files_to_force(tmp_path, "flynn", 2000.0, configured=configured) == BRANCH[:2]
    overlay = ["--configfile", str(tmp_path / "seeds.yaml"), "-n"]
    assert rerun_module.configured_training_seeds(overlay, tmp_path) == [0, 1]
    with pytest.raises(FlynnError, match=r"--training-seed 1: not a training run .*\[0\]"):
        rerun("flynn", root=tmp_path, run=lambda c: 0, training_seed=1)
    # Runs interrupted at different stages each go on from their own earliest stale stage.
    _make(tmp_path, BRANCH[:3], 3000.0)
    forced = files_to_force(tmp_path, "flynn", 2000.0, configured=[0, 1])
    assert sorted(forced) == sorted([BRANCH[3], *second[:2]])


def test_the_training_seed_option_is_taken_from_the_snakemake_arguments():
    assert take_training_seed(["--configfile", "c.yaml"]) == (None, ["--configfile", "c.yaml"])
    assert take_training_seed(["-c", "2", "--training-seed", "3", "-n"]) == (3, ["-c", "2", "-n"])
    assert take_training_seed(["--training-seed=2"]) == (2, [])
    with pytest.raises(FlynnError, match="--training-seed: expected a non-negative integer"):
        take_training_seed(["--training-seed", "x"])
    with pytest.raises(FlynnError, match="--training-seed: expected a non-negative integer"):
        take_training_seed(["-n", "--training-seed"])


def test_the_command_builds_the_default_target_with_the_forced_files():
    command = snakemake_command(["a.parquet"], ["--configfile", "config/tiny.yaml"])
    assert command[-2:] == ["--configfile", "config/tiny.yaml"]
    assert not [a for a in command[3:] if a.endswith((".tex", ".pdf"))]  # rule all
    assert command[command.index("--forcerun") + 1] == "a.parquet"
    assert "--rerun-incomplete" in command and command[command.index("--cores") + 1] == "2"
    assert "--cores" not in snakemake_command([], ["-c", "4"])


def test_rerun_keeps_its_marker_until_the_branch_is_done(tmp_path, monkeypatch):
    (tmp_path / "Snakefile").write_text("")
    (tmp_path / "config.yaml").write_text("{}\n")  # dagger.training_seeds: [0]
    _make(tmp_path, BRANCH, time.time() - 100)
    calls = []

    def killed(command):  # snakemake remade iteration 1 and was killed
        calls.append(command)
        _make(tmp_path, BRANCH[:3], time.time() + 1)
        return 137

    assert rerun("flynn", root=tmp_path, run=killed, log=lambda _: None) == 1
    assert calls[0][calls[0].index("--forcerun") + 1 :][:2] == BRANCH[:2]
    marker = tmp_path / "results/.rerun/flynn.started"
    assert marker.is_file()

    class Clean:
        ok = True
        order = ("results/table1.tex",)

    monkeypatch.setattr(rerun_module, "audit", lambda *a: Clean())

    def finishes(command):
        calls.append(command)
        _make(tmp_path, BRANCH, time.time() + 2)
        return 0

    assert rerun("flynn", root=tmp_path, run=finishes, log=lambda _: None) == 0
    assert calls[1][calls[1].index("--forcerun") + 1] == BRANCH[3]  # went on, not over
    assert not marker.exists()
    # A rerun of one training run keeps a marker of its own.
    messages = []
    assert rerun("flynn", root=tmp_path, run=killed, log=messages.append, training_seed=0) == 1
    assert (tmp_path / "results/.rerun/flynn.seed0.started").is_file()
    assert "flynn --training-seed 0" in messages[-1]


def test_a_held_lock_is_a_one_line_error_naming_unlock(tmp_path):
    (tmp_path / "Snakefile").write_text("")
    (tmp_path / ".snakemake/locks").mkdir(parents=True)
    (tmp_path / ".snakemake/locks/0.input.lock").write_text("")
    with pytest.raises(FlynnError, match="snakemake --unlock"):
        rerun("flynn", root=tmp_path, run=lambda c: 0)


def test_the_workflow_folder_comes_from_snakemakes_directory_option(tmp_path):
    with pytest.raises(FlynnError, match="no Snakefile"):
        rerun("flynn", ["-d", str(tmp_path)], run=lambda c: 0)
    assert rerun_module._option(["--directory=/x", "-s", "S"], ("-d", "--directory")) == "/x"
