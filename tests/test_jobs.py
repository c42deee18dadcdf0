"""A job's params are its configuration: each rule's settings build from the subset its params
carry (no full config in reach), and a config change reaches exactly the jobs that read it."""

import copy
import functools
import re
from types import SimpleNamespace

import pytest
import yaml

from flynn import config as cfg
from flynn import jobs, seeding
from flynn.dagger.settings import TRAIN_SEED_BASE, dagger_settings
from flynn.evaluate.settings import evaluation_settings, shard_settings
from flynn.jobrun import rulekit
from flynn.models.registry import MODELS

from . import rule_params
from .conftest import REPO

CONDITIONS = ("checker", "realistic", "left_eye", "right_eye", "blind")


@functools.cache
def _resolved_once(overlays):
    return cfg.load(REPO / "config.yaml", *(REPO / o for o in overlays))


def _resolved(*overlays):
    return copy.deepcopy(_resolved_once(overlays))


MODEL_RULES = ("collect_dagger", "train_dagger")


TRAINING_SEEDS = (0, 1)


def _wildcards(rule, config):
    if rule == "make_null_wiring":
        return [{"null_family": d.family, "draw": d.draw} for d in cfg.null_draws(config)]
    if rule in MODEL_RULES:
        return [{"model": m, "training_seed": k} for m in MODELS for k in TRAINING_SEEDS]
    if rule in ("evaluate_policy", "film_examples"):
        return [
            {"model": m, "training_seed": k, "condition": c}
            for m in MODELS
            for k in TRAINING_SEEDS
            for c in CONDITIONS
        ]
    return [{}]


def _jobs(config):
    """(rule, wildcards) -> the job's config, as the rules declare it, for one job per
    distinct params."""
    return {
        (rule, tuple(sorted(w.items()))): rule_params.job_config(config, rule, w)
        for rule in rule_params.DECLARATIONS
        for w in _wildcards(rule, config)
    }


def test_every_rule_names_what_its_jobs_read():
    # What each adapter reads of it is checked on the tiny run's jobs themselves
    # (tests/test_tiny_run.py: every job runs on a recording configuration).
    text = "".join(p.read_text() for p in (REPO / "workflow/rules").glob("*.smk"))
    declared = set(re.findall(r"^rule (\w+):", text, flags=re.MULTILINE))
    assert set(rule_params.DECLARATIONS) == declared - {"all"}
    assert rule_params.rules_of_wildcards() == {
        *MODEL_RULES,
        "evaluate_policy",
        "film_examples",
        "make_null_wiring",
    }
    keys = rule_params.DECLARATIONS["make_smallworld"]
    assert keys == (
        "seed",
        "connectome.smallworld",
        "connectome.spectral_radius",
        "connectome.graph_metrics",
    )
    assert set(jobs.EVALUATION_PROTOCOL) <= set(rule_params.DECLARATIONS["make_table1"])


def test_a_rule_declaration_the_tests_cannot_read_is_an_error(tmp_path, monkeypatch):
    (tmp_path / "x.smk").write_text(
        'rule odd:\n    params:\n        config=job_config(KEYS),\n    script:\n        "x.py"\n'
    )
    monkeypatch.setattr(rule_params, "RULES", tmp_path)
    with pytest.raises(ValueError, match="rule odd: job_config takes strings"):
        rule_params.declarations()


@pytest.mark.parametrize("preset", [(), ("config/tiny.yaml",), ("config/paper.yaml",)])
def test_the_typed_settings_build_from_a_job_config_and_note_what_they_read(preset):
    config = _resolved(*preset)
    wildcards = {"model": "flynn", "training_seed": 1, "condition": "blind"}
    recording = jobs.RecordingConfig(rule_params.job_config(config, "train_dagger", wildcards))
    settings = dagger_settings(recording, "flynn")
    assert settings.training_seed == 1 and settings.train.ratios["pre_collision"] == 0.25
    # The family's section is read key by key; the other family's is not there at all.
    assert "dagger.wired.ratios.pre_collision" in recording.reads
    assert not any(key.startswith("dagger.vision") for key in recording.reads)
    plain = rule_params.job_config(config, "evaluate_policy", wildcards)
    evaluation = jobs.RecordingConfig(plain)
    shard_settings(evaluation, "blind", 10)
    assert "evaluation.max_steps" in evaluation.reads
    assert jobs.leaf_keys(plain) >= evaluation.reads


def test_a_recording_config_notes_leaves_read_by_key_get_items_and_unpacking():
    plain = {"a": {"b": 1, "c": [2]}, "d": 3, "e": {"f": 4}, "g": 5}
    recording = jobs.RecordingConfig(plain)
    assert {**recording["a"]} == {"b": 1, "c": [2]}
    assert recording.get("d") == 3 and recording.get("missing", 7) == 7
    assert [value for _, value in recording["e"].items()] == [4]
    assert recording.reads == {"a.b", "a.c", "d", "e.f"}
    assert jobs.leaf_keys(plain) - recording.reads == {"g"}


