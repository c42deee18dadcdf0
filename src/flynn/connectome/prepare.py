"""FAFB tables -> the prepared wiring: weight matrix, leak classes and port populations.

The same code serves the FlyWire v783 files and the synthetic ones. Steps:

1. neuron index = every root id of ``classification`` (all proofread neurons, isolated ones
   included), sorted; root ids stay int64 end to end (uint64 <-> int64 mixing in numpy goes
   through float64 and silently merges neighbouring ids);
2. rows of the edge list are summed per (pre, post) over neuropils, then pairs with a total
   below ``min_synapses`` are dropped (thresholding single rows would give other counts);
3. CSR matrix rows = post, cols = pre, values = synapse counts; weights are the counts scaled so
   that the spectral radius is ``spectral_radius`` (0.9);
4. leak class per neuron from ``primary_type``: the sorted distinct types are classes 1..K,
   untyped neurons class 0 ("unknown");
5. ports: L1/L2/L3 per eye from ``column_assignment`` (eye from the ``hemisphere`` label, never
   from coordinates; positions normalised per eye and axis to [-1, 1]), Johnston's-organ wind
   neurons, left/right anterior head bristles (``bristle_types``), descending neurons.

The scaling of step 3, the leak classes of step 4, the stats and the file format are shared with
the SmallWorldNet wiring (``flynn.connectome.wiring``).
"""

from __future__ import annotations

import logging
import re
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import scipy.sparse as sp

from flynn import seeding
from flynn.config import PortsConfig, PrepareConfig
from flynn.connectome import graph
from flynn.connectome.wiring import (
    UNKNOWN_CLASS,
    PreparedConnectome,
    leak_classes,
    spectral_radius,
    wiring_stats,
    write_prepared,
)
from flynn.errors import InputError
from flynn.io import read_csv_table

LOGGER = logging.getLogger("flynn.prepare")

# Figures the paper reports for FlyWire v783 (>= 5 synapses; docs/sources.md#p3); the
# descending count is v783's own (docs/sources.md#d3).
PAPER_V783 = {
    "neurons": 139_255,
    "connections": 5_342_445,
    "sparsity_percent": 99.9725,
    "descending": 1_303,
}
# The authors' port populations (their CSV row counts, docs/sources.md#c3): L neurons are L1 +
# L2 + L3 of one eye.
AUTHORS_POPULATIONS = {
    "L_left": 2_208,
    "L_right": 2_310,
    "jo": 222,
    "bristle_left": 37,
    "bristle_right": 40,
    "descending": 1_303,
}
# Beyond this relative difference from the paper's connection count prepare_connectome stops
# (connectome.flywire.allow_count_mismatch lets it go on): a wrong Codex file or threshold.
CONNECTION_TOLERANCE = 0.01
INT_ID = "integer root ids"


@dataclass(frozen=True)
class FafbPaths:
    """The four Codex files prepare needs."""

    connections: Path
    classification: Path
    cell_types: Path
    column_assignment: Path

    @classmethod
    def in_folder(
        cls, folder: str | Path, connections_file: str = "connections.csv.gz"
    ) -> FafbPaths:
        folder = Path(folder)
        return cls(
            connections=folder / connections_file,
            classification=folder / "classification.csv.gz",
            cell_types=folder / "consolidated_cell_types.csv.gz",
            column_assignment=folder / "column_assignment.csv.gz",
        )


@dataclass(frozen=True)
class FafbTables:
    """The columns of the Codex files that prepare uses, as numpy arrays."""

    paths: FafbPaths
    pre: np.ndarray  # (rows,) int64 root ids
    post: np.ndarray  # (rows,) int64 root ids
    syn_count: np.ndarray  # (rows,) int64
    classification: pd.DataFrame  # root_id, super_class, sub_class, side (+ class, flow)
    cell_types: pd.DataFrame  # root_id, primary_type
    columns: pd.DataFrame  # root_id, hemisphere, type, x, y


