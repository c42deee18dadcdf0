"""docs/sources.md is where every outside fact a value rests on can be read: each citation of it
in the repository (links ``docs/sources.md#c5`` anywhere, entry numbers ``C5`` in the protocol's
sources) names an entry that exists, every entry is cited, and no file points a reader at what
they cannot open (private notes, issue numbers)."""

import re
import subprocess

import pytest

from flynn import protocol

from .conftest import REPO

SOURCES = REPO / protocol.SOURCES_RELATIVE_PATH
ANCHOR = re.compile(r'<a id="([^"]+)"></a>')
ENTRY = re.compile(r'^<a id="([^"]+)"></a>\n### ([PCD][1-9][0-9]*)\. \S', re.MULTILINE)
HEADING = re.compile(r"^### ", re.MULTILINE)
# A link into the page from anywhere (README, docs, code comments), and within the page itself.
LINK = re.compile(r"sources\.md#([A-Za-z0-9_-]+)")
OWN_LINK = re.compile(r"\]\(#([A-Za-z0-9_-]+)\)")
# Citations a reader of the repository cannot follow.
UNREADABLE = re.compile(
    "|".join(
        (
            r"\bfacts\s+(?:section\s+|§\s*|#)?\d",  # the private notes, by section
            r"\breference[\s_-]+facts\b",  # ... by name
            r"\bshared/(?:paper/|data-sources|reference)",  # files outside the repository
            r"\bissues?\s+#?\d",  # an issue number standing in for a reason
        )
    ),
    re.IGNORECASE,
)


def anchors(page: str) -> set[str]:
    return set(ANCHOR.findall(page))


def citation_problems(texts: dict[str, str], known: set[str]) -> list[str]:
    """One line per link into docs/sources.md that names no entry, and per unreadable citation;
    ``texts`` maps a file's path to its text."""
    problems = []
    for path, text in texts.items():
        own = OWN_LINK.findall(text) if path == str(protocol.SOURCES_RELATIVE_PATH) else []
        for anchor in LINK.findall(text) + own:
            if anchor not in known:
                problems.append(f"{path}: sources.md#{anchor} is no entry of docs/sources.md")
        for match in UNREADABLE.finditer(text):
            line = text.count("\n", 0, match.start()) + 1
            problems.append(f"{path}:{line}: {match.group(0)!r} cites what a reader cannot open")
    return problems


def source_problems(entries: list[protocol.Entry], known: set[str]) -> list[str]:
    """One line per protocol source that cites no entry (unless it is beyond the paper) or one
    that does not exist, and per deviation that gives no reason or cites no existing entry."""
    problems = []
    for entry in entries:
        cited = protocol.cited(entry.source)
        if not cited and not entry.source.startswith("beyond the paper"):
            problems.append(f"{entry.key}: source {entry.source!r} cites no docs/sources.md entry")
        problems += [
            f"{entry.key}: source cites {anchor.upper()}, no entry of docs/sources.md"
            for anchor in cited
            if anchor not in known
        ]
        if entry.deviation is not None and not str(entry.deviation).strip():
            problems.append(f"{entry.key}: deviation gives no reason")
        problems += [
            f"{entry.key}: deviation cites {anchor.upper()}, no entry of docs/sources.md"
            for anchor in protocol.cited(str(entry.deviation or ""))
            if anchor not in known
        ]
    return problems


def _repository_texts() -> dict[str, str]:
    """Tracked and new (not ignored) files of the checkout, the text ones."""
    try:
        listed = subprocess.run(
            ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
            cwd=REPO,
            capture_output=True,
            check=True,
        ).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    texts = {}
    for name in sorted(set(listed.decode().split("\0")) - {""}):
        path = REPO / name
        if not path.is_file():  # deleted in the work tree
            continue
        data = path.read_bytes()
        if b"\0" in data:
            continue
        try:
            texts[name] = data.decode("utf-8")
        except UnicodeDecodeError:
            continue
    return texts


@pytest.fixture(scope="module")
def page() -> str:
    return SOURCES.read_text()


@pytest.fixture(scope="module")
def texts() -> dict[str, str]:
    return _repository_texts()


@pytest.fixture(scope="module")
def entries() -> list[protocol.Entry]:
    return protocol.load_protocol(REPO / protocol.PROTOCOL_RELATIVE_PATH)