def test_a_missing_key_is_a_key_error_naming_it():
    config = _resolved()
    del config["connectome"]["graph_metrics"]
    with pytest.raises(KeyError, match=r"connectome\.graph_metrics"):
        rule_params.job_config(config, "prepare_connectome")


def _changed_jobs(overlay, *overlays):
    """The jobs of the run (``overlays`` on config.yaml) whose params ``overlay`` changes, and
    the jobs it adds."""
    before = _jobs(_resolved(*overlays))
    after = _jobs(cfg.resolve(cfg.merge(_resolved(*overlays), overlay)))
    return {
        (rule, dict(w).get("model") or dict(w).get("null_family"), dict(w).get("condition"))
        for (rule, w), v in after.items()
        if before.get((rule, w)) != v
    }


def _rules(changed):
    return {rule for rule, _, _ in changed}


def test_graph_metrics_reruns_the_three_wirings_and_nothing_else():
    changed = _changed_jobs({"connectome": {"graph_metrics": {"path_sources": 7}}})
    assert _rules(changed) == {"prepare_connectome", "make_smallworld", "make_rewired"}
    swaps = _changed_jobs({"connectome": {"rewired": {"swaps_per_edge": 2}}})
    assert _rules(swaps) == {"make_rewired"}


def test_a_family_key_reruns_that_familys_models_only():
    connectome = _changed_jobs({"dagger": {"wired": {"learning_rate": 0.002}}})
    assert changed_models(connectome) == {"flynn", "smallworld", "rewired"}
    assert _rules(connectome) == {"collect_dagger", "train_dagger"}
    vision = _changed_jobs({"models": {"vision": {"gru_hidden": 64}}})
    # The CNNs trained without camera dropout are CNNs too.
    assert changed_models(vision) == {
        "efficientnet", "mobilenet", "efficientnet-nodrop", "mobilenet-nodrop"
    }  # fmt: skip
    assert _rules(vision) == {"collect_dagger", "train_dagger", "evaluate_policy", "film_examples"}


def changed_models(changed):
    return {model for _, model, _ in changed}


def test_evaluation_keys_rerun_episodes_or_statistics_not_both():
    episodes = _changed_jobs({"evaluation": {"max_steps": 500}})
    assert _rules(episodes) == {
        "evaluate_policy",
        "film_examples",
        "make_table1",
        "plot_trajectories",
        "plot_aggregate",
        "compare_nulls",
    }
    # The variants' table reads only the confidence and significance of the statistics.
    significance = _changed_jobs({"evaluation": {"significance": 0.01}})
    assert "make_controls" in _rules(significance)
    statistics = _changed_jobs({"evaluation": {"bootstrap_samples": 999}})
    assert _rules(statistics) == {
        "make_table1",
        "plot_trajectories",
        "plot_aggregate",
        "compare_nulls",
    }
    # Keeping the states of one more condition changes that condition's jobs only.
    config = _resolved()
    kept = [*config["evaluation"]["state_conditions"], "realistic"]
    more = cfg.merge(config, {"evaluation": {"state_conditions": kept}})
    before, after = evaluation_settings(config), evaluation_settings(more)
    strides = {c: (before.state_stride_for(c), after.state_stride_for(c)) for c in CONDITIONS}
    assert [c for c, (a, b) in strides.items() if a != b] == ["realistic"]
    assert _rules(_changed_jobs({"evaluation": {"connectome_gpus": 1}})) == set()


def test_an_analysis_key_reruns_the_pca_only():
    assert _rules(_changed_jobs({"analysis": {"components": 5}})) == {"analyse_pca"}
    # Which models are analysed is the DAG's business (targets), not a job's configuration.
    assert _rules(_changed_jobs({"analysis": {"models": ["flynn"]}})) == set()


def test_the_numerical_mode_reruns_every_job():
    # Which CPU kernels a job may use changes its numbers, whatever the job computes.
    before = _jobs(_resolved())
    changed = _changed_jobs({"reproducibility": "native"})
    assert len(changed) == len(
        {(rule, dict(w).get("model"), dict(w).get("condition")) for rule, w in before}
    )
    assert _rules(changed) == {rule for rule, _ in before}


def test_the_seed_reaches_every_job_that_draws_random_numbers():
    changed = _rules(_changed_jobs({"seed": 3}))
    assert changed == {
        "make_synthetic",
        "prepare_connectome",
        "make_smallworld",
        "make_rewired",
        "collect_dagger",
        "train_dagger",
        "evaluate_policy",
        "film_examples",
        "make_table1",
        "plot_trajectories",
        "plot_aggregate",
        "analyse_pca",
        "compare_nulls",
    }


