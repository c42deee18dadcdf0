"""One place that turns (base seed, purpose, index) into independent random streams.

Every random choice in the pipeline draws from a generator made here, so that a config's
``seed`` fixes every number and different purposes never share (or overlap) a stream.
"""

from __future__ import annotations

import zlib

import numpy as np


def purpose_key(purpose: str) -> int:
    """Stable 32-bit key of a purpose name (crc32: identical across processes and platforms)."""
    return zlib.crc32(purpose.encode("utf-8"))


def seed_sequence(base_seed: int, purpose: str, *index: int) -> np.random.SeedSequence:
    """SeedSequence for ``purpose`` (and optional integer indices, e.g. episode or shard)."""
    if base_seed < 0 or any(i < 0 for i in index):
        raise ValueError(f"seeds and indices must be non-negative, got {base_seed}, {index}")
    return np.random.SeedSequence(entropy=base_seed, spawn_key=(purpose_key(purpose), *index))


def training_purpose(purpose: str, training_seed: int) -> str:
    """The stream name of ``purpose`` in the independent training run ``training_seed``.

    Run 0 keeps the plain purpose (the streams of the pipeline before it trained several runs);
    run k > 0 gets streams of its own."""
    if training_seed < 0:
        raise ValueError(f"training seeds must be non-negative, got {training_seed}")
    return purpose if training_seed == 0 else f"{purpose}/training_seed{training_seed}"


def rng(base_seed: int, purpose: str, *index: int) -> np.random.Generator:
    """A numpy Generator for ``purpose``; same arguments give the same stream."""
    return np.random.default_rng(seed_sequence(base_seed, purpose, *index))


def derived_seed(base_seed: int, purpose: str, *index: int) -> int:
    """A 63-bit integer seed for libraries that take an int (torch, MuJoCo, gymnasium)."""
    state = seed_sequence(base_seed, purpose, *index).generate_state(2, dtype=np.uint32)
    return int((int(state[0]) << 31) ^ int(state[1])) & ((1 << 63) - 1)
