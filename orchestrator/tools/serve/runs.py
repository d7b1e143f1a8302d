"""The runs of a ``serve`` session, on the server's side: one at a time, each in its own process.

:class:`Runs` starts a run's process (:func:`.worker.work`, spawned), sends it the page's commands and, polled
by the server, takes what it says: the rows into a :class:`~.traces.Trace`, its gains, events, pauses and
outcome into the :class:`Run`. A process that dies without a word is a failed run that says so. Knows no Bokeh:
the page reads the runs.
"""
from __future__ import annotations

import multiprocessing
import re
import time
from dataclasses import dataclass, field
from pathlib import Path

from .traces import Trace

FINAL = ("done", "stopped", "failed")


@dataclass
class Run:
    """One run: its number, label, folder, what it was asked to run, and all it has said so far."""
    number: int
    label: str
    folder: Path
    request: dict
    state: str = "starting"          #: starting, running, paused, done, stopped or failed
    time: float = None               #: the last row's time, s
    stop: float = None               #: the scenario's stop time, s
    spec: dict = field(default_factory=dict)     #: the scenario's [metrics] (which signals are the robot's)
    trace: Trace = None
    gains_instance: str = None
    gains: dict = field(default_factory=dict)    #: {"Kp[1]": value, ...}, the latest
    events: list = field(default_factory=list)   #: (t s, variable, old, new), as events.csv holds them
    notices: list = field(default_factory=list)  #: lines about refused changes
    error: str = ""                  #: a failed run's one line; a stopped run's message
    metrics: dict = None
    summary: str = ""
    files: list = field(default_factory=list)

    @property
    def active(self) -> bool:
        return self.state not in FINAL


def slug(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "-", name).strip("-.") or "run"


