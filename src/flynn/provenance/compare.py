"""Two runs side by side: which outputs differ, in DAG order, and why the first ones do.

A run is a results folder (its sidecars are read) or a manifest (``results/provenance/
manifest.json``, or a published reference written by :func:`reference_manifest`). Files are
matched by their path inside the results folder, so runs in different folders compare.

A results folder's files are hashed as they are now, not as their sidecars recorded them: a
file whose bytes are no longer those its sidecar recorded (changed by hand, say) is reported as
"changed since its sidecar", and its bytes are what is compared. A manifest only has what was
recorded.

A differing file whose recorded inputs all agree is where a difference starts (a root); the
record then says what else differs: the code (tree hash, lock file, package versions), the
job's configuration, or only the numerical environment (flynn.numerics: which field), and if
nothing recorded differs, the job is not deterministic. A differing file downstream of one
follows from it.
"""

from __future__ import annotations

import datetime as dt
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from flynn import layout
from flynn.errors import FlynnError
from flynn.io import read_json, sha256_file, write_json
from flynn.numerics import differences
from flynn.provenance import SIDECAR_SUFFIX, build_manifest

REFERENCE_VERSION = 1
# Records about the run rather than results of it: the manifest and the RO-Crate gather every
# sidecar with its run's own times, and each file they list is compared by itself.
NOT_COMPARED = (layout.MANIFEST, "ro-crate-metadata.json")
# What a record says about the code that ran, compared field by field.
# The commit is stamped into figures and Table 1's caption, so it alone can change their bytes.
CODE_FIELDS = ("src_flynn_sha256", "environment_lock_sha256", "packages", "python", "git")


@dataclass
class Run:
    """One side of a comparison: records keyed by path inside the results folder."""

    label: str
    records: dict[str, dict[str, Any]]
    numerics: dict[str, dict[str, Any]] = field(default_factory=dict)  # sha256 -> fingerprint
    # A results folder's files are hashed as they are; a manifest's are as recorded.
    folder: Path | None = None
    _hashes: dict[str, str | None] = field(default_factory=dict, repr=False)

    def current_sha256(self, path: str) -> str | None:
        """The sha256 of ``path``'s bytes now (None: no such file), or, for a manifest, the
        one recorded."""
        if self.folder is None:
            return self.records[path].get("output_sha256")
        if path not in self._hashes:
            file = self.folder / path
            self._hashes[path] = sha256_file(file) if file.is_file() else None
        return self._hashes[path]

    def fingerprint(self, record: Mapping[str, Any]) -> dict[str, Any] | None:
        """The numerical environment a record points at (inline, or by hash in a reference)."""
        if record.get("numerics") is not None:
            return dict(record["numerics"])
        return self.numerics.get(str(record.get("numerics_sha256")))


def _relative(path: str, prefix: str) -> str:
    return path[len(prefix) :] if prefix and path.startswith(prefix) else path


def _normalised(record: Mapping[str, Any], prefix: str) -> dict[str, Any]:
    entry = dict(record)
    entry["inputs"] = {_relative(p, prefix): h for p, h in (record.get("inputs") or {}).items()}
    return entry


def _from_folder(folder: Path) -> Run:
    try:
        files = build_manifest(folder)["files"]
    except (OSError, ValueError) as error:
        raise FlynnError(f"{folder}: unreadable sidecar ({error})") from None
    records: dict[str, dict[str, Any]] = {}
    for data, record in files.items():
        relative = Path(data).relative_to(folder).as_posix()
        output = str(record.get("output", ""))
        # The rule wrote paths relative to where Snakemake ran ("results/..."): the part
        # before this file's own path is the folder's name there.
        prefix = output[: -len(relative)] if output.endswith(relative) else ""
        records[relative] = _normalised(record, prefix)
    if not records:
        raise FlynnError(f"{folder}: no provenance sidecars (*{SIDECAR_SUFFIX}) under it")
    return Run(str(folder), records, folder=folder)


def _from_manifest(path: Path) -> Run:
    try:
        manifest = read_json(path)
    except (OSError, ValueError) as error:
        raise FlynnError(f"{path}: not a readable manifest ({error})") from None
    files = manifest.get("files") if isinstance(manifest, Mapping) else None
    if not isinstance(files, Mapping) or not files:
        raise FlynnError(f"{path}: expected a manifest with a 'files' mapping (flynn manifest)")
    root = manifest.get("results_root")
    if root is None:  # a run's own manifest: keys start with the results folder's name
        root = str(next(iter(files))).split("/", 1)[0]
    prefix = f"{root}/"
    records = {_relative(str(p), prefix): _normalised(r, prefix) for p, r in files.items()}
    return Run(str(path), records, dict(manifest.get("numerics") or {}))


