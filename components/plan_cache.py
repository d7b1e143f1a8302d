"""Plans kept on disk between runs: a planner whose settings were planned before does not plan again.

Planning the paper's star takes about 7 ms, but making the quintic spline needs
``scipy.interpolate``, whose import is about 0.35 s of a run's start-up (issue 16). A plan
loaded from here needs no scipy: :func:`cached_plan` returns the same (Reference,
PlanReport) as ``settings.plan_with_report(t_start)``, float for float.

Where
    Our cache folder (:func:`components.cache_folder.cache_folder`), subfolder ``plans/``. At most :data:`KEEP_PLANS` entries are kept: after a
    write the least recently used beyond that go (a hit touches its entry).

Key
    SHA-256 over every setting (the frozen PlannerSettings, its RobotParameters included,
    field by field with each value's type and exact repr), t_start (s), and the code that
    planned: the text of every module beside this one (in an FMU, the private package it
    carries, whose name is in the key too), the versions of numpy and scipy, and Python's.
    Any change of any of them is another key.

Entry
    A header, the SHA-256 of the payload, then the payload: a pickle of (Reference,
    PlanReport). It is loaded by an unpickler that admits only classes defined in this
    package's modules and numpy's array and scalar reconstruction, nothing else (no
    arbitrary pickle is loaded). An entry is written to a temporary file in the folder and
    renamed into place, so a reader sees a whole entry or none.

A cache problem is never a failure: an unwritable folder, a missing, truncated or corrupt
entry is a miss, the plan is made as before (and a bad entry written anew). A planning
error is raised as ``plan_with_report`` raises it, and nothing is kept.
"""
from __future__ import annotations

import dataclasses
import functools
import hashlib
import importlib
import importlib.util
import io
import math
import os
import pickle
import sys
import time
from pathlib import Path

import numpy as np

from .cache_folder import cache_folder
from .closed_loop import Reference
from .parameters import ParameterError
from .planner import PlannerSettings, PlanReport

KEEP_PLANS = 200
"""Entries kept in the folder (each a few tens of kB for the star)."""
FORMAT = b"delta-cosim plan 1\n"
"""Header of an entry; a new layout gets a new header (and, through this file's text, new keys)."""
SUFFIX = ".plan"
_STALE_TEMP_S = 3600.0
"""A temporary file older than this (s) is a write that never finished; pruning removes it."""
_PACKAGE = __name__.rpartition(".")[0]
_HERE = Path(__file__).resolve().parent
#: numpy's array, dtype and scalar reconstruction, under numpy 1's and numpy 2's module names
_NUMPY = {(module, name) for module in ("numpy.core.multiarray", "numpy._core.multiarray")
          for name in ("_reconstruct", "scalar")} | {
    ("numpy", "ndarray"), ("numpy", "dtype"), ("numpy.core.numeric", "_frombuffer"),
    ("numpy._core.numeric", "_frombuffer")}


def folder() -> Path:
    """The folder of the plan entries (not necessarily existing yet)."""
    return cache_folder() / "plans"


@functools.lru_cache(maxsize=1)
def code_version() -> str:
    """SHA-256 (hex) of what a plan is made by: this package's name and the text of its modules, the
    versions of numpy and scipy (scipy's read from its version file, without importing it) and Python's."""
    digest = hashlib.sha256(f"{_PACKAGE}\0{np.__version__}\0{sys.version}\0{sys.implementation.name}\0".encode())
    for path in sorted(_HERE.glob("*.py")):
        digest.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    spec = importlib.util.find_spec("scipy")
    locations = spec.submodule_search_locations if spec is not None else None
    try:
        scipy_version = Path(locations[0], "version.py").read_bytes() if locations else b"no scipy"
    except OSError:
        scipy_version = f"scipy at {locations[0]}, no version.py".encode()
    digest.update(scipy_version)
    return digest.hexdigest()


