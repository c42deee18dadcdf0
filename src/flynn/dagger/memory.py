"""Peak host memory of a training job, from the sizes that drive it (for the rule's mem_mb).

A training step holds one micro-batch (``batch_chunks / accumulation`` chunks of ``burn_in +
unroll`` steps) in autograd: the CNNs keep every backbone activation of every frame, the
connectome models one state vector of every neuron per step and chunk. So the peak is a base
(interpreter, libraries, the model and its optimiser, the DAgger pool) plus a cost per
chunk-step, per neuron for the connectome models. The coefficients are fitted to peaks measured
by Snakemake's benchmarks at two sizes (docs/paper-scale.md, "The paper's sizes, run here");
the allocator keeps freed memory in the process (flynn.jobrun.allocator), which they include.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from flynn import roster
from flynn.dagger.settings import dagger_settings

# Fitted to the peaks (Snakemake's max_rss) of the default run (micro-batches of 8 and 16 chunks,
# 4,000 neurons) and of the paper-size run (micro-batch 64, 139,255 neurons, 5.3 M edges):
# EfficientNet 4,379 / 21,553 MB, MobileNet 2,979 / 12,546 MB, the connectome models 1,349 /
# 5,661 MB (the largest of the three), each the largest over the model's jobs: EfficientNet's
# second iteration peaked 2.8 GB above its first with the same work (flynn.jobrun.allocator keeps
# freed memory in the process, and its heap fragments).
# Per model, in the roster's costs (flynn.roster.Costs): the MB of the process before its first
# step (libraries, model, optimiser and pool; the connectome models' shared value, to which
# each edge adds below) and, for the CNNs, the MB per chunk-step of one micro-batch (both
# 30 x 30 eyes through the backbone).
# Bytes per neuron and chunk-step (connectome models: the states autograd keeps).
BYTES_PER_NEURON_STEP = 3.6
# Bytes per connectome edge: the CSR values, their gradient and the optimiser's two moments.
BYTES_PER_EDGE = 40.0
# Rounding up of the estimate into a request: slack for the pool's growth over iterations.
HEADROOM = 1.25


def training_peak_mb(
    config: Mapping[str, Any], model: str, n_neurons: int = 0, n_edges: int = 0
) -> float:
    """Estimated peak RSS in MB of ``model``'s training job under ``config``.

    ``n_neurons`` / ``n_edges`` size the connectome models' wiring (ignored for the CNNs).
    """
    settings = dagger_settings(config, model)
    micro_batch = -(-settings.batch_chunks // settings.accumulation)
    chunk_steps = micro_batch * settings.train.chunk
    costs = roster.by_name(model).costs
    if costs.train_mb_per_chunk_step is not None:
        return costs.train_base_mb + costs.train_mb_per_chunk_step * chunk_steps
    activations = BYTES_PER_NEURON_STEP * n_neurons * chunk_steps / 1e6
    return costs.train_base_mb + BYTES_PER_EDGE * n_edges / 1e6 + activations


def training_request_mb(
    config: Mapping[str, Any], model: str, n_neurons: int = 0, n_edges: int = 0
) -> int:
    """The mem_mb a training job asks for: the estimated peak with headroom, in whole GB."""
    peak = training_peak_mb(config, model, n_neurons, n_edges) * HEADROOM
    return int(-(-peak // 1000) * 1000)
