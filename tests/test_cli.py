import dataclasses
import json

import numpy as np
import pytest
import yaml

from flynn import cli, roster

from .conftest import REPO


def test_config_prints_the_resolved_config_and_its_hash(capsys):
    assert cli.main(["config", "--configfile", str(REPO / "config/tiny.yaml")]) == 0
    out = capsys.readouterr().out
    body, _, tail = out.rpartition("# config sha256: ")
    resolved = yaml.safe_load(body)
    assert resolved["preset"] == "tiny" and resolved["connectome"]["min_synapses"] == 5
    assert len(tail.strip()) == 64


def test_bad_config_is_one_line_and_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("seed: minus one\n")
    assert cli.main(["config", "--configfile", str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "flynn: error: config key 'seed': expected integer, got \"minus one\""


def test_synthetic_prepare_stats_and_prov_by_hand(tmp_path, capsys):
    raw, out = tmp_path / "raw", tmp_path / "out"
    assert cli.main(["connectome", "synthetic", str(raw), "--neurons", "900", "--seed", "5"]) == 0
    assert cli.main(["connectome", "prepare", str(raw), str(out)]) == 0
    capsys.readouterr()
    assert cli.main(["connectome", "stats", str(out)]) == 0
    stats = json.loads(capsys.readouterr().out)
    assert stats["neurons"] == 900 and stats["synthetic"] is True


def test_prov_shows_the_sidecar(tmp_path, capsys):
    from flynn import provenance

    data = tmp_path / "table.csv"
    data.write_text("a\n1\n")
    source = tmp_path / "in.txt"
    source.write_text("x")
    record = provenance.build_record(rule="make_table1", inputs=[source])
    provenance.write_sidecars([data], record)
    assert cli.main(["prov", str(data)]) == 0
    out = capsys.readouterr().out
    assert "rule      make_table1" in out and f"input     {source}" in out
    assert cli.main(["prov", str(source)]) == 2
    assert "in.txt.prov.json: file not found" in capsys.readouterr().err


def test_download_offline_is_a_one_line_error(tmp_path, closed_port_url, capsys):
    code = cli.main(["connectome", "download", str(tmp_path), "--base-url", closed_port_url,
                     "--file", "classification.csv.gz"])  # fmt: skip
    assert code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "connectome.source: synthetic" in err


def test_episode_writes_a_video_and_a_trajectory_png(tmp_path, capsys):
    import cv2

    out = tmp_path / "ep.mp4"
    assert cli.main(["episode", "--seed", "21", "--condition", "left_eye", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "reached the goal" in text
    clearance = float(text.split("min clearance ")[1].split(" m")[0])
    assert 0.0 < clearance < 2.0  # the expert keeps clear of everything
    video = cv2.VideoCapture(str(out))
    frames = int(video.get(cv2.CAP_PROP_FRAME_COUNT))
    ok, frame = video.read()
    assert ok and frame.shape == (256, 768, 3) and frames > 50
    assert frame[:, 512:].max() == 0  # right eye disabled: black
    png = cv2.imread(str(tmp_path / "ep.png"))
    assert png is not None and png.shape[0] > 300


def test_expert_eval_reports_success(tmp_path, capsys):
    out = tmp_path / "expert.json"
    assert (
        cli.main(["expert-eval", "--episodes", "2", "--first-seed", "21", "--json", str(out)]) == 0
    )
    summary = json.loads(out.read_text())
    assert summary["episodes"] == 2 and summary["success_rate"] == 1.0
    assert 0.5 < summary["mean_spl"] <= 1.0


def test_expert_eval_with_noise_drives_the_recovery_it_names(tmp_path, capsys):
    """DAgger's steering noise pushes the expert into an obstacle on layout 10,000,002: the
    recovery acts, the two recoveries drive differently from there, and the summary says
    which ran."""
    summaries = {}
    for recovery in ("authors", "turn"):
        out = tmp_path / f"{recovery}.json"
        arguments = ["expert-eval", "--episodes", "1", "--first-seed", "10000002"]
        arguments += ["--noise", "0.5", "--recovery", recovery, "--json", str(out)]
        assert cli.main(arguments) == 0
        summaries[recovery] = json.loads(out.read_text())
    authors, turn = summaries["authors"], summaries["turn"]
    assert authors["recovery"] == "authors" and turn["recovery"] == "turn"
    assert authors["noise"] == {"amplitude": 0.5, "hold": 50, "period": 60}
    assert authors["episodes_with_collision"] == 1 == turn["episodes_with_collision"]
    assert authors["collisions_per_episode"] != turn["collisions_per_episode"]
    capsys.readouterr()
    for bad, message in (
        (["--noise", "-1"], "flynn: error: --noise -1: expected an amplitude of 0 or more"),
        (["--recovery", "spin"], "flynn: error: recovery 'spin': expected one of authors, turn"),
    ):
        assert cli.main(["expert-eval", "--episodes", "1", *bad]) == 2
        assert capsys.readouterr().err.strip() == message


def test_episode_through_a_ghost_obstacle_is_a_one_line_error(tmp_path, capsys, monkeypatch):
    from flynn.env.robot_env import NavigationEnv
    from flynn.evaluate import expert_episode

    class GhostArena(NavigationEnv):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            self.model.geom_contype[self._obstacle_geoms] = 0
            self.model.geom_conaffinity[self._obstacle_geoms] = 0

    class FullAhead:
        def __init__(self, recovery=None):
            self.recovery = recovery

        def act(self, info, touch):
            return np.array([1.0, 1.0])

    monkeypatch.setattr(expert_episode, "NavigationEnv", GhostArena)
    monkeypatch.setattr(expert_episode, "ExpertPolicy", FullAhead)
    # Layout 17 has an obstacle 4.3 m straight ahead of the start pose.
    code = cli.main(["episode", "--seed", "17", "--out", str(tmp_path / "ep.png")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1
    assert "inside obstacle" in err and "episode 17" in err
    assert not (tmp_path / "ep.png").exists()


def test_episode_writes_a_looping_gif(tmp_path, capsys):
    from PIL import Image

    out = tmp_path / "ep.gif"
    assert cli.main(["episode", "--seed", "21", "--condition", "blind", "--out", str(out)]) == 0
    with Image.open(out) as gif:
        assert gif.format == "GIF" and gif.size == (768, 256) and gif.n_frames > 50
    assert (tmp_path / "ep.png").is_file()


def test_episode_with_an_unknown_extension_is_a_one_line_error(tmp_path, capsys):
    out = tmp_path / "ep.avi"
    assert cli.main(["episode", "--seed", "21", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "'.avi'" in err and ".mp4, .gif, .png" in err
    assert list(tmp_path.iterdir()) == []


def test_synthetic_options_left_out_take_the_schema_defaults(tmp_path, monkeypatch):
    from flynn import config as config_module
    from flynn.connectome import synthetic

    seen = []

    def fake_generate(cfg, out, log):
        seen.append(cfg)
        return {"n_neurons": cfg.n_neurons, "connected_pairs": 0}

    monkeypatch.setattr(synthetic, "generate", fake_generate)
    assert cli.main(["connectome", "synthetic", str(tmp_path), "--seed", "5"]) == 0
    defaults = config_module.synthetic_config(config_module.schema_defaults())
    assert seen == [dataclasses.replace(defaults, seed=5)]


def test_rerun_takes_the_rosters_models(capsys):
    parser = cli.build_parser()
    for model in roster.names():
        args = parser.parse_args(["rerun", model, "--configfile", "c.yaml"])
        assert args.model == model and args.snakemake_args == ["--configfile", "c.yaml"]
    with pytest.raises(SystemExit) as exit_:
        parser.parse_args(["rerun", "resnet"])
    assert exit_.value.code == 2
    # Listed family by family, as the schema lists them.
    choices = ", ".join(f"'{name}'" for name in roster.by_family())
    assert f"invalid choice: 'resnet' (choose from {choices})" in capsys.readouterr().err


def test_episode_of_a_model_names_what_is_missing_in_one_line(tmp_path, capsys, monkeypatch):
    import os

    # The command pins the numerics in its own environment; keep this process's as it was.
    monkeypatch.setattr(os, "environ", dict(os.environ))
    tiny = str(REPO / "config/tiny.yaml")
    common = ["--results", str(tmp_path), "--configfile", tiny, "--out", str(tmp_path / "e.gif")]
    assert cli.main(["episode", "--model", "flynn", *common]) == 2
    err = capsys.readouterr().err.strip()
    checkpoint = tmp_path / "models/flynn/seed0/iter2/checkpoint.pt"
    assert err == (
        f"flynn: error: {checkpoint}: missing (rule train_dagger makes it: .venv/bin/snakemake "
        f"--cores 2 --configfile {tiny} {checkpoint})"
    )
    assert cli.main(["episode", "--model", "resnet", *common]) == 2
    assert capsys.readouterr().err.startswith("flynn: error: unknown model 'resnet'")
    assert cli.main(["episode", "--model", "flynn", "--seed", "7", *common]) == 2
    assert "--seed 7: not an evaluation episode" in capsys.readouterr().err
    # Without --model the expert drives, with a vision condition, not an evaluation one.
    assert cli.main(["episode", "--condition", "checker", "--out", str(tmp_path / "x.png")]) == 2
    assert capsys.readouterr().err.strip() == (
        "flynn: error: --condition checker: the expert drives with vision full, left_eye, "
        "right_eye, blind (evaluation conditions need --model)"
    )
    assert not list(tmp_path.glob("*.gif")) and not list(tmp_path.glob("*.png"))


@pytest.mark.parametrize("stride", ["0", "-3"])
def test_a_frame_stride_below_one_is_one_line(tmp_path, capsys, stride):
    out = tmp_path / "x.mp4"
    assert cli.main(["episode", "--out", str(out), "--frame-stride", stride]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (
        f"flynn: error: --frame-stride {stride}: expected a whole number of steps, at least 1 "
        "(1 films every step)"
    )
    assert not out.exists()


def test_closing_stale_runs_on_a_server_that_is_down_is_one_line(capsys):
    import socket

    with socket.socket() as probe:  # a port nothing listens on
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    uri = f"http://127.0.0.1:{port}"
    assert cli.main(["tracking", "close-stale", "--uri", uri]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"flynn: error: tracking store {uri}: not reachable or not writable (")
    assert "\n" not in err
