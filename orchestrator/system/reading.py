"""What the user hands the command line, read without a traceback: which kind of file a scenario is, its
text, and the numbers TOML gives.

* :func:`scenario_kind` is the one dispatch point of ``delta-cosim run FILE``: by suffix, "toml", "fmu",
  "ssp" or "osp" (an .xml file whose root is ``<OspSystemStructure>``, whatever its name, or a folder holding
  ``OspSystemStructure.xml``); a suffix it does not know is read as TOML.
* :func:`toml_text` is a file's text, or a ScenarioError naming the file and why it is not TOML text:
  "binary file: not a TOML scenario", or the byte offset (line, column) that is not UTF-8.
* :func:`check_numbers` refuses what tomllib gives but no scenario key can use, naming the key: a float
  literal that overflows a 64-bit float (``1e400`` would read as inf) and an integer beyond 64 bits.

Light on purpose (no numpy, no fmpy), like :mod:`orchestrator.common.errors`.
"""
from __future__ import annotations

import math
from pathlib import Path

from ..common.errors import ScenarioError

OSP_FILE = "OspSystemStructure.xml"
_SUFFIXES = {".toml": "toml", ".fmu": "fmu", ".ssp": "ssp"}
_BINARY_MAGIC = (b"PK\x03\x04", b"PK\x05\x06", b"\x1f\x8b", b"\x7fELF", b"%PDF", b"\x89PNG", b"BZh", b"\xfd7zXZ")
_INT64 = 2 ** 63


def scenario_kind(path) -> str:
    """What ``delta-cosim run PATH`` reads PATH as: "fmu", "ssp", "osp" (an .xml file whose root element is
    ``<OspSystemStructure>``, whatever its name, as libcosim's ``load_osp_config`` reads any file; or a folder
    holding ``OspSystemStructure.xml``) or "toml" (a .toml file, and any other suffix). An .xml file with
    another root element is a ScenarioError naming it."""
    path = Path(path)
    if _is_dir(path) and _is_file(path / OSP_FILE):
        return "osp"
    if path.suffix.lower() == ".xml" and _is_file(path):
        return _xml_kind(path)
    if path.name.endswith(OSP_FILE):
        return "osp"                 # not there: read_osp says so
    return _SUFFIXES.get(path.suffix.lower(), "toml")


def _xml_kind(path: Path) -> str:
    """"osp" for an OSP system structure, by its root element; any other root element is refused, naming it."""
    import xml.etree.ElementTree as ET

    try:
        _, root = next(ET.iterparse(str(path), events=("start",)))
    except (ET.ParseError, StopIteration) as exc:
        raise ScenarioError(f"{path}: not well-formed XML ({exc}): not an OSP system structure") from None
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot be read: {exc.strerror or exc}") from None
    name = root.tag.rsplit("}", 1)[-1]
    if name == "OspSystemStructure":
        return "osp"
    if name == "SystemStructureDescription":
        raise ScenarioError(f"{path}: an SSD on its own (root element <{name}>) is not read: run the .ssp archive "
                            f"that holds it as SystemStructure.ssd with its FMUs")
    raise ScenarioError(f"{path}: the root element is <{name}>: an .xml scenario must be an OSP system structure "
                        f"(<OspSystemStructure>)")


def _is_dir(path: Path) -> bool:
    try:
        return path.is_dir()
    except OSError:          # a name too long for the file system: not a folder we can read
        return False


def _is_file(path: Path) -> bool:
    try:
        return path.is_file()
    except OSError:
        return False


def toml_text(path, what: str) -> str:
    """The text of the TOML file ``path`` (``what`` it is, e.g. "scenario file"), or ScenarioError naming the
    file and why it is not: not found, a folder, unreadable, binary, or the first byte that is not UTF-8."""
    path = Path(path)
    if _is_dir(path):
        raise ScenarioError(f"{path}: a folder, not a {what} (a folder is read only when it holds {OSP_FILE})")
    if not _is_file(path):
        raise ScenarioError(f"{what} not found: {path}")
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ScenarioError(f"{path}: the {what} cannot be read: {exc.strerror or exc}") from None
    kind = what.removesuffix(" file")
    if data.startswith(_BINARY_MAGIC) or b"\x00" in data:
        raise ScenarioError(f"{path}: binary file: not a TOML {kind}")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        start = 3 if data.startswith(b"\xef\xbb\xbf") else 0
        offset = exc.start + start
        line = data.count(b"\n", 0, offset) + 1
        column = offset - (data.rfind(b"\n", 0, offset) + 1) + 1
        raise ScenarioError(f"{path}: not UTF-8 text: byte 0x{data[offset]:02x} at offset {offset} (line {line}, "
                            f"column {column}) is not UTF-8; a TOML {kind} is UTF-8") from None


class _Overflowed(float):
    """A float literal that does not fit a 64-bit float (tomllib reads 1e400 as inf); keeps its text."""

    text = ""


def parse_float(text: str) -> float:
    """tomllib's ``parse_float``: the float, marked when a finite literal overflowed to inf."""
    value = float(text)
    if math.isinf(value) and "inf" not in text:
        marked = _Overflowed(value)
        marked.text = text
        return marked
    return value


def check_numbers(doc, source: str, path: tuple = ()) -> None:
    """Raise ScenarioError naming the key of the first number in ``doc`` (what tomllib gave, read with
    :func:`parse_float`) that no key can use: a float literal beyond a 64-bit float, an integer beyond 64 bits."""
    items = doc.items() if isinstance(doc, dict) else enumerate(doc, start=1) if isinstance(doc, list) else ()
    for key, value in items:
        here = path + (key,)
        if isinstance(value, _Overflowed):
            raise ScenarioError(f"{source}: {key_name(here)} = {value.text}: the number overflows a 64-bit "
                                f"float (it would read as inf)")
        if isinstance(value, int) and not isinstance(value, bool) and not -_INT64 <= value < _INT64:
            raise ScenarioError(f"{source}: {key_name(here)} = {shown(value)}: an integer beyond 64 bits (TOML "
                                f"integers are 64-bit)")
        if isinstance(value, (dict, list)):
            check_numbers(value, source, here)


def key_name(path: tuple) -> str:
    """A key path as the scenario messages write it: ``[fmus.planner.parameters].speed``, ``speed`` at the top,
    list elements by their number from 1 (``[metrics].position[2]``)."""
    text = ""
    for part in path:
        text += f"[{part}]" if isinstance(part, int) else f".{part}" if text else str(part)
    head, dot, last = text.rpartition(".")
    return f"[{head}].{last}" if dot else text


def shown(value, limit: int = 60) -> str:
    """``repr(value)``, cut to about ``limit`` characters for a message (the full length said)."""
    text = repr(value)
    if len(text) <= limit:
        return text
    return f"{text[:limit]}... ({len(str(value))} characters)"
