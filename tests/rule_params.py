"""The configuration each rule passes its jobs, read from the rule files as a maintainer writes it.

A rule names the keys its jobs read in its own ``params:`` block,
``config=job_config("seed", "connectome.synthetic", *flynn.jobs.EVALUATION_PROTOCOL)``, or a
builder of the jobs that read by their wildcards (``config=training_job_config``). The tests
compute every job's configuration from these declarations, so what they hold the run to is
what the rules say, without starting Snakemake.
"""

from __future__ import annotations

import ast
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from flynn import jobs

RULES = Path(__file__).resolve().parents[1] / "workflow" / "rules"
# The builders a rule may name (common.smk), by the flynn.jobs function each calls.
BUILDERS = {
    "training_job_config": lambda config, w: jobs.training_job_config(
        config, str(w["model"]), int(w["training_seed"])
    ),
    "evaluation_job_config": lambda config, w: jobs.evaluation_job_config(
        config, str(w["model"]), int(w["training_seed"])
    ),
    "null_wiring_job_config": lambda config, w: jobs.null_wiring_job_config(
        config, str(w["null_family"]), int(w["draw"])
    ),
}


def _rule_blocks() -> dict[str, str]:
    text = "".join(path.read_text() for path in sorted(RULES.glob("*.smk")))
    names = re.findall(r"^rule (\w+):", text, flags=re.MULTILINE)
    blocks = re.split(r"^rule \w+:", text, flags=re.MULTILINE)[1:]
    return dict(zip(names, blocks, strict=True))


def _config_expression(rule: str, block: str) -> str:
    """The text after ``config=`` in the rule's params, to its closing bracket."""
    start = block.find("config=")
    if start < 0:
        raise ValueError(f"rule {rule}: no params entry 'config'")
    text = block[start + len("config=") :]
    depth = 0
    for end, char in enumerate(text):
        depth += char in "([{"
        depth -= char in ")]}"
        if depth == 0 and char in ",\n":
            return text[:end]
    raise ValueError(f"rule {rule}: its params entry 'config' does not end")


def _keys(rule: str, call: ast.Call) -> tuple[str, ...]:
    keys: list[str] = []
    for arg in call.args:
        if isinstance(arg, ast.Constant) and isinstance(arg.value, str):
            keys.append(arg.value)
        elif (
            isinstance(arg, ast.Starred)
            and isinstance(arg.value, ast.Attribute)
            and ast.unparse(arg.value.value) == "flynn.jobs"
        ):
            keys.extend(getattr(jobs, arg.value.attr))
        else:
            raise ValueError(f"rule {rule}: job_config takes strings or *flynn.jobs.<NAME>")
    return tuple(keys)


def declarations() -> dict[str, tuple[str, ...] | str]:
    """Rule name -> the dotted keys it names, or the name of the builder it names (rule all,
    which runs nothing, left out)."""
    result: dict[str, tuple[str, ...] | str] = {}
    for rule, block in _rule_blocks().items():
        if rule == "all":
            continue
        node = ast.parse(_config_expression(rule, block).strip(), mode="eval").body
        if isinstance(node, ast.Name) and node.id in BUILDERS:
            result[rule] = node.id
        elif isinstance(node, ast.Call) and ast.unparse(node.func) == "job_config":
            result[rule] = _keys(rule, node)
        else:
            raise ValueError(f"rule {rule}: config= is neither job_config(...) nor a builder")
    return result


DECLARATIONS = declarations()


def job_config(
    config: Mapping[str, Any], rule: str, wildcards: Mapping[str, Any] | None = None
) -> dict[str, Any]:
    """What a job of ``rule`` with ``wildcards`` is passed under ``config``, as its rule says."""
    declared = DECLARATIONS[rule]
    if isinstance(declared, str):
        return BUILDERS[declared](config, wildcards or {})
    return jobs.rule_job_config(config, declared)


def rules_of_wildcards() -> set[str]:
    """The rules whose jobs' configurations depend on their wildcards."""
    return {rule for rule, declared in DECLARATIONS.items() if isinstance(declared, str)}
