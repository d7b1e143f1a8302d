"""Make a pythonfmu 0.7 FMU loadable by any FMI 2.0 host, with or without Python, and safe at exit.

pythonfmu's Linux library does not link libpython, so a host that is not a Python
process (a C or C++ tool) cannot load it, and it corrupts the heap when a process exits
with it loaded. :func:`add_shim` ships our bootstrap library (``pythonfmu_shim.c``, its
docstring says what it does and why) as ``binaries/linux64/<ModelId>.so`` and pythonfmu's
library beside it as ``<ModelId>_pythonfmu.so``, and records this interpreter's
libpython, executable and site-packages in ``resources/pythonfmu_shim.txt``, where the
shim finds a Python to start in a host that has none.
"""
from __future__ import annotations

import os
import site
import sys
import sysconfig
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

from .toolchain import compile_library, missing

SOURCE = Path(__file__).resolve().parent / "pythonfmu_shim.c"
FLAGS = ("-std=c11", "-O2", "-Wall", "-Wextra", "-fPIC", "-shared", "-fvisibility=hidden", "-Wl,-Bsymbolic",
         "-Wl,--no-undefined")
PLATFORM_DIR = "binaries/linux64"
CONFIG_NAME = "resources/pythonfmu_shim.txt"
REAL_SUFFIX = "_pythonfmu.so"


def unavailable_reason() -> str | None:
    """None when the shim can be built here, else one line saying why not."""
    if not sys.platform.startswith("linux"):
        return f"pythonfmu shim not built: Linux only (this is {sys.platform})"
    why = missing()
    return None if why is None else f"pythonfmu shim not built ({why}): our FMUs then load only in Python hosts"


def compile_shim(dest) -> Path:
    """Compile the shim into the shared library ``dest``."""
    return compile_library([SOURCE], dest, FLAGS, libraries=("dl", "pthread"))


def libpython_candidates() -> list:
    """This interpreter's libpython: its real path first (when the file exists), then its
    soname and the unversioned name, which the dynamic loader looks up on its own path."""
    version = sysconfig.get_config_var("VERSION") or f"{sys.version_info[0]}.{sys.version_info[1]}"
    soname = sysconfig.get_config_var("INSTSONAME") or f"libpython{version}.so.1.0"
    dirs = [sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("LIBPL"), os.path.join(sys.base_prefix, "lib")]
    multiarch = sysconfig.get_config_var("MULTIARCH")
    if multiarch and sysconfig.get_config_var("LIBDIR"):
        dirs.append(os.path.join(sysconfig.get_config_var("LIBDIR"), multiarch))
    found = [os.path.realpath(os.path.join(d, soname)) for d in dirs if d and os.path.isfile(os.path.join(d, soname))]
    return list(dict.fromkeys(found + [soname, f"libpython{version}.so"]))


def config_text() -> str:
    """The text of ``resources/pythonfmu_shim.txt`` for this interpreter."""
    sites = [d for d in site.getsitepackages() if os.path.isdir(d)]
    lines = [f"# written by delta-cosim for Python {sys.version.split()[0]}",
             "# libpython: tried in order when the host has no Python; only the first one",
             "# is started with the executable and site_dir entries below"]
    lines += [f"libpython = {p}" for p in libpython_candidates()]
    lines += [f"executable = {sys.executable}"] + [f"site_dir = {d}" for d in sites]
    return "\n".join(lines) + "\n"


def add_shim(fmu, shim_library) -> Path:
    """Repack the pythonfmu FMU ``fmu`` in place with the compiled shim; returns its path."""
    fmu = Path(fmu)
    with zipfile.ZipFile(fmu) as zf:
        cs = ET.fromstring(zf.read("modelDescription.xml")).find("CoSimulation")
        main_so = f"{PLATFORM_DIR}/{cs.get('modelIdentifier')}.so"
        if main_so not in zf.namelist():
            raise ValueError(f"{fmu}: no {main_so} to wrap")
        entries = []
        for info in zf.infolist():
            data = zf.read(info)
            if info.filename == main_so:      # pythonfmu's library, under its new name; the shim takes its place
                entries.append((main_so[:-3] + REAL_SUFFIX, data))
                data = Path(shim_library).read_bytes()
            entries.append((info.filename, data))
    entries.append((CONFIG_NAME, config_text().encode()))
    fd, tmp = tempfile.mkstemp(prefix=f".{fmu.stem}_", suffix=".fmu", dir=fmu.parent)
    os.close(fd)
    try:
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zo:
            for name, data in entries:
                info = zipfile.ZipInfo(name, date_time=(2020, 1, 1, 0, 0, 0))
                info.compress_type = zipfile.ZIP_DEFLATED
                info.external_attr = (0o755 if name.endswith(".so") else 0o644) << 16
                zo.writestr(info, data)
        os.replace(tmp, fmu)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return fmu
