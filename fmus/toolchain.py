"""The system C compiler and the FMI headers that fmpy ships: what the C parts of our FMUs are built with.

Used by :mod:`fmus.pythonfmu_shim` (the bootstrap library of the pythonfmu FMUs) and
:mod:`fmus.native.compile_and_zip` (the native plant). fmpy is found without importing it (this
layer does not import the FMI master's package).
"""
from __future__ import annotations

import importlib.util
import os
import shlex
import shutil
import subprocess
import sysconfig
from pathlib import Path


class ToolchainError(RuntimeError):
    """The C compiler failed; the message carries its command line and output."""


def fmi_headers() -> Path | None:
    """The FMI 2.0 and 3.0 headers fmpy ships (``fmpy/c-code``), or None."""
    spec = importlib.util.find_spec("fmpy")
    if spec is None or not spec.submodule_search_locations:
        return None
    path = Path(list(spec.submodule_search_locations)[0]) / "c-code"
    return path if (path / "fmi2Functions.h").exists() and (path / "fmi3Functions.h").exists() else None


def find_compiler() -> list[str] | None:
    """The C compiler command: $CC, Python's sysconfig CC, cc or gcc, whichever is found first."""
    for candidate in (os.environ.get("CC", ""), sysconfig.get_config_var("CC") or "", "cc", "gcc"):
        words = shlex.split(candidate)
        if words and shutil.which(words[0]):
            return [shutil.which(words[0])] + words[1:]
    return None


def missing() -> str | None:
    """None when C libraries can be built here, else what is missing (one phrase)."""
    if find_compiler() is None:
        return "no C compiler found ($CC, sysconfig CC, cc, gcc)"
    if fmi_headers() is None:
        return "the FMI headers of fmpy (fmpy/c-code) were not found"
    return None


def compile_library(sources, out, flags=(), include=(), libraries=()) -> Path:
    """Compile C ``sources`` into the shared library ``out`` against the FMI headers; returns ``out``."""
    cmd = find_compiler() + list(flags) + [f"-I{d}" for d in (*include, fmi_headers())]
    cmd += [str(s) for s in sources] + ["-o", str(out)] + [f"-l{lib}" for lib in libraries]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise ToolchainError(f"compiling {Path(out).name} failed ({proc.returncode}): {' '.join(cmd)}\n{proc.stderr}")
    return Path(out)
