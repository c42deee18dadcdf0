"""Validated configuration: JSON-Schema check with one-line errors, defaults, typed stage views.

The schema (workflow/schemas/config.schema.yaml) is the single description of every key. The
Snakefile calls :func:`resolve` before any rule is defined, so a wrong key or value stops the
run before any job starts, with a message naming the key.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import hashlib
import json
import types
import typing
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

import yaml

from flynn import roster
from flynn.errors import ConfigError

if TYPE_CHECKING:  # imported where a schema is checked: a job never does
    import jsonschema

SCHEMA_RELATIVE_PATH = Path("workflow/schemas/config.schema.yaml")
T = TypeVar("T")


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
    except UnicodeDecodeError as error:
        line = path.read_bytes()[: error.start].count(b"\n") + 1
        raise ConfigError(
            f"{path}: line {line} is not UTF-8 (byte 0x{error.object[error.start]:02x}); "
            "save the file as UTF-8"
        ) from error
    except OSError as error:
        raise ConfigError(f"{path}: not readable ({error.strerror or error})") from error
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
    import jsonschema

    schema = load_yaml(path)
    jsonschema.Draft202012Validator.check_schema(schema)
    return schema


def _fill_defaults(value: Any, schema: Mapping[str, Any]) -> Any:
    """Copy of ``value`` with every missing object property set to its schema default (in the
    objects of arrays too)."""
    if schema.get("type") == "array" and isinstance(value, list) and "items" in schema:
        return [_fill_defaults(item, schema["items"]) for item in value]
    if schema.get("type") != "object" or not isinstance(value, dict):
        return value
    filled = dict(value)
    for key, sub_schema in schema.get("properties", {}).items():
        if key not in filled and "default" in sub_schema:
            filled[key] = copy.deepcopy(sub_schema["default"])
        if key in filled:
            filled[key] = _fill_defaults(filled[key], sub_schema)
    return filled


def _schema_types(schema: Mapping[str, Any]) -> set[str]:
    types = schema.get("type", [])
    return {types} if isinstance(types, str) else set(types)


def _parse_scalar(text: str, types: set[str]) -> Any:
    """``text`` as the first of ``types`` it spells, else ``text`` unchanged (the validator
    then names the key)."""
    stripped = text.strip()
    lowered = stripped.lower()
    if "null" in types and lowered in {"null", "none", "~", ""}:
        return None
    if "boolean" in types and lowered in {"true", "false"}:
        return lowered == "true"
    if "integer" in types:
        try:
            return int(stripped)
        except ValueError:
            pass
    if "number" in types:
        try:
            return float(stripped)
        except ValueError:
            pass
    if types & {"array", "object"}:
        try:
            parsed = yaml.safe_load(stripped)
        except yaml.YAMLError:
            return text
        if isinstance(parsed, list if "array" in types else dict):
            return parsed
    return text


def coerce_strings(value: Any, schema: Mapping[str, Any]) -> Any:
    """Copy of ``value`` where a string stands for a number, boolean, null, list or mapping
    that the schema asks for, as Snakemake's ``--config key={nested: 1}`` hands them over
    ("1"). Strings where the schema allows a string are left alone."""
    types = _schema_types(schema)
    if isinstance(value, str) and types and "string" not in types:
        value = _parse_scalar(value, types)
    if isinstance(value, dict) and "properties" in schema:
        properties = schema["properties"]
        return {
            key: coerce_strings(item, properties[key]) if key in properties else item
            for key, item in value.items()
        }
    if isinstance(value, list) and isinstance(schema.get("items"), Mapping):
        return [coerce_strings(item, schema["items"]) for item in value]
    return value


# The model families (flynn.roster): each has its sections dagger.<family> and models.<family>.
FAMILIES = roster.families()
WIRED_MODELS = roster.wired_models()


def model_family(model: str) -> str:
    """The config family of a model: 'wired' or 'vision' (a one-line error for a name
    that is not in the roster)."""
    return roster.family(model)


def family_value(dagger: Mapping[str, Any], family: str, key: str) -> Any:
    """A DAgger value as a family trains with it: ``dagger.<family>.<key>`` when set (not null),
    else the shared ``dagger.<key>``. The one resolution of the per-family overrides."""
    shared = dagger[key]  # read either way: a job passed both keys reads both
    value = dagger[family].get(key)
    return value if value is not None else shared


def training_budget(dagger: Mapping[str, Any], family: str) -> int:
    """Chunks a model of ``family`` trains on per DAgger iteration: train_steps x batch_chunks,
    as the family resolves them (the chunk's length stays the family's own)."""
    return family_value(dagger, family, "train_steps") * family_value(
        dagger, family, "batch_chunks"
    )


def _budget_problem(dagger: Mapping[str, Any]) -> str | None:
    """One line when the trained families' budgets differ and the preset did not allow it."""
    families = sorted({model_family(model) for model in dagger["models"]}, key=FAMILIES.index)
    budgets = {family: training_budget(dagger, family) for family in families}
    if len(set(budgets.values())) <= 1 or dagger["unequal_budgets"]:
        return None
    described = ", ".join(
        f"{family} {family_value(dagger, family, 'train_steps')} x "
        f"{family_value(dagger, family, 'batch_chunks')} = {budgets[family]:,}"
        for family in families
    )
    return (
        "config keys 'dagger.<family>.train_steps' and 'dagger.<family>.batch_chunks': the "
        f"models train on different numbers of chunks per iteration ({described}); expected "
        "the same train_steps x batch_chunks for every family, or dagger.unequal_budgets: true"
    )


