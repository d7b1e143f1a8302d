"""A run of the page's, in its own process: the scenario it names into its run folder, as ``delta-cosim run``
makes it (:func:`~orchestrator.tools.run_folder.run_into_folder`: results.csv, metrics.json, the PNGs), fed
out to the page (:mod:`.feed`) and steered from it (:mod:`.steering`).

Everything the run says goes up the pipe: ``("scenario", metrics spec, stop time s)``, ``("gains",
instance, {name: value})`` for a controller with tunable
gains, the feed's rows, the steering's pauses and events, then one of ``("done", metrics, summary, files)``,
``("stopped", message, files)`` or ``("failed", line, files)``, ``line`` the one line the command line would print.
"""
from __future__ import annotations

import os
import signal
from argparse import Namespace
from pathlib import Path

GAINS = ("Kp", "Ki", "Kd")
"""The PID gains the page can change, each ``name[1..3]`` (rad-based SI units: N*m/rad, N*m/(rad*s), N*m*s/rad)."""


def _quiet(k, n):
    """No progress bar: the page shows the run's time."""


def tunable_gains(scenario, paths) -> tuple:
    """(instance, {"Kp[1]": value, ...}) of the first FMU in ``scenario`` whose gains (:data:`GAINS`, 3 each) are
    tunable parameters: their start values, with the scenario's own parameters over them; (None, {}) if none."""
    from ...fmi.files import read_fmu_file

    for spec in scenario.fmus:
        path = paths.get(spec.fmu, spec.fmu)
        if not str(path).endswith(".fmu") or not Path(path).is_file():
            continue
        names = {f"{g}[{j}]" for g in GAINS for j in (1, 2, 3)}
        found = {v.name: v for v in read_fmu_file(path, spec.interface)[0].modelVariables if v.name in names}
        if len(found) == len(names) and all(v.variability == "tunable" for v in found.values()):
            given = spec.parameters or {}
            values = {}
            for name, var in sorted(found.items()):
                base, index = name[:-3], int(name[-2])
                value = given.get(name, given.get(base))
                value = value[index - 1] if isinstance(value, (list, tuple)) else value
                values[name] = float(var.start if value is None else value)
            return spec.name, values
    return None, {}


def _files(folder: Path) -> list:
    return sorted(p.name for p in folder.iterdir() if p.is_file()) if folder.is_dir() else []


def spare(conn) -> None:
    """A run's process started before it is asked for (:class:`~.runs.Runs` keeps one ready): the interpreter, the
    master's imports and the figures' process (:class:`~orchestrator.outputs.plot_process.PlotProcess`, importing
    matplotlib) are ready when the page's request comes down ``conn``; then :func:`work`. None, or the pipe closed:
    it leaves without running."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)    # the server's Ctrl-C: it stops this run with Stop, then waits
    _end_with_the_server()
    os.environ["MPLBACKEND"] = "Agg"
    import fmpy.fmi2  # noqa: F401  (what a run imports, imported while the process waits)

    from ...cosim import master  # noqa: F401
    from ...outputs.plot_process import PlotProcess
    from .. import run_folder  # noqa: F401

    plotter = PlotProcess()
    try:
        request = conn.recv()
    except (EOFError, OSError):
        request = None
    from ...common.notes import as_lines

    try:
        if request is not None:
            with as_lines():         # its notes on its stderr, as the command line shows them
                work(request, conn, plotter)
    finally:
        plotter.close()
    from ...common.process import leave

    leave(0, hard=True)      # at once: the server is not kept waiting for this interpreter's teardown


def work(request: dict, conn, plotter=None) -> None:
    """The run's body: ``request`` (the page's choices: ``scenario``, ``plant``, ``mode``, ``stop_time``,
    ``realtime``, ``folder``, ``fmu_dir``) run, every outcome told up ``conn``; ``plotter``: the figures' process
    (None: one is started)."""
    folder = Path(request["folder"])
    try:
        outcome = _run(request, conn, folder, plotter)
    except BaseException as exc:                 # never silent: every failure is one line on the page
        outcome = ("failed", _line(exc), _files(folder))
    try:
        conn.send(outcome)
        conn.close()
    except OSError:             # the server is gone: the run folder holds what the run left
        pass


def _end_with_the_server() -> None:
    """SIGTERM to this process when the server's ends however it ends (Linux's PR_SET_PDEATHSIG): the run then
    stops as ``run`` stops on SIGTERM, its rows kept, and no process is left behind."""
    import ctypes

    libc = ctypes.CDLL(None, use_errno=True)
    libc.prctl(1, int(signal.SIGTERM), 0, 0, 0)        # 1: PR_SET_PDEATHSIG
    if os.getppid() == 1:                               # the server was gone before that took effect
        os.kill(os.getpid(), signal.SIGTERM)


def _line(exc: BaseException) -> str:
    """The one line the page shows for ``exc``: what the library says (a refusal, an FMU's failure), or, for a bug,
    the exception's type and text."""
    from ...common.errors import CosimError, FmuFileError, ScenarioError

    text = " ".join(str(exc).split())
    if isinstance(exc, (ScenarioError, FmuFileError, OSError)):
        return f"error: {text}"
    if isinstance(exc, CosimError):
        return f"the co-simulation failed: {text}"
    return f"unexpected error (a bug: please report it): {type(exc).__name__}: {text[:300]}"


def _run(request, conn, folder, plotter):
    from ...common.errors import CosimError
    from ...cosim.realtime import Pacer
    from ..arguments import scenario_from_args
    from ..prepare import built_fmus
    from ..run_folder import results_path, run_into_folder, summary
    from .feed import Feed
    from .steering import Steering

    args = Namespace(command="serve", scenario=request.get("scenario"), plant=request.get("plant"),
                     plant_interface=None, stop_time=request.get("stop_time"), interface=None, step_size=None,
                     tolerance=None, input=None)
    scenario = scenario_from_args(args, request.get("mode"))
    conn.send(("scenario", dict(scenario.metrics), scenario.stop_time))   # (fails:
    # the server is gone, and so is the run)
    paths = built_fmus(request["fmu_dir"], scenario)
    instance, gains = tunable_gains(scenario, paths)
    conn.send(("gains", instance, gains))
    factor = request.get("realtime")
    pacer = None if factor is None else Pacer(scenario.step_size, float(factor))
    folder.mkdir(parents=True, exist_ok=True)
    steering = Steering(conn, folder / "events.csv", pacer)
    try:
        metrics, _ = run_into_folder(scenario, paths, folder, "serve", realtime=pacer, plotter=plotter,
                                     watchers=[Feed(conn)], steer=steering, progress=_quiet)
    except CosimError as exc:
        if exc.interrupted:
            return "stopped", " ".join(str(exc).split()), _files(folder)
        raise
    finally:
        steering.close()
    return "done", metrics, summary(metrics, folder, results_path(folder, scenario).name), _files(folder)
