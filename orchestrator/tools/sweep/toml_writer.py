"""TOML text from TOML data (:func:`toml_text`): the one TOML writer, for each run's scenario in a sweep
(runs/<run>.toml and the file a run's process reads). Tables become ``[a.b]`` sections, arrays of
tables are written inline; ``tomllib.loads(toml_text(doc)) == doc``."""
from __future__ import annotations

import json
import math
import re

_BARE = re.compile(r"[A-Za-z0-9_-]+")


def _key(k: str) -> str:
    return k if _BARE.fullmatch(k) else _string(k)


def _string(s: str) -> str:
    return json.dumps(s).replace("\x7f", "\\u007f")   # JSON's escapes are TOML's; TOML also escapes DEL


def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, str):
        return _string(v)
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(f"cannot write {v!r} ({type(v).__name__}) as TOML")


def toml_text(doc: dict) -> str:
    """``doc`` (what tomllib gives: tables, arrays, strings, numbers, booleans) as TOML text;
    tomllib.loads(toml_text(doc)) == doc. Arrays of tables are written inline."""
    lines = []

    def table(d: dict, path: list):
        if path:
            lines.append("[" + ".".join(_key(p) for p in path) + "]")
        for k, v in d.items():
            if not isinstance(v, dict):
                lines.append(f"{_key(k)} = {_value(v)}")
        for k, v in d.items():
            if isinstance(v, dict):
                table(v, path + [k])

    table(doc, [])
    return "\n".join(lines) + "\n"
