"""Synthetic connectome in the exact file formats of the FlyWire Codex v783 dumps.

Not biology, and its metadata says so; it has the structure the models rely on, so the same
``prepare_connectome`` code runs on it and on the real files:

* left/right eyes whose columnar neurons (L1, L2, L3, ... as in ``column_assignment``) sit on
  a hexagonal column lattice, with retinotopic (same/neighbouring column) connections;
* optic -> visual projection -> central -> descending -> motor pathways, recurrence inside
  and between them, centrifugal feedback to the optic lobes;
* Johnston's-organ wind neurons (sub_class ``wind_gravity``, types JO-C*/JO-E*), left and
  right head-bristle neurons, other sensory classes;
* heavy-tailed synapse counts per pair, every pair >= ``min_synapses`` in total (Codex keeps a
  pair by its total) but split over up to three neuropils, so thresholding single rows would
  give a different answer;
* cell types shared by groups of neurons, some neurons untyped.

Super-class proportions follow v783 (139,255 neurons); at ``n_neurons=139255`` and
``mean_out_degree=38.4`` the edge list has ~5.3 M pairs.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa

from flynn import seeding
from flynn.config import SyntheticConfig
from flynn.connectome.codex import (
    CELL_TYPES_HEADER,
    CLASSIFICATION_HEADER,
    COLUMN_HEADER,
    CONNECTIONS_HEADER,
)
from flynn.io import write_csv_gz, write_json

LOGGER = logging.getLogger("flynn.synthetic")

V783_NEURONS = 139_255
SUPER_CLASS_COUNTS_V783 = {
    "optic": 77_505,
    "central": 32_384,
    "sensory": 16_934,
    "visual_projection": 8_057,
    "ascending": 2_362,
    "descending": 1_303,
    "visual_centrifugal": 524,
    "motor": 106,
    "endocrine": 80,
}
# Columnar optic-lobe types in the order they are kept when a small connectome has room for
# only a few per column (the three camera-fed types always come first).
# fmt: off
COLUMN_TYPES = (
    "L1", "L2", "L3", "Mi1", "Tm3", "L5", "Mi4", "Mi9", "Tm1", "Tm2", "T4a", "T5a", "L4", "Tm4",
    "Tm9", "T4b", "T5b", "T4c", "T5c", "T4d", "T5d", "C2", "C3", "Tm20", "TmY5a", "T1", "T2",
    "T2a", "T3",
)
# fmt: on
V783_COLUMNS_PER_EYE = 800
COLUMNAR_SHARE_OF_OPTIC = 45_528 / 77_505

FILE_NAMES = (
    "connections.csv.gz",
    "classification.csv.gz",
    "consolidated_cell_types.csv.gz",
    "column_assignment.csv.gz",
)
NT_TYPES = ("ACH", "GABA", "GLUT", "DA", "SER", "OCT")
NT_PROBABILITIES = (0.55, 0.2, 0.17, 0.04, 0.02, 0.02)
JO_WIND_TYPES = ("JO-CA", "JO-CL", "JO-CM", "JO-EDC", "JO-EDM", "JO-EDP", "JO-EV")
# FlyWire's head bristle mechanosensory types (Eichler et al. 2024): those of the anterior head,
# which the touch ports keep (connectome.ports.bristle_types), and the dorsal, posterior and
# mouthpart ones. Interommatidial bristles (BM_InOm) are the 'eye bristle' sub_class.
ANTERIOR_BRISTLE_TYPES = ("BM_Ant", "BM_Fr", "BM_FrOr", "BM_Or", "BM_Vib")
OTHER_HEAD_BRISTLE_TYPES = (
    "BM_Oc", "BM_InOc", "BM_Vt_PoOc", "BM_dOcci", "BM_dPoOr", "BM_vOcci_vPoOr",
    "BM_Taste", "BM_Hau", "BM_MaPa",
)  # fmt: skip
# The authors' anterior lists hold 77 of v783's ~305 head bristles; the synthetic brain keeps
# that share (its per-type split is uniform, not FlyWire's).
ANTERIOR_BRISTLE_SHARE = 77 / 305

# Neuropils a pair's synapses may be split over, by the region of the post-synaptic neuron.
REGION_NEUROPILS = {
    "optic_left": ("ME_L", "LO_L", "LOP_L", "LA_L", "AME_L"),
    "optic_right": ("ME_R", "LO_R", "LOP_R", "LA_R", "AME_R"),
    "central": ("FB", "EB", "PB", "NO", "SMP_L", "SMP_R", "LAL_L", "LAL_R", "CRE_L", "CRE_R"),
    "sensory": ("AL_L", "AL_R", "AMMC_L", "AMMC_R", "SAD", "GNG"),
    "motor": ("GNG", "SAD", "IPS_L", "IPS_R", "SPS_L", "SPS_R"),
}


@dataclass
class _Neurons:
    """Per-neuron labels of the synthetic brain (index = neuron index before shuffling)."""

    super_class: np.ndarray
    cls: np.ndarray
    sub_class: np.ndarray
    side: np.ndarray
    primary_type: np.ndarray
    group: np.ndarray  # pathway group name per neuron
    eye: np.ndarray  # 0 left, 1 right, -1 not columnar
    column: np.ndarray  # column index within its eye, -1 if not columnar
    column_type: np.ndarray  # index into the kept column types, -1 if not columnar

    @property
    def n(self) -> int:
        return len(self.super_class)


def _scaled_counts(n_neurons: int) -> dict[str, int]:
    # Every class keeps v783's share of the neurons...
    scale = n_neurons / V783_NEURONS
    # ...but a small brain keeps a few of each: the models read their command from the
    # descending neurons, and a class scaled to zero would lose its pathways.
    minimum = {"descending": 8, "motor": 2, "endocrine": 2, "visual_centrifugal": 4}
    counts = {
        name: max(minimum.get(name, 4), round(count * scale))
        for name, count in SUPER_CLASS_COUNTS_V783.items()
    }
    # Rounding and the minimums leave the sum off n_neurons; the largest pool of generic
    # neurons absorbs the difference so the total is exact.
    counts["central"] += n_neurons - sum(counts.values())
    return counts


def _hex_lattice(n_columns: int) -> np.ndarray:
    """The ``n_columns`` points of an offset hex lattice closest to its centre: (i, j) ints."""
    # A square of side ~sqrt(C) holds C points; the margin of 2 lets the elliptical cut below
    # choose the closest ones without running into the square's edge.
    half = int(np.ceil(np.sqrt(n_columns))) + 2
    i, j = np.meshgrid(np.arange(-half, half + 1), np.arange(-half, half + 1), indexing="ij")
    i, j = i.ravel(), j.ravel()
    # Offset hex layout with unit spacing: columns sqrt(3)/2 apart, odd columns half a row up,
    # so every point has six neighbours at distance 1.
    x = i * np.sqrt(3) / 2
    y = j + 0.5 * (i & 1)
    # Eyes are taller than wide; the tie-break keeps the choice deterministic.
    order = np.lexsort((j, i, (x / 0.8) ** 2 + y**2))
    keep = order[:n_columns]
    return np.stack([i[keep], j[keep]], axis=1)


def _hex_neighbours(lattice: np.ndarray) -> np.ndarray:
    """(C, 7) column indices of each column and its six hex neighbours (-1 where absent)."""
    lookup = {(int(a), int(b)): k for k, (a, b) in enumerate(lattice)}
    table = np.full((len(lattice), 7), -1, dtype=np.int64)
    for k, (a, b) in enumerate(lattice):
        a, b = int(a), int(b)
        # Offset layout: odd columns are shifted half a row up.
        dj = (0, 1) if a & 1 else (-1, 0)
        candidates = [(a, b), (a, b - 1), (a, b + 1)]
        candidates += [
            (a - 1, b + dj[0]),
            (a - 1, b + dj[1]),
            (a + 1, b + dj[0]),
            (a + 1, b + dj[1]),
        ]
        for slot, key in enumerate(candidates):
            table[k, slot] = lookup.get(key, -1)
    return table


class _NeuronRows:
    """Per-neuron labels collected population by population, in neuron-index order."""

    def __init__(self) -> None:
        self.labels: dict[str, list] = {k: [] for k in _Neurons.__dataclass_fields__}

    def add(
        self,
        count: int,
        super_class: str,
        group: str,
        side,
        *,
        cls: str = "",
        sub: str = "",
        types=None,
        eye: int = -1,
        column=None,
        column_type=None,
    ) -> None:
        """Append ``count`` neurons; ``side``/``types``/``column*`` are one value or (count,)."""
        labels = self.labels
        labels["super_class"] += [super_class] * count
        labels["cls"] += [cls] * count
        labels["sub_class"] += [sub] * count
        labels["group"] += [group] * count
        labels["side"] += list(side) if not isinstance(side, str) else [side] * count
        labels["primary_type"] += list(types) if types is not None else [""] * count
        labels["eye"] += [eye] * count
        labels["column"] += list(column) if column is not None else [-1] * count
        labels["column_type"] += list(column_type) if column_type is not None else [-1] * count

    def neurons(self) -> _Neurons:
        """The collected labels as arrays."""
        # Object dtype: numpy's fixed-width strings would silently truncate types assigned later.
        return _Neurons(
            **{
                k: np.asarray(v, dtype=object if isinstance(v[0], str) else np.int64)
                for k, v in self.labels.items()
            }
        )


def _sides(rng: np.random.Generator, count: int, options=("left", "right")) -> np.ndarray:
    """(count,) sides drawn uniformly from ``options``."""
    return rng.choice(np.asarray(options), size=count)


def _column_layout(
    n_neurons: int, n_optic_side: int, eye_columns: tuple[int, int] | None
) -> tuple[tuple[int, int], tuple[str, ...]]:
    """(left, right) columns and the column types kept (at least L1-L3) for the optic lobes.

    ``eye_columns`` None scales v783's 800 columns per eye with the square root of the size.
    Raises ValueError when the requested columns do not fit one eye's optic lobe.
    """
    if eye_columns is None:
        # The square root keeps an eye's resolution from collapsing with the brain's size
        # (a linear scale would leave a few columns); 7 is one column and its six neighbours.
        n_columns = max(7, round(V783_COLUMNS_PER_EYE * np.sqrt(n_neurons / V783_NEURONS)))
        wanted = (n_columns, n_columns)
    else:
        wanted = (int(eye_columns[0]), int(eye_columns[1]))
    # Types per column: v783's columnar share of one optic lobe spread over its columns; at
    # least the three the cameras feed (L1-L3), at most the types there are.
    n_types = int(
        np.clip(COLUMNAR_SHARE_OF_OPTIC * n_optic_side // max(wanted), 3, len(COLUMN_TYPES))
    )
    if eye_columns is None:
        # The scaled count may not fit a tiny lobe even at three types: fewer columns then.
        capped = min(wanted[0], n_optic_side // n_types)
        return (capped, capped), COLUMN_TYPES[:n_types]
    # Requested columns are honoured or refused, never silently shrunk.
    if max(wanted) * n_types > n_optic_side:
        raise ValueError(
            f"connectome.synthetic.eye_columns {list(wanted)}: at most {n_optic_side // 3} "
            f"columns fit one eye of {n_optic_side} optic neurons"
        )
    return wanted, COLUMN_TYPES[:n_types]


def _add_optic(
    rows: _NeuronRows, n_optic: int, columns: tuple[int, int], kept_types: tuple[str, ...]
) -> None:
    """Both eyes' columnar neurons (every kept type in every column), then the other optic ones."""
    n_optic_side = n_optic // 2  # one lobe per eye; an odd neuron goes to the left lobe below
    n_types = len(kept_types)
    for eye, side in enumerate(("left", "right")):
        n_columns = columns[eye]
        n_col = n_columns * n_types  # every kept type in every column, as in a real lobe
        # Column-major: a column's neurons are adjacent, its types in the kept order.
        col_index = np.repeat(np.arange(n_columns), n_types)
        type_index = np.tile(np.arange(n_types), n_columns)
        rows.add(
            n_col,
            "optic",
            f"col_{side}",
            side,
            types=[kept_types[t] for t in type_index],
            eye=eye,
            column=col_index,
            column_type=type_index,
        )
        # The lobe's remaining neurons are non-columnar (no camera input, no column).
        rows.add(n_optic_side - n_col, "optic", f"optic_{side}", side)
    # The odd neuron left by halving, so that the optic count stays exact.
    rows.add(n_optic - 2 * n_optic_side, "optic", "optic_left", "left")


