"""Download of the FlyWire FAFB v783 Codex static files: streamed, resumable, verified.

A file is fetched to ``<name>.part`` (resumed with an HTTP Range request after an
interruption), hashed, and renamed to its final name only when its sha256 matches the pin.
Files with no pin are first checked to be whole tables of their kind (the gzip stream, the
Codex header, at least one row); only then is their hash recorded in ``<name>.sha256`` (the
``sha256sum`` format) beside them, and later downloads must match it.
"""

from __future__ import annotations

import http.client
import logging
import os
import socket
import time
import urllib.error
import urllib.request
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

from flynn.connectome.codex import table_problem
from flynn.errors import DownloadError
from flynn.io import atomic_path, sha256_file

LOGGER = logging.getLogger("flynn.flywire")

CODEX_V783_BASE_URL = "https://storage.googleapis.com/flywire-data/codex/data/fafb/783/"

# Published for the v783 Codex files (see shared/data-sources.md); verified on every download.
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

# HTTP statuses worth another try; every other 4xx is final.
RETRYABLE_STATUS = {408, 425, 429, 500, 502, 503, 504}


def required_files(connections_file: str) -> tuple[str, ...]:
    """The Codex files prepare_connectome needs: the edge list and the three annotation tables."""
    return (connections_file, *ANNOTATION_FILES)


def record_path(dest: str | Path) -> Path:
    """Where the first-download hash of an unpinned file is recorded."""
    dest = Path(dest)
    return dest.with_name(dest.name + ".sha256")


def write_record(dest: str | Path, digest: str) -> Path:
    """Record ``digest`` as the hash later downloads of ``dest`` must match (sha256sum format)."""
    record = record_path(dest)
    with atomic_path(record) as temp:
        temp.write_text(f"{digest}  {Path(dest).name}\n", encoding="ascii")
    return record


def expected_sha256(name: str, dest: str | Path, overrides: Mapping[str, str]) -> str | None:
    """Pin for ``name``: config override, else the package's pin, else the recorded hash."""
    if name in overrides:
        return overrides[name].lower()
    if name in PINNED_SHA256:
        return PINNED_SHA256[name]
    record = record_path(dest)
    if record.is_file():
        return record.read_text(encoding="ascii").split()[0].lower()
    return None


@dataclass
class _Progress:
    """Throttled progress lines: bytes, rate, ETA."""

    url: str
    log: Callable[[str], None]
    interval_s: float = 5.0
    started: float = 0.0
    last: float = 0.0

    def __post_init__(self) -> None:
        self.started = self.last = time.monotonic()

    def update(self, done: int, total: int | None, resumed_from: int, final: bool = False) -> None:
        now = time.monotonic()
        if not final and now - self.last < self.interval_s:
            return
        self.last = now
        rate = (done - resumed_from) / max(now - self.started, 1e-6)
        if total:
            eta = (total - done) / rate if rate > 0 else float("inf")
            self.log(
                f"{self.url}: {done / 1e6:.1f}/{total / 1e6:.1f} MB "
                f"({100 * done / total:.0f} %), {rate / 1e6:.2f} MB/s, ETA {eta:.0f} s"
            )
        else:
            self.log(f"{self.url}: {done / 1e6:.1f} MB, {rate / 1e6:.2f} MB/s")


OFFLINE_HINT = "set connectome.source: synthetic to run without FlyWire data"


def _offline_error(url: str, reason: object, hint: str) -> DownloadError:
    return DownloadError(f"cannot reach {url} ({reason}); offline? {hint}")


def _is_unreachable(reason: object) -> bool:
    return isinstance(reason, (socket.gaierror, ConnectionRefusedError)) or (
        isinstance(reason, OSError) and reason.errno in {101, 110, 111, 113}
    )


