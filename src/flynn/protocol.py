"""The paper's protocol as data (workflow/schemas/protocol.yaml) and the check that compares a
resolved configuration with it.

A preset that names itself ``paper`` must match every entry; any other preset's deviations are
listed (and counted in Table 1's caption), so nothing about a laptop run differs silently.

Each entry's ``source`` names the entries of docs/sources.md the value rests on, by number
(``P11`` = the paper, ``C5`` = the authors' code, ``D2`` = the FlyWire data; see ``cited``).
"""

from __future__ import annotations

import dataclasses
import importlib
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from flynn import config as config_module
from flynn import roster
from flynn.errors import ConfigError

# The models whose DAgger settings a protocol key can name (dagger.<model>.<field>).
MODELS = roster.names()

PROTOCOL_RELATIVE_PATH = Path("workflow/schemas/protocol.yaml")
# The page a source's entry numbers point into: entry P11 is docs/sources.md#p11.
SOURCES_RELATIVE_PATH = Path("docs/sources.md")
CITATION = re.compile(r"\b([PCD])([1-9][0-9]*)\b")


@dataclass(frozen=True)
class Entry:
    """One value the protocol fixes."""

    key: str
    paper: Any
    source: str
    here: Any = None  # open.* entries: what the pipeline does instead


@dataclass(frozen=True)
class Comparison:
    """One protocol entry against a configuration."""

    key: str
    paper: Any
    ours: Any
    source: str

    @property
    def same(self) -> bool:
        return _same(self.paper, self.ours)


def cited(source: str) -> list[str]:
    """The docs/sources.md anchors a source string cites, in order: "P11, C5: ..." ->
    ["p11", "c5"]."""
    return [f"{series.lower()}{number}" for series, number in CITATION.findall(source)]


def load_protocol(path: str | Path | None = None) -> list[Entry]:
    """The protocol entries (from the repository unless a path is given)."""
    path = Path(path) if path else config_module.find_repo_root() / PROTOCOL_RELATIVE_PATH
    data = config_module.load_yaml(path)
    if not isinstance(data, Mapping) or not isinstance(data.get("protocol"), list):
        raise ConfigError(f"{path}: expected a mapping with a 'protocol' list")
    entries = []
    for k, item in enumerate(data["protocol"]):
        keys = set(item) if isinstance(item, Mapping) else set()
        is_open = str(item.get("key", "")).startswith("open.") if keys else False
        expected = {"key", "paper", "source", "here"} if is_open else {"key", "paper", "source"}
        if keys != expected:
            raise ConfigError(
                f"{path}: protocol entry {k}: expected exactly {', '.join(sorted(expected))}"
            )
        entries.append(
            Entry(str(item["key"]), item["paper"], str(item["source"]), item.get("here"))
        )
    return entries


def _flatten(value: Any, prefix: str = "") -> dict[str, Any]:
    flat = {prefix.rstrip("."): value} if prefix else {}
    if isinstance(value, Mapping):
        for key, item in value.items():
            flat.update(_flatten(item, f"{prefix}{key}."))
    return flat


def effective_values(config: Mapping[str, Any]) -> dict[str, Any]:
    """Every value a protocol key can name: the resolved config's keys, and for each model the
    DAgger settings it trains with (``dagger.<model>.<field>``), after the per-family sections
    are applied by the same code the training jobs use."""
    from flynn.dagger.settings import dagger_settings

    values = _flatten(dict(config))
    for model in MODELS:
        settings = dagger_settings(config, model)
        for name in ("train_steps", "batch_chunks", "accumulation"):
            values[f"dagger.{model}.{name}"] = getattr(settings, name)
        for field in dataclasses.fields(settings.train):
            value = getattr(settings.train, field.name)
            values[f"dagger.{model}.{field.name}"] = (
                list(value) if isinstance(value, tuple) else value
            )
    return values


def _code_value(key: str) -> Any:
    module, _, name = key.removeprefix("code.").rpartition(".")
    try:
        return getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError) as error:
        raise ConfigError(f"protocol key {key!r}: no constant {name} in {module}") from error


def _same(paper: Any, ours: Any) -> bool:
    if isinstance(paper, bool) or isinstance(ours, bool):
        return isinstance(paper, bool) and isinstance(ours, bool) and paper == ours
    if isinstance(paper, (int, float)) and isinstance(ours, (int, float)):
        return math.isclose(float(paper), float(ours), rel_tol=1e-9, abs_tol=1e-12)
    if isinstance(paper, Sequence) and not isinstance(paper, str):
        return (
            isinstance(ours, Sequence)
            and not isinstance(ours, str)
            and len(paper) == len(ours)
            and all(_same(a, b) for a, b in zip(paper, ours, strict=True))
        )
    if isinstance(paper, Mapping):
        return (
            isinstance(ours, Mapping)
            and set(paper) == set(ours)
            and all(_same(paper[k], ours[k]) for k in paper)
        )
    return paper == ours


def compare(config: Mapping[str, Any], entries: Sequence[Entry] | None = None) -> list[Comparison]:
    """Each protocol entry beside this configuration's value."""
    entries = load_protocol() if entries is None else entries
    values = effective_values(config)
    rows = []
    for entry in entries:
        if entry.key.startswith("open."):
            ours = entry.here
        elif entry.key.startswith("code."):
            ours = _code_value(entry.key)
        elif entry.key in values:
            ours = values[entry.key]
        else:
            raise ConfigError(f"protocol key {entry.key!r}: not a configuration value")
        rows.append(Comparison(entry.key, entry.paper, ours, entry.source))
    return rows


def deviations(
    config: Mapping[str, Any], entries: Sequence[Entry] | None = None
) -> list[Comparison]:
    """The entries this configuration does not follow."""
    return [row for row in compare(config, entries) if not row.same]


CELL_WIDTH = 56


def claims_paper(config: Mapping[str, Any]) -> bool:
    """Does this configuration present itself as the paper's protocol?"""
    return config.get("preset") == "paper"


def _show(value: Any) -> str:
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{k}: {_show(v)}" for k, v in value.items()) + "}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_show(v) for v in value) + "]"
    return f"{value:g}" if isinstance(value, float) else str(value)


def render(rows: Sequence[Comparison]) -> str:
    """A plain-text table: key | paper | this configuration | same/deviates | source."""

    def cell(value: Any, same: bool) -> str:
        # A long value that matches is abridged; a deviating one is shown whole.
        text = _show(value)
        return text if not same or len(text) <= CELL_WIDTH else text[: CELL_WIDTH - 3] + "..."

    table = [("key", "paper", "this configuration", "", f"source ({SOURCES_RELATIVE_PATH})")]
    table += [
        (
            r.key,
            cell(r.paper, r.same),
            cell(r.ours, r.same),
            "same" if r.same else "DEVIATES",
            r.source,
        )
        for r in rows
    ]
    widths = [min(CELL_WIDTH, max(len(row[i]) for row in table)) for i in range(4)]
    lines = [
        "  ".join(cell.ljust(width) for cell, width in zip(row[:4], widths, strict=True))
        + "  "
        + row[4]
        for row in table
    ]
    return "\n".join(line.rstrip() for line in lines)
