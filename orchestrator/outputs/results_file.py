"""A results file read back: results.csv or results.parquet as (names, time, data) (:func:`read_table`),
the rows :class:`~orchestrator.cosim.recording.Results` holds.

Floats come back bit for bit from either file: results.csv holds each float's shortest round-trip repr,
results.parquet its float64. Parquet's columns are typed (int64, uint64, bool, string, binary); a CSV
column's type is read from its text: a whole number without a point or an exponent is an integer (what
results.csv writes for Integer and Boolean columns: repr of a float always has one), a number a float,
anything else a String (Binary is written as hex, and read back as that text).
"""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ..common.errors import ScenarioError
from ..system.table_files import read_parquet, read_rows

_INTEGER = re.compile(r"^[+-]?\d+$")


def find_results(path) -> Path:
    """The results file at ``path``: the file itself, or a run folder's results.parquet or results.csv."""
    path = Path(path)
    if path.is_dir():
        for name in ("results.parquet", "results.csv"):
            if (path / name).is_file():
                return path / name
        raise ScenarioError(f"{path}: no results.csv or results.parquet in this folder")
    if not path.is_file():
        raise ScenarioError(f"results not found: {path}")
    return path


def read_table(path) -> tuple:
    """(names, time (rows,) in s, data (rows, columns)) of a results file (.csv or .parquet); data is
    float64, or an object array where a column holds integers beyond 2**53, Strings or Binary (as
    :func:`~orchestrator.cosim.recording.numeric` keeps a run's rows)."""
    path = Path(path)
    if path.suffix.lower() == ".parquet":
        return _parquet(path)
    return _csv(path)


def _parquet(path: Path) -> tuple:
    import pyarrow as pa

    table = read_parquet(path, str(path))
    names = table.column_names
    if not names or names[0] != "time":
        raise ScenarioError(f"{path}: the first column must be 'time', got {names[:1]}")
    time = table.column(0).to_numpy().astype(float)
    columns = [table.column(i) for i in range(1, len(names))]
    if all(pa.types.is_floating(c.type) for c in columns):
        data = np.column_stack([c.to_numpy() for c in columns]) if columns else np.zeros((len(time), 0))
        return names[1:], time, data.astype(float, copy=False)
    values = [[int(v) if isinstance(v, bool) else v for v in c.to_pylist()] for c in columns]
    return names[1:], time, _typed(values, len(time))


def _csv(path: Path) -> tuple:
    table = read_rows(path, str(path))
    if not table:
        raise ScenarioError(f"{path}: empty, not a results file")
    header, rows = table[0], table[1:]
    if header[0] != "time":
        raise ScenarioError(f"{path}: the first column must be 'time', got {header[:1]}")
    names = header[1:]
    try:
        block = np.array(rows, dtype=float).reshape(len(rows), len(header))
        return names, block[:, 0].copy(), block[:, 1:].copy()
    except ValueError:           # a column that is not all floats
        pass
    time = np.array([float(r[0]) for r in rows])
    columns = [[_value(r[i]) for r in rows] for i in range(1, len(header))]
    return names, time, _typed(columns, len(rows))


def _value(text: str):
    if _INTEGER.match(text):
        return int(text)
    try:
        return float(text)
    except ValueError:
        return text


def _typed(columns, rows: int) -> np.ndarray:
    """Columns of Python values as the master keeps them: float64 when each is a number a float holds
    exactly, else an object array."""
    from ..cosim.recording import numeric

    data = np.empty((rows, len(columns)), dtype=object)
    for i, column in enumerate(columns):
        data[:, i] = column
    return numeric(data)
