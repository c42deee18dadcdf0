import itertools

import numpy as np
import pandas as pd
import pytest
import scipy.sparse as sp
import torch

from flynn.io import Connectome
from flynn.models.connectome_rnn import ConnectomeRNN, port_map
from flynn.models.registry import build_policy
from flynn.models.retina import RetinaFilters, sample_eye, sampling_matrix


@pytest.fixture(scope="module")
def model(wirings, base_config):
    return build_policy("flynn", base_config, wirings)


def random_compact(model, batch=3, steps=6, seed=0):
    generator = torch.Generator().manual_seed(seed)
    compact = torch.rand(batch, steps, model.encoded_size, generator=generator)
    compact[..., -4:-2] = torch.nn.functional.normalize(compact[..., -4:-2] - 0.5, dim=-1)  # wind
    compact[..., -2:] = (compact[..., -2:] > 0.7).float()  # touch
    return compact


def test_shapes(model):
    compact = random_compact(model)
    assert model.forward_sequence(compact).shape == (3, 6, 2)
    obs = {
        "left": np.zeros((4, 128, 128), np.uint8),
        "right": np.full((4, 128, 128), 200, np.uint8),
        "wind": np.tile([1.0, 0.0], (4, 1)).astype(np.float32),
        "collision": np.zeros((4, 2), np.float32),
    }
    encoded = model.encode(obs)
    assert encoded.shape == (4, model.encoded_size) == (4, model.n_positions + 4)
    left = model.eye_sizes["left"]
    assert np.allclose(encoded[:, :left], 0) and np.allclose(
        encoded[:, left : model.n_positions], 200 / 255, atol=1e-5
    )
    model.reset(4)
    command = model.act(obs)
    assert command.shape == (4, 2) and np.abs(command).max() <= 1


def _ports_wiring(rows):
    """A 10-neuron wiring with only its ports table filled in (population, idx, x, y)."""
    ports = pd.DataFrame(rows, columns=["population", "idx", "x", "y"])
    empty = sp.csr_matrix((10, 10))
    return Connectome(pd.DataFrame(), empty, empty, ports, {})


def test_port_map_places_each_eye_neuron_at_its_column_and_channel():
    nan = float("nan")
    wiring = _ports_wiring(
        [
            ("L1_left", 0, 0.5, 0.1),  # one column: L1, L2 and L3 share a position
            ("L2_left", 1, 0.5, 0.1),
            ("L3_left", 2, 0.5, 0.1),
            ("L1_left", 3, -0.2, 0.3),
            ("L1_right", 4, 0.0, 0.0),
            ("bristle_left", 5, nan, nan),
            ("bristle_right", 6, nan, nan),
            ("jo", 7, nan, nan),
            ("jo", 8, nan, nan),
            ("descending", 9, nan, nan),
        ]
    )
    internal = np.arange(10)[::-1].copy()  # the model holds the neurons in reverse
    ports = port_map(wiring, internal)
    np.testing.assert_array_equal(ports.positions["left"], np.float32([[-0.2, 0.3], [0.5, 0.1]]))
    np.testing.assert_array_equal(ports.positions["right"], [[0.0, 0.0]])
    assert ports.positions["left"].dtype == np.float32 and ports.n_positions == 3
    assert ports.eye_idx.tolist() == [9, 8, 7, 6, 5]
    assert ports.eye_pos.tolist() == [1, 1, 1, 0, 2]  # the right eye's after the left's
    assert ports.eye_channel.tolist() == [0, 1, 2, 0, 0]
    assert {name: idx.tolist() for name, idx in ports.populations.items()} == {
        "bristle_left": [4],
        "bristle_right": [3],
        "jo": [2, 1],
        "descending": [0],
    }
    unknown = _ports_wiring([("T4_left", 0, 0.5, 0.1)])
    with pytest.raises(ValueError, match="'T4_left': no retina channel for type 'T4'"):
        port_map(unknown, internal)


def test_the_port_buffers_are_the_port_map(model, wirings):
    from flynn.io import read_connectome

    order = model._file_position
    internal = np.arange(model.n_neurons) if order is None else order.numpy()
    ports = port_map(read_connectome(wirings / "fly"), internal)
    assert torch.equal(model.eye_idx, torch.as_tensor(ports.eye_idx))
    assert torch.equal(model.descending_idx, torch.as_tensor(ports.populations["descending"]))
    assert model.port_idx.numel() == ports.eye_idx.size + sum(
        len(ports.populations[name]) for name in ("bristle_left", "bristle_right", "jo")
    )


