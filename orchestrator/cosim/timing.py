"""Time spent in each FMU's calls, measured around the master's calls (for benchmarks).

``run(..., instrument=timer.wrap)`` wraps every loaded FMU in a :class:`TimedFmu`;
the master's algorithm is unchanged and knows nothing of the clock.
"""
from __future__ import annotations

import time


class Timer:
    """Accumulates wall time (s) per FMU instance."""

    def __init__(self, clock=time.perf_counter):
        self.seconds, self.clock = {}, clock

    def wrap(self, fmu):
        self.seconds.setdefault(fmu.name, 0.0)
        return TimedFmu(fmu, self)


class TimedFmu:
    """An FMU whose ``do_step`` and whose readers and writers add their wall time to a :class:`Timer`."""

    def __init__(self, fmu, timer: Timer):
        object.__setattr__(self, "_fmu", fmu)
        object.__setattr__(self, "_timer", timer)
        object.__setattr__(self, "do_step", self._timed(fmu.do_step))

    def __getattr__(self, name):
        return getattr(self._fmu, name)

    def __setattr__(self, name, value):
        setattr(self._fmu, name, value)     # e.g. the master's ``fmu.time``

    def _timed(self, fn):
        seconds, clock, name = self._timer.seconds, self._timer.clock, self._fmu.name

        def call(*args):
            c0 = clock()
            try:
                return fn(*args)
            finally:
                seconds[name] += clock() - c0
        return call

    def real_reader(self, names):
        return self._timed(self._fmu.real_reader(names))

    def reader(self, names):
        return self._timed(self._fmu.reader(names))

    def writer(self, names):
        return self._timed(self._fmu.writer(names))

    def real_writer(self, names):
        return self._timed(self._fmu.real_writer(names))
