"""Typed values of FMU variables, for every FMI 2.0 and 3.0 type: element names of arrays, values
from a scenario or an input file checked against the variable's type, and their text in results.csv.

The master keeps a value as Python holds it best: ``float`` for Real, Float32 and Float64; ``int``
for Integer, Int8-UInt64 and Enumeration (exact, never through a float: UInt64's maximum
round-trips); ``int`` 0/1 for Boolean; ``str`` for String; ``bytes`` for Binary.

An FMI 3.0 variable with ``<Dimension>`` elements is one value reference holding several values;
its elements are named like FMI 2.0's structured names, 1-based: ``y[1]`` .. ``y[n]``, and
``A[i,j]`` row-major for two dimensions.
"""
from __future__ import annotations

import itertools
import math
import re

from ..common.errors import ValueTypeError

FLOAT_TYPES = frozenset({"Real", "Float64", "Float32"})
INTEGER_RANGES = {
    "Integer": (-2**31, 2**31 - 1), "Int8": (-2**7, 2**7 - 1), "UInt8": (0, 2**8 - 1),
    "Int16": (-2**15, 2**15 - 1), "UInt16": (0, 2**16 - 1), "Int32": (-2**31, 2**31 - 1),
    "UInt32": (0, 2**32 - 1), "Int64": (-2**63, 2**63 - 1), "UInt64": (0, 2**64 - 1),
    "Enumeration": (-2**63, 2**63 - 1),
}
"""Each integer type's (lowest, highest) value (FMI 2.0's Enumeration is an Integer)."""

_ELEMENT = re.compile(r"^(?P<base>.+)\[(?P<index>\d+(?:,\d+)*)\]$")


def is_float(kind: str) -> bool:
    return kind in FLOAT_TYPES


def kind_family(kind: str) -> str:
    """"float", "integer", "Boolean", "String" or "Binary": what a connection may join (like with like)."""
    if kind in FLOAT_TYPES:
        return "float"
    if kind in INTEGER_RANGES:
        return "integer"
    return kind


def element_names(name: str, shape: tuple) -> list:
    """The element names of a variable of ``shape`` (() for a scalar): ``name``, ``name[i]``, ``name[i,j]``
    in row-major order, 1-based."""
    if not shape:
        return [name]
    return [f"{name}[{','.join(str(i + 1) for i in index)}]"
            for index in itertools.product(*(range(n) for n in shape))]


def split_element(name: str):
    """(base name, 0-based index tuple) of ``name[i,j]``; (name, None) for a name without brackets."""
    m = _ELEMENT.match(name)
    if m is None:
        return name, None
    return m["base"], tuple(int(i) - 1 for i in m["index"].split(","))


def flat_index(index: tuple, shape: tuple):
    """Row-major position of a 0-based ``index`` in ``shape``; None when it does not fit."""
    if len(index) != len(shape) or any(not 0 <= i < n for i, n in zip(index, shape)):
        return None
    flat = 0
    for i, n in zip(index, shape):
        flat = flat * n + i
    return flat


def expand_name(variables: dict, shape_of, name: str, where: str) -> list:
    """The scalar names that ``name`` stands for among ``variables``: itself (a scalar or an element),
    an array's elements, or the FMI 2.0 structured names ``name[1..n]``; KeyError naming ``where``."""
    var = variables.get(name)
    if var is not None:
        return element_names(name, shape_of(var))
    base, index = split_element(name)
    if index is not None and base in variables and flat_index(index, shape_of(variables[base])) is not None:
        return [name]
    elements, i = [], 1
    while f"{name}[{i}]" in variables:
        elements.append(f"{name}[{i}]")
        i += 1
    if not elements:
        raise KeyError(f"{where} has no variable '{name}'")
    return elements


def coerce(kind: str, value, where: str):
    """``value`` (from a scenario or an input file) as the Python value of a ``kind`` variable.

    Floats take numbers (not booleans); integers take integers, integral floats and decimal strings
    (for values beyond TOML's int64), within the type's range; Booleans take true/false, 0/1 and
    their strings; Strings take text; Binary takes bytes or a hex string. Raises TypeError naming
    ``where``, the value and the type (:class:`~orchestrator.common.errors.ValueTypeError`, a TypeError and a
    ScenarioError: exit status 2).
    """
    if kind in FLOAT_TYPES:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueTypeError(f"{where} is a {kind}, got {value!r}")
        return float(value)
    if kind in INTEGER_RANGES:
        number = _integer(value)
        if number is None:
            raise ValueTypeError(f"{where} is an {kind}, got {value!r}")
        low, high = INTEGER_RANGES[kind]
        if not low <= number <= high:
            raise ValueTypeError(f"{where} is an {kind}, got {value!r} (out of its range {low} .. {high})")
        return number
    if kind == "Boolean":
        if isinstance(value, bool) or value in (0, 1):
            return int(value)
        text = str(value).strip().lower() if isinstance(value, str) else None
        if text in ("true", "1", "false", "0"):
            return int(text in ("true", "1"))
        raise ValueTypeError(f"{where} is a Boolean, got {value!r}")
    if kind == "String":
        if not isinstance(value, str):
            raise ValueTypeError(f"{where} is a String, got {value!r}")
        return value
    if kind == "Binary":
        if isinstance(value, (bytes, bytearray)):
            return bytes(value)
        try:
            return bytes.fromhex(value[2:] if value[:2].lower() == "0x" else value)
        except (TypeError, ValueError, AttributeError):
            raise ValueTypeError(f"{where} is a Binary (a hex string), got {value!r}") from None
    raise ValueTypeError(f"{where} is an FMI {kind}, which the master does not set")


def _integer(value):
    if isinstance(value, bool):
        return None
    if isinstance(value, int):
        return value
    if isinstance(value, float):
        return int(value) if math.isfinite(value) and value == int(value) else None
    if isinstance(value, str):
        text = value.strip()
        if re.fullmatch(r"[+-]?\d+", text):
            return int(text)
        try:
            number = float(text)
        except ValueError:
            return None
        return int(number) if math.isfinite(number) and number == int(number) else None
    return None


def from_text(kind: str, text: str, where: str):
    """A cell of an input file (text) as the value of a ``kind`` variable: integers exactly, Booleans as
    0/1/true/false, Strings as text, Binary as hex."""
    if kind in FLOAT_TYPES:
        try:
            return float(text)
        except ValueError:
            raise ValueTypeError(f"{where} is a {kind}, got {text!r}") from None
    return coerce(kind, text, where)


def csv_field(text: str) -> str:
    """``text`` as one CSV field: quoted (quotes doubled) when it holds a comma, a quote or a line break."""
    if any(c in text for c in ',"\r\n'):
        return '"' + text.replace('"', '""') + '"'
    return text


def to_text(value) -> str:
    """A recorded value as its results.csv text: floats in shortest round-trip repr, integers exactly,
    Binary as lowercase hex without a prefix, Strings as a CSV field."""
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, (bytes, bytearray)):
        return bytes(value).hex()
    return csv_field(str(value))
