import gzip
import os
import subprocess
import sys

import numpy as np
import pandas as pd
import pyarrow as pa
import pytest
import scipy.sparse as sp

from flynn import io
from flynn.errors import InputError, OutputError


def test_atomic_path_leaves_nothing_on_failure(tmp_path):
    target = tmp_path / "out.json"
    with pytest.raises(RuntimeError), io.atomic_path(target) as temp:
        temp.write_text("half")
        raise RuntimeError("crash")
    assert list(tmp_path.iterdir()) == []


def test_atomic_path_keeps_old_file_until_success(tmp_path):
    target = tmp_path / "out.txt"
    target.write_text("old")
    with pytest.raises(RuntimeError), io.atomic_path(target) as temp:
        temp.write_text("new")
        raise RuntimeError
    assert target.read_text() == "old"
    io.write_text(target, "new")
    assert target.read_text() == "new"
    # The mode open() would give under the umask, not mkstemp's 0600.
    assert oct(target.stat().st_mode & 0o777) == oct(0o666 & ~_process_umask())


def _process_umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@pytest.mark.parametrize("umask", [0o022, 0o027], ids=oct)
def test_final_files_follow_the_umask_not_mkstemp(tmp_path, umask):
    # A fresh interpreter with a known umask, set before flynn.io reads it at import (as in a
    # job): the expectation never depends on the umask the tests run under, and neither value
    # gives mkstemp's 0600.
    target = tmp_path / "out.txt"
    script = (
        f"import os; os.umask({umask}); from flynn import io; io.write_text({str(target)!r}, '')"
    )
    subprocess.run([sys.executable, "-c", script], check=True)
    assert oct(target.stat().st_mode & 0o777) == oct(0o666 & ~umask)


def test_csv_gz_is_unquoted_and_byte_reproducible(tmp_path):
    table = pa.table({"root_id": [720575940600000001, 2], "type": ["L1", "JO-CA"]})
    io.write_csv_gz(tmp_path / "a.csv.gz", table)
    io.write_csv_gz(tmp_path / "b.csv.gz", table)
    assert (tmp_path / "a.csv.gz").read_bytes() == (tmp_path / "b.csv.gz").read_bytes()
    text = gzip.decompress((tmp_path / "a.csv.gz").read_bytes()).decode()
    assert text == "root_id,type\n720575940600000001,L1\n2,JO-CA\n"


def test_read_csv_table_checks_header_and_types(tmp_path):
    path = tmp_path / "t.csv.gz"
    path.write_bytes(gzip.compress(b"a,b\n1,x\n2,y\n"))
    table = io.read_csv_table(path, required={"a": pa.int64()}, optional={"zz": pa.string()})
    assert table.column_names == ["a"]
    with pytest.raises(InputError, match=r"t.csv.gz: missing column c \(header is: a,b\)"):
        io.read_csv_table(path, required={"c": pa.int64()})
    with pytest.raises(InputError, match=r"t\.csv\.gz: column b: expected numbers"):
        io.read_csv_table(path, required={"b": pa.int64()}, expected_meaning={"b": "numbers"})


@pytest.mark.parametrize(
    "content",
    [b"", gzip.compress(b"", mtime=0), gzip.compress(b"a,b\n", mtime=0)],
    ids=["empty", "empty-gzip", "header-only-gzip"],
)
def test_read_csv_table_rejects_empty_files(tmp_path, content):
    path = tmp_path / "empty.csv.gz"
    path.write_bytes(content)
    with pytest.raises(InputError, match=r"empty\.csv\.gz: .*empty"):
        io.read_csv_table(path, required={"a": pa.int64()})


def test_connectome_round_trip(tmp_path):
    syn = sp.csr_matrix(np.array([[0, 5, 0], [7, 0, 9], [0, 0, 0]]))
    neurons = pd.DataFrame({"idx": [0, 1, 2], "root_id": [10, 11, 12]})
    ports = pd.DataFrame(
        {
            "population": ["jo", "jo", "descending"],
            "idx": [0, 1, 2],
            "root_id": [10, 11, 12],
            "x": np.nan,
            "y": np.nan,
        }
    )
    io.write_connectome(
        tmp_path,
        neurons=neurons,
        syn_count=syn,
        scale=0.5,
        ports=ports,
        stats={"neurons": 3},
        weight_meta={"spectral_radius_counts": 2.0},
    )
    loaded = io.read_connectome(tmp_path)
    assert loaded.n_neurons == 3
    np.testing.assert_array_equal(loaded.syn_count.toarray(), syn.toarray())
    np.testing.assert_allclose(loaded.weight.toarray(), 0.5 * syn.toarray())
    assert loaded.weight.dtype == np.float32
    np.testing.assert_array_equal(loaded.population("jo"), [0, 1])
    with pytest.raises(KeyError):
        loaded.population("nope")
    _, _, meta = io.read_weights(tmp_path / "weights.npz")
    assert meta["scale"] == 0.5 and meta["spectral_radius_counts"] == 2.0


