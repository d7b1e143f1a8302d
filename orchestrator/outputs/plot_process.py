"""The run's figures drawn by a second process, so that little of their cost is left after the run's loop.

That process is started before the run and, while the run goes, imports matplotlib, makes the figures
from the plot spec (:meth:`PlotProcess.prepare`), draws each once on stand-in data to warm matplotlib's
caches (:class:`~orchestrator.outputs.figures.RunFigure`) and forks, so that one copy of it draws each half
of the figures on its own core. What is left once the data comes is filling the lines and drawing.
"""
from __future__ import annotations

import os
import pickle
import signal
import struct
import sys
from pathlib import Path

from ..common.process import cpus, pin
from . import figures, plots

_HEADER = struct.Struct("<cq")
"""A message's header: its kind (b"P": figures to prepare, b"D": the data to draw), its length."""


class PlotProcess:
    """:func:`~orchestrator.outputs.figures.run_plots` in a second process, started before the run.

    Send it what the figures are (:meth:`prepare`) as soon as that is known, then the data
    (:meth:`run_plots`). A process that cannot be started leaves the drawing to this one. Ctrl-C is for
    the run: the drawing process ignores it; it is stopped when the run does not get to its plots
    (:meth:`close`), and leaves when its input closes with no data sent (this process gone).
    """

    def __init__(self):
        from . import plot_launch

        self._prepared = None
        self._proc, self._err, self._cpus = plot_launch.take_early() or plot_launch.launch()
        # _cpus: this process's CPUs, while the drawing process is kept off the run's core

    def _send(self, kind: bytes, message) -> None:
        data = pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL)
        try:
            self._proc.stdin.write(_HEADER.pack(kind, len(data)) + data)
            self._proc.stdin.flush()
        except BrokenPipeError:          # it has died: run_plots says why
            pass

    def prepare(self, spec: dict, out_dir, waypoints=None, label: str = "") -> None:
        """Let the drawing process make the figures that :meth:`run_plots` with these arguments will draw."""
        if self._proc is not None:
            self._prepared = (spec, str(out_dir), waypoints, label)
            self._send(b"P", (spec, waypoints, label))

    def run_plots(self, data, spec: dict, out_dir, waypoints=None, label: str = "") -> list:
        """As :func:`~orchestrator.outputs.figures.run_plots`, drawn by the other process; waits until every
        file is written. Figures prepared with other arguments are made anew."""
        if self._proc is None:
            return figures.run_plots(data, spec, out_dir, waypoints, label)
        idle(False, self._proc.pid)     # it may be warming a figure still: the rest is not on idle CPU
        self.unpin()                    # and it draws on every CPU this process may use (its forked half too)
        if not _same(self._prepared, (spec, str(out_dir), waypoints, label)):
            self._send(b"P", (spec, waypoints, label))
        self._send(b"D", (data, str(out_dir)))
        try:
            self._proc.stdin.close()
        except BrokenPipeError:
            pass
        if self._proc.stdout.read(1) != b"0":        # a drawing failed, or the process died
            self._proc.wait()
            self._err.seek(0)
            said = self._err.read().decode(errors="replace").strip()[-2000:]
            failure = _write_failure(said)
            if failure is not None:
                raise failure
            raise RuntimeError(f"the process drawing the plots in {out_dir} failed: {said or self._proc.returncode}")
        import threading

        # the files are written; the process leaves on its own, and is waited for by a thread, not the run
        threading.Thread(target=self._proc.wait, daemon=True).start()
        self._proc = None
        return [Path(out_dir) / name for name in figures.file_names(spec)]

    @property
    def pid(self):
        """The drawing process's id (None: there is none, or it has written its files)."""
        return None if self._proc is None else self._proc.pid

    def unpin(self) -> None:
        """Let the drawing process run on every CPU this one may: it was kept off the run's core while
        the run went (:func:`~orchestrator.outputs.plot_launch.launch`); :meth:`run_plots` calls this."""
        if self._proc is not None and self._cpus:
            pin(self._proc.pid, self._cpus)

    def close(self) -> None:
        """Stop the drawing process, which has nothing to draw (the run did not get to its plots); it may
        still be importing matplotlib, which is not worth waiting for. Its forked half, if any, goes with it
        (they are a process group of their own)."""
        if self._proc is not None:
            from .plot_launch import stop

            stop(self._proc)
            self._proc = None


