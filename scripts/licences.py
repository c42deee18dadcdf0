"""The licence of every package flynn needs at run time, from the installed packages' metadata.

flynn is MIT-licensed (LICENSE). That stays possible only while no runtime dependency's licence
rules it out, so this script walks flynn's requirements (and theirs, markers evaluated for this
environment; development tools excluded) through the installed distributions and reads each
one's licence from its metadata: the SPDX ``License-Expression``, else a one-line ``License``
field, else the trove classifiers, else the wording of the licence file it ships. Each licence
falls into a category; anything but a permissive licence must be listed in ``ACCEPTED`` with
the reason it does not constrain flynn's own licence, and a package with no licence at all is
an error.

    python scripts/licences.py [--write docs/licences.md | --check]

``--check`` exits 1 naming each problem; ``tests/test_licences.py`` runs the same check and
fails when docs/licences.md no longer matches the environment (regenerate with ``--write``).
"""

from __future__ import annotations

import argparse
import importlib.metadata as metadata
import re
import sys
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

from packaging.requirements import Requirement

REPO = Path(__file__).resolve().parents[1]
ROOT_PACKAGE = "flynn"
DOCUMENT = REPO / "docs/licences.md"

PERMISSIVE = "permissive"
WEAK_COPYLEFT = "weak copyleft"
COPYLEFT = "copyleft"
PROPRIETARY = "proprietary"
METAPACKAGE = "metapackage"
UNKNOWN = "unknown"
# A category that needs an entry in ACCEPTED before it may be a dependency.
NEEDS_ACCEPTANCE = (WEAK_COPYLEFT, COPYLEFT, PROPRIETARY)

# Non-permissive licences among the runtime dependencies, each with why it leaves flynn's MIT
# licence possible. A new one fails the check until it is judged and added here.
ACCEPTED: dict[str, str] = {
    "certifi": (
        "MPL-2.0 covers certifi's own files (a CA bundle used unmodified by requests); MPL's "
        "copyleft is per file and does not extend to code that uses it"
    ),
    "docutils": (
        "its classifiers list the GPL because one file of its source tree (an Emacs mode) is "
        "GPL-3; the installed package is public domain and BSD-2-Clause"
    ),
    **dict.fromkeys(
        (
            "nvidia-cublas",
            "nvidia-cuda-nvrtc",
            "nvidia-cudnn-cu13",
            "nvidia-cusparselt-cu13",
            "nvidia-nccl-cu13",
            "nvidia-nvshmem-cu13",
        ),
        "NVIDIA's CUDA runtime libraries, installed by torch's Linux wheels and loaded only on a "
        "GPU; redistributable under NVIDIA's licence, and no part of flynn's source",
    ),
}

# Words that place a licence in a category, most restrictive first (the first that matches
# wins, so "LGPL" is weak copyleft although it contains "GPL").
_CATEGORY_PATTERNS: tuple[tuple[str, str], ...] = (
    (WEAK_COPYLEFT, r"\bLGPL|Lesser General Public|Library General Public"),
    (COPYLEFT, r"\bA?GPL|GNU General Public|Affero"),
    (WEAK_COPYLEFT, r"\bMPL\b|MPL-|Mozilla Public|\bEPL|Eclipse Public|\bCDDL"),
    (PROPRIETARY, r"Proprietary|LicenseRef-NVIDIA"),
    (
        PERMISSIVE,
        r"\bMIT\b|MIT-|\bBSD|\b0BSD|Apache|\bPSF|Python Software Foundation|\bISC\b|Zlib"
        r"|CC0|Public Domain|BSL-1\.0|\bHPND|Unlicense|Historical Permission",
    ),
)
# Wording of the licence files that ship without any metadata field.
_LICENCE_TEXTS: tuple[tuple[str, str], ...] = (
    ("MIT", r"Permission is hereby granted, free of charge"),
    ("Apache-2.0", r"Apache License,?\s+Version 2\.0"),
    ("BSD", r"Redistribution and use in source and binary forms"),
    ("GPL", r"GNU GENERAL PUBLIC LICENSE"),
)
# Classifiers that say nothing about which licence it is.
_VAGUE_CLASSIFIERS = {"OSI Approved", "Other/Proprietary License"}


@dataclass(frozen=True)
class Licence:
    """One runtime dependency's licence as its metadata states it."""

    package: str
    version: str
    licence: str  # "" when no metadata states one
    stated_in: str  # License-Expression, License, classifiers, licence file, or ""
    category: str


def normalise(name: str) -> str:
    """A distribution name in PEP 503 form (``Foo_Bar`` -> ``foo-bar``)."""
    return re.sub(r"[-_.]+", "-", name).lower()


def runtime_distributions(root: str = ROOT_PACKAGE) -> dict[str, metadata.Distribution]:
    """The installed distributions ``root`` needs at run time (no extras), by normalised name.

    Raises SystemExit naming a requirement that is not installed."""
    installed = {normalise(d.metadata["Name"]): d for d in metadata.distributions()}
    needed: dict[str, metadata.Distribution] = {}
    pending = [normalise(root)]
    while pending:
        name = pending.pop()
        if name in needed:
            continue
        if name not in installed:
            raise SystemExit(f"licences: {name} is required but not installed (bootstrap first)")
        needed[name] = installed[name]
        for line in installed[name].requires or []:
            requirement = Requirement(line)
            if requirement.marker and not requirement.marker.evaluate({"extra": ""}):
                continue
            pending.append(normalise(requirement.name))
    needed.pop(normalise(root))
    return needed


