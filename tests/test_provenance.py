import json
import subprocess
from pathlib import Path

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


def _job(path: Path, rule: str, inputs=()) -> Path:
    """``path`` written and given its sidecar as a job of ``rule`` reading ``inputs``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(f"{rule}: {[Path(p).read_text() for p in inputs]}")
    provenance.write_sidecars([path], provenance.build_record(rule=rule, inputs=inputs))
    return path


def test_an_input_changed_by_hand_is_named_by_the_job_the_manifest_and_the_console(
    tmp_path, monkeypatch, caplog
):
    monkeypatch.chdir(tmp_path)
    shard = _job(Path("results/eval/shard0.parquet"), "evaluate_policy")
    shard.write_text("tampered")  # after its job wrote it and its sidecar
    with caplog.at_level("WARNING", logger="flynn"):
        merged = _job(Path("results/eval/checker.parquet"), "merge_evaluation", [shard])
    assert provenance.read_sidecar(merged)["inputs_changed_since_sidecar"] == [str(shard)]
    assert f"{shard}: its bytes are not those its sidecar recorded" in caplog.text
    table = _job(Path("results/table1.csv"), "make_table1", [merged])
    assert "inputs_changed_since_sidecar" not in provenance.read_sidecar(table)
    manifest = provenance.build_manifest("results", roots=[table])
    assert manifest["made_from_inputs_changed_since_sidecar"] == [
        {"file": str(merged), "inputs": [str(shard)]}
    ]
    Path("results/provenance").mkdir()
    Path("results/provenance/manifest.json").write_text(json.dumps(manifest))
    (line,) = provenance.changed_input_lines("results")
    assert line.startswith(
        "flynn: 1 file(s) of this run were made from inputs whose bytes are not those their "
        f"sidecars recorded (changed by hand?): {merged} <- {shard};"
    )
    # A run whose inputs are as their jobs wrote them says nothing.
    Path("results/provenance/manifest.json").write_text(json.dumps({"files": {}}))
    assert provenance.changed_input_lines("results") == []


def test_a_manifest_of_a_runs_targets_leaves_out_other_files_in_the_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    raw = _job(Path("results/raw/connections.csv"), "make_synthetic")
    table = _job(Path("results/table1.csv"), "make_table1", [raw])
    _job(Path("results/models/efficientnet/seed2/checkpoint.pt"), "train_dagger", [raw])
    manifest = provenance.build_manifest("results", roots=[table], preset="tiny")
    assert list(manifest["files"]) == [str(raw), str(table)]
    assert manifest["preset"] == "tiny"
    # Without roots: every sidecar in the folder, as before.
    assert len(provenance.build_manifest("results")["files"]) == 3
