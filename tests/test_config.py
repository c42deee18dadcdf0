import json
import re
from pathlib import Path

import pytest
import yaml

from flynn import config as cfg
from flynn.errors import ConfigError

REPO = Path(__file__).resolve().parents[1]


def _walk(schema, path=""):
    for key, sub in schema.get("properties", {}).items():
        yield f"{path}{key}", sub
        yield from _walk(sub, f"{path}{key}.")


def test_every_schema_key_has_type_default_and_description(schema):
    keys = list(_walk(schema))
    assert len(keys) > 15
    for name, sub in keys:
        assert "type" in sub, name
        assert "default" in sub, name
        assert sub.get("description", "").strip(), name
        if sub["type"] == "object" and "properties" in sub:
            assert sub.get("additionalProperties") is False, name


def test_defaults_fill_every_key(schema):
    resolved = cfg.resolve({}, schema)
    assert resolved["connectome"]["source"] == "synthetic"
    assert resolved["connectome"]["min_synapses"] == 5
    assert resolved["connectome"]["spectral_radius"] == 0.9
    assert resolved["connectome"]["ports"]["eye_types"] == ["L1", "L2", "L3"]
    assert resolved["connectome"]["flywire"]["base_url"].endswith("/fafb/783/")
    # The two model families have their own training constants.
    assert resolved["dagger"]["wired"]["unroll"] == 80
    assert resolved["dagger"]["vision"]["unroll"] == 40
    assert resolved["dagger"]["vision"]["camera_dropout"] == [0.2, 0.2, 0.2]
    # Setting one key of a family keeps the family's other defaults.
    cheap = {"dagger": {"unequal_budgets": True, "vision": {"train_steps": 5}}}
    partial = cfg.resolve(cheap, schema)["dagger"]["vision"]
    assert partial["learning_rate"] == 1e-4 and partial["ratios"]["straight"] == 0.25


def _object_nodes(schema, path=""):
    """Every object in the schema, nested properties and array items included."""
    if schema.get("type") == "object":
        yield path or "<top level>", schema
    for key, sub in schema.get("properties", {}).items():
        yield from _object_nodes(sub, f"{path}.{key}" if path else key)
    if isinstance(schema.get("items"), dict):
        yield from _object_nodes(schema["items"], f"{path}[]")


def test_every_object_default_agrees_with_its_properties_defaults(schema):
    # One source per default: an object's own default may not say something its properties'
    # defaults do not, or overriding one key would silently change the others.
    checked = 0
    for name, node in _object_nodes(schema):
        default = node.get("default")
        if not isinstance(default, dict) or "properties" not in node:
            continue
        checked += 1
        from_properties = cfg._fill_defaults({}, node)
        assert cfg._fill_defaults(default, node) == from_properties, name
    assert checked > 10


@pytest.mark.parametrize(
    ("family", "expected"),
    [
        # The authors' FLYNN ratios and their CNN ratios.
        ("wired", {"straight": 0.2, "turn": 0.25, "collision": 0.2, "pre_collision": 0.25}),
        ("vision", {"straight": 0.25, "turn": 0.25, "collision": 0.2, "pre_collision": 0.2}),
    ],
)
def test_overriding_one_ratio_keeps_the_families_other_ratios(schema, family, expected):
    both = cfg.resolve({}, schema)["dagger"][family]["ratios"]
    assert both == {**expected, "start": 0.1}
    one = cfg.resolve({"dagger": {family: {"ratios": {"start": 0.3}}}}, schema)
    assert one["dagger"][family]["ratios"] == {**expected, "start": 0.3}


def test_a_connectome_camera_dropout_is_refused_in_one_line(schema):
    with pytest.raises(ConfigError) as caught:
        cfg.resolve({"dagger": {"wired": {"camera_dropout": [0.0, 0.2, 0.0]}}}, schema)
    assert str(caught.value) == (
        "config key 'dagger.wired.camera_dropout': [0.0, 0.2, 0.0] (the connectome models "
        "train without camera dropout; expected [0.0, 0.0, 0.0])"
    )


