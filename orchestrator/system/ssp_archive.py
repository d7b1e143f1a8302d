"""The files inside an SSP archive: a member named by a relative URI (:func:`archive_member`), and an
FMU member extracted into a cache folder of our own (:func:`cache_folder`, :func:`extract`: one copy per
content)."""
from __future__ import annotations

import hashlib
import os
import posixpath
import tempfile
import zipfile
from pathlib import Path

from components.cache_folder import cache_folder as cache_root

from ..common.errors import ScenarioError
from .ssp_elements import located

def cache_folder() -> Path:
    """Where FMUs from archives are extracted: ``$DELTA_COSIM_CACHE``, else ``$XDG_CACHE_HOME/delta-cosim``
    (``~/.cache/delta-cosim``), then ``ssp/``; a temporary folder of our own when that cannot be written."""
    folder = cache_root() / "ssp"
    try:
        folder.mkdir(parents=True, exist_ok=True)
        if os.access(folder, os.W_OK):
            return folder
    except OSError:
        pass
    folder = Path(tempfile.gettempdir()) / f"delta-cosim-{os.getuid()}" / "ssp"
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def extract(archive: zipfile.ZipFile, member: str) -> Path:
    """The archive's ``member`` as a file in the cache, one folder per content (written once, atomically)."""
    data = archive.read(member)
    folder = cache_folder() / hashlib.sha256(data).hexdigest()[:24]
    target = folder / posixpath.basename(member)
    if not (target.is_file() and target.stat().st_size == len(data)):
        folder.mkdir(parents=True, exist_ok=True)
        tmp = folder / f".{target.name}.{os.getpid()}.tmp"
        tmp.write_bytes(data)
        os.replace(tmp, target)
    return target


def archive_member(archive: zipfile.ZipFile, source: str, file: str, el) -> str:
    """The archive member a relative URI names (resolved against the SSD at the archive's root)."""
    if not source or ":" in source.split("/", 1)[0] or source.startswith("/"):
        raise ScenarioError(f"{located(file, el)} source = {source!r}: only files inside the archive (a relative "
                            f"path) are read")
    name = posixpath.normpath(source)
    if name.startswith("..") or name not in archive.namelist():
        raise ScenarioError(f"{located(file, el)} source = {source!r}: the archive holds no such file")
    return name
