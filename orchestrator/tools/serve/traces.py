"""A live signal store that stays the size of a screen: rows thinned by halves as they come.

A :class:`Trace` keeps at most ``2 * width`` rows: past that it keeps every other one and from then on one row in
two more of those that come (its ``stride`` doubles). A 1 h run holds as many points as the star. A reader that
streams from it remembers (``generation``, rows read): a new generation means the rows were thinned, and the
reader takes them all again (a full replace, a few times per run); else it takes the rows past those it read.
"""
from __future__ import annotations

import numpy as np

SCREEN_POINTS = 1000
"""Points per line, about a wide plot's width in pixels: a trace holds between this and twice this."""


class Trace:
    """Times (s) and rows (one column per signal) of a run, thinned to the screen (see the module docstring)."""

    def __init__(self, names, width: int = SCREEN_POINTS):
        self.names, self.width = list(names), int(width)
        self.time = np.zeros(0)
        self.rows = np.zeros((0, len(self.names)))
        self.stride, self.generation = 1, 0
        self._seen = 0           # rows offered so far: row i is kept when i is a multiple of the stride

    def __len__(self) -> int:
        return len(self.time)

    def add(self, times, rows) -> None:
        """Rows at ``times`` (s), in order, after those already added."""
        times, rows = np.asarray(times, dtype=float), np.asarray(rows, dtype=float).reshape(len(times), -1)
        first, self._seen = self._seen, self._seen + len(times)
        if self.stride > 1:
            keep = np.arange((-first) % self.stride, len(times), self.stride)
            times, rows = times[keep], rows[keep]
        self.time = np.concatenate([self.time, times])
        self.rows = np.vstack([self.rows, rows])
        while len(self.time) > 2 * self.width:      # kept: rows 0, s, 2s, ...; then 0, 2s, 4s, ...
            self.time, self.rows = self.time[::2], self.rows[::2]
            self.stride *= 2
            self.generation += 1

    def column(self, name: str) -> np.ndarray:
        return self.rows[:, self.names.index(name)]

    def since(self, generation: int, read: int) -> tuple:
        """(replace, start): whether a reader at (``generation``, ``read`` rows) must take every row again, and
        the first row it has not read."""
        if generation != self.generation or read > len(self.time):
            return True, 0
        return False, read
