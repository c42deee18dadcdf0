"""docs/faults.md lists the faults the tests try: every test it names exists, and each of
its rows names at least one."""

import ast
import re

from .conftest import REPO

PAGE = REPO / "docs/faults.md"
CITED = re.compile(r"`(tests/[\w/]+\.py)::(test_\w+)`")


def _tests_of(path) -> set[str]:
    tree = ast.parse((REPO / path).read_text())
    return {node.name for node in ast.walk(tree) if isinstance(node, ast.FunctionDef)}


def test_every_test_the_page_names_exists():
    cited = CITED.findall(PAGE.read_text())
    assert len(cited) >= 40
    missing = [
        f"{path}::{name}"
        for path, name in cited
        if not (REPO / path).is_file() or name not in _tests_of(path)
    ]
    assert missing == []


def test_every_row_names_a_test():
    rows = [
        line
        for line in PAGE.read_text().splitlines()
        if line.startswith("| ") and not line.startswith("| fault or bad input")
    ]
    assert len(rows) >= 25
    assert [row for row in rows if not CITED.search(row.rsplit("|", 2)[-2])] == []
