import dataclasses
import gzip

import numpy as np
import pytest

from flynn.config import SyntheticConfig
from flynn.connectome import prepare, synthetic
from flynn.connectome.wiring import leak_classes
from flynn.errors import InputError
from flynn.io import read_connectome

from ..conftest import BASE_ID, ports_cfg, prepare_cfg, write_csv_gz

# The whole head-bristle sub_class: the tests of other ports do not depend on the type rule.
PORTS = ports_cfg(bristle_types=())
CFG = prepare_cfg(ports=PORTS)


def run(folder, out, cfg=CFG):
    return prepare.run(prepare.FafbPaths.in_folder(folder), out, cfg, log=lambda _: None)


def test_pairs_are_summed_over_neuropils_before_the_threshold(tiny_fafb, tmp_path):
    stats = run(tiny_fafb.folder, tmp_path / "out")
    wiring = read_connectome(tmp_path / "out")
    syn = wiring.syn_count.toarray()  # rows = post, cols = pre
    assert syn[14, 0] == 6  # 3 + 3 in two neuropils: kept
    assert syn[14, 1] == 0  # 4: dropped
    assert syn[14, 13] == 0  # 2 + 2: dropped
    assert syn[13, 14] == 10 and syn[14, 9] == 5 and syn[14, 14] == 5
    assert stats["rows_read"] == len(tiny_fafb.edges)
    assert (
        stats["pairs_before_threshold"] == 12 and stats["connections"] == 10 == wiring.syn_count.nnz
    )
    # The self-loop 14 -> 14 (5 synapses) is kept in the weights and counted.
    assert stats["self_loops"] == {"connections": 1, "synapses": 5}
    assert wiring.weight[14, 14] > 0


def test_every_classified_neuron_is_indexed_in_root_id_order(tiny_fafb, tmp_path):
    stats = run(tiny_fafb.folder, tmp_path / "out")
    neurons = read_connectome(tmp_path / "out").neurons
    assert stats["neurons"] == len(neurons) == 16
    # Adjacent ids (BASE_ID + k) stay distinct: no float64 round trip.
    assert neurons["root_id"].tolist() == [BASE_ID + k for k in range(16)]
    assert neurons["idx"].tolist() == list(range(16))
    assert stats["isolated_neurons"] == 6  # 1 (its only pair is cut), 4, 5, 7, 8, 15


def test_weights_have_the_target_spectral_radius(tmp_path):
    cfg = SyntheticConfig(n_neurons=800, mean_out_degree=12.0, min_synapses=5, seed=2)
    synthetic.generate(cfg, tmp_path / "raw", log=lambda _: None)
    stats = run(tmp_path / "raw", tmp_path / "out")
    weight = read_connectome(tmp_path / "out").weight.toarray().astype(np.float64)
    radius = np.abs(np.linalg.eigvals(weight)).max()
    assert radius == pytest.approx(0.9, rel=1e-4)
    assert stats["spectral_radius"]["counts"] == pytest.approx(
        radius / stats["spectral_radius"]["scale"], rel=1e-4
    )


def test_the_prepared_neurons_carry_the_leak_classes_of_their_cell_types(tiny_fafb, tmp_path):
    # The numbering itself is wiring.leak_classes' (tests/connectome/test_wiring.py); here:
    # prepare writes it for the consolidated types of the FAFB files and counts it in stats.
    stats = run(tiny_fafb.folder, tmp_path / "out")
    neurons = read_connectome(tmp_path / "out").neurons.sort_values("idx")
    expected, names = leak_classes(neurons["cell_type"].to_numpy(dtype=object))
    assert neurons["leak_class"].tolist() == expected.tolist()
    assert stats["leak_classes"] == len(names) == len({t for *_, t in tiny_fafb.neurons if t}) + 1
    assert stats["untyped_neurons"] == 1


def test_ports_come_from_labels_and_positions_are_normalised(tiny_fafb, tmp_path):
    stats = run(tiny_fafb.folder, tmp_path / "out")
    ports = read_connectome(tmp_path / "out").ports
    members = ports.groupby("population")["idx"].apply(list).to_dict()
    # Left-eye columns were given the "right-looking" coordinates: labels decide.
    assert members["L1_left"] == [0, 3] and members["L3_left"] == [2, 5]
    assert members["L1_right"] == [6] and members["L2_right"] == [7]
    assert members["jo"] == [9]  # the auditory JO-A neuron is not a wind neuron
    assert members["bristle_left"] == [11]
    assert members["bristle_right"] == [12]  # "Head Bristle" matches "head bristle"
    assert members["descending"] == [13]
    left = ports[
        ports["population"].str.endswith("_left") & ports["population"].str.startswith("L")
    ]
    assert left["x"].min() == -1.0 and left["x"].max() == 1.0
    assert left["y"].min() == -1.0 and left["y"].max() == 1.0
    right = ports[ports["population"] == "L1_right"]
    assert right["x"].tolist() == [0.0]  # a single column: the centre
    assert stats["populations"]["descending"] == 1
    assert ports[ports["population"] == "jo"][["x", "y"]].isna().all().all()


