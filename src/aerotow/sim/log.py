"""Run logs that survive interrupts and kills: blocks of rows appended to an Arrow IPC stream
(``log.partial.arrows``), each written through to the operating system as it is appended, then
turned into ``log.parquet`` (zstd, one row group per block, written to a temporary file and
renamed) when the run closes its log.

A run killed outright (SIGKILL, power cut of the process) leaves the stream: every block written
before the kill is a complete IPC message, and ``read_log`` recovers them (a torn last message is
dropped). Ctrl-C and SIGTERM close the log normally, so ``log.parquet`` holds every row.

A block is a few hundred rows (seconds of simulated time); writing one costs well under a
millisecond (no compression in the stream), so the stepping is not slowed and no thread is needed.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np
import pyarrow as pa

LOG = "log.parquet"
STREAM = "log.partial.arrows"


class RunLog:
    """Blocks of rows (k, len(columns)) of float64 columns; ``close`` writes ``log.parquet``."""

    def __init__(self, folder: str | Path, columns: list[str]):
        self.folder = Path(folder)
        self.path = self.folder / LOG
        self.stream_path = self.folder / STREAM
        self.folder.mkdir(parents=True, exist_ok=True)
        self.columns = columns
        self._schema = pa.schema([(c, pa.float64()) for c in columns])
        self._sink = pa.OSFile(str(self.stream_path), "wb")
        self._writer = pa.ipc.new_stream(self._sink, self._schema)
        self.count = 0

    def append_block(self, block: np.ndarray) -> None:
        """Append rows, (k, ncols); written through before this returns."""
        block = np.asarray(block, dtype=float)
        if block.ndim != 2 or block.shape[1] != len(self.columns):
            raise ValueError(f"block of shape {block.shape}: needs (k, {len(self.columns)})")
        # one contiguous row per column, wrapped without a copy (pa.array would look for pandas
        # first, an import of a quarter of a second inside the run)
        cols = np.ascontiguousarray(block.T)
        k = block.shape[0]
        arrays = [pa.Array.from_buffers(pa.float64(), k, [None, pa.py_buffer(c)]) for c in cols]
        batch = pa.RecordBatch.from_arrays(arrays, schema=self._schema)
        self._writer.write_batch(batch)
        self.count += block.shape[0]

    def close(self) -> Path:
        """End the stream, write ``log.parquet`` from it (atomically) and remove the stream."""
        self._writer.close()
        self._sink.close()
        write_parquet(self.path, read_stream(self.stream_path)[1], self._schema)
        self.stream_path.unlink()
        return self.path


def read_stream(path: Path) -> tuple[pa.Schema | None, list[pa.RecordBatch]]:
    """The schema and every complete block of an IPC stream, also of one cut off by a kill
    (schema None: killed before even the schema was written through)."""
    batches: list[pa.RecordBatch] = []
    try:
        reader = pa.ipc.open_stream(pa.memory_map(str(path)))
    except (pa.ArrowInvalid, OSError):
        return None, batches
    while True:
        try:
            batches.append(reader.read_next_batch())
        except StopIteration:
            break
        except (pa.ArrowInvalid, OSError):
            break  # a torn last message: the rows before it are complete
    return reader.schema, batches


def write_parquet(path: Path, batches: list[pa.RecordBatch], schema: pa.Schema | None = None):
    """Batches to a Parquet file (one row group each), through a temporary file and a rename."""
    import pyarrow.parquet as pq

    schema = batches[0].schema if batches else schema
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        with pq.ParquetWriter(tmp, schema, compression="zstd") as writer:
            for b in batches:
                writer.write_table(pa.Table.from_batches([b], schema=schema))
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def read_log(folder: str | Path) -> tuple[pa.Table, bool]:
    """The log of a run folder and whether it is complete: ``log.parquet``, or, for a run that
    was killed, every complete block of its stream (False)."""

    folder = Path(folder)
    stream = folder / STREAM
    if stream.is_file():
        schema, batches = read_stream(stream)
        if schema is not None:
            return pa.Table.from_batches(batches, schema=schema), False
    if not (folder / LOG).is_file():
        from aerotow.errors import AerotowError

        raise AerotowError(f"{folder}: no log (the run was stopped before it wrote one)")
    return read_parquet(folder / LOG), True


def read_parquet(path: str | Path) -> pa.Table:
    """A Parquet file as a table (``pq.read_table`` would first load ``pyarrow.dataset``, a third
    of a second, for a single file)."""
    import pyarrow.parquet as pq

    with pq.ParquetFile(path) as f:
        return f.read()


def column(table: pa.Table, name: str) -> np.ndarray:
    """(rows,) float64 values of a log column, read from the Arrow buffer (``to_numpy`` would load
    pandas first, a quarter of a second, for a plot); nulls read as NaN, integers as floats.

    Args:
        table: a table of numeric columns (a log).
        name: the column.

    Returns:
        values: (rows,) float64; a read-only view of the table's buffer where the column is one
            float64 chunk without nulls, else a new array.
    """
    return float_values(table.column(name))


def float_values(values: pa.Array | pa.ChunkedArray) -> np.ndarray:
    """(rows,) float64 values of a numeric Arrow array, nulls as NaN, without pandas (which
    pyarrow's ``to_numpy`` imports first: a quarter to half a second for one log).

    Args:
        values: an integer or floating-point Arrow array or chunked array.

    Returns:
        values: (rows,) float64 (a view of the Arrow buffer where it is float64 without nulls).
    """
    a = values.combine_chunks() if isinstance(values, pa.ChunkedArray) else values
    if a.type != pa.float64():
        a = a.cast(pa.float64())
    n = len(a)
    if n == 0:
        return np.zeros(0)
    x = np.frombuffer(a.buffers()[1], dtype=np.float64, count=n, offset=8 * a.offset)
    if a.null_count:
        bits = np.unpackbits(np.frombuffer(a.buffers()[0], dtype=np.uint8), bitorder="little")
        x = np.where(bits[a.offset : a.offset + n].astype(bool), x, np.nan)
    return x
