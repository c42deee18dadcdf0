"""The depthwise layers' per-tap weight gradient against the stock convolution."""

import pytest
import torch
import torch.nn.functional as F
from torch import nn

from flynn.models.depthwise import TapDepthwiseConv2d, is_plain_depthwise, use_tap_backward
from flynn.models.vision_gru import VisionGRU

# (input height, width, kernel, stride): every geometry of the two backbones on 30 x 60
# frames where the map is smaller than the kernel, and odd sizes around them.
GEOMETRIES = [(1, 2, 5, 1), (1, 2, 3, 1), (2, 4, 5, 2), (2, 4, 3, 1), (4, 8, 5, 1), (3, 7, 5, 2)]


def _stock_and_taps(height, width, kernel, stride, channels=24, frames=6):
    generator = torch.Generator().manual_seed(height * 100 + width * 10 + kernel + stride)
    x = torch.randn(frames, channels, height, width, generator=generator)
    x = x.contiguous(memory_format=torch.channels_last)
    stock = nn.Conv2d(channels, channels, kernel, stride, kernel // 2, groups=channels, bias=False)
    with torch.no_grad():
        stock.weight.copy_(torch.randn(stock.weight.shape, generator=generator))
    taps = nn.Conv2d(channels, channels, kernel, stride, kernel // 2, groups=channels, bias=False)
    taps.load_state_dict(stock.state_dict())
    assert use_tap_backward(taps) == 1 and type(taps) is TapDepthwiseConv2d
    results = []
    for layer in (stock, taps):
        inputs = x.clone().requires_grad_()
        out = layer(inputs)
        upstream = torch.randn(out.shape, generator=torch.Generator().manual_seed(1))
        out.backward(upstream.contiguous(memory_format=torch.channels_last))
        results.append((out.detach(), inputs.grad, layer.weight.grad))
    return results


@pytest.mark.parametrize(("height", "width", "kernel", "stride"), GEOMETRIES)
def test_forward_and_input_gradient_are_the_stock_ones_and_the_weight_gradient_agrees(
    height, width, kernel, stride
):
    (out, grad_x, grad_w), (tap_out, tap_grad_x, tap_grad_w) = _stock_and_taps(
        height, width, kernel, stride
    )
    assert torch.equal(tap_out, out)
    assert torch.equal(tap_grad_x, grad_x)
    assert tap_grad_w.shape == grad_w.shape
    torch.testing.assert_close(tap_grad_w, grad_w, rtol=1e-5, atol=1e-5)
    # Taps that meet only padding contribute nothing: on a 1 x 2 map only a kernel's middle
    # row has a gradient.
    if height == 1:
        outer = [row for row in range(kernel) if row != kernel // 2]
        assert not tap_grad_w[:, :, outer].any() and tap_grad_w[:, :, kernel // 2].any()


def test_the_weight_gradient_is_a_sum_over_frames_and_pixels():
    """Against the definition, written out: d(sum out * g) / dw[c, i, j]."""
    x = torch.arange(2 * 3 * 1 * 2, dtype=torch.float32).reshape(2, 3, 1, 2) / 7
    x = x.contiguous(memory_format=torch.channels_last)
    layer = nn.Conv2d(3, 3, 3, 1, 1, groups=3, bias=False)
    use_tap_backward(layer)
    out = layer(x)
    g = torch.ones_like(out)
    out.backward(g)
    padded = F.pad(x, (1, 1, 1, 1))
    expected = torch.zeros(3, 1, 3, 3)
    for i in range(3):
        for j in range(3):
            expected[:, 0, i, j] = (g * padded[:, :, i : i + 1, j : j + 2]).sum((0, 2, 3))
    torch.testing.assert_close(layer.weight.grad, expected)


def test_the_backbones_keep_their_parameters_and_outputs():
    torch.manual_seed(0)
    policy = VisionGRU("efficientnet").eval()
    swapped = [m for m in policy.features.modules() if isinstance(m, TapDepthwiseConv2d)]
    assert len(swapped) == 16  # every depthwise layer of EfficientNet-B0
    assert not any(is_plain_depthwise(m) for m in policy.features.modules())
    torch.manual_seed(0)
    plain = VisionGRU("efficientnet").eval()
    for layer in plain.features.modules():
        if isinstance(layer, TapDepthwiseConv2d):
            layer.__class__ = nn.Conv2d
    assert policy.state_dict().keys() == plain.state_dict().keys()
    compact = torch.rand(2, 3, policy.encoded_size, generator=torch.Generator().manual_seed(2))
    compact = compact * 255
    with torch.no_grad():
        assert torch.equal(policy.forward_sequence(compact), plain.forward_sequence(compact))
