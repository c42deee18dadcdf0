"""The FlyWire Codex v783 file formats: names and exact headers (docs/sources.md#d1), and
the check that a downloaded file is a whole, well-formed table of its kind."""

from __future__ import annotations

import gzip
import zlib
from pathlib import Path

CONNECTIONS_HEADER = ("pre_root_id", "post_root_id", "neuropil", "syn_count", "nt_type")
CLASSIFICATION_HEADER = (
    "root_id",
    "flow",
    "super_class",
    "class",
    "sub_class",
    "hemilineage",
    "side",
    "nerve",
)
CELL_TYPES_HEADER = ("root_id", "primary_type", "additional_type(s)")
COLUMN_HEADER = ("root_id", "hemisphere", "type", "column_id", "x", "y", "p", "q")

HEADERS: dict[str, tuple[str, ...]] = {
    "connections.csv.gz": CONNECTIONS_HEADER,
    "connections_princeton.csv.gz": CONNECTIONS_HEADER,
    "classification.csv.gz": CLASSIFICATION_HEADER,
    "consolidated_cell_types.csv.gz": CELL_TYPES_HEADER,
    "column_assignment.csv.gz": COLUMN_HEADER,
}


def table_problem(path: str | Path, name: str) -> str | None:
    """What is wrong with ``path`` as the Codex file ``name``, or None when it is whole: the
    entire gzip stream decompresses, the first line is the expected header, a row follows."""
    expected = HEADERS.get(name)
    header, rows = None, 0
    try:
        with gzip.open(path, "rt", encoding="utf-8", newline="") as stream:
            header = stream.readline().rstrip("\r\n")
            for line in stream:  # reading to the end checks the CRC and the length
                if line.strip():
                    rows += 1
    except (OSError, EOFError, zlib.error, UnicodeDecodeError) as error:
        return f"not a whole gzip file ({type(error).__name__}: {error})"
    if expected is not None and tuple(header.split(",")) != expected:
        return f"header {header!r}, expected {','.join(expected)!r}"
    if rows == 0:
        return "no rows after the header"
    return None