def test_a_models_own_training_runs_keep_the_order_and_first_of_every_models(schema):
    resolved = cfg.resolve(
        {"dagger": {"training_seeds": [3, 1, 2], "model_training_seeds": {"mobilenet": [2, 3]}}},
        schema,
    )
    assert cfg.training_seeds_of(resolved, "mobilenet") == (3, 2)
    assert cfg.training_seeds_of(resolved, "flynn") == (3, 1, 2)
    # A variant is trained as its base, its runs included, unless it has its own entry.
    assert cfg.training_seeds_of(resolved, "mobilenet-nodrop") == (3, 2)
    own = cfg.merge(resolved, {"dagger": {"model_training_seeds": {"mobilenet-nodrop": [1]}}})
    assert cfg.training_seeds_of(own, "mobilenet-nodrop") == (1,)
    # An entry of a model the run does not train is no error: a preset's runs stay valid for
    # an overlay that trains fewer models.
    fewer = {"models": ["flynn"], "model_training_seeds": {"mobilenet": [0]}}
    assert cfg.training_seeds_of(cfg.resolve({"dagger": fewer}, schema), "flynn") == (0,)


@pytest.mark.parametrize(
    ("override", "message"),
    [
        (
            {"dagger": {"training_seeds": [0, 1], "model_training_seeds": {"mobilenet": [2]}}},
            "config key 'dagger.model_training_seeds.mobilenet': [2] not among "
            "dagger.training_seeds [0, 1] (expected a subset)",
        ),
        (
            {"dagger": {"training_seeds": [0, 1], "model_training_seeds": {"mobilenet": [1]}}},
            "config key 'dagger.model_training_seeds.mobilenet': [1] leaves out run 0, the first "
            "of dagger.training_seeds (expected it kept: the figures and films show it)",
        ),
        (
            {
                "dagger": {"training_seeds": [0, 1], "model_training_seeds": {"flynn": [0]}},
                "connectome": {"nulls": [{"family": "rewired", "draws": 1, "training_seeds": [1]}]},
            },
            "config keys 'connectome.nulls.0.training_seeds' and 'dagger.training_seeds': [1] not "
            "among FLYNN's training runs [0]",
        ),
        (
            {
                "evaluation": {
                    "conditions": ["checker"],
                    "state_conditions": ["checker"],
                    "film_conditions": {"flynn": ["blind"]},
                }
            },
            "config keys 'evaluation.film_conditions.flynn' and 'evaluation.conditions': blind "
            "not evaluated (expected a subset of evaluation.conditions)",
        ),
    ],
)
def test_a_models_runs_or_films_outside_the_runs_configured_are_refused_in_one_line(
    schema, override, message
):
    with pytest.raises(ConfigError) as caught:
        cfg.resolve(override, schema)
    assert message in str(caught.value) and "\n" not in str(caught.value)


def test_unequal_training_budgets_are_refused_unless_the_preset_allows_them(schema):
    unequal = {"dagger": {"wired": {"train_steps": 160}, "vision": {"batch_chunks": 8}}}
    with pytest.raises(ConfigError) as caught:
        cfg.resolve(unequal, schema)
    assert str(caught.value) == (
        "config keys 'dagger.<family>.train_steps' and 'dagger.<family>.batch_chunks': the "
        "models train on different numbers of chunks per iteration (wired 160 x 16 = "
        "2,560, vision 40 x 8 = 320); expected the same train_steps x batch_chunks for every "
        "family, or dagger.unequal_budgets: true"
    )
    allowed = cfg.resolve({"dagger": {**unequal["dagger"], "unequal_budgets": True}}, schema)
    budgets = {f: cfg.training_budget(allowed["dagger"], f) for f in ("wired", "vision")}
    assert budgets == {"wired": 2560, "vision": 320}
    # The budget is the product: 80 x 16 and 160 x 8 are the same training.
    same = {
        "dagger": {
            "wired": {"train_steps": 80},
            "vision": {"train_steps": 160, "batch_chunks": 8},
        }
    }
    assert not cfg.resolve(same, schema)["dagger"]["unequal_budgets"]
    # A run of one family's models only has nothing to compare.
    alone = {"dagger": {**unequal["dagger"], "models": ["flynn", "smallworld"]}}
    assert cfg.resolve(alone, schema)["dagger"]["models"] == ["flynn", "smallworld"]


@pytest.mark.parametrize(
    ("overlays", "budget"),
    [((), 640), (("config/tiny.yaml",), 12), (("config/paper.yaml",), 300 * 128),
     (("config/paper.yaml", "config/paper-size.yaml"), 1 * 128)],
)  # fmt: skip
def test_each_preset_trains_its_models_alike(overlays, budget):
    # As a user runs it: config.yaml, then the preset's overlays. The default's 640 is the
    # learning curves' choice (docs/reference/benchmarks/learning-curves.json).
    resolved = cfg.load(REPO / "config.yaml", *(REPO / o for o in overlays))
    dagger = resolved["dagger"]
    budgets = {f: cfg.training_budget(dagger, f) for f in ("wired", "vision")}
    assert dagger["unequal_budgets"] is False
    assert budgets == {"wired": budget, "vision": budget}


