"""File formats of the pipeline, in one place; every write goes to a temp file, then is renamed.

Nothing half-written is ever left under a final name: a crash mid-write leaves at most a
``.tmp-*`` file beside the target, which :func:`atomic_path` removes on failure.
"""

from __future__ import annotations

import contextlib
import errno
import gzip
import hashlib
import json
import os
import re
import shutil
import tempfile
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from flynn.errors import FlynnError, InputError, OutputError

# NumPy, pandas, Arrow and SciPy are imported by the functions that use them: every job
# imports this module (sidecars, atomic writes), and a job that writes no table should not pay
# for them at start-up.
if TYPE_CHECKING:
    import numpy as np
    import pandas as pd
    import pyarrow as pa
    import scipy.sparse as sp

CONNECTOME_FORMAT_VERSION = 1

# Every output's provenance sidecar is <file>.prov.json (flynn.provenance writes them); read
# here too, to name the rule that rebuilds a file that cannot be read.
SIDECAR_SUFFIX = ".prov.json"

# mkstemp creates files 0600; final files get the usual umask-based mode instead.
_UMASK = os.umask(0)
os.umask(_UMASK)


# How a full disk (or quota) shows: the errno of Python's own writes, the text of Arrow's, or
# NumPy's short write ("50000 requested and 8176 written", no errno).
_NO_SPACE_ERRNOS = {errno.ENOSPC, errno.EDQUOT}
_NO_SPACE_TEXT = re.compile(r"no space left on device|\d+ requested and \d+ written", re.I)


def is_no_space(error: BaseException | None) -> bool:
    """Whether ``error`` is a write that failed for want of disk space, or an error raised
    while handling one (matplotlib's PDF writer, say, fails again in zlib as it closes the
    stream the full disk cut off)."""
    seen = 0
    while error is not None and seen < 16:
        if isinstance(error, OSError) and (
            error.errno in _NO_SPACE_ERRNOS or bool(_NO_SPACE_TEXT.search(str(error)))
        ):
            return True
        error = error.__cause__ or error.__context__
        seen += 1
    return False


def human_bytes(count: float) -> str:
    """1536 -> "1.5 KiB"."""
    for unit in ("B", "KiB", "MiB", "GiB"):
        if abs(count) < 1024 or unit == "GiB":
            return f"{count:.0f} {unit}" if unit == "B" else f"{count:.1f} {unit}"
        count /= 1024
    raise AssertionError("unreachable")


def free_bytes(folder: str | Path) -> int | None:
    """The bytes free to this user on ``folder``'s disk (None where it cannot be asked)."""
    try:
        return shutil.disk_usage(folder).free
    except OSError:
        return None


def no_space_error(target: str | Path) -> OutputError:
    """The one line for ``target`` not written on a full disk, with the space left there."""
    folder = Path(target).parent
    free = free_bytes(folder)
    shown = "unknown" if free is None else human_bytes(free)
    return OutputError(f"{target}: not written, no space left on device ({shown} free in {folder})")


@contextlib.contextmanager
def atomic_path(target: str | Path) -> Iterator[Path]:
    """Yield a temp path beside ``target``; rename it onto ``target`` only if the block succeeds.

    A write that fails on a full disk is an OutputError naming ``target`` and the space left.
    """
    target = Path(target)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        handle, temp_name = tempfile.mkstemp(prefix=f".tmp-{target.name}.", dir=target.parent)
    except OSError as error:
        raise (no_space_error(target) if is_no_space(error) else error) from error
    os.close(handle)
    temp = Path(temp_name)
    try:
        yield temp
        os.chmod(temp, 0o666 & ~_UMASK)
        os.replace(temp, target)
    except Exception as error:
        if is_no_space(error) and not isinstance(error, OutputError):
            raise no_space_error(target) from error
        raise
    finally:
        temp.unlink(missing_ok=True)


def leftover_temps(target: str | Path) -> list[Path]:
    """The temp files a killed write of ``target`` left beside it (:func:`atomic_path`'s
    ``.tmp-<name>.*``, and what a writer staged from one)."""
    target = Path(target)
    return sorted(target.parent.glob(f".tmp-{glob_escape(target.name)}.*"))


