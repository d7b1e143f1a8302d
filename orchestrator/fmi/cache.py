"""Our cache folder: what one run can leave for the next, keyed by content, never beside the user's files.

* :func:`extraction`: an FMU file extracted once and reused by every later run, keyed by the
  SHA-256 of the file (a changed file is a new key, so a new extraction). The extraction is made
  in a temporary folder inside the cache and renamed into place, so a folder under its key is
  always complete, also when two processes extract the same file at once. Only for FMUs whose
  policy shares one extraction per process (pythonfmu's: :mod:`orchestrator.fmi.policy`); their
  own Python code compiles into the extraction once, not on every run.

The folder is ``$DELTA_COSIM_CACHE`` if set, else ``$XDG_CACHE_HOME/delta-cosim``, else
``~/.cache/delta-cosim``; extractions go to its ``extracted/``. When it cannot be written the
caller goes without (a temporary extraction, removed when the process leaves). At most
:data:`KEEP_EXTRACTIONS` extractions are kept; the least recently used go first.
"""
from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
import time
from pathlib import Path

KEEP_EXTRACTIONS = 40
_DONE = ".delta-cosim-extracted"


def folder() -> Path:
    """The cache folder (not necessarily existing yet)."""
    return Path(os.environ.get("DELTA_COSIM_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache"), "delta-cosim"))


def file_digest(path) -> str:
    """SHA-256 of the file's bytes (hex)."""
    with open(path, "rb") as fh:
        return hashlib.file_digest(fh, "sha256").hexdigest()


def extraction(path, extract):
    """The folder of the FMU file at ``path`` extracted in the cache (a str), made with
    ``extract(fmu, unzipdir)`` when it is not there yet; None when the cache cannot be written."""
    root = folder()
    path = Path(path)
    target = root / "extracted" / f"{path.stem}-{file_digest(path)[:32]}"
    if (target / _DONE).is_file():
        _touch(target)
        return str(target)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        work = tempfile.mkdtemp(prefix=f".{path.stem}-", dir=target.parent)
    except OSError:
        return None
    try:
        extract(str(path), unzipdir=work)
        Path(work, _DONE).write_text(f"{path}\n")
        os.rename(work, target)
    except OSError:
        shutil.rmtree(work, ignore_errors=True)
        if not (target / _DONE).is_file():      # not another process's extraction: no cache here
            return None
    except BaseException:
        shutil.rmtree(work, ignore_errors=True)
        raise
    _prune(target.parent, keep=target)
    return str(target)


def _touch(target: Path) -> None:
    try:
        os.utime(target / _DONE)
    except OSError:
        pass


def _prune(parent: Path, keep: Path) -> None:
    """Remove the least recently used extractions beyond :data:`KEEP_EXTRACTIONS` (never ``keep``), and
    what a process that died while extracting left (a hidden folder over an hour old)."""
    try:
        entries, now = [], time.time()
        for p in parent.iterdir():
            marker = p / _DONE
            if p != keep and marker.is_file():
                entries.append((marker.stat().st_mtime, p))
            elif p.name.startswith(".") and now - p.stat().st_mtime > 3600:
                shutil.rmtree(p, ignore_errors=True)
    except OSError:
        return
    for _, p in sorted(entries)[:max(0, len(entries) + 1 - KEEP_EXTRACTIONS)]:
        shutil.rmtree(p, ignore_errors=True)
