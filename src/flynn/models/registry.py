"""The models by name: how to build each one, and their sizes beside the paper's."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import torch

from flynn import seeding
from flynn.config import typed
from flynn.io import read_connectome
from flynn.models import imagenet
from flynn.models.connectome_rnn import ConnectomeModelConfig, ConnectomeRNN
from flynn.models.policy import Policy
from flynn.models.vision_gru import VisionGRU, VisionModelConfig

# New models go last: a model's position seeds its initial weights (build_policy).
MODELS = ("flynn", "smallworld", "efficientnet", "mobilenet", "rewired")
WIRING = {"flynn": "fly", "smallworld": "smallworld", "rewired": "rewired"}
# Parameter counts: the paper says ~5 M for all; the authors' code gives these [reference facts].
PAPER_PARAMETERS = {
    "flynn": "~5 M (paper); ~5.7 M in the authors' code",
    "smallworld": "~5 M (paper)",
    "efficientnet": "~5 M (paper); 5.22 M in the authors' code",
    "mobilenet": "~5 M (paper); 3.94 M in the authors' code",
    "rewired": "as FLYNN (a control beyond the paper: the fly wiring, degree-preserving swaps)",
}


def connectome_model_config(config: Mapping[str, Any]) -> ConnectomeModelConfig:
    """Typed view of ``models.connectome``."""
    return typed(ConnectomeModelConfig, config["models"]["connectome"], "models.connectome")


def vision_model_config(
    config: Mapping[str, Any], backbone: str, weights_root: str | Path = imagenet.DEFAULT_ROOT
) -> VisionModelConfig:
    """Typed view of ``models.vision`` for ``backbone``; with ``pretrained: imagenet`` the
    weights are the file rule download_imagenet_weights puts under ``weights_root``."""
    section = config["models"]["vision"]
    weights = (
        str(imagenet.weights_path(backbone, weights_root))
        if section["pretrained"] == "imagenet"
        else ""
    )
    return typed(VisionModelConfig, {**section, "pretrained_weights": weights}, "models.vision")


def build_policy(
    name: str,
    config: Mapping[str, Any],
    connectome_root: str | Path = "results/connectome",
    training_seed: int = 0,
) -> Policy:
    """A freshly initialised model; the initial weights follow from ``config['seed']`` and the
    training run (``training_seed``: each independent run starts from its own weights)."""
    if name not in MODELS:
        raise ValueError(f"unknown model {name!r} (expected one of {', '.join(MODELS)})")
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(
            seeding.derived_seed(
                int(config["seed"]),
                seeding.training_purpose("model_init", training_seed),
                MODELS.index(name),
            )
        )
        if name in WIRING:
            wiring = read_connectome(Path(connectome_root) / WIRING[name])
            return ConnectomeRNN(wiring, connectome_model_config(config), name=name)
        return VisionGRU(name, vision_model_config(config, name))


def summary(
    config: Mapping[str, Any], connectome_root: str | Path = "results/connectome"
) -> list[dict[str, Any]]:
    """Per model: trainable parameters, neurons / edges (connectome models), encoded input size."""
    rows = []
    for name in MODELS:
        policy = build_policy(name, config, connectome_root)
        row = {
            "model": name,
            "parameters": policy.parameter_count(),
            "encoded_input": policy.encoded_size,
            "paper": PAPER_PARAMETERS[name],
        }
        if isinstance(policy, ConnectomeRNN):
            row["neurons"] = policy.n_neurons
            row["edges"] = int(policy.weight_values.numel())
        rows.append(row)
    return rows
