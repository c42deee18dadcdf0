"""flynn.provenance.crate: a synthetic run's sidecars as a Provenance Run Crate, read back and
audited."""

import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest

from flynn import provenance
from flynn.cli import main
from flynn.errors import FlynnError
from flynn.io import sha256_file
from flynn.provenance.audit import audit, describe_break
from flynn.provenance.crate import (
    CRATE_NAME,
    build_crate,
    default_workflow_id,
    lineage_records,
    read_crate,
    write_crate,
)

from .conftest import REPO

# CI installs roc-validator in a venv of its own (.ci/tools.lock) and names it here; a
# developer may have it in .venv.
VALIDATOR_VARIABLE = "FLYNN_ROC_VALIDATOR"
CONTEXT_URL = "https://w3id.org/ro/crate/1.1/context"
# The terms of https://w3id.org/ro/crate/1.1/context the crate uses, with that context's IRIs
# (as in rocrate 0.9.0's rocrate/data/ro-crate.jsonld): the validator expands the crate with
# them offline. test_the_crate_uses_only_terms_of_the_offline_context keeps the list complete.
RO_CRATE_1_1_TERMS = {
    **{
        term: f"http://schema.org/{term}"
        for term in (
            "ComputerLanguage",
            "Person",
            "ScholarlyArticle",
            "affiliation",
            "author",
            "citation",
            "creditText",
            "ControlAction",
            "CreateAction",
            "CreativeWork",
            "Dataset",
            "HowTo",
            "HowToStep",
            "OrganizeAction",
            "PropertyValue",
            "SoftwareApplication",
            "SoftwareSourceCode",
            "about",
            "actionStatus",
            "additionalType",
            "contentSize",
            "datePublished",
            "description",
            "encodingFormat",
            "endTime",
            "exampleOfWork",
            "hasPart",
            "identifier",
            "instrument",
            "license",
            "mainEntity",
            "mentions",
            "multipleValues",
            "name",
            "object",
            "position",
            "programmingLanguage",
            "result",
            "softwareRequirements",
            "startTime",
            "step",
            "url",
            "value",
            "valueRequired",
            "version",
            "workExample",
        )
    },
    "File": "http://schema.org/MediaObject",
    "ComputationalWorkflow": "https://bioschemas.org/ComputationalWorkflow",
    "FormalParameter": "https://bioschemas.org/FormalParameter",
    "input": "https://bioschemas.org/ComputationalWorkflow#input",
    "output": "https://bioschemas.org/ComputationalWorkflow#output",
    "conformsTo": "http://purl.org/dc/terms/conformsTo",
}


def _job(root, rule, inputs, outputs, wildcards=None, config=None):
    """One job of a run in ``root``: its outputs written, with sidecars from
    flynn.provenance's own writer (paths relative to ``root``, as Snakemake's)."""
    paths = []
    for name, text in outputs.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
        paths.append(path)
    record = provenance.build_record(
        rule=rule,
        inputs=[root / i for i in inputs],
        wildcards=wildcards or {},
        params={"config": config or {"preset": "tiny", "seed": 0}},
        seeds={"seed": 3},
        preset="tiny",
    )
    record["inputs"] = {i: sha256_file(root / i) for i in inputs}
    for path in provenance.write_sidecars(paths, record):
        data = json.loads(path.read_text())
        data["output"] = str(Path(data["output"]).relative_to(root))
        path.write_text(json.dumps(data))


def _run(root):
    """A three-rule run: raw -> two model jobs (wildcards) -> a table and a figure."""
    _job(root, "make_raw", [], {"results/raw/a.csv": "x\n1\n"})
    for model in ("flynn", "mobilenet"):
        _job(
            root,
            "train",
            ["results/raw/a.csv"],
            {
                f"results/models/{model}/checkpoint.pt": model,
                f"results/models/{model}/log.json": "{}",
            },
            wildcards={"model": model},
            config={"preset": "tiny", "seed": 0, "dagger": {"lr": 0.001, "models": [model]}},
        )
    _job(
        root,
        "make_table1",
        ["results/models/flynn/checkpoint.pt", "results/models/mobilenet/checkpoint.pt"],
        {"results/table1.tex": "T\n", "results/figures/perf.png": "PNG"},
    )
    return root / "results"


