"""The configuration each workflow job reads: its params, and nothing else.

Snakemake reruns a job when its params change. A script that read the whole config could
depend on keys its params leave out and go stale silently (``prepare_connectome`` once read
``connectome.graph_metrics`` that way). So every rule passes one params entry, ``config``:
the subset of the resolved configuration that job reads, with the same nesting. A rule names
its keys itself (``params: config=job_config("seed", "connectome.synthetic")`` in the
workflow, built by :func:`rule_job_config`); the rules whose jobs read by their wildcards name
one of the builders below (:func:`training_job_config`, :func:`evaluation_job_config`,
:func:`null_wiring_job_config`). Its adapter builds typed settings from that subset alone
(``rulekit.Job.config`` is the subset; the full config is not handed to scripts). What
triggers a rerun is what the job reads, by construction, and a key the subset lacks is a
KeyError in the job, not a stale file.

Every subset carries ``preset`` (provenance records it) and ``reproducibility`` (which CPU
kernels the job may use changes its numbers, so switching the mode reruns every job). Model
jobs get only their family's sections (``dagger.wired`` or ``dagger.vision``,
``models.wired`` or ``models.vision``) and not the run's model list, so editing one family
or adding a model does not rerun the others. Likewise they get their own ``training_seed`` (the
wildcard) and not the list ``dagger.training_seeds``: adding a training run reruns no existing
one.
"""

from __future__ import annotations

import copy
import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from flynn.config import FAMILIES, model_family

# The evaluation protocol as the table and figures read it (evaluation.connectome_gpus, a
# resource, is not part of it): what a rule names with ``*EVALUATION_PROTOCOL``.
EVALUATION_PROTOCOL = tuple(
    f"evaluation.{key}"
    for key in (
        "episodes",
        "shards",
        "conditions",
        "max_steps",
        "collision_merge_steps",
        "bootstrap_samples",
        "confidence",
        "significance",
        "dagger_near_zero_success",
        "no_vision_use_below",
        "state_stride",
        "state_conditions",
    )
)
# What each family trains on per DAgger iteration (train_steps x batch_chunks, with the shared
# defaults): what Table 1's caption names.
TRAINING_BUDGET = (
    *(f"dagger.{key}" for key in ("train_steps", "batch_chunks")),
    *(f"dagger.{family}.{key}" for family in FAMILIES for key in ("train_steps", "batch_chunks")),
)
# DAgger keys a model job does not read: the other family's sections, the run's model list and
# its lists of training runs.
_DAGGER_NOT_READ = ("wired", "vision", "models", "training_seeds", "model_training_seeds")
# Evaluation keys one evaluation job reads; the rule passes its condition's state stride
# derived (EvaluationSettings.state_stride_for).
_EVALUATE_KEYS = ("episodes", "shards", "max_steps", "collision_merge_steps")


def subset(config: Mapping[str, Any], keys: Iterable[str]) -> dict[str, Any]:
    """The entries of ``config`` named by dotted ``keys``, nested as in ``config`` (copies).

    Raises KeyError naming the dotted key when one is not in ``config``.
    """
    result: dict[str, Any] = {}
    for key in keys:
        parts = key.split(".")
        value: Any = config
        for depth, part in enumerate(parts):
            if not isinstance(value, Mapping) or part not in value:
                raise KeyError(f"config key {'.'.join(parts[: depth + 1])!r} is not set")
            value = value[part]
        target = result
        for part in parts[:-1]:
            target = target.setdefault(part, {})
        target[parts[-1]] = copy.deepcopy(value)
    return result


def training_job_config(
    config: Mapping[str, Any], model: str, training_seed: int
) -> dict[str, Any]:
    """What a collection or training job of ``model``'s training run ``training_seed`` reads."""
    own = model_family(model)
    dagger = config["dagger"]
    return labelled(
        config,
        {
            "preset": config["preset"],
            "reproducibility": config["reproducibility"],
            "seed": config["seed"],
            "training_seed": training_seed,
            "device": config["device"],
            "dagger": {
                **{k: copy.deepcopy(v) for k, v in dagger.items() if k not in _DAGGER_NOT_READ},
                own: copy.deepcopy(dagger[own]),
            },
            "models": {own: copy.deepcopy(config["models"][own])},
        },
    )


def evaluation_job_config(
    config: Mapping[str, Any], model: str, training_seed: int
) -> dict[str, Any]:
    """What an evaluation job of ``model``'s training run ``training_seed`` reads (its
    condition's stride comes separately). The episodes are the same for every run."""
    evaluation = (f"evaluation.{key}" for key in _EVALUATE_KEYS)
    keys = (
        "preset",
        "reproducibility",
        "seed",
        "device",
        *evaluation,
        f"models.{model_family(model)}",
    )
    return labelled(config, {**subset(config, keys), "training_seed": training_seed})