def normalise_label(text: object) -> str:
    """Lower case, spaces/underscores/dashes folded to '_' ('eye bristle' == 'eye_bristle')."""
    if text is None or (isinstance(text, float) and np.isnan(text)):
        return ""
    return re.sub(r"[\s_\-]+", "_", str(text).strip().lower())


def _ids(table: pa.Table, column: str, path: Path) -> np.ndarray:
    values = table.column(column)
    if values.null_count:
        raise InputError(
            f"{path}: column {column}: {values.null_count} empty values, expected {INT_ID}"
        )
    return values.to_numpy().astype(np.int64, copy=False)


def _strings(table: pa.Table, column: str) -> np.ndarray:
    if column not in table.column_names:
        return np.full(table.num_rows, "", dtype=object)
    return np.asarray(table.column(column).fill_null("").to_pylist(), dtype=object)


def _check_unique(ids: np.ndarray, path: Path, column: str = "root_id") -> None:
    uniq, counts = np.unique(ids, return_counts=True)
    if (counts > 1).any():
        dupes = uniq[counts > 1]
        raise InputError(
            f"{path}: column {column}: {dupes.size} duplicate root ids (first: {dupes[0]}); "
            "expected one row per neuron"
        )


# What each checked column must hold, for the one-line errors of read_csv_table.
_MEANING = {
    "pre_root_id": INT_ID,
    "post_root_id": INT_ID,
    "root_id": INT_ID,
    "syn_count": "integer synapse counts",
    "x": "numbers",
    "y": "numbers",
}


def _read_connections(path: Path) -> tuple[pa.Table, np.ndarray]:
    """The edge list and its (rows,) synapse counts, checked non-empty and >= 0."""
    edges = read_csv_table(
        path,
        required={"pre_root_id": pa.int64(), "post_root_id": pa.int64(), "syn_count": pa.int64()},
        expected_meaning=_MEANING,
    )
    syn = edges.column("syn_count")
    if syn.null_count:
        raise InputError(
            f"{path}: column syn_count: {syn.null_count} empty values, "
            "expected integer synapse counts"
        )
    syn_count = syn.to_numpy()
    if (syn_count < 0).any():
        raise InputError(f"{path}: column syn_count: negative values, expected counts >= 0")
    return edges, syn_count


def _read_annotations(paths: FafbPaths) -> tuple[pa.Table, pa.Table, pa.Table]:
    """The classification, cell-type and column-assignment files, their columns typed."""
    text = pa.string()
    classes = read_csv_table(
        paths.classification,
        required={"root_id": pa.int64(), "super_class": text, "sub_class": text, "side": text},
        optional={"class": text, "flow": text},
        expected_meaning=_MEANING,
    )
    types = read_csv_table(
        paths.cell_types,
        required={"root_id": pa.int64(), "primary_type": text},
        expected_meaning=_MEANING,
    )
    columns = read_csv_table(
        paths.column_assignment,
        required={
            "root_id": pa.int64(),
            "hemisphere": text,
            "type": text,
            "x": pa.float64(),
            "y": pa.float64(),
        },
        expected_meaning=_MEANING,
    )
    return classes, types, columns


def _classification_frame(classes: pa.Table, path: Path) -> pd.DataFrame:
    """root_id and the label columns, one row per neuron (missing labels are '')."""
    frame = pd.DataFrame(
        {
            "root_id": _ids(classes, "root_id", path),
            **{
                name: _strings(classes, name)
                for name in ("super_class", "class", "sub_class", "side", "flow")
            },
        }
    )
    _check_unique(frame["root_id"].to_numpy(), path)
    return frame


def _cell_type_frame(types: pa.Table, path: Path) -> pd.DataFrame:
    """root_id and primary_type, one row per neuron."""
    frame = pd.DataFrame(
        {"root_id": _ids(types, "root_id", path), "primary_type": _strings(types, "primary_type")}
    )
    _check_unique(frame["root_id"].to_numpy(), path)
    return frame


