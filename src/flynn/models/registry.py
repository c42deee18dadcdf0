"""The models by name: how to build each one, and their sizes beside the paper's."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import torch

from flynn import roster, seeding
from flynn.config import typed
from flynn.errors import FlynnError
from flynn.io import read_connectome
from flynn.models import imagenet
from flynn.models.connectome_rnn import ConnectomeModelConfig, ConnectomeRNN
from flynn.models.policy import Policy
from flynn.models.vision_gru import VisionGRU, VisionModelConfig

# The roster's names, in its order (a model's position seeds its initial weights).
MODELS = roster.names()


def connectome_model_config(config: Mapping[str, Any]) -> ConnectomeModelConfig:
    """Typed view of ``models.wired``."""
    return typed(ConnectomeModelConfig, config["models"]["wired"], "models.wired")


def vision_model_config(
    config: Mapping[str, Any], backbone: str, weights: str | Path | None = None
) -> VisionModelConfig:
    """Typed view of ``models.vision`` for ``backbone``; with ``pretrained: imagenet``,
    ``weights`` is its ImageNet file, the one a job is given (rule download_imagenet_weights'
    output); a one-line error without it."""
    section = config["models"]["vision"]
    if section["pretrained"] != "imagenet":
        return typed(VisionModelConfig, {**section, "pretrained_weights": ""}, "models.vision")
    if not weights:
        raise FlynnError(
            f"models.vision.pretrained is imagenet: {backbone} starts from its ImageNet weights, "
            f"and none were given (expected {imagenet.FILES[backbone]}, rule "
            "download_imagenet_weights' output)"
        )
    return typed(
        VisionModelConfig, {**section, "pretrained_weights": str(weights)}, "models.vision"
    )


def connectome_root_of(model: str, wiring_files: Sequence[str | Path]) -> Path | None:
    """The folder holding the prepared wirings, from the files of ``model``'s wiring that a job
    was given (its rule's input ``wiring``): ``<root>/<wiring>/weights.npz`` -> ``<root>``.
    None for a model built on no wiring, which is given none."""
    wiring = roster.by_name(model).wiring
    folders = sorted({Path(file).parent for file in wiring_files})
    if wiring is None and not folders:
        return None
    # A null draw's wiring is two folders deep: <root>/<family>/draw<k>.
    depth = len(Path(wiring).parts) if wiring else 0
    if wiring is None or len(folders) != 1 or Path(*folders[0].parts[-depth:]) != Path(wiring):
        expected = f"the files of one folder named {wiring}" if wiring else "no wiring files"
        given = ", ".join(str(folder) for folder in folders) or "none"
        raise FlynnError(f"{model}: wiring inputs in {given} (expected {expected})")
    return folders[0].parents[depth - 1]


def build_policy(
    name: str,
    config: Mapping[str, Any],
    connectome_root: str | Path | None = None,
    training_seed: int = 0,
    weights: str | Path | None = None,
) -> Policy:
    """A freshly initialised model; the initial weights follow from ``config['seed']`` and the
    training run (``training_seed``: each independent run starts from its own weights).

    ``connectome_root``: the folder holding the prepared wirings (``fly/``, ``smallworld/``,
    ...), needed by the connectome models only; a job passes the one its wiring inputs are in
    (:func:`connectome_root_of`). ``weights``: a CNN's ImageNet file where the configuration
    starts it from ImageNet (the job's input)."""
    model = roster.by_name(name)
    if model.wiring is not None and connectome_root is None:
        raise FlynnError(
            f"{name} is built on the {model.wiring} wiring: no folder of prepared wirings given"
        )
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(
            seeding.derived_seed(
                int(config["seed"]),
                seeding.training_purpose("model_init", training_seed),
                roster.index(name),
            )
        )
        if model.wiring is not None:
            wiring = read_connectome(Path(connectome_root) / model.wiring)
            return ConnectomeRNN(wiring, connectome_model_config(config), name=name)
        backbone = roster.base_name(name)
        return VisionGRU(backbone, vision_model_config(config, backbone, weights))


def summary(config: Mapping[str, Any], connectome_root: str | Path) -> list[dict[str, Any]]:
    """Per model: trainable parameters, neurons / edges (connectome models), encoded input size,
    and the paper's count; the connectome models built on the wirings in ``connectome_root``."""
    rows = []
    for model in roster.ROSTER:
        policy = build_policy(model.name, config, connectome_root)
        row = {
            "model": model.name,
            "parameters": policy.parameter_count(),
            "encoded_input": policy.encoded_size,
            "paper": model.paper_parameters,
        }
        if isinstance(policy, ConnectomeRNN):
            row["neurons"] = policy.n_neurons
            row["edges"] = int(policy.weight_values.numel())
        rows.append(row)
    return rows