class Runs:
    """The session's runs (see the module docstring); ``root``: the served folder, runs go to root/out/serve/."""

    def __init__(self, root: Path, fmu_dir: str):
        self.root, self.fmu_dir = Path(root).resolve(), fmu_dir
        self.out = self.root / "out" / "serve"
        self.runs: list = []
        self._conn = self._process = None
        self._context = multiprocessing.get_context("spawn")
        self._spare = None          # (pipe, process) of the next run's process, started ahead (worker.spare)
        self._closing = False       # shutdown has begun: no spare is started any more
        self._ending = []           # processes of ended runs, not yet reaped
        self.watch = self.unwatch = None   # watch(pipe) / unwatch(pipe): an event loop's, to poll when it has data
        self.listeners = []         # called when a run ends (each page: refresh now, not at its next tick)

    def ready(self) -> None:
        """Start the next run's process now, so that a click runs in a process already up (a fifth to a half of
        a second sooner). Called when the server starts and when a run ends, never while one goes."""
        if not self._closing and (self._spare is None or not self._spare[1].is_alive()):
            self._spare = self._spawn()

    def _spawn(self):
        from .worker import spare

        ours, theirs = self._context.Pipe()
        process = self._context.Process(target=spare, args=(theirs,), name="delta-cosim serve run", daemon=True)
        process.start()
        theirs.close()
        return ours, process

    @property
    def current(self):
        return self.runs[-1] if self.runs else None

    def _next_number(self) -> int:
        taken = [int(m.group(1)) for p in (self.out.iterdir() if self.out.is_dir() else ())
                 if (m := re.match(r"(\d+)-", p.name))]
        return max(taken + [r.number for r in self.runs] + [0]) + 1

    def start(self, request: dict) -> Run:
        """Start a run of ``request`` (``scenario``, ``plant``, ``mode``, ``stop_time``, ``realtime``; paths
        already checked to be under the folder); RuntimeError while another one runs."""
        if self.current is not None and self.current.active:
            raise RuntimeError(f"run {self.current.number} is still going: stop it first")
        number = self._next_number()
        label = slug(Path(request.get("scenario") or "star").stem)
        folder = self.out / f"{number}-{label}"
        request = dict(request, folder=str(folder), fmu_dir=str(self.fmu_dir))
        run = Run(number, label, folder, request)
        ready = self._spare is not None and self._spare[1].is_alive()
        ours, process = self._spare if ready else self._spawn()
        self._spare = None
        ours.send(request)
        self._conn, self._process = ours, process
        if self.watch is not None:
            self.watch(ours)
        self.runs.append(run)
        return run

    def command(self, *message) -> bool:
        """Send ``message`` ("pause", "resume", "stop", or "set", instance, variable, value) to the current run;
        False when no run is going."""
        run = self.current
        if run is None or not run.active or self._conn is None:
            return False
        try:
            self._conn.send(message)
        except OSError:             # BrokenPipeError among them
            return False
        return True

    def poll(self) -> None:
        """Take everything the current run's process has said; a process that ended without its last word (killed,
        crashed) ends its run as failed, saying so."""
        run, conn = self.current, self._conn
        if run is None or conn is None:
            return
        ended = False
        try:
            while conn.poll():
                self._take(run, conn.recv())
        except (EOFError, OSError):      # its end of the pipe is closed: it has ended
            ended = True
        if run.active and (ended or not self._process.is_alive()):
            self._process.join(timeout=1.0)
            run.state = "failed"
            run.error = f"the run's process ended (exit code {self._process.exitcode}) before the run did"
        if not run.active:
            self._close()
            self.ready()
            for listener in list(self.listeners):
                listener()

    def _take(self, run: Run, message) -> None:
        kind = message[0]
        if kind == "scenario":
            run.spec, run.stop = message[1:]
        elif kind == "gains":
            run.gains_instance, run.gains = message[1], dict(message[2])
        elif kind == "start":
            run.trace, run.state = Trace(message[1]), "running"
        elif kind == "rows":
            run.trace.add(message[1], message[2])
            run.time = float(message[1][-1])
        elif kind == "paused":
            run.state = "paused"
        elif kind == "resumed":
            run.state = "running"
        elif kind == "event":
            t, name, old, new = message[1:]
            run.events.append((t, name, old, new))
            run.gains[name.split(".", 1)[1]] = new
        elif kind == "refused":
            run.notices.append(f"t = {message[1]:.6g} s: {message[2]} not changed: {message[3]}")
        elif kind == "done":
            run.state, run.metrics, run.summary, run.files = "done", message[1], message[2], message[3]
        elif kind in ("stopped", "failed"):
            run.state, run.error, run.files = kind, message[1], message[2]
            metrics = run.folder / "metrics.json"
            if metrics.is_file():
                import json

                run.metrics = json.loads(metrics.read_text())

    def _close(self) -> None:
        """Let go of the ended run's pipe and process; the process, which leaves at once after its last word, is
        reaped later (:meth:`_reap`), never waited for here: the server's loop goes on."""
        if self._process is not None:
            self._ending.append(self._process)
        if self._conn is not None:
            if self.unwatch is not None:
                self.unwatch(self._conn)
            self._conn.close()
        self._conn = self._process = None
        self._reap()

    def _reap(self) -> None:
        self._ending = [p for p in self._ending if p.is_alive()]     # is_alive reaps an ended one

    def shutdown(self, wait: float = 20.0) -> None:
        """Stop the current run (Stop, then SIGTERM, then SIGKILL) and wait for its process, and the spare one's:
        none is left."""
        self._closing = True
        if self._spare is not None:
            conn, spare = self._spare
            self._spare = None
            _end(conn, spare)
        process = self._process
        if process is not None and process.is_alive():
            self.command("stop")
            deadline = time.monotonic() + wait
            while process.is_alive() and time.monotonic() < deadline:
                self.poll()                  # the run's last rows and word: it never blocks on a full pipe
                process.join(timeout=0.05)
        if process is not None:
            _gone(process, 0.0)
        self.poll()
        self._close()
        for ended in self._ending:
            _gone(ended, 10.0)
        self._ending = []


def _gone(process, grace: float) -> None:
    """``process`` left within ``grace`` s, else made to leave: SIGTERM (5 s more), then SIGKILL."""
    process.join(timeout=grace)
    if process.is_alive():
        process.terminate()
        process.join(timeout=5)
    if process.is_alive():
        process.kill()
        process.join()


def _end(conn, process) -> None:
    """A spare run process told to leave (None), then made to."""
    try:
        conn.send(None)
    except OSError:
        pass
    _gone(process, 10.0)
    conn.close()
