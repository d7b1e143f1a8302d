"""A sweep's results: sweep.csv, one row per run (:class:`SweepTable`), its metrics as columns
(:func:`flatten_metrics`) and its cells as text (:func:`cell`)."""
from __future__ import annotations

import csv
import io
from pathlib import Path

from ...common.process import write_file
from .spec import Run


def flatten_metrics(metrics: dict) -> dict:
    """metrics.json as columns: lists as ``<metric>[1]``..., tables as ``<metric>.<key>``; its ``wall_time_s``
    (the co-simulation loop's) as ``cosim_wall_time_s``, since the sweep's ``wall_time_s`` is the whole run's;
    ``stopped_by`` as ``stopped_at_s``, the time an FMU ended the run (empty when none did)."""
    out = {}
    for key, value in metrics.items():
        if key == "stopped_by":
            out["stopped_at_s"] = value["time"] if value else None
            continue
        key = "cosim_wall_time_s" if key == "wall_time_s" else key
        if isinstance(value, list):
            out.update({f"{key}[{i + 1}]": v for i, v in enumerate(value)})
        elif isinstance(value, dict):
            out.update({f"{key}.{k}": v for k, v in value.items()})
        else:
            out[key] = value
    return out


def cell(v) -> str:
    """A value as sweep.csv writes it: empty for None, true/false, a float as its repr."""
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    return repr(v) if isinstance(v, float) else str(v)


class SweepTable:
    """The rows of a sweep (sweep.csv): rewritten whole, ordered by run index, each time a run finishes,
    so every finished run is on disk at once and the file is never half written."""

    FIXED = ("run", "sample")

    def __init__(self, path: Path, names: tuple, base: dict):
        self.path, self.names, self.base = Path(path), tuple(names), dict(base)
        self.rows, self.metric_columns = {}, {}

    def add(self, run: Run, result: dict) -> None:
        metrics = flatten_metrics(result["metrics"]) if result.get("metrics") else {}
        self.metric_columns.update(dict.fromkeys(metrics))
        values = {n: run.values.get(n, self.base.get(n)) for n in self.names}
        self.rows[run.index] = {"run": run.index, "sample": run.sample, **values, "status": result["status"],
                                "exit_code": result["exit_code"], "wall_time_s": result["wall_time_s"], **metrics}
        self.write()

    @property
    def columns(self) -> list:
        return [*self.FIXED, *self.names, "status", "exit_code", "wall_time_s", *self.metric_columns]

    def write(self) -> None:
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        columns = self.columns
        w.writerow(columns)
        for index in sorted(self.rows):
            w.writerow([cell(self.rows[index].get(c)) for c in columns])
        write_file(self.path, buf.getvalue())

    @property
    def failed(self) -> list:
        return [r for r in self.rows.values() if r["status"] != "ok"]
