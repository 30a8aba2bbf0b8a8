"""Run logs: Parquet written incrementally (row groups), atomically renamed when closed.

An interrupted run closes the writer and still renames, so the log keeps every row written.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq


class ParquetLog:
    """Collects rows as dict-of-column chunks; flushes a row group every ``flush_rows`` rows."""

    def __init__(self, path: str | Path, columns: list[str], flush_rows: int = 1000):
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
        self._rows: list[np.ndarray] = []
        self.flush_rows = flush_rows
        self.count = 0

    def append(self, row: np.ndarray) -> None:
        self._rows.append(np.asarray(row, dtype=float))
        if len(self._rows) >= self.flush_rows:
            self.flush()

    def append_block(self, block: np.ndarray) -> None:
        """Append many rows at once, (k, ncols)."""
        self.flush()
        self._write(np.asarray(block, dtype=float))

    def _write(self, block: np.ndarray) -> None:
        table = pa.Table.from_arrays(
            [pa.array(block[:, k]) for k in range(block.shape[1])], schema=self._schema
        )
        self._writer.write_table(table)
        self.count += block.shape[0]

    def flush(self) -> None:
        if not self._rows:
            return
        block = np.vstack(self._rows)
        self._rows = []
        table = pa.Table.from_arrays(
            [pa.array(block[:, k]) for k in range(block.shape[1])], schema=self._schema
        )
        self._writer.write_table(table)
        self.count += block.shape[0]

    def close(self) -> Path:
        self.flush()
        self._writer.close()
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(self._tmp, 0o666 & ~umask)
        os.replace(self._tmp, self.path)
        return self.path