def glob_escape(name: str) -> str:
    """``name`` with the characters glob reads as patterns taken literally."""
    return "".join(f"[{c}]" if c in "*?[" else c for c in name)


def write_bytes(target: str | Path, data: bytes) -> None:
    """Write ``data`` atomically, flushed to the disk before the rename (a full disk shows on
    the write, not later)."""
    with atomic_path(target) as temp, open(temp, "wb") as stream:
        stream.write(data)
        stream.flush()
        os.fsync(stream.fileno())


def rebuild_hint(path: str | Path) -> str:
    """How to make ``path`` again: the rule its provenance sidecar names, and the command."""
    try:
        record = json.loads(Path(f"{path}{SIDECAR_SUFFIX}").read_text(encoding="utf-8"))
        rule = record.get("rule") if isinstance(record, dict) else None
    except (OSError, ValueError):
        rule = None
    made = f"rule {rule} made it" if rule else "no provenance sidecar names the rule that made it"
    options = _run_options(Path(path))
    if options is None:
        return (
            f"{made}; rebuild it with: snakemake --cores 2 --force {path} "
            "(with the run's --configfile options)"
        )
    return f"{made}; rebuild it with: snakemake --cores 2 --force {path}{options}"


def _run_options(path: Path) -> str | None:
    """The ``--configfile`` and ``--config`` options of the run whose folder holds ``path``,
    as the folder's stamp recorded them when the run started (flynn.variants), as they are
    typed; None where no folder above ``path`` has a readable stamp."""
    from flynn.layout import FOLDER_STAMP

    for folder in path.parents:
        stamp = folder / FOLDER_STAMP
        if not stamp.is_file():
            continue
        try:
            record = read_json(stamp)
        except (OSError, ValueError, InputError):
            return None
        options = ""
        if record.get("configfiles"):
            options += " --configfile " + " ".join(map(str, record["configfiles"]))
        if record.get("run"):  # a named run, however it was named (an overlay or --config)
            options += f" --config run={record['run']}"
        return options
    return None


@contextlib.contextmanager
def reading(path: str | Path, what: str) -> Iterator[None]:
    """Turn a failure to read ``path`` inside the block (truncated, corrupt, the wrong format)
    into one InputError: the file, what it should be, and the rule and command that rebuild
    it. A FlynnError raised inside passes unchanged; so does MemoryError."""
    try:
        yield
    except (FlynnError, MemoryError):
        raise
    except FileNotFoundError as error:
        raise InputError(f"{path}: file not found ({rebuild_hint(path)})") from error
    except Exception as error:  # whatever the reader raised, the user needs the file's name
        raise InputError(
            f"{path}: not a readable {what} ({type(error).__name__}: {_first_line(error)}); "
            f"{rebuild_hint(path)}"
        ) from error


def write_text(target: str | Path, text: str) -> None:
    """Write UTF-8 text atomically."""
    with atomic_path(target) as temp:
        temp.write_text(text, encoding="utf-8")


def write_json(target: str | Path, data: Any) -> None:
    """Write indented, key-sorted JSON atomically (stable bytes for the same content)."""
    write_text(target, json.dumps(data, indent=2, sort_keys=True, allow_nan=False) + "\n")


def read_json(path: str | Path) -> Any:
    """Read a JSON file; one-line error naming it when it is missing or malformed."""
    path = Path(path)
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError as error:
        raise InputError(f"{path}: file not found") from error
    except json.JSONDecodeError as error:
        raise InputError(f"{path}: not valid JSON ({error.msg} at line {error.lineno})") from error


def write_parquet(target: str | Path, frame: pd.DataFrame) -> None:
    """Write a DataFrame to parquet atomically (no index column)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pandas(frame, preserve_index=False)
    with atomic_path(target) as temp:
        pq.write_table(table, temp)


def read_parquet(path: str | Path, what: str = "parquet file", **options: Any) -> pd.DataFrame:
    """``pd.read_parquet(path, **options)``; a file that cannot be read is one line naming it
    and the rule that rebuilds it (:func:`reading`)."""
    import pandas as pd

    with reading(path, what):
        return pd.read_parquet(path, **options)


def write_npy(target: str | Path, array: np.ndarray) -> None:
    """Write one array as .npy atomically (memory-mappable on reading)."""
    import numpy as np

    with atomic_path(target) as temp, open(temp, "wb") as stream:
        np.save(stream, np.ascontiguousarray(array), allow_pickle=False)


def sha256_file(path: str | Path, chunk_bytes: int = 1 << 20) -> str:
    """Hex sha256 of a file's bytes."""
    digest = hashlib.sha256()
    with open(path, "rb") as stream:
        while block := stream.read(chunk_bytes):
            digest.update(block)
    return digest.hexdigest()


