"""Walk provenance sidecars from a result back to the raw files and check every hash.

Each output has ``<file>.prov.json`` (flynn.provenance) with its own sha256 and the sha256 of
every input at the time it was made. The audit checks, for every file in the lineage, that
the file exists, that its content still has the hash its sidecar recorded, and that each of
its inputs still has the hash recorded when it was consumed; then it recurses into the inputs.

The records can also come from the run's RO-Crate (``results/ro-crate-metadata.json``,
flynn.provenance.crate): each file's sha256 and the job (CreateAction) that made it from its inputs.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from flynn.io import sha256_file
from flynn.provenance import sidecar_path

OK = "ok"


@dataclass
class Node:
    """One file of the lineage and what the audit found."""

    path: str
    status: str = OK  # ok | missing | changed | no sidecar | unreadable sidecar | not in crate
    detail: str = ""
    rule: str | None = None
    wildcards: dict[str, Any] = field(default_factory=dict)
    params: dict[str, Any] = field(default_factory=dict)
    commit: str | None = None
    dirty: bool | None = None
    created_utc: str | None = None
    inputs: list[str] = field(default_factory=list)
    # Inputs whose current hash differs from the one recorded when this file was made.
    stale_inputs: dict[str, str] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.status == OK and not self.stale_inputs


@dataclass
class AuditReport:
    """The lineage of ``target`` in depth-first order, and the first broken link:
    ``first_broken`` is the file that changed or went missing, ``broken_since`` the file
    whose sidecar recorded the hash it no longer has (None when the file's own record
    is what failed: it changed since it was made, or has no readable sidecar)."""

    target: str
    nodes: dict[str, Node]
    order: list[str]
    first_broken: str | None
    broken_since: str | None = None
    crate: str | None = None  # the RO-Crate the records came from (None: the sidecars)

    @property
    def ok(self) -> bool:
        return self.first_broken is None

    def to_json(self) -> dict[str, Any]:
        return {
            "target": self.target,
            "ok": self.ok,
            "first_broken": self.first_broken,
            "broken_since": self.broken_since,
            "crate": self.crate,
            "files": [
                {
                    "path": n.path,
                    "status": n.status,
                    "detail": n.detail,
                    "rule": n.rule,
                    "wildcards": n.wildcards,
                    "params": n.params,
                    "commit": n.commit,
                    "dirty": n.dirty,
                    "created_utc": n.created_utc,
                    "inputs": n.inputs,
                    "stale_inputs": n.stale_inputs,
                }
                for n in (self.nodes[p] for p in self.order)
            ],
        }


def _resolve(path: str, root: Path) -> Path:
    candidate = Path(path)
    return candidate if candidate.is_absolute() else root / candidate


# What a lineage's records come from: a path -> (its record, or None with why not).
Lookup = Callable[[str], tuple[Mapping[str, Any] | None, str, str]]


def _sidecar_lookup(root: Path) -> Lookup:
    def lookup(path: str) -> tuple[Mapping[str, Any] | None, str, str]:
        sidecar = sidecar_path(_resolve(path, root))
        if not sidecar.is_file():
            return None, "no sidecar", f"{sidecar.name} not found"
        try:
            return json.loads(sidecar.read_text(encoding="utf-8")), OK, ""
        except (OSError, ValueError) as error:
            return None, "unreadable sidecar", str(error).splitlines()[0]

    return lookup


def _crate_lookup(crate: Path, root: Path) -> Lookup:
    from flynn.provenance.crate import lineage_records

    records = lineage_records(crate, root)

    def lookup(path: str) -> tuple[Mapping[str, Any] | None, str, str]:
        record = records.get(Path(os.path.normpath(path)).as_posix())
        if record is None:
            return None, "not in crate", f"no CreateAction of {crate.name} made it"
        return record, OK, ""

    return lookup


def audit(
    target: str | Path, root: str | Path = ".", crate: str | Path | None = None
) -> AuditReport:
    """Audit the lineage of ``target``; paths in sidecars are relative to ``root`` (the
    directory Snakemake ran in). With ``crate`` (a run's ro-crate-metadata.json, relative to
    ``root`` as the paths are) the records are the crate's, not the sidecars'."""
    root = Path(root)
    target = str(target)
    lookup = (
        _sidecar_lookup(root) if crate is None else _crate_lookup(_resolve(str(crate), root), root)
    )
    if crate is not None:
        # The crate names files by normalised paths; so does the report.
        target = Path(os.path.normpath(target)).as_posix()
    recorder = "its sidecar" if crate is None else Path(crate).name
    hashes: dict[str, str | None] = {}

    def current_hash(path: str) -> str | None:
        if path not in hashes:
            file = _resolve(path, root)
            hashes[path] = sha256_file(file) if file.is_file() else None
        return hashes[path]

    nodes: dict[str, Node] = {}
    order: list[str] = []
    broken: list[tuple[str, str | None]] = []  # (the file, the file that recorded it)

    def visit(path: str) -> None:
        if path in nodes:
            return
        node = Node(path)
        nodes[path] = node
        order.append(path)
        digest = current_hash(path)
        if digest is None:
            node.status, node.detail = "missing", "file not found"
        else:
            record, node.status, node.detail = lookup(path)
            if record is not None:
                _fill(node, record)
                if record.get("output_sha256") != digest:
                    node.status = "changed"
                    node.detail = f"content differs from the hash {recorder} recorded"
                for name, recorded in record.get("inputs", {}).items():
                    now = current_hash(name)
                    if now != recorded:
                        node.stale_inputs[name] = "missing" if now is None else "changed"
        if not node.ok and not broken:
            if node.status != OK:
                broken.append((path, None))
            else:
                broken.append((next(iter(node.stale_inputs)), path))
        for name in node.inputs:
            visit(name)

    visit(target)
    file, since = broken[0] if broken else (None, None)
    return AuditReport(target, nodes, order, file, since, crate=str(crate) if crate else None)


def _fill(node: Node, record: Mapping[str, Any]) -> None:
    node.rule = record.get("rule")
    node.wildcards = dict(record.get("wildcards") or {})
    node.params = dict(record.get("params") or {})
    git = record.get("git") or {}
    node.commit, node.dirty = git.get("commit"), git.get("dirty")
    node.created_utc = record.get("created_utc")
    node.inputs = list(record.get("inputs", {}))


def describe_break(report: AuditReport) -> str:
    """One line naming the first broken link (empty when the lineage is intact)."""
    if report.ok:
        return ""
    if report.broken_since is None:
        node = report.nodes[report.first_broken]
        return f"{node.path}: {node.status} ({node.detail})"
    parent = report.nodes[report.broken_since]
    how = parent.stale_inputs[report.first_broken]
    where = report.crate or f"{parent.path}.prov.json"
    return (
        f"{report.first_broken}: {how} since {parent.path} was made from it (recorded by {where})"
    )


def _short(params: Mapping[str, Any], limit: int = 90) -> str:
    text = json.dumps(params, sort_keys=True, separators=(",", ":"))
    return text if len(text) <= limit else text[: limit - 3] + "..."


def render_tree(report: AuditReport, write: Callable[[str], None] = print) -> None:
    """The lineage as an indented tree; a file reached twice is printed once, then referred to."""
    shown: set[str] = set()

    def line(path: str, depth: int) -> None:
        node = report.nodes[path]
        pad = "  " * depth
        if path in shown:
            write(f"{pad}{path} (see above)")
            return
        shown.add(path)
        mark = "OK " if node.ok else "BAD"
        commit = (node.commit or "no commit")[:10] + ("+dirty" if node.dirty else "")
        where = " ".join(f"{k}={v}" for k, v in node.wildcards.items())
        made = (
            f"rule {node.rule}{' ' + where if where else ''}, {commit}"
            if node.rule
            else node.detail
        )
        write(f"{pad}[{mark}] {path}  <- {made}")
        if node.status != OK:
            write(f"{pad}      {node.status}: {node.detail}")
        for name, how in node.stale_inputs.items():
            write(f"{pad}      input {name} {how} since this file was made")
        if node.params:
            write(f"{pad}      params {_short(node.params)}")
        for name in node.inputs:
            line(name, depth + 1)

    line(report.target, 0)
