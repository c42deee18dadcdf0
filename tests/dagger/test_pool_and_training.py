import dataclasses
import json

import numpy as np
import pandas as pd
import pytest
import torch

from flynn import config as C
from flynn.dagger.collect import collect_shard
from flynn.dagger.data import ChunkPool, Episode, read_episodes
from flynn.dagger.settings import TrainSettings, dagger_settings
from flynn.dagger.train import apply_camera_dropout, dropout_masks, train_iteration
from flynn.errors import InputError
from flynn.models.checkpoint import load_checkpoint
from flynn.models.registry import build_policy

from ..conftest import REPO

RATIOS = {"straight": 0.2, "turn": 0.25, "collision": 0.2, "pre_collision": 0.25, "start": 0.1}


def fake_pool(lengths):
    train = TrainSettings(10, 20, 10, 1e-3, 1.0, dict(RATIOS), (0.0, 0.0, 0.0))
    episodes = [
        Episode(
            k,
            np.zeros((n, 3), np.float16),
            np.zeros((n, 2), np.float32),
            np.zeros(n, bool),
            np.zeros((n, 2)),
        )
        for k, n in enumerate(lengths)
    ]
    pool = ChunkPool(episodes, train, capacity=10_000)
    pool.buffers = {name: [(0, i) for i in range(50)] for name in RATIOS}
    return pool


def test_sampler_follows_the_ratios():
    pool = fake_pool([100])
    names = list(RATIOS)
    # Category k holds chunks (k, 0): counting episodes counts categories.
    pool.buffers = {name: [(k, 0)] * 5 for k, name in enumerate(names)}
    chosen = pool.sample(np.random.default_rng(1), 100)
    assert len(chosen) == 100
    draws = pd.Series([names[e] for e, _ in chosen]).value_counts()
    for name, ratio in RATIOS.items():
        assert int(100 * ratio) <= draws[name] <= int(100 * ratio) + 2  # + the remainder fill


def test_sampler_renormalises_over_present_categories():
    pool = fake_pool([100])
    pool.buffers = {name: [] for name in RATIOS}
    pool.buffers["straight"] = [(0, 0)]
    pool.buffers["turn"] = [(0, 1)]
    chosen = pool.sample(np.random.default_rng(0), 90)
    turns = sum(1 for c in chosen if c == (0, 1))
    assert turns == pytest.approx(90 * 0.25 / 0.45, abs=2)


def test_camera_dropout_masks_and_halves():
    masks = dropout_masks(np.random.default_rng(0), 20_000, (0.2, 0.2, 0.2))
    left_only_off = (~masks[:, 0] & masks[:, 1]).mean()
    both_off = (~masks[:, 0] & ~masks[:, 1]).mean()
    assert left_only_off == pytest.approx(0.2, abs=0.02) and both_off == pytest.approx(
        0.2, abs=0.02
    )
    assert masks.all(axis=1).mean() == pytest.approx(0.4, abs=0.02)
    compact = torch.ones(2, 3, 4 * 8 + 4)
    out = apply_camera_dropout(compact, np.array([[True, False], [False, False]]), side=4)
    image = out[..., :32].reshape(2, 3, 4, 8)
    assert (image[0, :, :, :4] == 1).all() and (image[0, :, :, 4:] == 0).all()
    assert (image[1] == 0).all() and (out[..., 32:] == 1).all()  # wind/touch untouched


@pytest.fixture(scope="module")
def tiny(wirings_root):
    schema = C.load_schema(REPO / C.SCHEMA_RELATIVE_PATH)
    return C.resolve(
        {
            "dagger": {
                "episodes_per_iteration": 2,
                "shards": 1,
                "train_steps": 12,
                "batch_chunks": 4,
                "validation_episodes": 0,
                "wired": {"learning_rate": 0.003},
            }
        },
        schema,
    )


