"""The interface every policy implements.

A policy owns its encoder from raw observations to a compact input vector (what training data
stores), a recurrent ``step`` on compact inputs, and a ``forward_sequence`` for training on
stored chunks. ``reset`` / ``act`` / ``keep`` run it statefully over a batch of episodes.

Observation batches are dicts of stacked arrays: ``left``/``right`` (B, 128, 128) uint8,
``wind`` (B, 2) and ``collision`` (B, 2) float32. Commands are (B, 2): left/right wheel speed
in [-1, 1].
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import torch
from torch import nn

State = dict[str, Any]


class Policy(nn.Module):
    """Base class: subclasses define ``encode``, ``initial_state`` and ``step``."""

    name: str = "policy"
    encoded_size: int = 0

    def __init__(self) -> None:
        super().__init__()
        self._state: State | None = None
        # The blind twin: a second recurrent state over the same episodes, fed the same
        # inputs with both eyes blanked, so that the change of the command measures how much
        # the policy uses vision (flynn.evaluate.metrics.vision_use).
        self._twin_enabled = False
        self._twin: State | None = None

    # -- to implement --------------------------------------------------------------------------
    def encode(self, observation: Mapping[str, np.ndarray]) -> np.ndarray:
        """Observation batch -> compact inputs (B, encoded_size) float32."""
        raise NotImplementedError

    def initial_state(self, batch_size: int) -> State:
        """Recurrent state at an episode or chunk start."""
        raise NotImplementedError

    def step(self, compact: torch.Tensor, state: State) -> tuple[torch.Tensor, State]:
        """One environment step: compact (B, D) -> command (B, 2), new state."""
        raise NotImplementedError

    # -- shared --------------------------------------------------------------------------------
    @property
    def device(self) -> torch.device:
        return next(self.parameters()).device

    def forward_sequence(self, compact: torch.Tensor) -> torch.Tensor:
        """Commands (B, T, 2) for a chunk of compact inputs (B, T, D), state from zero."""
        state = self.initial_state(compact.shape[0])
        commands = []
        for t in range(compact.shape[1]):
            command, state = self.step(compact[:, t], state)
            commands.append(command)
        return torch.stack(commands, dim=1)

    def select_rows(self, state: State, rows: torch.Tensor) -> State:
        """``state`` of the episodes at ``rows`` (int64 indices) only; the batch is dim 0 of
        every tensor here (a subclass with another layout overrides this)."""
        return {k: (v.index_select(0, rows) if torch.is_tensor(v) else v) for k, v in state.items()}

    def track_blind_twin(self, enabled: bool = True) -> None:
        """From the next ``reset`` on, run the blind twin beside the real state
        (``act_blind_twin``); ``keep`` keeps both aligned."""
        self._twin_enabled = enabled
        self._twin = None

    def reset(self, batch_size: int) -> None:
        """Start ``batch_size`` episodes from the initial state (and the twin, when tracked)."""
        self._state = self.initial_state(batch_size)
        self._twin = self.initial_state(batch_size) if self._twin_enabled else None

    @torch.no_grad()
    def act_blind_twin(self, blanked: np.ndarray) -> np.ndarray:
        """The twin's commands (B, 2) float32 for the blanked compact inputs (B, D); advances
        the twin's state only."""
        if self._twin is None:
            raise RuntimeError("call track_blind_twin() and reset(batch_size) first")
        command, self._twin = self.step(torch.as_tensor(blanked, device=self.device), self._twin)
        return command.float().cpu().numpy()

    def blank_eyes(self, observation: Mapping[str, np.ndarray]) -> np.ndarray:
        """The compact inputs (B, D) of ``observation`` with both eye images black, as a
        blind eye delivers them."""
        black = np.zeros_like(observation["left"])
        return self.encode({**observation, "left": black, "right": black})

    def act(self, observation: Mapping[str, np.ndarray]) -> np.ndarray:
        """Commands (B, 2) float32 for an observation batch; advances the episodes' state."""
        return self.act_encoded(self.encode(observation))

    @torch.no_grad()
    def act_encoded(self, compact: np.ndarray) -> np.ndarray:
        """``act`` on already encoded inputs (B, D) (collection encodes once for storage)."""
        if self._state is None:
            raise RuntimeError("call reset(batch_size) before act()")
        command, self._state = self.step(torch.as_tensor(compact, device=self.device), self._state)
        return command.float().cpu().numpy()

    def hidden_state(self) -> np.ndarray:
        """The running episodes' recurrent state (B, H) float32, as the analysis stage reads
        it (all neurons for the connectome RNNs, the GRU state for the CNN baselines)."""
        if self._state is None:
            raise RuntimeError("call reset(batch_size) before hidden_state()")
        return self._state["h"].detach().float().cpu().numpy()

    def keep(self, rows: np.ndarray) -> None:
        """Keep only the episodes at ``rows`` (finished episodes drop out of the batch)."""
        index = torch.as_tensor(np.asarray(rows, dtype=np.int64), device=self.device)
        self._state = self.select_rows(self._state, index)
        if self._twin is not None:
            self._twin = self.select_rows(self._twin, index)

    def parameter_count(self) -> int:
        """Trainable parameters."""
        return sum(p.numel() for p in self.parameters() if p.requires_grad)


def observation_batch(observations: list[Mapping[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """Stack per-episode observation dicts into one batch."""
    return {key: np.stack([o[key] for o in observations]) for key in observations[0]}
