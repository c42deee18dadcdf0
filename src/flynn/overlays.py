"""Check the ``--configfile`` overlays of a Snakemake command line before Snakemake reads them.

Snakemake loads overlays before the workflow's code runs, so a missing, non-UTF-8 or broken
overlay ends there in a traceback. ``scripts/bootstrap.sh pipeline`` runs this first:

    python -m flynn.overlays [snakemake arguments]

It resolves ``config.yaml`` with the overlays as the workflow will, and exits 2 with one line
(``flynn: error: FILE: ...``) where an overlay is missing, unreadable, not UTF-8, not YAML or
has a bad key; it prints nothing and exits 0 otherwise.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

CONFIGFILE_OPTIONS = ("--configfile", "--configfiles")


def overlay_paths(argv: Sequence[str]) -> list[str]:
    """The files given to ``--configfile`` (``--configfile A B``, ``--configfile=A``, several
    times) in a Snakemake command line."""
    paths: list[str] = []
    taking = False
    for arg in argv:
        name, equals, value = arg.partition("=")
        if name in CONFIGFILE_OPTIONS:
            taking = not equals
            if equals:
                paths.append(value)
            continue
        if arg.startswith("-"):
            taking = False
        elif taking:
            paths.append(arg)
    return paths


def main(argv: Sequence[str] | None = None) -> int:
    """Resolve ``config.yaml`` plus the overlays of ``argv``; 2 and one line on a bad one."""
    from flynn import config
    from flynn.errors import FlynnError

    overlays = overlay_paths(sys.argv[1:] if argv is None else argv)
    if not overlays:
        return 0
    try:
        config.load(config.find_repo_root() / "config.yaml", *overlays)
    except (FlynnError, ValueError) as error:
        print(f"flynn: error: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