def test_the_default_budget_is_the_one_the_published_learning_curves_chose():
    record = json.loads((REPO / "docs/reference/benchmarks/learning-curves.json").read_text())
    resolved = cfg.load(REPO / "config.yaml")
    assert cfg.training_budget(resolved["dagger"], "wired") == record["choice"]["budget"]


def test_config_yaml_holds_only_what_differs_from_the_schema(schema):
    defaults = cfg.resolve({}, schema)
    restated = []

    def walk(user, default, prefix):
        for key, value in user.items():
            if isinstance(value, dict):
                walk(value, default[key], f"{prefix}{key}.")
            elif default[key] == value:
                restated.append(f"{prefix}{key}")

    walk(cfg.load_yaml(REPO / "config.yaml"), defaults, "")
    assert not restated, f"config.yaml restates schema defaults: {restated}"


def test_resolve_does_not_mutate_its_input(schema):
    raw = {"connectome": {"synthetic": {"n_neurons": 800}}}
    cfg.resolve(raw, schema)
    assert raw == {"connectome": {"synthetic": {"n_neurons": 800}}}


def _arrays(schema, path=""):
    """(key, array schema) of every list in the schema, list items' own lists included."""
    for key, sub in schema.get("properties", {}).items():
        if sub.get("type") == "array":
            yield f"{path}{key}", sub
            yield from _arrays(sub.get("items", {}), f"{path}{key}[].")
        yield from _arrays(sub, f"{path}{key}.")


# Lists of values, where a repeat means something (a schedule, widths, probabilities).
VALUE_LISTS = {
    "models.wired.readout_hidden",
    "dagger.beta",
    "dagger.noise",
    "dagger.wired.camera_dropout",
    "dagger.vision.camera_dropout",
}


def test_every_list_that_names_things_holds_each_once(schema):
    # Names (models, conditions, cell types) and seeds: a repeat would run jobs twice or count
    # a population twice, so the schema refuses it before any job runs.
    arrays = dict(_arrays(schema))
    assert set(arrays) >= VALUE_LISTS
    # connectome.nulls holds objects: a family listed twice is its own cross-key error.
    naming = {key: sub for key, sub in arrays.items() if key not in VALUE_LISTS}
    assert naming.pop("connectome.nulls")["items"]["type"] == "object"
    assert {"dagger.models", "evaluation.conditions", "connectome.ports.eye_types"} <= set(naming)
    assert [key for key, sub in naming.items() if not sub.get("uniqueItems")] == []


@pytest.mark.parametrize(
    ("override", "message"),
    [
        (
            {"dagger": {"models": ["flynn", "flynn", "mobilenet"]}},
            "config key 'dagger.models': \"flynn\" is listed more than once in "
            '["flynn", "flynn", "mobilenet"] (each entry names one thing: list it once)',
        ),
        (
            {"connectome": {"ports": {"bristle_types": ["BM_Ant", "BM_Fr", "BM_Ant"]}}},
            "config key 'connectome.ports.bristle_types': \"BM_Ant\" is listed more than once",
        ),
        (
            {"dagger": {"training_seeds": [0, 1, 0]}},
            "config key 'dagger.training_seeds': 0 is listed more than once in [0, 1, 0]",
        ),
    ],
)
def test_a_repeated_name_is_refused_in_one_line(schema, override, message):
    with pytest.raises(ConfigError) as error:
        cfg.resolve(override, schema)
    assert message in str(error.value) and "\n" not in str(error.value)


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ({"connectome": {"sourc": "flywire"}}, "config key 'connectome.sourc': unknown key"),
        ({"colour": 3}, "config key 'colour': unknown key"),
        (
            {"connectome": {"source": "zenodo"}},
            "config key 'connectome.source': expected one of [synthetic, flywire]",
        ),
        (
            {"connectome": {"synthetic": {"n_neurons": "many"}}},
            "config key 'connectome.synthetic.n_neurons': expected integer",
        ),
        (
            {"connectome": {"synthetic": {"n_neurons": 10}}},
            "config key 'connectome.synthetic.n_neurons': expected minimum 500",
        ),
        ({"seed": -1}, "config key 'seed': expected minimum 0"),
        (
            {"connectome": {"flywire": {"base_url": "storage/no-slash"}}},
            "config key 'connectome.flywire.base_url'",
        ),
        (
            {"connectome": {"flywire": {"sha256": {"a.csv.gz": "xyz"}}}},
            "config key 'connectome.flywire.sha256.a.csv.gz'",
        ),
    ],
)
def test_bad_keys_and_values_name_the_key(schema, override, message):
    with pytest.raises(ConfigError) as error:
        cfg.resolve(override, schema)
    text = str(error.value)
    assert message in text
    assert "\n" not in text


