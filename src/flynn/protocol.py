"""The paper's protocol as data (workflow/schemas/protocol.yaml) and the check that compares a
resolved configuration with it.

A preset that names itself ``paper`` must match every entry that carries no ``deviation``; any
other preset's deviations are listed (and counted in Table 1's caption), so nothing about a
laptop run differs silently.

Each entry's ``source`` names the entries of docs/sources.md the value rests on, by number
(``P11`` = the paper, ``C5`` = the authors' code, ``D2`` = the FlyWire data; see ``cited``).
Each entry's ``basis`` says where its value comes from (``BASES``: the paper states it, the
authors' code alone fixes it, or it is a setting beyond the paper), and its source cites that
first; ``summary`` counts each basis apart. An entry may carry ``deviation: "<reason>"``: this
project differs from that value on purpose, and says why. Such an entry is reported as a
deliberate deviation and does not fail the paper preset; one whose values match is stale, an
error (``compare``).
"""

from __future__ import annotations

import dataclasses
import importlib
import math
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from flynn import config as config_module
from flynn import roster
from flynn.errors import ConfigError

# The models whose DAgger settings a protocol key can name (dagger.<model>.<field>).
MODELS = roster.names()

PROTOCOL_RELATIVE_PATH = Path("workflow/schemas/protocol.yaml")
# The page a source's entry numbers point into: entry P11 is docs/sources.md#p11.
SOURCES_RELATIVE_PATH = Path("docs/sources.md")
CITATION = re.compile(r"\b([PCD])([1-9][0-9]*)\b")


# Where an entry's value comes from: the paper states it; the paper is silent and the authors'
# code (or the FlyWire data) fixes it; or a setting of this project beyond the paper (its own
# controls and checks), which the paper column then holds as this project's own contract.
BASES = {
    "paper": "the paper states",
    "authors": "from the authors' code alone",
    "beyond": "beyond the paper",
}


@dataclass(frozen=True)
class Entry:
    """One value the protocol fixes."""

    key: str
    paper: Any
    source: str
    here: Any = None  # open.* entries: what the pipeline does instead
    deviation: str | None = None  # why this project differs from ``paper`` on purpose
    basis: str = "paper"  # a key of BASES


@dataclass(frozen=True)
class Comparison:
    """One protocol entry against a configuration."""

    key: str
    paper: Any
    ours: Any
    source: str
    deviation: str | None = None
    basis: str = "paper"

    @property
    def same(self) -> bool:
        return _same(self.paper, self.ours)

    @property
    def deliberate(self) -> bool:
        """Differs from the paper on purpose (the entry says why)."""
        return not self.same and self.deviation is not None


def cited(source: str) -> list[str]:
    """The docs/sources.md anchors a source string cites, in order: "P11, C5: ..." ->
    ["p11", "c5"]."""
    return [f"{series.lower()}{number}" for series, number in CITATION.findall(source)]


REQUIRED_FIELDS = ("key", "basis", "paper", "source")
OPTIONAL_FIELDS = ("deviation",)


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
        required = {*REQUIRED_FIELDS, "here"} if is_open else set(REQUIRED_FIELDS)
        if not required <= keys or keys - required - set(OPTIONAL_FIELDS):
            raise ConfigError(
                f"{path}: protocol entry {k}: expected exactly {', '.join(sorted(required))}"
                f" (and optionally {', '.join(OPTIONAL_FIELDS)})"
            )
        key, deviation = str(item["key"]), item.get("deviation")
        basis_problem = _basis_problem(item["basis"], str(item["source"]))
        if basis_problem:
            raise ConfigError(f"{path}: protocol key {key!r}: {basis_problem}")
        if "deviation" in keys and not (isinstance(deviation, str) and deviation.strip()):
            raise ConfigError(f"{path}: protocol key {key!r}: deviation must be a non-empty reason")
        if is_open and _same(item["paper"], item["here"]):
            raise ConfigError(
                f"{path}: protocol key {key!r}: an open entry's here equals its paper value"
            )
        entries.append(
            Entry(
                key,
                item["paper"],
                str(item["source"]),
                item.get("here"),
                deviation,
                item["basis"],
            )
        )
    return entries + _variant_entries(entries, path)


def _variant_entries(entries: Sequence[Entry], path: Path) -> list[Entry]:
    """A variant model's entries (roster.Model.variant_of): its base model's, but for the
    fields it overrides, which the protocol must state itself (one-line error otherwise)."""
    keys = {entry.key for entry in entries}
    derived = []
    for name in roster.variants():
        model = roster.by_name(name)
        base = f"dagger.{model.variant_of}."
        if not any(key.startswith(base) for key in keys):  # a protocol without that model
            continue
        overridden = {field for field, _ in model.dagger_overrides}
        missing = sorted(
            f"dagger.{name}.{f}" for f in overridden if f"dagger.{name}.{f}" not in keys
        )
        if missing:
            raise ConfigError(
                f"{path}: {name} overrides {', '.join(sorted(overridden))}: expected protocol "
                f"key(s) {', '.join(missing)}"
            )
        for entry in entries:
            field = entry.key[len(base) :]
            if entry.key.startswith(base) and field not in overridden:
                derived.append(
                    dataclasses.replace(
                        entry,
                        key=f"dagger.{name}.{field}",
                        source=f"{entry.source} (as {model.variant_of})",
                    )
                )
    return derived


