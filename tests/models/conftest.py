import pytest

from flynn import config as config_module
from flynn.config import SyntheticConfig
from flynn.connectome import prepare, rewired, smallworld, synthetic
from flynn.connectome.wiring import write_prepared

from ..conftest import REPO, prepare_cfg, rewired_cfg, smallworld_cfg


@pytest.fixture(scope="session")
def wirings(tmp_path_factory):
    """results/connectome-like folder with small fly, smallworld and rewired wirings."""
    root = tmp_path_factory.mktemp("connectome")
    synthetic.generate(SyntheticConfig(1200, 14.0, 5, 0), root / "raw", log=lambda _: None)
    cfg = prepare_cfg(clustering_nodes=100)
    prepare.run(prepare.FafbPaths.in_folder(root / "raw"), root / "fly", cfg, log=lambda _: None)
    from flynn.io import read_connectome

    wiring = smallworld.build(
        read_connectome(root / "fly"),
        smallworld_cfg(clustering_nodes=100, restarts=5),
        log=lambda _: None,
    )
    write_prepared(wiring, root / "smallworld", 0.9)
    fly = read_connectome(root / "fly")
    write_prepared(rewired.build(fly, rewired_cfg(), log=lambda _: None), root / "rewired", 0.9)
    return root


@pytest.fixture(scope="session")
def base_config():
    schema = config_module.load_schema(REPO / config_module.SCHEMA_RELATIVE_PATH)
    return config_module.resolve({}, schema)