def download(
    url: str,
    dest: str | Path,
    *,
    sha256: str | None = None,
    retries: int = 5,
    timeout_s: float = 60.0,
    backoff_s: float = 1.0,
    chunk_bytes: int = 1 << 20,
    log: Callable[[str], None] = LOGGER.info,
    mismatch_hint: str = "check the URL or update connectome.flywire.sha256",
    offline_hint: str = OFFLINE_HINT,
) -> str:
    """Fetch ``url`` to ``dest``; returns the sha256 of the final file.

    Resumes a ``.part`` file left by an earlier attempt, retries interrupted transfers up to
    ``retries`` times, fails at once when the host cannot be reached at all, and renames onto
    ``dest`` only when the hash equals ``sha256`` (if given). On a mismatch nothing is kept
    and the error ends with ``mismatch_hint`` (what to do about it); an unreachable host
    fails at once with ``offline_hint``.
    """
    dest = Path(dest)
    dest.parent.mkdir(parents=True, exist_ok=True)
    part = dest.with_name(dest.name + ".part")
    attempt = 0
    ever_connected = False
    while True:
        try:
            _fetch_once(url, part, timeout_s, chunk_bytes, log)
            break
        except urllib.error.HTTPError as error:
            if error.code == 416:
                # Our .part is not a prefix the server recognises: start over.
                part.unlink(missing_ok=True)
                reason: object = "HTTP 416, restarting from byte 0"
            elif error.code in RETRYABLE_STATUS:
                reason = f"HTTP {error.code} {error.reason}"
            else:
                part.unlink(missing_ok=True)
                raise DownloadError(f"{url}: HTTP {error.code} {error.reason}") from error
            ever_connected = True
        except urllib.error.URLError as error:
            if not ever_connected and _is_unreachable(error.reason):
                raise _offline_error(url, error.reason, offline_hint) from error
            reason = error.reason
        except (http.client.HTTPException, ConnectionError, TimeoutError, OSError) as error:
            ever_connected = True
            reason = f"{type(error).__name__}: {error}"
        else:  # pragma: no cover - loop exits via break
            break
        attempt += 1
        if attempt > retries:
            raise DownloadError(f"{url}: gave up after {retries} retries (last error: {reason})")
        wait = backoff_s * 2 ** (attempt - 1)
        have = part.stat().st_size if part.exists() else 0
        log(
            f"{url}: transfer failed ({reason}); retry {attempt}/{retries} in {wait:.1f} s, "
            f"resuming at byte {have}"
        )
        time.sleep(wait)
    digest = sha256_file(part)
    if sha256 is not None and digest != sha256.lower():
        part.unlink(missing_ok=True)
        raise DownloadError(
            f"{url}: sha256 mismatch (expected {sha256.lower()}, got {digest}); "
            f"the download was deleted; {mismatch_hint}"
        )
    os.replace(part, dest)
    return digest


def _fetch_once(
    url: str, part: Path, timeout_s: float, chunk_bytes: int, log: Callable[[str], None]
) -> None:
    """One request: continue ``part`` from its current size (Range) or rewrite it (200)."""
    offset = part.stat().st_size if part.exists() else 0
    headers = {"User-Agent": "flynn-pipeline", "Accept-Encoding": "identity"}
    if offset:
        headers["Range"] = f"bytes={offset}-"
    request = urllib.request.Request(url, headers=headers)
    with urllib.request.urlopen(request, timeout=timeout_s) as response:
        status = response.status
        length = response.headers.get("Content-Length")
        if offset and status == 206:
            start = _content_range_start(response.headers.get("Content-Range"))
            if start != offset:
                raise http.client.HTTPException(
                    f"server resumed at byte {start}, expected {offset}"
                )
            mode = "ab"
            total = offset + int(length) if length else None
            log(f"{url}: resuming at byte {offset}")
        else:
            mode, offset = "wb", 0
            total = int(length) if length else None
        progress = _Progress(url, log)
        done = offset
        with open(part, mode) as sink:
            while block := response.read(chunk_bytes):
                sink.write(block)
                done += len(block)
                progress.update(done, total, offset)
        if total is not None and done != total:
            raise http.client.IncompleteRead(b"", total - done)
        progress.update(done, total, offset, final=True)


def _content_range_start(header: str | None) -> int | None:
    # "bytes 100-999/1000"
    if not header or not header.startswith("bytes "):
        return None
    try:
        return int(header.split()[1].split("-")[0])
    except (IndexError, ValueError):
        return None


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
