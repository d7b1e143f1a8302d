"""The one line that refuses bad input, in the command line's terms: the message led by the file it is about,
a library argument (``stop_time``) said as its flag. The command line prints it; ``serve`` shows it on its page."""
from __future__ import annotations

import re
from pathlib import Path

from ..common.errors import FmuFileError


_FILE_SUFFIXES = (".toml", ".fmu", ".ssp", ".xml", ".csv", ".png", ".json")


def _leads_with_a_file(text: str) -> bool:
    """Whether a message starts by naming a file ("<path>: ...") or an argument ("--plant ...")."""
    head = text.split(": ", 1)[0]
    return text.startswith("--") or Path(head).suffix.lower() in _FILE_SUFFIXES or head.endswith(" not found")


def _with_flag(text: str, exc: Exception) -> str:
    """A library message about a keyword argument (:attr:`ScenarioError.argument`, e.g. ``stop_time``) in the
    command line's terms: its first mention becomes the flag (``--stop-time``), or the flag is appended."""
    argument = getattr(exc, "argument", None)
    if not argument:
        return text
    flag = "--" + argument.replace("_", "-")
    found = re.search(rf"(?<![\w./-]){re.escape(argument)}(?![\w./-])", text)   # a word, not part of a path
    return text[:found.start()] + flag + text[found.end():] if found else f"{text} with {flag}"


def refusal(exc: Exception, source: str = "") -> str:
    """The line (and an FMU's log under it) that refuses bad input: the message, led by the file the command
    reads when the message names no file or argument of its own."""
    text = " ".join(str(exc).split()) if isinstance(exc, OSError) else _with_flag(str(exc), exc)
    if isinstance(exc, OSError) and exc.filename is not None:
        text = f"{exc.filename}: {exc.strerror or text}"
    names_one = isinstance(exc, (FmuFileError, OSError)) or _leads_with_a_file(text) or source in text
    return text if names_one or not source else f"{source}: {text}"