def _empty_shard(episodes: int, shards: int) -> bool:
    """Episodes are dealt ceil(episodes / shards) per shard: would the last shard be empty?"""
    return (shards - 1) * -(-episodes // shards) >= episodes


def check_cross_keys(config: Mapping[str, Any]) -> None:
    """Constraints between keys that the schema cannot state; one line naming both keys."""
    problems: list[str] = []
    dagger, evaluation = config["dagger"], config["evaluation"]
    for section, episodes_key, shards_key in (
        ("dagger", "episodes_per_iteration", "shards"),
        ("evaluation", "episodes", "shards"),
    ):
        episodes, shards = config[section][episodes_key], config[section][shards_key]
        if _empty_shard(episodes, shards):
            fits = max(k for k in range(1, shards) if not _empty_shard(episodes, k))
            problems.append(
                f"config keys '{section}.{shards_key}' and '{section}.{episodes_key}': "
                f"{shards} shards of {episodes} episodes leave a shard with none (each holds "
                f"ceil(episodes / shards); expected at most {fits} shards)"
            )
    extra = [c for c in evaluation["state_conditions"] if c not in evaluation["conditions"]]
    if extra:
        problems.append(
            "config keys 'evaluation.state_conditions' and 'evaluation.conditions': "
            f"{', '.join(extra)} not evaluated (expected a subset of evaluation.conditions)"
        )
    for model, filmed in evaluation["film_conditions"].items():
        extra = [c for c in filmed if c not in evaluation["conditions"]]
        if extra:
            problems.append(
                f"config keys 'evaluation.film_conditions.{model}' and 'evaluation.conditions': "
                f"{', '.join(extra)} not evaluated (expected a subset of evaluation.conditions)"
            )
    if dagger["noise_hold_steps"] > dagger["noise_period_steps"]:
        problems.append(
            "config keys 'dagger.noise_hold_steps' and 'dagger.noise_period_steps': a noise "
            f"draw held {dagger['noise_hold_steps']} steps in a {dagger['noise_period_steps']}"
            "-step period (expected hold <= period)"
        )
    for family in FAMILIES:
        batch_chunks = family_value(dagger, family, "batch_chunks")  # as training resolves it
        if batch_chunks % dagger["accumulation"]:
            key = f"dagger.{family}.batch_chunks"
            key = key if dagger[family].get("batch_chunks") else "dagger.batch_chunks"
            problems.append(
                f"config keys 'dagger.accumulation' and '{key}': {batch_chunks} chunks "
                f"per step do not split into {dagger['accumulation']} equal micro-batches "
                "(expected a divisor)"
            )
    budget = _budget_problem(dagger)
    if budget:
        problems.append(budget)
    dropout = dagger["wired"]["camera_dropout"]
    if any(dropout):
        # The paper trains only the CNNs with eyes switched off; a connectome model trained so
        # would no longer be the paper's FLYNN, and the left/right-eye rows would mean another
        # thing.
        problems.append(
            f"config key 'dagger.wired.camera_dropout': {list(dropout)} (the connectome "
            "models train without camera dropout; expected [0.0, 0.0, 0.0])"
        )
    problems.extend(_model_runs_problems(dagger))
    problems.extend(_null_problems(config))
    if problems:
        raise ConfigError(problems[0])


def _null_problems(config: Mapping[str, Any]) -> list[str]:
    """connectome.nulls: each family once, trained as runs FLYNN has."""
    problems = []
    families = [entry["family"] for entry in config["connectome"]["nulls"]]
    repeated = sorted({name for name in families if families.count(name) > 1})
    if repeated:
        problems.append(
            f"config key 'connectome.nulls': family {', '.join(repeated)} listed more than once "
            "(expected each family once, with all its draws)"
        )
    runs = list(training_seeds_of(config, roster.NULL_BASE_MODEL))
    for position, entry in enumerate(config["connectome"]["nulls"]):
        missing = [seed for seed in entry["training_seeds"] if seed not in runs]
        if missing:
            problems.append(
                f"config keys 'connectome.nulls.{position}.training_seeds' and "
                f"'dagger.training_seeds': {missing} not among FLYNN's training runs {runs} "
                "(expected a subset: a draw's run k is compared with FLYNN's run k)"
            )
    return problems


def _model_runs_problems(dagger: Mapping[str, Any]) -> list[str]:
    """dagger.model_training_seeds: each list a subset of dagger.training_seeds keeping its
    first run (an entry of a model this run does not train is checked too, so that a preset
    stays valid for an overlay that trains it)."""
    runs = list(dagger["training_seeds"])
    problems = []
    for model, seeds in dagger["model_training_seeds"].items():
        key = f"config key 'dagger.model_training_seeds.{model}'"
        outside = [seed for seed in seeds if seed not in runs]
        if outside:
            problems.append(
                f"{key}: {outside} not among dagger.training_seeds {runs} (expected a subset)"
            )
        elif runs[0] not in seeds:
            problems.append(
                f"{key}: {list(seeds)} leaves out run {runs[0]}, the first of "
                "dagger.training_seeds (expected it kept: the figures and films show it)"
            )
    return problems


def training_seeds_of(config: Mapping[str, Any], model: str) -> tuple[int, ...]:
    """The training runs of ``model`` (one of dagger.models): its own list in
    dagger.model_training_seeds, else its base model's there (a variant is trained as its
    base, roster.Model.variant_of), else dagger.training_seeds, in dagger.training_seeds'
    order."""
    dagger = config["dagger"]
    runs = dagger["training_seeds"]
    per_model = dagger.get("model_training_seeds", {})
    own = per_model.get(model, per_model.get(roster.base_name(model)))
    return tuple(runs) if own is None else tuple(seed for seed in runs if seed in own)


@dataclass(frozen=True)
class NullDraw:
    """One draw of a null family (connectome.nulls): its wiring and its model."""

    family: str  # rewired, weight_shuffle or smallworld
    draw: int  # 1, 2, ...
    seed: int  # the family's graph seed; the draw's stream is (seed, family, draw)
    training_seeds: tuple[int, ...]  # FLYNN's runs the draw is trained as

    @property
    def model(self) -> str:
        """The draw's model name (roster.null_draw_name)."""
        return roster.null_draw_name(self.family, self.draw)

    @property
    def wiring(self) -> str:
        """Its folder under results/connectome/."""
        return f"{self.family}/draw{self.draw}"

    def graph_seed(self) -> int:
        """The base seed the draw's wiring builder runs with (its own stream per draw)."""
        from flynn import seeding  # numpy: the Snakefile and the CLI read this module first

        return seeding.derived_seed(self.seed, f"null_wiring/{self.family}", self.draw)


def null_draws(config: Mapping[str, Any]) -> list[NullDraw]:
    """Every draw of ``connectome.nulls``, family by family in the configuration's order."""
    return [
        NullDraw(entry["family"], draw, int(entry["seed"]), tuple(entry["training_seeds"]))
        for entry in config["connectome"]["nulls"]
        for draw in range(1, int(entry["draws"]) + 1)
    ]


# Where the wired family's sections were called ``connectome`` before that name was left to
# the wiring stage (docs/configuration-guide.md, "Renamed keys").
RENAMED_FAMILY_SECTIONS = ("dagger.", "models.")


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
        if prefix in RENAMED_FAMILY_SECTIONS and "connectome" in extra:
            hint = (
                f" (renamed {prefix}wired: the model family of FLYNN, SmallWorldNet and the "
                "rewired fly; 'connectome' is the wiring stage only)"
            )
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
    elif error.validator == "uniqueItems":
        items = list(error.instance)
        twice = next(item for k, item in enumerate(items) if item in items[:k])
        detail = (
            f"{json.dumps(twice)} is listed more than once in {json.dumps(items)} "
            "(each entry names one thing: list it once)"
        )
    line = f"config key '{key}': {detail}"
    if expected and error.validator in {"pattern", "minItems"}:
        line += f" ({expected.strip()})"
    return line


def resolve(config: Mapping[str, Any], schema: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Validate ``config`` against the schema and return a copy with all defaults filled in.

    Strings standing for the numbers, booleans and lists the schema asks for are read as such
    first (Snakemake's ``--config`` hands nested values over as strings); keys that must agree
    with each other are checked after the schema. Raises ConfigError (one line, naming the
    key or keys) on the first problem found.
    """
    schema = schema if schema is not None else load_schema()
    if not isinstance(config, Mapping):
        raise ConfigError(
            f"config: expected a mapping at the top level, got {type(config).__name__}"
        )
    coerced = coerce_strings(json.loads(json.dumps(config)), schema)
    filled = _fill_defaults(coerced, schema)
    import jsonschema

    validator = jsonschema.Draft202012Validator(schema)
    errors = sorted(validator.iter_errors(filled), key=lambda e: (len(e.absolute_path), e.path))
    if errors:
        raise ConfigError(_describe(errors[0]))
    check_cross_keys(filled)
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


def _convert(value: Any, kind: Any, where: str) -> Any:
    """``value`` as the annotated type ``kind`` (scalars, tuples, dicts, nested dataclasses)."""
    origin = typing.get_origin(kind)
    if origin in (typing.Union, types.UnionType):
        options = [arg for arg in typing.get_args(kind) if arg is not type(None)]
        if value is None:
            return None
        return _convert(value, options[0], where)
    if dataclasses.is_dataclass(kind):
        return value if isinstance(value, kind) else typed(kind, value, where)
    if origin is tuple:
        item = typing.get_args(kind)[0]
        return tuple(_convert(v, item, where) for v in value)
    if origin is dict:
        _, item = typing.get_args(kind)
        return {str(k): _convert(v, item, where) for k, v in value.items()}
    if kind in (int, float, str, bool):
        return kind(value)
    raise TypeError(f"{where}: no conversion to {kind!r}")


def typed(cls: type[T], values: Mapping[str, Any], where: str = "config") -> T:
    """The dataclass ``cls`` from a validated config mapping: one field per key of the same
    name (a field's ``metadata["key"]`` names another key), each converted to its annotated
    type. Keys the dataclass has no field for are ignored; a missing key is a KeyError naming
    it. Defaults live in the schema; a dataclass default (only ``None``, for an optional key)
    serves code that builds the dataclass directly."""
    hints = typing.get_type_hints(cls)
    kwargs = {}
    for item in dataclasses.fields(cls):
        key = item.metadata.get("key", item.name)
        if key not in values:
            raise KeyError(f"{where}.{key} is not set")
        kwargs[item.name] = _convert(values[key], hints[item.name], f"{where}.{key}")
    return cls(**kwargs)


def schema_defaults(schema_path: str | Path | None = None) -> dict[str, Any]:
    """The configuration with every key at its schema default (the one place defaults live)."""
    return copy.deepcopy(_schema_defaults(str(schema_path) if schema_path else None))


@functools.cache
def _schema_defaults(schema_path: str | None) -> dict[str, Any]:
    return resolve({}, load_schema(schema_path))


def _schema_rows(schema: Mapping[str, Any], prefix: str = "") -> list[tuple[str, str, str, str]]:
    rows = []
    for key, sub in schema.get("properties", {}).items():
        name = f"{prefix}{key}"
        if sub.get("type") == "object" and "properties" in sub:
            rows.extend(_schema_rows(sub, f"{name}."))
            continue
        kind = sub.get("type", "")
        kind = " or ".join(kind) if isinstance(kind, list) else kind
        if kind == "integer" and "maximum" in sub:  # a count bounded: memory, disk, time
            kind += f", {sub.get('minimum', 0):,} to {sub['maximum']:,}"
        default = json.dumps(sub["default"]) if "default" in sub else ""
        description = " ".join(str(sub.get("description", "")).split())
        rows.append((name, kind, default, description))
    return rows


def schema_table(schema: Mapping[str, Any]) -> str:
    """Every configuration key as a Markdown table (key, type, default, meaning), generated
    from the schema so that the documentation cannot drift from it."""
    lines = [
        "# Configuration keys",
        "",
        "Generated from `workflow/schemas/config.schema.yaml` by",
        "`.venv/bin/flynn config --markdown > docs/configuration.md`; a test checks it is current.",
        "",
        "| key | type | default | meaning |",
        "|---|---|---|---|",
    ]
    for name, kind, default, description in _schema_rows(schema):
        cells = [f"`{name}`", kind, f"`{default}`" if default else "", description]
        lines.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class SyntheticConfig:
    """Size of the synthetic FAFB-format connectome."""

    n_neurons: int
    mean_out_degree: float
    min_synapses: int
    seed: int
    # Port populations; None scales FlyWire v783's own counts to n_neurons.
    eye_columns: tuple[int, int] | None = None  # columns of the (left, right) eye
    jo_neurons: int | None = None  # Johnston's-organ wind/gravity neurons
    anterior_bristles: tuple[int, int] | None = None  # anterior head bristles (left, right)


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
    """Labels that select the port populations (``connectome.ports``)."""

    eye_types: tuple[str, ...]
    jo_sub_class: str
    jo_type_prefixes: tuple[str, ...]
    jo_include_untyped: bool
    bristle_sub_class: str
    bristle_types: tuple[str, ...]
    descending_super_class: str


@dataclass(frozen=True)
class PrepareConfig:
    """How the FAFB tables become the weight matrix, leak classes and ports."""

    source: str
    min_synapses: int
    spectral_radius: float
    ports: PortsConfig
    connections_file: str
    allow_count_mismatch: bool
    seed: int
    clustering_nodes: int
    path_sources: int


@dataclass(frozen=True)
class SmallWorldConfig:
    """Settings of the Watts-Strogatz control wiring (SmallWorldNet)."""

    rewire_p: float
    louvain_resolution: float
    restarts: int
    seed: int
    spectral_radius: float
    clustering_nodes: int
    path_sources: int


def _control_wiring_values(config: Mapping[str, Any], name: str) -> dict[str, Any]:
    """``connectome.<name>`` of a control wiring built from the fly's, with what every such
    wiring shares: the seed, the spectral-radius target and the graph-figure sampling."""
    section = config["connectome"]
    return {
        **section[name],
        **section["graph_metrics"],
        "spectral_radius": section["spectral_radius"],
        "seed": config["seed"],
    }


def smallworld_config(config: Mapping[str, Any]) -> SmallWorldConfig:
    """Typed view of ``connectome.smallworld`` (plus the seed and shared scaling/metrics)."""
    values = _control_wiring_values(config, "smallworld")
    return typed(SmallWorldConfig, values, "connectome.smallworld")


@dataclass(frozen=True)
class RewiredConfig:
    """Settings of the degree-preserving rewired fly wiring (the control model ``rewired``)."""

    swaps_per_edge: float
    seed: int
    spectral_radius: float
    clustering_nodes: int
    path_sources: int


def rewired_config(config: Mapping[str, Any]) -> RewiredConfig:
    """Typed view of ``connectome.rewired`` (plus the seed and shared scaling/metrics)."""
    return typed(RewiredConfig, _control_wiring_values(config, "rewired"), "connectome.rewired")


def synthetic_config(config: Mapping[str, Any]) -> SyntheticConfig:
    """Typed view of ``connectome.synthetic`` (plus the thresholds and seed it needs)."""
    section = config["connectome"]
    values = {
        **section["synthetic"],
        "min_synapses": section["min_synapses"],
        "seed": config["seed"],
    }
    return typed(SyntheticConfig, values, "connectome.synthetic")


def flywire_config(config: Mapping[str, Any]) -> FlywireConfig:
    """Typed view of ``connectome.flywire``."""
    return typed(FlywireConfig, config["connectome"]["flywire"], "connectome.flywire")


def ports_config(ports: Mapping[str, Any]) -> PortsConfig:
    """Typed view of ``connectome.ports``."""
    return typed(PortsConfig, ports, "connectome.ports")


def prepare_config(config: Mapping[str, Any]) -> PrepareConfig:
    """Typed view of what ``prepare_connectome`` needs."""
    section = config["connectome"]
    flywire = section["source"] == "flywire"
    values = {
        **section,
        **section["graph_metrics"],
        "connections_file": (
            section["flywire"]["connections_file"] if flywire else "connections.csv.gz"
        ),
        "allow_count_mismatch": section["flywire"]["allow_count_mismatch"],
        "seed": config["seed"],
    }
    return typed(PrepareConfig, values, "connectome")
