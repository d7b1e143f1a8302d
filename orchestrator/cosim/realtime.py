"""Real-time pacing for hardware-in-the-loop use: communication points held to the wall clock.

Communication point t_k is due at wall time W_k = W_0 + (t_k - t_0) / F (F the
real-time factor: 1 is real time, 2 twice as fast). The master calls the pacer at the
top of each point; the pacer waits until W_k, so outputs at t_k are released no earlier
than their time. The work of point k (reading, setting, stepping to t_(k+1)) must be done
by W_(k+1): when the pacer is called for point k + 1 later than that, the deadline of
point k was missed by the difference (its lateness), and the run goes on at once.
"""
from __future__ import annotations

import time


class Pacer:
    """Holds communication points to the wall clock and counts missed deadlines."""

    def __init__(self, step: float, factor: float = 1.0, clock=time.perf_counter, sleep=time.sleep):
        if not factor > 0.0:
            raise ValueError(f"the real-time factor {factor!r} must be a number > 0")
        self.period, self.factor = step / factor, factor
        self.clock, self.sleep = clock, sleep
        self.start = None
        self.missed, self.late_sum, self.late_max, self.points = 0, 0.0, 0.0, 0

    def __call__(self, k: int) -> None:
        now = self.clock()
        if self.start is None:
            self.start = now
        due = self.start + k * self.period
        self.points = k + 1
        if now > due:
            if k > 0:
                late = now - due
                self.missed += 1
                self.late_sum += late
                self.late_max = max(self.late_max, late)
            return
        while now < due:                     # sleep most of the way, then yield: sleep overshoots ~0.1 ms
            self.sleep(due - now - 5e-4 if due - now > 1e-3 else 0.0)
            now = self.clock()

    def postpone(self, seconds: float) -> None:
        """Every later deadline ``seconds`` later (a pause: the run goes on at its pace, not racing to catch up)."""
        if self.start is not None:
            self.start += seconds

    def report(self) -> dict:
        """For metrics.json: the factor, the points paced, the missed deadlines and their lateness (s)."""
        return {"factor": self.factor, "points": self.points, "missed_deadlines": self.missed,
                "lateness_max_s": self.late_max,
                "lateness_mean_s": self.late_sum / self.missed if self.missed else 0.0}