def null_wiring_job_config(
    config: Mapping[str, Any], null_family: str, draw: int
) -> dict[str, Any]:
    """What the job building draw ``draw`` of ``null_family`` reads: the family's own section
    (none for weight_shuffle), the shared scaling and graph-figure sampling, and the draw with
    its family's seed, but not the number of draws, so that adding one reruns no other."""
    entries = [e for e in config["connectome"]["nulls"] if e["family"] == null_family]
    if not entries or not 1 <= draw <= entries[0]["draws"]:
        raise KeyError(f"connectome.nulls has no draw {draw} of {null_family!r}")
    own = (f"connectome.{null_family}",) if null_family != "weight_shuffle" else ()
    keys = (
        "preset",
        "reproducibility",
        "connectome.spectral_radius",
        "connectome.graph_metrics",
        *own,
    )
    return labelled(
        config,
        {
            **subset(config, keys),
            "null_draw": {"family": null_family, "draw": draw, "seed": entries[0]["seed"]},
        },
    )


def rule_job_config(config: Mapping[str, Any], keys: Iterable[str]) -> dict[str, Any]:
    """The configuration of a job that reads the dotted ``keys`` whatever its wildcards: those
    entries, with ``preset`` and ``reproducibility`` (and a named run's ``run``)."""
    return labelled(config, subset(config, ("preset", "reproducibility", *keys)))


def labelled(config: Mapping[str, Any], own: dict[str, Any]) -> dict[str, Any]:
    """``own`` (a job's configuration) with a named run's ``run``: its tables and figures say
    which run made them. The default run's jobs carry none, so naming runs changed none of its
    jobs."""
    if config.get("run"):
        own["run"] = config["run"]
    return own


def machine_memory_mb() -> int:
    """MB this machine (or its cgroup, when that is smaller) lets a local run use: 90 % of it,
    leaving room for Snakemake itself and the page cache."""
    total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    try:
        limit = Path("/sys/fs/cgroup/memory.max").read_text().strip()
    except OSError:
        limit = "max"
    if limit.isdigit():
        total = min(total, int(limit))
    return int(0.9 * total / 1e6)


# Set to a folder, every job notes there which keys of its configuration its adapter read
# (rulekit.run_rule): what tests/test_tiny_run.py holds the params of each rule to.
RECORD_READS_VARIABLE = "FLYNN_RECORD_CONFIG_READS"


class RecordingConfig(dict):
    """A job's configuration that notes the dotted key of every value read from it.

    A value counts as read when code takes it by key, ``get``, ``items`` or ``values``, or by
    unpacking or converting its section (``{**section}``, ``dict(section)``); a section is
    handed out as another RecordingConfig noting into the same set, so only the leaves that
    code looks at are noted. It is a dict, so that what checks ``isinstance(x, dict)`` or
    serialises the configuration works as with the plain one.
    """

    def __init__(self, data: Mapping[str, Any], reads: set[str] | None = None, prefix: str = ""):
        super().__init__(data)
        self.reads: set[str] = set() if reads is None else reads
        self._prefix = prefix
        self._source = data

    def __getitem__(self, key: str) -> Any:
        value = super().__getitem__(key)
        path = f"{self._prefix}{key}"
        if isinstance(value, dict):
            return RecordingConfig(value, self.reads, f"{path}.")
        self.reads.add(path)
        return value

    def get(self, key: str, default: Any = None) -> Any:
        try:
            return self[key]
        except KeyError:
            return default

    # Overriding iteration also turns off CPython's fast path for {**x} and dict(x), which
    # would copy the values without asking __getitem__.
    def __iter__(self):
        return iter(list(dict.keys(self)))

    def items(self):  # type: ignore[override]
        return [(key, self[key]) for key in dict.keys(self)]

    def values(self):  # type: ignore[override]
        return [self[key] for key in dict.keys(self)]


def plain(section: Mapping[str, Any]) -> Mapping[str, Any]:
    """``section`` as the job's own configuration holds it, for code that stores it whole (a
    checkpoint records its model section): a section of a RecordingConfig counts as read
    entirely and gives back the very mapping it wraps, so that what is written is byte for
    byte what an unrecorded job writes; anything else comes back as it is."""
    if isinstance(section, RecordingConfig):
        section.reads.update(leaf_keys(section._source, section._prefix))
        return section._source
    return section


def leaf_keys(config: Mapping[str, Any], prefix: str = "") -> set[str]:
    """Dotted keys of every non-mapping value in ``config``."""
    keys: set[str] = set()
    for key, value in config.items():
        if isinstance(value, Mapping):
            keys |= leaf_keys(value, f"{prefix}{key}.")
        else:
            keys.add(f"{prefix}{key}")
    return keys
