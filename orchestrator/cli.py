"""``delta-cosim``: build the FMUs, run the paper's experiment, compare methods, analyse the loop."""
from __future__ import annotations

import argparse
import errno
import os
import re
import sys
from pathlib import Path

from .common.errors import CosimError, FmuFileError, ResultsWriteError, ScenarioError, Terminated
from .common.notes import as_lines
from .common.process import leave, write_file
from .system.scenario import DEFAULT_SCENARIO
from .tools import analyze, compare, prepare, run_folder, ssp_command
from .tools.serve import command as serve_command
from .tools.sweep import command as sweep_command
from .tools.identify import command as identify_command
from .tools.tune import command as tune_command

# numpy, fmpy and the master are imported by the commands that need them, not here: an
# interrupt while they load is then an interrupt of the command (exit status 130)

WRITE_FAILURES = (errno.ENOSPC, errno.EFBIG, errno.EDQUOT)
"""A write that failed for want of room (a full disk, a file-size limit, a quota): not a bug, exit status 1."""

TOOLS = (prepare, run_folder, compare, analyze, ssp_command, sweep_command, tune_command, identify_command,
         serve_command)
"""The modules whose ``add_parser`` adds a command (build, run, compare, analyze, export-ssp, sweep, tune,
identify, serve), in the order ``--help`` lists them; each sets the ``func`` that runs its command."""


def build_parser() -> argparse.ArgumentParser:
    """``delta-cosim`` and its commands, each added by its tool (:data:`TOOLS`)."""
    ap = argparse.ArgumentParser(prog="delta-cosim", description=__doc__)
    sub = ap.add_subparsers(dest="command", required=True)
    for tool in TOOLS:
        tool.add_parser(sub)
    return ap


def _check_flags(args) -> None:
    """What the parsers do not check: a flag that needs another one, or rules one out (ScenarioError)."""
    if getattr(args, "realtime_factor", None) is not None and not args.realtime:
        raise ScenarioError("--realtime-factor needs --realtime")
    workers = getattr(args, "workers", None)
    if workers is not None and (workers < 1 or args.scheduler):
        raise ScenarioError(f"--workers {workers}: a number >= 1 of local workers, without --scheduler")


def _source(args) -> str:
    """The file the command reads (its scenario, or the sweep spec), as its messages name it."""
    if getattr(args, "spec", None):
        return str(Path(args.spec))
    if "scenario" in vars(args):
        return str(Path(args.scenario)) if args.scenario else str(DEFAULT_SCENARIO)
    return ""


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


def _crash_folder(args):
    """Where crash.txt goes: the command's output folder (export-ssp writes a file: none)."""
    return None if args.command == "export-ssp" or not getattr(args, "out", None) else Path(args.out)


def _write_crash(text: str, folder):
    """crash.txt holding ``text`` in ``folder``, else in a new folder in the temporary directory; None if neither
    can be written."""
    import tempfile

    for where in ([folder] if folder is not None else []) + [None]:
        try:
            where = Path(where) if where is not None else Path(tempfile.mkdtemp(prefix="delta-cosim-crash-"))
            where.mkdir(parents=True, exist_ok=True)
            write_file(where / "crash.txt", text)
            return where / "crash.txt"
        except OSError:
            continue
    return None


def report_crash(exc: BaseException, folder=None, command: str = "") -> int:
    """An unexpected error (a bug, not bad input): its traceback into ``folder``/crash.txt (else a new folder in the
    temporary directory), one line on stderr saying where; exit status 1."""
    import traceback

    path = _write_crash(f"delta-cosim {command} stopped on an unexpected error: this is a bug in delta-cosim, not "
                        f"in its input. Please report it, with this file and the command that gave it.\n\n"
                        + "".join(traceback.format_exception(exc)), folder)
    said = " ".join(str(exc).split())[:300] or "(no message)"
    kept = f"the traceback is in {path}" if path else "the traceback could not be written"
    print(f"delta-cosim: unexpected error (a bug: please report it): {type(exc).__name__}: {said}; {kept}",
          file=sys.stderr)
    return 1


def main(argv=None) -> int:
    """The command line: 0 ok; 2 bad input (one line naming the file, the key or member and the reason; an FMU's
    log may follow); 1 an FMU or the master failed (error.txt), writing the results failed (a full disk: one line),
    or an unexpected error (crash.txt); 130 Ctrl-C; 143 SIGTERM (with :func:`entry`'s handler)."""
    try:
        args = build_parser().parse_args(argv)
    except KeyboardInterrupt as exc:    # building the parser imports as it goes (argparse's gettext): tenths of a second
        return _interrupted(exc)
    try:
        _check_flags(args)
        with as_lines():         # the library's notes (warnings) as the command's own lines on stderr
            args.func(args)
    except ResultsWriteError as exc:
        print(f"delta-cosim: {exc}", file=sys.stderr)
        return 1
    except (ScenarioError, FmuFileError, OSError) as exc:
        if isinstance(exc, OSError) and exc.errno in WRITE_FAILURES and exc.filename is not None:
            print(f"delta-cosim: {exc.strerror[:1].lower()}{exc.strerror[1:]} writing {exc.filename}", file=sys.stderr)
            return 1
        if isinstance(exc, OSError) and exc.filename is None:    # not a file the user named: unexpected
            return report_crash(exc, _crash_folder(args), args.command)
        print(f"delta-cosim: error: {refusal(exc, _source(args))}", file=sys.stderr)
        return 2
    except CosimError as exc:
        if exc.signal_name == "SIGTERM":
            print(f"delta-cosim: {' '.join(str(exc).split())} (partial results were written)", file=sys.stderr)
            return 143
        if exc.interrupted:
            print(f"delta-cosim: {exc}\n(partial results were written)", file=sys.stderr)
            return 130
        print(f"delta-cosim: the co-simulation failed: {exc}\n(partial results were written)", file=sys.stderr)
        return 1
    except KeyboardInterrupt as exc:
        return _interrupted(exc)
    except Exception as exc:
        return report_crash(exc, _crash_folder(args), args.command)
    return 0


def _interrupted(exc: KeyboardInterrupt) -> int:
    """Ctrl-C (130) or SIGTERM (143) outside a run, said in one line."""
    if isinstance(exc, Terminated):
        print("delta-cosim: stopped by SIGTERM", file=sys.stderr)
        return 143
    print("delta-cosim: interrupted", file=sys.stderr)
    return 130


def entry() -> None:
    """Console-script entry: run, then leave hard (:func:`orchestrator.common.process.leave`): every output is
    written and closed by then, and the interpreter's teardown (a few tenths of a second with numpy,
    scipy and the FMUs loaded) does nothing a finished command needs. After an interrupt it must not
    run at all (leave says why). Its figures are only written to files: matplotlib's backend is Agg, chosen
    here before anything imports pyplot (the library chooses none)."""
    os.environ["MPLBACKEND"] = "Agg"
    from .common.process import command_signals
    from .outputs import plot_launch

    command_signals()
    if sys.argv[1:2] == ["run"]:       # its figures' process, before the imports (plot_launch says why)
        plot_launch.start_early()
    try:
        code = main()
    finally:
        plot_launch.discard_early()
    leave(code, hard=True)


if __name__ == "__main__":
    entry()