FLYWIRE_ALLOWED = dataclasses.replace(CFG, source="flywire", allow_count_mismatch=True)


def test_flywire_stats_compare_with_the_paper(tiny_fafb, tmp_path):
    lines = []
    stats = prepare.run(
        prepare.FafbPaths.in_folder(tiny_fafb.folder),
        tmp_path / "out",
        FLYWIRE_ALLOWED,
        lines.append,
    )
    comparison = stats["paper_comparison"]
    assert comparison["neurons"] == {
        "pipeline": 16,
        "paper": 139255,
        "difference": 16 - 139255,
        "match": False,
    }
    assert comparison["descending"]["paper"] == 1303
    connections = stats["connections"]
    assert comparison["connections"]["difference"] == connections - 5_342_445
    assert stats["synthetic"] is False
    # Every difference is in the log too, one line each, naming the count.
    assert f"prepare: connections {connections} vs the paper's 5342445" in "\n".join(lines)
    assert any(
        line.startswith("prepare: L_right 3 vs the authors' 2310 (difference -2307)")
        for line in lines
    )


def test_flywire_connection_count_far_from_the_paper_stops_prepare(tiny_fafb, tmp_path):
    cfg = dataclasses.replace(CFG, source="flywire")
    message = (
        r"^connections.csv.gz: \d+ connections of >= 5 synapses, the paper has 5,342,445 "
        r"\(100.0% apart, more than 1%\); .*allow_count_mismatch: true$"
    )
    with pytest.raises(InputError, match=message):
        run(tiny_fafb.folder, tmp_path / "out", cfg)
    assert not (tmp_path / "out").exists()


def test_connection_count_within_one_percent_passes_the_check():
    def comparison(connections):
        return {
            "paper_comparison": {
                "connections": {
                    "pipeline": connections,
                    "paper": 5_342_445,
                    "difference": connections - 5_342_445,
                }
            },
            "authors_populations": {},
        }

    lines = []
    prepare.check_flywire_counts(comparison(5_300_000), "c.csv.gz", 5, False, lines.append)
    assert lines == ["prepare: connections 5300000 vs the paper's 5342445 (difference -42445)"]
    with pytest.raises(InputError, match=r"^c.csv.gz: 5,280,000 connections .*\(1.2% apart"):
        prepare.check_flywire_counts(comparison(5_280_000), "c.csv.gz", 5, False, lines.append)
    prepare.check_flywire_counts(comparison(5_280_000), "c.csv.gz", 5, True, lines.append)


def test_synthetic_stats_have_no_paper_comparison(tiny_fafb, tmp_path):
    stats = run(tiny_fafb.folder, tmp_path / "out")
    assert "paper_comparison" not in stats and stats["synthetic"] is True


def _replace(folder, name, header, rows):
    write_csv_gz(folder / name, header, rows)


