"""The process that writes results.parquet for :class:`orchestrator.outputs.results_writer.ResultsWriter`.

It reads :mod:`orchestrator.outputs.row_pipe`'s messages (the header is JSON: the column names and each
column's FMI type) and writes a row group of :data:`ROW_GROUP` rows at a time with pyarrow, zstd
compressed, so its memory stays flat however long the run. Columns are typed: float64 for every float
type (the values bit for bit), int64 for the integer types and Enumeration (uint64 for UInt64), bool for
Boolean, string for String and binary for Binary; ``time`` (s) first.

A Parquet file is readable only with its footer, written at the end. So that a full disk or a size
limit still leaves a readable file, the space for the next row group and for the footer is taken before
the row group is written (``fallocate`` with FALLOC_FL_KEEP_SIZE, and the process's RLIMIT_FSIZE): when it
is not there, what fits of the row group is written, the file is ended there and the write reported failed.
Run: python -c "from orchestrator.outputs.parquet_pipe import main; main()" CACHE_FOLDER FILE
"""
from __future__ import annotations

import ctypes
import errno
import json
import os
import pickle

from . import row_pipe

ROW_GROUP = 65536
"""Rows per row group: 14.7 MB of the star's 28 columns held at most."""
FOOTER_BASE, FOOTER_PER_CHUNK = 1 << 16, 512
"""Bytes kept free for the footer: a base and per column chunk written (measured: 150-250 per chunk)."""
FALLOC_FL_KEEP_SIZE = 1


def arrow_type(kind: str):
    """The Parquet column type of an FMI type (Real, Float32, Int8, ..., Boolean, String, Binary)."""
    import pyarrow as pa

    if kind in ("Real", "Float64", "Float32"):
        return pa.float64()
    if kind == "UInt64":
        return pa.uint64()
    if kind == "Boolean":
        return pa.bool_()
    if kind == "String":
        return pa.string()
    if kind == "Binary":
        return pa.binary()
    return pa.int64()


class _Space:
    """Room taken on disk before it is written: ``fallocate`` beyond the end without changing the file's
    size (where the file system has it), within the process's file-size limit."""

    def __init__(self, fd: int):
        import resource

        self._fd = fd
        limit = resource.getrlimit(resource.RLIMIT_FSIZE)[0]
        self._limit = None if limit == resource.RLIM_INFINITY else limit
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            self._fallocate = libc.fallocate
            self._fallocate.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.c_int64, ctypes.c_int64]
        except (OSError, AttributeError):
            self._fallocate = None

    def take(self, end: int) -> None:
        """Make sure the file can grow to ``end`` bytes, or raise OSError (ENOSPC, EFBIG)."""
        if self._limit is not None and end > self._limit:
            raise OSError(errno.EFBIG, os.strerror(errno.EFBIG))
        if self._fallocate is None:
            return
        if self._fallocate(self._fd, FALLOC_FL_KEEP_SIZE, 0, end) != 0:
            code = ctypes.get_errno()
            if code in (errno.ENOSPC, errno.EFBIG, errno.EDQUOT):
                raise OSError(code, os.strerror(code))
            self._fallocate = None          # not on this file system: written as it goes

    def taken(self, end: int) -> bool:
        """:meth:`take`, True if it could."""
        try:
            self.take(end)
            return True
        except OSError:
            return False

    def room(self, position: int) -> int:
        """Bytes the file may still grow by from ``position``: the free space and the size limit."""
        free = self._limit - position if self._limit is not None else None
        try:
            st = os.fstatvfs(self._fd)
            disk = st.f_bavail * st.f_frsize
            free = disk if free is None else min(free, disk)
        except OSError:
            pass
        return max(0, free if free is not None else 0)


