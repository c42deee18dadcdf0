"""Verified download of one file over HTTP: streamed, resumable, checked, renamed when whole.

A file is fetched to ``<name>.part`` (resumed with an HTTP Range request after an
interruption), hashed, and renamed to its final name only when its sha256 matches the expected
one, so a final name always holds a whole, verified file. A file with no published hash can be
vouched for once by its caller, which then records its hash in ``<name>.sha256`` (the
``sha256sum`` format) beside it; later downloads must match that record.

Used for the FlyWire Codex tables (``flynn.connectome.flywire``) and torchvision's ImageNet
weights (``flynn.models.imagenet``), which each add their own checks and hints.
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

from flynn.errors import DownloadError
from flynn.io import atomic_path, sha256_file

LOGGER = logging.getLogger("flynn.download")

# HTTP statuses worth another try; every other 4xx is final.
RETRYABLE_STATUS = {408, 425, 429, 500, 502, 503, 504}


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


def pinned_or_recorded(name: str, dest: str | Path, pins: Mapping[str, str]) -> str | None:
    """The sha256 the download of ``name`` to ``dest`` must have: ``pins[name]`` when pinned,
    else the hash recorded at its first download (:func:`record_path`), else None."""
    if name in pins:
        return pins[name].lower()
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
    mismatch_hint: str,
    offline_hint: str,
    log: Callable[[str], None] = LOGGER.info,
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
