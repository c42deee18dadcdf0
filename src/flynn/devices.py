"""Which torch device a job runs its model on (config key ``device``)."""

from __future__ import annotations

import torch

from flynn.errors import FlynnError

DEVICE_CHOICES = ("auto", "cpu", "cuda")


def resolve_device(name: str) -> torch.device:
    """``auto`` = the first CUDA device when torch sees one, else the CPU; ``cuda`` without a
    visible GPU is an error rather than a silent CPU run."""
    if name not in DEVICE_CHOICES:
        raise FlynnError(f"config key 'device': {name!r} (expected one of auto, cpu, cuda)")
    if name == "cpu":
        return torch.device("cpu")
    if torch.cuda.is_available():
        return torch.device("cuda")
    if name == "cuda":
        raise FlynnError(
            "config key 'device': cuda requested but torch sees no GPU "
            f"(torch {torch.__version__}, CUDA build {torch.version.cuda}); use auto or cpu"
        )
    return torch.device("cpu")