def test_only_port_neurons_receive_input(model):
    x, _ = model.inputs(random_compact(model, steps=1)[:, 0], None)
    receiving = torch.zeros(model.n_neurons, dtype=torch.bool)
    receiving[model.port_idx] = True
    assert x.shape == (model.n_neurons, 3)  # neuron-major
    assert (x[~receiving] == 0).all()
    # The wind MLP reaches every JO neuron, touch the bristles of its side only.
    touch_left = torch.zeros(1, model.encoded_size)
    touch_left[0, -2] = 1.0
    x, _ = model.inputs(touch_left, None)
    assert (x[model.bristle_left_idx, 0] != 0).all() and (x[model.bristle_right_idx, 0] == 0).all()


def test_leak_classes_share_one_parameter(model):
    alpha = model.alpha().detach()
    classes = model.leak_class
    for cls in torch.unique(classes)[:20]:
        members = alpha[classes == cls]
        assert torch.allclose(members, members[0].expand_as(members))
    assert model.leak_logit.numel() == int(classes.max()) + 1
    assert float(alpha.min()) > 0 and float(alpha.max()) < 1
    assert alpha[0] == pytest.approx(model.cfg.alpha_init, rel=1e-5)
    with torch.no_grad():
        model.leak_logit[3] += 1.0
        changed = (model.alpha() != alpha).nonzero().flatten()
        model.leak_logit[3] -= 1.0
    assert torch.equal(changed, (classes == 3).nonzero().flatten())


def test_every_parameter_gets_a_gradient(model):
    model.zero_grad()
    model.forward_sequence(random_compact(model)).pow(2).mean().backward()
    for name, parameter in model.named_parameters():
        assert parameter.grad is not None and torch.isfinite(parameter.grad).all(), name
    assert model.weight_values.grad.abs().sum() > 0 and model.leak_logit.grad.abs().sum() > 0


def test_recomputed_segments_give_the_same_outputs_and_gradients(wirings):
    import dataclasses

    from flynn.io import read_connectome
    from flynn.models.connectome_rnn import default_model_config

    torch.manual_seed(0)
    model = ConnectomeRNN(
        read_connectome(wirings / "fly"),
        dataclasses.replace(default_model_config(), checkpoint_segment=3),
    )
    compact = random_compact(model, steps=7)
    model.zero_grad()
    recomputed = model.forward_sequence(compact)  # segments 3 + 3 + 1, recomputed in backward
    recomputed.sum().backward()
    grads = {name: p.grad.clone() for name, p in model.named_parameters()}
    state, steps = model.initial_state(3), []
    model.zero_grad()
    for t in range(7):
        command, state = model.step(compact[:, t], state)
        steps.append(command)
    stepped = torch.stack(steps, 1)
    stepped.sum().backward()
    torch.testing.assert_close(recomputed.detach(), stepped.detach())
    for name, parameter in model.named_parameters():
        torch.testing.assert_close(grads[name], parameter.grad, msg=name)


def test_retina_high_pass_and_low_pass():
    retina = RetinaFilters()
    constant = torch.full((1, 4), 0.5)
    state = None
    for _ in range(5):
        l1, l2, l3, state = retina(constant, state)
        assert torch.allclose(l1, torch.zeros(1, 4)) and torch.allclose(l2, torch.zeros(1, 4))
        expected = retina.log_scale * torch.log(
            constant + torch.nn.functional.softplus(retina.log_bias)
        )
        assert torch.allclose(l3, expected)
    bright = torch.full((1, 4), 0.9)
    l1_trace, l3_trace = [], []
    for _ in range(6):
        l1, _, l3, state = retina(bright, state)
        l1_trace.append(float(l1[0, 0].detach()))
        l3_trace.append(float(l3[0, 0].detach()))
    rate = torch.sigmoid(retina.rate.detach())
    assert l1_trace[0] > 0 and all(b < a for a, b in itertools.pairwise(l1_trace))
    assert l1_trace[1] == pytest.approx(l1_trace[0] * (1 - float(rate[0])), rel=1e-4)  # EMA decay
    assert all(b > a for a, b in itertools.pairwise(l3_trace))  # creeping up


