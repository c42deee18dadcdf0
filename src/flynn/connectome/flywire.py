"""Download of the FlyWire FAFB v783 Codex static files, verified (``flynn.download``).

A file is renamed to its final name only when its sha256 matches the pin. Files with no pin
are first checked to be whole tables of their kind (the gzip stream, the Codex header, at
least one row); only then is their hash recorded in ``<name>.sha256`` beside them, and later
downloads must match it.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Mapping
from pathlib import Path

from flynn.connectome.codex import table_problem
from flynn.download import download, pinned_or_recorded, record_path, write_record
from flynn.errors import DownloadError

LOGGER = logging.getLogger("flynn.flywire")

CODEX_V783_BASE_URL = "https://storage.googleapis.com/flywire-data/codex/data/fafb/783/"

# Published for the v783 Codex files (docs/sources.md#d4); verified on every download.
PINNED_SHA256: Mapping[str, str] = {
    "neurons.csv.gz": "6a6b3759e635f0f35a677d169052362131ec61d95f55919298b55c43fce4e719",
    "coordinates.csv.gz": "14337121f451f98c2576cee72c24409ada5aaf7948b7c7ca8de9040296840e05",
    "classification.csv.gz": "e946b552f4056dfc977707be0674609832c3f64332a22d69dc0d9615e7aae663",
    "connections.csv.gz": "d49dd692e59e153aa3c83f5257bfc0eff51247b86d7bb183386c6d1622c70fc9",
}

ANNOTATION_FILES = (
    "classification.csv.gz",
    "consolidated_cell_types.csv.gz",
    "column_assignment.csv.gz",
)


def required_files(connections_file: str) -> tuple[str, ...]:
    """The Codex files prepare_connectome needs: the edge list and the three annotation tables."""
    return (connections_file, *ANNOTATION_FILES)


def expected_sha256(name: str, dest: str | Path, overrides: Mapping[str, str]) -> str | None:
    """Pin for ``name``: config override, else the package's pin, else the recorded hash."""
    return pinned_or_recorded(name, dest, {**PINNED_SHA256, **overrides})


OFFLINE_HINT = "set connectome.source: synthetic to run without FlyWire data"


def fetch_codex_file(
    name: str,
    dest: str | Path,
    *,
    base_url: str = CODEX_V783_BASE_URL,
    sha256_overrides: Mapping[str, str] | None = None,
    retries: int = 5,
    timeout_s: float = 60.0,
    backoff_s: float = 1.0,
    log: Callable[[str], None] = LOGGER.info,
) -> dict[str, str | bool | None]:
    """Download one Codex file with its pin, or, with none, check that it is a whole table of
    its kind and record its hash. Returns what happened."""
    dest = Path(dest)
    overrides = sha256_overrides or {}
    pin = expected_sha256(name, dest, overrides)
    url = base_url + name
    record = record_path(dest)
    from_record = pin is not None and name not in overrides and name not in PINNED_SHA256
    hint = (
        f"the expected hash is the one recorded in {record} at the first download; if that "
        f"download was bad, delete {record} and rerun"
        if from_record
        else "check the URL or update connectome.flywire.sha256"
    )
    digest = download(
        url,
        dest,
        sha256=pin,
        retries=retries,
        timeout_s=timeout_s,
        backoff_s=backoff_s,
        log=log,
        mismatch_hint=hint,
        offline_hint=OFFLINE_HINT,
    )
    recorded = False
    if pin is None:
        # Nothing vouches for this file yet: check it is a whole table before its hash is
        # trusted for every later download.
        problem = table_problem(dest, name)
        if problem is not None:
            dest.unlink(missing_ok=True)
            raise DownloadError(
                f"{url}: {problem}; the download was deleted and no hash recorded (rerun to "
                "fetch it again)"
            )
        write_record(dest, digest)
        recorded = True
        log(
            f"{name}: no pinned sha256; recorded {digest} in {record_path(dest).name}, "
            "enforced from now on"
        )
    else:
        log(f"{name}: sha256 verified ({digest})")
    return {"url": url, "sha256": digest, "pinned": pin is not None, "recorded": recorded}
