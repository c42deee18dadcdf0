"""The paper preset is the paper's protocol, resolved as a user runs it (config.yaml, then the
overlay), and the default preset's deviations are exactly the listed ones."""

import copy

import pytest
import yaml

from flynn import cli, protocol
from flynn import config as cfg
from flynn.errors import ConfigError

from .conftest import REPO

# What the laptop preset changes, on purpose (config.yaml's comments say why).
DEFAULT_DEVIATIONS = {
    "connectome.source",
    "dagger.episodes_per_iteration",
    "dagger.accumulation",
    "dagger.unequal_budgets",
    *(f"dagger.{m}.{k}" for m in protocol.MODELS for k in ("train_steps", "batch_chunks")),
    *(f"dagger.{m}.learning_rate" for m in protocol.MODELS),
    "evaluation.episodes",
    "models.vision.pretrained",
}


def _resolved(*overlays):
    return cfg.load(REPO / "config.yaml", *(REPO / o for o in overlays))


def test_every_entry_has_a_source_and_names_a_value():
    entries = protocol.load_protocol(REPO / protocol.PROTOCOL_RELATIVE_PATH)
    assert len(entries) > 40 and all(e.source.strip() for e in entries)
    assert len({e.key for e in entries}) == len(entries)
    rows = protocol.compare(_resolved(), entries)  # every key resolves
    assert len(rows) == len(entries)


def test_the_paper_preset_follows_every_implemented_value(capsys):
    assert protocol.deviations(_resolved("config/paper.yaml")) == []
    assert cli.main(["protocol", "--configfile", str(REPO / "config/paper.yaml")]) == 0
    out = capsys.readouterr().out
    assert "0 deviate" in out and "DEVIATES" not in out


def test_the_default_preset_deviates_exactly_where_it_says():
    assert {row.key for row in protocol.deviations(_resolved())} == DEFAULT_DEVIATIONS


# config/paper-size.yaml on top of config/paper.yaml: the paper's sizes, its counts cut.
PAPER_SIZE_DEVIATIONS = {
    "connectome.source",
    "models.vision.pretrained",
    "dagger.iterations",
    "dagger.episodes_per_iteration",
    *(f"dagger.{m}.train_steps" for m in protocol.MODELS),
    "evaluation.episodes",
}


def test_the_paper_size_overlay_cuts_only_counts(capsys):
    overlays = ("config/paper.yaml", "config/paper-size.yaml")
    resolved = _resolved(*overlays)
    assert {row.key for row in protocol.deviations(resolved)} == PAPER_SIZE_DEVIATIONS
    # As a user types it: both overlays after one --configfile, as Snakemake takes them.
    assert cli.main(["protocol", "--configfile", *(str(REPO / o) for o in overlays)]) == 0
    out = capsys.readouterr().out
    assert "# preset paper-size:" in out and out.count("DEVIATES") == len(PAPER_SIZE_DEVIATIONS)
    # The sizes the paper fixes and the protocol does not list stay the paper's.
    paper = _resolved("config/paper.yaml")
    for key in ("accumulation", "batch_chunks", "buffer_capacity", "beta", "noise"):
        assert resolved["dagger"][key] == paper["dagger"][key]
    assert resolved["evaluation"]["state_stride"] == paper["evaluation"]["state_stride"] == 10
    synthetic = resolved["connectome"]["synthetic"]
    assert synthetic["n_neurons"] == 139_255 and synthetic["mean_out_degree"] == 38.4


def test_per_family_laptop_values_would_have_won_over_the_paper_preset():
    # config/paper.yaml before the fix: no per-family sections, so config.yaml's laptop values
    # (dagger.vision.train_steps: 40 ...) won over dagger.train_steps: 300.
    paper = yaml.safe_load((REPO / "config/paper.yaml").read_text())
    broken = copy.deepcopy(paper)
    del broken["dagger"]["connectome"], broken["dagger"]["vision"]
    merged = cfg.merge(yaml.safe_load((REPO / "config.yaml").read_text()), broken)
    # Now refused before any job: the laptop's budgets differ between the families.
    with pytest.raises(ConfigError, match="different numbers of chunks per iteration"):
        cfg.resolve(merged)
    # Where the preset allowed that, the protocol still names the laptop values.
    merged["dagger"]["unequal_budgets"] = True
    keys = {row.key for row in protocol.deviations(cfg.resolve(merged))}
    assert {"dagger.efficientnet.train_steps", "dagger.flynn.learning_rate"} <= keys


