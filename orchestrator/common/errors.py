"""The errors a run ends with, each mapped to an exit status by the command line.

Light on purpose (no numpy, no fmpy): the command line imports it first, so that even an
interrupt while the heavy modules load is answered properly.
"""
from __future__ import annotations

from pathlib import Path


class ScenarioError(ValueError):
    """A scenario, an argument or an FMU's fit to its role is wrong; the message names the key and the value.
    Exit status 2: the run did not start.

    ``argument``: the keyword argument of :func:`orchestrator.run` the message is about (``"stop_time"``), if
    any. Library messages speak of it by that name; the command line shows its flag instead
    (:func:`orchestrator.cli.refusal`)."""

    def __init__(self, *args, argument: str | None = None):
        super().__init__(*args)
        self.argument = argument


class InitialisationError(ScenarioError):
    """An FMU refused its parameters or failed to initialise: the run did not start (exit status 2)."""


class ValueTypeError(ScenarioError, TypeError):
    """A value does not fit the FMU variable it is set to (a boolean for a Real, inf or 2**40 for an Integer,
    a number for a String); the message names the FMU, its file, the variable and the value (exit status 2)."""


class FmuFileError(ValueError):
    """An FMU file cannot be used; the message is one line naming the file and the reason (exit status 2)."""

    def __init__(self, path, reason: str):
        super().__init__(f"{path}: {reason}")
        self.path, self.reason = Path(path), reason


class CosimError(RuntimeError):
    """The run stopped early; ``results`` holds what was recorded up to then (exit status 1, or 130
    when ``interrupted``: the user pressed Ctrl-C, 143 for SIGTERM). ``signal_name``: "SIGINT" or "SIGTERM"
    when interrupted. ``teardown``: what became of each FMU instance (``Fmu.closed_as``), filled in once
    they are closed."""

    def __init__(self, message: str, results, interrupted: bool = False):
        super().__init__(message)
        self.results, self.interrupted, self.teardown = results, interrupted, {}
        self.signal_name = "SIGINT" if interrupted else None


class FmuTerminated(Exception):
    """An FMU asked to end the simulation (FMI 2.0 co-simulation: a discarded step with fmi2Terminated;
    Model Exchange and FMI 3.0: ``terminateSimulation``) at ``time`` (s), the time it reached. Not a
    failure: the master ends the run there and keeps everything."""

    def __init__(self, instance: str, time: float):
        super().__init__(f"FMU '{instance}' ended the simulation at t = {time:g} s")
        self.instance, self.time = instance, float(time)


class ResultsWriteError(RuntimeError):
    """Writing the results file failed (a full disk, a file-size limit, a folder no longer writable): not a
    bug. The message is one line naming the file, the OS error and the last time fully in the file (exit
    status 1); the file holds every row up to that time, whole."""

    def __init__(self, path, reason: str, last_time_s=None):
        reason = reason[:1].lower() + reason[1:]
        kept = "no row is in it" if last_time_s is None else f"rows up to t = {last_time_s:.10g} s are in it"
        super().__init__(f"{reason} writing {path}; {kept}")
        self.path, self.reason, self.last_time_s = Path(path), reason, last_time_s


class Terminated(KeyboardInterrupt):
    """SIGTERM (a job scheduler, ``timeout``, a container stopping): handled as Ctrl-C is, the rows so far
    kept, exit status 143."""
