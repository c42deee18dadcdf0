"""Package layers point downward: a module under src/flynn imports from its own layer or lower.

Read from the source with ast, not by importing, so that function-level imports (most of the
CLI's) count as much as those at the top of a file.
"""

from __future__ import annotations

import ast
from pathlib import Path

from .conftest import REPO

SRC = REPO / "src"

# Lowest first. A name belongs to the layer of its longest matching prefix ("flynn.env" holds
# flynn.env and everything below it); the bare package "flynn" matches only itself.
LAYERS: tuple[tuple[str, tuple[str, ...]], ...] = (
    (
        "core",
        (
            "flynn",
            "flynn.config",
            "flynn.errors",
            "flynn.numerics",
            "flynn.io",
            "flynn.seeding",
            "flynn.devices",
            "flynn.jobs",
            "flynn.layout",
            "flynn.roster",
            "flynn.download",
        ),
    ),
    # Sidecars, the manifest, the audit, compare and the RO-Crate: read the files a run wrote.
    ("provenance", ("flynn.provenance", "flynn.variants")),
    # The job runner writes sidecars (provenance) and MLflow runs (tracking, which also logs
    # finished jobs from their sidecars).
    ("jobrun", ("flynn.jobrun", "flynn.tracking")),
    ("connectome", ("flynn.connectome",)),
    ("env", ("flynn.env",)),
    ("expert", ("flynn.expert",)),
    ("models", ("flynn.models",)),
    ("lockstep", ("flynn.lockstep",)),
    ("dagger", ("flynn.dagger",)),
    ("evaluate", ("flynn.evaluate",)),
    ("analysis", ("flynn.analysis",)),
    # flynn.protocol compares the resolved config with the paper's values per model and per
    # DAgger family (models.registry, dagger.settings), and only the CLI uses it: so it sits
    # up here, not among the core utilities.
    # flynn.runplan is the workflow's view of a whole run (targets, reuse, the protocol's
    # deviations for Table 1's caption), beside the CLI.
    # flynn.overlays checks a Snakemake command line's overlays before Snakemake starts.
    ("cli", ("flynn.cli", "flynn.rerun", "flynn.protocol", "flynn.runplan", "flynn.overlays")),
)
RANK = {name: rank for rank, (_, names) in enumerate(LAYERS) for name in names}


def module_name(path: Path) -> str:
    """Dotted name of a source file under ``SRC`` (a package's __init__ names the package)."""
    parts = list(path.relative_to(SRC).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def source_modules() -> dict[str, Path]:
    """Every module of the flynn package by dotted name."""
    return {module_name(path): path for path in sorted((SRC / "flynn").rglob("*.py"))}


def layer(name: str) -> int | None:
    """Rank of the layer holding module ``name`` (None: in no layer)."""
    parts = name.split(".")
    for end in range(len(parts), 0, -1):
        rank = RANK.get(".".join(parts[:end]))
        if rank is not None and (end > 1 or len(parts) == 1):
            return rank
    return None


def flynn_imports(name: str, path: Path, modules: dict[str, Path]) -> set[str]:
    """The flynn modules ``name`` imports anywhere in its file. ``from flynn.env import arena``
    names the module flynn.env.arena; ``from flynn import __version__`` names flynn."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:  # relative: counted from this module's package
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*anchor, base] if base else anchor)
            for alias in node.names:
                found.add(f"{base}.{alias.name}" if f"{base}.{alias.name}" in modules else base)
    return {target for target in found if target == "flynn" or target.startswith("flynn.")}


def upward_imports() -> tuple[list[tuple[str, str]], list[str]]:
    """(importer, imported) pairs going to a higher layer, and modules that are in no layer."""
    modules = source_modules()
    unplaced = sorted(name for name in modules if layer(name) is None)
    upward = []
    for name, path in modules.items():
        own = layer(name)
        for target in sorted(flynn_imports(name, path, modules)):
            rank = layer(target)
            if rank is None:
                unplaced.append(f"{target} (imported by {name})")
            elif own is not None and rank > own:
                upward.append((name, target))
    return upward, unplaced


def _describe(pairs: list[tuple[str, str]]) -> str:
    names = [layer_name for layer_name, _ in LAYERS]
    return "\n".join(
        f"  {importer} ({names[layer(importer)]}) imports {target} ({names[layer(target)]})"
        for importer, target in pairs
    )


def test_every_module_is_in_a_layer():
    _, unplaced = upward_imports()
    assert not unplaced, "modules in no layer (add them to LAYERS):\n  " + "\n  ".join(unplaced)


def test_imports_point_only_downward():
    upward, _ = upward_imports()
    assert not upward, f"{len(upward)} upward import(s):\n{_describe(upward)}"


def test_imports_are_found_in_every_form(tmp_path, monkeypatch):
    # A top-level import, a function-level one, `from flynn import x` and a relative import.
    package = tmp_path / "flynn" / "pkg"
    package.mkdir(parents=True)
    for name in ("__init__.py", "io.py", "pkg/__init__.py", "pkg/sibling.py"):
        (tmp_path / "flynn" / name).touch()
    module = package / "mod.py"
    module.write_text(
        "import flynn.io\n"
        "from flynn import __version__, io\n"
        "def f():\n"
        "    from flynn.pkg import sibling\n"
        "    from . import sibling as again\n"
        "    from .. import io as same\n"
    )
    monkeypatch.setattr(f"{__name__}.SRC", tmp_path)
    modules = source_modules()
    assert flynn_imports("flynn.pkg.mod", module, modules) == {
        "flynn",
        "flynn.io",
        "flynn.pkg.sibling",
    }


def test_an_upward_import_is_found(tmp_path, monkeypatch):
    # The core's flynn.io importing the CLI (the top layer), inside a function.
    root = tmp_path / "flynn"
    root.mkdir()
    for name in ("__init__.py", "cli.py"):
        (root / name).touch()
    (root / "io.py").write_text("def f():\n    from flynn import cli\n")
    monkeypatch.setattr(f"{__name__}.SRC", tmp_path)
    upward, unplaced = upward_imports()
    assert upward == [("flynn.io", "flynn.cli")] and unplaced == []
    assert "flynn.io (core) imports flynn.cli (cli)" in _describe(upward)


# Functions that are one data template (an MJCF document spelled out), exempt from the limit.
DATA_TEMPLATES = {"flynn.env.arena.build_mjcf"}
MAX_FUNCTION_LINES = 80


def test_no_function_is_longer_than_a_screen_unless_it_is_a_data_template():
    long = {}
    for path in sorted((SRC / "flynn").rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                lines = node.end_lineno - node.lineno + 1
                name = f"{module_name(path)}.{node.name}"
                if lines > MAX_FUNCTION_LINES and name not in DATA_TEMPLATES:
                    long[name] = lines
    assert long == {}
