import gzip
import hashlib
import time

import pytest

from flynn.connectome import flywire
from flynn.errors import DownloadError

PAYLOAD = bytes(range(256)) * 4000  # ~1 MB, several read chunks


def sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def test_no_server_fails_at_once_and_suggests_synthetic(closed_port_url, tmp_path):
    started = time.monotonic()
    with pytest.raises(DownloadError) as error:
        flywire.fetch_codex_file(
            "connections.csv.gz", tmp_path / "c.gz", base_url=closed_port_url, backoff_s=1.0
        )
    assert time.monotonic() - started < 2.0  # no retry back-off
    message = str(error.value)
    assert closed_port_url + "connections.csv.gz" in message
    assert "connectome.source: synthetic" in message and "\n" not in message


def test_a_pinned_file_is_verified_against_the_packages_pin(http_server, tmp_path, monkeypatch):
    base, state = http_server
    state.files["neurons.csv.gz"] = PAYLOAD
    monkeypatch.setitem(flywire.PINNED_SHA256, "neurons.csv.gz", sha(PAYLOAD))
    result = flywire.fetch_codex_file("neurons.csv.gz", tmp_path / "n.gz", base_url=base)
    assert result == {
        "url": base + "neurons.csv.gz",
        "sha256": sha(PAYLOAD),
        "pinned": True,
        "recorded": False,
    }
    monkeypatch.setitem(flywire.PINNED_SHA256, "neurons.csv.gz", "0" * 64)
    with pytest.raises(DownloadError, match=r"update connectome\.flywire\.sha256"):
        flywire.fetch_codex_file("neurons.csv.gz", tmp_path / "again.gz", base_url=base)
    assert not (tmp_path / "again.gz").exists()


def _column_table(rows: int = 3000) -> bytes:
    """A column_assignment.csv.gz in the Codex format (large enough to span read chunks)."""
    lines = ["root_id,hemisphere,type,column_id,x,y,p,q"]
    lines += [f"{720575940600000000 + k},right,L1,{k},{k % 30},{k // 30},0,0" for k in range(rows)]
    return gzip.compress(("\n".join(lines) + "\n").encode(), mtime=0)


COLUMNS = "column_assignment.csv.gz"


def test_unpinned_file_records_then_enforces_its_first_hash(http_server, tmp_path):
    base, state = http_server
    table = _column_table()
    state.files[COLUMNS] = table
    dest = tmp_path / COLUMNS
    result = flywire.fetch_codex_file(COLUMNS, dest, base_url=base, backoff_s=0)
    assert result["recorded"] and not result["pinned"]
    assert flywire.record_path(dest).read_text() == f"{sha(table)}  {COLUMNS}\n"
    dest.unlink()
    state.files[COLUMNS] = _column_table(2999)  # the server's file changed
    with pytest.raises(DownloadError, match="sha256 mismatch") as error:
        flywire.fetch_codex_file(COLUMNS, dest, base_url=base, backoff_s=0)
    message = str(error.value)
    assert f"delete {flywire.record_path(dest)}" in message and "\n" not in message
    assert not dest.exists()


@pytest.mark.parametrize(
    ("payload", "problem"),
    [
        (lambda table: table[: len(table) // 2], "not a whole gzip file"),
        (lambda table: table[:-4], "not a whole gzip file"),  # the length trailer cut off
        (lambda _: b"<html>quota exceeded</html>", "not a whole gzip file"),
        (lambda _: gzip.compress(b"root_id,primary_type\n1,L1\n"), "header 'root_id,primary_type'"),
        (lambda _: gzip.compress(b"root_id,hemisphere,type,column_id,x,y,p,q\n"), "no rows"),
    ],
)
def test_a_bad_unpinned_download_is_deleted_and_no_hash_recorded(
    http_server, tmp_path, payload, problem
):
    base, state = http_server
    good = _column_table()
    state.files[COLUMNS] = payload(good)
    dest = tmp_path / COLUMNS
    with pytest.raises(DownloadError, match=problem) as error:
        flywire.fetch_codex_file(COLUMNS, dest, base_url=base, backoff_s=0)
    assert "no hash recorded" in str(error.value) and "\n" not in str(error.value)
    assert not dest.exists() and not flywire.record_path(dest).exists()
    assert not dest.with_name(dest.name + ".part").exists()
    state.files[COLUMNS] = good  # the correct file is accepted afterwards
    assert flywire.fetch_codex_file(COLUMNS, dest, base_url=base, backoff_s=0)["recorded"]


def test_package_pins_and_config_overrides(tmp_path):
    pin = flywire.expected_sha256("connections.csv.gz", tmp_path / "c", {})
    assert pin == "d49dd692e59e153aa3c83f5257bfc0eff51247b86d7bb183386c6d1622c70fc9"
    assert (
        flywire.expected_sha256(
            "connections.csv.gz", tmp_path / "c", {"connections.csv.gz": "AB" * 32}
        )
        == "ab" * 32
    )
    assert flywire.expected_sha256("column_assignment.csv.gz", tmp_path / "c", {}) is None


def test_required_files_follow_the_connections_choice():
    assert flywire.required_files("connections_princeton.csv.gz") == (
        "connections_princeton.csv.gz",
        "classification.csv.gz",
        "consolidated_cell_types.csv.gz",
        "column_assignment.csv.gz",
    )