def reference_sample(images: np.ndarray, positions: np.ndarray) -> torch.Tensor:
    """The encoder written the obvious way: blur every pixel, then grid_sample."""
    import torch.nn.functional as F

    pixels = torch.as_tensor(images, dtype=torch.float32).unsqueeze(1) / 255.0
    blurred = F.avg_pool2d(pixels, 5, stride=1, padding=2, count_include_pad=False)
    pos = torch.as_tensor(positions, dtype=torch.float32)
    grid = (
        torch.stack([pos[:, 0], -pos[:, 1]], -1).view(1, 1, -1, 2).expand(len(images), -1, -1, -1)
    )
    return F.grid_sample(blurred, grid, align_corners=True).view(len(images), -1)


def test_sampling_matrix_equals_blur_then_grid_sample():
    rng = np.random.default_rng(0)
    images = rng.integers(0, 256, (3, 128, 128), dtype=np.uint8)
    positions = np.concatenate([rng.uniform(-1, 1, (200, 2)), [[-1, 1], [1, -1], [1, 1], [0, 0]]])
    ours = sample_eye(torch.as_tensor(images), sampling_matrix(positions, 128, 128))
    torch.testing.assert_close(ours, reference_sample(images, positions), atol=1e-5, rtol=1e-5)


def test_sample_eye_reads_the_right_pixels():
    image = np.zeros((1, 128, 128), np.uint8)
    image[0, :10, :10] = 255  # top-left corner
    positions = np.array([[-1.0, 1.0], [1.0, -1.0], [0.0, 0.0]])
    values = sample_eye(torch.as_tensor(image), sampling_matrix(positions, 128, 128))[0]
    assert values[0] > 0.9 and values[1] == 0 and values[2] == 0


def test_blind_input_gives_a_deterministic_finite_command(model):
    blind = torch.zeros(2, 30, model.encoded_size)
    blind[..., -4] = 1.0  # wind straight ahead
    with torch.no_grad():
        a, b = model.forward_sequence(blind), model.forward_sequence(blind)
    assert torch.isfinite(a).all() and torch.equal(a, b)


def test_keep_drops_finished_episodes(model):
    compact = random_compact(model, batch=3, steps=5)

    def run(rows, keep_after=None):
        model.reset(len(rows))
        state_rows = list(rows)
        out = []
        for t in range(5):
            if keep_after is not None and t == keep_after:
                model.keep([0, 2])
                state_rows = [state_rows[0], state_rows[2]]
            with torch.no_grad():
                command, model._state = model.step(compact[state_rows, t], model._state)
            out.append(command)
        return out[-1]

    torch.testing.assert_close(run([0, 1, 2], keep_after=3), run([0, 2]))


def test_same_seed_same_initial_weights(wirings, base_config):
    a = build_policy("flynn", base_config, wirings).state_dict()
    b = build_policy("flynn", base_config, wirings).state_dict()
    c = build_policy("flynn", {**base_config, "seed": 1}, wirings).state_dict()
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert not torch.equal(a["wind_mlp.0.weight"], c["wind_mlp.0.weight"])
    assert torch.equal(a["weight_values"], c["weight_values"])  # the wiring is data, not seed


def test_each_training_run_starts_from_its_own_weights(wirings, base_config):
    run0 = build_policy("flynn", base_config, wirings, training_seed=0).state_dict()
    plain = build_policy("flynn", base_config, wirings).state_dict()
    run1 = build_policy("flynn", base_config, wirings, training_seed=1).state_dict()
    assert all(torch.equal(run0[k], plain[k]) for k in run0)  # run 0: the single run's weights
    assert not torch.equal(run0["wind_mlp.0.weight"], run1["wind_mlp.0.weight"])
    assert torch.equal(run0["weight_values"], run1["weight_values"])


def test_smallworld_builds_from_its_own_wiring(wirings, base_config):
    model = build_policy("smallworld", base_config, wirings)
    assert isinstance(model, ConnectomeRNN) and model.name == "smallworld"
    assert model.forward_sequence(torch.zeros(1, 2, model.encoded_size)).shape == (1, 2, 2)


