"""A trial's Dask task (:func:`trial_task`): it hands the trial's runs to this worker's host process
(:mod:`orchestrator.tools.tune.host`), started on the worker's first trial and kept for the next ones.

The host is the sweep's isolation kept between trials: the FMU files are written into a folder of its own once
(:func:`orchestrator.tools.sweep.task.write_fmus`), and its FMUs are loaded once. A trial whose FMU crashes the
host, or that runs past its time-out, takes only itself with it: the host is ended (its whole process group),
the trial recorded with what happened (:func:`orchestrator.tools.sweep.task.crash`), and the worker's next trial
starts a new host. :func:`close_hosts` ends every host of this process (the study calls it on every worker).
Neither imports Dask.
"""
from __future__ import annotations

import atexit
import json
import os
import selectors
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

from ...common.process import remove_folder, temporary_folder
from ..sweep.task import crash, write_fmus
from .host import HOST

_HOSTS = {}
"""{(worker thread, study): Host} of this process."""
_CLOSED = set()
"""The studies whose hosts :func:`close_hosts` has ended: a task of theirs that starts later starts none."""
_LOCK = threading.Lock()
LOG_TAIL = 8192
"""Bytes of a host's stderr read to say how it ended."""


class HostGone(Exception):
    """The host process ended or was ended before it answered; the message says how."""


class Host:
    """One host process and its folder (FMU files, its stderr in host.log)."""

    def __init__(self, fmus: dict):
        self.folder = Path(temporary_folder("delta-tune-host-"))
        write_fmus(self.folder, fmus)
        self.log = open(self.folder / "host.log", "w+")
        self.proc = subprocess.Popen([sys.executable, "-m", HOST, str(self.folder)], cwd=self.folder,
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self.log,
                                     start_new_session=True)
        self.buffer = b""

    def ask(self, request: dict, timeout=None) -> dict:
        """The host's answer to ``request``; TimeoutError after ``timeout`` s, HostGone when the process ends
        first."""
        try:
            self.proc.stdin.write((json.dumps(request) + "\n").encode())
            self.proc.stdin.flush()
        except (BrokenPipeError, OSError):
            raise HostGone(self._gone()) from None
        deadline = None if timeout is None else time.monotonic() + timeout
        fd = self.proc.stdout.fileno()
        with selectors.DefaultSelector() as sel:
            sel.register(fd, selectors.EVENT_READ)
            while b"\n" not in self.buffer:
                left = None if deadline is None else deadline - time.monotonic()
                if left is not None and left <= 0:
                    raise TimeoutError(f"still running after {timeout:g} s, stopped")
                if not sel.select(left):
                    continue
                data = os.read(fd, 1 << 20)
                if not data:
                    raise HostGone(self._gone())
                self.buffer += data
        line, self.buffer = self.buffer.split(b"\n", 1)
        return json.loads(line)

    def _gone(self) -> str:
        code = self.proc.wait()
        try:
            size = self.log.seek(0, os.SEEK_END)
            self.log.seek(max(size - LOG_TAIL, 0))
            said = self.log.read()
        except (OSError, ValueError):      # closed meanwhile (the study ended): say what the exit says
            said = ""
        return crash(code, said)

    def close(self, kill: bool = False) -> None:
        """End the process (EOF on its stdin; ``kill``: SIGKILL to its process group) and remove its folder."""
        try:
            if kill:
                os.killpg(self.proc.pid, signal.SIGKILL)
            else:
                self.proc.stdin.close()
            self.proc.wait(timeout=None if kill else 30)
        except (OSError, subprocess.TimeoutExpired):
            try:
                os.killpg(self.proc.pid, signal.SIGKILL)
            except OSError:
                pass
            self.proc.wait()
        finally:
            self.log.close()
            remove_folder(str(self.folder))


def hosts(study: str = None) -> list:
    """The host processes of this process (:class:`Host`), one per worker thread and study; of ``study`` only,
    if given."""
    with _LOCK:
        return [h for (_, s), h in _HOSTS.items() if study is None or s == study]


def close_hosts(study: str = None, kill: bool = False) -> int:
    """End the host processes of ``study`` (None: every one) in this process (``kill``: at once, not after the
    request each is on); a task of that study that starts later starts none. Returns how many were ended."""
    with _LOCK:
        if study is not None:
            _CLOSED.add(study)
        ended = [slot for slot in _HOSTS if study is None or slot[1] == study]
        hosts = [_HOSTS.pop(slot) for slot in ended]
    for host in hosts:
        host.close(kill)
    return len(hosts)


atexit.register(close_hosts)


def _host_for(fmus: dict, study: str) -> tuple:
    """(slot, this worker thread's host for ``study``, whether it was started now); (slot, None, False) once the
    study's hosts were closed. A host found dead is closed and replaced."""
    slot = (threading.get_ident(), study)
    with _LOCK:
        if study in _CLOSED:
            return slot, None, False
        host = _HOSTS.get(slot)
    if host is not None and host.proc.poll() is None:
        return slot, host, False
    if host is not None:
        host.close(kill=True)
    host = Host(fmus)
    with _LOCK:
        _HOSTS[slot] = host
    return slot, host, True


def trial_task(index: int, runs: list, fmus: dict, study: str, timeout=None, files=None) -> dict:
    """The Dask task of trial ``index`` of ``study`` (a name unique to it): its ``runs`` ([{"label", "document",
    "trace"}], FMUs by file name) answered by this worker's host for that study (started with the FMU files
    ``fmus``, {file name: bytes}), at most ``timeout`` s; ``files`` ({name: text}) are written beside the FMUs
    first.

    Returns {"index", "status" ("ok", or what ended the host), "runs" (the host's answer per run, [] when
    none), "start", "end" (wall clock, s since the epoch), "wall_time_s", "host_started", "worker"}. Never
    raises for a failed trial."""
    start, t0 = time.time(), time.perf_counter()
    slot, host, started = _host_for(fmus, study)
    status, answer = "ok", {"runs": []}
    if host is None:
        status = "not run: the study had ended"
    else:
        try:
            answer = host.ask({"runs": runs, "files": files or {}}, timeout)
        except TimeoutError as exc:
            status = f"timed out: {exc}"
        except HostGone as exc:
            status = str(exc)
    if status != "ok" and host is not None:
        with _LOCK:
            _HOSTS.pop(slot, None)
        host.close(kill=True)
    return {"index": index, "status": status, "runs": answer["runs"], "start": start, "end": time.time(),
            "wall_time_s": time.perf_counter() - t0, "host_started": started,
            "worker": f"{socket.gethostname()}:{os.getpid()}:{slot[0]}"}
