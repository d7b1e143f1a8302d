"""The rows of a run, thinned, down the pipe to the page: a recorder observer in the run's process.

The recorder hands its observers the rows in chunks of 512 (:mod:`orchestrator.cosim.recording`); the feed
keeps every ``stride``-th row of the run (at most :data:`MAX_ROWS` of them over the whole run, so a 1 h run
sends no more than the star) and sends what it kept of each chunk as one message: a few tens of messages a
second at full speed, each a pickled float array.
"""
from __future__ import annotations

import numpy as np

MAX_ROWS = 20_000
"""Rows sent over a whole run, at most: the page thins again, to the screen."""


def numeric(rows) -> np.ndarray:
    """``rows`` as floats: an object array's numbers as they are, text and bytes as NaN."""
    if rows.dtype != object:
        return np.asarray(rows, dtype=float)
    return np.array([[float(v) if isinstance(v, (int, float)) else np.nan for v in r] for r in rows],
                    dtype=float).reshape(rows.shape)


class Feed:
    """Sends ``("start", names, steps, fmu_steps)``, then ``("rows", times, rows)`` per chunk (numpy arrays, s
    and the outputs' own units) down ``conn``."""

    def __init__(self, conn, max_rows: int = MAX_ROWS):
        self.conn, self.max_rows = conn, int(max_rows)
        self.stride = 1

    def start(self, names, steps, fmu_steps=None):
        self.stride = max(1, -(-(steps + 1) // self.max_rows))
        self.conn.send(("start", list(names), int(steps), dict(fmu_steps or {})))

    def chunk(self, k, t, rows):
        keep = np.flatnonzero(np.asarray(k) % self.stride == 0) if self.stride > 1 else slice(None)
        times = np.asarray(t, dtype=float)[keep]
        if len(times):
            self.conn.send(("rows", times, numeric(rows[keep])))

    def finish(self, complete):
        pass
