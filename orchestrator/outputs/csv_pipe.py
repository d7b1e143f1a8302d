"""The process that writes results.csv for :class:`orchestrator.outputs.results_writer.ResultsWriter`.

Standard library only: it starts in a few tens of milliseconds (numpy's import alone takes a tenth of
a second) and formats the first rows as soon as they arrive. Its messages are
:mod:`orchestrator.outputs.row_pipe`'s; floats are formatted in C (:mod:`orchestrator.outputs.csv_format`,
compiled on the first run while this process formats with ``repr``), byte for byte as ``repr`` does.
Run: python -c "from orchestrator.outputs.csv_pipe import main; main()" CACHE_FOLDER FILE
"""
import os
import sys
from array import array
from pathlib import Path

from . import csv_format, row_pipe


class CsvSink:
    """results.csv, written through its file descriptor: each block whole, or the file cut back to the
    block before it (:meth:`abandon`)."""

    def __init__(self, path, header: bytes, cache: str):
        self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o666)
        self._good = 0
        self.last_written = None           # the time of the last row written, s
        target = csv_format.library_path(Path(cache))
        self._format = csv_format.load(target)
        self._build = None if self._format is not None else csv_format.start_build(target)
        self._write(header)

    def _write(self, data) -> None:
        row_pipe.write_all(self._fd, data)
        self._good += len(data)

    def _formatter(self):
        if self._build is not None and self._build.poll() is not None:
            self._format, self._build = csv_format.finish_build(self._build), None
        return self._format

    def block(self, rows: int, cols: int, last: float, data) -> None:
        if rows == row_pipe.TEXT:
            self._write(data)
        elif (formatter := self._formatter()) is not None:
            self._write(formatter.lines(bytes(data), rows, cols))
        else:
            values = array("d")
            values.frombytes(data)
            if sys.byteorder == "big":
                values.byteswap()
            self._write(csv_format.repr_lines(values, rows, cols).encode())
        self.last_written = last

    def close(self) -> None:
        if self._build is not None:        # a first run that ended before the compiler did: let it finish
            csv_format.finish_build(self._build)
        os.close(self._fd)

    def abandon(self) -> None:
        """After a failed write: the file cut back to its last whole block, and closed."""
        try:
            os.ftruncate(self._fd, self._good)
        finally:
            os.close(self._fd)


def main() -> None:
    cache = sys.argv[-2]
    row_pipe.serve(lambda path, header: CsvSink(path, header, cache))
