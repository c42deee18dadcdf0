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
    "connectome.flywire.connections_file",  # the schema's default; the synthetic wiring reads none
    "dagger.episodes_per_iteration",
    "dagger.accumulation",
    *(f"dagger.{m}.{k}" for m in protocol.MODELS for k in ("train_steps", "batch_chunks")),
    *(f"dagger.{m}.learning_rate" for m in protocol.MODELS),
    "evaluation.episodes",
    "models.vision.pretrained",
}


# Where every preset, the paper's included, differs on purpose: the protocol gives each reason.
DELIBERATE = {
    "open.bristle_types",
    "open.spl_optimal_length",
    "code.flynn.env.arena.TORQUE_CTRL_PER_COMMAND",
    "code.flynn.env.arena.WHEEL_OFFSET",
    "open.robot_contacts",
    "open.smallworld_weights",
    "open.follower",
    "open.vfh_look_ahead",
    "open.realistic_scene",
}


def _resolved(*overlays):
    return cfg.load(REPO / "config.yaml", *(REPO / o for o in overlays))


def test_every_entry_has_a_source_and_names_a_value():
    entries = protocol.load_protocol(REPO / protocol.PROTOCOL_RELATIVE_PATH)
    assert len(entries) > 40 and all(e.source.strip() for e in entries)
    assert len({e.key for e in entries}) == len(entries)
    rows = protocol.compare(_resolved(), entries)  # every key resolves
    assert len(rows) == len(entries)


def test_the_paper_preset_follows_every_value_it_gives_no_reason_for(capsys):
    rows = protocol.compare(_resolved("config/paper.yaml"))
    assert protocol.undeclared(rows) == []
    assert {row.key for row in protocol.deviations(_resolved("config/paper.yaml"))} == DELIBERATE
    assert {row.key for row in protocol.deliberate(rows)} == DELIBERATE
    assert cli.main(["protocol", "--configfile", str(REPO / "config/paper.yaml")]) == 0
    out = capsys.readouterr().out
    assert "DEVIATES" not in out
    counts = {
        basis: (
            sum(row.basis == basis for row in rows),
            sum(row.basis == basis and row.same for row in rows),
            sum(row.basis == basis and row.key in DELIBERATE for row in rows),
        )
        for basis in protocol.BASES
    }
    assert sum(total for total, _, _ in counts.values()) == len(rows)
    assert all(total == same + deliberate for total, same, deliberate in counts.values())
    paper, authors, beyond = counts["paper"], counts["authors"], counts["beyond"]
    assert (
        f"# preset paper: {len(rows)} protocol values: "
        f"{paper[0]} the paper states ({paper[1]} same, {paper[2]} deliberate, 0 deviate); "
        f"{authors[0]} from the authors' code alone ({authors[1]} same, {authors[2]} "
        f"deliberate, 0 deviate); {beyond[0]} beyond the paper ({beyond[1]} same, 0 "
        f"deliberate, 0 deviate); {len(DELIBERATE)} deliberate deviation(s) in all (reasons "
        "above), 0 deviate"
    ) in out
    # The rewired control's settings are this project's, never counted as the paper's.
    assert all(row.basis == "beyond" for row in rows if ".rewired." in row.key)
    # docs/paper-scale.md quotes this line: it goes stale with the protocol.
    summary = next(line for line in out.splitlines() if line.startswith("# preset paper:"))
    assert summary in (REPO / "docs/paper-scale.md").read_text().splitlines()
    # Each deliberate deviation is listed once with its reason.
    assert f"# {len(DELIBERATE)} deliberate deviation(s) from the protocol" in out
    by_key = {row.key: row for row in rows}
    for key in DELIBERATE:
        assert f"#   {key}: {by_key[key].deviation}" in out.splitlines()
    row = next(line for line in out.splitlines() if line.startswith("code.flynn.env.arena.WHEEL"))
    assert row.split()[1:5] == ["authors", "torque", "torque", "same"]
    row = next(line for line in out.splitlines() if line.startswith("code.flynn.env.arena.OBST"))
    assert "8" in row and row.split()[4] == "same"


def test_the_default_preset_deviates_exactly_where_it_says():
    rows = protocol.compare(_resolved())
    assert {row.key for row in protocol.undeclared(rows)} == DEFAULT_DEVIATIONS
    assert {row.key for row in protocol.deliberate(rows)} == DELIBERATE
    assert {row.key for row in protocol.deviations(_resolved())} == DEFAULT_DEVIATIONS | DELIBERATE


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
    assert {row.key for row in protocol.undeclared(protocol.compare(resolved))} == (
        PAPER_SIZE_DEVIATIONS
    )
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
    del broken["dagger"]["wired"], broken["dagger"]["vision"]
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
    # Both CNNs and their no-dropout variants train with dagger.vision, and the budgets may
    # differ only by saying so.
    assert "in 5 value(s)" in captured.err
    assert "first dagger.unequal_budgets" in captured.err
    row = next(line for line in captured.out.splitlines() if "efficientnet.train_steps" in line)
    assert "300" in row and "40" in row and "DEVIATES" in row


