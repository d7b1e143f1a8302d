"""Starting the process that draws a run's figures (standard library only, so that the command line can
start it before it imports anything heavy).

That process spends its first half second importing matplotlib. ``delta-cosim run`` starts it first
thing (:func:`start_early`, from :func:`orchestrator.cli.entry`), before its own imports (numpy, fmpy:
a fifth of a second), so that on the native plant, whose loop is over in half a second, the figures are
made and warmed by the time the data comes; :class:`~orchestrator.outputs.plot_process.PlotProcess` takes
it over (:func:`take_early`), and starts one of its own when there is none.
"""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile

_EARLY = []


def launch():
    """(the drawing process, its stderr file, the CPUs this process may run on when it was kept off this
    one's core, else None); the process is None when it cannot be started. While the run goes, the drawing
    process runs on one CPU, not this one's (:func:`~orchestrator.common.process.other_cpu`);
    :meth:`PlotProcess.unpin` gives it back every CPU. (Pinning the run itself to the others as well was
    measured, and made the default path's loop slower, 1.65 s against 1.47 s at best of eight.)"""
    from ..common.process import cpus, other_cpu, pin

    err = tempfile.TemporaryFile()
    env = {**os.environ, "MPLBACKEND": "Agg"}       # a process of its own, which only writes files
    try:
        proc = subprocess.Popen([sys.executable, "-c", f"from {__package__}.plot_process import plot_from_pipe; "
                                 "plot_from_pipe()"], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                stderr=err, env=env, start_new_session=hasattr(os, "killpg"))
    except OSError:
        return None, err, None
    cpu = other_cpu()       # while the run goes, not on its core (process.other_cpu says why)
    mine = cpus() if cpu is not None and pin(proc.pid, {cpu}) else None
    return proc, err, mine


def start_early() -> None:
    """Start the drawing process now, for the next :class:`PlotProcess` to take (:func:`take_early`)."""
    if not _EARLY:
        _EARLY.append(launch())


def take_early():
    """What :func:`start_early` started (as :func:`launch` returns it), or None."""
    return _EARLY.pop() if _EARLY else None


def discard_early() -> None:
    """Stop a process :func:`start_early` started that nobody took (the command did not get to its run)."""
    while _EARLY:
        proc = _EARLY.pop()[0]
        if proc is not None:
            stop(proc)


def stop(proc) -> None:
    """Stop the drawing process ``proc`` and its forked half (a process group of their own), and wait for it."""
    import signal

    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except (AttributeError, OSError):
        proc.kill()
    proc.wait()
    try:
        proc.stdin.close()
    except OSError:
        pass
