"""A study's progress on stderr: trials done of the total, the best feasible objective so far and how many
trials were infeasible, in the style of :class:`orchestrator.outputs.progress.Progress`."""
from __future__ import annotations

import time


class TuneProgress:
    """Called with each finished trial and the study so far (:class:`~orchestrator.tools.tune.study.Study`)."""

    def __init__(self, total: int, objective: str, stream=None):
        from ...outputs.progress import Progress

        self.bar = Progress("tune", stream)
        self.total, self.objective, self.done, self.infeasible = total, objective, 0, 0

    def __call__(self, trial, study) -> None:
        from .spec import UNITS

        bar, best = self.bar, study.best
        self.done += 1
        self.infeasible += not trial.outcome.feasible
        pct = 100 * self.done // max(self.total, 1)
        if pct // bar.every == bar.shown // bar.every and self.done != self.total:
            return
        bar.shown = pct
        _, shown, scale = UNITS[self.objective]
        found = (f"best {best.outcome.objective * scale:.4g} {shown} (trial {best.number})" if best is not None
                 else "no feasible trial yet")
        line = (f"tune [{'#' * (pct // 4)}{'-' * (25 - pct // 4)}] {pct:3d}% trial {self.done}/{self.total}, "
                f"{found}, {self.infeasible} infeasible {time.perf_counter() - bar.t0:5.1f} s")
        bar.stream.write(("\r" + line + ("\n" if self.done == self.total else "")) if bar.every == 1 else line + "\n")
        bar.stream.flush()
