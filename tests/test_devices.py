"""Device selection: auto falls back to the CPU, cuda without a GPU is a clear error."""

import pytest
import torch

from flynn.devices import resolve_device
from flynn.errors import FlynnError


def test_cpu_and_auto(monkeypatch):
    assert resolve_device("cpu") == torch.device("cpu")
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    assert resolve_device("auto") == torch.device("cpu")
    monkeypatch.setattr(torch.cuda, "is_available", lambda: True)
    assert resolve_device("auto") == torch.device("cuda")
    assert resolve_device("cuda") == torch.device("cuda")


def test_cuda_without_a_gpu_and_unknown_names_fail(monkeypatch):
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    with pytest.raises(
        FlynnError, match="config key 'device': cuda requested but torch sees no GPU"
    ):
        resolve_device("cuda")
    with pytest.raises(FlynnError, match="expected one of auto, cpu, cuda"):
        resolve_device("tpu")
