"""flynn compare: planted differences of each kind, found in DAG order and explained."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pytest

from flynn import cli, numerics, provenance
from flynn.config import config_sha256
from flynn.errors import FlynnError
from flynn.provenance import compare

# A three-step chain: raw -> mid -> table, and a side file made from raw alone.
CHAIN = (
    ("raw.txt", "make_raw", [], {"seed": 0}),
    ("mid.txt", "make_mid", ["raw.txt"], {"scale": 2}),
    ("side.txt", "make_side", ["raw.txt"], {"k": 1}),
    ("table.csv", "make_table", ["mid.txt"], {"rows": 3}),
)
FINGERPRINT = {
    "mode": "portable",
    "cpu": {"model": "Machine A", "flags": ["avx", "avx2", "fma"]},
    "torch": {"cpu_capability": "AVX2", "threads": 1},
}


def make_run(
    workdir: Path,
    contents: dict[str, str] | None = None,
    configs: dict[str, dict] | None = None,
    fingerprints: dict[str, dict] | None = None,
    skip: tuple[str, ...] = (),
) -> Path:
    """Write the chain under ``workdir``/results as the rules would (paths relative to the
    workdir, one sidecar per file); the arguments plant differences per file."""
    contents, configs, fingerprints = contents or {}, configs or {}, fingerprints or {}
    cwd = Path.cwd()
    os.chdir(workdir)
    try:
        for name, rule, inputs, config in CHAIN:
            if name in skip:
                continue
            output = Path("results") / name
            output.parent.mkdir(parents=True, exist_ok=True)
            output.write_text(contents.get(name, f"{name} made by {rule}\n"))
            config = configs.get(name, config)
            fingerprint = fingerprints.get(name, FINGERPRINT)
            record = provenance.build_record(
                rule=rule,
                inputs=[Path("results") / i for i in inputs],
                params={"config": config},
                config_sha256=config_sha256(config),
                numerics=fingerprint,
            )
            provenance.write_sidecars([output], record)
    finally:
        os.chdir(cwd)
    return workdir / "results"


@pytest.fixture
def run_a(tmp_path) -> Path:
    (tmp_path / "a").mkdir()
    return make_run(tmp_path / "a")


def second_run(tmp_path, **planted) -> Path:
    (tmp_path / "b").mkdir()
    return make_run(tmp_path / "b", **planted)


def compared(a: Path, b: Path) -> compare.Comparison:
    return compare.compare(compare.load_run(a), compare.load_run(b))


def test_identical_runs_match_and_exit_zero(run_a, tmp_path, capsys):
    run_b = second_run(tmp_path)
    result = compared(run_a, run_b)
    assert result.same and result.compared == 4
    assert cli.main(["compare", str(run_a), str(run_b)]) == 0
    assert "4 files, every output matches" in capsys.readouterr().out


def test_a_configuration_change_is_the_root_and_downstream_follows(run_a, tmp_path, capsys):
    run_b = second_run(
        tmp_path,
        contents={"mid.txt": "other\n", "table.csv": "other\n"},
        configs={"mid.txt": {"scale": 3}},
    )
    result = compared(run_a, run_b)
    assert [d.path for d in result.differences] == ["mid.txt", "table.csv"]  # DAG order
    root, follower = result.differences
    assert root.root and root.causes == {"configuration": ["scale: 2 vs 3"]}
    assert not follower.root and follower.upstream == ["mid.txt"]
    assert cli.main(["compare", str(run_a), str(run_b)]) == 1
    out = capsys.readouterr().out
    assert "differs: mid.txt [make_mid]  (first difference; its inputs match)" in out
    assert "differs: table.csv [make_table]  <- made from mid.txt" in out


def test_only_the_numerical_environment_differs_and_the_field_is_named(run_a, tmp_path, capsys):
    other = {**FINGERPRINT, "cpu": {**FINGERPRINT["cpu"], "model": "Machine B"}}
    other["torch"] = {"cpu_capability": "AVX512", "threads": 1}
    run_b = second_run(
        tmp_path,
        contents={"raw.txt": "bits\n", "mid.txt": "x\n", "side.txt": "y\n", "table.csv": "z\n"},
        fingerprints={name: other for name, *_ in CHAIN},
    )
    result = compared(run_a, run_b)
    (root,) = [d for d in result.differences if d.root]
    assert root.path == "raw.txt"
    assert root.causes == {
        "numerics": [
            'cpu.model: "Machine A" vs "Machine B"',
            'torch.cpu_capability: "AVX2" vs "AVX512"',
        ]
    }
    cli.main(["compare", str(run_a), str(run_b)])
    assert "numerics only differs:" in capsys.readouterr().out


def test_a_code_change_and_a_nondeterministic_job(run_a, tmp_path):
    run_b = second_run(tmp_path, contents={"side.txt": "random\n"})
    sidecar = provenance.sidecar_path(run_b / "side.txt")
    record = json.loads(sidecar.read_text())
    result = compared(run_a, run_b)
    (item,) = result.differences
    assert item.root and item.causes == {}  # nothing recorded differs: not deterministic
    record["src_flynn_sha256"] = "0" * 64
    sidecar.write_text(json.dumps(record))
    (item,) = compared(run_a, run_b).differences
    assert list(item.causes) == ["code"]
    assert item.causes["code"][0].startswith("src_flynn_sha256: ")


def test_missing_files_and_common_only(run_a, tmp_path):
    run_b = second_run(tmp_path, skip=("side.txt",))
    result = compared(run_a, run_b)
    assert [(d.path, d.kind) for d in result.differences] == [("side.txt", "only in A")]
    common = compare.compare(compare.load_run(run_a), compare.load_run(run_b), common_only=True)
    assert common.same and common.compared == 3


def test_a_published_reference_compares_like_the_folder(run_a, tmp_path):
    reference = tmp_path / "reference.json"
    manifest = compare.write_reference(run_a, reference, note="machine A")
    assert set(manifest["files"]) == {"raw.txt", "mid.txt", "side.txt", "table.csv"}
    assert len(manifest["numerics"]) == 1  # one environment, stored once
    assert compared(run_a, reference).same
    # A run in another folder, on another CPU, with one changed table: found from the file.
    other = {**FINGERPRINT, "cpu": {**FINGERPRINT["cpu"], "model": "Machine B"}}
    run_b = second_run(tmp_path, contents={"table.csv": "z\n"}, fingerprints={"table.csv": other})
    (item,) = compared(run_b, reference).differences
    assert item.path == "table.csv"
    assert item.causes == {"numerics": ['cpu.model: "Machine B" vs "Machine A"']}


def test_a_run_manifest_is_read_with_its_results_prefix(run_a, tmp_path):
    copy = tmp_path / "copy" / "results"
    shutil.copytree(run_a, copy)
    manifest = provenance.build_manifest(copy)
    # build_manifest keys files by their path from where it ran; make them "results/..."
    files = {
        f"results/{Path(p).relative_to(copy).as_posix()}": r for p, r in manifest["files"].items()
    }
    path = tmp_path / "manifest.json"
    path.write_text(json.dumps({**manifest, "files": files}))
    assert compared(run_a, path).same


def test_bad_inputs_are_one_line_errors(tmp_path):
    with pytest.raises(FlynnError, match="no such results folder or manifest"):
        compare.load_run(tmp_path / "nothing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(FlynnError, match="no provenance sidecars"):
        compare.load_run(tmp_path / "empty")
    bad = tmp_path / "bad.json"
    bad.write_text("[1, 2]")
    with pytest.raises(FlynnError, match="expected a manifest with a 'files' mapping"):
        compare.load_run(bad)


def test_fingerprint_differences_are_dotted_fields():
    a = {"cpu": {"model": "A", "flags": ["avx2"]}, "mode": "portable"}
    b = {"cpu": {"model": "A", "flags": ["avx2", "avx512f"]}, "mode": "native"}
    assert numerics.differences(a, b) == [
        'cpu.flags: ["avx2"] vs ["avx2", "avx512f"]',
        'mode: "portable" vs "native"',
    ]


def test_lineage_limits_the_comparison_to_a_file_and_its_sources(run_a, tmp_path, capsys):
    run_b = second_run(tmp_path, contents={"side.txt": "other\n"})
    assert not compared(run_a, run_b).same
    only = compare.compare(compare.load_run(run_a), compare.load_run(run_b), targets=["table.csv"])
    assert only.same and only.compared == 3  # table, mid, raw; not side
    assert cli.main(["compare", str(run_a), str(run_b), "--lineage", "table.csv"]) == 0
    assert cli.main(["compare", str(run_a), str(run_b), "--lineage", "nope.csv"]) == 2
    assert "--lineage nope.csv: in neither run" in capsys.readouterr().err


def _tamper_byte(path: Path) -> None:
    data = bytearray(path.read_bytes())
    data[0] ^= 0x01
    path.write_bytes(bytes(data))


def test_a_tampered_file_is_changed_since_its_sidecar_not_a_match(run_a, tmp_path, capsys):
    reference = tmp_path / "reference.json"
    compare.write_reference(run_a, reference)
    _tamper_byte(run_a / "mid.txt")
    result = compare.compare(compare.load_run(run_a), compare.load_run(reference))
    assert [(d.path, d.kind) for d in result.differences] == [
        ("mid.txt", "changed since its sidecar in A")
    ]
    assert cli.main(["compare", str(run_a), str(reference), "--lineage", "table.csv"]) == 1
    out = capsys.readouterr().out
    assert "changed since its sidecar in A: mid.txt [make_mid]" in out
    # Both sides folders: each side's files are hashed.
    run_b = second_run(tmp_path)
    result = compared(run_b, run_a)
    assert [(d.path, d.kind) for d in result.differences] == [
        ("mid.txt", "changed since its sidecar in B")
    ]


@pytest.mark.parametrize("case", ["byte", "sidecar hash", "deleted", "input remade"])
def test_audit_and_compare_agree_on_every_planted_fault(run_a, tmp_path, case):
    from flynn.provenance.audit import audit

    reference = tmp_path / "reference.json"
    compare.write_reference(run_a, reference)
    mid = run_a / "mid.txt"
    if case == "byte":
        _tamper_byte(mid)
    elif case == "sidecar hash":
        record = provenance.read_sidecar(mid)
        record["output_sha256"] = "0" * 64
        provenance.sidecar_path(mid).write_text(json.dumps(record))
    elif case == "deleted":
        mid.unlink()
    else:  # mid.txt made again with other bytes; table.csv, made from the old one, kept
        make_run(tmp_path / "a", contents={"mid.txt": "made again\n"}, skip=("table.csv",))
    assert not audit("results/table.csv", tmp_path / "a").ok
    result = compare.compare(compare.load_run(run_a), compare.load_run(reference))
    assert not result.same
    assert "mid.txt" in {d.path for d in result.differences}