def load_run(path: str | Path) -> Run:
    """A results folder or a manifest file as one side of a comparison."""
    path = Path(path)
    if path.is_dir():
        return _from_folder(path)
    if path.is_file():
        return _from_manifest(path)
    raise FlynnError(f"{path}: no such results folder or manifest")


def reference_manifest(results: str | Path, note: str = "") -> dict[str, Any]:
    """A publishable manifest of the run in ``results``: per file its hash, rule, inputs,
    configuration and code hashes, and the numerical environments by hash (once each)."""
    run = _from_folder(Path(results))
    numerics: dict[str, dict[str, Any]] = {}
    files = {}
    keep = ("rule", "wildcards", "inputs", "config_sha256", "preset", "device")
    for path, record in sorted(run.records.items()):
        if path in NOT_COMPARED:
            continue
        entry = {k: record.get(k) for k in keep}
        entry.update({k: record.get(k) for k in CODE_FIELDS})
        entry["params"] = record.get("params")
        entry["output_sha256"] = record.get("output_sha256")
        entry["numerics_sha256"] = record.get("numerics_sha256")
        if record.get("numerics") is not None:
            numerics[str(record["numerics_sha256"])] = record["numerics"]
        files[path] = entry
    return {
        "reference_version": REFERENCE_VERSION,
        "created_utc": dt.datetime.now(dt.UTC).isoformat(timespec="seconds"),
        "note": note,
        "results_root": "",
        "numerics": numerics,
        "files": files,
    }


def write_reference(results: str | Path, target: str | Path, note: str = "") -> dict[str, Any]:
    """Write :func:`reference_manifest` of ``results`` to ``target`` (atomically)."""
    manifest = reference_manifest(results, note)
    write_json(target, manifest)
    return manifest


def dag_order(records: Mapping[str, Mapping[str, Any]]) -> list[str]:
    """Paths so that each file comes after the files it was made from (ties by path)."""
    order: list[str] = []
    state: dict[str, int] = {}  # 1 = on the stack, 2 = placed

    for start in sorted(records):
        if state.get(start):
            continue
        state[start] = 1
        stack: list[tuple[str, Iterator[str]]] = [
            (start, iter(sorted(records[start].get("inputs") or {})))
        ]
        while stack:
            node, children = stack[-1]
            child = next(children, None)
            if child is None:
                stack.pop()
                state[node] = 2
                order.append(node)
            elif child in records and not state.get(child):
                state[child] = 1
                stack.append((child, iter(sorted(records[child].get("inputs") or {}))))
    return order


@dataclass
class Difference:
    """One file that is not the same in both runs."""

    path: str
    kind: str  # differs | only in A | only in B | changed since its sidecar in A (or B)
    rule: str | None = None
    # Inputs whose recorded hashes differ: the file follows from them.
    upstream: list[str] = field(default_factory=list)
    # For a root: what else its records disagree on ("code", "configuration", "numerics"),
    # each with the fields and values.
    causes: dict[str, list[str]] = field(default_factory=dict)

    @property
    def root(self) -> bool:
        return self.kind == "differs" and not self.upstream


@dataclass
class Comparison:
    """Every compared file and the differences between the two runs, in DAG order."""

    a: str
    b: str
    compared: int
    differences: list[Difference]

    @property
    def same(self) -> bool:
        return not self.differences


def _explain(run_a: Run, run_b: Run, a: Mapping[str, Any], b: Mapping[str, Any]) -> dict:
    causes: dict[str, list[str]] = {}
    code = differences({k: a.get(k) for k in CODE_FIELDS}, {k: b.get(k) for k in CODE_FIELDS})
    if code:
        causes["code"] = code
    if a.get("config_sha256") != b.get("config_sha256"):
        config_a = (a.get("params") or {}).get("config") or {}
        config_b = (b.get("params") or {}).get("config") or {}
        causes["configuration"] = differences(config_a, config_b) or [
            f"config_sha256: {a.get('config_sha256')} vs {b.get('config_sha256')}"
        ]
    if a.get("numerics_sha256") != b.get("numerics_sha256"):
        left, right = run_a.fingerprint(a), run_b.fingerprint(b)
        if left is None or right is None:
            causes["numerics"] = ["one side records no numerical environment"]
        else:
            causes["numerics"] = differences(left, right)
    return causes