def _entities(results):
    return read_crate(results / CRATE_NAME)


def _types(entity):
    kind = entity["@type"]
    return {kind} if isinstance(kind, str) else set(kind)


def test_every_sidecar_is_a_file_with_its_sha256_made_by_a_create_action(tmp_path):
    results = _run(tmp_path)
    write_crate(results)
    entities = _entities(results)
    sidecars = sorted(results.rglob(f"*{provenance.SIDECAR_SUFFIX}"))
    assert len(sidecars) == 7
    made = {}
    for action in entities.values():
        if "CreateAction" in _types(action) and action["@id"] != "#run":
            results_of = action["result"]
            for made_file in results_of if isinstance(results_of, list) else [results_of]:
                made[made_file["@id"]] = action
    for sidecar in sidecars:
        record = json.loads(sidecar.read_text())
        file_id = str(Path(record["output"]).relative_to("results"))
        entity = entities[file_id]
        assert entity["@type"] == "File" and entity["sha256"] == record["output_sha256"]
        assert entity["contentSize"] == str(record["output_size"])
        assert made[file_id]["instrument"] == {"@id": f"#rule/{record['rule']}"}
    assert entities["table1.tex"]["encodingFormat"] == "application/x-tex"
    assert entities["figures/perf.png"]["encodingFormat"] == "image/png"
    root = entities["./"]
    workflow = default_workflow_id(results)
    assert (results / workflow).resolve() == REPO / "workflow/Snakefile"
    assert root["mainEntity"] == {"@id": workflow}
    assert {"@id": "raw/a.csv"} in root["hasPart"]
    assert {"@id": "https://w3id.org/ro/wfrun/provenance/0.5"} in root["conformsTo"]


def test_each_job_has_instrument_inputs_outputs_parameters_and_times(tmp_path):
    results = _run(tmp_path)
    write_crate(results)
    entities = _entities(results)
    job = entities["#job/train/model=flynn"]
    assert job["@type"] == "CreateAction" and job["instrument"] == {"@id": "#rule/train"}
    assert job["result"] == [
        {"@id": "models/flynn/checkpoint.pt"},
        {"@id": "models/flynn/log.json"},
    ]
    objects = [entities[o["@id"]] for o in job["object"]]
    assert [o["@id"] for o in objects if o["@type"] == "File"] == ["raw/a.csv"]
    values = {o["name"]: o["value"] for o in objects if o["@type"] == "PropertyValue"}
    assert values == {
        "config.preset": "tiny",
        "config.seed": 0,
        "config.dagger.lr": 0.001,
        "config.dagger.models": '["flynn"]',
        "wildcards.model": "flynn",
        "seeds.seed": 3,
    }
    lr = entities["#rule/train/param/config.dagger.lr"]
    assert lr["@type"] == "FormalParameter" and lr["additionalType"] == "Float"
    assert {"@id": "#rule/train/param/config.dagger.lr"} in entities["#rule/train"]["input"]
    assert job["startTime"] <= job["endTime"] and job["endTime"].endswith("+00:00")
    # The profile's structure: a step per rule, a ControlAction per job, one OrganizeAction.
    control = entities["#control/job/train/model=flynn"]
    assert control["instrument"] == {"@id": "#step/train"}
    assert control["object"] == {"@id": "#job/train/model=flynn"}
    assert entities["#step/train"]["workExample"] == {"@id": "#rule/train"}
    engine = entities["#engine-run"]
    assert engine["@type"] == "OrganizeAction" and len(engine["object"]) == 4
    assert engine["result"] == {"@id": "#run"}
    run = entities["#run"]
    assert run["instrument"] == {"@id": default_workflow_id(results)}
    # No collect_provenance job: the run's results are the files no job read.
    assert [r["@id"] for r in run["result"]] == [
        "figures/perf.png",
        "models/flynn/log.json",
        "models/mobilenet/log.json",
        "table1.tex",
    ]
    code = entities[entities["#rule/train"]["softwareRequirements"]["@id"]]
    assert code["name"] == "flynn" and code["version"].startswith(
        provenance.git_state(REPO)["commit"] or "unknown"
    )
    facts = {entities[i["@id"]]["name"]: entities[i["@id"]]["value"] for i in code["identifier"]}
    assert facts["environment_lock_sha256"] == sha256_file(REPO / "environment.lock")
    assert {"@id": "https://pypi.org/project/numpy/" + code_version("numpy") + "/"} in code[
        "softwareRequirements"
    ]