def _basis_problem(basis: Any, source: str) -> str | None:
    """Why ``basis`` does not fit ``source`` (None when it does): a value the paper states
    cites a paper entry (P) first; one from the authors' code cites their code or the data (C,
    D) first; a setting beyond the paper says so and cites no paper entry for its value."""
    if basis not in BASES:
        return f"basis {basis!r}: expected one of {', '.join(BASES)}"
    first = CITATION.search(source)
    series = first.group(1) if first else None
    if basis == "paper" and series != "P":
        return "basis paper: its source must cite the paper entry that states it first (P...)"
    if basis == "authors" and series not in ("C", "D"):
        return (
            "basis authors: its source must cite the authors' code or the data first (C..., D...)"
        )
    if basis == "beyond" and not source.startswith("beyond the paper"):
        return "basis beyond: its source must begin 'beyond the paper'"
    return None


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


def _plain(value: Any) -> Any:
    """A constant as YAML would write it: arrays and tuples as lists, NumPy scalars as Python
    numbers (a float32 by its shortest decimal, 0.2989 rather than 0.29890000820159912)."""
    if isinstance(value, np.ndarray):
        return [_plain(item) for item in value]
    if isinstance(value, tuple):
        return [_plain(item) for item in value]
    if isinstance(value, np.floating):
        return float(np.format_float_positional(value, unique=True))
    if isinstance(value, np.integer | np.bool_):
        return value.item()
    return value


def _code_value(key: str) -> Any:
    """``code.<module>.<NAME>`` (or ``<module>.<Class>.<field>``: a dataclass field's default):
    the longest importable module prefix, then attributes."""
    parts = key.removeprefix("code.").split(".")
    for split in range(len(parts) - 1, 0, -1):
        module = ".".join(parts[:split])
        try:
            value: Any = importlib.import_module(module)
        except ImportError:
            continue
        try:
            for name in parts[split:]:
                value = getattr(value, name)
        except AttributeError:
            break
        return _plain(value)
    raise ConfigError(f"protocol key {key!r}: no such constant of the code")


def _binocular_overlap_deg() -> float:
    """Each eye's field is CAMERA_FOV_DEG wide and turned CAMERA_YAW_DEG outward, so the two
    overlap by FOV - 2 x yaw degrees around straight ahead."""
    from flynn.env import arena

    return float(arena.CAMERA_FOV_DEG - 2 * arena.CAMERA_YAW_DEG)


def _smallworld_graph() -> dict[str, int]:
    """SmallWorldNet's size for the paper's wiring: the fly's neuron count (smallworld takes
    ``fly.n_neurons``) and the degree ``even_degree`` gives for the paper's connection count."""
    from flynn.connectome.prepare import PAPER_V783
    from flynn.connectome.smallworld import even_degree

    neurons, connections = PAPER_V783["neurons"], PAPER_V783["connections"]
    return {"neurons": neurons, "mean_degree": even_degree(connections, neurons)}


def _expert_parts() -> dict[str, str]:
    """What the teacher is built from: its planner and the controller that follows it."""
    from flynn.expert.follower import FollowerConfig, HeadingFollower
    from flynn.expert.policy import ExpertPolicy
    from flynn.expert.vfh_star import VFHStar

    expert = ExpertPolicy()
    pid = {"kp", "ki", "kd"} <= {f.name for f in dataclasses.fields(FollowerConfig)}
    return {
        "planner": "VFH*" if isinstance(expert.planner, VFHStar) else type(expert.planner).__name__,
        "follower": "PID"
        if isinstance(expert.follower, HeadingFollower) and pid
        else type(expert.follower).__name__,
    }


def _expert_recovery() -> dict[str, float]:
    """The teacher's collision recovery in the authors' command units: its back-up's steps,
    speed and per-wheel turn (this project's wheel units x 0.7, the authors' command for the
    same 1.25 m/s), and its steps turning on the spot after it."""
    from flynn.expert.policy import ExpertPolicy
    from flynn.expert.recovery import AUTHORS_COMMAND_PER_UNIT

    cfg = ExpertPolicy().recovery.cfg
    return {
        "back_steps": cfg.back_steps,
        "speed": cfg.back_speed * AUTHORS_COMMAND_PER_UNIT,
        "turn": cfg.back_turn * AUTHORS_COMMAND_PER_UNIT,
        "turn_steps": cfg.turn_steps,
    }


def _checker_skybox() -> bool:
    """Whether the checkerboard scene's model has a skybox texture."""
    from flynn.env import arena

    return 'type="skybox"' in arena.build_mjcf("checker")