def _same(a, b) -> bool:
    """Whether two (spec, out_dir, waypoints, label) are the same figures (waypoints: arrays or lists)."""
    return a is not None and pickle.dumps(a) == pickle.dumps(b)


def _read(stream):
    """The next message on ``stream``: (kind, header and pickled message as read), or None at its end."""
    head = stream.read(_HEADER.size)
    if len(head) < _HEADER.size:
        return None
    kind, size = _HEADER.unpack(head)
    return kind, head + stream.read(size)


def _message(raw: bytes):
    """The message that :func:`_read` read as ``raw``."""
    return pickle.loads(memoryview(raw)[_HEADER.size:])


def _waiting(stream) -> bool:
    """Whether ``stream`` has input to read now (where that cannot be told: no)."""
    try:
        import select

        return bool(select.select([stream], [], [], 0)[0])
    except (ImportError, OSError, ValueError):
        return False


def plot_from_pipe() -> None:
    """The drawing process's main: import matplotlib, then follow the messages on stdin (none: leave).

    A message ``P`` (spec, waypoints, label) shares the figures out and forks: the copy makes and warms
    its half and gets the data through a pipe from this process, which then makes and warms its own
    half (one after the other, so that the run keeps a core to itself; each process makes its figures
    after the fork, so that drawing them copies no page of the other's). A message ``D`` (data, out_dir)
    draws them. Once every file is written it says so on stdout (``0``; ``1``: a drawing failed,
    on stderr), which is what the run waits for, not for this process to end; it then leaves with
    ``os._exit`` (the files are closed by then; the interpreter's teardown of matplotlib is not needed)."""
    import gc

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)      # for the run, which stops this process itself
    if hasattr(signal, "SIGXFSZ"):                     # a size limit fails the write (said), not this process
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    gc.disable()            # short-lived: collections would only cost time (matplotlib's import included), memory stays small
    plots.pyplot()
    stdin = sys.stdin.buffer
    message, child, to_child, done, mine = _read(stdin), None, None, None, []
    code = 0
    try:
        while message is not None:
            kind, raw = message
            if kind == b"P":
                if child is not None:    # prepared anew: the copy made for the old figures is not needed
                    os.close(to_child)
                    os.close(done)
                    os.waitpid(child, 0)
                    child = None
                spec, waypoints, label = _message(raw)
                mine, theirs = _share(figures.run_figure_list(spec, label, waypoints))
                if theirs and hasattr(os, "fork"):
                    data_end, to_child = os.pipe()
                    ready_end, ready = os.pipe()
                    done, done_there = os.pipe()
                    child = os.fork()
                    if child == 0:
                        for end in (to_child, ready_end, done):
                            os.close(end)
                        _draw_in_copy(theirs, data_end, ready, done_there)
                    for end in (data_end, ready, done_there):
                        os.close(end)
                    _wait_for(stdin, ready_end)      # its half warmed (or it is gone), or the data is in
                    os.close(ready_end)
                else:
                    mine = mine + theirs
                _make_and_warm(mine, stdin)
            elif kind == b"D":
                if child is not None:        # as read: the copy unpickles it while this process does
                    idle(False, child)
                    mine_now = cpus()        # the CPUs the run gave this process back with the data
                    if mine_now:
                        pin(child, mine_now)
                    end, to_child = to_child, None
                    with os.fdopen(end, "wb") as pipe:
                        pipe.write(raw)
                data, out_dir = _message(raw)
                for figure in mine:
                    figure.draw(data, out_dir)
                break
            message = _read(stdin)
    except BaseException as exc:
        _say_failure(exc)
        code = 1
    if child is not None:
        if to_child is not None:
            os.close(to_child)
        code = code or (0 if os.read(done, 1) == b"0" else 1)     # nothing: it died
    sys.stderr.flush()
    try:
        os.write(sys.stdout.fileno(), b"0" if code == 0 else b"1")    # the files are written: the run goes on
    except OSError:                      # the run is gone: nobody to tell
        pass
    if child is not None:
        os.waitpid(child, 0)
    os._exit(code)