def code_version(name):
    return provenance.package_versions([name])[name]


def test_the_same_sidecars_give_the_same_bytes(tmp_path):
    results = _run(tmp_path)
    first = write_crate(results).read_bytes()
    assert write_crate(results).read_bytes() == first
    # The crate does not read itself, nor its own sidecar (the rule writes one).
    provenance.write_sidecars([results / CRATE_NAME], provenance.build_record(rule="x", inputs=[]))
    assert write_crate(results).read_bytes() == first
    assert build_crate(results) == json.loads(first)
    assert list(results.glob(".tmp-*")) == []


def test_a_sidecar_without_its_start_or_size_is_a_one_line_error_naming_it(tmp_path):
    results = _run(tmp_path)
    sidecar = provenance.sidecar_path(results / "table1.tex")
    record = json.loads(sidecar.read_text())
    del record["started_utc"], record["output_size"]
    sidecar.write_text(json.dumps(record))
    with pytest.raises(FlynnError) as error:
        build_crate(results)
    assert str(error.value) == (
        f"{sidecar}: no started_utc or output_size (a sidecar of an unreleased flynn): rerun "
        "the job that made it"
    )


def test_a_corrupt_or_missing_sidecar_is_one_line_naming_it(tmp_path):
    results = _run(tmp_path)
    manifest = provenance.build_manifest(results)
    (results / "provenance").mkdir()
    (results / "provenance/manifest.json").write_text(json.dumps(manifest))
    sidecar = provenance.sidecar_path(results / "models/flynn/log.json")
    sidecar.write_text('{"rule": "train",')
    with pytest.raises(FlynnError, match=r"log\.json\.prov\.json: not valid JSON") as error:
        build_crate(results)
    assert "\n" not in str(error.value)
    sidecar.write_text('{"rule": "train"}')
    with pytest.raises(FlynnError, match=r"log\.json\.prov\.json: expected key 'output' \(str\)"):
        build_crate(results)
    sidecar.unlink()
    with pytest.raises(FlynnError) as error:
        build_crate(results)
    assert str(error.value) == (
        f"{sidecar}: missing (expected the provenance sidecar of "
        f"{results}/models/flynn/log.json, which {results}/provenance/manifest.json lists)"
    )
    assert main(["crate", str(tmp_path / "nowhere")]) == 2
    with pytest.raises(FlynnError, match="expected an RO-Crate"):
        (tmp_path / "bad.json").write_text("[]")
        read_crate(tmp_path / "bad.json")


