"""What a run sends the process that writes its results file, and how that process answers (standard library only).

On the writer's stdin, messages: an 8-byte little-endian length, then the payload. The first payload is
the header (the format's own: the CSV header line, or JSON names and kinds for Parquet); each later one a
block, :data:`BLOCK` (rows, cols, the time of its last row in s) and then:

- rows >= 0: rows x cols little-endian float64, time first in each row;
- rows == :data:`TEXT`: CSV text formatted by the sender (typed columns), ``cols`` rows of it;
- rows == :data:`PICKLED`: a pickled (times, rows) of typed values, ``cols`` rows.

The writer ignores Ctrl-C and SIGTERM (they are for the run, which winds up and closes the pipe) and
writes everything it is sent, also when the sender dies (a block cut short is dropped). A size limit
(SIGXFSZ) makes a write fail rather than kill it. When it ends it says on stdout how it went, one line:
``ok`` or ``error<TAB>strerror<TAB>the time of the last row in the file, s (empty: none)``; on a failed
write it stops reading, leaving the file whole up to that row (:func:`serve`). A sink's ``last_written``
is that time.
"""
from __future__ import annotations

import signal
import struct
import sys

BLOCK = struct.Struct("<qqd")
TEXT, PICKLED = -1, -2


def message(source):
    """The next payload on ``source``, or None at its end (or when the sender died mid-message)."""
    size = source.read(8)
    if len(size) < 8:
        return None
    n = struct.unpack("<q", size)[0]
    data = source.read(n)
    return data if len(data) == n else None


def frame(payload: bytes) -> bytes:
    """``payload`` as a message."""
    return struct.pack("<q", len(payload)) + payload


def serve(open_sink) -> None:
    """The writer's main: ``open_sink(path, header)`` makes the sink (the file is named by the command
    line's last argument), whose ``block(rows, cols, last_time, data)`` takes a block (or raises OSError),
    ``close()`` ends the file and ``abandon()`` leaves it whole after a failed write, with the rows up to
    ``last_written`` (s, None: no row) in it. Answers on stdout (see the module's docstring) and exits 0, or 1 after
    a failed write."""
    for name in ("SIGINT", "SIGTERM"):
        signal.signal(getattr(signal, name), signal.SIG_IGN)
    if hasattr(signal, "SIGXFSZ"):
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    source, sink = sys.stdin.buffer, None
    try:
        header = message(source)
        if header is None:
            return _answer("ok")
        sink = open_sink(sys.argv[-1], header)
        while (data := message(source)) is not None:
            rows, cols, last = BLOCK.unpack_from(data)
            sink.block(rows, cols, last, memoryview(data)[BLOCK.size:])
        sink.close()
    except OSError as exc:
        written = None
        if sink is not None:
            try:
                sink.abandon()
                written = sink.last_written
            except OSError:
                pass
        _answer("error", exc.strerror or str(exc), "" if written is None else repr(written))
        sys.exit(1)
    _answer("ok")


def _answer(*fields) -> None:
    try:
        sys.stdout.write("\t".join(fields) + "\n")
        sys.stdout.flush()
    except OSError:           # the run is gone: nobody to tell
        pass


def write_all(fd: int, data) -> None:
    """Write ``data`` (bytes-like) to the file descriptor ``fd`` whole, or raise OSError."""
    import os

    view = memoryview(data).cast("B")
    while view:
        n = os.write(fd, view)
        view = view[n:]
