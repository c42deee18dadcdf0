import gzip

import numpy as np
import pandas as pd
import pytest

from flynn.config import SyntheticConfig
from flynn.connectome import synthetic
from flynn.io import read_json

CFG = SyntheticConfig(n_neurons=2000, mean_out_degree=20.0, min_synapses=5, seed=0)


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    folder = tmp_path_factory.mktemp("synthetic")
    metadata = synthetic.generate(CFG, folder, log=lambda _: None)
    tables = {name: pd.read_csv(folder / name) for name in synthetic.FILE_NAMES}
    return folder, metadata, tables


def test_headers_are_exactly_the_codex_ones(generated):
    folder, _, _ = generated
    expected = {
        "connections.csv.gz": "pre_root_id,post_root_id,neuropil,syn_count,nt_type",
        "classification.csv.gz": "root_id,flow,super_class,class,sub_class,hemilineage,side,nerve",
        "consolidated_cell_types.csv.gz": "root_id,primary_type,additional_type(s)",
        "column_assignment.csv.gz": "root_id,hemisphere,type,column_id,x,y,p,q",
    }
    for name, header in expected.items():
        with gzip.open(folder / name, "rt") as stream:
            assert stream.readline().rstrip("\n") == header


def test_metadata_says_synthetic(generated):
    folder, metadata, tables = generated
    assert read_json(folder / "metadata.json") == metadata
    assert metadata["synthetic"] is True and "NOT biological" in metadata["note"]
    assert metadata["n_neurons"] == len(tables["classification.csv.gz"]) == CFG.n_neurons


def test_same_seed_same_bytes_other_seed_other_brain(generated, tmp_path):
    folder, _, _ = generated
    synthetic.generate(CFG, tmp_path / "again", log=lambda _: None)
    for name in (*synthetic.FILE_NAMES, "metadata.json"):
        assert (tmp_path / "again" / name).read_bytes() == (folder / name).read_bytes(), name
    other = SyntheticConfig(CFG.n_neurons, CFG.mean_out_degree, CFG.min_synapses, seed=1)
    synthetic.generate(other, tmp_path / "other", log=lambda _: None)
    assert (tmp_path / "other" / "connections.csv.gz").read_bytes() != (
        folder / "connections.csv.gz"
    ).read_bytes()


def test_pairs_reach_min_synapses_in_total_but_not_always_per_row(generated):
    _, metadata, tables = generated
    edges = tables["connections.csv.gz"]
    totals = edges.groupby(["pre_root_id", "post_root_id"])["syn_count"].sum()
    assert totals.min() >= CFG.min_synapses
    assert (edges["syn_count"] < CFG.min_synapses).any()  # row thresholding would lose pairs
    assert len(totals) == metadata["connected_pairs"]
    assert 0.9 * CFG.mean_out_degree < len(totals) / CFG.n_neurons < 1.1 * CFG.mean_out_degree
    assert not (edges["pre_root_id"] == edges["post_root_id"]).any()
    assert edges.duplicated(["pre_root_id", "post_root_id", "neuropil"]).sum() == 0
    # Heavy tail: the largest pair is far above the median.
    assert totals.max() > 10 * totals.median()


def test_root_ids_are_unique_eighteen_digit_ints(generated):
    _, _, tables = generated
    ids = tables["classification.csv.gz"]["root_id"]
    assert ids.is_unique and ids.dtype == np.int64
    assert ids.astype(str).str.len().eq(18).all()
    edges = tables["connections.csv.gz"]
    assert set(edges["pre_root_id"]).issubset(set(ids)) and set(edges["post_root_id"]).issubset(
        set(ids)
    )


def test_port_populations_are_present(generated):
    _, _, tables = generated
    classes = tables["classification.csv.gz"]
    types = tables["consolidated_cell_types.csv.gz"].set_index("root_id")["primary_type"]
    jo = classes[classes["sub_class"] == "wind_gravity"]
    assert len(jo) >= 8 and types.reindex(jo["root_id"]).str.match("JO-[CE]").all()
    bristles = classes[classes["sub_class"] == "head bristle"]
    assert set(bristles["side"]) == {"left", "right"}
    assert (classes["super_class"] == "descending").sum() >= 8
    assert set(classes["super_class"]) == set(synthetic.SUPER_CLASS_COUNTS_V783)