def _column_frame(columns: pa.Table, path: Path) -> pd.DataFrame:
    """root_id, hemisphere, type and the column's lattice position x, y; one row per neuron."""
    frame = pd.DataFrame(
        {
            "root_id": _ids(columns, "root_id", path),
            "hemisphere": _strings(columns, "hemisphere"),
            "type": _strings(columns, "type"),
            "x": columns.column("x").to_numpy(zero_copy_only=False),
            "y": columns.column("y").to_numpy(zero_copy_only=False),
        }
    )
    _check_unique(frame["root_id"].to_numpy(), path)
    return frame


def load_tables(paths: FafbPaths) -> FafbTables:
    """Read and check the four Codex files; one-line errors name the file and column.

    All four files are read before any id is checked, so with several bad files the error
    raised is the same as it always was.
    """
    edges, syn_count = _read_connections(paths.connections)
    classes, types, columns = _read_annotations(paths)
    classification = _classification_frame(classes, paths.classification)
    cell_types = _cell_type_frame(types, paths.cell_types)
    column_frame = _column_frame(columns, paths.column_assignment)
    return FafbTables(
        paths=paths,
        pre=_ids(edges, "pre_root_id", paths.connections),
        post=_ids(edges, "post_root_id", paths.connections),
        syn_count=syn_count.astype(np.int64, copy=False),
        classification=classification,
        cell_types=cell_types,
        columns=column_frame,
    )