def test_a_null_familys_seed_and_draws_reach_its_draws_and_the_comparison_only():
    nulls = _resolved("config/nulls.yaml")["connectome"]["nulls"]
    # The run's seed leaves the null wirings alone: each family has its own.
    assert "make_null_wiring" not in _rules(_changed_jobs({"seed": 3}, "config/nulls.yaml"))
    reseeded = [{**nulls[0], "seed": 9}, *nulls[1:]]
    changed = _changed_jobs({"connectome": {"nulls": reseeded}}, "config/nulls.yaml")
    assert {(rule, family) for rule, family, _ in changed} == {
        ("make_null_wiring", "rewired"),
        ("compare_nulls", None),
    }
    # A sixth draw of one family: its wiring and the comparison (its model jobs are new
    # wildcards of the model rules, with FLYNN's params).
    more = [{**nulls[1], "draws": 6}, nulls[0], nulls[2]]
    changed = _changed_jobs({"connectome": {"nulls": more}}, "config/nulls.yaml")
    assert changed == {("make_null_wiring", "weight_shuffle", None), ("compare_nulls", None, None)}


def test_the_spread_preset_trains_run_0_as_the_default_run_does():
    # config/spread.yaml: FLYNN and EfficientNet three times; run 0's jobs are the default's
    # but for the labels preset and run (every job records them; a named run's reuse check
    # leaves them out, so it reads run 0 from the default run).
    spread = _jobs({**_resolved("config/spread.yaml"), "preset": "default", "run": ""})
    default = _jobs(_resolved())
    for rule in (*MODEL_RULES, "evaluate_policy"):
        for model in ("flynn", "efficientnet"):
            keys = [k for k in default if k[0] == rule and ("model", model) in k[1]]
            run0 = [k for k in keys if ("training_seed", 0) in k[1]]
            assert run0 and all(spread[k] == default[k] for k in run0), rule


def test_a_new_training_run_reruns_no_existing_job_and_runs_differ():
    # Adding run 2 to the list changes the configuration of no job of runs 0 and 1.
    assert _changed_jobs({"dagger": {"training_seeds": [0, 1, 2]}}) == set()
    config = _jobs(_resolved())
    for rule in MODEL_RULES:
        first, second = (
            config[(rule, (("model", "flynn"), ("training_seed", k)))] for k in TRAINING_SEEDS
        )
        assert (first["training_seed"], second["training_seed"]) == (0, 1)
        assert {**first, "training_seed": 1} == second
        settings = [dagger_settings(c, "flynn") for c in (first, second)]
        assert settings[0].shard_episodes(1, 0) != settings[1].shard_episodes(1, 0)
        assert settings[0].validation_seeds() == settings[1].validation_seeds()
    # Every run is evaluated on the same episodes: only the label differs.
    evaluate = [
        config[
            ("evaluate_policy", (("condition", "blind"), ("model", "flynn"), ("training_seed", k)))
        ]
        for k in TRAINING_SEEDS
    ]
    assert {**evaluate[0], "training_seed": 1} == evaluate[1]
    shards = [shard_settings(c, "blind", 10).shard_seeds(0) for c in evaluate]
    assert shards[0] == shards[1]
    # Within a run every model collects on the same layouts; run 0 keeps the plain stream.
    layouts = seeding.derived_seed(0, "dagger/layouts", 1, 0) % TRAIN_SEED_BASE
    assert settings[0].shard_episodes(1, 0)[0] == TRAIN_SEED_BASE + layouts
    cnn = config[("collect_dagger", (("model", "mobilenet"), ("training_seed", 0)))]
    assert dagger_settings(cnn, "mobilenet").shard_episodes(1, 0) == settings[0].shard_episodes(
        1, 0
    )


def test_rulekit_hands_the_script_its_params_config_not_snakemakes():
    full = _resolved()
    subset = rule_params.job_config(full, "make_smallworld")
    smk = SimpleNamespace(
        rule="make_smallworld",
        input=[],
        output=[],
        params=SimpleNamespace(items=lambda: [("config", subset)]),
        wildcards={},
        log=[],
        threads=1,
        config=full,
    )
    job = rulekit.job_from_snakemake(smk)
    assert job.config == subset and "dagger" not in job.config


def test_profiles_name_rules_that_exist():
    text = "".join(p.read_text() for p in (REPO / "workflow/rules").glob("*.smk"))
    rules = set(re.findall(r"^rule (\w+):", text, flags=re.MULTILINE))
    for profile in (REPO / "profiles").glob("*/config.yaml"):
        settings = yaml.safe_load(profile.read_text())
        named = {*settings.get("set-threads", {}), *settings.get("set-resources", {})}
        assert named <= rules, (profile, named - rules)


def test_a_section_stored_whole_is_the_jobs_own_mapping_and_counts_as_read():
    models = {"wired": {"tau": 2, "gains": [1, 2]}}
    config = {"models": models, "seed": 0}
    recording = jobs.RecordingConfig(config)
    # The very object: a checkpoint pickling it writes the bytes an unrecorded job writes.
    assert jobs.plain(recording["models"]) is models
    assert recording.reads == {"models.wired.tau", "models.wired.gains"}
    assert jobs.plain(models) is models
