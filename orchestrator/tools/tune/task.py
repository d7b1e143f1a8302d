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
"""{(worker thread, the FMU set's key): Host} of this process."""
_LOCK = threading.Lock()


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
        self.log.seek(0)
        return crash(code, self.log.read())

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


def hosts() -> list:
    """The host processes of this process (:class:`Host`), one per worker thread and FMU set."""
    with _LOCK:
        return list(_HOSTS.values())


def close_hosts(kill: bool = False) -> int:
    """End every host process of this process (each worker's; ``kill``: at once, not after the request it is on);
    returns how many there were."""
    with _LOCK:
        hosts = list(_HOSTS.values())
        _HOSTS.clear()
    for host in hosts:
        host.close(kill)
    return len(hosts)


atexit.register(close_hosts)


def _host_for(fmus: dict, key: str) -> tuple:
    """(this worker thread's host for the FMU set ``key``, whether it was started now)."""
    slot = (threading.get_ident(), key)
    with _LOCK:
        host = _HOSTS.get(slot)
    if host is not None and host.proc.poll() is None:
        return slot, host, False
    host = Host(fmus)
    with _LOCK:
        _HOSTS[slot] = host
    return slot, host, True


def trial_task(index: int, runs: list, fmus: dict, key: str, timeout=None) -> dict:
    """The Dask task of trial ``index``: its ``runs`` ([{"label", "document", "trace"}], FMUs by file name)
    answered by this worker's host (started with the FMU files ``fmus``, {file name: bytes}, whose set ``key``
    names), at most ``timeout`` s.

    Returns {"index", "status" ("ok", or what ended the host), "runs" (the host's answer per run, [] when
    none), "start", "end" (wall clock, s since the epoch), "wall_time_s", "host_started", "worker"}. Never
    raises for a failed trial."""
    start, t0 = time.time(), time.perf_counter()
    slot, host, started = _host_for(fmus, key)
    status, answer = "ok", {"runs": []}
    try:
        answer = host.ask({"runs": runs}, timeout)
    except TimeoutError as exc:
        status = f"timed out: {exc}"
    except HostGone as exc:
        status = str(exc)
    if status != "ok":
        with _LOCK:
            _HOSTS.pop(slot, None)
        host.close(kill=True)
    return {"index": index, "status": status, "runs": answer["runs"], "start": start, "end": time.time(),
            "wall_time_s": time.perf_counter() - t0, "host_started": started,
            "worker": f"{socket.gethostname()}:{os.getpid()}:{slot[0]}"}
