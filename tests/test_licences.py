"""flynn's MIT licence against its runtime dependencies' licences (scripts/licences.py)."""

import email.message
import importlib.metadata
import tomllib

import pytest

from .conftest import REPO, load_script

licences = load_script(REPO / "scripts/licences.py")


class FakeDistribution(importlib.metadata.Distribution):
    """A distribution made of metadata fields and files held in memory."""

    def __init__(self, fields: dict, files: dict | None = None):
        self._message = email.message.Message()
        for key, value in fields.items():
            for item in value if isinstance(value, list) else [value]:
                self._message[key] = item
        self._files = files if files is not None else {"pkg/__init__.py": ""}

    @property
    def metadata(self):
        return self._message

    @property
    def files(self):
        return [importlib.metadata.PackagePath(name) for name in self._files]

    def read_text(self, filename):
        if filename == "METADATA":
            return self._message.as_string()
        return next((t for n, t in self._files.items() if n.endswith("/" + filename)), None)

    def locate_file(self, path):
        return path


def fake(name, files=None, **fields):
    return FakeDistribution({"Name": name, "Version": "1.0", **fields}, files)


def test_the_runtime_dependencies_leave_flynn_mit_licensed():
    found = [licences.licence_of(d) for d in licences.runtime_distributions().values()]
    assert licences.problems(found) == []
    names = {entry.package for entry in found}
    # The walk reaches the transitive requirements, not only pyproject's list.
    assert {"torch", "snakemake", "mlflow", "numpy", "jinja2"} <= names
    assert "pytest" not in names and "ruff" not in names  # development tools are not runtime


def test_docs_licences_is_the_generated_table():
    found = [licences.licence_of(d) for d in licences.runtime_distributions().values()]
    assert (REPO / "docs/licences.md").read_text() == licences.markdown(found), (
        "docs/licences.md is stale: .venv/bin/python scripts/licences.py --write docs/licences.md"
    )


def test_the_project_and_its_package_metadata_say_mit():
    assert (REPO / "LICENSE").read_text().startswith("MIT License")
    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    assert project["license"] == "MIT"
    assert licences.category(project["license"]) == "permissive"


@pytest.mark.parametrize(
    ("distribution", "licence", "stated_in", "category"),
    [
        (fake("a", **{"License-Expression": "BSD-3-Clause"}), "BSD-3-Clause", "License-Expression",
         "permissive"),
        (fake("b", License="MIT"), "MIT", "License", "permissive"),
        (fake("c", Classifier="License :: OSI Approved :: Apache Software License"),
         "Apache Software License", "classifiers", "permissive"),
        (fake("d", files={"d-1.0.dist-info/LICENSE": "Permission is hereby granted, free of "
                          "charge, to any person", "d/__init__.py": ""}),
         "MIT", "licence file", "permissive"),
        (fake("e", **{"License-Expression": "GPL-3.0-or-later"}), "GPL-3.0-or-later",
         "License-Expression", "copyleft"),
        (fake("f", **{"License-Expression": "LGPL-2.1-only"}), "LGPL-2.1-only",
         "License-Expression", "weak copyleft"),
        (fake("g", Classifier="License :: Other/Proprietary License"), "Other/Proprietary License",
         "classifiers", "proprietary"),
        (fake("h", files={"h-1.0.dist-info/METADATA": ""}), "", "", "metapackage"),
        (fake("i"), "", "", "unknown"),
        # A licence text pasted into the License field is read by its wording.
        (fake("j", License="Copyright (c) 2020\n\nRedistribution and use in source and binary "
                           "forms, with or without"), "BSD", "licence file", "permissive"),
    ],
)  # fmt: skip
def test_each_way_a_package_states_its_licence(distribution, licence, stated_in, category):
    found = licences.licence_of(distribution)
    assert (found.licence, found.stated_in, found.category) == (licence, stated_in, category)


def test_a_package_without_a_licence_or_an_unjudged_copyleft_one_is_a_problem():
    found = [
        licences.licence_of(fake("nolicence")),
        licences.licence_of(fake("gplpkg", **{"License-Expression": "GPL-2.0-only"})),
        licences.licence_of(fake("mplpkg", License="MPL-2.0")),
        licences.licence_of(fake("fine", License="MIT")),
    ]
    lines = licences.problems(found, accepted={"mplpkg": "per-file copyleft", "gone": "old"})
    assert lines == [
        "nolicence 1.0: no licence in its metadata or licence file",
        "gplpkg 1.0: copyleft licence 'GPL-2.0-only' is not in scripts/licences.py ACCEPTED "
        "(judge it, then add it with a reason)",
        "scripts/licences.py ACCEPTED: gone is no longer a non-permissive dependency; remove it",
    ]
    assert licences.problems(found[2:], accepted={"mplpkg": "per-file copyleft"}) == []