@pytest.mark.parametrize(
    "presets",
    [
        ("config/tiny.yaml",),
        ("config/paper.yaml",),
        ("config/paper.yaml", "config/paper-size.yaml"),
    ],
)
def test_presets_validate_on_top_of_the_default(presets):
    resolved = cfg.load(
        REPO / "config.yaml",
        *(REPO / preset for preset in presets),
        schema_path=REPO / cfg.SCHEMA_RELATIVE_PATH,
    )
    assert resolved["preset"] == Path(presets[-1]).stem


def test_paper_preset_uses_flywire():
    resolved = cfg.load(REPO / "config.yaml", REPO / "config/paper.yaml")
    assert resolved["connectome"]["source"] == "flywire"
    assert cfg.prepare_config(resolved).connections_file == "connections_princeton.csv.gz"
    assert cfg.prepare_config(resolved).allow_count_mismatch is False


def test_merge_is_deep_and_override_wins():
    merged = cfg.merge({"a": {"b": 1, "c": 2}, "d": 1}, {"a": {"b": 5}})
    assert merged == {"a": {"b": 5, "c": 2}, "d": 1}


def test_load_reports_missing_and_malformed_files(tmp_path):
    with pytest.raises(ConfigError, match="file not found"):
        cfg.load(tmp_path / "nope.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("connectome: [unclosed\n")
    with pytest.raises(ConfigError, match=r"bad.yaml: line \d+ not valid YAML"):
        cfg.load(bad)
    listing = tmp_path / "list.yaml"
    listing.write_text(yaml.safe_dump([1, 2]))
    with pytest.raises(ConfigError, match="expected a mapping"):
        cfg.load(listing)


def test_config_hash_is_stable_and_sensitive(schema):
    a = cfg.resolve({}, schema)
    b = cfg.resolve({}, schema)
    assert cfg.config_sha256(a) == cfg.config_sha256(b)
    c = cfg.resolve({"seed": 1}, schema)
    assert cfg.config_sha256(a) != cfg.config_sha256(c)


def test_typed_views(default_config):
    synthetic = cfg.synthetic_config(default_config)
    assert synthetic.n_neurons == default_config["connectome"]["synthetic"]["n_neurons"]
    assert synthetic.min_synapses == 5
    prepare = cfg.prepare_config(default_config)
    assert prepare.source == "synthetic" and prepare.connections_file == "connections.csv.gz"
    assert prepare.ports.jo_type_prefixes == ("JO-C", "JO-E")
    flywire = cfg.flywire_config(default_config)
    assert flywire.retries == 5


def test_strings_from_the_command_line_are_read_by_the_schema_type(schema):
    # What Snakemake hands over for --config 'dagger={iterations: 1, beta: [0.5, 0.2]}'.
    resolved = cfg.resolve(
        {
            "dagger": {
                "iterations": "1",
                "beta": ["0.5", "0.2"],
                "vision": {"train_steps": "null"},
            },
            "evaluation": {
                "confidence": "0.9",
                "conditions": "[checker, left_eye, right_eye, blind]",
            },
            # A string key stays a string, even when it looks like a number.
            "connectome": {"flywire": {"sha256": {"x.csv.gz": "1" * 64}}},
        },
        schema,
    )
    assert resolved["dagger"]["iterations"] == 1
    assert resolved["dagger"]["beta"] == [0.5, 0.2]
    assert resolved["dagger"]["vision"]["train_steps"] is None
    assert resolved["evaluation"]["confidence"] == 0.9
    assert resolved["evaluation"]["conditions"] == ["checker", "left_eye", "right_eye", "blind"]
    assert resolved["connectome"]["flywire"]["sha256"]["x.csv.gz"] == "1" * 64
    with pytest.raises(
        ConfigError, match=r"config key 'dagger.iterations': expected integer, got \"one\""
    ):
        cfg.resolve({"dagger": {"iterations": "one"}}, schema)


@pytest.mark.parametrize(
    ("override", "message"),
    [
        (
            {"dagger": {"shards": 30, "episodes_per_iteration": 24}},
            r"'dagger.shards' and 'dagger.episodes_per_iteration': 30 shards of 24 .* at most 24",
        ),
        (
            {"dagger": {"shards": 6, "episodes_per_iteration": 10}},
            r"'dagger.shards' and 'dagger.episodes_per_iteration': 6 shards of 10 .* at most 5",
        ),
        (
            {"evaluation": {"shards": 4, "episodes": 3}},
            r"'evaluation.shards' and 'evaluation.episodes'",
        ),
        (
            {"evaluation": {"conditions": ["checker"], "state_conditions": ["checker", "blind"]}},
            r"'evaluation.state_conditions' and 'evaluation.conditions': blind not evaluated",
        ),
        (
            {"dagger": {"noise_hold_steps": 70, "noise_period_steps": 60}},
            r"'dagger.noise_hold_steps' and 'dagger.noise_period_steps'",
        ),
        (
            {"dagger": {"accumulation": 3, "batch_chunks": 16}},
            r"'dagger.accumulation' and 'dagger.batch_chunks': 16 chunks",
        ),
        (
            {"dagger": {"accumulation": 2, "vision": {"batch_chunks": 9}}},
            r"'dagger.accumulation' and 'dagger.vision.batch_chunks': 9 chunks",
        ),
    ],
)
def test_keys_that_must_agree_fail_at_config_time_naming_both(schema, override, message):
    with pytest.raises(ConfigError, match=message) as caught:
        cfg.resolve(override, schema)
    assert "\n" not in str(caught.value)


def test_the_configuration_reference_is_generated_from_the_schema():
    # Regenerate with: .venv/bin/flynn config --markdown > docs/configuration.md
    expected = cfg.schema_table(cfg.load_schema())
    assert (REPO / "docs/configuration.md").read_text() == expected
    assert "`connectome.smallworld.louvain_resolution` | number | `1.0`" in expected


def test_the_readme_table_states_the_schema_defaults():
    # The table of the main keys lives in docs/configuration-guide.md (the README links it).
    defaults = cfg.schema_defaults()
    guide = (REPO / "docs/configuration-guide.md").read_text()
    rows = re.findall(r"^\| `([a-z_.]+)` \| ([^|]+) \|", guide, re.M)
    checked = 0
    for key, stated in rows:
        value = defaults
        for part in key.split("."):
            value = value[part]  # a key the schema does not have is a KeyError
        stated = stated.strip().strip("`")
        if isinstance(value, (int, float, str)) and not stated.startswith("Codex"):
            assert stated == str(value), key
            checked += 1
    assert checked >= 8


def test_an_overlay_with_the_old_family_section_name_is_told_its_new_name(schema):
    with pytest.raises(ConfigError) as error:
        cfg.resolve({"dagger": {"connectome": {"train_steps": 3}}}, schema)
    assert str(error.value) == (
        "config key 'dagger.connectome': unknown key (renamed dagger.wired: the model family of "
        "FLYNN, SmallWorldNet and the rewired fly; 'connectome' is the wiring stage only)"
    )


def _bounded_counts(schema, prefix=""):
    """Every integer key of the schema with a maximum, as (dotted key, maximum)."""
    for key, sub in schema.get("properties", {}).items():
        name = f"{prefix}{key}"
        if sub.get("type") == "object":
            yield from _bounded_counts(sub, f"{name}.")
        elif sub.get("type") == "integer" and "maximum" in sub:
            yield name, sub["maximum"]


def test_a_count_that_would_exhaust_memory_is_refused_in_one_line(tmp_path):
    huge = tmp_path / "huge.yaml"
    huge.write_text("evaluation:\n  episodes: 1000000000\n")
    with pytest.raises(ConfigError) as error:
        cfg.load(REPO / "config.yaml", huge)
    assert str(error.value) == (
        "config key 'evaluation.episodes': expected maximum 100000, got 1000000000"
    )
    draws = tmp_path / "draws.yaml"
    draws.write_text("connectome:\n  nulls:\n    - {family: rewired, draws: 100000}\n")
    with pytest.raises(ConfigError, match=r"connectome\.nulls.*expected maximum 1000"):
        cfg.load(REPO / "config.yaml", draws)


def test_the_count_bounds_leave_the_paper_preset_ten_times_its_counts():
    schema = cfg.load_schema()
    paper = cfg.load(REPO / "config.yaml", REPO / "config/paper.yaml")
    bounded = dict(_bounded_counts(schema))
    for key in ("evaluation.episodes", "dagger.episodes_per_iteration", "dagger.buffer_capacity"):
        assert key in bounded
    for key, maximum in bounded.items():
        value = paper
        for part in key.split("."):
            value = value[part]
        # dagger.iterations had its bound (8) before the counts got theirs: the paper's 4 fit.
        if value is not None and key != "dagger.iterations":
            assert 10 * value <= maximum, key