def test_every_entry_has_its_anchor_once(page):
    found = ENTRY.findall(page)
    assert len(found) == len(HEADING.findall(page)), "an entry heading without its anchor"
    assert all(anchor == number.lower() for anchor, number in found)
    assert len(set(found)) == len(found) == len(ANCHOR.findall(page))
    for series in "PCD":  # numbered 1, 2, ... in order, none skipped
        numbers = [int(n[1:]) for _, n in found if n[0] == series]
        assert numbers == list(range(1, len(numbers) + 1)), series


def test_every_citation_resolves_and_none_is_unreadable(page, texts):
    assert str(protocol.SOURCES_RELATIVE_PATH) in texts
    assert citation_problems(texts, anchors(page)) == []


def test_every_protocol_source_cites_existing_entries(page, entries):
    assert source_problems(entries, anchors(page)) == []


def test_every_deviation_gives_its_reason(entries):
    deliberate = [entry for entry in entries if entry.deviation is not None]
    assert len(deliberate) >= 5  # the alpha floor, exact SPL, the recovery's turn, the scenes
    for entry in deliberate:
        assert len(entry.deviation.split()) >= 5, (entry.key, entry.deviation)
    # An open part is always a deviation, so each gives its reason.
    assert all(e.deviation for e in entries if e.key.startswith("open."))


def test_each_basis_is_counted_where_its_sources_say(entries):
    """The three counts of ``flynn protocol`` rest on each entry's basis: the paper's values cite
    the paper first, the rewired control's settings are this project's."""
    bases = {entry.basis for entry in entries}
    assert bases == set(protocol.BASES)
    for entry in entries:
        first = protocol.cited(entry.source)[:1]
        if entry.basis == "paper":
            assert first and first[0].startswith("p"), (entry.key, entry.source)
        elif entry.basis == "authors":
            assert first and first[0][0] in "cd", (entry.key, entry.source)
    assert all(e.basis == "beyond" for e in entries if ".rewired." in e.key)


def test_every_entry_is_cited(page, texts, entries):
    citing = set(texts) - {str(protocol.SOURCES_RELATIVE_PATH), "tests/test_sources.py"}
    cited = {anchor for path in citing for anchor in LINK.findall(texts[path])}
    cited |= {anchor for entry in entries for anchor in protocol.cited(entry.source)}
    assert sorted(anchors(page) - cited) == []


def test_the_checks_catch_a_bad_citation(page):
    known = anchors(page)
    assert "c5" in known
    good = {"a.py": "# the authors' trainer (docs/sources.md#c5)"}
    assert citation_problems(good, known) == []
    page_link = "docs/sources" + ".md#"  # in pieces: this file's own citations are checked too
    missing = {"a.py": f"# {page_link}c999", "README.md": f"[P1]({page_link}P1)"}
    assert len(citation_problems(missing, known)) == 2  # no such entry; anchors are lower case
    own = {str(protocol.SOURCES_RELATIVE_PATH): "as [C99](#c99) says"}
    assert len(citation_problems(own, known)) == 1
    # Built from pieces, so that this file itself holds none of them.
    for text in ("the " + "facts" + " 7", "reference" + "-facts", "before " + "issue" + " 17"):
        assert len(citation_problems({"b.py": f"# {text}\n"}, known)) == 1, text
    bad = [
        protocol.Entry("a", 1, "C5, P99: no such paper entry"),
        protocol.Entry("b", 1, "a value with no source"),
        protocol.Entry("c", 1, "beyond the paper: a control of our own"),
        protocol.Entry("d", 1, "P1", deviation=" "),
        protocol.Entry("e", 1, "P1", deviation="as C99 says"),
    ]
    assert source_problems(bad, known) == [
        "a: source cites P99, no entry of docs/sources.md",
        "b: source 'a value with no source' cites no docs/sources.md entry",
        "d: deviation gives no reason",
        "e: deviation cites C99, no entry of docs/sources.md",
    ]


def test_a_source_names_its_entries_in_order():
    assert protocol.cited("P11, C5: batch 64 x accumulation 2 (JO-C, T_BURN 50)") == ["p11", "c5"]
    assert protocol.cited("beyond the paper: trained as FLYNN") == []


# A number as the entries write it: 139,255, 0.20, 1e-4, -2 (a sign only after a space or "(").
NUMBER = re.compile(
    r"(?<![\w.,])[-+]?\d{1,3}(?:,\d{3})+(?:\.\d+)?|(?<![\w.])[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?"
)
# How an entry says "none" for a value of zero (P19: "trained without camera dropout").
ZERO_WORDS = re.compile(r"\b(?:without|no|none|never)\b", re.IGNORECASE)