class _File:
    """The file as pyarrow writes it: every write whole (os.write), its position counted."""

    def __init__(self, fd: int):
        self.fd, self.position, self.closed = fd, 0, False

    def write(self, data) -> int:
        row_pipe.write_all(self.fd, data)
        n = memoryview(data).nbytes
        self.position += n
        return n

    def tell(self) -> int:
        return self.position

    def flush(self) -> None:
        pass

    def close(self) -> None:
        self.closed = True

    def writable(self) -> bool:
        return True

    def readable(self) -> bool:
        return False

    def seekable(self) -> bool:
        return False


class ParquetSink:
    """results.parquet: blocks gathered into row groups, each written only once there is room for it and
    for the footer after it (:class:`_Space`)."""

    def __init__(self, path, header: bytes):
        import pyarrow as pa
        import pyarrow.parquet as pq

        head = json.loads(header)
        names, kinds = ["time"] + head["names"], ["Float64"] + head["kinds"]
        self._schema = pa.schema([(n, arrow_type(k)) for n, k in zip(names, kinds)])
        self._path = path
        self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o666)
        self._file, self._space = _File(self._fd), _Space(self._fd)
        try:
            self._space.take(FOOTER_BASE)
            self._writer = pq.ParquetWriter(self._file, self._schema, compression="zstd")
        except OSError:            # no room for even an empty file: none is left
            os.close(self._fd)
            os.unlink(path)
            raise
        self._held, self._rows, self._chunks = [], 0, 0
        self._clean = True                 # no row group written in part
        self.last_written = None           # the time of the last row in a row group written, s

    def block(self, rows: int, cols: int, last: float, data) -> None:
        import numpy as np

        if rows == row_pipe.PICKLED:       # typed values as the master keeps them: Booleans are 0/1
            times, values = pickle.loads(data)
            columns = [list(times)] + [list(c) for c in zip(*values)]
            columns = [[bool(v) for v in c] if f.type == "bool" else c for c, f in zip(columns, self._schema)]
            rows = len(times)
        else:
            columns = list(np.frombuffer(data, dtype="<f8").reshape(rows, cols).T.copy())
        self._held.append(columns)
        self._rows += rows
        if self._rows >= ROW_GROUP:
            self._write_held()

    def _write_held(self) -> None:
        import pyarrow as pa

        if not self._held:
            return
        columns = [pa.chunked_array([pa.array(part[i], type=field.type) for part in self._held], type=field.type)
                   for i, field in enumerate(self._schema)]
        table = pa.Table.from_arrays(columns, schema=self._schema)
        self._held, self._rows = [], 0
        chunks = self._chunks + len(columns)
        extra = 4096 + FOOTER_BASE + FOOTER_PER_CHUNK * chunks
        try:
            self._space.take(self._file.position + table.nbytes + extra)
        except OSError:       # what fits of it (at its raw size, which zstd only shrinks), then the failure
            per_row = max(1, table.nbytes // max(1, table.num_rows))
            rows = min(table.num_rows, max(0, self._space.room(self._file.position) - extra) // per_row)
            part = table.slice(0, rows)
            if rows and self._space.taken(self._file.position + part.nbytes + extra):
                self._write_table(part, chunks)
            raise
        self._write_table(table, chunks)

    def _write_table(self, table, chunks: int) -> None:
        self._clean = False
        self._writer.write_table(table, row_group_size=table.num_rows)
        self._clean = True
        self._chunks = chunks
        self.last_written = float(table.column(0)[-1].as_py())

    def close(self) -> None:
        self._write_held()
        self._writer.close()
        os.close(self._fd)

    def abandon(self) -> None:
        """After a failed write: the row groups written so far and the footer (the space for it was taken),
        the rows held dropped. A write that failed inside a row group (a file system without fallocate)
        leaves no readable file: it is removed, and no row is said to be in it."""
        self._held, self._rows = [], 0
        try:
            if not self._clean:
                raise OSError("a row group written in part")
            self._writer.close()
        except OSError:
            self.last_written = None
            os.close(self._fd)
            os.unlink(self._path)
            return
        os.close(self._fd)


def main() -> None:
    row_pipe.serve(ParquetSink)
