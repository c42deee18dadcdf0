"""The prepared 1,500-neuron synthetic fly the control-wiring tests build their wirings from."""

import pytest

from flynn.config import SyntheticConfig
from flynn.connectome import prepare, synthetic
from flynn.io import read_connectome

from ..conftest import prepare_cfg


@pytest.fixture(scope="session")
def fly(tmp_path_factory):
    """Read-only: the tests build from it and never change it."""
    folder = tmp_path_factory.mktemp("fly")
    synthetic.generate(SyntheticConfig(1500, 16.0, 5, 0), folder / "raw", log=lambda _: None)
    prepare.run(
        prepare.FafbPaths.in_folder(folder / "raw"),
        folder / "fly",
        prepare_cfg(clustering_nodes=300),
        log=lambda _: None,
    )
    return read_connectome(folder / "fly")
