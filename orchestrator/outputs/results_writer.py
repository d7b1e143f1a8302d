"""results.csv or results.parquet as a run goes: :class:`ResultsWriter`, an observer
(:mod:`orchestrator.cosim.recording`) that streams the rows to a writing process
(:mod:`orchestrator.outputs.csv_pipe`, :mod:`orchestrator.outputs.parquet_pipe`)."""
from __future__ import annotations

import json
import pickle
import tempfile
from pathlib import Path

import numpy as np

from ..common.errors import ResultsWriteError
from ..common.process import other_cpu, pin
from . import row_pipe

FORMATS = ("csv", "parquet")
"""The results file's formats (``format``, the scenario's ``[outputs] format``); the file is ``results.<format>``."""


def typed_csv_lines(t, rows) -> str:
    """Rows of any types as CSV text (:func:`orchestrator.fmi.values.to_text`): floats in repr, integers exactly,
    Booleans 0/1, Strings as CSV fields, Binary as hex."""
    from ..fmi.values import to_text

    return "".join(",".join([repr(ti)] + [to_text(v) for v in row]) + "\n" for ti, row in zip(t.tolist(), rows))


def csv_header(names) -> str:
    """The header line: ``time`` and the column names, each quoted where CSV needs it (``"m.A[1,2]"``)."""
    from ..fmi.values import csv_field

    return ",".join(["time"] + [csv_field(n) for n in names]) + "\n"


class ResultsWriter:
    """Streams rows to a results file: ``time`` (s) then one column per signal. CSV (``path`` not ending
    in .parquet): floats in shortest repr; Parquet: typed columns (:mod:`orchestrator.outputs.parquet_pipe`).

    Writes every ``every``-th step (the output interval over the master step) and, at the end or on a
    failure, the last row produced if it was not written yet.

    A second process formats and writes, fed the raw float64 rows through a pipe, and the run goes on
    meanwhile on the other core: for CSV, one that imports nothing but the standard library and so starts
    at once, its floats formatted in C (:mod:`orchestrator.outputs.csv_format`), 60 ns a float, so that it
    keeps up with the fastest loop. It ignores Ctrl-C and SIGTERM and writes everything it was sent, also
    when this process dies. When a write fails (a full disk, a size limit) the file is left whole up to its
    last row, and the next chunk or :meth:`finish` raises :class:`~orchestrator.common.errors.ResultsWriteError`.
    """

    def __init__(self, path, every: int = 1):
        self.path, self.every = Path(path), int(every)
        self.format = "parquet" if self.path.suffix.lower() == ".parquet" else "csv"
        self._proc = None
        self._last = None
        self._kinds = None
        self._failed = False

    def column_types(self, kinds) -> None:
        """Each column's FMI type (Real, Integer, ...), before :meth:`start` (the recorder's; None: all floats)."""
        self._kinds = None if kinds is None else list(kinds)

    def start(self, names, steps, fmu_steps):
        import subprocess
        import sys

        from components.cache_folder import cache_folder

        module = "csv_pipe" if self.format == "csv" else "parquet_pipe"
        self._err = tempfile.TemporaryFile()
        self._proc = subprocess.Popen([sys.executable, "-c", f"from {__package__}.{module} import main; main()",
                                       str(cache_folder()), str(self.path)], stdin=subprocess.PIPE,
                                      stdout=subprocess.PIPE, stderr=self._err)
        cpu = other_cpu()       # not woken on the run's own core (process.other_cpu says why)
        if cpu is not None:
            pin(self._proc.pid, {cpu})
        try:        # a pipe that holds a whole chunk: the run does not wait while the writer formats
            import fcntl
            fcntl.fcntl(self._proc.stdin.fileno(), getattr(fcntl, "F_SETPIPE_SZ", 1031), 1 << 20)
        except (ImportError, OSError):
            pass
        if self.format == "csv":
            self._send(csv_header(names).encode())
        else:
            kinds = self._kinds or ["Real"] * len(names)
            self._send(json.dumps({"names": list(names), "kinds": kinds}).encode())

    @property
    def pid(self):
        """The writing process's id (None before :meth:`start`)."""
        return None if self._proc is None else self._proc.pid

    def _send(self, payload: bytes):
        if self._failed:
            return
        try:
            self._proc.stdin.write(row_pipe.frame(payload))
        except BrokenPipeError:
            self._failed = True
            raise self._failure() from None

    def _failure(self) -> Exception:
        """Why the writing process ended: ResultsWriteError for a write that failed, else RuntimeError."""
        code = self._proc.wait()
        answer = self._proc.stdout.read().decode(errors="replace").rstrip("\n").split("\t")
        if answer[0] == "error" and len(answer) == 3:
            return ResultsWriteError(self.path, answer[1], float(answer[2]) if answer[2] else None)
        self._err.seek(0)
        said = self._err.read().decode(errors="replace").strip()[-2000:] or f"exit status {code}"
        return RuntimeError(f"the process writing {self.path} failed: {said}")

    def _write(self, t, rows):
        last = float(t[-1])
        if rows.dtype != object:
            block = np.column_stack([t, rows]).astype("<f8")
            self._send(row_pipe.BLOCK.pack(*block.shape, last) + block.tobytes())
        elif self.format == "csv":     # typed columns: formatted here, sent as text
            self._send(row_pipe.BLOCK.pack(row_pipe.TEXT, len(t), last) + typed_csv_lines(t, rows).encode())
        else:
            data = pickle.dumps((t.tolist(), rows.tolist()), protocol=pickle.HIGHEST_PROTOCOL)
            self._send(row_pipe.BLOCK.pack(row_pipe.PICKLED, len(t), last) + data)

    def chunk(self, k, t, rows):
        keep = k % self.every == 0
        if keep.any():
            self._write(t[keep], rows[keep])
        self._last = (bool(keep[-1]), t[-1:], rows[-1:])

    def finish(self, complete):
        if self._proc is None:
            return
        try:
            if self._last is not None and not self._last[0]:
                self._write(self._last[1], self._last[2])
        finally:
            proc, failed = self._proc, self._failed
            try:
                proc.stdin.close()
            except BrokenPipeError:
                pass
            code = proc.wait()
            if code != 0 and not failed:
                self._failed = True
                raise self._failure()

