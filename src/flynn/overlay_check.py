"""A broken ``--configfile`` overlay named by file and line before Snakemake reads it.

Snakemake parses ``--configfile`` files in its command-line layer, before any code of the
workflow runs, and reports a YAML mistake as "Config file is not valid JSON or YAML" without
the file or the line. ``scripts/bootstrap.sh install`` therefore puts a one-line ``.pth`` file
(:data:`PTH_LINE`) into the environment's site-packages, which every Python process of the
environment runs as it starts. Unless the command line names Snakemake, the line only tests a
string and imports nothing (``python -c pass``: 30 ms with it, 33 ms without, 85 ms when it
imported this module every time; 20 starts each, 2-core AMD EPYC). Otherwise it calls
:func:`at_startup`, which returns unless the process is ``snakemake`` (or
``python -m snakemake``) with a ``--configfile`` option. Then it parses each named file as
``flynn config`` does and, on a mistake, prints one ``flynn error:`` line and ends the process
with status 1 before Snakemake starts.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence
from pathlib import Path

PTH_NAME = "flynn-overlay-check.pth"
# Every Python of the environment runs this line as it starts: it imports nothing (importing
# this module costs some 50 ms a process) unless the command line names Snakemake.
PTH_LINE = (
    "import sys; 'snakemake' in ' '.join(getattr(sys, 'orig_argv', sys.argv)) and "
    "__import__('flynn.overlay_check').overlay_check.at_startup()\n"
)
_OPTIONS = ("--configfile", "--configfiles")
_done = False  # site.py may read the .pth twice (lib and its lib64 link)


def snakemake_arguments(argv: Sequence[str]) -> list[str] | None:
    """The arguments after Snakemake's program in ``argv`` (``sys.orig_argv``: the
    interpreter's own command line), or None when the process is not Snakemake's command
    line."""
    if len(argv) >= 1 and Path(argv[0]).name == "snakemake":
        return list(argv[1:])
    if len(argv) >= 2 and Path(argv[1]).name == "snakemake":  # python .venv/bin/snakemake
        return list(argv[2:])
    for k, arg in enumerate(argv[:-1]):
        if arg == "-m" and argv[k + 1] == "snakemake":
            return list(argv[k + 2 :])
    return None


def overlay_files(arguments: Sequence[str]) -> list[str]:
    """The files given to ``--configfile``/``--configfiles`` (each takes one or more values,
    up to the next option, as Snakemake's parser reads them)."""
    files: list[str] = []
    taking = False
    for arg in arguments:
        name, equals, value = arg.partition("=")
        if name in _OPTIONS:
            taking = not equals
            if equals:
                files.append(value)
        elif arg.startswith("-"):
            taking = False
        elif taking:
            files.append(arg)
    return files


def overlay_problem(path: str | Path) -> str | None:
    """One line on what is wrong with the overlay ``path`` (a YAML mistake with its line, a
    top level that is no mapping of keys), or None. A missing file is Snakemake's to report
    (it names the file)."""
    from flynn.config import load_yaml
    from flynn.errors import ConfigError

    if not Path(path).is_file():
        return None
    try:
        data = load_yaml(path)
    except ConfigError as error:
        return str(error)
    if not isinstance(data, dict):
        got = "an empty file" if data is None else f"a {type(data).__name__}"
        return f"{path}: expected a mapping of configuration keys at the top level, got {got}"
    return None


def check(argv: Sequence[str]) -> str | None:
    """The first overlay problem of the command line ``argv``, or None."""
    arguments = snakemake_arguments(argv)
    if not arguments:
        return None
    for path in overlay_files(arguments):
        problem = overlay_problem(path)
        if problem:
            return problem
    return None


def at_startup() -> None:
    """Run by the ``.pth`` line as the interpreter starts: on a broken overlay, one line and
    exit status 1. Never raises (an exception here would stop every Python of the
    environment from starting)."""
    global _done
    if _done:
        return
    _done = True
    try:
        problem = check(getattr(sys, "orig_argv", sys.argv))
    except Exception:  # the check must never be why a Python process cannot start
        return
    if problem:
        print(f"flynn error: {problem} (fix the overlay given to --configfile)", file=sys.stderr)
        sys.stderr.flush()
        # site.py is still running: SystemExit here would abort the interpreter's start-up
        # with a fatal error, so the process ends directly (nothing else has started yet).
        os._exit(1)


def install(site_packages: str | Path) -> Path:
    """Write the ``.pth`` file into ``site_packages``; its path."""
    target = Path(site_packages) / PTH_NAME
    target.write_text(PTH_LINE, encoding="utf-8")
    return target


if __name__ == "__main__":  # python -m flynn.overlay_check SITE_PACKAGES (the install step)
    print(install(sys.argv[1]))
