"""Validated configuration: JSON-Schema check with one-line errors, defaults, typed stage views.

The schema (workflow/schemas/config.schema.yaml) is the single description of every key. The
Snakefile calls :func:`resolve` before any rule is defined, so a wrong key or value stops the
run before any job starts, with a message naming the key.
"""

from __future__ import annotations

import copy
import hashlib
import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import jsonschema
import yaml

from flynn.errors import ConfigError

SCHEMA_RELATIVE_PATH = Path("workflow/schemas/config.schema.yaml")


def find_repo_root(start: Path | None = None) -> Path:
    """The nearest folder holding the schema: from ``start`` (cwd), else the package's checkout."""
    candidates = []
    here = (start or Path.cwd()).resolve()
    candidates.extend([here, *here.parents])
    package_dir = Path(__file__).resolve().parent
    candidates.extend(package_dir.parents)
    for folder in candidates:
        if (folder / SCHEMA_RELATIVE_PATH).is_file():
            return folder
    raise ConfigError(f"cannot find {SCHEMA_RELATIVE_PATH} above {here} or the flynn package")


def load_yaml(path: str | Path) -> Any:
    """Read a YAML file with ``safe_load``; one-line errors for a missing or malformed file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError as error:
        raise ConfigError(f"{path}: file not found") from error
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        where = f" line {mark.line + 1}" if mark is not None else ""
        problem = getattr(error, "problem", error)
        raise ConfigError(f"{path}:{where} not valid YAML ({problem})") from error


def load_schema(schema_path: str | Path | None = None) -> dict[str, Any]:
    """The config JSON Schema (from the repository unless a path is given)."""
    path = Path(schema_path) if schema_path else find_repo_root() / SCHEMA_RELATIVE_PATH
    schema = load_yaml(path)
    jsonschema.Draft202012Validator.check_schema(schema)
    return schema


def _fill_defaults(value: Any, schema: Mapping[str, Any]) -> Any:
    """Copy of ``value`` with every missing object property set to its schema default."""
    if schema.get("type") != "object" or not isinstance(value, dict):
        return value
    filled = dict(value)
    for key, sub_schema in schema.get("properties", {}).items():
        if key not in filled and "default" in sub_schema:
            filled[key] = copy.deepcopy(sub_schema["default"])
        if key in filled:
            filled[key] = _fill_defaults(filled[key], sub_schema)
    return filled


def _key_path(path: Any) -> str:
    return ".".join(str(part) for part in path) or "<top level>"


def _describe(error: jsonschema.ValidationError) -> str:
    """One line naming the config key and what was expected."""
    key = _key_path(error.absolute_path)
    if error.validator == "additionalProperties":
        allowed = sorted(error.schema.get("properties", {}))
        extra = (
            sorted(set(error.instance) - set(allowed)) if isinstance(error.instance, dict) else []
        )
        prefix = "" if key == "<top level>" else key + "."
        names = ", ".join(prefix + name for name in extra) or key
        hint = f" (allowed here: {', '.join(allowed)})" if allowed else ""
        return f"config key '{names}': unknown key{hint}"
    expected = error.schema.get("description", "")
    detail = error.message
    if error.validator == "type":
        detail = f"expected {error.validator_value}, got {json.dumps(error.instance)}"
    elif error.validator == "enum":
        options = ", ".join(map(str, error.validator_value))
        detail = f"expected one of [{options}], got {json.dumps(error.instance)}"
    elif error.validator in {"minimum", "exclusiveMinimum", "maximum", "exclusiveMaximum"}:
        detail = f"expected {error.validator} {error.validator_value}, got {error.instance}"
    line = f"config key '{key}': {detail}"
    if expected and error.validator in {"pattern", "minItems"}:
        line += f" ({expected.strip()})"
    return line


def resolve(config: Mapping[str, Any], schema: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Validate ``config`` against the schema and return a copy with all defaults filled in.

    Raises ConfigError (one line, naming the key) on the first problem found.
    """
    schema = schema if schema is not None else load_schema()
    if not isinstance(config, Mapping):
        raise ConfigError(
            f"config: expected a mapping at the top level, got {type(config).__name__}"
        )
    filled = _fill_defaults(json.loads(json.dumps(config)), schema)
    validator = jsonschema.Draft202012Validator(schema)
    errors = sorted(validator.iter_errors(filled), key=lambda e: (len(e.absolute_path), e.path))
    if errors:
        raise ConfigError(_describe(errors[0]))
    return filled


def merge(base: Mapping[str, Any], override: Mapping[str, Any]) -> dict[str, Any]:
    """Deep merge, as Snakemake merges --configfile over configfile: (override wins)."""
    merged = copy.deepcopy(dict(base))
    for key, value in override.items():
        if isinstance(value, Mapping) and isinstance(merged.get(key), Mapping):
            merged[key] = merge(merged[key], value)
        else:
            merged[key] = copy.deepcopy(value)
    return merged