def _make_and_warm(made, data) -> None:
    """Make every figure of ``made``, then warm them, the heaviest first, until ``data`` has input (what is
    left is made at the draw); on idle CPU only (:func:`idle`), so that the run, which is going on
    meanwhile, is not slowed."""
    idle(True)
    try:
        for figure in made:
            if _waiting(data):
                return
            figure.prepare()
        for figure in sorted(made, key=lambda f: -f.weight):
            if _waiting(data):
                return
            figure.warm()
    finally:
        idle(False)


def idle(on: bool, pid: int = 0) -> None:
    """Run process ``pid`` (0: this one) only when a core would be idle otherwise (Linux's SCHED_IDLE), or
    as usual again. The drawing process warms its figures so, and whoever hands it the data first sets it
    back (the run for it, it for its forked half), so that it does not finish the figure it was warming on
    a busy machine's leftovers.

    A process may put one of the same user back from SCHED_IDLE to the usual policy at nice 0 without
    privileges (Linux 2.6.39 on). Where the policy is not there or not allowed, the process runs as it
    is: the warming then costs the run the CPU it takes."""
    try:
        os.sched_setscheduler(pid, os.SCHED_IDLE if on else os.SCHED_OTHER, os.sched_param(0))
    except (AttributeError, OSError):
        pass


def _wait_for(*streams) -> None:
    """Until one of ``streams`` (files or descriptors) has input or is closed (where that cannot be told: at once)."""
    try:
        import select

        select.select(streams, [], [])
    except (ImportError, OSError, ValueError):
        pass


def _draw_in_copy(theirs, data_end, ready, done) -> None:
    """The forked copy's main: make and warm ``theirs``, say so on ``ready`` (closed), then draw them with
    the data read from ``data_end`` (closed with none: leave) and say how that went on ``done``."""
    code = 0
    try:
        with os.fdopen(data_end, "rb") as pipe:
            _make_and_warm(theirs, pipe)
            os.close(ready)
            message = _read(pipe)
            if message is not None:
                data, out_dir = _message(message[1])
                for figure in theirs:
                    figure.draw(data, out_dir)
    except BaseException as exc:
        _say_failure(exc)
        code = 1
    sys.stderr.flush()
    try:
        os.write(done, b"0" if code == 0 else b"1")
    except OSError:                      # the other half is gone (stopped by the run): nobody to tell
        pass
    os._exit(code)


WRITE_FAILED = "delta-cosim: write failed\t"
"""How the drawing process says on stderr that a figure could not be written for want of room (then the
error number, the OS's words and the file, tab-separated): :meth:`PlotProcess.run_plots` raises that OSError."""


def _say_failure(exc: BaseException) -> None:
    """A drawing that failed, on stderr: a write without room as :data:`WRITE_FAILED`, anything else as its traceback."""
    import errno

    if isinstance(exc, OSError) and exc.errno in (errno.ENOSPC, errno.EFBIG, errno.EDQUOT) and exc.filename:
        sys.stderr.write(f"{WRITE_FAILED}{exc.errno}\t{exc.strerror}\t{exc.filename}\n")
        return
    import traceback

    traceback.print_exc()


def _write_failure(said: str):
    """The OSError a :data:`WRITE_FAILED` line in ``said`` tells of, or None."""
    for line in said.splitlines():
        if line.startswith(WRITE_FAILED):
            number, words, name = line[len(WRITE_FAILED):].split("\t", 2)
            return OSError(int(number), words, name)
    return None


def _share(made) -> tuple:
    """[RunFigure] -> two lists of about equal weight, the heaviest first."""
    halves, weights = ([], []), [0.0, 0.0]
    for figure in sorted(made, key=lambda f: -f.weight):
        side = 0 if weights[0] <= weights[1] else 1
        halves[side].append(figure)
        weights[side] += figure.weight
    return halves