def test_a_paper_preset_that_deviates_exits_1_naming_the_key(tmp_path, capsys):
    overlay = tmp_path / "cheap.yaml"
    cheap = {"dagger": {"unequal_budgets": True, "vision": {"train_steps": 40}}}
    overlay.write_text(yaml.safe_dump(cheap))
    code = cli.main(
        ["protocol", "--configfile", str(REPO / "config/paper.yaml"), "--configfile", str(overlay)]
    )
    captured = capsys.readouterr()
    assert code == 1
    # Both CNNs train with dagger.vision, and the budgets may differ only by saying so.
    assert "in 3 value(s)" in captured.err
    assert "first dagger.unequal_budgets" in captured.err
    row = next(line for line in captured.out.splitlines() if "efficientnet.train_steps" in line)
    assert "300" in row and "40" in row and "DEVIATES" in row


def test_a_non_paper_preset_lists_its_deviations_and_exits_0(capsys):
    assert cli.main(["protocol"]) == 0
    out = capsys.readouterr().out
    assert f"{len(DEFAULT_DEVIATIONS)} deviate" in out


def test_values_compare_by_kind():
    assert protocol._same(0.0003, 3e-4) and protocol._same(128, 128.0)
    assert not protocol._same([1.0, 0.5], [1.0, 0.5, 0.0])
    assert protocol._same({"a": 1}, {"a": 1.0}) and not protocol._same({"a": 1}, {"b": 1})
    assert not protocol._same(True, 1)


def test_a_bad_protocol_file_is_a_one_line_error(tmp_path):
    bad = tmp_path / "protocol.yaml"
    bad.write_text("protocol:\n  - {key: dagger.iterations, paper: 4}\n")
    with pytest.raises(ConfigError, match="entry 0: expected exactly key, paper, source"):
        protocol.load_protocol(bad)
    unknown = [protocol.Entry("dagger.iteration", 4, "x")]
    with pytest.raises(ConfigError, match=r"'dagger\.iteration': not a configuration value"):
        protocol.compare(_resolved(), unknown)


def test_the_cost_model_prices_the_protocol_it_checks(monkeypatch):
    import importlib.util

    monkeypatch.syspath_prepend(str(REPO / "benchmarks"))  # its helper module _measure

    spec = importlib.util.spec_from_file_location("cost_model", REPO / "benchmarks/cost_model.py")
    cost_model = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(cost_model)
    assert cost_model.paper_config() == _resolved("config/paper.yaml")
    costs = dict.fromkeys(
        (
            "physics_and_eyes_s",
            "expert_s",
            "flynn_act_per_episode_step_s",
            "efficientnet_act_per_episode_step_s",
            "mobilenet_act_per_episode_step_s",
        ),
        0.0,
    )
    costs.update(
        flynn_train_chunk_s=1.0, efficientnet_train_chunk_s=1.0, mobilenet_train_chunk_s=1.0
    )
    hours = cost_model.paper_hours(costs)
    for model in protocol.MODELS:  # 4 iterations x 300 steps x 128 chunks at 1 s each
        assert hours[model]["training_h"] == pytest.approx(4 * 300 * 128 / 3600)


def test_the_cost_model_prices_a_paper_size_run_with_the_paper_counts(monkeypatch):
    import importlib.util

    monkeypatch.syspath_prepend(str(REPO / "benchmarks"))
    spec = importlib.util.spec_from_file_location("cost_model", REPO / "benchmarks/cost_model.py")
    cost_model = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(cost_model)
    per_model = {model: {"seconds_per_unit": 1.0} for model in protocol.MODELS}
    run = {
        "per_rule": {
            "collect_dagger": {"per_model": per_model},
            "train_dagger": {"per_model": {m: {"seconds_per_unit": 60.0} for m in per_model}},
            "evaluate_policy": {"per_model": {m: {"seconds_per_unit": 0.5} for m in per_model}},
        },
        "pool": {model: {"steps_per_episode": 100.0} for model in protocol.MODELS},
    }
    hours = cost_model.paper_hours_from_run(run)
    for model in protocol.MODELS:
        # 4 iterations x 500 episodes x 100 steps at 1 s; 4 x 300 steps at 60 s plus 4 x 50
        # validation episodes x 100 steps at 1 s; 300 episodes x 5 conditions x 100 at 0.5 s.
        assert hours[model]["collection_h"] == pytest.approx(4 * 500 * 100 / 3600)
        assert hours[model]["training_h"] == pytest.approx((4 * 300 * 60 + 4 * 50 * 100) / 3600)
        assert hours[model]["evaluation_h"] == pytest.approx(300 * 5 * 100 * 0.5 / 3600)


def test_one_configfile_option_takes_several_files_unless_positionals_follow():
    parser = cli.build_parser()
    args = parser.parse_args(["protocol", "--configfile", "a.yaml", "b.yaml"])
    assert [str(p) for p in args.configfile] == ["a.yaml", "b.yaml"]
    args = parser.parse_args(["connectome", "prepare", "--configfile", "a.yaml", "RAW", "OUT"])
    assert [str(p) for p in args.configfile] == ["a.yaml"] and str(args.raw) == "RAW"
