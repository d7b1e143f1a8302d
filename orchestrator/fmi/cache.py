"""Our cache folder: what one run can leave for the next, keyed by content, never beside the user's files.

* :func:`extraction`: an FMU file extracted once and reused by every later run, keyed by the
  SHA-256 of the file (a changed file is a new key, so a new extraction). The extraction is made
  in a temporary folder inside the cache and renamed into place, so a folder under its key is
  always complete, also when two processes extract the same file at once. Only for FMUs whose
  policy shares one extraction per process (pythonfmu's: :mod:`orchestrator.fmi.policy`); their
  own Python code is compiled to bytecode in the extraction once (:func:`compile_sources`), not on every
  run, also where PYTHONDONTWRITEBYTECODE keeps the interpreter from writing it.

The folder is ``$DELTA_COSIM_CACHE`` if set, else ``$XDG_CACHE_HOME/delta-cosim``, else
``~/.cache/delta-cosim``; extractions go to its ``extracted/``. When it cannot be written the
caller goes without (a temporary extraction, removed when the process leaves). At most
:data:`KEEP_EXTRACTIONS` extractions are kept; the least recently used go first, but never one in use:
each process that uses an extraction holds a shared lock (``flock``) on its marker file until it
exits, and the pruning takes an extraction only under an exclusive lock, which it cannot get while
any process holds the shared one. (Without the lock, a process building and running other versions
of an FMU pruned the extraction a second process was still loading: "cannot open shared object".)
"""
from __future__ import annotations

import fcntl
import hashlib
import os
import shutil
import tempfile
import time
from pathlib import Path

from components.cache_folder import cache_folder

KEEP_EXTRACTIONS = 40
_DONE = ".delta-cosim-extracted"
_COMPILED = ".delta-cosim-compiled"
_HELD = {}
"""{extraction folder: the open marker file whose shared lock this process holds until it exits}."""


def folder() -> Path:
    """The cache folder (not necessarily existing yet): :func:`components.cache_folder.cache_folder`."""
    return cache_folder()


def file_digest(path) -> str:
    """SHA-256 of the file's bytes (hex)."""
    with open(path, "rb") as fh:
        return hashlib.file_digest(fh, "sha256").hexdigest()


def extraction(path, extract):
    """The folder of the FMU file at ``path`` extracted in the cache (a str), made with
    ``extract(fmu, unzipdir)`` when it is not there yet; None when the cache cannot be written.
    The folder stays in place while this process lives (:func:`_hold`)."""
    path = Path(path)
    target = folder() / "extracted" / f"{path.stem}-{file_digest(path)[:32]}"
    for _ in range(3):      # another process may prune the folder between finding it and holding it
        if (target / _DONE).is_file() and _hold(target):
            _touch(target)
            if not (target / _COMPILED).is_file():      # made before the bytecode was compiled in
                compile_sources(target)
            return str(target)
        if not _extract_into(target, path, extract):
            return None
        if _hold(target):
            _prune(target.parent, keep=target)
            return str(target)
    return None


def _extract_into(target: Path, path: Path, extract) -> bool:
    """Extract ``path`` into a hidden folder beside ``target`` and rename it into place; False when the
    cache cannot be written. Another process's extraction already in place is as good as ours."""
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        work = tempfile.mkdtemp(prefix=f".{path.stem}-", dir=target.parent)
    except OSError:
        return False
    try:
        extract(str(path), unzipdir=work)
        compile_sources(Path(work))
        Path(work, _DONE).write_text(f"{path}\n")
        os.rename(work, target)
    except OSError:
        shutil.rmtree(work, ignore_errors=True)
        return (target / _DONE).is_file()      # not another process's extraction: no cache here
    except BaseException:
        shutil.rmtree(work, ignore_errors=True)
        raise
    return True


def compile_sources(folder: Path) -> None:
    """Compile the Python files under ``folder``/resources to bytecode beside them (``__pycache__``), as
    an install does: a pythonfmu FMU imports its slave's modules from there on every instantiation, and
    compiling them from source took 60 ms of each run's instantiation where PYTHONDONTWRITEBYTECODE is set
    (the interpreter then never writes bytecode itself). A file that does not compile is left as it is: the
    FMU's own import reports it."""
    import compileall

    resources = folder / "resources"
    if resources.is_dir():
        try:
            compileall.compile_dir(str(resources), quiet=2)
        except OSError:
            return
    try:
        (folder / _COMPILED).touch()
    except OSError:
        pass


def _hold(target: Path) -> bool:
    """Take a shared lock on ``target``'s marker for the rest of this process; False when the folder went
    away meanwhile (a pruning process renamed it under its exclusive lock)."""
    if str(target) in _HELD:
        return True
    marker = target / _DONE
    try:
        fd = os.open(marker, os.O_RDONLY)
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_SH)
        if os.stat(marker).st_ino != os.fstat(fd).st_ino:
            raise FileNotFoundError(marker)
    except OSError:
        os.close(fd)
        return False
    _HELD[str(target)] = fd
    return True


def release(extraction_folder) -> None:
    """Let go of an extraction this process no longer loads (its FMUs are freed): the cache may prune it
    from now on. Without it, the hold lasts until the process exits."""
    fd = _HELD.pop(str(extraction_folder), None)
    if fd is not None:
        os.close(fd)


def _touch(target: Path) -> None:
    try:
        os.utime(target / _DONE)
    except OSError:
        pass


def _prune(parent: Path, keep: Path) -> None:
    """Remove the least recently used extractions beyond :data:`KEEP_EXTRACTIONS` (never ``keep``, never one
    any process holds), and what a process that died while extracting left (a hidden folder over an hour old)."""
    try:
        entries, now = [], time.time()
        for p in parent.iterdir():
            marker = p / _DONE
            if p != keep and str(p) not in _HELD and marker.is_file():
                entries.append((marker.stat().st_mtime, p))
            elif p.name.startswith(".") and now - p.stat().st_mtime > 3600:
                shutil.rmtree(p, ignore_errors=True)
    except OSError:
        return
    for _, p in sorted(entries)[:max(0, len(entries) + 1 - KEEP_EXTRACTIONS)]:
        _remove_unused(p)


def _remove_unused(p: Path) -> None:
    """Remove the extraction ``p`` if no process holds it: under an exclusive lock on its marker, it is first
    renamed to a hidden name (so no process finds it any more), then deleted."""
    try:
        fd = os.open(p / _DONE, os.O_RDONLY)
    except OSError:
        return
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        gone = p.with_name(f".{p.name}-pruned-{os.getpid()}")
        os.rename(p, gone)
    except OSError:         # held by a process (BlockingIOError), or already gone
        return
    finally:
        os.close(fd)
    shutil.rmtree(gone, ignore_errors=True)
