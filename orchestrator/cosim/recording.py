"""Recording a run as it goes: the master's rows handed to observers in chunks.

The master produces one row per communication point (every output of every FMU,
in scenario order). A :class:`Recorder` collects the rows and hands them on every
:data:`CHUNK` rows as numpy arrays to its observers, so nothing holds the whole run
unless an observer chooses to (:class:`MemoryObserver`, for short runs driven from
Python). The command line streams to disk with :class:`orchestrator.outputs.results_writer.ResultsWriter` and computes its
metrics and plot data from the same chunks, so memory stays flat however long the
run (docs/reliability.md).

An observer has ``start(names, steps, fmu_steps)`` (column names, the number of master
steps, each FMU instance's own communication step in s), ``chunk(k, t, rows)`` (step
indices, times in s, rows) and ``finish(complete)``; the recorder flushes what it
holds before ``finish``, also when the run fails or is interrupted. An observer may also
have ``check(names, where)``, called before the FMUs are initialised, to refuse a scenario
whose signals it cannot find, and ``column_types(kinds)``, called before ``start`` with each column's FMI
type (None: every column a float), to write typed columns.
"""
from __future__ import annotations

import contextlib
import struct
from array import array
from dataclasses import dataclass, field

import numpy as np

CHUNK = 512
"""Rows held before they are handed to the observers: small enough that the CSV writer, which
formats on the other core, is never far behind (its tail after the last step is about 10 ms)."""


def signal_columns(names, name: str) -> list:
    """Column indices of ``name``: the column itself, or ``name[1..n]`` in order."""
    if name in names:
        return [names.index(name)]
    cols, i = [], 1
    while f"{name}[{i}]" in names:
        cols.append(names.index(f"{name}[{i}]"))
        i += 1
    if not cols:
        raise KeyError(f"no recorded signal {name!r}")
    return cols


class Recorder:
    """Collects rows from the master and hands them to the observers in chunks."""

    def __init__(self, observers, chunk: int = CHUNK, guard=contextlib.nullcontext):
        """``guard()``: a context manager around each chunk handed on during the run (the master's
        :meth:`~orchestrator.common.process.InterruptHolder.deferred`, so that a Ctrl-C never lands between
        two observers: every one of them gets every chunk)."""
        self.observers = list(observers)
        self._guard = guard
        self.chunk_rows = int(chunk)
        self._typed = False
        self._width = 0
        self._new_chunk(0)
        self.rows_seen = 0
        self.last_time = None
        self.finished = False

    def _new_chunk(self, k0: int) -> None:
        # flat float64 buffers, a new pair each chunk (observers may keep the arrays made of them); a plain
        # list when some column is not a float (integers exact, strings, bytes: an object array is handed on)
        self._k0, self._t = k0, array("d")
        if self._typed:
            self._values, self._pack = [], None
        else:
            # a row goes in with one struct pack_into at its own place (row i at i * width doubles): one C
            # call, each value converted by PyFloat_AsDouble, where array.fromlist parses each value as an
            # argument (three times the instructions for a row of 27); a row whose time is not in is
            # overwritten by the next
            self._values = bytearray(8 * self._width * self.chunk_rows)
            self._pack = struct.Struct(f"{self._width}d").pack_into

    def check(self, names: list, where: str) -> None:
        """Before the run: each observer that has ``check(names, where)`` checks the signals it will read
        (raising ScenarioError, so that a scenario it cannot record stops before any step)."""
        for obs in self.observers:
            if hasattr(obs, "check"):
                obs.check(list(names), where)

    def start(self, names: list, steps: int, fmu_steps: dict, kinds=None) -> None:
        """``steps``: the number of master steps the run will take (rows = steps + 1);
        ``fmu_steps``: {instance: its communication step, s}; ``kinds``: each column's FMI type (None: all
        Reals). A row with a column that is not a float goes to the observers as an object array."""
        from ..fmi.values import is_float

        self._width = len(names)
        self._typed = kinds is not None and not all(is_float(k) for k in kinds)
        self._new_chunk(self._k0)
        for obs in self.observers:
            if hasattr(obs, "column_types"):
                obs.column_types(None if kinds is None else list(kinds))
            obs.start(list(names), steps, dict(fmu_steps))

    def add(self, k: int, t: float, row) -> None:
        """Row ``k`` (the master's step index; rows come in order, one per step) at time t (s).

        A row counts once its time is in: the values go first, so a Ctrl-C between the two
        appends leaves a row without its time, which :meth:`flush` drops, never a time
        without its row."""
        times = self._t
        n = len(times)
        if not n:
            self._k0 = k
        if self._pack is not None:
            self._pack(self._values, 8 * self._width * n, *row)
        else:
            self._values.extend(row)
        times.append(t)
        if n + 1 >= self.chunk_rows:
            with self._guard():
                self.flush()

    def flush(self) -> None:
        n, k0 = len(self._t), self._k0
        if not n:
            return
        t = np.frombuffer(self._t, dtype=float)
        if self._typed:
            rows = np.empty((n, self._width), dtype=object)
            rows.ravel()[:] = self._values[:n * self._width]
        else:
            rows = np.frombuffer(self._values, dtype=float)[:n * self._width].reshape(n, self._width)
        self._new_chunk(k0 + n)
        self.rows_seen += n
        self.last_time = float(t[-1])
        for obs in self.observers:
            obs.chunk(np.arange(k0, k0 + n), t, rows)

    def finish(self, complete: bool) -> None:
        """Flush and tell the observers the run ended (once; later calls do nothing)."""
        if self.finished:
            return
        self.finished = True
        self.flush()
        for obs in self.observers:
            obs.finish(complete)


