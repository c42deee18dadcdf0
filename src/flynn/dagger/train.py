"""DAgger training of one iteration: balanced chunks from the cumulative pool, Adam on the MSE
between student and teacher commands after the burn-in, gradient clipping, camera dropout for
the CNN baselines only; then a validation on held-out checker layouts."""

from __future__ import annotations

import io
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import torch

from flynn import roster, seeding
from flynn.dagger.data import ChunkPool, read_episodes
from flynn.dagger.settings import LOSS, OPTIMIZER, DaggerSettings
from flynn.io import sha256_file, write_bytes, write_parquet
from flynn.jobrun.progress import Progress
from flynn.lockstep import run_policy_alone
from flynn.models.policy import Policy

# Parameters trained at 0.1 x the learning rate (the authors: every name containing "alpha").
SLOW_PARAMETERS = ("leak_logit", "retina.rate")
CHECKPOINT_VERSION = 1
# What settings.OPTIMIZER and settings.LOSS name. Adam is fused: one kernel, with an exactly
# rounded square root. The default path's torch.sqrt is not exact, and under an emulated CPU
# (whose approximate reciprocal square root is exact) its weights differed after one step; the
# fused kernel's did not.
OPTIMIZERS: dict[str, Callable[..., torch.optim.Optimizer]] = {
    "Adam": lambda groups: torch.optim.Adam(groups, fused=True),
}
LOSSES: dict[str, Callable[[torch.Tensor], torch.Tensor]] = {
    "MSE": lambda error: error.pow(2).mean(),  # error (B, T, 2) -> scalar
}


def dropout_masks(
    rng: np.random.Generator, batch: int, probabilities: Sequence[float]
) -> np.ndarray:
    """(B, 2) eye-on flags per chunk: left-off, right-off, both-off with the given chances."""
    left_off, right_off, both_off = probabilities
    # One uniform per chunk picks at most one case: [0, l) left off, [l, l + r) right off,
    # [l + r, l + r + b) both off, the rest both on; so the three are exclusive and each has
    # exactly its chance.
    draw = rng.random(batch)
    masks = np.ones((batch, 2), dtype=bool)
    masks[draw < left_off, 0] = False
    masks[(draw >= left_off) & (draw < left_off + right_off), 1] = False
    masks[(draw >= left_off + right_off) & (draw < left_off + right_off + both_off)] = False
    return masks


def apply_camera_dropout(compact: torch.Tensor, masks: np.ndarray, side: int) -> torch.Tensor:
    """Zero the switched-off eye's half of the (side x 2 side) image in CNN compact inputs."""
    batch, steps, _ = compact.shape
    # The compact input starts with the side x 2 side image (left eye on the left); the copy
    # leaves the pool's stored chunk as it was.
    image = compact[..., : side * side * 2].reshape(batch, steps, side, 2 * side).clone()
    for eye in (0, 1):
        off = torch.as_tensor(~masks[:, eye])
        # An eye off for the whole chunk, as a lost camera would be: its columns go black.
        image[off, :, :, eye * side : (eye + 1) * side] = 0.0
    # Wind and touch after the image stay: only vision is dropped.
    return torch.cat([image.reshape(batch, steps, -1), compact[..., side * side * 2 :]], dim=-1)


def success_rate(
    policy: Policy, seeds: Sequence[int], max_steps: int, log: Callable[[str], None]
) -> tuple[float | None, list[bool]]:
    """Fraction of checker layouts where ``policy`` alone reaches the goal within ``max_steps``
    (None: no layouts)."""
    if not seeds:
        return None, []
    # The arena and episode limit of collection: checker, both eyes, dagger.max_steps
    # (evaluation's limit is its own setting).
    flags = run_policy_alone(
        policy,
        seeds,
        texture="checker",
        vision="full",
        max_steps=max_steps,
        log=log,
        label="validate",
    ).success
    return float(np.mean(flags)), flags


def _rate(value: float | None) -> str:
    return "n/a" if value is None else f"{value:.2f}"


def write_checkpoint(target: str | Path, checkpoint: dict[str, Any]) -> None:
    """Save ``checkpoint`` (torch.save) to ``target`` atomically; on a full disk, one line
    naming the file (flynn.io.write_bytes)."""
    # Serialised in memory first: torch's own file writer reports a full disk as a bare
    # "iostream error" naming no file, and the bytes would depend on the temp file's name.
    buffer = io.BytesIO()
    torch.save(checkpoint, buffer)
    write_bytes(target, buffer.getvalue())