def test_a_non_paper_preset_lists_its_deviations_and_exits_0(capsys):
    assert cli.main(["protocol"]) == 0
    out = capsys.readouterr().out
    assert f"{len(DELIBERATE)} deliberate deviation(s) in all (reasons above), " in out
    assert f", {len(DEFAULT_DEVIATIONS)} deviate\n" in out
    assert out.count("DEVIATES") == len(DEFAULT_DEVIATIONS)


def test_values_compare_by_kind():
    assert protocol._same(0.0003, 3e-4) and protocol._same(128, 128.0)
    assert not protocol._same([1.0, 0.5], [1.0, 0.5, 0.0])
    assert protocol._same({"a": 1}, {"a": 1.0}) and not protocol._same({"a": 1}, {"b": 1})
    assert not protocol._same(True, 1)


def test_a_bad_protocol_file_is_a_one_line_error(tmp_path):
    bad = tmp_path / "protocol.yaml"
    bad.write_text("protocol:\n  - {key: dagger.iterations, paper: 4}\n")
    with pytest.raises(ConfigError, match="entry 0: expected exactly basis, key, paper, source"):
        protocol.load_protocol(bad)
    unknown = [protocol.Entry("dagger.iteration", 4, "x")]
    with pytest.raises(ConfigError, match=r"'dagger\.iteration': not a configuration value"):
        protocol.compare(_resolved(), unknown)


def _write(tmp_path, *lines):
    path = tmp_path / "protocol.yaml"
    path.write_text("protocol:\n" + "".join(f"  - {line}\n" for line in lines))
    return path


def test_an_entry_may_carry_a_deviation_and_nothing_else(tmp_path):
    path = _write(
        tmp_path,
        '{key: dagger.iterations, basis: paper, paper: 5, source: "P11", deviation: "a reason"}',
        '{key: open.thing, basis: paper, paper: a, here: b, source: "P1", deviation: "another"}',
    )
    entries = protocol.load_protocol(path)
    assert [e.deviation for e in entries] == ["a reason", "another"]
    unknown = _write(
        tmp_path, '{key: dagger.iterations, basis: paper, paper: 4, source: "P11", reason: "x"}'
    )
    with pytest.raises(ConfigError) as error:
        protocol.load_protocol(unknown)
    assert str(error.value) == (
        f"{unknown}: protocol entry 0: expected exactly basis, key, paper, source "
        "(and optionally deviation)"
    )
    for empty in ('""', '"  "', "null", "[x]"):
        bad = _write(
            tmp_path,
            f'{{key: dagger.iterations, basis: paper, paper: 5, source: "P11", '
            f"deviation: {empty}}}",
        )
        with pytest.raises(ConfigError) as error:
            protocol.load_protocol(bad)
        assert str(error.value) == (
            f"{bad}: protocol key 'dagger.iterations': deviation must be a non-empty reason"
        )
    same = _write(
        tmp_path,
        '{key: open.thing, basis: paper, paper: a, here: a, source: "P1", deviation: "x"}',
    )
    with pytest.raises(ConfigError, match=r"'open\.thing': an open entry's here equals its paper"):
        protocol.load_protocol(same)


def test_an_entry_says_where_its_value_comes_from_and_cites_that_source_first(tmp_path):
    line = '{{key: dagger.iterations, basis: {basis}, paper: 4, source: "{source}"}}'
    good = [("paper", "P11: four"), ("authors", "C5, P11: four"), ("authors", "D3: counts")]
    good.append(("beyond", "beyond the paper: a control of this project's"))
    for basis, source in good:
        (entry,) = protocol.load_protocol(_write(tmp_path, line.format(basis=basis, source=source)))
        assert entry.basis == basis
    # A value of this project's own in the paper column: it cites no paper or code entry.
    bad = {
        ("paper", "C5, P11: the code's"): "basis paper: its source must cite the paper entry",
        ("paper", "this project's types"): "basis paper: its source must cite the paper entry",
        ("authors", "P6: only 'the anterior head'"): "basis authors: its source must cite the",
        ("authors", "this project's types"): "basis authors: its source must cite the",
        ("beyond", "P11: four"): "basis beyond: its source must begin 'beyond the paper'",
        ("unknown", "P11"): "basis 'unknown': expected one of paper, authors, beyond",
    }
    for (basis, source), message in bad.items():
        path = _write(tmp_path, line.format(basis=basis, source=source))
        with pytest.raises(ConfigError) as error:
            protocol.load_protocol(path)
        assert str(error.value).startswith(f"{path}: protocol key 'dagger.iterations': {message}")


