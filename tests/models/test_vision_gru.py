import numpy as np
import pytest
import torch

from flynn import roster
from flynn.errors import InputError
from flynn.models.registry import build_policy, summary
from flynn.models.vision_gru import (
    IMAGE_MEAN,
    IMAGE_STD,
    VisionGRU,
    default_model_config,
    downsample_eyes,
)


def test_downsampling_keeps_eyes_apart_and_averages():
    left = np.zeros((2, 128, 128), np.uint8)
    right = np.full((2, 128, 128), 90, np.uint8)
    image = downsample_eyes(left, right)
    assert image.shape == (2, 30, 60)
    assert (image[:, :, :30] == 0).all() and (image[:, :, 30:] == 90).all()


@pytest.mark.parametrize(
    ("name", "expected"), [("efficientnet", 5_224_382), ("mobilenet", 3_943_314)]
)
def test_parameter_counts_match_the_authors_models(base_config, name, expected):
    policy = build_policy(name, base_config)
    assert policy.parameter_count() == expected  # docs/sources.md#c9: 5.22 M and 3.94 M
    assert policy.features[0][0].in_channels == 1


def test_sequence_equals_stepping_and_act(base_config):
    policy = build_policy("mobilenet", base_config).eval()
    generator = torch.Generator().manual_seed(0)
    compact = torch.rand(2, 4, policy.encoded_size, generator=generator) * 255
    compact[..., -4:] = torch.tensor([1.0, 0.0, 0.0, 1.0])
    with torch.no_grad():
        sequence = policy.forward_sequence(compact)
        state, steps = policy.initial_state(2), []
        for t in range(4):
            command, state = policy.step(compact[:, t], state)
            steps.append(command)
    torch.testing.assert_close(sequence, torch.stack(steps, 1), atol=1e-5, rtol=1e-4)
    assert sequence.abs().max() <= 1


def test_missing_pretrained_weights_is_a_clear_error(tmp_path):
    with pytest.raises(InputError, match=r"nowhere.pt: ImageNet backbone weights not found"):
        VisionGRU("efficientnet", default_model_config(str(tmp_path / "nowhere.pt")))


def test_pretrained_weights_load_from_a_local_file(tmp_path):
    import torchvision

    torch.manual_seed(3)
    reference = torchvision.models.mobilenet_v3_large(weights=None)
    path = tmp_path / "imagenet.pt"
    torch.save(reference.state_dict(), path)
    policy = VisionGRU("mobilenet", default_model_config(str(path)))
    torch.testing.assert_close(
        policy.features[1].block[0][0].weight, reference.features[1].block[0][0].weight
    )


def test_unknown_backbone():
    with pytest.raises(ValueError, match="unknown backbone 'resnet'"):
        VisionGRU("resnet")


def test_summary_lists_every_model(wirings, base_config):
    rows = {row["model"]: row for row in summary(base_config, wirings)}
    assert list(rows) == list(roster.names())
    # A variant is its base model with other training: the same network.
    assert rows["efficientnet-nodrop"]["parameters"] == rows["efficientnet"]["parameters"]
    # The rewired fly has FLYNN's neurons, connections and leak classes: the same parameters.
    for key in ("neurons", "edges", "parameters", "encoded_input"):
        assert rows["rewired"][key] == rows["flynn"][key]
    assert rows["flynn"]["neurons"] == 1200 and rows["flynn"]["edges"] > 10_000
    assert "edges" not in rows["mobilenet"] and rows["mobilenet"]["encoded_input"] == 30 * 60 + 4


@pytest.mark.parametrize("backbone", ["efficientnet", "mobilenet"])
def test_channels_last_gives_the_same_outputs_and_gradients(backbone):
    torch.manual_seed(0)
    fast = VisionGRU(backbone)
    plain = VisionGRU(backbone)
    plain.load_state_dict(fast.state_dict())
    plain.features.to(memory_format=torch.contiguous_format)
    plain._embed = (
        lambda compact, m=plain: torch.cat(  # the same maths in NCHW
            [
                m.pool(
                    m.features(
                        (compact[:, : m.pixels].reshape(-1, 1, 30, 60) / 255.0 - IMAGE_MEAN)
                        / IMAGE_STD
                    )
                ).flatten(1),
                compact[:, m.pixels :],
            ],
            dim=1,
        )
    )
    assert fast.features[0][0].weight.is_contiguous(memory_format=torch.channels_last)
    compact = torch.rand(2, 5, fast.encoded_size) * 255
    # eval: EfficientNet's stochastic depth would draw differently in the two models
    outputs = [model.eval().forward_sequence(compact) for model in (fast, plain)]
    torch.testing.assert_close(outputs[0], outputs[1], atol=1e-5, rtol=1e-4)
    for out in outputs:
        out.pow(2).sum().backward()
    torch.testing.assert_close(
        fast.features[0][0].weight.grad, plain.features[0][0].weight.grad, atol=1e-4, rtol=1e-3
    )


def test_fused_gru_sequence_matches_the_cell_loop_with_gradients():
    from flynn.models.vision_gru import gru_sequence

    torch.manual_seed(0)
    cell = torch.nn.GRUCell(7, 5)
    inputs = torch.randn(3, 6, 7, requires_grad=True)
    h0 = torch.randn(3, 5)
    fused = gru_sequence(cell, inputs, h0)
    fused_grads = torch.autograd.grad(fused.pow(2).sum(), [inputs, *cell.parameters()])
    h, states = h0, []
    for t in range(6):
        h = cell(inputs[:, t], h)
        states.append(h)
    looped = torch.stack(states, 1)
    loop_grads = torch.autograd.grad(looped.pow(2).sum(), [inputs, *cell.parameters()])
    torch.testing.assert_close(fused, looped, atol=1e-6, rtol=1e-5)
    for a, b in zip(fused_grads, loop_grads, strict=True):
        torch.testing.assert_close(a, b, atol=1e-5, rtol=1e-4)