def category(licence: str) -> str:
    """The category of a licence string (SPDX expression, field or classifier names)."""
    for name, pattern in _CATEGORY_PATTERNS:
        if re.search(pattern, licence, re.IGNORECASE if name != PERMISSIVE else 0):
            return name
    return UNKNOWN


def _licence_file_text(distribution: metadata.Distribution) -> str:
    for file in distribution.files or []:
        upper = str(file).upper()
        if ".DIST-INFO/" in upper and ("LICEN" in upper or "COPYING" in upper):
            text = distribution.read_text(str(file).split("/", 1)[1])
            if text:
                return text
    return ""


def licence_of(distribution: metadata.Distribution) -> Licence:
    """What ``distribution``'s metadata says its licence is, and where it says it."""
    meta = distribution.metadata
    name, version = normalise(meta["Name"]), distribution.version
    expression = (meta.get("License-Expression") or "").strip()
    field = (meta.get("License") or "").strip()
    classifiers = [
        c.split("::")[-1].strip()
        for c in meta.get_all("Classifier") or []
        if c.startswith("License ::")
    ]
    stated, where = "", ""
    if expression:
        stated, where = expression, "License-Expression"
    elif field and "\n" not in field and len(field) <= 60 and category(field) != UNKNOWN:
        stated, where = field, "License"
    elif [c for c in classifiers if c not in _VAGUE_CLASSIFIERS] or any(
        "Proprietary" in c for c in classifiers
    ):
        stated, where = " OR ".join(classifiers), "classifiers"
    else:
        text = _licence_file_text(distribution) or field
        found = [spdx for spdx, pattern in _LICENCE_TEXTS if re.search(pattern, text)]
        if found:
            stated, where = " AND ".join(found), "licence file"
    if not stated:
        own_files = [f for f in distribution.files or [] if ".dist-info/" not in str(f)]
        kind = METAPACKAGE if distribution.files is not None and not own_files else UNKNOWN
        return Licence(name, version, "", "", kind)
    return Licence(name, version, stated, where, category(stated))


def problems(licences: Iterable[Licence], accepted: Mapping[str, str] = ACCEPTED) -> list[str]:
    """One line per dependency that rules out flynn's MIT licence as things stand: no licence
    stated, or a non-permissive one not listed in ``accepted``; and per stale entry of it."""
    licences = list(licences)
    found = []
    for entry in licences:
        if entry.category == UNKNOWN:
            found.append(
                f"{entry.package} {entry.version}: no licence in its metadata or licence file"
            )
        elif entry.category in NEEDS_ACCEPTANCE and entry.package not in accepted:
            found.append(
                f"{entry.package} {entry.version}: {entry.category} licence {entry.licence!r} "
                "is not in scripts/licences.py ACCEPTED (judge it, then add it with a reason)"
            )
    needing = {e.package for e in licences if e.category in NEEDS_ACCEPTANCE}
    found += [
        f"scripts/licences.py ACCEPTED: {name} is no longer a non-permissive dependency; remove it"
        for name in sorted(set(accepted) - needing)
    ]
    return found


def markdown(licences: Iterable[Licence], accepted: Mapping[str, str] = ACCEPTED) -> str:
    """docs/licences.md: every runtime dependency's licence, and why the others are accepted."""
    licences = sorted(licences, key=lambda e: e.package)
    counts = {
        name: sum(e.category == name for e in licences)
        for name in dict.fromkeys(e.category for e in licences)
    }
    lines = [
        "# Licences of the runtime dependencies",
        "",
        "Generated by `scripts/licences.py --write` from the installed packages' metadata",
        "(the environment `environment.lock` pins; development tools are not included);",
        "`tests/test_licences.py` fails when it is stale, when a dependency states no licence,",
        "and when a non-permissive one has not been judged. flynn itself is MIT-licensed",
        "(`LICENSE`).",
        "",
        f"{len(licences)} packages: "
        + ", ".join(f"{count} {name}" for name, count in sorted(counts.items()))
        + ".",
        "",
        "## Accepted non-permissive licences",
        "",
        "| package | licence | why it leaves flynn's MIT licence possible |",
        "|---|---|---|",
    ]
    by_name = {e.package: e for e in licences}
    for name in sorted(accepted):
        if name in by_name:
            lines.append(f"| {name} | {by_name[name].licence} | {accepted[name]} |")
    lines += [
        "",
        "## All runtime dependencies",
        "",
        "| package | version | licence | stated in | category |",
        "|---|---|---|---|---|",
    ]
    lines += [
        f"| {e.package} | {e.version} | {e.licence or '(none)'} | {e.stated_in or '-'} "
        f"| {e.category} |"
        for e in licences
    ]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    action = parser.add_mutually_exclusive_group()
    action.add_argument("--write", type=Path, help="write the table (docs/licences.md)")
    action.add_argument("--check", action="store_true", help="exit 1 on a problem")
    args = parser.parse_args(argv)
    licences = [licence_of(d) for d in runtime_distributions().values()]
    found = problems(licences)
    for line in found:
        print(f"licences: {line}", file=sys.stderr)
    text = markdown(licences)
    if args.write:
        temporary = args.write.with_name(args.write.name + ".tmp")
        temporary.write_text(text)
        temporary.replace(args.write)
    elif not args.check:
        sys.stdout.write(text)
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