# derived.<name>: a value the protocol computes from the code (the function's docstring says
# how), where the paper states a consequence rather than the constant itself.
DERIVED: dict[str, Callable[[], Any]] = {
    "derived.eyes.binocular_overlap_deg": _binocular_overlap_deg,
    "derived.smallworld.graph": _smallworld_graph,
    "derived.expert.parts": _expert_parts,
    "derived.expert.recovery": _expert_recovery,
    "derived.scene.checker_skybox": _checker_skybox,
}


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


def _config_independent(key: str) -> bool:
    return key.startswith(("open.", "code.", "derived."))


def compare(config: Mapping[str, Any], entries: Sequence[Entry] | None = None) -> list[Comparison]:
    """Each protocol entry beside this configuration's value.

    An entry with a ``deviation`` whose values match is stale, a one-line error naming its key:
    always for the code's values (open., code., derived.), and for a configuration key where
    the configuration claims to be the paper's (another preset may well follow the paper where
    the paper preset does not)."""
    entries = load_protocol() if entries is None else entries
    values = effective_values(config)
    rows = []
    for entry in entries:
        if entry.key.startswith("open."):
            ours = entry.here
        elif entry.key.startswith("code."):
            ours = _code_value(entry.key)
        elif entry.key.startswith("derived."):
            if entry.key not in DERIVED:
                raise ConfigError(f"protocol key {entry.key!r}: no such derived value")
            ours = _plain(DERIVED[entry.key]())
        elif entry.key in values:
            ours = values[entry.key]
        else:
            raise ConfigError(f"protocol key {entry.key!r}: not a configuration value")
        row = Comparison(entry.key, entry.paper, ours, entry.source, entry.deviation, entry.basis)
        stale = row.same and row.deviation is not None
        if stale and (_config_independent(row.key) or claims_paper(config)):
            raise ConfigError(
                f"{PROTOCOL_RELATIVE_PATH}: protocol key {row.key!r}: the value is the "
                f"paper's ({_show(row.ours)}), so its deviation is stale: remove it"
            )
        rows.append(row)
    return rows


def deviations(
    config: Mapping[str, Any], entries: Sequence[Entry] | None = None
) -> list[Comparison]:
    """The entries this configuration does not follow (deliberate ones included)."""
    return [row for row in compare(config, entries) if not row.same]


def deliberate(rows: Sequence[Comparison]) -> list[Comparison]:
    """The rows that differ from the paper on purpose (their entry gives the reason)."""
    return [row for row in rows if row.deliberate]


def undeclared(rows: Sequence[Comparison]) -> list[Comparison]:
    """The rows that differ with no reason given: a paper preset may have none."""
    return [row for row in rows if not row.same and row.deviation is None]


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
    """A plain-text table: key | basis | paper | this configuration |
    same/deliberate/DEVIATES | source."""

    def cell(value: Any, same: bool) -> str:
        # A long value that matches is abridged; a deviating one is shown whole.
        text = _show(value)
        return text if not same or len(text) <= CELL_WIDTH else text[: CELL_WIDTH - 3] + "..."

    table = [
        ("key", "basis", "paper", "this configuration", "", f"source ({SOURCES_RELATIVE_PATH})")
    ]
    table += [
        (
            r.key,
            r.basis,
            cell(r.paper, r.same),
            cell(r.ours, r.same),
            "same" if r.same else "deliberate" if r.deliberate else "DEVIATES",
            r.source,
        )
        for r in rows
    ]
    widths = [min(CELL_WIDTH, max(len(row[i]) for row in table)) for i in range(5)]
    lines = [
        "  ".join(cell.ljust(width) for cell, width in zip(row[:5], widths, strict=True))
        + "  "
        + row[5]
        for row in table
    ]
    return "\n".join(line.rstrip() for line in lines)


def summary(rows: Sequence[Comparison]) -> str:
    """The counts by basis, each split into same / deliberate / deviates:
    "57 the paper states (53 same, 4 deliberate, 0 deviate); ..."."""
    parts = []
    for basis, label in BASES.items():
        chosen = [row for row in rows if row.basis == basis]
        same = sum(row.same for row in chosen)
        chosen_deliberate = sum(row.deliberate for row in chosen)
        parts.append(
            f"{len(chosen)} {label} ({same} same, {chosen_deliberate} deliberate, "
            f"{len(chosen) - same - chosen_deliberate} deviate)"
        )
    return "; ".join(parts)


def render_deliberate(rows: Sequence[Comparison]) -> str:
    """The deliberate deviations, one ``# key: reason`` line each (empty when there are none)."""
    chosen = deliberate(rows)
    if not chosen:
        return ""
    lines = [f"# {len(chosen)} deliberate deviation(s) from the protocol, each with its reason:"]
    lines += [f"#   {row.key}: {row.deviation}" for row in chosen]
    return "\n".join(lines)
