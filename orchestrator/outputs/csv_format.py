"""Float64 rows as CSV text in C, byte for byte as ``repr`` writes each float (standard library only).

``repr`` costs 0.6-1 us a float (David Gay's dtoa, the same in C as from Python), so results.csv of the
star, 20,001 rows of 28 floats, is half a second of formatting: more than the native plant's whole loop.
``native/csv_format.c`` writes the same bytes with Ryu's shortest digits in about 60 ns a float. It is
compiled once per machine with the C compiler (``cc``, else ``gcc``) into the cache folder
(:func:`components.cache_folder.cache_folder`), named by a digest of its sources, and loaded with ctypes.
The writing process (:mod:`orchestrator.outputs.csv_pipe`) formats with :func:`repr_lines` until the
library is there, and for good where no compiler is: the bytes are the same either way.
"""
from __future__ import annotations

import ctypes
import hashlib
import os
import platform
import shutil
import subprocess
import sys
from pathlib import Path

SOURCES = Path(__file__).resolve().parent / "native"
"""csv_format.c and Ryu's files (ryu/, with its licence)."""


def repr_lines(values, rows: int, cols: int) -> str:
    """``rows`` x ``cols`` floats (a flat sequence, row by row) as CSV lines, each float in its
    shortest round-trip repr: what results.csv holds (and what the C formatter must equal)."""
    flat = values.tolist() if hasattr(values, "tolist") else list(values)
    return "".join(",".join(map(repr, flat[i:i + cols])) + "\n" for i in range(0, rows * cols, cols))


def _digest() -> str:
    h = hashlib.sha256(f"{platform.machine()} {sys.implementation.cache_tag}".encode())
    for path in sorted(SOURCES.rglob("*")):
        if path.suffix in (".c", ".h"):
            h.update(path.relative_to(SOURCES).as_posix().encode() + b"\0" + path.read_bytes())
    return h.hexdigest()[:16]


def library_path(cache: Path) -> Path:
    """Where the compiled formatter for these sources is kept, under the cache folder ``cache``."""
    return Path(cache) / "csv_format" / f"csv_format-{_digest()}.so"


def compiler():
    """The C compiler's command (``$CC``, ``cc`` or ``gcc``), or None where there is none."""
    for name in (os.environ.get("CC"), "cc", "gcc"):
        if name and shutil.which(name):
            return name
    return None


def start_build(target: Path):
    """Start compiling the formatter into ``target`` (through a temporary name beside it, renamed when done):
    the compiler's process, or None where there is no compiler or its folder cannot be made. The caller
    polls it and calls :func:`finish_build`."""
    cc = compiler()
    if cc is None or sys.byteorder != "little":
        return None
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    tmp = target.with_name(f"{target.name}.tmp{os.getpid()}")
    try:
        proc = subprocess.Popen([cc, "-O2", "-DNDEBUG", "-shared", "-fPIC", "-I", str(SOURCES),
                                 str(SOURCES / "csv_format.c"), "-o", str(tmp)],
                                stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    except OSError:
        return None
    proc.tmp, proc.target = tmp, target
    return proc


def finish_build(proc):
    """After ``proc`` (from :func:`start_build`) ended: the :class:`Formatter`, or None if it did not compile."""
    if proc.wait() != 0:
        _remove(proc.tmp)
        return None
    try:
        os.replace(proc.tmp, proc.target)
    except OSError:
        _remove(proc.tmp)
        return None
    return load(proc.target)


def _remove(path) -> None:
    try:
        os.unlink(path)
    except OSError:
        pass


def load(path: Path):
    """The :class:`Formatter` compiled at ``path``, or None if it is not there or does not load."""
    if sys.byteorder != "little" or not Path(path).is_file():
        return None
    try:
        return Formatter(path)
    except (OSError, AttributeError):
        return None


class Formatter:
    """The compiled formatter: :meth:`lines` of float64 rows, as :func:`repr_lines` writes them."""

    def __init__(self, path):
        lib = ctypes.CDLL(str(path))
        self._rows, self._capacity = lib.csv_rows, lib.csv_capacity
        self._rows.restype = self._capacity.restype = ctypes.c_size_t
        self._rows.argtypes = [ctypes.c_char_p, ctypes.c_size_t, ctypes.c_size_t, ctypes.c_void_p]
        self._capacity.argtypes = [ctypes.c_size_t, ctypes.c_size_t]
        self._buffer = ctypes.create_string_buffer(0)

    def lines(self, data: bytes, rows: int, cols: int) -> memoryview:
        """``data``: rows x cols little-endian float64, row by row; their CSV lines (valid until the next call)."""
        need = self._capacity(rows, cols)
        if len(self._buffer) < need:
            self._buffer = ctypes.create_string_buffer(need)
        n = self._rows(data, rows, cols, self._buffer)
        return memoryview(self._buffer).cast("B")[:n]
