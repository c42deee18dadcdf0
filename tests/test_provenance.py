import json
import subprocess

import pytest

from flynn import provenance
from flynn.io import sha256_file


def test_sidecar_records_inputs_code_and_output_hash(tmp_path):
    source = tmp_path / "in.txt"
    source.write_text("input")
    output = tmp_path / "out.txt"
    output.write_text("output")
    record = provenance.build_record(
        rule="demo",
        inputs=[source],
        wildcards={"wiring": "fly"},
        params={"k": (1, 2)},
        seeds={"seed": 4},
        config_sha256="c" * 64,
        preset="tiny",
    )
    (sidecar,) = provenance.write_sidecars([output], record)
    assert sidecar.name == "out.txt.prov.json"
    data = json.loads(sidecar.read_text())
    assert data["rule"] == "demo"
    assert data["wildcards"] == {"wiring": "fly"}
    assert data["params"] == {"k": [1, 2]}
    assert data["seeds"] == {"seed": 4}
    assert data["inputs"] == {str(source): sha256_file(source)}
    assert data["output_sha256"] == sha256_file(output)
    assert len(data["src_flynn_sha256"]) == 64
    assert data["environment_lock_sha256"] == sha256_file(
        provenance.code_root() / "environment.lock"
    )
    assert set(data["git"]) == {"commit", "dirty"}
    assert data["packages"]["numpy"]
    assert data["created_utc"].endswith("+00:00")
    # The job's start: this process's (a Snakemake job's script has a process of its own).
    assert data["started_utc"] == provenance.process_started_utc()
    assert data["started_utc"] <= data["created_utc"]
    assert data["output_size"] == len("output") and data["sidecar_version"] == 3
    assert provenance.read_sidecar(output) == data


def test_tree_hash_changes_with_content_and_names(tmp_path):
    (tmp_path / "a.py").write_text("x = 1\n")
    first = provenance.tree_sha256(tmp_path)
    assert provenance.tree_sha256(tmp_path) == first
    (tmp_path / "a.py").write_text("x = 2\n")
    second = provenance.tree_sha256(tmp_path)
    assert second != first
    (tmp_path / "a.py").rename(tmp_path / "b.py")
    third = provenance.tree_sha256(tmp_path)
    assert third != second
    # Only the code counts: other files and __pycache__ leave the hash as it was.
    (tmp_path / "notes.txt").write_text("ignored")
    assert provenance.tree_sha256(tmp_path) == third
    (tmp_path / "__pycache__").mkdir()
    (tmp_path / "__pycache__" / "b.py").write_text("x = 3\n")
    assert provenance.tree_sha256(tmp_path) == third


def test_git_state_reports_commit_and_dirty_flag(tmp_path):
    def git(*args):
        subprocess.run(["git", "-C", str(tmp_path), *args], check=True, capture_output=True)

    assert provenance.git_state(tmp_path) == {"commit": None, "dirty": None}
    git("init", "-q")
    (tmp_path / "f.txt").write_text("1")
    git("add", "f.txt")
    git("-c", "user.email=t@t", "-c", "user.name=t", "commit", "-qm", "init")
    clean = provenance.git_state(tmp_path)
    assert len(clean["commit"]) == 40 and clean["dirty"] is False
    (tmp_path / "f.txt").write_text("2")
    assert provenance.git_state(tmp_path)["dirty"] is True


def test_remove_stale_sidecars(tmp_path):
    output = tmp_path / "x.bin"
    provenance.sidecar_path(output).write_text("{}")
    provenance.remove_stale_sidecars([output])
    assert not provenance.sidecar_path(output).exists()


def test_read_sidecar_of_unrecorded_file_is_a_clear_error(tmp_path):
    from flynn.errors import InputError

    with pytest.raises(InputError, match=r"x.bin.prov.json: file not found"):
        provenance.read_sidecar(tmp_path / "x.bin")


def test_a_named_runs_manifest_reaches_into_the_default_run_and_the_default_leaves_it_out(
    tmp_path, monkeypatch
):
    monkeypatch.chdir(tmp_path)

    def made(path, rule, inputs=()):
        path = tmp_path / path
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(rule)
        record = {"rule": rule, "inputs": {str(p): "0" * 64 for p in inputs}}
        provenance.sidecar_path(path).write_text(json.dumps(record))

    made("results/raw/synthetic/connections.csv.gz", "make_synthetic")
    made(
        "results/eval/flynn/seed0/checker.parquet",
        "merge_evaluation",
        ["results/raw/synthetic/connections.csv.gz"],
    )
    made(
        "results/runs/nodrop/table1.csv",
        "make_table1",
        ["results/eval/flynn/seed0/checker.parquet"],
    )
    named = provenance.build_manifest("results/runs/nodrop")
    assert list(named["files"]) == [
        "results/eval/flynn/seed0/checker.parquet",
        "results/raw/synthetic/connections.csv.gz",
        "results/runs/nodrop/table1.csv",
    ]
    default = provenance.build_manifest("results")
    assert "results/runs/nodrop/table1.csv" not in default["files"]
    assert default["files_per_rule"] == {"make_synthetic": 1, "merge_evaluation": 1}
