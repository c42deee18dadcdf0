"""The paper's Table I as data (resources/paper/table1.csv): read with the standard library
alone, so that the Snakefile passes its rows to rule compare_with_paper as params (a change to
the file reruns that job) without loading pandas."""

from __future__ import annotations

import csv
from pathlib import Path

from flynn.errors import FlynnError

PAPER_TABLE_RELATIVE_PATH = Path("resources/paper/table1.csv")
PAPER_MODELS = ("flynn", "efficientnet", "mobilenet", "smallworld")
PAPER_CONDITIONS = ("checker", "realistic", "left_eye", "right_eye", "blind")


PAPER_COLUMNS = (
    "condition",
    "model",
    "success_pct",
    "spl",
    "spl_succ_mean",
    "spl_succ_std",
    "duration_mean",
    "duration_std",
    "collisions_mean",
    "collisions_std",
    "collisions_dagger",
    "collisions_succ_mean",
    "collisions_succ_std",
    "collisions_succ_dagger",
)


def read_paper_table(path: str | Path) -> list[dict[str, str]]:
    """The paper's Table I from ``path`` (a '#' source line, then the columns of
    :data:`PAPER_COLUMNS`), one dict per row; a one-line error naming the file otherwise.
    Values are kept as printed (strings), so that their digits say how the paper rounded.
    Reads with the standard library: the Snakefile passes the rows as the rule's params."""
    path = Path(path)
    lines = path.read_text(encoding="utf-8").splitlines()
    if not lines or not lines[0].startswith("# ") or len(lines[0]) < 20:
        raise FlynnError(f"{path}: expected a '# <source>' first line naming the paper's table")
    reader = csv.DictReader(lines[1:])
    if tuple(reader.fieldnames or ()) != PAPER_COLUMNS:
        raise FlynnError(f"{path}: expected the columns {', '.join(PAPER_COLUMNS)}")
    rows = list(reader)
    cells = {(row["condition"], row["model"]) for row in rows}
    expected = {(c, m) for c in PAPER_CONDITIONS for m in PAPER_MODELS}
    if cells != expected or len(rows) != len(expected):
        raise FlynnError(
            f"{path}: expected one row per condition ({', '.join(PAPER_CONDITIONS)}) and model "
            f"({', '.join(PAPER_MODELS)})"
        )
    for row in rows:
        for column in PAPER_COLUMNS[2:]:
            if row[column] and not _is_number(row[column]):
                raise FlynnError(f"{path}: column {column}: {row[column]!r} is not a number")
    return rows


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True