def load(*paths: str | Path, schema_path: str | Path | None = None) -> dict[str, Any]:
    """Load and merge config files left to right, then :func:`resolve` them."""
    merged: dict[str, Any] = {}
    for path in paths:
        content = load_yaml(path) or {}
        if not isinstance(content, Mapping):
            raise ConfigError(f"{path}: expected a mapping of config keys at the top level")
        merged = merge(merged, content)
    return resolve(merged, load_schema(schema_path))


def config_sha256(config: Mapping[str, Any]) -> str:
    """Hash of a resolved config (canonical JSON), recorded in provenance and figure metadata."""
    canonical = json.dumps(config, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(canonical.encode("utf-8")).hexdigest()


@dataclass(frozen=True)
class SyntheticConfig:
    """Size of the synthetic FAFB-format connectome."""

    n_neurons: int
    mean_out_degree: float
    min_synapses: int
    seed: int


@dataclass(frozen=True)
class FlywireConfig:
    """FlyWire Codex download settings."""

    base_url: str
    connections_file: str
    sha256: dict[str, str]
    retries: int
    timeout_s: float


@dataclass(frozen=True)
class PortsConfig:
    """Labels that select the port populations."""

    eye_types: tuple[str, ...]
    jo_sub_class: str
    jo_type_prefixes: tuple[str, ...]
    bristle_sub_class: str
    descending_super_class: str


@dataclass(frozen=True)
class PrepareConfig:
    """How the FAFB tables become the weight matrix, leak classes and ports."""

    source: str
    min_synapses: int
    spectral_radius: float
    ports: PortsConfig
    connections_file: str
    seed: int = 0
    clustering_nodes: int = 2000
    path_sources: int = 32


@dataclass(frozen=True)
class SmallWorldConfig:
    """Settings of the Watts-Strogatz control wiring (SmallWorldNet)."""

    rewire_p: float = 0.1
    community_size: int = 0
    restarts: int = 200
    seed: int = 0
    spectral_radius: float = 0.9
    clustering_nodes: int = 2000
    path_sources: int = 32


def smallworld_config(config: Mapping[str, Any]) -> SmallWorldConfig:
    """Typed view of ``connectome.smallworld`` (plus the seed and shared scaling/metrics)."""
    section = config["connectome"]
    small = section["smallworld"]
    return SmallWorldConfig(
        rewire_p=float(small["rewire_p"]),
        community_size=int(small["community_size"]),
        restarts=int(small["restarts"]),
        seed=int(config["seed"]),
        spectral_radius=float(section["spectral_radius"]),
        clustering_nodes=int(section["graph_metrics"]["clustering_nodes"]),
        path_sources=int(section["graph_metrics"]["path_sources"]),
    )


def synthetic_config(config: Mapping[str, Any]) -> SyntheticConfig:
    """Typed view of ``connectome.synthetic`` (plus the thresholds and seed it needs)."""
    section = config["connectome"]
    return SyntheticConfig(
        n_neurons=int(section["synthetic"]["n_neurons"]),
        mean_out_degree=float(section["synthetic"]["mean_out_degree"]),
        min_synapses=int(section["min_synapses"]),
        seed=int(config["seed"]),
    )


def flywire_config(config: Mapping[str, Any]) -> FlywireConfig:
    """Typed view of ``connectome.flywire``."""
    section = config["connectome"]["flywire"]
    return FlywireConfig(
        base_url=str(section["base_url"]),
        connections_file=str(section["connections_file"]),
        sha256=dict(section["sha256"]),
        retries=int(section["retries"]),
        timeout_s=float(section["timeout_s"]),
    )


def ports_config(ports: Mapping[str, Any]) -> PortsConfig:
    """Typed view of ``connectome.ports``."""
    return PortsConfig(
        eye_types=tuple(ports["eye_types"]),
        jo_sub_class=str(ports["jo_sub_class"]),
        jo_type_prefixes=tuple(ports["jo_type_prefixes"]),
        bristle_sub_class=str(ports["bristle_sub_class"]),
        descending_super_class=str(ports["descending_super_class"]),
    )


def prepare_config(config: Mapping[str, Any]) -> PrepareConfig:
    """Typed view of what ``prepare_connectome`` needs."""
    section = config["connectome"]
    source = str(section["source"])
    connections_file = (
        section["flywire"]["connections_file"] if source == "flywire" else "connections.csv.gz"
    )
    return PrepareConfig(
        source=source,
        min_synapses=int(section["min_synapses"]),
        spectral_radius=float(section["spectral_radius"]),
        ports=ports_config(section["ports"]),
        connections_file=str(connections_file),
        seed=int(config["seed"]),
        clustering_nodes=int(section["graph_metrics"]["clustering_nodes"]),
        path_sources=int(section["graph_metrics"]["path_sources"]),
    )
