"""results.csv as a run goes: :class:`CsvWriter`, an observer (:mod:`orchestrator.cosim.recording`) that
streams the rows to a writer process (:mod:`orchestrator.outputs.csv_pipe`)."""
from __future__ import annotations

import struct
import tempfile
from pathlib import Path

import numpy as np

from ..common.process import other_cpu, pin
from . import csv_pipe


def typed_csv_lines(t, rows) -> str:
    """Rows of any types as CSV text (:func:`orchestrator.fmi.values.to_text`): floats in repr, integers exactly,
    Booleans 0/1, Strings as CSV fields, Binary as hex."""
    from ..fmi.values import to_text

    return "".join(",".join([repr(ti)] + [to_text(v) for v in row]) + "\n" for ti, row in zip(t.tolist(), rows))


def csv_header(names) -> str:
    """The header line: ``time`` and the column names, each quoted where CSV needs it (``"m.A[1,2]"``)."""
    from ..fmi.values import csv_field

    return ",".join(["time"] + [csv_field(n) for n in names]) + "\n"


class CsvWriter:
    """Streams rows to a CSV file: ``time`` then one column per signal, floats in shortest repr.

    Writes every ``every``-th step (the output interval over the master step) and,
    at the end or on a failure, the last row produced if it was not written yet.

    Formatting floats as text costs about 12 us a row of 28 signals, a third of a step
    of the whole co-simulation, so a second process (:mod:`orchestrator.outputs.csv_pipe`, which
    imports nothing but the standard library and so starts at once) formats and writes, fed
    the raw float64 rows through a pipe, and the run goes on meanwhile on the other core.
    It ignores Ctrl-C and writes everything it was sent, also when this process dies.
    """

    def __init__(self, path, every: int = 1):
        self.path, self.every = Path(path), int(every)
        self._proc = None
        self._last = None

    def start(self, names, steps, fmu_steps):
        import subprocess
        import sys

        self._err = tempfile.TemporaryFile()
        self._proc = subprocess.Popen([sys.executable, "-c", f"from {csv_pipe.__name__} import main; main()",
                                       str(self.path)], stdin=subprocess.PIPE,
                                      stdout=subprocess.DEVNULL, stderr=self._err)
        cpu = other_cpu()       # not woken on the run's own core (process.other_cpu says why)
        if cpu is not None:
            pin(self._proc.pid, {cpu})
        try:        # a pipe that holds a whole chunk: the run does not wait while the writer formats
            import fcntl
            fcntl.fcntl(self._proc.stdin.fileno(), getattr(fcntl, "F_SETPIPE_SZ", 1031), 1 << 20)
        except (ImportError, OSError):
            pass
        self._send(csv_header(names).encode())

    @property
    def pid(self):
        """The writing process's id (None before :meth:`start`)."""
        return None if self._proc is None else self._proc.pid

    def _send(self, data: bytes):
        try:
            self._proc.stdin.write(struct.pack("<q", len(data)) + data)
        except BrokenPipeError:
            self._proc.wait()
            raise RuntimeError(f"the process writing {self.path} died: {self._errors()}") from None

    def _errors(self) -> str:
        self._err.seek(0)
        return self._err.read().decode(errors="replace").strip()[-2000:] or f"exit status {self._proc.returncode}"

    def _write(self, t, rows):
        if rows.dtype == object:     # typed columns: formatted here, sent as text
            self._send(struct.pack("<qq", -1, 0) + typed_csv_lines(t, rows).encode())
            return
        block = np.column_stack([t, rows]).astype("<f8")
        self._send(struct.pack("<qq", *block.shape) + block.tobytes())

    def chunk(self, k, t, rows):
        keep = k % self.every == 0
        if keep.any():
            self._write(t[keep], rows[keep])
        self._last = (bool(keep[-1]), t[-1:], rows[-1:])

    def finish(self, complete):
        if self._last is not None and not self._last[0]:
            self._write(self._last[1], self._last[2])
        if self._proc is not None:
            self._proc.stdin.close()
            if self._proc.wait() != 0:
                raise RuntimeError(f"the process writing {self.path} failed: {self._errors()}")