def test_two_iterations_collect_train_and_the_loss_falls(tiny, wirings_root, tmp_path):
    settings = dagger_settings(tiny, "flynn")
    policy = build_policy("flynn", tiny, wirings_root)
    shards, logs = [], []
    for iteration in (1, 2):
        shard = tmp_path / f"iter{iteration}.parquet"
        summary = collect_shard(settings, iteration, 0, policy, shard, log=lambda _: None)
        assert summary["beta"] == settings.beta_at(iteration)
        amplitude = settings.noise_at(iteration)
        assert summary["noisy_steps"] > 0
        assert 0 < summary["mean_abs_noise_steering"] <= 2 * amplitude
        shards.append(shard)
        result = train_iteration(
            policy,
            settings,
            iteration,
            shards,
            tmp_path / f"ck{iteration}.pt",
            tmp_path / f"log{iteration}.parquet",
            tiny["models"],
            log=lambda _: None,
        )
        logs.append(pd.read_parquet(tmp_path / f"log{iteration}.parquet"))
        assert result["iteration"] == iteration
        assert result["success_after"] is None  # no validation layouts asked for
        json.dumps(result, allow_nan=False)  # what validation.json gets
    episodes = read_episodes(shards)
    assert len(episodes) == 4 and episodes[0].compact.shape[1] == policy.encoded_size
    assert episodes[0].compact.dtype == np.float16
    stored = pd.read_parquet(shards[1])
    assert set(stored["beta"]) == {0.5}  # iteration 2 mixed teacher and student
    assert (stored[["teacher_left", "teacher_right"]].abs() <= 1).all().all()
    first, last = logs[0]["loss"].iloc[:3].mean(), logs[1]["loss"].iloc[-3:].mean()
    assert last < first
    checkpoint = torch.load(tmp_path / "ck2.pt", weights_only=True)
    assert checkpoint["iteration"] == 2 and set(checkpoint["data_sha256"]) == {
        str(s) for s in shards
    }


def test_same_seed_same_checkpoint(tiny, wirings_root, tmp_path):
    settings = dataclasses.replace(dagger_settings(tiny, "mobilenet"), train_steps=2)
    policy = build_policy("mobilenet", tiny, wirings_root)
    shard = tmp_path / "shard.parquet"
    collect_shard(settings, 1, 0, policy, shard, log=lambda _: None)
    weights = []
    for run in (1, 2):
        fresh = build_policy("mobilenet", tiny, wirings_root)
        train_iteration(
            fresh,
            settings,
            1,
            [shard],
            tmp_path / f"ck{run}.pt",
            tmp_path / f"log{run}.parquet",
            {},
            log=lambda _: None,
        )
        weights.append(fresh.state_dict())
    assert all(torch.equal(weights[0][k], weights[1][k]) for k in weights[0])
    again = build_policy("mobilenet", tiny, wirings_root)
    load_checkpoint(again, tmp_path / "ck1.pt")
    assert all(torch.equal(again.state_dict()[k], weights[0][k]) for k in weights[0])
    # The same training gives the same checkpoint bytes, whatever its temp file was called.
    assert (tmp_path / "ck1.pt").read_bytes() == (tmp_path / "ck2.pt").read_bytes()
    # Truncated to half (a job killed mid-copy, a full disk elsewhere): one line naming it.
    broken = tmp_path / "ck1.pt"
    broken.write_bytes(broken.read_bytes()[: broken.stat().st_size // 2])
    (tmp_path / "ck1.pt.prov.json").write_text('{"rule": "train_dagger"}')
    with pytest.raises(InputError) as error:
        load_checkpoint(again, broken)
    text = str(error.value)
    assert text.startswith(
        f"{broken}: not a readable checkpoint (a torch archive with a state_dict) "
        "(RuntimeError: PytorchStreamReader failed reading zip archive: failed finding "
        "central directory"
    )
    assert text.endswith(
        f"); rule train_dagger made it; rebuild it with: snakemake --cores 2 --force {broken} "
        "(with the run's --configfile options)"
    )
