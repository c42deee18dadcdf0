"""The models this study compares, one row each: what the code, the workflow and the analysis
need to know about a model by its name.

Adding a model is one row of :data:`ROSTER`, at the end, plus its builder: for a connectome
model the rule that writes its wiring folder (workflow/rules/connectome.smk), for a CNN its
backbone (flynn.models.vision_gru.BACKBONES); :func:`flynn.models.registry.build_policy` builds
either by the row's family. Everything else reads this table: the registry, the
configuration's families, the CLI's choices, Table 1's labels and row order, the figures'
colours, the caption's notes, the workflow's wildcards, wiring inputs and job priorities, and
the training jobs' memory requests. The schema's model lists and the protocol's per-model keys
are YAML and cannot import it: tests/test_roster.py fails until the schema's lists name the
new model, and when a protocol key names a model the roster lacks.

A model's position in :data:`ROSTER` seeds its initial weights, so rows are never reordered.
The module is plain data, importing nothing heavier than flynn.errors, so that the Snakefile
and the CLI read it without loading torch.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, replace

from flynn.errors import FlynnError

FAMILY_WIRED = "wired"
FAMILY_VISION = "vision"


class UnknownModelError(FlynnError, ValueError):
    """A model name that is not in the roster."""


@dataclass(frozen=True)
class Costs:
    """What a model's jobs cost, measured on the default preset with two cores (docs/performance.md,
    "The default DAG"). They order jobs and size memory requests; no result
    depends on them."""

    seconds_per_iteration: int  # job-seconds of one DAgger iteration (collection + training)
    seconds_of_evaluation: int  # job-seconds of its evaluations, with the PCA
    train_base_mb: int  # MB of a training process before its first step (flynn.dagger.memory)
    # MB per chunk-step of one micro-batch; None: the wired family's cost per neuron.
    train_mb_per_chunk_step: float | None


@dataclass(frozen=True)
class Model:
    """One model of the comparison."""

    name: str  # as the configuration, the CLI and the result folders spell it
    family: str  # "wired" (an RNN on a wiring) or "vision" (a CNN and a GRU)
    wiring: str | None  # folder of results/connectome/ it is built on (wired family only)
    label: str  # as Table 1 and the figures print it
    table_rank: int  # its row within a condition of Table 1 (the paper's order first)
    colour: str  # matplotlib colour of its curves and bars over training runs
    macro: str  # its part of the PCA summary's LaTeX macros (letters only)
    paper_parameters: str  # the paper's parameter count, beside ours (flynn models summary)
    costs: Costs
    caption_note: str = ""  # what Table 1's caption says of a model beyond the paper's
    # A variant of another model: trained exactly as that one (its initial weights, layouts
    # and training draws) but for ``dagger_overrides``, its family section's values it
    # replaces (flynn.dagger.settings.dagger_settings applies them, the protocol checks them).
    variant_of: str | None = None
    dagger_overrides: tuple[tuple[str, object], ...] = ()

    @property
    def is_wired(self) -> bool:
        """Whether the model is built on a wiring."""
        return self.family == FAMILY_WIRED

    @property
    def in_paper(self) -> bool:
        """One of the paper's four models (a control beyond it says so in its caption note);
        Table 1 marks the best among these, and the controls get a table of their own."""
        return not self.caption_note


# SmallWorldNet and the rewired wiring have FLYNN's size and sparsity: FLYNN's costs.
_CONNECTOME_COSTS = Costs(160, 330, 1_315, None)

ROSTER: tuple[Model, ...] = (
    Model(
        name="flynn",
        family=FAMILY_WIRED,
        wiring="fly",
        label="FLYNN",
        table_rank=0,
        colour="tab:green",
        macro="FLYNN",
        paper_parameters="~5 M (paper); ~5.7 M in the authors' code",
        costs=_CONNECTOME_COSTS,
    ),
    Model(
        name="smallworld",
        family=FAMILY_WIRED,
        wiring="smallworld",
        label="SmallWorldNet",
        table_rank=3,
        colour="tab:purple",
        macro="SmallWorldNet",
        paper_parameters="~5 M (paper)",
        costs=_CONNECTOME_COSTS,
    ),
    Model(
        name="efficientnet",
        family=FAMILY_VISION,
        wiring=None,
        label="EfficientNet",
        table_rank=1,
        colour="tab:blue",
        macro="efficientnet",
        paper_parameters="~5 M (paper); 5.22 M in the authors' code",
        costs=Costs(330, 375, 1_925, 4.26),
    ),
    Model(
        name="mobilenet",
        family=FAMILY_VISION,
        wiring=None,
        label="MobileNet",
        table_rank=2,
        colour="tab:orange",
        macro="mobilenet",
        paper_parameters="~5 M (paper); 3.94 M in the authors' code",
        costs=Costs(215, 320, 1_610, 2.37),
    ),
    Model(
        name="rewired",
        family=FAMILY_WIRED,
        wiring="rewired",
        label="Rewired fly",
        table_rank=4,
        colour="tab:brown",
        macro="RewiredFly",
        paper_parameters=(
            "as FLYNN (a control beyond the paper: the fly wiring, degree-preserving swaps)"
        ),
        costs=_CONNECTOME_COSTS,
        caption_note=(
            "a control beyond the paper, the fly wiring with its connections re-paired by "
            "degree-preserving swaps (every neuron keeps its in- and out-degree and its role), "
            "trained as FLYNN."
        ),
    ),
)


def _without_dropout(base: Model, table_rank: int, colour: str) -> Model:
    """``base`` (a CNN) trained exactly as it is but without camera dropout: the paper's
    statement that such a CNN fails with one eye or none (it gives no table). Its costs are
    its base's."""
    return replace(
        base,
        name=f"{base.name}-nodrop",
        label=f"{base.label}, no dropout",
        table_rank=table_rank,
        colour=colour,
        macro=f"{base.macro}NoDrop",
        paper_parameters=f"as {base.label}",
        caption_note=(
            f"{base.label} trained exactly as above but without camera dropout (the paper's "
            "statement that it then fails with one eye or none)."
        ),
        variant_of=base.name,
        dagger_overrides=(("camera_dropout", (0.0, 0.0, 0.0)),),
    )