@dataclass
class Results:
    """Recorded signals: ``time`` (s) and one column per ``instance.variable``."""

    names: list
    time: np.ndarray
    data: np.ndarray
    complete: bool = True
    error: str = ""
    wall_time_s: float = 0.0
    step_size_s: float = 0.0
    rows_seen: int = 0                             #: rows the master produced (recorded or not)
    last_time_s: float = float("nan")              #: time of the last row produced, s
    fmu_steps_s: dict = field(default_factory=dict)   #: each instance's communication step, s
    calculated: dict = field(default_factory=dict)    #: calculated parameters after initialisation, by name
    stopped_by: dict = None                        #: {"fmu", "time" (s)} when an FMU ended the run, else None
    loops: list = field(default_factory=list)      #: the algebraic loops solved, described
    adaptive: dict = None                          #: an ecco run's steps and bonds (orchestrator.cosim.ecco), else None

    def column(self, name: str) -> np.ndarray:
        try:
            return self.data[:, self.names.index(name)]
        except ValueError:
            raise KeyError(f"no recorded signal {name!r}") from None

    def vector(self, name: str) -> np.ndarray:
        """``name`` as one column, or ``name[1..n]`` stacked as (rows, n)."""
        return self.data[:, signal_columns(self.names, name)]


class MemoryObserver:
    """Keeps every row in memory (for runs driven from Python and tests)."""

    def __init__(self):
        self.names, self._t, self._rows = [], [], []

    def start(self, names, steps, fmu_steps):
        self.names = names

    def chunk(self, k, t, rows):
        self._t.append(t)
        self._rows.append(rows)

    def finish(self, complete):
        pass

    def arrays(self):
        """(time (rows,), data (rows, columns))."""
        if not self._t:
            return np.zeros(0), np.zeros((0, len(self.names)))
        return np.concatenate(self._t), numeric(np.concatenate(self._rows))


def numeric(data: np.ndarray) -> np.ndarray:
    """Typed rows as floats when every value is a number a float holds exactly (integers within 2**53, as
    Booleans 0/1 are); otherwise as they are (an object array: Strings, Binary, big integers)."""
    if data.dtype != object:
        return data
    flat = data.ravel().tolist()
    if all(isinstance(v, float) or (isinstance(v, int) and abs(v) <= 2**53) for v in flat):
        return data.astype(float)
    return data