def _sensory_sizes(
    n_neurons: int,
    n_sensory: int,
    jo_neurons: int | None,
    anterior_bristles: tuple[int, int] | None,
) -> dict[str, int]:
    """Head bristle, JO, auditory and eye-bristle counts (v783's, scaled) and the rest."""
    # v783's counts (305 head bristles, 484 JO wind/gravity, 359 auditory JO, 1,112 eye
    # bristles) scaled to the brain's size, with floors that keep each population usable as a
    # port (both sides, anterior and other bristles) in a small brain.
    scale = n_neurons / V783_NEURONS
    n_bristle = max(16, round(305 * scale))
    if anterior_bristles is not None:
        # Every side keeps at least one bristle of the other head regions.
        n_bristle = max(n_bristle, 2 * max(anterior_bristles) + 2)
    sizes = {
        "bristle": n_bristle,
        "jo": max(8, round(484 * scale)) if jo_neurons is None else int(jo_neurons),
        "auditory": max(2, round(359 * scale)),
        "eye_bristle": max(2, round(1112 * scale)),
    }
    # The named populations come out of the sensory class's count; the rest are generic.
    sizes["rest"] = n_sensory - sum(sizes.values())
    if sizes["rest"] < 4:
        raise ValueError(f"n_neurons={n_neurons} is too small for the sensory populations")
    return sizes