_BASES = {model.name: model for model in ROSTER}
ROSTER += (
    _without_dropout(_BASES["efficientnet"], table_rank=5, colour="tab:cyan"),
    _without_dropout(_BASES["mobilenet"], table_rank=6, colour="tab:olive"),
)
_BY_NAME = {model.name: model for model in ROSTER}

# Null wirings (connectome.nulls): families of control wirings drawn several times. Each draw
# is a model of its own, "<family>-draw<k>", built on results/connectome/<family>/draw<k>/ and
# trained exactly as FLYNN: FLYNN's row with another wiring, FLYNN's initial-weight stream and
# FLYNN's collection layouts, so that a draw differs from FLYNN in its wiring alone. The draws
# are not rows of ROSTER: they are not in Table 1, and their number is the configuration's.
NULL_FAMILIES = ("rewired", "weight_shuffle", "smallworld")
NULL_BASE_MODEL = "flynn"
NULL_FAMILY_LABELS = {
    "rewired": "Rewired fly",
    "weight_shuffle": "Shuffled weights",
    "smallworld": "SmallWorldNet",
}
_NULL_DRAW = re.compile(rf"^({'|'.join(NULL_FAMILIES)})-draw([1-9][0-9]*)$")


def null_draw_name(null_family: str, draw: int) -> str:
    """The model name of draw ``draw`` (1, 2, ...) of the null family ``null_family``."""
    if null_family not in NULL_FAMILIES or draw < 1:
        raise UnknownModelError(
            f"no null draw {draw} of {null_family!r} (expected a family of "
            f"{', '.join(NULL_FAMILIES)} and a draw from 1)"
        )
    return f"{null_family}-draw{draw}"


def parse_null_draw(name: str) -> tuple[str, int] | None:
    """(family, draw) of a null draw's model name; None for any other name."""
    match = _NULL_DRAW.match(name)
    return (match.group(1), int(match.group(2))) if match else None


def _null_draw_model(name: str) -> Model | None:
    parsed = parse_null_draw(name)
    if parsed is None:
        return None
    null_family, draw = parsed
    return replace(
        _BY_NAME[NULL_BASE_MODEL],
        name=name,
        wiring=f"{null_family}/draw{draw}",
        label=f"{NULL_FAMILY_LABELS[null_family]} draw {draw}",
        table_rank=len(ROSTER),
        colour="tab:gray",
        macro="",
        caption_note="",
    )


def names() -> tuple[str, ...]:
    """Every model's name, in roster order (the order that seeds their weights)."""
    return tuple(model.name for model in ROSTER)


def by_name(name: str) -> Model:
    """The roster row of ``name`` (a null draw's is FLYNN's on the draw's wiring); a one-line
    error naming the known models otherwise."""
    model = _BY_NAME.get(name) or _null_draw_model(name)
    if model is None:
        raise UnknownModelError(
            f"unknown model {name!r} (expected one of {', '.join(names())}, "
            f"or a null draw such as {null_draw_name(NULL_FAMILIES[0], 1)})"
        )
    return model


def index(name: str) -> int:
    """``name``'s position in the roster (part of the seed of its initial weights); a null
    draw has FLYNN's, so it starts from FLYNN's initial weights wherever the shapes allow, and
    a variant its base model's."""
    if parse_null_draw(name) is not None:
        return ROSTER.index(_BY_NAME[NULL_BASE_MODEL])
    return ROSTER.index(by_name(base_name(name)))


def base_name(name: str) -> str:
    """The model ``name`` is built and trained as: its base model for a variant (the same
    backbone, initial weights and training draws, so that it differs in its overrides alone),
    else itself."""
    model = by_name(name)
    return model.variant_of or model.name


def variants() -> tuple[str, ...]:
    """The models that are variants of another, in roster order."""
    return tuple(model.name for model in ROSTER if model.variant_of)


def family(name: str) -> str:
    """The family of ``name``: 'wired' or 'vision' (its config sections' suffix)."""
    return by_name(name).family


def families() -> tuple[str, ...]:
    """The families, in the order their first models appear."""
    return tuple(dict.fromkeys(model.family for model in ROSTER))


def wired_models() -> tuple[str, ...]:
    """The models built on a wiring, in roster order."""
    return tuple(model.name for model in ROSTER if model.is_wired)


def vision_models() -> tuple[str, ...]:
    """The CNN models, in roster order."""
    return tuple(model.name for model in ROSTER if not model.is_wired)


def by_family() -> tuple[str, ...]:
    """The models family by family (the connectome models first), as the schema and the CLI
    list them."""
    return tuple(name for group in families() for name in names() if family(name) == group)


def wirings() -> tuple[str, ...]:
    """The wiring folders the connectome models are built on, each once, in roster order."""
    return tuple(dict.fromkeys(model.wiring for model in ROSTER if model.wiring is not None))


def table_order() -> tuple[str, ...]:
    """The models in Table 1's order."""
    return tuple(model.name for model in sorted(ROSTER, key=lambda model: model.table_rank))
