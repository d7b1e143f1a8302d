"""A sweep's progress on stderr: runs done of the total, and each failure on a line of its own."""
from __future__ import annotations

import time


class SweepProgress:
    """Runs done / total on stderr, in the style of :class:`orchestrator.outputs.progress.Progress`; each
    failure on a line."""

    def __init__(self, total: int, stream=None):
        from ...outputs.progress import Progress

        self.bar = Progress("sweep", stream)
        self.total, self.done, self.failed = total, 0, 0

    def __call__(self, index: int, status: str) -> None:
        bar = self.bar
        self.done += 1
        if status != "ok":
            self.failed += 1
            bar.stream.write(("\n" if bar.every == 1 else "") + f"sweep: run {index} failed: {status}\n")
            bar.shown = -1   # redraw the bar below the failure
        pct = 100 * self.done // max(self.total, 1)
        if pct // bar.every == bar.shown // bar.every and self.done != self.total:
            return
        bar.shown = pct
        line = (f"sweep [{'#' * (pct // 4)}{'-' * (25 - pct // 4)}] {pct:3d}% run {self.done}/{self.total}"
                f"{f', {self.failed} failed' if self.failed else ''} {time.perf_counter() - bar.t0:5.1f} s")
        end = "\n" if self.done == self.total or bar.every != 1 else ""
        bar.stream.write(("\r" if bar.every == 1 else "") + line + end)
        bar.stream.flush()