def write_csv_gz(target: str | Path, table: pa.Table, rows_per_block: int = 1 << 20) -> None:
    """Write an Arrow table as gzip CSV with a header row, atomically and byte-reproducibly.

    Unquoted, like the Codex dumps (no value written here holds a comma or quote). gzip level
    1 with no name and mtime 0 in the header: these files are regenerated, not archived (level
    9 is 6x slower), and the same table must give the same bytes.
    """
    import pyarrow as pa
    import pyarrow.csv as pa_csv

    with (
        atomic_path(target) as temp,
        open(temp, "wb") as raw,
        gzip.GzipFile(filename="", fileobj=raw, mode="wb", compresslevel=1, mtime=0) as sink,
    ):
        # Arrow always quotes header names; the Codex files do not.
        sink.write((",".join(table.column_names) + "\n").encode("utf-8"))
        options = pa_csv.WriteOptions(include_header=False, quoting_style="none")
        for start in range(0, table.num_rows, rows_per_block):
            block = pa.BufferOutputStream()
            pa_csv.write_csv(table.slice(start, rows_per_block), block, write_options=options)
            sink.write(memoryview(block.getvalue()))


def read_csv_table(
    path: str | Path,
    *,
    required: Mapping[str, pa.DataType],
    optional: Mapping[str, pa.DataType] | None = None,
    expected_meaning: Mapping[str, str] | None = None,
) -> pa.Table:
    """Read a (gzip) CSV, checking its header and column types; one-line errors name file+column.

    ``required`` columns must be present; ``optional`` ones are read when present. Only the
    named columns are read. ``expected_meaning`` words the type error per column.
    """
    import pyarrow as pa
    import pyarrow.csv as pa_csv

    path = Path(path)
    optional = dict(optional or {})
    meaning = dict(expected_meaning or {})
    if not path.is_file():
        raise InputError(f"{path}: file not found")
    if path.stat().st_size == 0:
        raise InputError(f"{path}: file is empty (expected a CSV header and rows)")
    try:
        header = pa_csv.open_csv(
            str(path), read_options=pa_csv.ReadOptions(block_size=1 << 16)
        ).schema.names
    except pa.ArrowInvalid as error:
        raise InputError(f"{path}: file is empty or not CSV ({_first_line(error)})") from error
    except (OSError, EOFError) as error:
        raise InputError(f"{path}: cannot be read as (gzip) CSV ({_first_line(error)})") from error
    missing = [name for name in required if name not in header]
    if missing:
        raise InputError(
            f"{path}: missing column {', '.join(missing)} (header is: {','.join(header)})"
        )
    wanted = {**required, **{k: v for k, v in optional.items() if k in header}}
    convert = pa_csv.ConvertOptions(
        column_types=wanted, include_columns=list(wanted), strings_can_be_null=True
    )
    try:
        table = pa_csv.read_csv(str(path), convert_options=convert)
    except pa.ArrowInvalid as error:
        text = _first_line(error)
        # Arrow names the column by its position in the file: "In CSV column #3: ...".
        match = re.search(r"CSV column #(\d+)", text)
        column = header[int(match.group(1))] if match and int(match.group(1)) < len(header) else "?"
        expectation = meaning.get(column, f"{wanted.get(column, 'a valid value')}")
        raise InputError(f"{path}: column {column}: expected {expectation} ({text})") from error
    if table.num_rows == 0:
        raise InputError(f"{path}: file is empty (header only, no rows)")
    return table


def _first_line(error: BaseException) -> str:
    text = str(error).strip().splitlines()
    return text[0] if text else type(error).__name__


