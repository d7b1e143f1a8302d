"""What the process owns outside Python: temporary folders, and how it leaves.

One home for two workarounds that concern the whole process rather than one FMU:

* :func:`temporary_folder` makes a folder (for an FMU's extraction) that is removed
  when the FMU is done with it or, at the latest, when the process leaves through
  :func:`leave` or normally (``atexit``).
* :func:`leave` ends the process without native teardown. pythonfmu 0.7's library
  has been seen to corrupt the heap while a process that used it exits, after every
  result was written (see README, known limitations); glibc then aborts with status
  134. The command line, the test session, the benchmarks and the examples leave
  through here once their output is flushed, so skipping the teardown loses nothing.
"""
from __future__ import annotations

import atexit
import os
import shutil
import sys
import tempfile

_FOLDERS: set = set()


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


def leave(code: int) -> None:
    """Remove our temporary folders, flush the standard streams and exit with ``code`` at once,
    without native teardown of the loaded FMU libraries."""
    remove_all_folders()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(code)
