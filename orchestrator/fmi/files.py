"""An FMU file: read and checked for use on this platform, and extracted for loading.

* :func:`read_fmu_file`: the model description and the archive's member names, or
  :class:`~orchestrator.common.errors.FmuFileError`, one line naming the file and the reason
  (not a zip, a damaged or unsafe archive, no or an invalid modelDescription.xml, an FMI version
  or interface the master does not run, no binary for this platform).
* :func:`extraction_folder`: where the FMU's files are, extracted once per file and content where
  its :class:`~orchestrator.fmi.policy.LoadPolicy` shares extractions (cached across runs,
  :mod:`orchestrator.fmi.cache`), else in a new folder owned by the caller.
* :func:`declared_fixed_step`: the step (s) an FMU that cannot vary its step declares.
"""
from __future__ import annotations

import io
import os
import re
import stat
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

from fmpy import platform, platform_tuple, read_model_description, sharedLibraryExtension

from ..common.errors import FmuFileError
from ..common.process import remove_folder, temporary_folder


INTERFACES = {"co_simulation": "coSimulation", "model_exchange": "modelExchange"}
"""A scenario's ``interface`` -> the modelDescription element it needs."""


def read_fmu_file(path, interface: str = ""):
    """(model description, archive member names) of the FMU at ``path``, checked for use on this platform.

    ``interface``: "co_simulation", "model_exchange" or "" (co-simulation if the FMU has it,
    else model exchange). Raises :class:`FmuFileError` naming the file and the reason.
    """
    path = Path(path)
    if not path.is_file():
        raise FmuFileError(path, "no such file")
    if path.stat().st_size == 0:
        raise FmuFileError(path, "not an FMU: the file is empty")
    if not zipfile.is_zipfile(path):
        raise FmuFileError(path, "not an FMU: the file is not a zip archive")
    names = _safe_members(path)
    if "modelDescription.xml" not in names:
        raise FmuFileError(path, "not an FMU: the archive has no modelDescription.xml")
    version = _check_fmi_version(path)
    try:
        md = read_model_description(str(path), validate=False)
    except Exception as exc:   # lxml, fmpy's own checks: the message says what is wrong
        reason = " ".join(str(exc).split()) or type(exc).__name__
        raise FmuFileError(path, f"invalid modelDescription.xml (read as FMI {version}, as its fmiVersion "
                                 f"says): {reason}") from None
    if md.coSimulation is None and md.modelExchange is None and getattr(md, "scheduledExecution", None) is not None:
        raise FmuFileError(path, f"the FMU (FMI {md.fmiVersion}) offers only Scheduled Execution (Clocks), "
                                 f"which the master does not run; it runs co-simulation and model exchange")
    clocked = [v.name for v in md.modelVariables if getattr(v, "clocks", None) or v.type == "Clock"]
    if clocked:
        raise FmuFileError(path, f"the FMU has clocks or clocked variables ({', '.join(clocked[:5])}"
                                 f"{', ...' if len(clocked) > 5 else ''}), which the master does not run")
    element = INTERFACES.get(interface) or ("coSimulation" if md.coSimulation is not None else "modelExchange")
    kind = getattr(md, element, None)
    if kind is None:
        offers = [k for k, e in INTERFACES.items() if getattr(md, e, None) is not None]
        raise FmuFileError(path, f"the FMU (FMI {md.fmiVersion}) has no {element} interface; it offers "
                                 f"{', '.join(offers) or 'none'}")
    folder = platform_tuple if md.fmiVersion.startswith("3") else platform
    binary = f"binaries/{folder}/{kind.modelIdentifier}{sharedLibraryExtension}"
    if binary not in names:
        found = sorted({n.split("/")[1] for n in names if n.startswith("binaries/") and n.count("/") >= 2})
        raise FmuFileError(path, f"no binary for this platform ({binary} is missing; the FMU has binaries for "
                                 f"{', '.join(found) or 'no platform'})")
    return md, names