def _canonical(value) -> str:
    """Text naming ``value`` exactly: a dataclass field by field, a tuple or list item by item, anything else
    as its type and repr (a float's repr gives it back exactly; 1 and 1.0, or a numpy float, differ)."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        inner = ", ".join(f"{f.name}={_canonical(getattr(value, f.name))}" for f in dataclasses.fields(value))
        return f"{type(value).__qualname__}({inner})"
    if isinstance(value, (tuple, list)):
        return f"{type(value).__qualname__}[{', '.join(_canonical(v) for v in value)}]"
    return f"{type(value).__qualname__}:{value!r}"


def plan_key(settings: PlannerSettings, t_start: float) -> str:
    """The key (hex SHA-256) of the plan of ``settings`` from ``t_start`` (s) made by this code."""
    text = f"{code_version()}\0{_canonical(settings)}\0{_canonical(t_start)}"
    return hashlib.sha256(text.encode()).hexdigest()


def cached_plan(settings: PlannerSettings, t_start: float = 0.0):
    """``settings.plan_with_report(t_start)``, (Reference, PlanReport), from the cache when this plan was
    kept, else planned and kept (module notes). Raises what planning raises; a cache problem is a miss."""
    if not isinstance(settings, PlannerSettings):
        raise ParameterError(f"settings={settings!r} must be a PlannerSettings")
    if isinstance(t_start, bool) or not isinstance(t_start, (int, float)) or not math.isfinite(t_start):
        raise ParameterError(f"t_start={t_start!r} must be a finite number of seconds")
    path = folder() / (plan_key(settings, t_start) + SUFFIX)
    found = load_entry(path)
    if found is not None:
        _touch(path)
        return found
    planned = settings.plan_with_report(t_start)
    store_entry(path, planned)
    return planned


class _PlanUnpickler(pickle.Unpickler):
    """Admits only classes of this package's modules and numpy's reconstruction of arrays and scalars."""

    def find_class(self, module, name):
        if (module, name) in _NUMPY:
            return super().find_class(module, name)
        prefix, _, stem = module.rpartition(".")
        if prefix == _PACKAGE and (_HERE / f"{stem}.py").is_file() and name.isidentifier():
            found = getattr(importlib.import_module(module), name, None)
            if isinstance(found, type) and found.__module__ == module:
                return found
        raise pickle.UnpicklingError(f"a plan entry may not hold {module}.{name}")


def _loads(payload: bytes):
    """(Reference, PlanReport) from a payload; raises for anything else."""
    found = _PlanUnpickler(io.BytesIO(payload)).load()
    if not (isinstance(found, tuple) and len(found) == 2 and isinstance(found[0], Reference)
            and isinstance(found[1], PlanReport)):
        raise pickle.UnpicklingError(f"a plan entry holds {type(found).__name__}, not (Reference, PlanReport)")
    return found


def load_entry(path):
    """The (Reference, PlanReport) kept at ``path``, or None when there is none or it is not whole and sound."""
    try:
        data = Path(path).read_bytes()
    except OSError:
        return None
    head, digest, payload = data[:len(FORMAT)], data[len(FORMAT):len(FORMAT) + 32], data[len(FORMAT) + 32:]
    if head != FORMAT or hashlib.sha256(payload).digest() != digest:
        return None
    try:
        return _loads(payload)
    except Exception:       # a sound digest over a payload we cannot load (another build's classes): a miss
        return None


def store_entry(path, planned) -> bool:
    """Keep ``planned`` (Reference, PlanReport) at ``path``: written to a temporary file beside it and
    renamed into place, then the folder pruned. False when it was not kept (an unwritable folder, or a
    plan this module's unpickler would not load back)."""
    import tempfile         # only a miss writes: not imported with this module (a few ms)

    path = Path(path)
    try:
        payload = pickle.dumps(tuple(planned), protocol=pickle.HIGHEST_PROTOCOL)
        _loads(payload)         # what cannot be loaded back is not kept (it would miss every time)
    except Exception:
        return False
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".", suffix=".tmp", dir=path.parent)
    except OSError:
        return False
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(FORMAT + hashlib.sha256(payload).digest() + payload)
        os.replace(tmp, path)
    except OSError:
        _remove(tmp)
        return False
    prune(path.parent)
    return True


def prune(where, keep: int = KEEP_PLANS) -> None:
    """Remove all but the ``keep`` most recently used entries in ``where``, and temporary files of writes
    that never finished. Errors are ignored: another process may be pruning too."""
    entries, now = [], time.time()
    try:
        with os.scandir(where) as found:
            for item in found:
                try:
                    if item.name.endswith(SUFFIX):
                        entries.append((item.stat().st_mtime, item.path))
                    elif item.name.endswith(".tmp") and now - item.stat().st_mtime > _STALE_TEMP_S:
                        _remove(item.path)
                except OSError:
                    continue
    except OSError:
        return
    if len(entries) > keep:
        for _, old in sorted(entries)[:len(entries) - keep]:
            _remove(old)


def _touch(path: Path) -> None:
    try:
        os.utime(path)
    except OSError:
        pass


def _remove(path) -> None:
    try:
        os.unlink(path)
    except OSError:
        pass