def index_of(sorted_ids: np.ndarray, ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Positions of ``ids`` in ``sorted_ids`` (both int64) and a mask of the ids found."""
    sorted_ids = np.asarray(sorted_ids, dtype=np.int64)
    ids = np.asarray(ids, dtype=np.int64)
    position = np.searchsorted(sorted_ids, ids).clip(0, max(sorted_ids.size - 1, 0))
    found = sorted_ids[position] == ids if sorted_ids.size else np.zeros(ids.size, bool)
    return position, found


def aggregate_pairs(
    pre_idx: np.ndarray, post_idx: np.ndarray, syn_count: np.ndarray, n: int, min_synapses: int
) -> tuple[sp.csr_matrix, int]:
    """Sum rows per (post, pre) over neuropils, then keep pairs with total >= ``min_synapses``.

    Returns the (n, n) int64 CSR matrix (rows = post) and the number of pairs before the cut.
    """
    matrix = sp.coo_matrix(
        (syn_count.astype(np.int64), (post_idx, pre_idx)), shape=(n, n)
    ).tocsr()  # tocsr sums duplicate (post, pre) entries
    matrix.sum_duplicates()
    matrix.eliminate_zeros()
    pairs_before = int(matrix.nnz)
    matrix.data[matrix.data < min_synapses] = 0
    matrix.eliminate_zeros()
    matrix.sort_indices()
    return matrix, pairs_before


def _normalise_to_unit(values: np.ndarray) -> np.ndarray:
    low, high = float(np.min(values)), float(np.max(values))
    if high - low < 1e-12:
        return np.zeros_like(values, dtype=np.float64)
    return 2.0 * (values - low) / (high - low) - 1.0


def _eye_side(label: object) -> str:
    value = normalise_label(label)
    return {"l": "left", "left": "left", "r": "right", "right": "right"}.get(value, value)


def _eye_columns(
    ids: np.ndarray, columns: pd.DataFrame, wanted: dict[str, str], log: Callable[[str], None]
) -> pd.DataFrame:
    """column_assignment rows of classified neurons whose normalised type is in ``wanted``.

    Adds each row's neuron index (idx) and its eye (side, from the hemisphere label).
    """
    position, found = index_of(ids, columns["root_id"].to_numpy())
    if (~found).any():
        log(
            f"ports: {int((~found).sum())} column_assignment neurons are not in "
            "classification; ignored"
        )
    eye_columns = columns.assign(idx=position, side=[_eye_side(h) for h in columns["hemisphere"]])[
        found
    ]
    return eye_columns[eye_columns["type"].map(normalise_label).isin(wanted)]


def _eye_ports(
    neurons: pd.DataFrame,
    columns: pd.DataFrame,
    cfg: PortsConfig,
    sources: FafbPaths,
    log: Callable[[str], None],
) -> list[pd.DataFrame]:
    """Port rows per eye type and side ('L1_left', ...), x/y normalised per eye to [-1, 1]."""
    ids = neurons["root_id"].to_numpy(dtype=np.int64)
    wanted = {normalise_label(t): t for t in cfg.eye_types}
    eye_columns = _eye_columns(ids, columns, wanted, log)
    rows = []
    for side in ("left", "right"):
        eye = eye_columns[eye_columns["side"] == side]
        # L1/L2/L3 of one column share one position: the eye's lattice stretched to [-1, 1].
        x = _normalise_to_unit(eye["x"].to_numpy(dtype=np.float64)) if len(eye) else np.empty(0)
        y = _normalise_to_unit(eye["y"].to_numpy(dtype=np.float64)) if len(eye) else np.empty(0)
        eye = eye.assign(x=x, y=y)
        for key, type_name in wanted.items():
            members = eye[eye["type"].map(normalise_label) == key].sort_values("idx")
            name = f"{type_name}_{side}"
            if members.empty:
                raise InputError(
                    f"{sources.column_assignment}: port population '{name}' is empty "
                    f"(no row with type {type_name!r} and hemisphere {side!r})"
                )
            rows.append(
                _port_rows(name, members["idx"].to_numpy(), ids, members["x"], members["y"])
            )
    return rows


def _label_selections(neurons: pd.DataFrame, cfg: PortsConfig) -> dict[str, tuple[pd.Series, str]]:
    """Population -> (neuron mask, the rule in words) for JO, head bristles and descending."""
    sub_class = neurons["sub_class"].map(normalise_label)
    side = neurons["side"].map(normalise_label)
    jo = sub_class == normalise_label(cfg.jo_sub_class)
    if cfg.jo_type_prefixes:
        typed = neurons["cell_type"] != ""
        prefix = neurons["cell_type"].str.startswith(tuple(cfg.jo_type_prefixes))
        jo &= (prefix | ~typed) if cfg.jo_include_untyped else prefix
    bristle = (sub_class == normalise_label(cfg.bristle_sub_class)) & type_is_one_of(
        neurons["cell_type"], cfg.bristle_types
    )
    bristle_rule = f"sub_class {cfg.bristle_sub_class!r}" + (
        f" (types {', '.join(cfg.bristle_types)})" if cfg.bristle_types else ""
    )
    descending = neurons["super_class"].map(normalise_label) == normalise_label(
        cfg.descending_super_class
    )
    return {
        "jo": (
            jo,
            f"sub_class {cfg.jo_sub_class!r} (types {', '.join(cfg.jo_type_prefixes) or 'any'})",
        ),
        "bristle_left": (bristle & (side == "left"), f"{bristle_rule} and side 'left'"),
        "bristle_right": (bristle & (side == "right"), f"{bristle_rule} and side 'right'"),
        "descending": (descending, f"super_class {cfg.descending_super_class!r}"),
    }


def _labelled_ports(
    neurons: pd.DataFrame, cfg: PortsConfig, sources: FafbPaths
) -> list[pd.DataFrame]:
    """Port rows of the populations chosen by classification labels (JO, bristles, DNs)."""
    ids = neurons["root_id"].to_numpy(dtype=np.int64)
    rows = []
    for name, (mask, rule) in _label_selections(neurons, cfg).items():
        idx = np.flatnonzero(mask.to_numpy())
        if idx.size == 0:
            raise InputError(
                f"{sources.classification}: port population '{name}' is empty "
                f"(no neuron with {rule})"
            )
        rows.append(_port_rows(name, idx, ids))
    return rows


def build_ports(
    neurons: pd.DataFrame,
    columns: pd.DataFrame,
    cfg: PortsConfig,
    sources: FafbPaths,
    log: Callable[[str], None] = LOGGER.info,
) -> pd.DataFrame:
    """Port populations (population, idx, root_id, x, y); x/y only for eye neurons.

    Raises InputError naming the files and labels when a population comes out empty.
    """
    rows = _eye_ports(neurons, columns, cfg, sources, log) + _labelled_ports(neurons, cfg, sources)
    return pd.concat(rows, ignore_index=True)


def type_is_one_of(cell_type: pd.Series, names: Sequence[str]) -> pd.Series:
    """True where the type is one of ``names`` or one of them plus a '_' suffix.

    Compared normalised, so 'BM_Fr' matches 'BM_Fr' and 'bm_fr_2' but not 'BM_FrOr'. An empty
    ``names`` keeps everything.
    """
    if not names:
        return pd.Series(True, index=cell_type.index)
    wanted = tuple(normalise_label(name) for name in names)
    normalised = cell_type.map(normalise_label)
    return normalised.isin(wanted) | normalised.str.startswith(tuple(f"{w}_" for w in wanted))


def bristle_composition(neurons: pd.DataFrame, cfg: PortsConfig) -> dict[str, Any]:
    """Head-bristle neurons per type and side, and whether the touch ports use the type.

    Written to stats.json so that the anterior-head rule can be read against the FlyWire
    types it keeps and drops (the authors' lists: 37 left, 40 right).
    """
    head = neurons[
        neurons["sub_class"].map(normalise_label) == normalise_label(cfg.bristle_sub_class)
    ]
    side = head["side"].map(normalise_label)
    cell_type = head["cell_type"].replace("", UNKNOWN_CLASS)
    used = type_is_one_of(head["cell_type"], cfg.bristle_types)
    per_type = {}
    for name in sorted(set(cell_type)):
        rows = cell_type == name
        per_type[name] = {
            "left": int((rows & (side == "left")).sum()),
            "right": int((rows & (side == "right")).sum()),
            "touch_port": bool(used[rows].all()),
        }
    return {
        "types_kept": list(cfg.bristle_types) or "all",
        "head_bristle_neurons": len(head),
        "kept": {
            "left": int((used & (side == "left")).sum()),
            "right": int((used & (side == "right")).sum()),
        },
        "per_type": per_type,
    }


def _port_rows(name: str, idx: np.ndarray, ids: np.ndarray, x=None, y=None) -> pd.DataFrame:
    idx = np.asarray(idx, dtype=np.int64)
    nan = np.full(idx.size, np.nan)
    return pd.DataFrame(
        {
            "population": name,
            "idx": idx,
            "root_id": ids[idx],
            "x": nan if x is None else np.asarray(x, dtype=np.float64),
            "y": nan if y is None else np.asarray(y, dtype=np.float64),
        }
    )


def _synapse_matrix(
    tables: FafbTables,
    ids: np.ndarray,
    min_synapses: int,
    log: Callable[[str], None],
    started: float,
) -> tuple[sp.csr_matrix, int]:
    """The (n, n) thresholded count matrix over the sorted ``ids`` and the pairs before the cut.

    Raises InputError when an edge names an unclassified neuron or no pair survives the cut.
    """
    n = ids.size
    pre_idx, pre_found = index_of(ids, tables.pre)
    post_idx, post_found = index_of(ids, tables.post)
    for found, column, values in (
        (pre_found, "pre_root_id", tables.pre),
        (post_found, "post_root_id", tables.post),
    ):
        if not found.all():
            raise InputError(
                f"{tables.paths.connections}: column {column}: {int((~found).sum())} rows name "
                f"root ids missing from {tables.paths.classification.name} "
                f"(first: {values[~found][0]})"
            )
    syn, pairs_before = aggregate_pairs(pre_idx, post_idx, tables.syn_count, n, min_synapses)
    if syn.nnz == 0:
        raise InputError(
            f"{tables.paths.connections}: column syn_count: no (pre, post) pair reaches "
            f"{min_synapses} synapses"
        )
    log(
        f"prepare: {tables.syn_count.size} rows -> {pairs_before} pairs -> {syn.nnz} pairs with "
        f">= {min_synapses} synapses over {n} neurons ({time.monotonic() - started:.1f} s)"
    )
    return syn, pairs_before


def _neuron_table(classification: pd.DataFrame, cell_types: pd.DataFrame) -> pd.DataFrame:
    """One row per neuron of ``classification`` (sorted by root id): labels and leak class."""
    ids = classification["root_id"].to_numpy(dtype=np.int64)
    n = ids.size
    type_pos, type_found = index_of(ids, cell_types["root_id"].to_numpy())
    cell_type = np.full(n, "", dtype=object)
    cell_type[type_pos[type_found]] = cell_types["primary_type"].to_numpy()[type_found]
    cell_type = np.asarray([str(t).strip() for t in cell_type], dtype=object)
    leak, _ = leak_classes(cell_type)
    return pd.DataFrame(
        {
            "idx": np.arange(n, dtype=np.int64),
            "root_id": ids,
            "cell_type": cell_type,
            "leak_class": leak,
            "super_class": classification["super_class"].to_numpy(),
            "sub_class": classification["sub_class"].to_numpy(),
            "side": classification["side"].to_numpy(),
        }
    )


def port_counts(populations: Mapping[str, int]) -> dict[str, int]:
    """The port populations under the names of the authors' lists (L neurons summed per eye)."""
    counts = dict(populations)
    for side in ("left", "right"):
        counts[f"L_{side}"] = sum(populations.get(f"L{k}_{side}", 0) for k in (1, 2, 3))
    return counts


def _flywire_comparison(stats: dict[str, Any]) -> dict[str, Any]:
    """This run's counts beside the paper's v783 figures and the authors' port lists, each with
    its difference (pipeline - reference)."""
    ours = {
        "neurons": stats["neurons"],
        "connections": stats["connections"],
        "sparsity_percent": round(stats["sparsity_percent"], 4),
        "descending": stats["populations"]["descending"],
    }
    ports = port_counts(stats["populations"])

    def difference(pipeline: float, reference: float) -> float:
        return round(pipeline - reference, 4)

    return {
        "paper_comparison": {
            key: {
                "pipeline": ours[key],
                "paper": value,
                "difference": difference(ours[key], value),
                "match": ours[key] == value,
            }
            for key, value in PAPER_V783.items()
        },
        # The authors' port lists (docs/sources.md#c3), beside this selection's counts.
        "authors_populations": {
            key: {
                "pipeline": ports.get(key, 0),
                "authors": value,
                "difference": ports.get(key, 0) - value,
            }
            for key, value in AUTHORS_POPULATIONS.items()
        },
    }


def check_flywire_counts(
    comparison: Mapping[str, Any],
    connections_file: str,
    min_synapses: int,
    allow_mismatch: bool,
    log: Callable[[str], None],
) -> None:
    """Log every count that differs from the paper's or the authors'; raise InputError (one
    line, naming the counts) when the connections differ by more than CONNECTION_TOLERANCE and
    ``allow_mismatch`` is not set."""
    for group, reference, whose in (
        ("paper_comparison", "paper", "the paper's"),
        ("authors_populations", "authors", "the authors'"),
    ):
        for key, row in comparison[group].items():
            if row["difference"]:
                log(
                    f"prepare: {key} {row['pipeline']} vs {whose} {row[reference]} "
                    f"(difference {row['difference']:+})"
                )
    row = comparison["paper_comparison"]["connections"]
    relative = abs(row["difference"]) / row["paper"]
    if relative > CONNECTION_TOLERANCE and not allow_mismatch:
        raise InputError(
            f"{connections_file}: {row['pipeline']:,} connections of >= {min_synapses} "
            f"synapses, the paper has {row['paper']:,} ({relative:.1%} apart, more than "
            f"{CONNECTION_TOLERANCE:.0%}); check connectome.flywire.connections_file and "
            "connectome.min_synapses, or set connectome.flywire.allow_count_mismatch: true"
        )


def _source_stats(tables: FafbTables, cfg: PrepareConfig, pairs_before: int) -> dict[str, Any]:
    """Where the fly wiring came from and how its edge list was thresholded."""
    return {
        "source": cfg.source,
        "synthetic": cfg.source == "synthetic",
        "connections_file": tables.paths.connections.name,
        "rows_read": int(tables.syn_count.size),
        "pairs_before_threshold": pairs_before,
        "min_synapses": cfg.min_synapses,
    }


def prepare(
    tables: FafbTables, cfg: PrepareConfig, log: Callable[[str], None] = LOGGER.info
) -> PreparedConnectome:
    """Build the prepared wiring from checked tables (no file is written here)."""
    started = time.monotonic()
    classification = tables.classification.sort_values("root_id", kind="stable").reset_index(
        drop=True
    )
    ids = classification["root_id"].to_numpy(dtype=np.int64)
    syn, pairs_before = _synapse_matrix(tables, ids, cfg.min_synapses, log, started)
    if cfg.source == "flywire":
        # Before the minutes of spectral radius and graph figures: a wrong file stops here.
        paper = PAPER_V783["connections"]
        early = {
            "connections": {"pipeline": syn.nnz, "paper": paper, "difference": syn.nnz - paper}
        }
        check_flywire_counts(
            {"paper_comparison": early, "authors_populations": {}},
            cfg.connections_file,
            cfg.min_synapses,
            cfg.allow_count_mismatch,
            lambda _: None,
        )
    neurons = _neuron_table(classification, tables.cell_types)
    ports = build_ports(neurons, tables.columns, cfg.ports, tables.paths, log)

    rho = spectral_radius(syn)
    scale = cfg.spectral_radius / rho
    log(
        f"prepare: spectral radius of the counts {rho:.4f} -> scale {scale:.6g} "
        f"({time.monotonic() - started:.1f} s)"
    )
    stats: dict[str, Any] = {
        **_source_stats(tables, cfg, pairs_before),
        **wiring_stats(syn, neurons, ports, rho, cfg.spectral_radius),
        "bristle_selection": bristle_composition(neurons, cfg.ports),
        "graph": graph.graph_summary(
            syn,
            seeding.rng(cfg.seed, "graph_metrics", 0),
            clustering_nodes=cfg.clustering_nodes,
            path_sources=cfg.path_sources,
        ),
    }
    log(f"prepare: graph figures {stats['graph']} ({time.monotonic() - started:.1f} s)")
    if cfg.source == "flywire":
        stats.update(_flywire_comparison(stats))
        check_flywire_counts(
            stats, cfg.connections_file, cfg.min_synapses, cfg.allow_count_mismatch, log
        )
    return PreparedConnectome(neurons, syn, scale, rho, ports, stats)


def run(
    paths: FafbPaths,
    out_dir: str | Path,
    cfg: PrepareConfig,
    log: Callable[[str], None] = LOGGER.info,
) -> dict[str, Any]:
    """Read, prepare and write ``out_dir`` (neurons, weights, ports, stats). Returns the stats.

    Everything is computed before the first file is written, so bad input leaves no output.
    """
    started = time.monotonic()
    tables = load_tables(paths)
    log(
        f"prepare: read {paths.connections.name} and annotations "
        f"({time.monotonic() - started:.1f} s)"
    )
    prepared = prepare(tables, cfg, log)
    write_prepared(prepared, out_dir, cfg.spectral_radius)
    log(f"prepare: wrote {out_dir} ({time.monotonic() - started:.1f} s)")
    return prepared.stats
