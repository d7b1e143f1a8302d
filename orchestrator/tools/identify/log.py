"""A logged run read and checked (:func:`read_log`), CSV or Parquet (:mod:`orchestrator.system.table_files`):
``time`` (s) and the columns a fit needs, named as
results.csv names the scenario's ``[metrics]`` signals (``plant.theta[1]``, ``controller.tau[2]``, ...). A
results.csv of ``delta-cosim run`` is a log; so is a rig's log renamed to those names. Other columns are
ignored. Every refusal names the file and the column or the row (ScenarioError)."""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...common.errors import ScenarioError
from ...system.table_files import read_rows


@dataclass(frozen=True)
class Log:
    """``time`` (s, increasing) and ``columns`` ({name: values}) of one logged run."""

    path: Path
    time: np.ndarray
    columns: dict

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    def has(self, name: str) -> bool:
        return name in self.columns


def read_log(path, needed: list, optional: list = ()) -> Log:
    """The log at ``path`` with the columns ``needed`` (each one missing is a ScenarioError naming it) and those
    of ``optional`` it has. Time must increase strictly; every value must be a finite number."""
    path = Path(path)
    if not path.is_file():
        raise ScenarioError(f"log not found: {path}", argument="log")
    table = read_rows(path, str(path))     # blank lines dropped, as [[inputs]] drops them
    if not table:
        raise ScenarioError(f"{path}: empty: a log needs a header (time, then the signals)")
    header = [h.strip() for h in table[0]]
    if not header or header[0] != "time":
        raise ScenarioError(f"{path}: the first column must be 'time' (s), not {header[0] if header else ''!r}")
    missing = [n for n in needed if n not in header]
    if missing:
        raise ScenarioError(f"{path}: no column {missing[0]!r}, which this fit needs (it needs "
                            f"{', '.join(needed)}; the log has {', '.join(header[1:]) or 'none'})")
    keep = ["time"] + [n for n in list(needed) + [o for o in optional if o not in needed] if n in header]
    index = [header.index(n) for n in keep]
    rows = []
    for number, row in enumerate(table[1:], start=2):
        try:
            values = [float(row[i]) for i in index]
        except (ValueError, IndexError):
            raise ScenarioError(f"{path}: row {number}: not a number in one of {', '.join(keep)}") from None
        if not all(math.isfinite(v) for v in values):
            raise ScenarioError(f"{path}: row {number}: a value that is not finite")
        rows.append(values)
    if len(rows) < 2:
        raise ScenarioError(f"{path}: {len(rows)} row(s): a log needs at least two")
    data = np.array(rows)
    steps = np.diff(data[:, 0])
    if not np.all(steps > 0):
        k = int(np.argmax(~(steps > 0)))
        raise ScenarioError(f"{path}: row {k + 3}: time {data[k + 1, 0]!r} s does not increase (the row before has "
                            f"{data[k, 0]!r} s)")
    return Log(path, data[:, 0], {n: data[:, j] for j, n in enumerate(keep) if n != "time"})