def test_read_connectome_names_the_missing_file(tmp_path):
    with pytest.raises(InputError, match=r"neurons\.parquet: file not found"):
        io.read_connectome(tmp_path)


def _full_disk_line(target):
    """The start and the end of the line a write on the full ``target`` folder gives."""
    return f"{target}: not written, no space left on device (", f" free in {target.parent})"


@pytest.mark.parametrize("kind", ["parquet", "bytes", "npy", "json"])
def test_a_write_on_a_full_disk_names_the_file_and_the_space_left(full_disk, kind):
    rng = np.random.default_rng(0)  # random bytes: nothing compresses them under 64 KiB
    target = full_disk / f"out.{kind}"
    writers = {
        "parquet": lambda: io.write_parquet(target, pd.DataFrame({"x": rng.random(50_000)})),
        "bytes": lambda: io.write_bytes(target, rng.bytes(200_000)),
        "npy": lambda: io.write_npy(target, rng.random(50_000)),
        "json": lambda: io.write_json(target, {"x": rng.random(20_000).tolist()}),
    }
    with pytest.raises(OutputError) as error:
        writers[kind]()
    start, end = _full_disk_line(target)
    assert str(error.value).startswith(start) and str(error.value).endswith(end)
    assert " KiB free" in str(error.value) or " B free" in str(error.value)
    assert list(full_disk.iterdir()) == []  # no half-written file, under any name


def test_a_checkpoint_on_a_full_disk_is_one_line_not_torchs_iostream_error(full_disk):
    import torch

    from flynn.dagger import train

    checkpoint = {"state_dict": {"w": torch.arange(40_000, dtype=torch.float32)}}
    target = full_disk / "checkpoint.pt"
    with pytest.raises(OutputError, match=r"checkpoint\.pt: not written, no space left on device"):
        train.write_checkpoint(target, checkpoint)
    assert list(full_disk.iterdir()) == []


def test_a_broken_binary_input_names_itself_and_the_rule_that_rebuilds_it(tmp_path):
    path = tmp_path / "shard0.parquet"
    io.write_parquet(path, pd.DataFrame({"x": np.arange(1000.0)}))
    path.write_bytes(path.read_bytes()[:300])
    (tmp_path / "shard0.parquet.prov.json").write_text('{"rule": "evaluate_policy"}')
    with pytest.raises(InputError) as error:
        io.read_parquet(path, "table of episodes (parquet)")
    text = str(error.value)
    assert text.startswith(f"{path}: not a readable table of episodes (parquet) (")
    assert text.endswith(
        f"rule evaluate_policy made it; rebuild it with: snakemake --cores 2 --force {path} "
        "(with the run's --configfile options)"
    )
    assert "\n" not in text
    weights = tmp_path / "weights.npz"
    weights.write_bytes(b"PK\x03\x04 not a whole archive")
    with pytest.raises(InputError, match=r"weights\.npz: not a readable weights archive \(npz\)"):
        io.read_weights(weights)
    assert "no provenance sidecar names the rule that made it" in io.rebuild_hint(weights)


@pytest.mark.parametrize("suffix", ["pdf", "png", "mp4", "gif"])
def test_a_figure_or_film_on_a_full_disk_is_the_same_one_line(full_disk, suffix):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from flynn.analysis.figures import save_figure
    from flynn.env.video import write_video

    rng = np.random.default_rng(0)
    target = full_disk / f"out.{suffix}"
    with pytest.raises(OutputError) as error:
        if suffix in ("pdf", "png"):
            figure, axes = plt.subplots(figsize=(8, 8))
            axes.imshow(rng.random((400, 400)))
            save_figure(figure, target)
        else:
            frames = [rng.integers(0, 255, (240, 320, 3), dtype=np.uint8) for _ in range(8)]
            write_video(target, frames, 10)
    assert str(error.value).startswith(f"{target}: not written, no space left on device (")
    assert list(full_disk.iterdir()) == []


def test_an_error_raised_while_handling_a_full_disk_is_the_full_disk(tmp_path):
    import zlib

    target = tmp_path / "figure.pdf"
    full = r"figure\.pdf: not written, no space left on device"
    with pytest.raises(OutputError, match=full), io.atomic_path(target):
        try:
            raise OSError(28, "No space left on device")
        except OSError:
            # What matplotlib's PDF writer raises as it closes the stream cut off.
            raise zlib.error("Error -2 while flushing: inconsistent stream state") from None
    assert list(tmp_path.iterdir()) == []
    assert not io.is_no_space(ValueError("unrelated"))