@dataclass(frozen=True)
class Connectome:
    """A prepared wiring: the files of ``results/connectome/{wiring}/`` in memory.

    ``syn_count`` and ``weight`` are CSR matrices of shape (n, n), rows = post, cols = pre,
    so that the recurrent input is ``weight @ h`` with h of shape (n,).
    """

    neurons: pd.DataFrame
    syn_count: sp.csr_matrix
    weight: sp.csr_matrix
    ports: pd.DataFrame
    stats: dict[str, Any]

    @property
    def n_neurons(self) -> int:
        return int(self.syn_count.shape[0])

    def population(self, name: str) -> np.ndarray:
        """Neuron indices (int64) of one port population, in file order."""
        import numpy as np

        rows = self.ports[self.ports["population"] == name]
        if rows.empty:
            raise KeyError(f"no port population {name!r}")
        return rows["idx"].to_numpy(dtype=np.int64)


CONNECTOME_FILES: Sequence[str] = ("neurons.parquet", "weights.npz", "ports.parquet", "stats.json")


def write_weights(
    target: str | Path, syn_count: sp.csr_matrix, scale: float, **meta: float
) -> None:
    """Write the CSR weight matrix (post x pre): synapse counts and the scaled float32 weights."""
    import numpy as np

    csr = syn_count.tocsr()
    csr.sort_indices()
    weight = (csr.data.astype(np.float64) * scale).astype(np.float32)
    with atomic_path(target) as temp, open(temp, "wb") as stream:
        np.savez(
            stream,
            format_version=np.int64(CONNECTOME_FORMAT_VERSION),
            shape=np.asarray(csr.shape, dtype=np.int64),
            indptr=csr.indptr.astype(np.int64),
            indices=csr.indices.astype(np.int32),
            syn_count=csr.data.astype(np.int32),
            weight=weight,
            scale=np.float64(scale),
            **{key: np.float64(value) for key, value in meta.items()},
        )


def read_weights(path: str | Path) -> tuple[sp.csr_matrix, sp.csr_matrix, dict[str, float]]:
    """Read ``weights.npz``: (syn_count CSR int32, weight CSR float32, scalar metadata)."""
    import numpy as np
    import scipy.sparse as sp

    path = Path(path)
    with reading(path, "weights archive (npz)"), np.load(path, allow_pickle=False) as archive:
        arrays = {key: archive[key] for key in archive.files}
    needed = ["shape", "indptr", "indices", "syn_count", "weight"]
    missing = [key for key in needed if key not in arrays]
    if missing:
        raise InputError(f"{path}: missing array {', '.join(missing)}")
    shape = tuple(int(v) for v in arrays["shape"])
    structure = (arrays["indices"], arrays["indptr"])
    syn = sp.csr_matrix((arrays["syn_count"], *structure), shape=shape)
    weight = sp.csr_matrix((arrays["weight"], *structure), shape=shape)
    meta = {k: float(v) for k, v in arrays.items() if k not in needed and np.ndim(v) == 0}
    return syn, weight, meta


def write_connectome(
    folder: str | Path,
    *,
    neurons: pd.DataFrame,
    syn_count: sp.csr_matrix,
    scale: float,
    ports: pd.DataFrame,
    stats: Mapping[str, Any],
    weight_meta: Mapping[str, float] | None = None,
) -> list[Path]:
    """Write the four files of a prepared wiring into ``folder``; returns their paths."""
    folder = Path(folder)
    paths = [folder / name for name in CONNECTOME_FILES]
    write_parquet(paths[0], neurons)
    write_weights(paths[1], syn_count, scale, **dict(weight_meta or {}))
    write_parquet(paths[2], ports)
    write_json(paths[3], dict(stats))
    return paths


def read_connectome(folder: str | Path) -> Connectome:
    """Read a prepared wiring folder written by :func:`write_connectome`."""
    folder = Path(folder)
    for name in CONNECTOME_FILES:
        if not (folder / name).is_file():
            raise InputError(f"{folder / name}: file not found (run prepare_connectome first)")
    syn, weight, _ = read_weights(folder / "weights.npz")
    return Connectome(
        neurons=read_parquet(folder / "neurons.parquet", "neuron table (parquet)"),
        syn_count=syn,
        weight=weight,
        ports=read_parquet(folder / "ports.parquet", "port table (parquet)"),
        stats=read_json(folder / "stats.json"),
    )