@pytest.mark.parametrize(
    ("name", "header", "rows", "message"),
    [
        (
            "connections.csv.gz",
            "pre_root_id,post_root_id,neuropil,nt_type",
            [f"{BASE_ID},{BASE_ID + 1},ME_L,ACH"],
            r"connections.csv.gz: missing column syn_count",
        ),
        (
            "connections.csv.gz",
            "pre_root_id,post_root_id,neuropil,syn_count,nt_type",
            [f"{BASE_ID},{BASE_ID + 1},ME_L,many,ACH"],
            r"connections.csv.gz: column syn_count: expected integer synapse counts",
        ),
        (
            "connections.csv.gz",
            "pre_root_id,post_root_id,neuropil,syn_count,nt_type",
            [f"{BASE_ID},{BASE_ID + 99},ME_L,9,ACH"],
            r"connections.csv.gz: column post_root_id: 1 rows name root ids missing from "
            r"classification.csv.gz",
        ),
        (
            "connections.csv.gz",
            "pre_root_id,post_root_id,neuropil,syn_count,nt_type",
            [f"{BASE_ID},{BASE_ID + 1},ME_L,2,ACH"],
            r"connections.csv.gz: column syn_count: no \(pre, post\) pair reaches 5 synapses",
        ),
        (
            "classification.csv.gz",
            "root_id,flow,super_class,class,sub_class,hemilineage,side,nerve",
            [f"{BASE_ID},intrinsic,optic,,,,left,"] * 2,
            r"classification.csv.gz: column root_id: 1 duplicate root ids",
        ),
        (
            "classification.csv.gz",
            "root_id,flow,class,sub_class,hemilineage,side,nerve",
            [f"{BASE_ID},intrinsic,,,,left,"],
            r"classification.csv.gz: missing column super_class",
        ),
        (
            "consolidated_cell_types.csv.gz",
            "root_id,primary_type,additional_type(s)",
            [f"{BASE_ID},L1,", f"{BASE_ID},L2,"],
            r"consolidated_cell_types.csv.gz: column root_id: 1 duplicate",
        ),
        (
            "column_assignment.csv.gz",
            "root_id,hemisphere,type,column_id,x,y,p,q",
            [f"{BASE_ID},left,L1,1,left-ish,0,0,0"],
            r"column_assignment.csv.gz: column x: expected numbers",
        ),
    ],
)
def test_bad_input_is_one_line_naming_file_and_column(
    tiny_fafb, tmp_path, name, header, rows, message
):
    _replace(tiny_fafb.folder, name, header, rows)
    out = tmp_path / "out"
    with pytest.raises(InputError, match=message) as error:
        run(tiny_fafb.folder, out)
    assert "\n" not in str(error.value)
    assert not out.exists() or list(out.iterdir()) == []


def test_empty_file_is_named(tiny_fafb, tmp_path):
    (tiny_fafb.folder / "consolidated_cell_types.csv.gz").write_bytes(gzip.compress(b""))
    with pytest.raises(InputError, match=r"consolidated_cell_types.csv.gz: file is empty"):
        run(tiny_fafb.folder, tmp_path / "out")


