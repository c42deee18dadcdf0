"""The roster is the one list of models: what reads it agrees with it, and the YAML files that
cannot read it (the schema's model lists, the protocol's per-model keys) are held to it."""

import pytest

from flynn import config as config_module
from flynn import protocol, roster
from flynn.analysis import pca, results, runs, table
from flynn.errors import FlynnError

from .conftest import REPO

# The DAgger settings every model trains with, which the protocol fixes for each model it covers.
PER_MODEL_FIELDS = {
    "train_steps",
    "batch_chunks",
    "learning_rate",
    "burn_in",
    "unroll",
    "camera_dropout",
}


def test_the_roster_keeps_the_order_that_seeds_the_weights():
    # A model's position seeds its initial weights (registry.build_policy): moving a row
    # would change every trained model, so new rows only ever go last.
    assert roster.names()[:5] == ("flynn", "smallworld", "efficientnet", "mobilenet", "rewired")
    # A variant starts from its base model's weights; every other row from its own position.
    assert [roster.index(name) for name in roster.names()] == [
        roster.names().index(model.variant_of) if model.variant_of else k
        for k, model in enumerate(roster.ROSTER)
    ]
    assert roster.index("efficientnet-nodrop") == roster.index("efficientnet")


def test_every_row_is_complete_and_consistent():
    assert len(set(roster.names())) == len(roster.ROSTER)
    assert sorted(m.table_rank for m in roster.ROSTER) == list(range(len(roster.ROSTER)))
    assert (
        len({m.label for m in roster.ROSTER})
        == len({m.colour for m in roster.ROSTER})
        == len(roster.ROSTER)
    )
    for model in roster.ROSTER:
        assert model.family in (roster.FAMILY_WIRED, roster.FAMILY_VISION)
        # A connectome model is built on a wiring and costs memory per neuron; a CNN neither.
        assert (model.wiring is not None) == model.is_wired
        assert (model.costs.train_mb_per_chunk_step is None) == model.is_wired
        assert model.macro.isalpha() and model.label and model.paper_parameters
        assert model.costs.seconds_per_iteration > 0 and model.costs.train_base_mb > 0


def test_the_lookups():
    assert roster.by_name("rewired").wiring == "rewired" and roster.family("mobilenet") == "vision"
    assert roster.wired_models() == ("flynn", "smallworld", "rewired")
    nodrop = ("efficientnet-nodrop", "mobilenet-nodrop")
    assert roster.vision_models() == ("efficientnet", "mobilenet", *nodrop)
    assert roster.by_family() == (
        "flynn", "smallworld", "rewired", "efficientnet", "mobilenet", *nodrop
    )  # fmt: skip
    assert roster.variants() == nodrop
    assert roster.base_name("mobilenet-nodrop") == "mobilenet"
    assert roster.base_name("rewired-draw1") == "rewired-draw1"
    assert roster.families() == ("wired", "vision")
    assert roster.wirings() == ("fly", "smallworld", "rewired")
    assert roster.table_order() == (
        "flynn", "efficientnet", "mobilenet", "smallworld", "rewired", *nodrop
    )  # fmt: skip
    with pytest.raises(FlynnError) as error:
        roster.by_name("resnet")
    assert str(error.value) == (
        "unknown model 'resnet' (expected one of flynn, smallworld, efficientnet, mobilenet, "
        "rewired, efficientnet-nodrop, mobilenet-nodrop, or a null draw such as rewired-draw1)"
    )
    with pytest.raises(ValueError, match="unknown model 'resnet'"):
        config_module.model_family("resnet")


def test_what_reads_the_roster_lists_every_model():
    assert roster.wired_models() == config_module.WIRED_MODELS
    assert roster.families() == config_module.FAMILIES
    assert tuple(table.MODEL_LABELS) == roster.table_order()
    assert table.MODEL_LABELS["smallworld"] == "SmallWorldNet"
    assert set(runs.MODEL_COLOURS) == set(pca.MACRO_NAMES) == set(roster.names())
    assert set(results.CONTROL_SENTENCES) == {"rewired", *roster.variants()}
    assert results.CONTROL_SENTENCES["rewired"].startswith("Rewired fly: a control beyond")


def _model_lists(schema, where=""):
    """(dotted key, the enum) of every list of model names in the schema."""
    found = []
    if isinstance(schema, dict):
        enum = schema.get("items", {}).get("enum") if schema.get("type") == "array" else None
        if enum and set(enum) & set(roster.names()):
            found.append((where, schema))
        for key, value in schema.get("properties", {}).items():
            found += _model_lists(value, f"{where}.{key}".lstrip("."))
    return found


def test_the_schemas_model_lists_are_the_roster():
    schema = config_module.load_schema(REPO / config_module.SCHEMA_RELATIVE_PATH)
    lists = dict(_model_lists(schema))
    assert set(lists) == {"dagger.models", "analysis.models"}
    for key, entry in lists.items():
        enum = entry["items"]["enum"]
        assert sorted(enum) == sorted(roster.names()), f"{key}: the roster's models"
        assert len(enum) == len(set(enum)) and set(entry["default"]) <= set(enum)
    # Each family has its sections dagger.<family> and models.<family>.
    for section in ("dagger", "models"):
        properties = schema["properties"][section]["properties"]
        assert set(roster.families()) <= set(properties), section


def test_the_protocols_per_model_keys_name_roster_models():
    entries = protocol.load_protocol(REPO / protocol.PROTOCOL_RELATIVE_PATH)
    resolved = config_module.load(REPO / "config.yaml")
    covered: dict[str, set[str]] = {}
    for entry in entries:
        parts = entry.key.split(".")
        # dagger.<name>.<field> where <name> is no key of the config: a model's own setting.
        if parts[0] == "dagger" and len(parts) == 3 and parts[1] not in resolved["dagger"]:
            assert parts[1] in roster.names(), f"{entry.key}: not a model of the roster"
            covered.setdefault(parts[1], set()).add(parts[2])
    assert covered, "the protocol fixes per-model DAgger settings"
    for model, fields in covered.items():
        missing = PER_MODEL_FIELDS - fields
        assert not missing, f"protocol: dagger.{model}.{sorted(missing)[0]} missing"
    # The paper's models are all covered; a model beyond it (the rewired control) may be too.
    assert {"flynn", "smallworld", "efficientnet", "mobilenet"} <= set(covered)
