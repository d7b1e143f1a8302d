"""What the process owns outside Python: temporary folders, and how it leaves.

One home for two workarounds that concern the whole process rather than one FMU:

* :func:`temporary_folder` makes a folder (for an FMU's extraction) that is removed
  when the FMU is done with it or, at the latest, when the process leaves through
  :func:`leave` or normally (``atexit``).
* :class:`InterruptHolder` holds Ctrl-C back while a run is being wound up (results
  flushed, FMUs terminated and freed), so that an interrupt at any moment never loses
  rows or leaves an FMU half closed.
* :func:`leave` ends the process at once, without native teardown. pythonfmu 0.7's library,
  loaded and never unloaded, releases its interpreter state twice in its exit-time destructors,
  a write into freed heap; glibc then sometimes aborts with status 134 after every result was
  written (README, known limitations). Our own FMUs carry a shim that prevents it
  (:mod:`fmus.pythonfmu_shim`); a pythonfmu FMU from elsewhere does not: once one is loaded
  (:func:`needs_hard_exit`), a process that ends normally, with any exit status, skips the C
  library's exit handlers by itself (:func:`skip_native_exit_handlers`, armed at exit), so a
  script or a notebook kernel needs no exit call of its own. The command line leaves through
  :func:`leave` once its output is flushed (after an interrupt it must; otherwise the teardown
  only costs time), and so do the test session and the benchmarks.
"""
from __future__ import annotations

import atexit
import contextlib
import os
import shutil
import signal
import sys
import tempfile
import threading

_FOLDERS: set = set()
_HARD_EXIT: list = []


def needs_hard_exit(reason: str = "") -> bool:
    """Note that a library needing a hard exit was loaded (``reason`` says which); True if any was."""
    if reason and reason not in _HARD_EXIT:
        _HARD_EXIT.append(reason)
    return bool(_HARD_EXIT)


def temporary_folder(prefix: str) -> str:
    """A new folder under the temporary directory, removed by :func:`remove_folder` or at exit."""
    folder = tempfile.mkdtemp(prefix=prefix)
    _FOLDERS.add(folder)
    return folder


def remove_folder(folder: str) -> None:
    """Remove a folder made by :func:`temporary_folder` (ignoring one that is gone)."""
    _FOLDERS.discard(folder)
    shutil.rmtree(folder, ignore_errors=True)


@atexit.register
def remove_all_folders() -> None:
    """Remove every folder still registered (runs at a normal exit and in :func:`leave`)."""
    for folder in list(_FOLDERS):
        remove_folder(folder)


class InterruptHolder:
    """Ctrl-C (SIGINT) and SIGTERM during a run: raised while the run goes (:meth:`watch`), noted but not
    raised while it is wound up (:meth:`hold`), the previous handlers back at :meth:`release`.

    ``received`` tells whether a signal arrived at all, ``signal_name`` which came first ("SIGINT",
    "SIGTERM"; None). It matters because an interrupt that lands inside an FMU's own Python code
    (pythonfmu) surfaces as that FMU's fmi2Fatal, often with no word of the interrupt in its log.
    SIGTERM (a job scheduler, ``timeout``, a container stopping) is raised as
    :class:`~orchestrator.common.errors.Terminated`, a KeyboardInterrupt, so that it is wound up as Ctrl-C
    is. Only the main thread can set signal handlers; elsewhere (a worker thread) this does nothing.
    """

    SIGNALS = ("SIGINT", "SIGTERM")

    def __init__(self):
        self.received, self.signal_name, self._previous = False, None, None

    def _install(self, handler) -> None:
        if threading.current_thread() is not threading.main_thread():
            return
        previous = {name: signal.signal(getattr(signal, name), handler) for name in self.SIGNALS}
        if self._previous is None:
            self._previous = previous

    def _note(self, signum, frame):
        self.received = True
        if self.signal_name is None:
            self.signal_name = signal.Signals(signum).name

    def _raise(self, signum, frame):
        self._note(signum, frame)
        raise interrupt(signum)

    def watch(self) -> None:
        self._install(self._raise)

    def hold(self) -> None:
        self._install(self._note)

    def interrupt(self) -> KeyboardInterrupt:
        """The exception for the signal received (KeyboardInterrupt, or Terminated for SIGTERM)."""
        return interrupt(signal.SIGTERM if self.signal_name == "SIGTERM" else signal.SIGINT)

    @contextlib.contextmanager
    def deferred(self):
        """While watching: a signal inside is noted, and raised on leaving (for work that must be
        done whole or not at all, such as handing a chunk of rows to every observer)."""
        before = self.received
        self.hold()
        try:
            yield
        finally:
            self.watch()
        if self.received and not before:
            raise self.interrupt()

    def release(self) -> None:
        if self._previous is not None:
            for name, previous in self._previous.items():
                signal.signal(getattr(signal, name), previous)
            self._previous = None


