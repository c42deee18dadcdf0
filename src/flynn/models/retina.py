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
import scipy.sparse as sp
import torch
import torch.nn.functional as F
from torch import nn

BLUR = 5


def unique_positions(xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distinct (x, y) rows (sorted) and, per input row, the index of its position."""
    rounded = np.round(np.asarray(xy, dtype=np.float64), 9)
    positions, inverse = np.unique(rounded, axis=0, return_inverse=True)
    return positions.astype(np.float32), inverse.reshape(-1).astype(np.int64)


def sampling_matrix(positions: np.ndarray, height: int, width: int) -> torch.Tensor:
    """The encoder as one sparse (P, H * W) matrix: blur then bilinear sampling, both linear.

    Row p holds, for each of the 4 pixels around position p (grid_sample, align_corners=True,
    y up), its bilinear weight spread evenly over that pixel's 5 x 5 blur window clipped to
    the image (avg_pool2d with count_include_pad=False). Applying it costs O(P * 100) per image
    instead of blurring all H * W pixels.
    """
    positions = np.asarray(positions, dtype=np.float64)
    u = (positions[:, 0] + 1) / 2 * (width - 1)  # column
    v = (1 - positions[:, 1]) / 2 * (height - 1)  # row (image y runs down)
    u0, v0 = np.floor(u).astype(np.int64), np.floor(v).astype(np.int64)
    rows, cols, weights = [], [], []
    half = BLUR // 2
    for du in (0, 1):
        for dv in (0, 1):
            cu, cv = u0 + du, v0 + dv
            bilinear = (1 - np.abs(u - cu)) * (1 - np.abs(v - cv))
            inside = (cu >= 0) & (cu < width) & (cv >= 0) & (cv < height) & (bilinear > 0)
            lo_u, hi_u = np.maximum(cu - half, 0), np.minimum(cu + half, width - 1)
            lo_v, hi_v = np.maximum(cv - half, 0), np.minimum(cv + half, height - 1)
            count = (hi_u - lo_u + 1) * (hi_v - lo_v + 1)
            for ou in range(-half, half + 1):
                for ov in range(-half, half + 1):
                    pu, pv = cu + ou, cv + ov
                    ok = inside & (pu >= lo_u) & (pu <= hi_u) & (pv >= lo_v) & (pv <= hi_v)
                    rows.append(np.flatnonzero(ok))
                    cols.append((pv * width + pu)[ok])
                    weights.append((bilinear / np.maximum(count, 1))[ok])
    matrix = sp.csr_matrix(
        (np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))),
        shape=(len(positions), height * width),
    )  # duplicates (shared window pixels) are summed
    matrix.sum_duplicates()
    return torch.sparse_csr_tensor(
        torch.as_tensor(matrix.indptr.astype(np.int32)),
        torch.as_tensor(matrix.indices.astype(np.int32)),
        torch.as_tensor(matrix.data.astype(np.float32)),
        size=matrix.shape,
        check_invariants=False,
    )


def sample_eye(images: torch.Tensor, matrix: torch.Tensor) -> torch.Tensor:
    """Blurred intensities in [0, 1]: images (B, H, W) uint8, matrix (P, H * W) -> (B, P)."""
    pixels = images.reshape(images.shape[0], -1).to(torch.float32).t().contiguous() / 255.0
    return (matrix @ pixels).t()


class RetinaFilters(nn.Module):
    """Trainable log stage and temporal filters over P sampled positions."""

    def __init__(self, rate_init: tuple[float, float, float] = (0.5, 0.5, 0.1)) -> None:
        super().__init__()
        self.log_scale = nn.Parameter(torch.tensor(1.0))
        self.log_bias = nn.Parameter(torch.tensor(0.01))
        # Raw parameters; the EMA rates are their sigmoids (0.62, 0.62, 0.52 at init).
        self.rate = nn.Parameter(torch.tensor(rate_init))

    def log_stage(self, intensity: torch.Tensor) -> torch.Tensor:
        """I' = s * log(I + softplus(b)), elementwise on intensities of any shape."""
        return self.log_scale * torch.log(intensity + F.softplus(self.log_bias))

    def forward(
        self, intensity: torch.Tensor, state: torch.Tensor | None
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        """intensity (B, P) in [0, 1]; state (3, B, P) or None at a sequence start.

        Returns L1, L2, L3 drives, each (B, P), and the new state (3, B, P).
        """
        value = self.log_stage(intensity)
        if state is None:
            state = value.detach().unsqueeze(0).expand(3, -1, -1)
        rate = torch.sigmoid(self.rate).view(3, 1, 1)
        state = (1 - rate) * state + rate * value.unsqueeze(0)
        return value - state[0], value - state[1], state[2], state

    def forward_sequence(
        self, intensity: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """``forward`` over whole sequences from their start: intensity (B, T, P) -> L1, L2,
        L3 drives, each (B, T, P). The same arithmetic; only the running means step in time."""
        value = self.log_stage(intensity)
        rate = torch.sigmoid(self.rate).view(3, 1, 1)
        state = value[:, 0].detach().unsqueeze(0).expand(3, -1, -1)
        states = []
        for t in range(value.shape[1]):
            state = (1 - rate) * state + rate * value[:, t].unsqueeze(0)
            states.append(state)
        means = torch.stack(states, dim=2)  # (3, B, T, P)
        return value - means[0], value - means[1], means[2]
