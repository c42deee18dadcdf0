"""The models are built from the wiring folder a job is given, wherever it lies."""

import shutil

import pytest
import torch

from flynn.errors import FlynnError
from flynn.io import CONNECTOME_FILES
from flynn.models.checkpoint import policy_for_iteration
from flynn.models.registry import build_policy, connectome_root_of


def _files(folder):
    return [str(folder / name) for name in CONNECTOME_FILES]


def test_a_job_builds_its_model_from_the_wiring_folder_it_is_given(
    wirings, base_config, tmp_path, monkeypatch
):
    # The job's wiring lies outside any results/ folder and the job runs elsewhere: nothing
    # may fall back on results/connectome under the working directory.
    elsewhere = tmp_path / "inputs" / "connectome"
    shutil.copytree(wirings / "smallworld", elsewhere / "smallworld")
    monkeypatch.chdir(tmp_path)
    config = {**base_config, "device": "cpu", "training_seed": 1}
    files = _files(elsewhere / "smallworld")
    assert connectome_root_of("smallworld", files) == elsewhere
    policy = policy_for_iteration("smallworld", config, None, files)
    reference = build_policy("smallworld", base_config, wirings, training_seed=1)
    assert policy.name == "smallworld" and policy.n_neurons == reference.n_neurons
    expected = reference.state_dict()
    assert all(torch.equal(value, expected[key]) for key, value in policy.state_dict().items())
    # A CNN is given no wiring.
    assert connectome_root_of("mobilenet", []) is None
    assert policy_for_iteration("mobilenet", config, None, []).parameter_count() == 3_943_314


def test_wiring_inputs_that_do_not_fit_the_model_are_one_line_errors(tmp_path, base_config):
    with pytest.raises(FlynnError, match=r"flynn: wiring inputs in .*/smallworld \(expected"):
        connectome_root_of("flynn", _files(tmp_path / "smallworld"))
    with pytest.raises(FlynnError, match="expected the files of one folder named rewired"):
        connectome_root_of(
            "rewired", [*_files(tmp_path / "a/rewired"), *_files(tmp_path / "rewired")]
        )
    with pytest.raises(FlynnError, match=r"wiring inputs in none \(expected the files of one"):
        connectome_root_of("flynn", [])
    with pytest.raises(FlynnError, match="expected no wiring files"):
        connectome_root_of("efficientnet", _files(tmp_path / "fly"))
    with pytest.raises(FlynnError, match="flynn is built on the fly wiring: no folder"):
        build_policy("flynn", base_config)
    with pytest.raises(ValueError, match=r"unknown model 'flyn' \(expected one of flynn, "):
        build_policy("flyn", base_config)
