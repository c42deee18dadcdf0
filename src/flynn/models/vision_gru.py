"""The hand-crafted baselines: EfficientNet-B0 or MobileNetV3-large, then a GRU.

Input: both eyes resized to 30 x 30 (area interpolation) side by side, 1 x 30 x 60, normalised
as (x / 255 - 0.449) / 0.226. The backbone (torchvision, random initialisation unless a local
ImageNet state dict is given) has its first conv replaced by a 1-channel one and its classifier
removed; its pooled features, the wind (cos, sin) and the touch flags feed a GRU cell (256),
then Linear 256 -> 128 -> ReLU -> 2, tanh-bounded.

Compact input (B, 30 * 60 + 4): the 30 x 60 image as 0..255 values, wind, touch.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import torch
from torch import nn

from flynn.config import schema_defaults, typed
from flynn.errors import InputError
from flynn.io import reading
from flynn.models.depthwise import use_tap_backward
from flynn.models.policy import Policy, State

# cuDNN wants the GRU's four tensors in one flat buffer; gru_sequence hands it the cell's own,
# which it copies per call (a cost only on CUDA) and would warn about every time.
warnings.filterwarnings("ignore", message="RNN module weights are not part of single contiguous")

IMAGE_SIDE = 30
IMAGE_MEAN, IMAGE_STD = 0.449, 0.226
BACKBONES = {
    "efficientnet": ("efficientnet_b0", 1280),
    "mobilenet": ("mobilenet_v3_large", 960),
}


@dataclass(frozen=True)
class VisionModelConfig:
    """Constants of the CNN + GRU baselines (``models.vision``; defaults in the schema only)."""

    image_side: int
    gru_hidden: int
    head_hidden: int
    pretrained_weights: str  # a torchvision ImageNet state dict file, "" = random init


def default_model_config(pretrained_weights: str = "") -> VisionModelConfig:
    """``models.vision`` at its schema defaults (random initialisation unless a weights file
    is given)."""
    section = {**schema_defaults()["models"]["vision"], "pretrained_weights": pretrained_weights}
    return typed(VisionModelConfig, section, "models.vision")


def downsample_eyes(left: np.ndarray, right: np.ndarray, side: int = IMAGE_SIDE) -> np.ndarray:
    """(B, 128, 128) uint8 eyes -> (B, side, 2 * side) uint8, left eye on the left."""
    resize = lambda eye: cv2.resize(eye, (side, side), interpolation=cv2.INTER_AREA)  # noqa: E731
    return np.stack(
        [np.concatenate([resize(a), resize(b)], axis=1) for a, b in zip(left, right, strict=True)]
    )


def _one_channel_stem(backbone: nn.Module) -> None:
    """Replace the first 3-channel conv with a fresh 1-channel conv of the same geometry."""
    stem_block = backbone.features[0]
    old = stem_block[0]
    stem_block[0] = nn.Conv2d(
        1, old.out_channels, old.kernel_size, old.stride, old.padding, bias=old.bias is not None
    )


class VisionGRU(Policy):
    """EfficientNet-B0 or MobileNetV3-large features + wind + touch -> GRU -> command."""

    def __init__(
        self, backbone: str = "efficientnet", cfg: VisionModelConfig | None = None
    ) -> None:
        super().__init__()
        if backbone not in BACKBONES:
            raise ValueError(
                f"unknown backbone {backbone!r} (expected one of {', '.join(BACKBONES)})"
            )
        cfg = cfg or default_model_config()
        self.cfg = cfg
        self.name = backbone
        # Here, not at the top: torchvision costs seconds to import (it loads torch._dynamo),
        # and a connectome model's job, which imports this module too, never needs it.
        import torchvision

        factory, features = BACKBONES[backbone]
        network = getattr(torchvision.models, factory)(weights=None)
        if cfg.pretrained_weights:
            self._load_pretrained(network, Path(cfg.pretrained_weights))
        _one_channel_stem(network)
        # NHWC convolutions: 1.6x (EfficientNet) / 1.9x (MobileNet) faster training steps on
        # this CPU (benchmarks/policies.py, NCHW vs channels_last with the GRUCell loop), the
        # same results to float tolerance.
        self.features = network.features.to(memory_format=torch.channels_last)
        # The depthwise layers on maps smaller than their kernel take their weight gradient per
        # kernel tap: with portable mode's unfilled new tensors, 1.6-2.0x faster EfficientNet
        # and 2.0-2.4x faster MobileNet training steps here (flynn.models.depthwise,
        # benchmarks/hot_paths.py, docs/performance.md).
        use_tap_backward(self.features)
        self.pool = nn.AdaptiveAvgPool2d(1)
        self.gru = nn.GRUCell(features + 4, cfg.gru_hidden)
        self.head = nn.Sequential(
            nn.Linear(cfg.gru_hidden, cfg.head_hidden), nn.ReLU(), nn.Linear(cfg.head_hidden, 2)
        )
        self.pixels = cfg.image_side * cfg.image_side * 2
        self.encoded_size = self.pixels + 4
        # The blind twin's black frames' CNN features per batch size (act_blind_twin).
        self._black_features: dict[int, torch.Tensor] = {}

    @staticmethod
    def _load_pretrained(network: nn.Module, path: Path) -> None:
        """ImageNet weights from a local file (nothing is downloaded); the stem is replaced
        afterwards, so its pretrained weights are discarded as in the authors' code."""
        if not path.is_file():
            raise InputError(
                f"{path}: ImageNet backbone weights not found (models.vision.pretrained: "
                "imagenet; rule download_imagenet_weights fetches them)"
            )
        with reading(path, "ImageNet state dict (torchvision .pth)"):
            state = torch.load(path, map_location="cpu", weights_only=True)
        missing, unexpected = network.load_state_dict(state, strict=False)
        if unexpected or any(not k.startswith("classifier") for k in missing):
            raise InputError(
                f"{path}: not a state dict of this backbone "
                f"(missing {missing[:3]}, unexpected {unexpected[:3]})"
            )

    def encode(self, observation: Mapping[str, np.ndarray]) -> np.ndarray:
        image = downsample_eyes(observation["left"], observation["right"], self.cfg.image_side)
        return np.concatenate(
            [
                image.reshape(len(image), -1).astype(np.float32),
                np.asarray(observation["wind"], dtype=np.float32),
                np.asarray(observation["collision"], dtype=np.float32),
            ],
            axis=1,
        )

    def initial_state(self, batch_size: int) -> State:
        return {
            "h": torch.zeros(batch_size, self.cfg.gru_hidden, device=self.head[0].weight.device)
        }

    def _embed(self, compact: torch.Tensor) -> torch.Tensor:
        """(N, D) compact -> (N, features + 4) GRU input."""
        side = self.cfg.image_side
        image = compact[:, : self.pixels].reshape(-1, 1, side, 2 * side) / 255.0
        image = ((image - IMAGE_MEAN) / IMAGE_STD).contiguous(memory_format=torch.channels_last)
        features = self.pool(self.features(image)).flatten(1)
        return torch.cat([features, compact[:, self.pixels :]], dim=1)

    def step(self, compact: torch.Tensor, state: State) -> tuple[torch.Tensor, State]:
        return self._recur(self._embed(compact.to(torch.float32)), state)

    def _recur(self, embedded: torch.Tensor, state: State) -> tuple[torch.Tensor, State]:
        """The GRU and the head on embedded inputs (B, features + 4)."""
        h = self.gru(embedded, state["h"])
        return torch.tanh(self.head(h)), {"h": h}

    def track_blind_twin(self, enabled: bool = True) -> None:
        super().track_blind_twin(enabled)
        self._black_features.clear()  # the weights may have changed since the last rollout

    @torch.no_grad()
    def act_blind_twin(self, blanked: np.ndarray) -> np.ndarray:
        """The twin's commands, its black frames' CNN features computed once per batch size.

        Two black frames are the same input, and the CNN in eval mode computes a batch of
        them to the same bits every time, so each batch size's features are kept for the
        rollout: the same commands to the bit (tested), without the twin's CNN pass, half of
        a CNN's evaluation step."""
        compact = torch.as_tensor(blanked, device=self.device).to(torch.float32)
        if self._twin is None or self.training or bool(compact[:, : self.pixels].any()):
            return super().act_blind_twin(blanked)
        batch = compact.shape[0]
        if batch not in self._black_features:
            self._black_features[batch] = self._embed(torch.zeros_like(compact))[:, :-4]
        embedded = torch.cat([self._black_features[batch], compact[:, self.pixels :]], dim=1)
        command, self._twin = self._recur(embedded, self._twin)
        return command.float().cpu().numpy()

    def forward_sequence(self, compact: torch.Tensor) -> torch.Tensor:
        """(B, T, D) -> (B, T, 2); the CNN runs once over all B * T frames."""
        batch, steps, _ = compact.shape
        embedded = self._embed(compact.reshape(batch * steps, -1).to(torch.float32)).reshape(
            batch, steps, -1
        )
        h0 = self.initial_state(batch)["h"]
        hidden = gru_sequence(self.gru, embedded, h0)  # (B, T, hidden)
        return torch.tanh(self.head(hidden))


def gru_sequence(cell: nn.GRUCell, inputs: torch.Tensor, h0: torch.Tensor) -> torch.Tensor:
    """Every hidden state of ``cell`` over (B, T, D) inputs from h0 (B, H): (B, T, H).

    The same recurrence as T calls of the cell, run by the fused sequence kernel behind
    ``nn.GRU`` with the cell's own weights: it projects all T inputs in one product and steps
    in C++, 3x faster forward + backward than the Python loop at the default micro-batch
    (benchmarks/policies.py); outputs agree to float rounding (~2e-7).
    """
    weights = [cell.weight_ih, cell.weight_hh, cell.bias_ih, cell.bias_hh]
    # Arguments: has_biases, num_layers, dropout, train, bidirectional, batch_first.
    hidden, _ = torch.gru(
        inputs, h0.unsqueeze(0), weights, True, 1, 0.0, cell.training, False, True
    )
    return hidden
