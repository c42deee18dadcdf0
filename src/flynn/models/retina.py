"""Camera images -> the L1/L2/L3 neurons of each eye.

Encoding (fixed, no parameters; what training data stores): the grayscale image in [0, 1] is
blurred with a 5 x 5 box and sampled bilinearly at the eye's L-neuron column positions (x, y in
[-1, 1], y up; L1, L2 and L3 of a column share one position). Filtering (trainable, runs inside
the network): a log stage I' = s * log(I + softplus(b)); L1 and L2 get a temporal high-pass
(I' minus a running mean), L3 a temporal low-pass (the running mean). Rates are sigmoids of
trainable parameters; the running means start at the first frame, so L1/L2 begin at 0.
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

BLUR = 5


def unique_positions(xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distinct (x, y) rows (sorted) and, per input row, the index of its position."""
    rounded = np.round(np.asarray(xy, dtype=np.float64), 9)
    positions, inverse = np.unique(rounded, axis=0, return_inverse=True)
    return positions.astype(np.float32), inverse.reshape(-1).astype(np.int64)


def sample_eye(images: torch.Tensor, positions: torch.Tensor) -> torch.Tensor:
    """Blurred intensities at ``positions``: images (B, H, W) uint8, positions (P, 2) -> (B, P)."""
    batch = images.shape[0]
    pixels = images.to(torch.float32).unsqueeze(1) / 255.0
    blurred = F.avg_pool2d(pixels, BLUR, stride=1, padding=BLUR // 2, count_include_pad=False)
    # grid_sample's y runs down the image; the positions' y runs up.
    grid = torch.stack([positions[:, 0], -positions[:, 1]], dim=-1).view(1, 1, -1, 2)
    sampled = F.grid_sample(
        blurred,
        grid.expand(batch, -1, -1, -1),
        mode="bilinear",
        padding_mode="zeros",
        align_corners=True,
    )
    return sampled.view(batch, -1)


class RetinaFilters(nn.Module):
    """Trainable log stage and temporal filters over P sampled positions."""

    def __init__(self, rate_init: tuple[float, float, float] = (0.5, 0.5, 0.1)) -> None:
        super().__init__()
        self.log_scale = nn.Parameter(torch.tensor(1.0))
        self.log_bias = nn.Parameter(torch.tensor(0.01))
        # Raw parameters; the EMA rates are their sigmoids (0.62, 0.62, 0.52 at init).
        self.rate = nn.Parameter(torch.tensor(rate_init))

    def forward(
        self, intensity: torch.Tensor, state: torch.Tensor | None
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        """intensity (B, P) in [0, 1]; state (3, B, P) or None at a sequence start.

        Returns L1, L2, L3 drives, each (B, P), and the new state (3, B, P).
        """
        value = self.log_scale * torch.log(intensity + F.softplus(self.log_bias))
        if state is None:
            state = value.detach().unsqueeze(0).expand(3, -1, -1)
        rate = torch.sigmoid(self.rate).view(3, 1, 1)
        state = (1 - rate) * state + rate * value.unsqueeze(0)
        return value - state[0], value - state[1], state[2], state
