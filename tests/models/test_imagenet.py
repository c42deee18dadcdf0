"""torchvision's ImageNet weights: downloaded from a local server in the torchvision file
format, checked (pinned sha256, or the name's hash prefix plus a state dict that loads) before
anything is trusted, and loaded into the backbone with the 1-channel stem re-initialised."""

import hashlib
import io
import re

import pytest
import torch
import torchvision

from flynn.errors import DownloadError, FlynnError
from flynn.models import imagenet
from flynn.models.vision_gru import BACKBONES, VisionGRU, default_model_config


def _state_dict_bytes(factory: str, seed: int) -> bytes:
    torch.manual_seed(seed)
    buffer = io.BytesIO()
    torch.save(getattr(torchvision.models, factory)(weights=None).state_dict(), buffer)
    return buffer.getvalue()


def _served_as(monkeypatch, state, backbone: str, data: bytes, pinned: bool) -> str:
    """Serve ``data`` under a torchvision-style name carrying its own hash prefix."""
    digest = hashlib.sha256(data).hexdigest()
    name = f"{BACKBONES[backbone][0]}_test-{digest[:8]}.pth"
    monkeypatch.setitem(imagenet.FILES, backbone, name)
    monkeypatch.setattr(imagenet, "PINNED_SHA256", {name: digest} if pinned else {})
    state.files[name] = data
    return name


def _fetch(backbone: str, dest, base: str) -> dict:
    return imagenet.fetch(backbone, dest, base, backoff_s=0, log=lambda _: None)


def test_the_files_are_torchvisions_default_weights_with_the_published_pin():
    assert imagenet.FILES["efficientnet"] == "efficientnet_b0_rwightman-7f5810bc.pth"
    assert imagenet.FILES["mobilenet"] == "mobilenet_v3_large-5c1a4163.pth"
    for name, digest in imagenet.PINNED_SHA256.items():
        assert digest.startswith(imagenet.name_prefix(name)) and len(digest) == 64


def test_a_pinned_file_is_verified_and_loads_with_a_fresh_stem(http_server, tmp_path, monkeypatch):
    base, state = http_server
    data = _state_dict_bytes("efficientnet_b0", 1)
    name = _served_as(monkeypatch, state, "efficientnet", data, pinned=True)
    dest = tmp_path / name
    result = _fetch("efficientnet", dest, base)
    assert result["pinned"] and not result["recorded"] and dest.read_bytes() == data
    reference = torch.load(dest, weights_only=True)
    policy = VisionGRU("efficientnet", default_model_config(str(dest)))
    torch.testing.assert_close(
        policy.features[1][0].block[0][0].weight, reference["features.1.0.block.0.0.weight"]
    )
    assert policy.features[0][0].in_channels == 1  # the stem is new, as the authors did


def test_a_file_that_differs_from_the_pin_is_deleted(http_server, tmp_path, monkeypatch):
    base, state = http_server
    name = _served_as(
        monkeypatch, state, "efficientnet", _state_dict_bytes("efficientnet_b0", 1), True
    )
    state.files[name] = _state_dict_bytes("efficientnet_b0", 2)  # not what was published
    with pytest.raises(DownloadError, match=r"sha256 mismatch .* not torchvision's"):
        _fetch("efficientnet", tmp_path / name, base)
    assert not (tmp_path / name).exists()


def test_an_unpinned_file_is_checked_then_recorded_and_enforced(http_server, tmp_path, monkeypatch):
    base, state = http_server
    data = _state_dict_bytes("mobilenet_v3_large", 1)
    name = _served_as(monkeypatch, state, "mobilenet", data, pinned=False)
    dest = tmp_path / name
    result = _fetch("mobilenet", dest, base)
    assert result["recorded"] and not result["pinned"]
    record = dest.with_name(dest.name + ".sha256")
    assert record.read_text().split()[0] == hashlib.sha256(data).hexdigest()
    dest.unlink()
    state.files[name] = _state_dict_bytes("mobilenet_v3_large", 2)
    hint = re.escape(f"if {record} came from a bad download, delete it")
    with pytest.raises(DownloadError, match=hint):
        _fetch("mobilenet", dest, base)


@pytest.mark.parametrize(
    ("data", "problem"),
    [
        (b"<html>not found</html>", "not a mobilenet_v3_large state dict"),
        (_state_dict_bytes("efficientnet_b0", 1), "not a mobilenet_v3_large state dict"),
    ],
)
def test_an_unpinned_file_that_is_no_state_dict_is_refused(
    http_server, tmp_path, monkeypatch, data, problem
):
    base, state = http_server
    name = _served_as(monkeypatch, state, "mobilenet", data, pinned=False)
    dest = tmp_path / name
    with pytest.raises(DownloadError, match=problem) as error:
        _fetch("mobilenet", dest, base)
    assert "no hash recorded" in str(error.value)
    assert not dest.exists() and not dest.with_name(dest.name + ".sha256").exists()


def test_a_name_whose_prefix_does_not_match_is_refused(http_server, tmp_path, monkeypatch):
    base, state = http_server
    monkeypatch.setitem(imagenet.FILES, "mobilenet", "mobilenet_v3_large-00000000.pth")
    monkeypatch.setattr(imagenet, "PINNED_SHA256", {})
    state.files["mobilenet_v3_large-00000000.pth"] = _state_dict_bytes("mobilenet_v3_large", 1)
    with pytest.raises(DownloadError, match="does not start with 00000000"):
        _fetch("mobilenet", tmp_path / "w.pth", base)


def test_offline_is_one_line_naming_the_local_copy_option(closed_port_url, tmp_path):
    with pytest.raises(DownloadError) as error:
        imagenet.fetch("efficientnet", tmp_path / "w.pth", closed_port_url, log=lambda _: None)
    message = str(error.value)
    assert "\n" not in message and closed_port_url + imagenet.FILES["efficientnet"] in message
    assert "models.vision.imagenet_base_url: file:///" in message


def test_build_policy_uses_the_dags_weights_file(tmp_path, monkeypatch, base_config):
    from flynn.models.registry import build_policy

    monkeypatch.chdir(tmp_path)
    path = imagenet.weights_path("mobilenet", "results/raw/imagenet")
    path.parent.mkdir(parents=True)
    path.write_bytes(_state_dict_bytes("mobilenet_v3_large", 4))
    config = {**base_config, "models": {**base_config["models"]}}
    config["models"]["vision"] = {**config["models"]["vision"], "pretrained": "imagenet"}
    # The file the job is given, and nothing else: without it, one line naming it.
    with pytest.raises(FlynnError, match=r"none were given \(expected mobilenet_v3_large-5c1a4163"):
        build_policy("mobilenet", config)
    policy = build_policy("mobilenet", config, weights=path)
    reference = torch.load(path, weights_only=True)
    torch.testing.assert_close(
        policy.features[1].block[0][0].weight, reference["features.1.block.0.0.weight"]
    )