def test_eyes_are_hex_lattices_of_l1_l2_l3(generated):
    _, metadata, tables = generated
    columns = tables["column_assignment.csv.gz"]
    n_col = metadata["n_columns_per_eye"]
    for hemisphere in ("left", "right"):
        eye = columns[columns["hemisphere"] == hemisphere]
        for cell_type in ("L1", "L2", "L3"):
            members = eye[eye["type"] == cell_type]
            assert len(members) == n_col and members["column_id"].is_unique
        points = eye.drop_duplicates("column_id")[["x", "y"]].to_numpy()
        distance = np.linalg.norm(points[:, None] - points[None], axis=-1)
        np.fill_diagonal(distance, np.inf)
        # Hex lattice: every column's nearest neighbour is at unit distance, up to six of them.
        np.testing.assert_allclose(distance.min(axis=1), 1.0, atol=1e-9)
        assert ((np.abs(distance - 1.0) < 1e-9).sum(axis=1) <= 6).all()


def test_columnar_wiring_is_retinotopic(generated):
    _, _, tables = generated
    columns = tables["column_assignment.csv.gz"].set_index("root_id")
    edges = tables["connections.csv.gz"].drop_duplicates(["pre_root_id", "post_root_id"])
    both = edges[
        edges["pre_root_id"].isin(columns.index) & edges["post_root_id"].isin(columns.index)
    ]
    pre = columns.loc[both["pre_root_id"], ["x", "y"]].to_numpy()
    post = columns.loc[both["post_root_id"], ["x", "y"]].to_numpy()
    near = np.linalg.norm(pre - post, axis=1) <= 1.0 + 1e-9
    assert len(both) > 100 and near.mean() > 0.8


def test_too_small_is_refused():
    with pytest.raises(ValueError, match="too small"):
        synthetic._build_neurons(SyntheticConfig(100, 8.0, 5, 0), np.random.default_rng(0))


def test_port_populations_can_be_set_per_eye_and_side(tmp_path):
    cfg = SyntheticConfig(
        6000, 10.0, 5, 0, eye_columns=(40, 47), jo_neurons=30, anterior_bristles=(5, 9)
    )
    metadata = synthetic.generate(cfg, tmp_path, log=lambda _: None)
    assert metadata["eye_columns"] == [40, 47] and "n_columns_per_eye" not in metadata
    columns = pd.read_csv(tmp_path / "column_assignment.csv.gz")
    l_types = columns[columns["type"].isin(["L1", "L2", "L3"])]
    assert l_types.groupby("hemisphere").size().to_dict() == {"left": 120, "right": 141}
    # Every column of an eye holds one L1, L2 and L3, on that eye's own hex lattice.
    per_column = l_types.groupby(["hemisphere", "column_id"]).size()
    assert (per_column == 3).all()
    classes = pd.read_csv(tmp_path / "classification.csv.gz")
    assert (classes["sub_class"] == "wind_gravity").sum() == 30
    types = pd.read_csv(tmp_path / "consolidated_cell_types.csv.gz")
    bristles = classes[classes["sub_class"] == "head bristle"].merge(types, on="root_id")
    anterior = bristles[bristles["primary_type"].isin(synthetic.ANTERIOR_BRISTLE_TYPES)]
    assert anterior.groupby("side").size().to_dict() == {"left": 5, "right": 9}


def test_too_many_columns_are_refused_naming_the_key():
    cfg = SyntheticConfig(2000, 10.0, 5, 0, eye_columns=(5000, 10))
    with pytest.raises(ValueError, match=r"connectome.synthetic.eye_columns \[5000, 10\]"):
        synthetic._build_neurons(cfg, np.random.default_rng(0))
