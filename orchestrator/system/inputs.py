"""Inputs from a file: a CSV (or Parquet, :mod:`orchestrator.system.table_files`) table of time (s) and input
values, fed to one FMU as fmpy's ``Input`` does.

The first column is the time in s, non-decreasing; each other column names an input of the
FMU (contract names go through its port map; an array's element as ``u[2]``). At a time t:

* a continuous Real (Real, Float32, Float64 of continuous variability) is interpolated
  linearly between the rows around t; every other input (discrete or tunable Reals,
  integers, Booleans, Strings, Binary) is held from the last row at or before t;
* two rows with the same time mark a step: from that time on, the later row applies;
* before the first row the first row's values apply, after the last row the last row's.

Cells are read by the input's type (:func:`orchestrator.fmi.values.from_text`): integers exactly,
Booleans as 0/1/true/false, Strings as text, Binary as hex. Errors name the file, the column
or the row, and the value.
"""
from __future__ import annotations

import math
from bisect import bisect_right

from ..common.errors import ScenarioError
from ..fmi.values import from_text, is_float
from .table_files import read_rows


class InputTable:
    """The values of a file's inputs at any time (s)."""

    def __init__(self, names: list, times: list, columns: list, continuous: list):
        self.names = names                  #: the FMU inputs the columns feed, in file order
        self.times = times                  #: s, non-decreasing
        self._columns, self._continuous = columns, continuous
        self._at = (None, 0)                # (t, row index) of the last look-up: every input asks at one t

    def _row(self, t: float) -> int:
        if self._at[0] != t:
            self._at = (t, bisect_right(self.times, t) - 1)
        return self._at[1]

    def value(self, column: int, t: float):
        """The value of ``column`` at t (s)."""
        values, i = self._columns[column], self._row(t)
        if i < 0:
            return values[0]
        if i >= len(values) - 1 or not self._continuous[column]:
            return values[i]
        t0, t1 = self.times[i], self.times[i + 1]
        return values[i] + (values[i + 1] - values[i]) * ((t - t0) / (t1 - t0))


def read_input_file(path, fmu, where: str) -> InputTable:
    """The input file at ``path`` for ``fmu`` (checked against its inputs and their types); ScenarioError
    naming ``where`` and the column, row or value otherwise."""
    rows = read_rows(path, where)
    if len(rows) < 2:
        raise ScenarioError(f"{where}: needs a header (time, then input names) and at least one row")
    header = [c.strip() for c in rows[0]]
    if len(header) < 2:
        raise ScenarioError(f"{where}: the header names no input (its first column is the time in s)")
    kinds, continuous = [], []
    for name in header[1:]:
        try:
            var = fmu.variable(name)
        except KeyError:
            var = None
        if var is None or var.causality != "input":
            inputs = fmu.input_names()
            raise ScenarioError(f"{where}: column {name!r} names no input of FMU '{fmu.name}' (its inputs are "
                                f"{', '.join(inputs[:20]) or 'none'}{', ...' if len(inputs) > 20 else ''})")
        kinds.append(var.type)
        continuous.append(is_float(var.type) and (var.variability or "continuous") == "continuous")
    if len(set(header[1:])) != len(header) - 1:
        raise ScenarioError(f"{where}: a column is named twice in the header {header}")
    times, columns = [], [[] for _ in kinds]
    for number, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise ScenarioError(f"{where}: row {number} has {len(row)} cells, the header {len(header)}")
        try:
            t = float(row[0])
        except ValueError:
            raise ScenarioError(f"{where}: row {number}: time {row[0]!r} is not a number") from None
        if not math.isfinite(t):
            raise ScenarioError(f"{where}: row {number}: time {row[0]!r} is not finite")
        if times and t < times[-1]:
            raise ScenarioError(f"{where}: row {number}: the time goes backwards ({t!r} s after {times[-1]!r} s)")
        times.append(t)
        for j, (kind, cell) in enumerate(zip(kinds, row[1:])):
            try:
                columns[j].append(from_text(kind, cell.strip() if kind != "String" else cell, header[j + 1]))
            except TypeError as exc:
                raise ScenarioError(f"{where}: row {number}: {exc}") from None
    return InputTable(header[1:], times, columns, continuous)
