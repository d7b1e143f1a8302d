"""The rows of a run, thinned, down the pipe to the page: a recorder observer in the run's process.

The recorder hands its observers the rows in chunks of 512 (:mod:`orchestrator.cosim.recording`); the feed
keeps every ``stride``-th row of the run and its last one (at most :data:`MAX_ROWS` over the whole run, so a 1 h
run sends no more than the star) and sends what it kept of each chunk as one message: a few tens of messages a
second at full speed, each a pickled float array.
"""
from __future__ import annotations

import numpy as np

from ...outputs.plots import numeric_rows

MAX_ROWS = 4_000
"""Rows sent over a whole run, at most (and its last row): twice what a page shows of a line (:mod:`.traces`),
small messages (a chunk of the star is about 11 kB) that the server takes as they come."""


class Feed:
    """Sends ``("start", names)``, then ``("rows", times, rows)`` per chunk (numpy arrays, s
    and the outputs' own units) down ``conn``."""

    def __init__(self, conn, max_rows: int = MAX_ROWS):
        self.conn, self.max_rows = conn, int(max_rows)
        self.stride, self.steps = 1, 0

    def start(self, names, steps, fmu_steps=None):
        self.stride, self.steps = max(1, -(-(steps + 1) // self.max_rows)), int(steps)
        try:
            self.conn.send(("start", list(names)))
        except OSError:
            self.conn = None

    def chunk(self, k, t, rows):
        k = np.asarray(k)
        keep = np.flatnonzero((k % self.stride == 0) | (k == self.steps)) if self.stride > 1 else slice(None)
        times = np.asarray(t, dtype=float)[keep]
        if len(times) and self.conn is not None:
            try:
                self.conn.send(("rows", times, numeric_rows(rows[keep])))
            except OSError:         # the server is gone: the run goes on to its end (the steering stops it)
                self.conn = None

    def finish(self, complete):
        pass