def lineage(records: Mapping[str, Mapping[str, Any]], targets: Iterable[str]) -> set[str]:
    """``targets`` and every file they were made from, as far as ``records`` know them."""
    found: set[str] = set()
    stack = [t for t in targets if t in records]
    while stack:
        path = stack.pop()
        if path in found:
            continue
        found.add(path)
        stack.extend(p for p in records[path].get("inputs") or {} if p in records)
    return found


def compare(
    run_a: Run, run_b: Run, common_only: bool = False, targets: Iterable[str] = ()
) -> Comparison:
    """Compare two runs file by file (``common_only``: files present in both; ``targets``:
    only these files, paths inside the results folder, and what they were made from)."""
    a_records = {p: r for p, r in run_a.records.items() if p not in NOT_COMPARED}
    b_records = {p: r for p, r in run_b.records.items() if p not in NOT_COMPARED}
    targets = list(targets)
    if targets:
        unknown = [t for t in targets if t not in a_records and t not in b_records]
        if unknown:
            raise FlynnError(f"--lineage {unknown[0]}: in neither run (a path inside results/)")
        keep = lineage(a_records, targets) | lineage(b_records, targets)
        a_records = {p: r for p, r in a_records.items() if p in keep}
        b_records = {p: r for p, r in b_records.items() if p in keep}
    union = {**b_records, **a_records}
    found: list[Difference] = []
    compared = 0
    for path in dag_order(union):
        a, b = a_records.get(path), b_records.get(path)
        if a is None or b is None:
            if not common_only:
                found.append(
                    Difference(
                        path, "only in B" if a is None else "only in A", (a or b or {}).get("rule")
                    )
                )
            continue
        compared += 1
        changed = [
            Difference(path, f"changed since its sidecar in {side}", record.get("rule"))
            for side, run, record in (("A", run_a, a), ("B", run_b, b))
            if run.current_sha256(path) != record.get("output_sha256")
        ]
        found += changed
        if changed or run_a.current_sha256(path) == run_b.current_sha256(path):
            continue
        inputs_a, inputs_b = a.get("inputs") or {}, b.get("inputs") or {}
        upstream = sorted(
            p for p in set(inputs_a) | set(inputs_b) if inputs_a.get(p) != inputs_b.get(p)
        )
        difference = Difference(path, "differs", a.get("rule"), upstream)
        if not upstream:
            difference.causes = _explain(run_a, run_b, a, b)
        found.append(difference)
    return Comparison(run_a.label, run_b.label, compared, found)


def render(comparison: Comparison, limit: int = 40, fields: int = 6) -> list[str]:
    """The comparison as lines: each difference in DAG order (roots with their causes)."""
    lines = [f"A = {comparison.a}", f"B = {comparison.b}"]
    for shown, item in enumerate(comparison.differences):
        if shown == limit:
            lines.append(f"... and {len(comparison.differences) - limit} more")
            break
        rule = f" [{item.rule}]" if item.rule else ""
        if item.kind.startswith("changed since its sidecar"):
            lines.append(
                f"{item.kind}: {item.path}{rule}  (its bytes are not those its job wrote: "
                "changed by hand or damaged; flynn audit traces what was made from it)"
            )
        elif item.kind != "differs":
            lines.append(f"{item.kind}: {item.path}{rule}")
        elif item.upstream:
            more = f" and {len(item.upstream) - 1} more" if len(item.upstream) > 1 else ""
            lines.append(f"differs: {item.path}{rule}  <- made from {item.upstream[0]}{more}")
        else:
            lines.append(f"differs: {item.path}{rule}  (first difference; its inputs match)")
            if not item.causes:
                lines.append(
                    "    nothing recorded differs (inputs, code, configuration, numerical "
                    "environment): the job is not deterministic"
                )
            for cause, details in item.causes.items():
                only = " only" if len(item.causes) == 1 and cause == "numerics" else ""
                lines.append(f"    {cause}{only} differs:")
                lines.extend(f"      {detail}" for detail in details[:fields])
                if len(details) > fields:
                    lines.append(f"      ... {len(details) - fields} more fields")
    roots = sum(1 for item in comparison.differences if item.root)
    if comparison.same:
        lines.append(f"compare: {comparison.compared} files, every output matches")
    else:
        lines.append(
            f"compare: {comparison.compared} files compared, {len(comparison.differences)} "
            f"differ or are missing ({roots} where a difference starts)"
        )
    return lines
