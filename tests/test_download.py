"""The verified downloader against a local HTTP server: resume, retries, hash checks, and
nothing left behind on failure."""

import hashlib
import time

import pytest

from flynn import download
from flynn.errors import DownloadError

PAYLOAD = bytes(range(256)) * 4000  # ~1 MB, several read chunks
MISMATCH_HINT = "ask the data's owner"
OFFLINE_HINT = "use a local copy"


def sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def fetch(url, dest, **kwargs):
    kwargs.setdefault("backoff_s", 0.0)
    kwargs.setdefault("timeout_s", 5.0)
    lines = []
    digest = download.download(
        url,
        dest,
        log=lines.append,
        chunk_bytes=1 << 16,
        mismatch_hint=MISMATCH_HINT,
        offline_hint=OFFLINE_HINT,
        **kwargs,
    )
    return digest, lines


def test_good_download_is_verified_and_renamed(http_server, tmp_path):
    base, state = http_server
    state.files["classification.csv.gz"] = PAYLOAD
    dest = tmp_path / "classification.csv.gz"
    digest, lines = fetch(base + "classification.csv.gz", dest, sha256=sha(PAYLOAD))
    assert digest == sha(PAYLOAD)
    assert dest.read_bytes() == PAYLOAD
    assert not (tmp_path / "classification.csv.gz.part").exists()
    assert any("MB" in line and "100 %" in line for line in lines)


def test_checksum_mismatch_leaves_nothing(http_server, tmp_path):
    base, state = http_server
    state.files["x.csv.gz"] = PAYLOAD
    dest = tmp_path / "x.csv.gz"
    with pytest.raises(DownloadError, match=r"x.csv.gz: sha256 mismatch \(expected 0{64}") as error:
        fetch(base + "x.csv.gz", dest, sha256="0" * 64)
    assert str(error.value).endswith(MISMATCH_HINT)
    assert list(tmp_path.iterdir()) == []


def test_interrupted_download_resumes_with_range(http_server, tmp_path):
    base, state = http_server
    state.files["big.csv.gz"] = PAYLOAD
    state.cut_after["big.csv.gz"] = 300_000
    dest = tmp_path / "big.csv.gz"
    digest, lines = fetch(base + "big.csv.gz", dest, sha256=sha(PAYLOAD), retries=2)
    assert digest == sha(PAYLOAD) and dest.read_bytes() == PAYLOAD
    assert state.requests[0] == ("big.csv.gz", None)
    assert state.requests[1] == ("big.csv.gz", "bytes=300000-")
    assert any("resuming at byte 300000" in line for line in lines)


def test_leftover_part_file_is_continued(http_server, tmp_path):
    base, state = http_server
    state.files["f.gz"] = PAYLOAD
    (tmp_path / "f.gz.part").write_bytes(PAYLOAD[:1234])
    digest, _ = fetch(base + "f.gz", tmp_path / "f.gz", sha256=sha(PAYLOAD))
    assert digest == sha(PAYLOAD)
    assert state.requests == [("f.gz", "bytes=1234-")]


def test_transient_server_errors_are_retried(http_server, tmp_path):
    base, state = http_server
    state.files["f.gz"] = PAYLOAD
    state.fail_with["f.gz"] = [503, 502]
    digest, lines = fetch(base + "f.gz", tmp_path / "f.gz", retries=3)
    assert digest == sha(PAYLOAD)
    assert len(state.requests) == 3
    assert sum("retry" in line for line in lines) == 2


def test_gives_up_after_the_configured_retries(http_server, tmp_path):
    base, state = http_server
    state.files["f.gz"] = PAYLOAD
    state.fail_with["f.gz"] = [503] * 5
    with pytest.raises(DownloadError, match="gave up after 2 retries"):
        fetch(base + "f.gz", tmp_path / "f.gz", retries=2)


def test_404_fails_at_once_and_leaves_nothing(http_server, tmp_path):
    base, state = http_server
    with pytest.raises(DownloadError, match=r"missing.csv.gz: HTTP 404"):
        fetch(base + "missing.csv.gz", tmp_path / "missing.csv.gz", retries=5)
    assert len(state.requests) == 1
    assert list(tmp_path.iterdir()) == []


def test_no_server_fails_at_once_with_the_offline_hint(closed_port_url, tmp_path):
    started = time.monotonic()
    with pytest.raises(DownloadError) as error:
        fetch(closed_port_url + "connections.csv.gz", tmp_path / "c.gz", retries=5, backoff_s=1.0)
    assert time.monotonic() - started < 2.0  # no retry back-off
    message = str(error.value)
    assert closed_port_url + "connections.csv.gz" in message
    assert message.endswith(OFFLINE_HINT) and "\n" not in message


def test_a_pin_wins_over_the_record_and_a_record_over_nothing(tmp_path):
    dest = tmp_path / "f.gz"
    assert download.pinned_or_recorded("f.gz", dest, {}) is None
    record = download.write_record(dest, "ab" * 32)
    assert record == download.record_path(dest) == tmp_path / "f.gz.sha256"
    assert record.read_text() == f"{'ab' * 32}  f.gz\n"  # the sha256sum format
    assert download.pinned_or_recorded("f.gz", dest, {}) == "ab" * 32
    assert download.pinned_or_recorded("f.gz", dest, {"f.gz": "CD" * 32}) == "cd" * 32
