"""A trained policy from its checkpoint: the weights DAgger training saved, loaded into the
model the registry builds, for the next iteration's training and collection and for evaluation."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch

from flynn.devices import resolve_device
from flynn.models.policy import Policy
from flynn.models.registry import build_policy


def load_checkpoint(policy: Policy, path: str | Path) -> dict[str, Any]:
    """Load weights saved by :func:`flynn.dagger.train.train_iteration` into ``policy``;
    returns the checkpoint."""
    checkpoint = torch.load(path, map_location=policy.device, weights_only=True)
    policy.load_state_dict(checkpoint["state_dict"])
    return checkpoint


def policy_for_iteration(
    model: str, config: dict[str, Any], checkpoint: str | Path | None
) -> Policy:
    """The model as it enters an iteration: freshly initialised for the job's training run
    (on the CPU, so the weights do not depend on the device), or iteration i - 1's weights;
    then moved to ``config['device']``. ``config`` is the job's (flynn.jobs)."""
    initial = build_policy(model, config, training_seed=int(config.get("training_seed", 0)))
    policy = initial.to(resolve_device(config.get("device", "cpu")))
    if checkpoint:
        load_checkpoint(policy, checkpoint)
    return policy
