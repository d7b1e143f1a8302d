"""A fit's progress on stderr: the co-simulations run so far, the best cost so far and the time, redrawn in place
on a terminal, a line every 10 batches otherwise, closed with a newline by :meth:`FitProgress.close`."""
from __future__ import annotations

import sys
import time


class FitProgress:
    """Called with the co-simulations run so far after each batch (a candidate, or a Jacobian's columns)."""

    def __init__(self, stream=None):
        self.stream, self.t0, self.batches, self.drawn = stream or sys.stderr, time.perf_counter(), 0, False

    def __call__(self, count: int) -> None:
        self.batches += 1
        tty = self.stream.isatty()
        if not tty and self.batches % 10:
            return
        line = f"identify: {count} co-simulations, {self.batches} batches {time.perf_counter() - self.t0:6.1f} s"
        self.stream.write(("\r" + line) if tty else line + "\n")
        self.stream.flush()
        self.drawn = tty

    def close(self) -> None:
        """End the line a terminal's bar is on."""
        if self.drawn:
            self.stream.write("\n")
            self.stream.flush()
            self.drawn = False
