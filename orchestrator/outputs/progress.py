"""Progress shown on long runs: a bar on stderr."""
from __future__ import annotations

import sys
import time


class Progress:
    """A progress bar on stderr: redrawn in place on a terminal, a line every 10 % otherwise."""

    def __init__(self, label: str, stream=None):
        self.label, self.stream = label, stream or sys.stderr
        self.every = 1 if self.stream.isatty() else 10
        self.shown = -1
        self.next = 0           # the first step that can show something new (the master calls every step)
        self.t0 = time.perf_counter()

    def __call__(self, k: int, n: int):
        if k < self.next and k != n:
            return
        pct = 100 * k // max(n, 1)
        if pct // self.every == self.shown // self.every and k != n:
            return
        self.shown = pct
        # the next step whose percentage reaches the next multiple of `every`: ceil(that * n / 100)
        self.next = -(-(pct // self.every + 1) * self.every * max(n, 1) // 100)
        bar = "#" * (pct // 4) + "-" * (25 - pct // 4)
        line = f"{self.label} [{bar}] {pct:3d}% step {k}/{n} {time.perf_counter() - self.t0:5.1f} s"
        if self.every == 1:
            self.stream.write("\r" + line + ("\n" if k == n else ""))
        else:
            self.stream.write(line + "\n")
        self.stream.flush()
