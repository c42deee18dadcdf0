"""FLYNN and SmallWorldNet: a leaky recurrent network on a wiring's sparse matrix.

    h(t+1) = alpha * h(t) + (1 - alpha) * tanh(W h(t) + x(t) + b)

W has trainable values on the wiring's nonzeros only (rows = post, cols = pre), b one bias per
neuron, alpha one trainable retention per leak class (cell type), kept in (alpha_min,
alpha_max). One network step per environment step; h starts at zero. Inputs x(t) reach only
the port neurons: L1/L2/L3 from the retina, the head bristles from the touch flags, the
Johnston's-organ neurons from the wind through an MLP. The command is read from the
descending neurons by an MLP, tanh-bounded.

Shapes: the state h is neuron-major, (n, B), so that the sparse product reads and writes
contiguous rows (about 1.6x faster than (B, n) at batch 64); compact input (B, P_left + P_right
+ 4) = intensities at the left and right eye's column positions, wind (cos, sin), touch (left,
right).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import torch
from scipy.sparse.csgraph import reverse_cuthill_mckee
from torch import nn

from flynn.config import schema_defaults, typed
from flynn.io import Connectome
from flynn.models.policy import Policy, State
from flynn.models.retina import RetinaFilters, sample_eye, sampling_matrix, unique_positions
from flynn.models.sparse import CSRPattern, csr_matmul, spmm


class _Recompute(torch.autograd.Function):
    """Run a segment of steps without keeping its activations; recompute them in backward.

    torch.utils.checkpoint (non-reentrant) still let memory grow with the chunk length here
    (~0.1 GB per step at full size), so this is the plain reentrant scheme: forward under
    no_grad, backward re-runs the segment with grad and back-propagates through it. Parameter
    gradients are accumulated directly by that inner backward (so use .backward(), not
    torch.autograd.grad); the parameters are passed in only so that the outputs require grad.
    """

    @staticmethod
    def forward(ctx, run, h, drives, *parameters):
        ctx.run = run
        ctx.save_for_backward(h, drives)
        with torch.no_grad():
            return run(h, drives)

    @staticmethod
    def backward(ctx, grad_descending, grad_h):
        h, drives = ctx.saved_tensors
        h = h.detach().requires_grad_(True)
        drives = drives.detach().requires_grad_(True)
        with torch.enable_grad():
            outputs = ctx.run(h, drives)
        pairs = [
            (o, g)
            for o, g in zip(outputs, (grad_descending, grad_h), strict=True)
            if g is not None and o.requires_grad
        ]
        torch.autograd.backward([o for o, _ in pairs], [g for _, g in pairs])
        return (None, h.grad, drives.grad, *([None] * (len(ctx.needs_input_grad) - 3)))


# Retina channel per eye type: L1, L2 high-pass; L3 low-pass (RetinaFilters' outputs).
RETINA_CHANNEL = {"L1": 0, "L2": 1, "L3": 2}
GAINS = ("L1", "L2", "L3", "touch", "wind")


@dataclass(frozen=True)
class ConnectomeModelConfig:
    """Constants of the connectome RNN (``models.wired``; defaults in the schema only)."""

    alpha_init: float  # retention; the authors' update rate 0.208 = 1 - alpha
    alpha_min: float
    alpha_max: float
    wind_hidden: int
    readout_hidden: tuple[int, int]
    checkpoint_segment: int  # steps per recomputed segment in forward_sequence
    neuron_order: str  # "file" or "rcm": the neurons' order inside the model


def neuron_order(weight: sp.csr_matrix, method: str) -> np.ndarray | None:
    """The model's neuron order as file indices (internal position -> neuron idx), or None to
    keep the wiring's. ``rcm``: reverse Cuthill-McKee of W + W^T, which pulls each neuron's
    partners close to it, so that the rows of h a sparse-product row reads are near in memory.
    Deterministic for a given wiring."""
    if method == "file":
        return None
    if method == "rcm":
        # The pattern only: signed values could cancel in W + W^T.
        pattern = (weight != 0).astype(np.float32)
        symmetric = (pattern + pattern.T).tocsr()
        return np.asarray(reverse_cuthill_mckee(symmetric, symmetric_mode=True), dtype=np.int64)
    raise ValueError(f"models.wired.neuron_order: {method!r} (expected file or rcm)")


def default_model_config() -> ConnectomeModelConfig:
    """``models.wired`` at its schema defaults."""
    section = schema_defaults()["models"]["wired"]
    return typed(ConnectomeModelConfig, section, "models.wired")


@dataclass(frozen=True)
class PortMap:
    """Where the inputs enter a wiring's neurons and where the command is read, as the model's
    neuron positions (``internal[file index]``).

    positions: per eye ("left", "right"), its P_side distinct column positions (P_side, 2)
    float32 (x, y in [-1, 1]), sorted; the compact input holds the left eye's intensities at
    these positions, then the right eye's (P = P_left + P_right).
    eye_idx, eye_pos, eye_channel: (E,) int64 for the E eye neurons (L1, L2, L3 of both eyes,
    left eye first): the neuron, its column position in 0..P - 1 and its retina channel
    (RETINA_CHANNEL: 0 = L1, 1 = L2, 2 = L3). The L1, L2 and L3 neurons of a column share a
    position, so they see one intensity through their own filters.
    populations: "bristle_left", "bristle_right", "jo", "descending": (k,) int64 neurons of
    each population, in file order.
    """

    positions: dict[str, np.ndarray]
    eye_idx: np.ndarray
    eye_pos: np.ndarray
    eye_channel: np.ndarray
    populations: dict[str, np.ndarray]

    @property
    def n_positions(self) -> int:
        """P: the eye intensities at the head of the compact input."""
        return sum(len(positions) for positions in self.positions.values())


def port_map(wiring: Connectome, internal: np.ndarray) -> PortMap:
    """The port neurons of ``wiring`` at the model's positions: ``internal`` (n,) int64 maps
    a file index to its position inside the model (``neuron_order``). Eye neurons are the
    ports with finite (x, y); raises ValueError for an eye population whose cell type has no
    retina channel."""
    ports = wiring.ports
    eyes = ports[np.isfinite(ports["x"].to_numpy())]
    positions, eye_idx, eye_pos, eye_channel = {}, [], [], []
    offset = 0
    for side in ("left", "right"):
        rows = eyes[eyes["population"].str.endswith(f"_{side}")]
        positions[side], inverse = unique_positions(rows[["x", "y"]].to_numpy())
        for population in rows["population"]:
            cell_type = population.rsplit("_", 1)[0]
            if cell_type not in RETINA_CHANNEL:
                raise ValueError(
                    f"eye population {population!r}: no retina channel for type {cell_type!r}"
                )
            eye_channel.append(RETINA_CHANNEL[cell_type])
        eye_idx.append(internal[rows["idx"].to_numpy()])
        eye_pos.append(inverse + offset)
        offset += len(positions[side])
    populations = {
        name: internal[np.asarray(wiring.population(name))]
        for name in ("bristle_left", "bristle_right", "jo", "descending")
    }
    return PortMap(
        positions,
        np.concatenate(eye_idx),
        np.concatenate(eye_pos),
        np.asarray(eye_channel, dtype=np.int64),
        populations,
    )


class ConnectomeRNN(Policy):
    """The connectome network with its retina, wind MLP and readout."""

    def __init__(
        self, wiring: Connectome, cfg: ConnectomeModelConfig | None = None, name: str = "flynn"
    ) -> None:
        super().__init__()
        cfg = cfg or default_model_config()
        self.cfg = cfg
        self.name = name
        self.n_neurons = wiring.n_neurons
        weight = wiring.weight.tocsr()
        order = neuron_order(weight, cfg.neuron_order)
        # Port and population indices below are file indices; ``internal`` maps them to the
        # model's positions, and hidden_state() maps back (``_file_position``).
        internal = np.arange(self.n_neurons) if order is None else np.argsort(order)
        if order is not None:
            weight = weight[order][:, order].tocsr()
            self.register_buffer(
                "_file_position", torch.as_tensor(internal, dtype=torch.long), persistent=False
            )
        else:
            self._file_position = None
        weight.sort_indices()
        pattern = CSRPattern.from_scipy(weight)
        for key in ("crow", "col", "crow_t", "col_t", "to_transposed"):
            # Not saved in checkpoints: the structure is re-derived from the wiring files.
            self.register_buffer(f"_pattern_{key}", getattr(pattern, key), persistent=False)
        self._shape = pattern.shape
        self.weight_values = nn.Parameter(torch.as_tensor(weight.data, dtype=torch.float32))
        self.bias = nn.Parameter(torch.zeros(self.n_neurons))
        leak_class = wiring.neurons.sort_values("idx")["leak_class"].to_numpy()
        if order is not None:
            leak_class = leak_class[order]
        leak_class = torch.tensor(leak_class, dtype=torch.long)
        self.register_buffer("leak_class", leak_class)
        fraction = (cfg.alpha_init - cfg.alpha_min) / (cfg.alpha_max - cfg.alpha_min)
        self.leak_logit = nn.Parameter(
            torch.full((int(leak_class.max()) + 1,), math.log(fraction / (1 - fraction)))
        )

        ports = port_map(wiring, internal)
        self._register_ports(ports)
        self.retina = RetinaFilters()
        self.gains = nn.Parameter(torch.ones(len(GAINS)))
        n_jo, n_dn = len(ports.populations["jo"]), len(ports.populations["descending"])
        self.wind_mlp = nn.Sequential(
            nn.Linear(2, cfg.wind_hidden), nn.ReLU(), nn.Linear(cfg.wind_hidden, n_jo)
        )
        h1, h2 = cfg.readout_hidden
        self.readout = nn.Sequential(
            nn.Linear(n_dn, h1), nn.ReLU(), nn.Linear(h1, h2), nn.ReLU(), nn.Linear(h2, 2)
        )
        self.encoded_size = self.n_positions + 4
        self._samplers: dict = {}

    def _register_ports(self, ports: PortMap) -> None:
        """The port map as buffers (moved with the model, saved in checkpoints): the eyes'
        column positions, the eye neurons' indices, positions and channels, each population's
        neurons, and ``port_idx`` (M,), the neurons the port drive (B, M) feeds."""
        for side in ("left", "right"):
            self.register_buffer(f"positions_{side}", torch.as_tensor(ports.positions[side]))
        self.eye_sizes = {side: len(ports.positions[side]) for side in ("left", "right")}
        self.n_positions = ports.n_positions
        self.register_buffer("eye_idx", torch.as_tensor(ports.eye_idx, dtype=torch.long))
        self.register_buffer("eye_pos", torch.as_tensor(ports.eye_pos, dtype=torch.long))
        self.register_buffer("eye_channel", torch.as_tensor(ports.eye_channel, dtype=torch.long))
        populations = {
            name: torch.tensor(idx, dtype=torch.long) for name, idx in ports.populations.items()
        }
        for key, value in populations.items():
            self.register_buffer(f"{key}_idx", value)
        # In the order ``_assemble_drive`` concatenates the drives: eyes, bristles, JO.
        self.register_buffer(
            "port_idx",
            torch.cat(
                [
                    self.eye_idx,
                    populations["bristle_left"],
                    populations["bristle_right"],
                    populations["jo"],
                ]
            ),
        )

    # -- pieces --------------------------------------------------------------------------------
    @property
    def pattern(self) -> CSRPattern:
        return CSRPattern(
            self._shape,
            self._pattern_crow,
            self._pattern_col,
            self._pattern_crow_t,
            self._pattern_col_t,
            self._pattern_to_transposed,
        )

    def alpha(self) -> torch.Tensor:
        """Retention per neuron (n,), shared within a leak class."""
        cfg = self.cfg
        per_class = cfg.alpha_min + (cfg.alpha_max - cfg.alpha_min) * torch.sigmoid(self.leak_logit)
        return per_class[self.leak_class]

    @torch.no_grad()
    def encode(self, observation: Mapping[str, np.ndarray]) -> np.ndarray:
        """(B, P_left + P_right + 4): eye intensities at the column positions, wind, touch."""
        device = self.positions_left.device
        left = torch.as_tensor(observation["left"], device=device)
        right = torch.as_tensor(observation["right"], device=device)
        left = sample_eye(left, self._sampler("left", left.shape[-2:]))
        right = sample_eye(right, self._sampler("right", right.shape[-2:]))
        wind = torch.as_tensor(observation["wind"], dtype=torch.float32, device=device)
        touch = torch.as_tensor(observation["collision"], dtype=torch.float32, device=device)
        return torch.cat([left, right, wind, touch], dim=1).cpu().numpy()

    def port_drive(
        self, compact: torch.Tensor, retina_state: torch.Tensor | None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Input values (B, M) for the M port neurons (``port_idx``; repeats add up) and the
        new retina state."""
        intensity = compact[:, : self.n_positions]
        l1, l2, l3, retina_state = self.retina(intensity, retina_state)
        return self._assemble_drive(compact, (l1, l2, l3)), retina_state

    def port_drive_sequence(self, compact: torch.Tensor) -> torch.Tensor:
        """``port_drive`` over whole chunks: compact (B, T, D) from a sequence start -> port
        drives (B, T, M). The retina's filters step in time; the log stage, the gathers and
        the wind MLP run once over all T steps instead of once per step."""
        intensity = compact[..., : self.n_positions]
        return self._assemble_drive(compact, self.retina.forward_sequence(intensity))

    def _assemble_drive(
        self, compact: torch.Tensor, retina: tuple[torch.Tensor, torch.Tensor, torch.Tensor]
    ) -> torch.Tensor:
        """Port drives (..., M) from compact inputs (..., D) and the retina's L1, L2, L3
        outputs (..., P): eye channels at their positions, touch, wind through its MLP."""
        lead = compact.shape[:-1]
        wind = compact[..., self.n_positions : self.n_positions + 2]
        touch = compact[..., self.n_positions + 2 : self.n_positions + 4]
        channels = torch.stack(retina, dim=-2)  # (..., 3, P)
        eye = channels[..., self.eye_channel, self.eye_pos] * self.gains[self.eye_channel]
        n_left, n_right = self.bristle_left_idx.numel(), self.bristle_right_idx.numel()
        return torch.cat(
            [
                eye,
                self.gains[3] * touch[..., :1].expand(*lead, n_left),
                self.gains[3] * touch[..., 1:].expand(*lead, n_right),
                self.gains[4] * self.wind_mlp(wind),
            ],
            dim=-1,
        )

    def _sampler(self, side: str, size: tuple[int, int]) -> torch.Tensor:
        """The eye's sparse sampling matrix for images of ``size`` (built once per size)."""
        positions = getattr(self, f"positions_{side}")
        key = (side, tuple(size), positions.device)
        if key not in self._samplers:
            matrix = sampling_matrix(positions.cpu().numpy(), *size)
            self._samplers[key] = matrix.to(positions.device)
        return self._samplers[key]

    def inputs(
        self, compact: torch.Tensor, retina_state: torch.Tensor | None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """External input x (n, B), nonzero only at port neurons, and the new retina state."""
        values, retina_state = self.port_drive(compact, retina_state)
        x = values.new_zeros(self.n_neurons, values.shape[0])
        return x.index_add(0, self.port_idx, values.t()), retina_state

    # -- policy interface ----------------------------------------------------------------------
    def initial_state(self, batch_size: int) -> State:
        return {
            "h": torch.zeros(self.n_neurons, batch_size, device=self.bias.device),
            "retina": None,
        }

    def _advance(
        self, h: torch.Tensor, drive: torch.Tensor, alpha: torch.Tensor | None = None
    ) -> torch.Tensor:
        """One network step on the neuron-major state h (n, B); ``drive`` (B, M) feeds the
        port neurons; ``alpha`` (n, 1) is ``alpha()`` when a caller steps many times. The
        input is added at the ports only: no dense (n, B) x is built."""
        if alpha is None:
            alpha = self.alpha().unsqueeze(1)
        if torch.is_grad_enabled():
            recurrent = csr_matmul(self.weight_values, h, self.pattern)
            pre = recurrent.index_add(0, self.port_idx, drive.t()) + self.bias.unsqueeze(1)
            return alpha * h + (1 - alpha) * torch.tanh(pre)
        # Rollouts: the same arithmetic with fewer passes over (n, B): the bias rides in the
        # sparse product (addmm), the rest is in place; lerp(h, y, 1 - a) = a h + (1 - a) y.
        bias = self.bias.unsqueeze(1).expand(-1, h.shape[1])
        pre = spmm(self.pattern.matrix(self.weight_values), h, bias)
        pre.index_add_(0, self.port_idx, drive.t()).tanh_()
        return torch.lerp(h, pre, 1 - alpha)

    def command(self, h: torch.Tensor) -> torch.Tensor:
        """Wheel command (B, 2) from the descending neurons of h (n, B)."""
        return torch.tanh(self.readout(h[self.descending_idx].t()))

    def step(self, compact: torch.Tensor, state: State) -> tuple[torch.Tensor, State]:
        drive, retina = self.port_drive(compact.to(torch.float32), state["retina"])
        h = self._advance(state["h"], drive)
        return self.command(h), {"h": h, "retina": retina}

    def hidden_state(self) -> np.ndarray:
        """(B, n) neuron states in the wiring's neuron order: the stored state is neuron-major
        (n, B), in the model's order."""
        if self._state is None:
            raise RuntimeError("call reset(batch_size) before hidden_state()")
        h = self._state["h"].detach()
        if self._file_position is not None:
            h = h.index_select(0, self._file_position)
        return h.t().float().cpu().numpy()

    def population_activity(self, row: int) -> dict[str, float]:
        """Mean |h| of each sensory population and of the descending neurons in the running
        episode ``row`` (``flynn episode --model`` plots them over time)."""
        if self._state is None:
            raise RuntimeError("call reset(batch_size) before population_activity()")
        h = self._state["h"][:, row].detach().abs().float()
        left = self.eye_pos < self.eye_sizes["left"]
        groups = {
            "left eye": self.eye_idx[left],
            "right eye": self.eye_idx[~left],
            "bristles": torch.cat([self.bristle_left_idx, self.bristle_right_idx]),
            "JO": self.jo_idx,
            "descending": self.descending_idx,
        }
        return {name: float(h[idx].mean()) if idx.numel() else 0.0 for name, idx in groups.items()}

    def eye_columns(self) -> dict[str, np.ndarray]:
        """Each eye's column positions (P_side, 2), x and y in [-1, 1]: where the encoded
        input's intensities are sampled, left eye first."""
        return {
            side: getattr(self, f"positions_{side}").detach().cpu().numpy()
            for side in ("left", "right")
        }

    def select_rows(self, state: State, rows: torch.Tensor) -> State:
        """The state is neuron-major: episodes are dim 1 of ``h`` (n, B) and of the retina's."""
        retina = state["retina"]
        return {
            "h": state["h"].index_select(1, rows),
            "retina": None if retina is None else retina.index_select(1, rows),
        }

    def _segment(self, h: torch.Tensor, drives: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Steps of h (n, B) under port drives (B, S, M) -> the descending neurons' states
        (B, S, n_descending) and the last h."""
        alpha = self.alpha().unsqueeze(1)
        descending = []
        for t in range(drives.shape[1]):
            h = self._advance(h, drives[:, t], alpha)
            descending.append(h[self.descending_idx].t())
        return torch.stack(descending, dim=1), h

    def forward_sequence(self, compact: torch.Tensor) -> torch.Tensor:
        """Commands (B, T, 2) for compact inputs (B, T, D). With grad enabled, segments of
        ``checkpoint_segment`` steps are recomputed in backward, so memory grows with
        T / segment instead of T. The inputs' side (retina, wind MLP) and the readout run
        once over the whole chunk; only the recurrence steps."""
        compact = compact.to(torch.float32)
        drives = self.port_drive_sequence(compact)
        h = self.initial_state(compact.shape[0])["h"]
        descending = []
        segment = max(1, self.cfg.checkpoint_segment)
        recompute = torch.is_grad_enabled() and segment < compact.shape[1]
        parameters = [self.weight_values, self.bias, self.leak_logit]
        for start in range(0, compact.shape[1], segment):
            chunk = drives[:, start : start + segment]
            if recompute:
                states, h = _Recompute.apply(self._segment, h, chunk, *parameters)
            else:
                states, h = self._segment(h, chunk)
            descending.append(states)
        return torch.tanh(self.readout(torch.cat(descending, dim=1)))
