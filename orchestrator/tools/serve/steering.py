"""The page's hand on a run, in the run's process: Pause, Resume, Stop and gains set between steps.

:class:`Steering` is the master's ``steer`` hook (:func:`orchestrator.cosim.master.run`). Every
:data:`POLL_EVERY` communication points (every point of a paced run) it reads what the page sent down the pipe; a
pause holds the run at the top of a point (its pacer, if any, is moved on by the time paused, so a paced run goes on at
its pace rather than racing to catch up); changed values go to the master, which sets them before
that point's exchange. Each change made is a row of the run folder's events.csv: ``time`` (s), ``variable``
(``instance.name``), ``old``, ``new``.
"""
from __future__ import annotations

import time

POLL_EVERY = 16
"""Communication points between looks at the pipe: 8 ms of simulated time at the star's 0.5 ms, a few
hundredths of a millisecond of wall time at full speed; one look is a poll() system call."""

EVENTS_HEADER = "time,variable,old,new\n"


class StopRequested(KeyboardInterrupt):
    """The page's Stop: the master winds the run up as for Ctrl-C (its rows kept, metrics.json written, its
    ``stopped_by`` "Stop")."""

    stopped_as = "Stop"


class Steering:
    """Pause, resume, stop and set, as the page asks (see the module docstring). ``conn``: the run's end of the
    pipe; ``events``: the events.csv file (written as changes are made, each row flushed); ``pacer``: the
    run's :class:`~orchestrator.cosim.realtime.Pacer`, or None."""

    def __init__(self, conn, events, pacer=None, every: int = POLL_EVERY):
        self.conn, self.pacer, self.every = conn, pacer, int(every)
        self.paused = self._holding = False
        self._events = open(events, "w", encoding="utf-8", newline="")
        self._events.write(EVENTS_HEADER)
        self._events.flush()
        self._changes = []

    def __call__(self, k: int, t: float):
        if k % self.every and self.pacer is None:       # a paced run looks at every point: it has the time
            return None
        self._read_all()
        if self.paused and not self._changes:
            self._hold(t)
        changes, self._changes = self._changes, []
        return changes

    def _read_all(self) -> None:
        try:
            while self.conn.poll():
                self._take(self.conn.recv())
        except (EOFError, OSError):         # the server is gone: stop, as its Stop would
            raise StopRequested("stopped: the server is gone") from None

    def _send(self, message) -> None:
        try:
            self.conn.send(message)
        except OSError:
            raise StopRequested("stopped: the server is gone") from None

    def _take(self, message) -> None:
        kind = message[0]
        if kind == "pause":
            self.paused = True
        elif kind == "resume":
            self.paused = False
        elif kind == "stop":
            raise StopRequested("stopped from the page")
        elif kind == "set":
            self._changes.append(tuple(message[1:4]))

    def _hold(self, t: float) -> None:
        """Paused at t (s): wait for Resume (or Stop), or for a change, which the master then sets and asks again
        at the same point (still paused: the run holds there)."""
        began = time.perf_counter()
        if not self._holding:
            self._send(("paused", t))
            self._holding = True
        while self.paused and not self._changes:
            try:
                waiting = self.conn.poll(0.05)
            except OSError:
                waiting = True
            if waiting:
                self._read_all()
        if self.pacer is not None:
            self.pacer.postpone(time.perf_counter() - began)
        if not self.paused:
            self._holding = False
            self._send(("resumed", t))

    def applied(self, t: float, name: str, old, new) -> None:
        self._events.write(f"{t!r},{name},{old!r},{new!r}\n")
        self._events.flush()
        self._send(("event", t, name, old, new))

    def refused(self, t: float, name: str, reason: str) -> None:
        self._send(("refused", t, name, reason))

    def close(self) -> None:
        self._events.close()
