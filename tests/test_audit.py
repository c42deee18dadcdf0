"""flynn audit: a hand-made three-step lineage, tampered with and restored."""

import json

from flynn import provenance
from flynn.cli import main
from flynn.provenance.audit import audit, describe_break


def _job(root, rule, inputs, output, text):
    path = root / output
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    record = provenance.build_record(
        rule=rule, inputs=[root / i for i in inputs], wildcards={"model": "flynn"}
    )
    # Sidecars store paths as the rule saw them: relative to where Snakemake ran.
    record["inputs"] = {i: provenance.sha256_file(root / i) for i in inputs}
    provenance.write_sidecars([path], record)


def _lineage(root):
    _job(root, "make_raw", [], "results/raw/a.csv", "raw\n")
    _job(root, "prepare", ["results/raw/a.csv"], "results/mid/b.json", "{}\n")
    _job(root, "table", ["results/mid/b.json", "results/raw/a.csv"], "results/t.tex", "T\n")


def test_intact_lineage_passes_and_lists_every_file(tmp_path, capsys):
    _lineage(tmp_path)
    report = audit("results/t.tex", tmp_path)
    assert report.ok and report.order == [
        "results/t.tex",
        "results/mid/b.json",
        "results/raw/a.csv",
    ]
    assert report.nodes["results/mid/b.json"].rule == "prepare"
    assert main(["audit", "results/t.tex", "--root", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "[OK ] results/t.tex  <- rule table model=flynn" in out
    assert "results/raw/a.csv (see above)" in out and "3 files, every hash matches" in out


def test_a_changed_intermediate_is_named_and_restoring_it_passes(tmp_path, capsys):
    _lineage(tmp_path)
    middle = tmp_path / "results/mid/b.json"
    middle.write_text('{"tampered": true}\n')
    report = audit("results/t.tex", tmp_path)
    assert not report.ok and report.first_broken == "results/mid/b.json"
    assert report.broken_since == "results/t.tex"
    assert report.nodes["results/t.tex"].stale_inputs == {"results/mid/b.json": "changed"}
    assert report.nodes["results/mid/b.json"].status == "changed"
    assert describe_break(report).startswith("results/mid/b.json: changed since results/t.tex")
    assert main(["audit", "results/t.tex", "--root", str(tmp_path), "--json"]) == 1
    data = json.loads(capsys.readouterr().out)
    # The JSON names the same file as the text: the one that changed.
    assert data["ok"] is False and data["first_broken"] == "results/mid/b.json"
    assert data["broken_since"] == "results/t.tex"
    assert {f["path"]: f["status"] for f in data["files"]}["results/mid/b.json"] == "changed"
    middle.write_text("{}\n")
    assert audit("results/t.tex", tmp_path).ok


def test_missing_files_and_sidecars_break_the_lineage(tmp_path):
    _lineage(tmp_path)
    (tmp_path / "results/raw/a.csv").unlink()
    report = audit("results/t.tex", tmp_path)
    assert report.nodes["results/raw/a.csv"].status == "missing"
    assert "results/raw/a.csv: missing since" in describe_break(report)
    assert report.first_broken == "results/raw/a.csv"
    assert "results/raw/a.csv" in report.nodes[report.broken_since].stale_inputs
    _lineage(tmp_path)
    provenance.sidecar_path(tmp_path / "results/t.tex").unlink()
    report = audit("results/t.tex", tmp_path)
    assert (
        report.first_broken == "results/t.tex"
        and report.broken_since is None
        and report.nodes["results/t.tex"].status == "no sidecar"
    )
    assert audit("results/nothing.tex", tmp_path).nodes["results/nothing.tex"].status == "missing"


def test_manifest_gathers_every_sidecar(tmp_path):
    _lineage(tmp_path)
    manifest = provenance.build_manifest(tmp_path / "results")
    assert set(manifest["files"]) == {
        str(tmp_path / p) for p in ("results/raw/a.csv", "results/mid/b.json", "results/t.tex")
    }
    assert manifest["files_per_rule"] == {"make_raw": 1, "prepare": 1, "table": 1}
