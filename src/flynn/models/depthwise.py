"""Depthwise convolutions whose weight gradient runs as one multiply-sum per kernel tap where
the map is smaller than the kernel.

EfficientNet-B0 and MobileNetV3 on the baselines' 30 x 60 frames end on maps of 1 x 2 to
4 x 8 pixels. There the CPU's stock depthwise weight gradient (oneDNN) takes a slow generic
path: a 5 x 5 layer on 576 frames of 1152 x 1 x 2 took 0.37 s, for some 35 MFLOP, about 80 %
of the whole convolution backward of a training step. Here each kernel tap that meets the input
at all is one multiply-sum over the channels-last activations (on a 1 x 2 map, 3 of a 5 x 5
kernel's 25 taps). Where the map is at least the kernel's size on both sides, the stock path is
the faster one and is kept (``benchmarks/hot_paths.py`` measures both per layer).

The forward pass and the input's gradient are the stock ones, to the bit; the weight gradient
differs from the stock one by float rounding (about 1e-6 relative, tested). Its sums run in
torch's own reductions, which portable mode pins to one kernel on every CPU.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn


def _tap_range(size_in: int, size_out: int, tap: int, stride: int, padding: int):
    """Output and input slices that kernel offset ``tap`` connects along one axis, or None
    when it meets only padding."""
    first = max(0, math.ceil((padding - tap) / stride))
    last = min(size_out - 1, (size_in - 1 + padding - tap) // stride)
    if last < first:
        return None
    start = first * stride + tap - padding
    return slice(first, last + 1), slice(start, start + (last - first) * stride + 1, stride)


class _DepthwiseTaps(torch.autograd.Function):
    """Depthwise conv2d (no bias, dilation 1): stock forward and input gradient, the weight
    gradient per kernel tap."""

    @staticmethod
    def forward(ctx, x, weight, stride: int, padding: int):
        ctx.save_for_backward(x, weight)
        ctx.stride, ctx.padding = stride, padding
        return F.conv2d(x, weight, None, stride, padding, 1, weight.shape[0])

    @staticmethod
    def backward(ctx, grad_output):
        x, weight = ctx.saved_tensors
        stride, padding = ctx.stride, ctx.padding
        grad_input = grad_weight = None
        if ctx.needs_input_grad[0]:
            grad_input = torch.ops.aten.convolution_backward(
                grad_output,
                x,
                weight,
                None,
                (stride, stride),
                (padding, padding),
                (1, 1),
                False,
                (0, 0),
                weight.shape[0],
                [True, False, False],
            )[0]
        if ctx.needs_input_grad[1]:
            grad_weight = tap_weight_gradient(x, grad_output, weight.shape[2:], stride, padding)
        return grad_input, grad_weight, None, None


def tap_weight_gradient(
    x: torch.Tensor,
    grad_output: torch.Tensor,
    kernel: tuple[int, int],
    stride: int,
    padding: int,
) -> torch.Tensor:
    """The depthwise weight gradient (C, 1, kh, kw) from the input x (N, C, H, W) and the
    output's gradient (N, C, OH, OW): per tap (i, j), the sum over frames and output pixels of
    grad_output times the input pixel that tap reads."""
    # (N, H, W, C) views: channels-last storage makes them contiguous.
    inputs, grads = x.permute(0, 2, 3, 1), grad_output.permute(0, 2, 3, 1)
    height, width = inputs.shape[1:3]
    out_height, out_width = grads.shape[1:3]
    grad = torch.zeros(*kernel, x.shape[1], dtype=x.dtype, device=x.device)  # (kh, kw, C)
    for i in range(kernel[0]):
        rows = _tap_range(height, out_height, i, stride, padding)
        if rows is None:
            continue
        for j in range(kernel[1]):
            columns = _tap_range(width, out_width, j, stride, padding)
            if columns is not None:
                product = grads[:, rows[0], columns[0]] * inputs[:, rows[1], columns[1]]
                grad[i, j] = product.sum((0, 1, 2))
    return grad.permute(2, 0, 1).unsqueeze(1).contiguous()


class TapDepthwiseConv2d(nn.Conv2d):
    """An ``nn.Conv2d`` with groups = channels whose weight gradient runs per kernel tap on
    maps smaller than the kernel (same parameters and state dict as the layer it replaces)."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        kernel_height, kernel_width = self.kernel_size
        if (x.shape[2] >= kernel_height and x.shape[3] >= kernel_width) or not (
            torch.is_grad_enabled() and self.weight.requires_grad
        ):
            return super().forward(x)
        return _DepthwiseTaps.apply(x, self.weight, self.stride[0], self.padding[0])


def is_plain_depthwise(layer: nn.Module) -> bool:
    """A depthwise conv2d the tap path computes: square stride and padding, no bias or
    dilation, zero padding."""
    return (
        type(layer) is nn.Conv2d
        and layer.groups == layer.in_channels == layer.out_channels > 1
        and layer.bias is None
        and layer.dilation == (1, 1)
        and layer.padding_mode == "zeros"
        and layer.stride[0] == layer.stride[1]
        and isinstance(layer.padding, tuple)
        and layer.padding[0] == layer.padding[1]
    )


def use_tap_backward(network: nn.Module) -> int:
    """Turn every plain depthwise conv2d of ``network`` into a :class:`TapDepthwiseConv2d` in
    place (parameters kept); returns how many."""
    changed = 0
    for layer in network.modules():
        if is_plain_depthwise(layer):
            layer.__class__ = TapDepthwiseConv2d
            changed += 1
    return changed