def test_the_summary_counts_each_basis_by_outcome():
    rows = [
        protocol.Comparison("a", 1, 1, "P1", basis="paper"),
        protocol.Comparison("b", 1, 2, "P1", deviation="why", basis="paper"),
        protocol.Comparison("c", 1, 2, "C1", basis="authors"),
        protocol.Comparison("d", 1, 1, "beyond the paper", basis="beyond"),
    ]
    assert protocol.summary(rows) == (
        "2 the paper states (1 same, 1 deliberate, 0 deviate); 1 from the authors' code alone "
        "(0 same, 0 deliberate, 1 deviate); 1 beyond the paper (1 same, 0 deliberate, 0 deviate)"
    )


def test_a_deliberate_deviation_is_reported_and_does_not_fail_the_paper_preset(tmp_path):
    path = _write(
        tmp_path,
        '{key: dagger.iterations, basis: paper, paper: 5, source: "P11", deviation: "why"}',
    )
    (row,) = protocol.compare(_resolved("config/paper.yaml"), protocol.load_protocol(path))
    assert (row.paper, row.ours, row.same, row.deliberate) == (5, 4, False, True)
    assert protocol.undeclared([row]) == [] and protocol.deliberate([row]) == [row]
    assert "deliberate" in protocol.render([row]) and "DEVIATES" not in protocol.render([row])
    assert protocol.render_deliberate([row]) == (
        "# 1 deliberate deviation(s) from the protocol, each with its reason:\n"
        "#   dagger.iterations: why"
    )
    assert protocol.render_deliberate([]) == ""


def test_a_stale_deviation_is_a_one_line_error_naming_the_key(tmp_path):
    stale = protocol.Entry("dagger.iterations", 4, "P11", deviation="no longer true")
    with pytest.raises(ConfigError) as error:
        protocol.compare(_resolved("config/paper.yaml"), [stale])
    message = str(error.value)
    assert "\n" not in message
    assert message == (
        "workflow/schemas/protocol.yaml: protocol key 'dagger.iterations': the value is the "
        "paper's (4), so its deviation is stale: remove it"
    )
    # A constant of the code is the same in every preset: stale wherever it matches.
    code = protocol.Entry("code.flynn.env.arena.N_OBSTACLES", 20, "P8", deviation="x")
    with pytest.raises(ConfigError, match=r"'code\.flynn\.env\.arena\.N_OBSTACLES'.*stale"):
        protocol.compare(_resolved(), [code])
    # Another preset may follow the paper where the paper preset does not: no error there.
    (row,) = protocol.compare(_resolved(), [stale])
    assert row.same and not row.deliberate


def test_the_paper_preset_exits_1_naming_an_undeclared_deviation(tmp_path, capsys):
    overlay = tmp_path / "alpha.yaml"
    overlay.write_text(yaml.safe_dump({"models": {"wired": {"alpha_max": 0.95}}}))
    code = cli.main(
        ["protocol", "--configfile", str(REPO / "config/paper.yaml"), "--configfile", str(overlay)]
    )
    captured = capsys.readouterr()
    assert code == 1
    assert captured.err.strip() == (
        "flynn protocol: preset 'paper' deviates from the paper's protocol in 1 value(s), "
        "first models.wired.alpha_max"
    )
    assert ", 1 deviate\n" in captured.out


def test_code_keys_name_constants_and_dataclass_defaults():
    assert protocol._code_value("code.flynn.env.arena.N_OBSTACLES") == 20
    assert protocol._code_value("code.flynn.expert.vfh_star.VFHConfig.safety_margin") == 0.1
    # NumPy values as YAML writes them: a float32 array by its shortest decimals.
    assert protocol._code_value("code.flynn.env.sensors.GRAY_WEIGHTS") == [0.2989, 0.587, 0.114]
    with pytest.raises(ConfigError, match=r"'code\.flynn\.env\.arena\.NO_SUCH': no such"):
        protocol._code_value("code.flynn.env.arena.NO_SUCH")
    with pytest.raises(ConfigError, match="no such derived value"):
        protocol.compare(_resolved(), [protocol.Entry("derived.nothing", 1, "P1")])


