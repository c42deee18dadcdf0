"""Collected steps on disk (parquet shards) and the chunk pool trained on.

A shard has one row per environment step: episode seed, step, the model's compact input
(float16, fixed length), the teacher's command (the label), the executed command, the touch
flags and the pose. Full images are never stored.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import torch

from flynn.dagger.segment import segment_chunks
from flynn.dagger.settings import CATEGORIES, TrainSettings
from flynn.errors import InputError
from flynn.io import atomic_path, reading


def write_shard(path: str | Path, steps: pd.DataFrame, compact: np.ndarray) -> None:
    """Write one collection shard: ``steps`` (one row per step) and compact (rows, D)."""
    compact = np.asarray(compact, dtype=np.float16)
    table = pa.Table.from_pandas(steps, preserve_index=False)
    flat = pa.array(compact.reshape(-1), type=pa.float16())
    table = table.append_column(
        "compact", pa.FixedSizeListArray.from_arrays(flat, compact.shape[1])
    )
    with atomic_path(path) as temp:
        pq.write_table(table, temp)


@dataclass
class Episode:
    """One stored episode as arrays."""

    seed: int
    compact: np.ndarray  # (T, D) float16
    teacher: np.ndarray  # (T, 2) float32
    touch: np.ndarray  # (T,) bool, any contact
    xy: np.ndarray  # (T, 2)


def read_episodes(paths: Sequence[str | Path]) -> list[Episode]:
    """Episodes of the shards, in shard order then episode order."""
    episodes = []
    for path in paths:
        with reading(path, "DAgger shard (parquet)"):
            table = pq.read_table(path)
        frame = table.drop(["compact"]).to_pandas()
        column = table.column("compact").combine_chunks()
        width = column.type.list_size
        compact = column.values.to_numpy(zero_copy_only=False).reshape(-1, width)
        for seed, rows in frame.groupby("episode", sort=False).indices.items():
            rows = np.sort(rows)
            part = frame.iloc[rows]
            episodes.append(
                Episode(
                    seed=int(seed),
                    compact=compact[rows],
                    teacher=part[["teacher_left", "teacher_right"]].to_numpy(np.float32),
                    touch=(part["collision_left"] | part["collision_right"]).to_numpy(),
                    xy=part[["x", "y"]].to_numpy(np.float64),
                )
            )
    return episodes


class ChunkPool:
    """Behaviour-category FIFO buffers of chunks over a model's cumulative episodes."""

    def __init__(self, episodes: list[Episode], train: TrainSettings, capacity: int) -> None:
        self.episodes = episodes
        self.train = train
        self.buffers: dict[str, list[tuple[int, int]]] = {name: [] for name in CATEGORIES}
        for index, episode in enumerate(episodes):
            for name, starts in segment_chunks(
                episode.xy, episode.touch, train.chunk, train.stride
            ).items():
                self.buffers[name].extend((index, start) for start in starts)
        for name in CATEGORIES:  # FIFO: the newest chunks stay
            self.buffers[name] = self.buffers[name][-capacity:]

    def sizes(self) -> dict[str, int]:
        return {name: len(chunks) for name, chunks in self.buffers.items()}

    def sample(self, rng: np.random.Generator, size: int) -> list[tuple[int, int]]:
        """``size`` chunks: int(size * ratio) per non-empty category (at least 1, with
        replacement when a category is small), ratios renormalised over the non-empty ones,
        the remainder from random non-empty categories; shuffled."""
        present = [c for c in CATEGORIES if self.buffers[c] and self.train.ratios.get(c, 0) > 0]
        if not present:
            raise InputError(
                "DAgger pool: no chunk of any behaviour category (episodes too short?)"
            )
        total = sum(self.train.ratios[c] for c in present)
        chosen: list[tuple[int, int]] = []
        for category in present:
            count = max(1, int(size * self.train.ratios[category] / total))
            count = min(count, size - len(chosen))
            if count <= 0:
                break
            pool = self.buffers[category]
            picks = rng.choice(len(pool), size=count, replace=count > len(pool))
            chosen.extend(pool[i] for i in picks)
        while len(chosen) < size:
            pool = self.buffers[present[rng.integers(len(present))]]
            chosen.append(pool[rng.integers(len(pool))])
        return [chosen[i] for i in rng.permutation(len(chosen))]

    def tensors(self, chunks: list[tuple[int, int]]) -> tuple[torch.Tensor, torch.Tensor]:
        """Compact inputs (B, L, D) float32 and teacher commands (B, L, 2) of the chunks."""
        length = self.train.chunk
        compact = np.stack([self.episodes[e].compact[s : s + length] for e, s in chunks])
        teacher = np.stack([self.episodes[e].teacher[s : s + length] for e, s in chunks])
        return torch.as_tensor(compact.astype(np.float32)), torch.as_tensor(teacher)
