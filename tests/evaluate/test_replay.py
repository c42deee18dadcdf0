"""flynn episode --model: which episode and checkpoint a request names (one-line errors
otherwise), and the frames' layout. That the replay is the evaluation's record step for step is
checked on the tiny run (tests/test_tiny_run.py)."""

import numpy as np
import pandas as pd
import pytest

from flynn import config as config_module
from flynn.analysis import film as film_module
from flynn.env.arena import sample_layout
from flynn.errors import FlynnError
from flynn.evaluate.replay import EpisodeFilm, plan_episode
from flynn.io import CONNECTOME_FILES

from ..conftest import REPO

STEPS = 12


@pytest.fixture(scope="module")
def tiny():
    return config_module.load(REPO / "config.yaml", REPO / "config/tiny.yaml")


def _results(tmp_path, model="flynn", wiring="fly", seed=0, iteration=2):
    checkpoint = tmp_path / f"models/{model}/seed{seed}/iter{iteration}/checkpoint.pt"
    checkpoint.parent.mkdir(parents=True)
    checkpoint.write_bytes(b"stand-in")
    for name in CONNECTOME_FILES if wiring else ():
        path = tmp_path / "connectome" / wiring / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(b"stand-in")
    return tmp_path


def test_a_request_names_the_evaluation_episode_its_shard_and_the_jobs_files(tiny, tmp_path):
    results = _results(tmp_path)
    plan = plan_episode(tiny, results, "flynn", eval_episode=2, condition="blind")
    assert (plan.seed, plan.shard_seeds, plan.iteration, plan.training_seed) == (2, (1, 2), 2, 0)
    assert plan.checkpoint == results / "models/flynn/seed0/iter2/checkpoint.pt"
    assert [p.parent.name for p in plan.wiring] == ["fly"] * len(CONNECTOME_FILES)
    assert plan.job_config["training_seed"] == 0 and plan.settings.conditions == ("blind",)
    # A null draw of the configuration is a model too, on its own wiring folder.
    draw = _results(tmp_path / "draw", "rewired-draw2", "rewired/draw2")
    assert plan_episode(tiny, draw, "rewired-draw2").wiring[0].parent.name == "draw2"


@pytest.mark.parametrize(
    ("request_", "message"),
    [
        ({"model": "resnet"}, r"unknown model 'resnet' \(expected one of flynn, "),
        ({"model": "rewired-draw3"}, r"--model rewired-draw3: not trained by this configuration"),
        ({"training_seed": 5}, r"--training-seed 5: flynn is trained as run\(s\) 0, 1 "),
        ({"iteration": 3}, r"--iteration 3: expected 1\.\.2 \(dagger\.iterations\)"),
        ({"condition": "fog"}, r"--condition fog: expected one of checker, realistic, "),
        ({"seed": 3}, r"--seed 3: not an evaluation episode \(the layout seeds are 1\.\.2, "),
        ({"eval_episode": 0}, r"--eval-episode 0: expected 1\.\.2 \(evaluation\.episodes\)"),
        ({"seed": 1, "eval_episode": 1}, "--seed and --eval-episode: give one of them"),
    ],
)
def test_each_mistake_is_one_line_naming_the_option(tiny, tmp_path, request_, message):
    results = _results(tmp_path)
    options = {"model": "flynn", **request_}
    with pytest.raises(FlynnError, match=message) as error:
        plan_episode(tiny, results, options.pop("model"), **options)
    assert "\n" not in str(error.value)


def test_a_missing_checkpoint_or_wiring_names_the_file_and_the_rule_that_makes_it(tiny, tmp_path):
    with pytest.raises(FlynnError) as error:
        plan_episode(tiny, tmp_path, "flynn", rebuild_hint="snakemake -c2")
    checkpoint = tmp_path / "models/flynn/seed0/iter2/checkpoint.pt"
    assert str(error.value) == (
        f"{checkpoint}: missing (rule train_dagger makes it: snakemake -c2 {checkpoint})"
    )
    results = _results(tmp_path / "run", "smallworld", wiring=None)
    with pytest.raises(FlynnError, match=r"smallworld/neurons.parquet: missing \(rule make_small"):
        plan_episode(tiny, results, "smallworld")


def _film(tmp_path, kind):
    """A stand-in episode of STEPS steps: a CNN's inputs or a connectome model's columns."""
    results = _results(tmp_path)
    tiny = config_module.load(REPO / "config.yaml", REPO / "config/tiny.yaml")
    plan = plan_episode(tiny, results, "flynn", condition="left_eye")
    rng = np.random.default_rng(0)
    layout = sample_layout(1)
    x = layout.start[0] + np.linspace(0, 1, STEPS + 1)
    trajectory = pd.DataFrame(
        {
            "x": x,
            "y": np.full(STEPS + 1, layout.start[1]),
            "yaw": np.zeros(STEPS + 1),
            "collision_left": np.arange(STEPS + 1) == 5,
            "collision_right": False,
        }
    )
    left = rng.integers(0, 255, (128, 128), dtype=np.uint8)
    eyes = [(left, np.zeros((128, 128), np.uint8))] * STEPS
    if kind == "cnn":
        inputs = [rng.random(2 * 30 * 30 + 4).astype(np.float32) * 255] * STEPS
        eye_input, activity = {"image_side": 30}, {}
    else:
        columns = {"left": rng.uniform(-1, 1, (40, 2)), "right": rng.uniform(-1, 1, (38, 2))}
        inputs = [rng.random(78 + 4).astype(np.float32)] * STEPS
        eye_input = columns
        activity = {"left eye": rng.random(STEPS), "descending": rng.random(STEPS)}
    commands = rng.uniform(-1, 1, (STEPS, 2)).astype(np.float32)
    return EpisodeFilm(
        plan, False, trajectory, layout, eyes, inputs, commands, -commands, activity, eye_input
    )


@pytest.mark.parametrize("kind", ["cnn", "connectome"])
def test_every_frame_has_the_fixed_size_and_every_panel(tmp_path, kind):
    film = _film(tmp_path, kind)
    shown = list(film_module.frames(film, stride=5))
    assert len(shown) == 4  # steps 0, 5, 10 and the last, 11
    width, height = film_module.FRAME_SIZE
    assert all(frame.shape == (height, width, 3) and frame.dtype == np.uint8 for frame in shown)
    assert not np.array_equal(shown[0], shown[-1])  # the path, the eyes and the curves moved
    titles = film_module.panel_titles(film)
    assert set(titles) == set(film_module.PANELS)
    assert "left_eye, episode seed 1: failure" in titles["arena"]
    assert titles["right eye"].endswith("(blanked)") and "(blanked)" not in titles["left eye"]
    if kind == "cnn":
        assert titles["left eye"] == "left eye, 30 px input"
        assert titles["activity"].startswith("cameras")
    else:
        assert titles["left eye"] == "left eye, L-neuron columns"
        assert titles["activity"] == "population activity, mean |h|"


def test_the_film_is_written_as_a_video_or_its_last_frame(tmp_path):
    import cv2

    film = _film(tmp_path, "connectome")
    assert film_module.write_film(film, tmp_path / "f.png") == 1
    png = cv2.imread(str(tmp_path / "f.png"))
    assert png.shape == (540, 960, 3)
    assert film_module.write_film(film, tmp_path / "f.mp4", stride=2) == 7  # 0, 2, ..., 10, 11
    video = cv2.VideoCapture(str(tmp_path / "f.mp4"))
    assert int(video.get(cv2.CAP_PROP_FRAME_COUNT)) == 7
    assert not list(tmp_path.glob("*.tmp*"))
