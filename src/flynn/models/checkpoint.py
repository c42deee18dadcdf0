"""A trained policy from its checkpoint: the weights DAgger training saved, loaded into the
model the registry builds, for the next iteration's training and collection and for evaluation."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import torch

from flynn.devices import resolve_device
from flynn.io import reading
from flynn.models.policy import Policy
from flynn.models.registry import build_policy, connectome_root_of


def load_checkpoint(policy: Policy, path: str | Path) -> dict[str, Any]:
    """Load weights saved by :func:`flynn.dagger.train.train_iteration` into ``policy``;
    returns the checkpoint."""
    with reading(path, "checkpoint (a torch archive with a state_dict)"):
        checkpoint = torch.load(path, map_location=policy.device, weights_only=True)
        state = checkpoint["state_dict"]
    policy.load_state_dict(state)
    return checkpoint


def policy_for_iteration(
    model: str,
    config: Mapping[str, Any],
    checkpoint: str | Path | None,
    wiring: Sequence[str | Path],
    weights: Sequence[str | Path] = (),
) -> Policy:
    """The model as it enters an iteration: freshly initialised for the job's training run
    (on the CPU, so the weights do not depend on the device), or iteration i - 1's weights;
    then moved to ``config['device']``. ``config`` is the job's (flynn.jobs); ``wiring`` the
    files of the model's wiring among the job's inputs (none for the CNNs), which the model is
    built from; ``weights`` a CNN's ImageNet file among them (none without ImageNet)."""
    initial = build_policy(
        model,
        config,
        connectome_root_of(model, wiring),
        training_seed=int(config["training_seed"]),
        weights=weights[0] if weights else None,
    )
    policy = initial.to(resolve_device(config["device"]))
    if checkpoint:
        load_checkpoint(policy, checkpoint)
    return policy