def interrupt(signum) -> KeyboardInterrupt:
    """KeyboardInterrupt for SIGINT, :class:`~orchestrator.common.errors.Terminated` for SIGTERM."""
    from .errors import Terminated

    return Terminated() if signum == signal.SIGTERM else KeyboardInterrupt()


def command_signals() -> None:
    """The command line's signals: from now on SIGTERM raises :class:`~orchestrator.common.errors.Terminated`
    (a KeyboardInterrupt) in the main thread, as Ctrl-C does, instead of killing the process without a word;
    and a file-size limit fails the write that passes it (EFBIG, said as such) instead of killing the
    process with SIGXFSZ."""
    signal.signal(signal.SIGTERM, _raise_interrupt)
    if hasattr(signal, "SIGXFSZ"):
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)


def _raise_interrupt(signum, frame):
    raise interrupt(signum)


def write_file(path, text: str) -> None:
    """Write a small text file whole or not at all (a temporary file renamed over it). A write that fails
    (a full disk) leaves no temporary file, and its OSError names ``path``."""
    tmp = f"{path}.tmp{os.getpid()}"
    try:
        with open(tmp, "w") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except OSError as exc:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise OSError(exc.errno, exc.strerror, str(path)) from None


def skip_native_exit_handlers() -> bool:
    """Make the C library's ``exit`` end the process at once with its status, skipping the exit handlers
    registered so far (the exit-time destructors of every loaded library, pythonfmu's among them); True if
    armed. Called at the end of a normal exit, once the interpreter's own exit work (``atexit``, flushed
    streams) is done or under way: glibc's ``on_exit`` runs ``_exit(status)`` before the handlers registered
    before it. Where the C library has no ``on_exit`` (not glibc), nothing is done: False."""
    import ctypes

    try:
        libc = ctypes.CDLL(None)
        on_exit, quick = libc.on_exit, libc._exit
    except (OSError, AttributeError):
        return False
    on_exit.argtypes, on_exit.restype = [ctypes.c_void_p, ctypes.c_void_p], ctypes.c_int
    return on_exit(ctypes.cast(quick, ctypes.c_void_p).value, None) == 0   # _exit(status), the argument unused


@atexit.register
def arm_quick_exit() -> None:
    """At a normal exit: skip the native teardown (:func:`skip_native_exit_handlers`) if a library that needs
    it was loaded (:func:`needs_hard_exit`). Registered at import, so it runs after every ``atexit``
    function registered later (they are called last in, first out)."""
    if needs_hard_exit():
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except (OSError, ValueError, AttributeError):
                pass
        skip_native_exit_handlers()


def leave(code: int, hard: bool = False) -> None:
    """Exit with ``code``: normally, or, when :func:`needs_hard_exit` or ``hard``, at once after removing
    our temporary folders and flushing the standard streams, without native teardown.

    The command line always leaves hard once its outputs are written: after an interrupt it must (Ctrl-C
    may have landed while a module was being imported, and a process left that way has been seen to
    kill itself with SIGINT while it finalises), and otherwise the teardown only costs time."""
    if not (hard or needs_hard_exit()):
        sys.exit(code)
    remove_all_folders()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(code)


def other_cpu(current=None, allowed=None):
    """A CPU for a helper process of the run (results.csv's writer, the plots' drawer): one this process
    may run on, other than the one it runs on now (the next in its allowed set); None when it has no
    other, or where that cannot be told (not Linux).

    Left to itself, Linux wakes a helper on the CPU of the process that woke it (the run writing to its
    pipe), so that the run and its helper share one core while the other idles: measured on 2 cores,
    the run then waited 50-90 ms for results.csv's writer, which had fallen a megabyte behind. ``current``
    and ``allowed`` are for tests (default: read from ``/proc/self/stat`` and the process's affinity)."""
    if allowed is None:
        allowed = cpus()
    if allowed is None:
        return None
    try:
        if current is None:
            with open("/proc/self/stat", "rb") as stat:      # field 39, "processor": the CPU it last ran on
                current = int(stat.read().rsplit(b")", 1)[1].split()[36])
    except (AttributeError, OSError, ValueError, IndexError):
        return None
    order = sorted(allowed)
    if len(order) < 2:
        return None
    return order[(order.index(current) + 1) % len(order)] if current in order else order[-1]


def pin(pid: int, cpus) -> bool:
    """Let process ``pid`` (0: this one) run only on ``cpus`` (a set of CPU numbers); False where that cannot
    be done (not Linux, the process gone, the set refused): the process then runs where it did."""
    try:
        os.sched_setaffinity(pid, cpus)
        return True
    except (AttributeError, OSError, ValueError):
        return False


def cpus():
    """The CPUs this process may run on (a set), or None where that cannot be told."""
    try:
        return os.sched_getaffinity(0)
    except (AttributeError, OSError):
        return None