def test_audit_through_the_crate_finds_a_modified_file(tmp_path, capsys):
    results = _run(tmp_path)
    assert main(["crate", str(results)]) == 0
    assert "4 jobs, 8 files" in capsys.readouterr().out
    crate = results / CRATE_NAME
    records = lineage_records(crate, tmp_path)
    assert records["results/table1.tex"]["rule"] == "make_table1"
    assert records["results/models/flynn/checkpoint.pt"]["wildcards"] == {"model": "flynn"}
    report = audit("results/table1.tex", tmp_path, crate=crate)
    assert report.ok and report.order == [
        "results/table1.tex",
        "results/models/flynn/checkpoint.pt",
        "results/raw/a.csv",
        "results/models/mobilenet/checkpoint.pt",
    ]
    (tmp_path / "results/raw/a.csv").write_text("x\n2\n")
    report = audit("results/table1.tex", tmp_path, crate=crate)
    assert not report.ok and report.first_broken == "results/raw/a.csv"
    assert describe_break(report) == (
        f"results/raw/a.csv: changed since results/models/flynn/checkpoint.pt was made from "
        f"it (recorded by {crate})"
    )
    args = ["audit", str(crate.relative_to(tmp_path)), "results/table1.tex"]
    assert main([*args, "--root", str(tmp_path)]) == 1
    assert "audit: BROKEN: results/raw/a.csv: changed" in capsys.readouterr().out
    # A crate alone audits every result of the run; --crate reads it for the file given.
    assert main(["audit", str(crate), "--root", str(tmp_path), "--json"]) == 1
    reports = json.loads(capsys.readouterr().out)
    assert [r["target"] for r in reports] == [
        "results/figures/perf.png",
        "results/models/flynn/log.json",
        "results/models/mobilenet/log.json",
        "results/table1.tex",
    ]
    assert not any(r["ok"] for r in reports)
    assert all(
        r["crate"] == str(crate) and r["first_broken"] == "results/raw/a.csv" for r in reports
    )
    (tmp_path / "results/table1.tex").write_text("T2\n")
    report = audit("results/table1.tex", tmp_path, crate=crate)
    assert report.nodes["results/table1.tex"].status == "changed"
    assert "the hash ro-crate-metadata.json recorded" in report.nodes["results/table1.tex"].detail
    assert main(["audit", "results/raw/a.csv", "--crate", str(crate), "--root", str(tmp_path)]) == 1


def test_the_crate_uses_only_terms_of_the_offline_context(tmp_path):
    crate = build_crate(_run(tmp_path))
    local = crate["@context"][1]
    terms = set()
    for entity in crate["@graph"]:
        terms |= {k for k in entity if not k.startswith("@")} | _types(entity)
    assert terms - set(local) <= set(RO_CRATE_1_1_TERMS)


# Run by the validator's own interpreter (its venv, not flynn's): put a JSON-LD context of the
# given terms into its HTTP cache under the RO-Crate 1.1 context's URL, written by its own
# requester so that the cache key is the validator's; it then validates --offline.
_SEED_CACHE = """
import io, json, sys
from requests.adapters import HTTPAdapter
from urllib3 import HTTPResponse
from rocrate_validator.utils.http import HttpRequester

cache, url, terms = sys.argv[1], sys.argv[2], json.loads(sys.argv[3])
body = json.dumps({"@context": terms}).encode("utf-8")

class Context(HTTPAdapter):
    def send(self, request, **kwargs):
        raw = HTTPResponse(body=io.BytesIO(body), status=200, preload_content=False,
                           headers={"Content-Type": "application/ld+json"},
                           request_url=request.url)
        return self.build_response(request, raw)

HttpRequester.initialize_cache(cache_path=cache, offline=False)
requester = HttpRequester()
requester.session.mount("https://", Context())
response = requester.get(url, allow_redirects=True,
                         headers={"Accept": "application/ld+json, application/json, */*;q=0.1"})
assert response.status_code == 200, response.status_code
requester.session.close()
"""


def validator() -> Path | None:
    """The rocrate-validator executable: $FLYNN_ROC_VALIDATOR (which must exist), else .venv's,
    else None."""
    named = os.environ.get(VALIDATOR_VARIABLE)
    if named:
        if not Path(named).is_file():
            pytest.fail(f"{VALIDATOR_VARIABLE}={named}: no such file")
        return Path(named)
    local = REPO / ".venv/bin/rocrate-validator"
    return local if local.is_file() else None


