"""Notes about a run (a step rounded, an algebraic loop found, a scheme chosen, a value that is not finite):
not failures, but what a user should know of how the run was made.

The library never prints them. :func:`note` issues each as a :class:`RunNote` warning, so a Python caller
(``orchestrator.run``) sees them as warnings (``warnings.catch_warnings``, ``pytest.warns``, ``-W error::...``);
the command line shows them as it always has, one ``delta-cosim: ...`` line each on stderr (:func:`as_lines`).
"""
from __future__ import annotations

import sys
import warnings
from contextlib import contextmanager


class RunNote(UserWarning):
    """A note about how a run was made (see the module docstring)."""


def note(line: str) -> None:
    """Issue ``line`` as a :class:`RunNote`."""
    warnings.warn(line, RunNote, stacklevel=2)


@contextmanager
def as_lines(prefix: str = "delta-cosim: ", stream=None):
    """Within: every RunNote shown as one line, ``prefix`` + the note, on ``stream`` (stderr), each time it is
    issued; other warnings as Python shows them."""
    shown = warnings.showwarning

    def show(message, category, filename, lineno, file=None, line=None):
        if issubclass(category, RunNote):
            out = stream or sys.stderr
            print(f"{prefix}{message}", file=out, flush=True)
        else:
            shown(message, category, filename, lineno, file, line)

    with warnings.catch_warnings():
        warnings.simplefilter("always", RunNote)
        warnings.showwarning = show
        yield
