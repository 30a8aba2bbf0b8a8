"""Run logs: Parquet written incrementally (row groups), atomically renamed when closed.

Row groups are encoded and compressed by a background thread (pyarrow releases the GIL while it
works, so writing overlaps the simulation on the other core); at most one block is in flight, so
memory stays bounded and a write error surfaces at the next block. An interrupted run closes the
writer and still renames, so the log keeps every row written.
"""

from __future__ import annotations

import os
import tempfile
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq


class ParquetLog:
    """Blocks of rows (k, len(columns)) appended as row groups of float64 columns."""

    def __init__(self, path: str | Path, columns: list[str]):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(
            dir=self.path.parent, prefix=f".{self.path.name}.", suffix=".tmp"
        )
        os.close(fd)
        self._tmp = Path(tmp)
        self.columns = columns
        self._schema = pa.schema([(c, pa.float64()) for c in columns])
        self._writer = pq.ParquetWriter(self._tmp, self._schema, compression="zstd")
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="aerotow-log")
        self._pending: Future | None = None
        self.count = 0

    def append_block(self, block: np.ndarray) -> None:
        """Append rows, (k, ncols); the block is copied (the caller may reuse its buffer)."""
        block = np.array(block, dtype=float, copy=True)
        if block.ndim != 2 or block.shape[1] != len(self.columns):
            raise ValueError(f"block of shape {block.shape}: needs (k, {len(self.columns)})")
        self._wait()
        self._pending = self._pool.submit(self._write, block)
        self.count += block.shape[0]

    def _write(self, block: np.ndarray) -> None:
        table = pa.Table.from_arrays(
            [pa.array(block[:, k]) for k in range(block.shape[1])], schema=self._schema
        )
        self._writer.write_table(table)

    def _wait(self) -> None:
        if self._pending is not None:
            pending, self._pending = self._pending, None
            pending.result()

    def close(self) -> Path:
        try:
            self._wait()
        finally:
            self._pool.shutdown(wait=True)
            self._writer.close()
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(self._tmp, 0o666 & ~umask)
        os.replace(self._tmp, self.path)
        return self.path