def test_derived_values_follow_the_code():
    from flynn.connectome.smallworld import even_degree
    from flynn.env import arena

    assert protocol.DERIVED["derived.eyes.binocular_overlap_deg"]() == 10.0
    assert arena.CAMERA_FOV_DEG / 2 - arena.CAMERA_YAW_DEG == 5.0  # 5 degrees each side
    assert protocol.DERIVED["derived.smallworld.graph"]() == {"neurons": 139_255, "mean_degree": 78}
    assert even_degree(5_342_445, 139_255) == 78  # round(76.73) = 77, made even
    assert protocol.DERIVED["derived.expert.parts"]() == {"planner": "VFH*", "follower": "PID"}
    recovery = protocol.DERIVED["derived.expert.recovery"]()
    assert recovery["back_steps"] == 45 and recovery["turn_steps"] == 0
    assert recovery["speed"] == pytest.approx(0.35) and recovery["turn"] == pytest.approx(0.05)
    assert protocol.DERIVED["derived.scene.checker_skybox"]() is False


def test_the_training_objective_the_protocol_reads_is_the_one_train_builds():
    import torch

    from flynn.dagger import settings, train

    assert (settings.OPTIMIZER, settings.LOSS) == ("Adam", "MSE")
    weight = torch.nn.Parameter(torch.zeros(2))
    assert type(train.OPTIMIZERS[settings.OPTIMIZER]([{"params": [weight]}])) is torch.optim.Adam
    error = torch.tensor([[[1.0, -2.0], [3.0, 0.0]]])  # (B, T, 2)
    assert float(train.LOSSES[settings.LOSS](error)) == (1 + 4 + 9 + 0) / 4


def test_the_open_entries_describe_the_code_as_it_is():
    # When the physics changes, these fail: update the protocol entries that describe it.
    import re

    from flynn.env import arena

    mjcf = arena.build_mjcf("checker")
    obstacle = re.search(r'<geom name="obstacle0"[^>]*>', mjcf).group(0)
    assert 'friction="8' in obstacle and '<geom friction="1.0 0.005 0.0001"/>' in mjcf
    assert re.findall(r'<motor name="(left|right)" joint="wheel_\1" gear="3.0"', mjcf) == [
        "left",
        "right",
    ]
    assert f"{arena.MAX_WHEEL_OMEGA:.2f}" == "20.83" and 'ctrlrange="-2.0 2.0"' in mjcf
    assert "<velocity" not in mjcf and "skybox" not in mjcf
    realistic = arena.build_mjcf("realistic")
    assert 'type="skybox" builtin="gradient"' in realistic
    assert set(arena.texture_assets("realistic")) == {"grass.png", "gravel.png"}
    by_key = {e.key: e for e in protocol.load_protocol(REPO / protocol.PROTOCOL_RELATIVE_PATH)}
    assert "open.obstacle_friction" not in by_key and "open.wheel_actuators" not in by_key
    # The authors' torque motors, the authors' margin and back-up: followed, no deviation.
    assert arena.WHEEL_ACTUATION == "torque"
    assert by_key["code.flynn.env.arena.WHEEL_ACTUATION"].deviation is None
    assert by_key["code.flynn.expert.vfh_star.VFHConfig.safety_margin"].deviation is None
    assert by_key["derived.expert.recovery"].deviation is None
    assert "grass.png" in by_key["open.realistic_scene"].here
    assert "gradient skybox" in by_key["open.realistic_scene"].here
    assert by_key["derived.scene.checker_skybox"].paper is False
    # The bristle types the open entry names are the ones the schema selects.
    types = cfg.resolve({}, cfg.load_schema())["connectome"]["ports"]["bristle_types"]
    here = by_key["open.bristle_types"].here
    assert re.findall(r"\bBM_\w+", here) == types
    # The VFH* constants the open entry says are shared with the authors' are the planner's.
    from flynn.expert.vfh_star import VFHConfig

    vfh = VFHConfig()
    assert (vfh.sectors, vfh.window, vfh.step, vfh.max_depth) == (180, 3.0, 0.6, 5)
    assert (vfh.max_expansions, vfh.max_candidates) == (300, 5)
    assert (vfh.wide_valley, vfh.edge_shift, vfh.wall_window) == (8, 3, 0.8)
    assert (vfh.goal_weight, vfh.turn_weight, vfh.previous_weight) == (0.6, 0.3, 0.5)
    from flynn.expert.follower import FollowerConfig

    follower = FollowerConfig()
    assert (follower.kp, follower.ki, follower.kd, follower.cruise) == (1.2, 0.0, 0.06, 1.0)
    assert "kp 1.2, ki 0, kd 0.06 s" in by_key["open.follower"].here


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