def _said(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


_DRIVE = re.compile(r"^[A-Za-z]:")


def unsafe_member(info: zipfile.ZipInfo) -> str:
    """Why the archive member ``info`` must not be extracted ("" when it may): an absolute path, a ``..``
    part, a drive letter, a backslash (a Windows separator: ``..\\`` climbs out there), a symlink (zip-slip)."""
    name = info.filename
    if name.startswith(("/", "\\")):
        return "an absolute path"
    if _DRIVE.match(name):
        return "a drive letter"
    if ":" in name:
        return "a ':' in its path (a drive or device name on Windows)"
    if "\\" in name:
        return "a backslash in its path"
    if ".." in name.split("/"):
        return "a '..' in its path"
    if "\0" in name:
        return "a NUL character in its name"
    if stat.S_ISLNK(info.external_attr >> 16):
        return "a symbolic link"
    return ""


def _safe_members(path: Path) -> set:
    """The archive's member names, checked before anything is extracted: FmuFileError naming the first member
    that could land outside the extraction folder, or the damage that stops the archive being read."""
    try:
        with zipfile.ZipFile(path) as z:
            infos = z.infolist()
    except Exception as exc:       # BadZipFile, a truncated or garbled central directory (OSError, EOFError...)
        raise FmuFileError(path, f"not an FMU: the zip archive is damaged: {_said(exc)}") from None
    for info in infos:
        why = unsafe_member(info)
        if why:
            raise FmuFileError(path, f"unsafe archive member {info.filename!r}: {why}; nothing was extracted")
    return {info.filename for info in infos}


FMI_VERSIONS = ("1.0", "2.0", "3.0")
"""The fmiVersion values whose FMUs the master runs (FMI 3.0 also as 3.0.x)."""


def _check_fmi_version(path: Path) -> str:
    """The fmiVersion of modelDescription.xml; FmuFileError unless it starts as XML with an fmiModelDescription
    of an FMI version we read, naming what it is instead; the rest is fmpy's to check."""
    try:
        with zipfile.ZipFile(path) as z:
            data = z.read("modelDescription.xml")
    except Exception as exc:       # a CRC error, an unknown compression, a truncated member
        raise FmuFileError(path, f"modelDescription.xml cannot be read from the archive: {_said(exc)}") from None
    try:
        root = next(ET.iterparse(io.BytesIO(data), events=("start",)))[1]
    except (ET.ParseError, StopIteration) as exc:
        raise FmuFileError(path, f"invalid modelDescription.xml: not XML ({_said(exc)})") from None
    if root.tag != "fmiModelDescription":
        raise FmuFileError(path, f"invalid modelDescription.xml: its root element is <{root.tag}>, not "
                                 f"<fmiModelDescription>")
    version = root.get("fmiVersion")
    if version not in FMI_VERSIONS and not re.fullmatch(r"3\.0\.\d+", version or ""):
        said = "no fmiVersion" if version is None else f"fmiVersion = {version!r}"
        raise FmuFileError(path, f"modelDescription.xml declares {said}; delta-cosim reads FMI "
                                 f"{', '.join(FMI_VERSIONS[:-1])} and {FMI_VERSIONS[-1]} FMUs")
    return version


def _extract(path, unzipdir=None) -> str:
    """Extract the FMU (its members checked by :func:`read_fmu_file`) into ``unzipdir``, else a new temporary
    folder, member by member: one that cannot be extracted (a CRC error, garbled data, a full disk) is
    FmuFileError naming it, and a temporary folder is removed."""
    path = Path(path)
    folder = unzipdir or temporary_folder(f"{path.stem}_")
    member = None
    try:
        with zipfile.ZipFile(path) as z:
            for member in z.infolist():
                z.extract(member, folder)
    except Exception as exc:
        if unzipdir is None:
            remove_folder(folder)
        what = f"archive member {member.filename!r}" if member is not None else "the archive"
        raise FmuFileError(path, f"{what} cannot be extracted: {_said(exc)}") from None
    return folder


_SHARED = {}


def extraction_folder(path: Path, policy) -> tuple:
    """(folder, owned): a shared extraction per file and content, or a new one owned by the caller.

    A shared one is reused across runs from our cache folder, keyed by the file's SHA-256
    (:func:`orchestrator.fmi.cache.extraction`; a temporary one when there is no usable cache)."""
    if not policy.share_extraction:
        return _extract(path), True
    st = path.stat()
    key = (str(path.resolve()), st.st_mtime_ns, st.st_size)
    if key not in _SHARED or not os.path.isdir(_SHARED[key]):     # or removed from the cache meanwhile
        from . import cache

        _SHARED[key] = cache.extraction(path, _extract) or _extract(path)
    return _SHARED[key], False


def declared_fixed_step(md, interface: str = "co_simulation"):
    """The step (s) that a co-simulation FMU which cannot handle a variable communication step declares
    (its DefaultExperiment stepSize); None when it can, declares none, or is integrated by the master."""
    experiment, cs = md.defaultExperiment, md.coSimulation
    if interface == "model_exchange" or cs is None or cs.canHandleVariableCommunicationStepSize \
            or experiment is None or experiment.stepSize is None:
        return None
    return float(experiment.stepSize)