@pytest.mark.parametrize(
    ("drop", "population", "file"),
    [
        (12, "bristle_right", "classification.csv.gz"),
        (9, "jo", "classification.csv.gz"),
        (13, "descending", "classification.csv.gz"),
    ],
)
def test_empty_port_population_is_an_error(tiny_fafb, tmp_path, drop, population, file):
    tiny_fafb.neurons = [
        n if n[0] != drop else (drop, "central", "", "", "left", "CB1") for n in tiny_fafb.neurons
    ]
    tiny_fafb.write()
    with pytest.raises(InputError, match=rf"{file}: port population '{population}' is empty"):
        run(tiny_fafb.folder, tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_missing_eye_type_is_an_error(tiny_fafb, tmp_path):
    cfg = prepare_cfg(ports=ports_cfg(eye_types=("L1", "L2", "L4"), jo_type_prefixes=()))
    with pytest.raises(
        InputError, match=r"column_assignment.csv.gz: port population 'L4_left' is empty"
    ):
        run(tiny_fafb.folder, tmp_path / "out", cfg)


def test_index_of_is_exact_for_neighbouring_ids():
    ids = np.array([BASE_ID, BASE_ID + 1, BASE_ID + 2], dtype=np.int64)
    position, found = prepare.index_of(ids, np.array([BASE_ID + 2, BASE_ID + 1, BASE_ID + 7]))
    assert position[:2].tolist() == [2, 1] and found.tolist() == [True, True, False]


def test_normalise_label():
    assert (
        prepare.normalise_label("Eye Bristle")
        == prepare.normalise_label("eye_bristle")
        == "eye_bristle"
    )
    assert prepare.normalise_label(None) == "" and prepare.normalise_label(float("nan")) == ""


def test_full_synthetic_prepares_with_all_ports(tmp_path):
    cfg = SyntheticConfig(n_neurons=1500, mean_out_degree=16.0, min_synapses=5, seed=0)
    synthetic.generate(cfg, tmp_path / "raw", log=lambda _: None)
    stats = run(tmp_path / "raw", tmp_path / "out")
    assert set(stats["populations"]) == {
        "L1_left",
        "L2_left",
        "L3_left",
        "L1_right",
        "L2_right",
        "L3_right",
        "jo",
        "bristle_left",
        "bristle_right",
        "descending",
    }
    assert (
        stats["neurons"] == 1500 and stats["degree"]["in"]["max"] > stats["degree"]["in"]["median"]
    )


def test_jo_keeps_typed_wind_neurons_only_unless_asked(tiny_fafb, tmp_path):
    tiny_fafb.neurons.append((16, "sensory", "mechanosensory", "wind_gravity", "right", ""))
    tiny_fafb.write()
    run(tiny_fafb.folder, tmp_path / "typed")
    typed = read_connectome(tmp_path / "typed").ports
    assert typed.loc[typed["population"] == "jo", "idx"].tolist() == [9]
    with_untyped = prepare_cfg(ports=dataclasses.replace(PORTS, jo_include_untyped=True))
    run(tiny_fafb.folder, tmp_path / "all", with_untyped)
    ports = read_connectome(tmp_path / "all").ports
    assert ports.loc[ports["population"] == "jo", "idx"].tolist() == [9, 16]


def test_flywire_stats_put_the_populations_beside_the_authors(tiny_fafb, tmp_path):
    stats = run(tiny_fafb.folder, tmp_path / "out", FLYWIRE_ALLOWED)
    authors = stats["authors_populations"]
    assert authors["jo"] == {"pipeline": 1, "authors": 222, "difference": -221}
    assert authors["bristle_left"] == {"pipeline": 1, "authors": 37, "difference": -36}
    left = sum(stats["populations"][f"L{k}_left"] for k in (1, 2, 3))
    assert authors["L_left"] == {"pipeline": left, "authors": 2208, "difference": left - 2208}


ANTERIOR = ("BM_Ant", "BM_Fr", "BM_FrOr", "BM_Or", "BM_Vib")


def test_touch_ports_keep_the_anterior_head_bristles_only(tiny_fafb, tmp_path):
    extra = [
        (16, "left", "BM_Taste"),  # proboscis: dropped
        (17, "left", "BM_Vt_PoOc"),  # posterior head: dropped
        (18, "right", "BM_Fr_2"),  # a numbered anterior type: kept
        (19, "right", "BM_FrOr"),  # its own anterior type, not a 'BM_Fr' suffix: kept
        (20, "left", "BM_Frons"),  # shares the prefix only: dropped
    ]
    tiny_fafb.neurons += [
        (i, "sensory", "mechanosensory", "head bristle", s, t) for i, s, t in extra
    ]
    tiny_fafb.write()
    cfg = dataclasses.replace(CFG, ports=dataclasses.replace(PORTS, bristle_types=ANTERIOR))
    stats = run(tiny_fafb.folder, tmp_path / "out", cfg)
    ports = read_connectome(tmp_path / "out").ports
    members = ports.groupby("population")["idx"].apply(list).to_dict()
    assert members["bristle_left"] == [11]
    assert members["bristle_right"] == [12, 18, 19]
    selection = stats["bristle_selection"]
    assert selection["head_bristle_neurons"] == 7
    assert selection["kept"] == {"left": 1, "right": 3}
    assert selection["per_type"]["BM_Taste"] == {"left": 1, "right": 0, "touch_port": False}
    assert selection["per_type"]["BM_FrOr"]["touch_port"] is True
    # With no types listed the whole sub_class is used, as before.
    everything = run(tiny_fafb.folder, tmp_path / "all")
    assert everything["populations"]["bristle_left"] == 4
    assert everything["bristle_selection"]["types_kept"] == "all"


def test_no_anterior_bristle_on_a_side_is_an_error_naming_the_types(tiny_fafb, tmp_path):
    tiny_fafb.neurons = [
        n if n[0] != 12 else (12, "sensory", "mechanosensory", "head bristle", "right", "BM_Taste")
        for n in tiny_fafb.neurons
    ]
    tiny_fafb.write()
    cfg = dataclasses.replace(CFG, ports=dataclasses.replace(PORTS, bristle_types=ANTERIOR))
    with pytest.raises(
        InputError,
        match=r"classification.csv.gz: port population 'bristle_right' is empty \(no neuron "
        r"with sub_class 'head bristle' \(types BM_Ant, BM_Fr, BM_FrOr, BM_Or, BM_Vib\) and "
        r"side 'right'\)",
    ):
        run(tiny_fafb.folder, tmp_path / "out", cfg)


def test_synthetic_brain_keeps_the_authors_anterior_share(tmp_path):
    cfg = SyntheticConfig(n_neurons=20_000, mean_out_degree=8.0, min_synapses=5, seed=0)
    synthetic.generate(cfg, tmp_path / "raw", log=lambda _: None)
    ports_cfg = dataclasses.replace(PORTS, bristle_types=ANTERIOR)
    stats = run(tmp_path / "raw", tmp_path / "out", dataclasses.replace(CFG, ports=ports_cfg))
    selection = stats["bristle_selection"]
    kept = selection["kept"]["left"] + selection["kept"]["right"]
    assert kept == pytest.approx(selection["head_bristle_neurons"] * 77 / 305, abs=2)
    assert "BM_InOm" not in selection["per_type"]  # interommatidial = eye bristle
    for name, row in selection["per_type"].items():
        assert row["touch_port"] is (name in ANTERIOR), name