def train_iteration(
    policy: Policy,
    settings: DaggerSettings,
    iteration: int,
    shards: Sequence[str | Path],
    out_checkpoint: str | Path,
    out_log: str | Path,
    model_config: dict[str, Any],
    log: Callable[[str], None] = print,
) -> dict[str, Any]:
    """Train ``policy`` (already holding iteration - 1's weights) on the shards; write the
    checkpoint and the loss log; return the validation summary."""
    rng = _seeded_streams(settings, iteration)
    validation = settings.validation_seeds()
    summary: dict[str, Any] = {
        "model": settings.model,
        "training_seed": settings.training_seed,
        "iteration": iteration,
    }
    if iteration == 1:
        summary["success_before"], _ = success_rate(policy, validation, settings.max_steps, log)
        log(
            f"{settings.model}: untrained success on {len(validation)} held-out layouts: "
            f"{_rate(summary['success_before'])}"
        )
    pool = ChunkPool(read_episodes(shards), settings.train, settings.buffer_capacity)
    log(
        f"{settings.model} iter {iteration}: {len(pool.episodes)} episodes, "
        f"chunks per category {pool.sizes()}"
    )
    rows = _optimise(policy, settings, pool, rng, f"train {settings.model} iter {iteration}", log)
    write_parquet(out_log, pd.DataFrame(rows))
    write_checkpoint(
        out_checkpoint, _checkpoint_record(policy, settings, iteration, shards, model_config)
    )
    summary["success_after"], summary["validation_success"] = success_rate(
        policy, validation, settings.max_steps, log
    )
    summary.update(
        first_loss=rows[0]["loss"],
        last_loss=rows[-1]["loss"],
        chunks=pool.sizes(),
        validation_seeds=validation,
    )
    log(
        f"{settings.model} iter {iteration}: loss {rows[0]['loss']:.4f} -> "
        f"{rows[-1]['loss']:.4f}; held-out success {_rate(summary['success_after'])}"
    )
    return summary


def _seeded_streams(settings: DaggerSettings, iteration: int) -> np.random.Generator:
    """Seed torch's draws and return the chunk sampler's (chunks, camera dropout), both from
    the run's seed, the model, the training run and the iteration: one iteration reruns alike
    alone."""
    base = roster.base_name(settings.model)
    torch.manual_seed(
        seeding.derived_seed(settings.seed, settings.stream(f"dagger_train/{base}"), iteration)
    )
    return seeding.rng(settings.seed, settings.stream(f"dagger_sampler/{base}"), iteration)


def _optimizer(policy: Policy, learning_rate: float) -> torch.optim.Optimizer:
    """The optimiser of every parameter; the time constants learn 10x slower, as the authors
    trained them."""
    slow = [p for n, p in policy.named_parameters() if n.startswith(SLOW_PARAMETERS)]
    fast = [p for n, p in policy.named_parameters() if not n.startswith(SLOW_PARAMETERS)]
    groups = [{"params": fast, "lr": learning_rate}]
    if slow:
        groups.append({"params": slow, "lr": 0.1 * learning_rate})
    return OPTIMIZERS[OPTIMIZER](groups)


def _optimise(
    policy: Policy,
    settings: DaggerSettings,
    pool: ChunkPool,
    rng: np.random.Generator,
    label: str,
    log: Callable[[str], None],
) -> list[dict[str, float]]:
    """``settings.train_steps`` optimiser steps on batches sampled from ``pool``; one row per
    step (step, loss, gradient norm before clipping, seconds since the first)."""
    train = settings.train
    optimizer = _optimizer(policy, train.learning_rate)
    # Accumulation splits a batch into micro-batches that fit in memory; at least one chunk each.
    micro = max(1, settings.batch_chunks // settings.accumulation)
    side = getattr(policy.cfg, "image_side", 0)
    rows = []
    policy.train()
    started = time.monotonic()
    progress = Progress(log, label, total=settings.train_steps)
    for step in range(settings.train_steps):
        optimizer.zero_grad(set_to_none=True)
        total = 0.0
        for _ in range(settings.accumulation):
            compact, teacher = pool.tensors(pool.sample(rng, micro))
            if any(train.camera_dropout):
                compact = apply_camera_dropout(
                    compact, dropout_masks(rng, micro, train.camera_dropout), side
                )
            predicted = policy.forward_sequence(compact.to(policy.device))
            # To the teacher's commands after the burn-in only: a chunk starts from a zero state,
            # so its first steps' commands say more about that start than the policy.
            loss = LOSSES[LOSS](
                predicted[:, train.burn_in :] - teacher[:, train.burn_in :].to(policy.device)
            )
            # Each micro-batch's share, so the summed gradients are those of the batch mean.
            (loss / settings.accumulation).backward()
            # Logged as the batch mean: comparable whatever the accumulation.
            total += float(loss.detach()) / settings.accumulation
        # Recurrent unrolls can blow gradients up: the total norm is clipped (the norm before
        # clipping is logged).
        norm = float(torch.nn.utils.clip_grad_norm_(policy.parameters(), train.grad_clip))
        optimizer.step()
        elapsed = time.monotonic() - started
        rows.append({"step": step, "loss": total, "grad_norm": norm, "seconds": elapsed})
        progress.update(step + 1, f"loss {total:.4f} grad {norm:.3f}")
    return rows


def _checkpoint_record(
    policy: Policy,
    settings: DaggerSettings,
    iteration: int,
    shards: Sequence[str | Path],
    model_config: dict[str, Any],
) -> dict[str, Any]:
    """What a checkpoint holds: the weights and everything that made them."""
    return {
        "version": CHECKPOINT_VERSION,
        "model": settings.model,
        "iteration": iteration,
        # CPU tensors: a checkpoint made on a GPU loads anywhere, and hashes alike.
        "state_dict": {k: v.detach().cpu() for k, v in policy.state_dict().items()},
        "model_config": model_config,
        "train_config": {**asdict(settings), "train": asdict(settings.train)},
        "seed": settings.seed,
        "training_seed": settings.training_seed,
        "data_sha256": {str(Path(p)): sha256_file(p) for p in shards},
    }