def test_rewired_builds_from_its_own_wiring_with_flynns_rows(wirings, base_config):
    fly = build_policy("flynn", base_config, wirings)
    model = build_policy("rewired", base_config, wirings)
    assert isinstance(model, ConnectomeRNN) and model.name == "rewired"
    # Same in-degrees (CSR rows = post) and connection count, other pre neurons (columns).
    assert torch.equal(model._pattern_crow, fly._pattern_crow)
    assert not torch.equal(model._pattern_col, fly._pattern_col)
    assert model.forward_sequence(torch.zeros(1, 2, model.encoded_size)).shape == (1, 2, 2)


def test_rollout_fast_path_equals_the_training_arithmetic(model):
    compact = random_compact(model, steps=4)
    with torch.no_grad():
        fast = model.forward_sequence(compact)
    slow = model.forward_sequence(compact)  # grad enabled: the out-of-place path
    torch.testing.assert_close(fast, slow.detach())


def test_drives_over_a_chunk_equal_the_stepped_drives(model):
    compact = random_compact(model, steps=5)
    with torch.no_grad():
        chunk = model.port_drive_sequence(compact)
        state, stepped = None, []
        for t in range(5):
            drive, state = model.port_drive(compact[:, t], state)
            stepped.append(drive)
    assert chunk.shape == (3, 5, model.port_idx.numel())
    torch.testing.assert_close(chunk, torch.stack(stepped, 1), atol=1e-6, rtol=1e-6)


def test_rcm_neuron_order_changes_only_the_layout_inside_the_model(wirings):
    import dataclasses

    from flynn.io import read_connectome
    from flynn.models.connectome_rnn import default_model_config

    wiring = read_connectome(wirings / "fly")
    models = {}
    for order in ("file", "rcm"):
        torch.manual_seed(0)
        cfg = dataclasses.replace(default_model_config(), neuron_order=order)
        models[order] = ConnectomeRNN(wiring, cfg)
    file_model, rcm_model = models["file"], models["rcm"]
    position = rcm_model._file_position  # file idx -> position inside the rcm model
    assert sorted(position.tolist()) == list(range(wiring.n_neurons))
    assert not torch.equal(position, torch.arange(wiring.n_neurons))
    # The same neurons at the ports and the readout, the same leak classes and weights.
    assert torch.equal(rcm_model.descending_idx, position[file_model.descending_idx])
    assert torch.equal(rcm_model.port_idx, position[file_model.port_idx])
    assert torch.equal(rcm_model.leak_class[position], file_model.leak_class)
    for name in ("wind_mlp.0.weight", "readout.4.bias"):
        assert torch.equal(rcm_model.state_dict()[name], file_model.state_dict()[name])
    weight = rcm_model.pattern.matrix(rcm_model.weight_values.detach()).to_dense()
    file_weight = torch.as_tensor(wiring.weight.toarray(), dtype=torch.float32)
    assert torch.equal(weight[position][:, position], file_weight)
    # Outputs, gradients of the shared parameters and hidden states agree to float rounding.
    compact = random_compact(file_model, steps=7)
    outputs = {}
    for order, model in models.items():
        model.zero_grad()
        outputs[order] = model.forward_sequence(compact)
        outputs[order].sum().backward()
    torch.testing.assert_close(outputs["rcm"], outputs["file"], rtol=1e-5, atol=1e-6)
    for name in ("wind_mlp.0.weight", "readout.0.weight", "leak_logit", "gains"):
        torch.testing.assert_close(
            dict(rcm_model.named_parameters())[name].grad,
            dict(file_model.named_parameters())[name].grad,
            rtol=1e-4,
            atol=1e-6,
            msg=name,
        )
    torch.testing.assert_close(
        rcm_model.bias.grad[position], file_model.bias.grad, rtol=1e-4, atol=1e-7
    )
    observation = {
        "left": np.random.default_rng(0).random((2, 128, 128), dtype=np.float32),
        "right": np.random.default_rng(1).random((2, 128, 128), dtype=np.float32),
        "wind": np.array([[1.0, 0.0], [0.0, 1.0]], dtype=np.float32),
        "collision": np.zeros((2, 2), dtype=np.float32),
    }
    with torch.no_grad():
        for model in models.values():
            model.reset(2)
            for _ in range(3):
                model.act(observation)
    np.testing.assert_allclose(
        rcm_model.hidden_state(), file_model.hidden_state(), rtol=1e-5, atol=1e-6
    )