def validate(results: Path, tmp_path: Path) -> dict:
    """rocrate-validator on the crate in ``results``, offline, at the Provenance Run Crate
    profile's REQUIRED level: its JSON report."""
    executable = validator()
    if executable is None:
        pytest.skip(f"rocrate-validator is not installed (CI sets {VALIDATOR_VARIABLE})")
    cache = tmp_path / "validator-cache" / "http"
    cache.parent.mkdir()
    seeded = subprocess.run(
        [str(executable.with_name("python")), "-c", _SEED_CACHE, str(cache), CONTEXT_URL,
         json.dumps(RO_CRATE_1_1_TERMS)],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert seeded.returncode == 0, seeded.stderr[-3000:]
    report = tmp_path / "validation.json"
    done = subprocess.run(
        [str(executable), "validate", "-p", "provenance-run-crate-0.5", "-l", "required",
         "--offline", "--cache-path", str(cache), "--skip-availability-check", "--no-paging",
         "-f", "json", "-o", str(report), str(results)],
        capture_output=True, text=True, timeout=900, stdin=subprocess.DEVNULL,
    )  # fmt: skip
    assert report.is_file(), done.stdout[-3000:] + done.stderr[-3000:]
    return json.loads(report.read_text())


def test_the_crate_is_a_provenance_run_crate(tmp_path):
    results = _run(tmp_path)
    write_crate(results)
    shutil.rmtree(results / "logs", ignore_errors=True)
    report = validate(results, tmp_path)
    assert report["issues"] == [] and report["skipped_checks"] == 0
    assert report["passed"] is True
    statistics = report["statistics"]
    assert "provenance-run-crate-0.5" in statistics["profiles"]
    assert statistics["total_failed_checks"] == 0 and statistics["total_checks"] > 50


def test_the_crate_names_the_licence_and_cites_the_paper(tmp_path):
    entities = {e["@id"]: e for e in build_crate(_run(tmp_path))["@graph"]}
    root = entities["./"]
    assert entities[root["license"]["@id"]]["identifier"] == "MIT"
    paper = entities[root["citation"]["@id"]]  # one work: compacted to a single reference
    assert paper["@type"] == "ScholarlyArticle"
    assert paper["name"].startswith("FLYNN: Robust Neural Network for Robot Navigation")
    assert [entities[a["@id"]]["name"] for a in paper["author"]] == ["Benquan Wang", "Jingdao Chen"]
    assert "CITATION.cff" in root["creditText"] and "version 0.1.0" in root["creditText"]


def test_a_citation_file_without_a_title_is_one_line(tmp_path):
    from flynn.provenance.crate import citation_entities

    (tmp_path / "CITATION.cff").write_text("cff-version: 1.2.0\n")
    with pytest.raises(FlynnError, match=r"CITATION.cff: not a CITATION.cff with a title"):
        citation_entities(tmp_path / "CITATION.cff")
    assert citation_entities(tmp_path / "absent.cff") == ([], "")


def test_a_named_runs_crate_holds_the_default_runs_files_it_read(tmp_path, monkeypatch):
    # Snakemake's paths are relative to where it runs: the crate is built from there.
    monkeypatch.chdir(tmp_path)
    _run(tmp_path)
    _job(
        tmp_path,
        "make_controls",
        ["results/models/flynn/checkpoint.pt"],
        {"results/runs/nodrop/controls.csv": "c\n"},
    )
    named = Path("results/runs/nodrop")
    write_crate(named)
    entities = _entities(named)
    # The default run's checkpoint and its raw file, relative to the named run's folder.
    assert "../../models/flynn/checkpoint.pt" in entities
    assert "../../raw/a.csv" in entities
    assert "controls.csv" in entities
    action = next(
        e
        for e in entities.values()
        if "CreateAction" in _types(e) and "controls" in e.get("name", "")
    )
    assert {"@id": "../../models/flynn/checkpoint.pt"} in action["object"]
    # The default run's crate leaves the named run out.
    write_crate(Path("results"))
    assert not any("nodrop" in key for key in _entities(Path("results")))


def test_the_crate_holds_the_files_of_its_manifests_dag_only(tmp_path, monkeypatch):
    results = _run(tmp_path)
    # A file of another configuration left in the folder, and the run's manifest of its DAG.
    _job(tmp_path, "train", ["results/raw/a.csv"], {"results/models/extra/checkpoint.pt": "e"})
    monkeypatch.chdir(tmp_path)
    manifest = provenance.build_manifest(
        "results", roots=["results/table1.tex", "results/figures/perf.png"]
    )
    (results / "provenance").mkdir()
    (results / "provenance/manifest.json").write_text(json.dumps(manifest))
    write_crate(results)
    entities = _entities(results)
    assert "models/flynn/checkpoint.pt" in entities
    assert "models/extra/checkpoint.pt" not in entities
    # log.json is no input of the targets: the DAG's files are what the targets were made from.
    assert "models/flynn/log.json" not in entities