def _add_head_bristles(
    rows: _NeuronRows,
    n_bristle: int,
    rng: np.random.Generator,
    anterior_bristles: tuple[int, int] | None,
) -> None:
    """Left then right head-bristle neurons, anterior types (the touch ports') and others."""
    # Alternating sides: both heads' halves get the same count (the left one more if odd).
    bristle_sides = np.array(["left", "right"] * (n_bristle // 2) + ["left"] * (n_bristle % 2))
    for index, side in enumerate(("left", "right")):
        k = int((bristle_sides == side).sum())
        if anterior_bristles is None:
            # At least 4 anterior and 1 other neuron per side, so small brains keep both kinds.
            anterior = min(k - 1, max(4, round(k * ANTERIOR_BRISTLE_SHARE)))
        else:
            anterior = int(anterior_bristles[index])
        types = np.concatenate(
            [
                rng.choice(ANTERIOR_BRISTLE_TYPES, size=anterior),
                rng.choice(OTHER_HEAD_BRISTLE_TYPES, size=k - anterior),
            ]
        )
        rows.add(
            k,
            "sensory",
            f"bristle_{side}",
            side,
            cls="mechanosensory",
            sub="head bristle",
            types=rng.permutation(types),
        )


def _add_antennal_and_eye_bristle(
    rows: _NeuronRows, sizes: dict[str, int], rng: np.random.Generator
) -> None:
    """JO wind/gravity neurons, auditory JO neurons and interommatidial (eye) bristles."""
    # Arguments evaluate left to right: each population draws its sides before its types.
    rows.add(
        sizes["jo"],
        "sensory",
        "jo",
        _sides(rng, sizes["jo"]),
        cls="mechanosensory",
        sub="wind_gravity",
        types=rng.choice(JO_WIND_TYPES, size=sizes["jo"]),
    )
    rows.add(
        sizes["auditory"],
        "sensory",
        "sensory_other",
        _sides(rng, sizes["auditory"]),
        cls="mechanosensory",
        sub="auditory",
        types=rng.choice(("JO-A", "JO-B"), size=sizes["auditory"]),
    )
    rows.add(
        sizes["eye_bristle"],
        "sensory",
        "sensory_other",
        _sides(rng, sizes["eye_bristle"]),
        cls="mechanosensory",
        sub="eye bristle",
        types=["BM_InOm"] * sizes["eye_bristle"],
    )


def _add_other_sensory(rows: _NeuronRows, rest: int, rng: np.random.Generator) -> None:
    """The remaining sensory neurons: photoreceptors (60 %), then olfactory and gustatory 2:1."""
    n_photo = rest * 6 // 10
    # Halves, the odd one to the right, so that the two sides add up to n_photo exactly.
    for side, k in (("left", n_photo // 2), ("right", n_photo - n_photo // 2)):
        rows.add(
            k,
            "sensory",
            f"photo_{side}",
            side,
            cls="visual",
            sub="photoreceptor",
            types=rng.choice(("R1-6", "R7", "R8"), size=k, p=(0.75, 0.125, 0.125)),
        )
    n_olf = (rest - n_photo) * 2 // 3  # the 2 of olfactory : gustatory = 2 : 1
    rows.add(n_olf, "sensory", "sensory_other", _sides(rng, n_olf), cls="olfactory", sub="ORN")
    n_gust = rest - n_photo - n_olf  # the remainder, so the three add up to ``rest``
    rows.add(n_gust, "sensory", "sensory_other", _sides(rng, n_gust), cls="gustatory", sub="GRN")


def _add_central_to_motor(
    rows: _NeuronRows, counts: dict[str, int], rng: np.random.Generator
) -> None:
    """Visual projection, central, centrifugal, ascending, descending, motor and endocrine."""
    for side in ("left", "right"):
        # Half per side; an odd neuron goes left, so the two halves add up to the count.
        k = counts["visual_projection"] // 2 + (counts["visual_projection"] % 2) * (side == "left")
        rows.add(k, "visual_projection", f"vpn_{side}", side)
    three_sides = ("left", "right", "center")
    rows.add(counts["central"], "central", "central", _sides(rng, counts["central"], three_sides))
    for super_class, group in (
        ("visual_centrifugal", "vcn"),
        ("ascending", "ascending"),
        ("descending", "descending"),
        ("motor", "motor"),
    ):
        rows.add(counts[super_class], super_class, group, _sides(rng, counts[super_class]))
    n_endocrine = counts["endocrine"]
    rows.add(n_endocrine, "endocrine", "endocrine", _sides(rng, n_endocrine, three_sides))


def _build_neurons(cfg: SyntheticConfig, rng: np.random.Generator) -> tuple[_Neurons, dict]:
    """The synthetic brain's ``cfg.n_neurons`` labelled neurons and its eye layout.

    Populations come optic first, then sensory, then central to motor; every draw from ``rng``
    happens in that order, so a seed always gives the same brain. Raises ValueError when
    ``n_neurons`` leaves no room for the sensory populations or the requested columns.
    """
    n_neurons = cfg.n_neurons
    counts = _scaled_counts(n_neurons)
    columns, kept_types = _column_layout(n_neurons, counts["optic"] // 2, cfg.eye_columns)
    rows = _NeuronRows()
    _add_optic(rows, counts["optic"], columns, kept_types)
    sensory = _sensory_sizes(n_neurons, counts["sensory"], cfg.jo_neurons, cfg.anterior_bristles)
    _add_head_bristles(rows, sensory["bristle"], rng, cfg.anterior_bristles)
    _add_antennal_and_eye_bristle(rows, sensory, rng)
    _add_other_sensory(rows, sensory["rest"], rng)
    _add_central_to_motor(rows, counts, rng)
    neurons = rows.neurons()
    assert neurons.n == n_neurons, (neurons.n, n_neurons)
    _assign_group_types(neurons, rng)
    layout = {"columns": columns, "column_types": list(kept_types)}
    return neurons, layout


def _layout_metadata(layout: dict) -> dict:
    """The eye layout as ``metadata.json`` records it (one count while the eyes are equal)."""
    left, right = layout["columns"]
    columns = {"n_columns_per_eye": left} if left == right else {"eye_columns": [left, right]}
    return {**columns, "column_types": layout["column_types"]}


_TYPE_PREFIX = {
    "optic": "OL",
    "central": "CB",
    "visual_projection": "LC",
    "visual_centrifugal": "VC",
    "ascending": "AN",
    "descending": "DN",
    "motor": "MN",
    "endocrine": "EN",
    "sensory": "SN",
}


def _assign_group_types(neurons: _Neurons, rng: np.random.Generator) -> None:
    """Give untyped neurons shared types (groups of ~1-30), leaving ~8 % untyped."""
    counter = 0
    for super_class in _TYPE_PREFIX:
        members = np.flatnonzero(
            (neurons.super_class == super_class) & (neurons.primary_type == "")
        )
        if members.size == 0:
            continue
        members = rng.permutation(members)
        # The shuffle makes the ~8 % left untyped a random choice, not the last neurons.
        members = members[: round(members.size * 0.92)]
        position = 0
        while position < members.size:
            # Geometric sizes (mean 8): many small cell types and a few large ones; the cap
            # bounds the rare long draw at 30 neurons.
            size = int(min(rng.geometric(1 / 8), 30))
            chunk = members[position : position + size]
            neurons.primary_type[chunk] = f"{_TYPE_PREFIX[super_class]}{counter:05d}"
            counter += 1
            position += size


# Pathways: (source group, target group, relative out-degree). "col" targets are retinotopic.
_PATHWAYS = [
    ("photo_{s}", "Lcol_{s}", 6.0),
    ("photo_{s}", "optic_{s}", 1.0),
    ("col_{s}", "col_{s}", 10.0),
    ("col_{s}", "optic_{s}", 4.0),
    ("col_{s}", "vpn_{s}", 1.5),
    ("optic_{s}", "optic_{s}", 12.0),
    ("optic_{s}", "col_{s}", 4.0),
    ("optic_{s}", "vpn_{s}", 3.0),
    ("optic_{s}", "optic_{o}", 0.5),
    ("vpn_{s}", "central", 12.0),
    ("vpn_{s}", "optic_{s}", 2.0),
    ("vpn_{s}", "descending", 0.5),
    ("vcn", "optic_left", 5.0),
    ("vcn", "optic_right", 5.0),
    ("vcn", "col_left", 2.0),
    ("vcn", "col_right", 2.0),
    ("central", "central", 16.0),
    ("central", "descending", 2.0),
    ("central", "vcn", 0.6),
    ("central", "vpn_left", 0.5),
    ("central", "vpn_right", 0.5),
    ("central", "ascending", 0.3),
    ("jo", "central", 8.0),
    ("jo", "descending", 2.0),
    ("jo", "jo", 1.0),
    ("bristle_{s}", "central", 8.0),
    ("bristle_{s}", "descending", 2.0),
    ("sensory_other", "central", 10.0),
    ("ascending", "central", 14.0),
    ("ascending", "descending", 2.0),
    ("descending", "motor", 4.0),
    ("descending", "central", 6.0),
    ("descending", "descending", 2.0),
    ("descending", "ascending", 1.0),
    ("motor", "motor", 1.0),
    ("endocrine", "central", 3.0),
    ("endocrine", "endocrine", 1.0),
]


def _expand_pathways() -> list[tuple[str, str, float]]:
    expanded = []
    for source, target, degree in _PATHWAYS:
        if "{s}" in source or "{s}" in target:
            for s, o in (("left", "right"), ("right", "left")):
                expanded.append((source.format(s=s, o=o), target.format(s=s, o=o), degree))
        else:
            expanded.append((source, target, degree))
    return expanded


def _weighted_pick(
    rng: np.random.Generator, pool: np.ndarray, weights: np.ndarray, k: int
) -> np.ndarray:
    # Inverse-CDF sampling: k draws with replacement, each neuron with probability
    # proportional to its weight, from unnormalised weights in one vectorised search. The clip
    # guards a uniform whose product with cdf[-1] rounds up to cdf[-1].
    cdf = np.cumsum(weights[pool])
    return pool[np.searchsorted(cdf, rng.random(k) * cdf[-1], side="right").clip(0, pool.size - 1)]


def _sample_edges(
    neurons: _Neurons, layout: dict, mean_out_degree: float, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """Directed (pre, post) neuron-index pairs, deduplicated, no self-loops."""
    groups = {name: np.flatnonzero(neurons.group == name) for name in np.unique(neurons.group)}
    for side, eye in (("left", 0), ("right", 1)):
        groups[f"Lcol_{side}"] = np.flatnonzero((neurons.eye == eye) & (neurons.column_type < 3))
    pathways = [
        (s, t, d)
        for s, t, d in _expand_pathways()
        if groups.get(s, np.empty(0)).size and groups.get(t, np.empty(0)).size
    ]
    # The pathways' degrees are relative: scale them so that the expected number of drawn
    # edges, sum over pathways of (sources x degree), is the target mean out-degree x N.
    expected = sum(groups[s].size * d for s, _, d in pathways)
    degree_scale = mean_out_degree * neurons.n / expected
    # Heavy-tailed in- and out-degrees: a lognormal "hubness" per neuron.
    out_weight = rng.lognormal(0.0, 0.8, neurons.n)
    in_weight = rng.lognormal(0.0, 0.8, neurons.n)

    n_types = len(layout["column_types"])
    neighbours = {eye: _hex_neighbours(_hex_lattice(layout["columns"][eye])) for eye in (0, 1)}
    members = {}
    for eye in (0, 1):
        table = np.full((layout["columns"][eye], n_types), -1, dtype=np.int64)
        idx = np.flatnonzero(neurons.eye == eye)
        table[neurons.column[idx], neurons.column_type[idx]] = idx
        members[eye] = table

    def draw(fraction: float) -> np.ndarray:
        """Edge keys (pre * n + post) from every pathway, at ``fraction`` of the full rate."""
        keys = []
        for source, target, degree in pathways:
            src = groups[source]
            # Each source's expected out-degree on this pathway, tilted by its hubness; dividing
            # by the group's mean hubness keeps the pathway's total at its scaled degree.
            rate = fraction * degree * degree_scale * out_weight[src] / out_weight[src].mean()
            # A Poisson number of edges per source: independent edges at that rate.
            pre = np.repeat(src, rng.poisson(rate))
            if target.startswith("col_") and source.startswith("col_"):
                eye = 0 if target.endswith("left") else 1
                own = neurons.column[pre]
                # Retinotopy: 60 % of the edges stay in the source's column (slot 0), the
                # rest go to one of its six neighbours (slots 1-6) at random.
                slot = np.where(rng.random(pre.size) < 0.6, 0, rng.integers(1, 7, pre.size))
                column = neighbours[eye][own, slot]
                # A border column lacks some neighbours: such an edge stays in the column.
                column = np.where(column < 0, own, column)
                # Any kept type of the chosen column: every column holds all of them.
                post = members[eye][column, rng.integers(0, n_types, pre.size)]
            else:
                post = _weighted_pick(rng, groups[target], in_weight, pre.size)
            # Self-pairs are dropped, not redrawn: the top-up below replaces the few lost.
            keep = pre != post
            # One int64 key per pair (pre * N + post), so that duplicates sort together and
            # the pairs come out ordered by pre, then post.
            keys.append(pre[keep].astype(np.int64) * neurons.n + post[keep])
        return np.concatenate(keys)

    # Duplicates are merged, so top up until the pair count reaches the target (within 1 %).
    target_pairs = mean_out_degree * neurons.n
    keys = _sorted_unique(draw(1.0))
    for _ in range(4):
        if keys.size >= 0.99 * target_pairs:
            break
        # Draw only the missing share of the full rate: about the shortfall, plus duplicates.
        extra = draw((target_pairs - keys.size) / target_pairs)
        keys = _sorted_unique(np.concatenate([keys, extra]))
    return keys // neurons.n, keys % neurons.n  # the key's two halves: (pre, post)


def _sorted_unique(values: np.ndarray) -> np.ndarray:
    """np.unique for int keys via one sort (numpy 2.4's hash-based unique is ~10x slower here)."""
    values = np.sort(values)
    # In sorted order a value is new where it differs from its predecessor.
    return values[np.concatenate([[True], values[1:] != values[:-1]])] if values.size else values


def _split_over_neuropils(
    totals: np.ndarray, post_region: np.ndarray, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Split each pair's synapse total over 1-3 neuropils: (pair index, neuropil code, count)."""
    n_pairs = totals.size
    # Most pairs in one neuropil, about a quarter in two, a few in three: enough split pairs
    # that a per-row synapse threshold would keep a different set than the per-pair total.
    parts = 1 + (rng.random(n_pairs) < 0.25) + (rng.random(n_pairs) < 0.08)
    pair = np.repeat(np.arange(n_pairs), parts)
    # Cut points in (0, total): sorted uniform cuts per pair; zero-size pieces are dropped.
    # Each piece's number within its pair (0, 1, 2), from where the pair's pieces start.
    first = np.concatenate([[0], np.cumsum(parts)[:-1]])
    part_no = np.arange(pair.size) - first[pair]
    # The first piece starts at 0; the others at a random synapse 1..total-1 (the maximum
    # keeps the draw's range non-empty for a pair of one synapse).
    cut = np.where(part_no == 0, 0, rng.integers(1, np.maximum(totals[pair], 2)))
    order = np.lexsort((cut, pair))
    cut = cut[order]
    # A piece ends where the next piece of its pair starts, the last one at the total, so the
    # pieces of a pair add up to its total exactly.
    nxt = np.append(cut[1:], 0)
    is_last = np.append(pair[1:] != pair[:-1], True)
    end = np.where(is_last, totals[pair], nxt)
    count = end - cut
    region_width = max(len(v) for v in REGION_NEUROPILS.values())
    # Neuropils of the post neuron's region: consecutive from a random start, so the pieces of
    # a pair land in different neuropils; a region's row of the vocabulary is region_width wide.
    base = rng.integers(0, region_width, n_pairs)
    code = post_region[pair] * region_width + (base[pair] + part_no) % region_width
    keep = count > 0  # equal cuts give empty pieces; a Codex row always has synapses
    return pair[keep], code[keep], count[keep]


def _region_codes(neurons: _Neurons) -> tuple[np.ndarray, list[str]]:
    names = list(REGION_NEUROPILS)
    width = max(len(v) for v in REGION_NEUROPILS.values())
    # Every region padded to the widest one's length by repeating its neuropils, so that
    # region * width + slot indexes the vocabulary for any region.
    vocabulary = [
        REGION_NEUROPILS[r][k % len(REGION_NEUROPILS[r])] for r in names for k in range(width)
    ]
    region = np.full(neurons.n, names.index("central"))
    optic = np.isin(neurons.super_class, ["optic", "visual_projection", "visual_centrifugal"])
    region[optic & (neurons.side == "left")] = names.index("optic_left")
    region[optic & (neurons.side != "left")] = names.index("optic_right")
    region[neurons.super_class == "sensory"] = names.index("sensory")
    region[np.isin(neurons.super_class, ["motor", "descending", "ascending"])] = names.index(
        "motor"
    )
    return region, vocabulary


def _root_ids(n: int, rng: np.random.Generator) -> np.ndarray:
    """Unique 18-digit ids like FlyWire's (beyond float64 precision: 2^53 < 7.2e17)."""
    base = np.int64(720_575_940_000_000_000)
    # 10 % spare draws so that the rare repeats removed by np.unique still leave n ids.
    draws = np.unique(rng.integers(0, 1 << 40, size=n + n // 10 + 16, dtype=np.int64))
    while draws.size < n:  # pragma: no cover - collisions are vanishingly rare
        draws = np.unique(np.concatenate([draws, rng.integers(0, 1 << 40, size=n, dtype=np.int64)]))
    # np.unique sorted them: the permutation keeps ids from rising with the neuron index.
    return base + rng.permutation(draws)[:n]


def generate(
    cfg: SyntheticConfig, out_dir: str | Path, log: Callable[[str], None] = LOGGER.info
) -> dict:
    """Write the four Codex-format files and ``metadata.json`` into ``out_dir``.

    Returns the metadata (counts, layout, seed). Deterministic for a given config.
    """
    out_dir = Path(out_dir)
    started = time.monotonic()
    rng = seeding.rng(cfg.seed, "synthetic_connectome")
    neurons, layout = _build_neurons(cfg, rng)
    log(
        f"synthetic: {neurons.n} neurons, {layout['columns']} columns (left, right), "
        f"{len(layout['column_types'])} column types"
    )
    pre, post = _sample_edges(neurons, layout, cfg.mean_out_degree, rng)
    log(f"synthetic: {pre.size} connected pairs ({time.monotonic() - started:.1f} s)")
    # Heavy-tailed synapse counts (Lomax, shape 1.7; x 3 puts the median at min_synapses + 1)
    # from min_synapses up, so every pair survives the per-pair total threshold; the cap
    # bounds the rare extreme draw.
    totals = cfg.min_synapses + np.floor(rng.pareto(1.7, pre.size) * 3).astype(np.int64)
    totals = np.minimum(totals, 2500)
    region, vocabulary = _region_codes(neurons)
    pair, code, count = _split_over_neuropils(totals, region[post], rng)
    root_ids = _root_ids(neurons.n, rng)
    neuron_nt = rng.choice(len(NT_TYPES), size=neurons.n, p=NT_PROBABILITIES)
    row_pre = pre[pair]

    def dictionary(codes: np.ndarray, words) -> pa.Array:
        words = pa.array(list(words), type=pa.string())
        return pa.DictionaryArray.from_arrays(
            pa.array(codes.astype(np.int32)), words
        ).dictionary_decode()

    connections = pa.table(
        {
            "pre_root_id": pa.array(root_ids[row_pre]),
            "post_root_id": pa.array(root_ids[post[pair]]),
            "neuropil": dictionary(code, vocabulary),
            "syn_count": pa.array(count.astype(np.int64)),
            "nt_type": dictionary(neuron_nt[row_pre], NT_TYPES),
        }
    )
    connections = connections.select(CONNECTIONS_HEADER)
    write_csv_gz(out_dir / "connections.csv.gz", connections)
    log(
        f"synthetic: wrote {connections.num_rows} connection rows "
        f"({time.monotonic() - started:.1f} s)"
    )

    order = rng.permutation(neurons.n)  # Codex files are not sorted by root id
    write_csv_gz(out_dir / "classification.csv.gz", _classification_table(neurons, root_ids, order))
    write_csv_gz(
        out_dir / "consolidated_cell_types.csv.gz", _cell_type_table(neurons, root_ids, order, rng)
    )
    write_csv_gz(out_dir / "column_assignment.csv.gz", _column_table(neurons, root_ids, layout))

    metadata = {
        "synthetic": True,
        "note": "Synthetic FAFB-format connectome generated by flynn; NOT biological data.",
        "generator": "flynn.connectome.synthetic",
        "format": "FlyWire Codex v783 static files",
        "seed": cfg.seed,
        "n_neurons": cfg.n_neurons,
        "mean_out_degree_target": cfg.mean_out_degree,
        "min_synapses": cfg.min_synapses,
        "connected_pairs": int(pre.size),
        "connection_rows": int(connections.num_rows),
        "synapses": int(totals.sum()),
        "super_class_counts": {
            k: int(v)
            for k, v in zip(*np.unique(neurons.super_class, return_counts=True), strict=True)
        },
        **_layout_metadata(layout),
        "files": list(FILE_NAMES),
    }
    write_json(out_dir / "metadata.json", metadata)
    log(f"synthetic: done in {time.monotonic() - started:.1f} s")
    return metadata


_FLOW = {
    "sensory": "afferent",
    "ascending": "afferent",
    "descending": "efferent",
    "motor": "efferent",
    "endocrine": "efferent",
}


def _classification_table(neurons: _Neurons, root_ids: np.ndarray, order: np.ndarray) -> pa.Table:
    flow = np.array([_FLOW.get(s, "intrinsic") for s in neurons.super_class])
    nerve = np.where(
        np.isin(neurons.sub_class, ["wind_gravity", "auditory", "head bristle"]), "AN", ""
    )
    nerve = np.where(neurons.sub_class == "eye bristle", "OCN", nerve)
    columns = {
        "root_id": root_ids,
        "flow": flow,
        "super_class": neurons.super_class,
        "class": neurons.cls,
        "sub_class": neurons.sub_class,
        "hemilineage": np.full(neurons.n, ""),
        "side": neurons.side,
        "nerve": nerve,
    }
    return pa.table({name: pa.array(columns[name][order]) for name in CLASSIFICATION_HEADER})


def _cell_type_table(
    neurons: _Neurons, root_ids: np.ndarray, order: np.ndarray, rng: np.random.Generator
) -> pa.Table:
    # Untyped neurons are mostly absent from the file; a few appear with an empty type.
    typed = neurons.primary_type != ""
    listed = typed | (rng.random(neurons.n) < 0.2)  # ~20 % of the untyped are listed, empty
    rows = order[listed[order]]
    # A few non-empty additional types, so readers of that column meet both cases.
    additional = np.where(rng.random(rows.size) < 0.05, "synthetic", "")
    table = pa.table(
        {
            "root_id": pa.array(root_ids[rows]),
            "primary_type": pa.array(neurons.primary_type[rows]),
            "additional_type(s)": pa.array(additional),
        }
    )
    return table.select(CELL_TYPES_HEADER)


def _column_table(neurons: _Neurons, root_ids: np.ndarray, layout: dict) -> pa.Table:
    rows = np.flatnonzero(neurons.eye >= 0)
    column = neurons.column[rows]
    i = np.empty(rows.size, dtype=np.int64)
    j = np.empty(rows.size, dtype=np.int64)
    for eye in (0, 1):
        lattice = _hex_lattice(layout["columns"][eye])
        on_eye = neurons.eye[rows] == eye
        i[on_eye], j[on_eye] = lattice[column[on_eye], 0], lattice[column[on_eye], 1]
    # Axial hex coordinates of the offset lattice (Codex gives columns as p, q): p is the
    # column, q removes the half-row shift that odd-q offset rows accumulate.
    p = i
    q = j - (i - (i & 1)) // 2
    table = pa.table(
        {
            "root_id": pa.array(root_ids[rows]),
            "hemisphere": pa.array(np.where(neurons.eye[rows] == 0, "left", "right")),
            "type": pa.array(neurons.primary_type[rows]),
            # 1-based, and 10,000 apart between the eyes: one id per column over both eyes.
            "column_id": pa.array(column + 1 + neurons.eye[rows] * 10_000),
            # The lattice's positions as in _hex_lattice: neighbours 1 apart.
            "x": pa.array(i * np.sqrt(3) / 2),
            "y": pa.array(j + 0.5 * (i & 1)),
            "p": pa.array(p),
            "q": pa.array(q),
        }
    )
    return table.select(COLUMN_HEADER)
