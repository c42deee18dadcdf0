"""A run as a Workflow Run RO-Crate: ``results/ro-crate-metadata.json``, made from the sidecars.

The crate follows the Provenance Run Crate profile 0.5 (RO-Crate 1.1, Workflow Run Crate 0.5,
Process Run Crate 0.5, Workflow RO-Crate 1.0): workflow/Snakefile is the main
``ComputationalWorkflow``; each rule is a ``SoftwareApplication`` (its tool) with a
``HowToStep``; each job is a ``CreateAction`` whose ``object`` is its input files and its
parameters (``PropertyValue`` entities, one ``FormalParameter`` per rule and key) and whose
``result`` is its outputs; a ``ControlAction`` per job ties it to its step, and the engine's
``OrganizeAction`` ties them to the run's ``CreateAction``, whose ``result`` is the run's
figures and tables. Every file carries the sha256 its sidecar recorded.

Nothing but the sidecars (``<file>.prov.json``, flynn.provenance) goes in, so the crate says
what they say: the same sidecars give the same bytes. Older sidecars lack ``started_utc`` and
``output_size``; their start then comes from the job's log (which ends with the job's
duration) and their size from the file on disk.

The JSON-LD is written directly rather than through the ``rocrate`` package: its entity ids
and property order are not stable between its releases, and the run would gain a dependency
for what is one JSON document.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from urllib.parse import quote, unquote

from flynn import layout
from flynn.errors import FlynnError
from flynn.io import read_json, write_json
from flynn.provenance import SIDECAR_SUFFIX, build_manifest, code_root, sidecar_path

CRATE_NAME = "ro-crate-metadata.json"
RO_CRATE = "https://w3id.org/ro/crate/1.1"
CONTEXT = f"{RO_CRATE}/context"
# RO-Crate 1.1's context predates schema.org's sha256 (RO-Crate 1.2 maps it the same way).
LOCAL_TERMS = {"sha256": "http://schema.org/sha256"}
# The profiles this crate conforms to (each extends the ones above it).
PROFILES = {
    "https://w3id.org/ro/wfrun/process/0.5": ("Process Run Crate", "0.5"),
    "https://w3id.org/ro/wfrun/workflow/0.5": ("Workflow Run Crate", "0.5"),
    "https://w3id.org/ro/wfrun/provenance/0.5": ("Provenance Run Crate", "0.5"),
    "https://w3id.org/workflowhub/workflow-ro-crate/1.0": ("Workflow RO-Crate", "1.0"),
}
SNAKEMAKE_LANGUAGE = "https://w3id.org/workflowhub/workflow-ro-crate#snakemake"
SNAKEMAKE_ENGINE = "https://snakemake.github.io/"
LICENSE = "https://spdx.org/licenses/MIT"
CITATION_FILE = "CITATION.cff"
MANIFEST = layout.MANIFEST
COMPLETED = "http://schema.org/CompletedActionStatus"
# Media types by file ending, longest first; fixed here, not read from the system's table,
# so the crate is the same on every machine.
ENCODING_FORMATS = (
    (".trajectories.parquet", "application/vnd.apache.parquet"),
    (".states.npy", "application/x-npy"),
    (".csv.gz", "application/gzip"),
    (".parquet", "application/vnd.apache.parquet"),
    (".npy", "application/x-npy"),
    (".npz", "application/zip"),
    (".pt", "application/zip"),  # torch.save writes a zip archive
    (".csv", "text/csv"),
    (".tsv", "text/tab-separated-values"),
    (".json", "application/json"),
    (".tex", "application/x-tex"),
    (".pdf", "application/pdf"),
    (".png", "image/png"),
    (".gif", "image/gif"),
    (".mp4", "video/mp4"),
    (".txt", "text/plain"),
    (".log", "text/plain"),
    (".db", "application/vnd.sqlite3"),
)
# Keys every sidecar has had since version 1, with the JSON type each must be.
REQUIRED_KEYS = {"rule": str, "output": str, "output_sha256": str, "inputs": dict}
# What a job's code and environment is (flynn.provenance.code_identity).
CODE_KEYS = ("git", "src_flynn_sha256", "environment_lock_sha256", "packages", "python", "platform")


@dataclass
class Job:
    """One rule execution, gathered from the sidecars of its outputs."""

    rule: str
    wildcards: dict[str, Any]
    record: dict[str, Any]  # the record the outputs share (the newest, should they differ)
    outputs: dict[str, dict[str, Any]] = field(default_factory=dict)  # crate id -> sidecar

    @property
    def key(self) -> tuple[str, str]:
        return self.rule, json.dumps(self.wildcards, sort_keys=True)

    @property
    def id(self) -> str:
        where = "".join(
            f"/{quote(str(k), safe='')}={quote(str(v), safe='')}"
            for k, v in sorted(self.wildcards.items())
        )
        return f"#job/{self.rule}{where}"


def _ref(entity_id: str) -> dict[str, str]:
    return {"@id": entity_id}


def _refs(ids: Iterable[str]) -> list[dict[str, str]]:
    return [_ref(i) for i in sorted(set(ids))]


def encoding_format(path: str) -> str | None:
    """The media type of ``path`` by its ending (None when unknown)."""
    name = path.lower()
    return next((kind for end, kind in ENCODING_FORMATS if name.endswith(end)), None)


def _check_record(sidecar: Path, record: Any) -> dict[str, Any]:
    if not isinstance(record, dict):
        raise FlynnError(f"{sidecar}: expected a JSON object (a flynn provenance sidecar)")
    for key, kind in REQUIRED_KEYS.items():
        if not isinstance(record.get(key), kind):
            raise FlynnError(
                f"{sidecar}: expected key {key!r} ({kind.__name__}) of a flynn provenance sidecar"
            )
    return record


def read_sidecars(results: str | Path) -> dict[str, dict[str, Any]]:
    """Every sidecar under ``results`` (but the crate's own), and those of the files outside
    it the run read (a named run's from the default run), keyed by the file's path relative to
    ``results`` ("../../connectome/..." for those); one-line FlynnError naming a sidecar that
    is unreadable or not a sidecar, or missing while the run's manifest lists its file."""
    results = Path(results)
    if not results.is_dir():
        raise FlynnError(f"{results}: no such results folder")
    files = build_manifest(results, exclude=[results / CRATE_NAME])["files"]
    records = {}
    for data, record in files.items():
        relative = Path(os.path.relpath(data, results)).as_posix()
        records[relative] = _check_record(sidecar_path(data), record)
    if not records:
        raise FlynnError(f"{results}: no provenance sidecars (*{SIDECAR_SUFFIX}) under it")
    manifest = results / MANIFEST
    if manifest.is_file():
        # The manifest lists what the run made; a file it names without a sidecar now is
        # a lineage the crate would silently lose.
        listed = read_json(manifest).get("files") or {}
        prefix = _prefix(records)
        wanted = set()
        for name in sorted(listed):
            relative = _inside(name, results, prefix)
            if relative not in records:
                raise FlynnError(
                    f"{sidecar_path(results / relative)}: missing (expected the provenance "
                    f"sidecar of {name}, which {manifest} lists)"
                )
            wanted.add(relative)
        # The run is the manifest's DAG (and the manifest itself): files of another
        # configuration that lie in the same folder are no part of it.
        wanted.add(MANIFEST)
        records = {relative: record for relative, record in records.items() if relative in wanted}
    return records


def _inside(path: str, results: Path, prefix: str) -> str:
    """A path as the manifest names it -> its path relative to ``results``."""
    if os.path.isabs(path) and Path(path).is_relative_to(results.resolve()):
        return Path(path).relative_to(results.resolve()).as_posix()
    if prefix and path.startswith(prefix):
        return path[len(prefix) :]
    return Path(os.path.relpath(path, prefix.rstrip("/"))).as_posix() if prefix else path


def _prefix(records: Mapping[str, Mapping[str, Any]]) -> str:
    """What the rules' paths put before a path inside the results folder ("results/"): the
    sidecars record paths relative to where Snakemake ran."""
    for relative, record in sorted(records.items()):
        output = record["output"]
        if output.endswith(relative):
            return output[: -len(relative)]
    return ""


def _crate_id(path: str, prefix: str) -> str:
    """A path as a rule saw it -> its @id: relative to the crate's folder."""
    if prefix and path.startswith(prefix):
        path = path[len(prefix) :]
    elif os.path.isabs(path):
        return Path(path).as_uri()
    elif prefix:
        # Outside the run's folder (a named run's input from the default run): relative to it.
        path = Path(os.path.relpath(path, prefix.rstrip("/"))).as_posix()
    return quote(path, safe="/")


def _leaves(value: Any, prefix: str = "") -> dict[str, Any]:
    """A nested mapping as dotted keys -> values (an empty mapping is a value of its own)."""
    if isinstance(value, Mapping) and value:
        flat: dict[str, Any] = {}
        for key, item in value.items():
            flat.update(_leaves(item, f"{prefix}{key}."))
        return flat
    return {prefix[:-1]: value}


def job_parameters(record: Mapping[str, Any]) -> dict[str, Any]:
    """A job's parameters as the crate names them: its params (the job's config among them)
    by dotted key, its wildcards as ``wildcards.<name>``, its seeds as ``seeds.<name>``."""
    params = _leaves(dict(record.get("params") or {})) if record.get("params") else {}
    return {
        **params,
        **{f"wildcards.{k}": v for k, v in (record.get("wildcards") or {}).items()},
        **{f"seeds.{k}": v for k, v in (record.get("seeds") or {}).items()},
    }


def _value_type(value: Any) -> str:
    if isinstance(value, bool):
        return "Boolean"
    if isinstance(value, int):
        return "Integer"
    if isinstance(value, float):
        return "Float"
    return "Text"


def _property_value(value: Any) -> Any:
    # JSON-LD drops null and reads a list as several values: both are kept as JSON text.
    if isinstance(value, (bool, int, float, str)):
        return value
    return json.dumps(value, sort_keys=True)


def _value_id(rule: str, key: str, value: Any) -> str:
    text = json.dumps(value, sort_keys=True)
    short = quote(text, safe="") if len(text) <= 24 else ""
    digest = hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]
    return f"#rule/{rule}/value/{quote(key, safe='')}=" + (short or f"sha256-{digest}")


def _jobs(records: Mapping[str, Mapping[str, Any]]) -> list[Job]:
    jobs: dict[tuple[str, str], Job] = {}
    for relative, record in sorted(records.items()):
        wildcards = dict(record.get("wildcards") or {})
        shared = {k: v for k, v in record.items() if k not in ("output", "output_sha256")}
        job = Job(record["rule"], wildcards, shared)
        job = jobs.setdefault(job.key, job)
        if str(record.get("created_utc", "")) > str(job.record.get("created_utc", "")):
            job.record = shared
        job.outputs[quote(relative, safe="/")] = record
    return sorted(jobs.values(), key=lambda j: j.id)


def _code_id(record: Mapping[str, Any]) -> str:
    identity = {k: record.get(k) for k in CODE_KEYS}
    text = json.dumps(identity, sort_keys=True)
    return f"#code/{hashlib.sha256(text.encode('utf-8')).hexdigest()[:16]}"


def _code_entities(record: Mapping[str, Any]) -> list[dict[str, Any]]:
    """The code and environment of a job: flynn at its commit, the hashes of its source tree
    and environment.lock, and the package versions it ran with."""
    code = _code_id(record)
    git = record.get("git") or {}
    commit = git.get("commit") or "unknown"
    version = commit + ("-dirty" if git.get("dirty") else "")
    facts = {
        "git_commit": git.get("commit"),
        "git_dirty": git.get("dirty"),
        "src_flynn_sha256": record.get("src_flynn_sha256"),
        "environment_lock_sha256": record.get("environment_lock_sha256"),
        "python": record.get("python"),
        "platform": record.get("platform"),
    }
    packages = {k: v for k, v in (record.get("packages") or {}).items() if v}
    entities = [
        {
            "@id": code,
            "@type": "SoftwareApplication",
            "name": "flynn",
            "version": version,
            "description": f"flynn at git commit {version}, environment.lock sha256 "
            f"{record.get('environment_lock_sha256')}, Python {record.get('python')}",
            "identifier": _refs(f"{code}/{name}" for name, v in facts.items() if v is not None),
            "softwareRequirements": _refs(_package_id(k, v) for k, v in packages.items()),
        }
    ]
    entities += [
        {"@id": f"{code}/{name}", "@type": "PropertyValue", "name": name, "value": value}
        for name, value in facts.items()
        if value is not None
    ]
    entities += [
        {"@id": _package_id(k, v), "@type": "SoftwareApplication", "name": k, "version": v}
        for k, v in packages.items()
    ]
    return entities


def _package_id(name: str, version: str) -> str:
    return f"https://pypi.org/project/{quote(name)}/{quote(str(version))}/"


class _Graph:
    """Entities by @id; an id added twice merges (its lists united), so that shared entities
    (a file several jobs read, a value several jobs share) are written once."""

    def __init__(self) -> None:
        self.entities: dict[str, dict[str, Any]] = {}

    def add(self, entity: Mapping[str, Any]) -> None:
        current = self.entities.setdefault(entity["@id"], {})
        for key, value in entity.items():
            if isinstance(value, list) and isinstance(current.get(key), list):
                merged = {json.dumps(v, sort_keys=True): v for v in current[key] + value}
                current[key] = [merged[k] for k in sorted(merged)]
            else:
                current.setdefault(key, value)

    def sorted(self) -> list[dict[str, Any]]:
        first = [CRATE_NAME, "./"]
        rest = sorted(k for k in self.entities if k not in first)
        # RO-Crate prefers a single value to a list of one (its compacted JSON-LD form).
        return [
            {k: v[0] if isinstance(v, list) and len(v) == 1 else v for k, v in entity.items()}
            for entity in (self.entities[k] for k in [*first, *rest] if k in self.entities)
        ]


def default_workflow_id(results: str | Path) -> str:
    """The Snakefile's @id: this checkout's workflow/Snakefile relative to ``results``
    ("../workflow/Snakefile" where Snakemake runs in the checkout, as by default), so that
    the crate's main workflow is a file a reader can open."""
    snakefile = code_root().resolve() / "workflow" / "Snakefile"
    return quote(Path(os.path.relpath(snakefile, Path(results).resolve())).as_posix(), safe="/")


def build_crate(results: str | Path, workflow: str | None = None) -> dict[str, Any]:
    """The crate of the run in ``results``, as a dict, from its sidecars alone.

    ``workflow`` is the Snakefile's @id (default: this checkout's workflow/Snakefile, relative
    to ``results``). One-line FlynnError naming a sidecar without the fields the crate reads
    (``started_utc``, ``output_size``: every sidecar flynn has written since its first
    release)."""
    results = Path(results)
    records = read_sidecars(results)
    for relative, record in sorted(records.items()):
        missing = [key for key in ("started_utc", "output_size") if record.get(key) is None]
        if missing:
            raise FlynnError(
                f"{results / relative}{SIDECAR_SUFFIX}: no {' or '.join(missing)} (a sidecar "
                "of an unreleased flynn): rerun the job that made it"
            )
    jobs = _jobs(records)
    workflow = default_workflow_id(results) if workflow is None else workflow
    graph = _Graph()
    produced = _add_outputs(graph, jobs)
    canonical = {file_id: digest for file_id, (digest, _) in produced.items()}
    job_inputs = _add_inputs(graph, jobs, _prefix(records), canonical, produced)
    rules = sorted({job.rule for job in jobs}, key=lambda r: _rule_order(r, jobs))
    for position, rule in enumerate(rules, start=1):
        _add_rule(graph, rule, position, [j for j in jobs if j.rule == rule], job_inputs)
    run_name, ended = _add_run(graph, jobs, job_inputs, produced, canonical, workflow)
    _add_workflow(graph, jobs, workflow, rules)
    _add_dataset(graph, run_name, ended, workflow)
    return {"@context": [CONTEXT, LOCAL_TERMS], "@graph": graph.sorted()}


def _add_outputs(graph: _Graph, jobs: list[Job]) -> dict[str, tuple[str, Job]]:
    """Each output with its own record: file id -> (its sha256, the job that made it)."""
    produced: dict[str, tuple[str, Job]] = {}
    for job in jobs:
        for file_id, record in job.outputs.items():
            produced[file_id] = (record["output_sha256"], job)
            graph.add(_file(file_id, record["output_sha256"], record["output_size"]))
    return produced


def _add_inputs(
    graph: _Graph,
    jobs: list[Job],
    prefix: str,
    canonical: dict[str, str],
    produced: Mapping[str, tuple[str, Job]],
) -> dict[str, list[str]]:
    """Each job's inputs with the hash its job recorded: job id -> the input entities. An input
    whose file was made anew since gets an entity of its own for the content that was read."""
    job_inputs: dict[str, list[str]] = {}
    for job in jobs:
        ids = []
        for path, digest in sorted(job.record["inputs"].items()):
            file_id = _crate_id(path, prefix)
            if canonical.setdefault(file_id, digest) == digest:
                if file_id not in produced:
                    graph.add(_file(file_id, digest, None))  # a run input: no job made it
                ids.append(file_id)
                continue
            earlier = f"#earlier/{file_id}/{digest[:16]}"
            graph.add(
                {
                    "@id": earlier,
                    "@type": "CreativeWork",
                    "name": unquote(file_id),
                    "sha256": digest,
                    "description": "content of this file when a job read it; "
                    "the file has since been made anew",
                }
            )
            ids.append(earlier)
        job_inputs[job.id] = ids
    return job_inputs


def _add_rule(
    graph: _Graph, rule: str, position: int, mine: list[Job], job_inputs: Mapping[str, list[str]]
) -> None:
    """One rule as a tool (its formal inputs, outputs and parameters), a step of the workflow,
    and each of its jobs."""
    tool = f"#rule/{rule}"
    inputs = [i for j in mine for i in job_inputs[j.id]]
    outputs = [o for j in mine for o in j.outputs]
    formal = []
    for kind, files in (("input", inputs), ("output", outputs)):
        if files:
            formal.append(f"{tool}/{kind}")
            graph.add(
                {
                    "@id": f"{tool}/{kind}",
                    "@type": "FormalParameter",
                    "additionalType": "File",
                    "multipleValues": True,
                    "name": f"{rule} {kind} files",
                    "workExample": _refs(files),
                }
            )
            for file_id in files:
                graph.add({"@id": file_id, "exampleOfWork": [_ref(f"{tool}/{kind}")]})
    param_ids = _add_parameters(graph, rule, mine)
    codes = sorted({_code_id(j.record) for j in mine})
    graph.add(
        {
            "@id": tool,
            "@type": "SoftwareApplication",
            "name": rule,
            "description": f"Snakemake rule {rule} of the flynn workflow",
            "input": _refs([*(i for i in formal if i.endswith("/input")), *param_ids]),
            "output": _refs(i for i in formal if i.endswith("/output")),
            "softwareRequirements": _refs(codes),
        }
    )
    graph.add(
        {
            "@id": f"#step/{rule}",
            "@type": "HowToStep",
            "name": rule,
            "position": position,
            "workExample": _ref(tool),
        }
    )
    for job in mine:
        for entity in _code_entities(job.record):
            graph.add(entity)
        _add_job(graph, job, job_inputs[job.id], str(job.record["started_utc"]))


def _add_parameters(graph: _Graph, rule: str, mine: list[Job]) -> list[str]:
    """The rule's parameters (formal) and each value its jobs were given; their ids."""
    tool = f"#rule/{rule}"
    parameters: dict[str, dict[str, Any]] = {}
    for job in mine:
        for key, value in job_parameters(job.record).items():
            parameters.setdefault(key, {})[_value_id(rule, key, value)] = value
    param_ids = []
    for key, values in sorted(parameters.items()):
        param = f"{tool}/param/{quote(key, safe='')}"
        param_ids.append(param)
        kinds = {_value_type(v) for v in values.values()}
        graph.add(
            {
                "@id": param,
                "@type": "FormalParameter",
                "name": key,
                "additionalType": kinds.pop() if len(kinds) == 1 else "Text",
                "valueRequired": True,
                "workExample": _refs(values),
            }
        )
        for value_id, value in values.items():
            graph.add(
                {
                    "@id": value_id,
                    "@type": "PropertyValue",
                    "name": key,
                    "value": _property_value(value),
                    "exampleOfWork": _ref(param),
                }
            )
    return param_ids


def _add_run(
    graph: _Graph,
    jobs: list[Job],
    job_inputs: Mapping[str, list[str]],
    produced: Mapping[str, tuple[str, Job]],
    canonical: Mapping[str, str],
    workflow: str,
) -> tuple[str, str]:
    """The run: what the engine did (OrganizeAction), the workflow's execution (CreateAction)
    and the run's results: the figures and tables collect_provenance gathers (rule all's
    targets), else the files no job read. Returns the run's name and when it ended."""
    starts = [e["startTime"] for e in graph.entities.values() if "startTime" in e]
    ends = [str(j.record.get("created_utc")) for j in jobs if j.record.get("created_utc")]
    ended = max(ends) if ends else "1970-01-01T00:00:00+00:00"
    gathered = [i for j in jobs if MANIFEST in j.outputs for i in job_inputs[j.id]]
    read = {i for j in jobs for i in job_inputs[j.id]}
    published = set(gathered) if gathered else set(produced) - read
    run_inputs = sorted(k for k in canonical if k not in produced)
    presets = sorted({str(j.record.get("preset")) for j in jobs if j.record.get("preset")})
    snakemake = sorted({str((j.record.get("packages") or {}).get("snakemake")) for j in jobs})
    run_name = f"flynn run{' (preset ' + ', '.join(presets) + ')' if presets else ''}"
    run = {
        "@id": "#run",
        "@type": "CreateAction",
        "name": run_name,
        "instrument": _ref(workflow),
        "result": _refs(published),
        "object": _refs(run_inputs),
        "endTime": ended,
        "actionStatus": COMPLETED,
    }
    if not run_inputs:
        del run["object"]
    if starts:
        run["startTime"] = min(starts)
    graph.add(run)
    engine = {
        "@id": "#engine-run",
        "@type": "OrganizeAction",
        "name": "Snakemake runs flynn",
        "instrument": _ref(SNAKEMAKE_ENGINE),
        "result": _ref("#run"),
        "object": _refs(f"#control/{j.id[1:]}" for j in jobs),
        "endTime": ended,
    }
    if starts:
        engine["startTime"] = min(starts)
    graph.add(engine)
    graph.add(
        {
            "@id": SNAKEMAKE_ENGINE,
            "@type": "SoftwareApplication",
            "name": "Snakemake",
            "url": SNAKEMAKE_ENGINE,
            "version": ", ".join(snakemake),
        }
    )
    return run_name, ended


def _add_workflow(graph: _Graph, jobs: list[Job], workflow: str, rules: list[str]) -> None:
    """The workflow (the Snakefile, its rules as parts and steps) and its language."""
    graph.add(
        {
            "@id": SNAKEMAKE_LANGUAGE,
            "@type": "ComputerLanguage",
            "name": "Snakemake",
            "identifier": _ref("https://doi.org/10.1093/bioinformatics/bts480"),
            "url": _ref("https://snakemake.readthedocs.io/"),
        }
    )
    commits = sorted({_code_id(j.record) for j in jobs})
    versions = sorted({str(graph.entities[c]["version"]) for c in commits})
    graph.add(
        {
            "@id": workflow,
            "@type": ["File", "SoftwareSourceCode", "ComputationalWorkflow", "HowTo"],
            "name": "flynn",
            "description": "The FLYNN paper as one Snakemake DAG (workflow/Snakefile)",
            "programmingLanguage": _ref(SNAKEMAKE_LANGUAGE),
            "version": ", ".join(versions),
            "hasPart": _refs(f"#rule/{r}" for r in rules),
            "step": _refs(f"#step/{r}" for r in rules),
            "softwareRequirements": _refs(commits),
            "encodingFormat": "text/x-snakemake",
        }
    )


def _add_dataset(graph: _Graph, run_name: str, ended: str, workflow: str) -> None:
    """The crate's root: the run's files with their licence, citation and profiles."""
    graph.add({"@id": LICENSE, "@type": "CreativeWork", "name": "MIT License", "identifier": "MIT"})
    papers, credit = citation_entities(code_root() / CITATION_FILE)
    for entity in papers:
        graph.add(entity)
    for profile, (name, version) in PROFILES.items():
        graph.add({"@id": profile, "@type": "CreativeWork", "name": name, "version": version})
    graph.add(
        {
            "@id": CRATE_NAME,
            "@type": "CreativeWork",
            "about": _ref("./"),
            "conformsTo": _ref(RO_CRATE),
        }
    )
    files = [k for k, e in graph.entities.items() if e.get("@type") == "File"]
    graph.add(
        {
            "@id": "./",
            "@type": "Dataset",
            "name": run_name,
            "description": "Outputs of a flynn run (the FLYNN fly-connectome navigation paper "
            "reproduced), each with the job that made it, from the run's provenance sidecars.",
            "datePublished": ended,
            "license": _ref(LICENSE),
            **({"creditText": credit} if credit else {}),
            **(
                {"citation": _refs(e["@id"] for e in papers if e["@type"] == "ScholarlyArticle")}
                if papers
                else {}
            ),
            "conformsTo": _refs(PROFILES),
            "mainEntity": _ref(workflow),
            "mentions": [_ref("#run")],
            "hasPart": _refs([workflow, *files]),
        }
    )


def citation_entities(citation_file: Path) -> tuple[list[dict[str, Any]], str]:
    """The works the run's software cites (the paper it reproduces, ``ScholarlyArticle`` with
    its ``Person`` authors) and how to credit the software, from its CITATION.cff; nothing
    where the file is absent (flynn installed without its checkout)."""
    if not citation_file.is_file():
        return [], ""
    import yaml

    try:
        citation = yaml.safe_load(citation_file.read_text(encoding="utf-8"))
        software = citation["title"]
        references = citation.get("references") or []
    except (yaml.YAMLError, TypeError, KeyError) as error:
        raise FlynnError(
            f"{citation_file}: not a CITATION.cff with a title ({type(error).__name__})"
        ) from None
    credit = (
        f"{software}, version {citation.get('version', '?')} "
        f"({', '.join(a.get('name') or a.get('family-names', '?') for a in citation['authors'])}"
        f"); cite it and the paper it reproduces as its {CITATION_FILE} says"
    )
    entities: list[dict[str, Any]] = []
    for number, reference in enumerate(references, start=1):
        people = []
        for author in reference.get("authors") or []:
            name = author.get("name") or f"{author['given-names']} {author['family-names']}"
            person = {"@id": f"#person/{quote(name.lower().replace(' ', '-'))}",
                      "@type": "Person", "name": name}  # fmt: skip
            if author.get("affiliation"):
                person["affiliation"] = author["affiliation"]
            entities.append(person)
            people.append(person["@id"])
        work: dict[str, Any] = {
            "@id": f"#reference/{number}",
            "@type": "ScholarlyArticle",
            "name": reference["title"],
            "author": [_ref(person) for person in people],  # in the citation's order
        }
        if reference.get("repository-code"):
            work["url"] = reference["repository-code"]
        if reference.get("notes"):
            work["description"] = " ".join(str(reference["notes"]).split())
        entities.append(work)
    return entities, credit


def _rule_order(rule: str, jobs: list[Job]) -> tuple[str, str]:
    """Steps by when their rule's first job ended (then by name): the run's order."""
    ends = [str(j.record.get("created_utc") or "") for j in jobs if j.rule == rule]
    return min(ends), rule


def _file(file_id: str, digest: str, size: int | None) -> dict[str, Any]:
    entity: dict[str, Any] = {"@id": file_id, "@type": "File", "name": unquote(file_id)}
    entity["sha256"] = digest
    if size is not None:
        entity["contentSize"] = str(size)
    kind = encoding_format(file_id)
    if kind:
        entity["encodingFormat"] = kind
    return entity


def _add_job(graph: _Graph, job: Job, inputs: list[str], started: str | None) -> None:
    rule = job.rule
    where = " ".join(f"{k}={v}" for k, v in sorted(job.wildcards.items()))
    action: dict[str, Any] = {
        "@id": job.id,
        "@type": "CreateAction",
        "name": f"rule {rule}" + (f" {where}" if where else ""),
        "description": f"The job of Snakemake rule {rule}"
        + (f" with wildcards {where}" if where else "")
        + ": its inputs and parameters (object) and its outputs (result)"
        + (
            "; it read inputs whose bytes were not those their sidecars recorded: "
            + ", ".join(job.record["inputs_changed_since_sidecar"])
            if job.record.get("inputs_changed_since_sidecar")
            else ""
        ),
        "instrument": _ref(f"#rule/{rule}"),
        "object": _refs(
            [*inputs, *(_value_id(rule, k, v) for k, v in job_parameters(job.record).items())]
        ),
        "result": _refs(job.outputs),
        "actionStatus": COMPLETED,
    }
    if job.record.get("created_utc"):
        action["endTime"] = str(job.record["created_utc"])
    if started:
        action["startTime"] = started
    graph.add(action)
    graph.add(
        {
            "@id": f"#control/{job.id[1:]}",
            "@type": "ControlAction",
            "name": f"orchestrate {action['name']}",
            "instrument": _ref(f"#step/{rule}"),
            "object": _ref(job.id),
        }
    )


def write_crate(results: str | Path, target: str | Path | None = None) -> Path:
    """Write the crate of ``results`` to ``target`` (default ``results/ro-crate-metadata.json``),
    atomically, as key-sorted JSON: the same sidecars give the same bytes."""
    results = Path(results)
    target = Path(target) if target is not None else results / CRATE_NAME
    write_json(target, build_crate(results))
    return target


def read_crate(path: str | Path) -> dict[str, dict[str, Any]]:
    """The entities of the crate at ``path`` by @id; one-line FlynnError when it is not one."""
    path = Path(path)
    data = read_json(path)
    graph = data.get("@graph") if isinstance(data, dict) else None
    if not isinstance(graph, list) or not all(isinstance(e, dict) and "@id" in e for e in graph):
        raise FlynnError(f"{path}: expected an RO-Crate: a JSON object with an @graph of entities")
    entities = {str(e["@id"]): e for e in graph}
    if CRATE_NAME not in entities or "./" not in entities:
        raise FlynnError(f"{path}: expected the entities {CRATE_NAME!r} and './' of an RO-Crate")
    return entities


def _ids(value: Any) -> list[str]:
    if value is None:
        return []
    items = value if isinstance(value, list) else [value]
    return [str(v["@id"]) for v in items if isinstance(v, dict) and "@id" in v]


def _types(entity: Mapping[str, Any]) -> set[str]:
    kind = entity.get("@type", [])
    return {kind} if isinstance(kind, str) else set(kind)


def _path(entity_id: str, folder: str) -> str:
    return Path(os.path.normpath(os.path.join(folder, unquote(entity_id)))).as_posix()


def lineage_records(crate: str | Path, root: str | Path = ".") -> dict[str, dict[str, Any]]:
    """What the crate says made each file, in the shape of a sidecar (rule, wildcards, params,
    git, created_utc, inputs with their recorded sha256, output_sha256), keyed by the file's
    path relative to ``root`` (where Snakemake ran): what flynn.provenance.audit walks."""
    crate = Path(crate)
    entities = read_crate(crate)
    folder = os.path.relpath(crate.parent, root)
    records: dict[str, dict[str, Any]] = {}
    for action in entities.values():
        if "CreateAction" not in _types(action) or action["@id"] == "#run":
            continue
        tool = entities.get(next(iter(_ids(action.get("instrument"))), ""), {})
        codes = [entities.get(c, {}) for c in _ids(tool.get("softwareRequirements"))]
        git = {}
        if len(codes) == 1:  # one code identity for the rule: the job's
            facts = {
                entities.get(i, {}).get("name"): entities.get(i, {}).get("value")
                for i in _ids(codes[0].get("identifier"))
            }
            git = {"commit": facts.get("git_commit"), "dirty": facts.get("git_dirty")}
        params, wildcards, inputs = {}, {}, {}
        for item in _ids(action.get("object")):
            entity = entities.get(item, {})
            if "PropertyValue" in _types(entity):
                name = str(entity.get("name"))
                if name.startswith("wildcards."):
                    wildcards[name.removeprefix("wildcards.")] = entity.get("value")
                else:
                    params[name] = entity.get("value")
            else:
                earlier = item.startswith("#earlier/")
                target = item.removeprefix("#earlier/").rsplit("/", 1)[0] if earlier else item
                inputs[_path(target, folder)] = entity.get("sha256")
        for output in _ids(action.get("result")):
            records[_path(output, folder)] = {
                "rule": tool.get("name"),
                "wildcards": wildcards,
                "params": params,
                "git": git,
                "created_utc": action.get("endTime"),
                "started_utc": action.get("startTime"),
                "inputs": inputs,
                "output": _path(output, folder),
                "output_sha256": entities.get(output, {}).get("sha256"),
            }
    return records


def run_results(crate: str | Path, root: str | Path = ".") -> list[str]:
    """The run's results as the crate names them (the workflow run's ``result``), as paths
    relative to ``root``."""
    crate = Path(crate)
    entities = read_crate(crate)
    folder = os.path.relpath(crate.parent, root)
    return sorted(_path(i, folder) for i in _ids(entities.get("#run", {}).get("result")))