def _entry_texts(page: str) -> dict[str, str]:
    """Each entry's text (its anchor to the next), by anchor."""
    parts = ANCHOR.split(page)
    return {parts[i]: parts[i + 1] for i in range(1, len(parts) - 1, 2)}


def _numbers(value) -> list[float]:
    """The numbers of a protocol value (a number, or a list or mapping of them); no booleans."""
    if isinstance(value, bool):
        return []
    if isinstance(value, (int, float)):
        return [float(value)]
    if isinstance(value, (list, tuple)):
        return [n for item in value for n in _numbers(item)]
    if isinstance(value, dict):
        return [n for item in value.values() for n in _numbers(item)]
    return []


def _strings(value) -> list[str]:
    """The strings of a protocol value (a string, or a list or mapping's values)."""
    if isinstance(value, str):
        return [value]
    if isinstance(value, (list, tuple)):
        return [text for item in value for text in _strings(item)]
    if isinstance(value, dict):
        return [text for item in value.values() for text in _strings(item)]
    return []


def _stated(number: float, text: str) -> bool:
    """Whether ``text`` states ``number``: written in any format, as a percentage, or a zero as
    "without" or "no"."""
    written = {float(m.group(0).replace(",", "")) for m in NUMBER.finditer(text)}
    percent = {float(m.group(1)) / 100 for m in re.finditer(r"(\d+(?:\.\d+)?)\s?%", text)}
    if number == 0 and ZERO_WORDS.search(text):
        return True
    return any(abs(number - w) <= 1e-9 * max(1.0, abs(number)) for w in written | percent)


def _words(text: str) -> str:
    """``text`` lower case with its separators as spaces: "left_eye" and "Left-eye" alike."""
    return re.sub(r"[\s_-]+", " ", text.lower())


def value_problems(entries: list[protocol.Entry], page: str) -> list[str]:
    """One line per number of a protocol value that none of the entries its source cites
    states (a citation of an entry that says something else), and per name in a configuration
    key's value that none states (a choice of this project's written into the paper column).
    The code's identifiers and the open entries' descriptions are not names of the sources."""
    texts = _entry_texts(page)
    problems = []
    for entry in entries:
        cited = protocol.cited(entry.source)
        if not cited:
            continue
        body = "\n".join(texts.get(anchor, "") for anchor in cited)
        where = ", ".join(a.upper() for a in cited)
        problems += [
            f"{entry.key}: {number:g} is in none of {where}"
            for number in _numbers(entry.paper)
            if not _stated(number, body)
        ]
        if not entry.key.startswith(("open.", "code.", "derived.")):
            problems += [
                f"{entry.key}: {text!r} is in none of {where}"
                for text in _strings(entry.paper)
                if _words(text) not in _words(body)
            ]
    return problems


def test_every_cited_entry_states_the_value(page, entries):
    assert value_problems(entries, page) == []


def test_the_value_check_catches_an_entry_that_says_something_else(page, entries):
    by_key = {entry.key: entry for entry in entries}
    radius = by_key["code.flynn.env.arena.GOAL_RADIUS"]
    assert value_problems([radius], page) == []
    # P8 exists (the arena and its obstacles) but does not state the goal's 0.8 m.
    moved = protocol.Entry(radius.key, radius.paper, "P8: success within 0.8 m")
    assert value_problems([moved], page) == [f"{radius.key}: 0.8 is in none of P8"]
    # A choice of this project's in the paper column of a configuration key: the bristle types,
    # which neither the paper nor the authors' lists name.
    chosen = protocol.Entry(
        "connectome.ports.bristle_types", ["BM_Ant", "BM_Fr"], "C3, D3: the types", basis="authors"
    )
    assert value_problems([chosen], page) == [
        "connectome.ports.bristle_types: 'BM_Ant' is in none of C3, D3",
        "connectome.ports.bristle_types: 'BM_Fr' is in none of C3, D3",
    ]
    named = protocol.Entry("evaluation.conditions", ["left_eye", "blind"], "P23", basis="paper")
    assert value_problems([named], page) == []  # "left eye" and "left_eye" alike
    assert _stated(0.0003, "learning rate 3e-4") and _stated(0.2, "each with probability 20 %")
    assert _stated(139255, "139,255 neurons") and _stated(0.2, "straight 0.20")
    assert _stated(0, "trained without camera dropout") and not _stated(0.25, "0.2 and 2.5")
