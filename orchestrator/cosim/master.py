"""The master algorithm: fixed-step, multi-rate co-simulation of FMUs connected by variable name.

Each FMU steps at its own communication step, a whole multiple r_i of the master step
h (``step_size`` under ``[fmus.<instance>]``; by default the step a fixed-step FMU
declares, else h). At each master communication point t_k = t0 + k h (from a step
counter) the master fills the row in the order :mod:`orchestrator.cosim.schedule` derives from
what the FMUs declare (ModelStructure dependencies): first every output that depends on
no fed input, then, along the direct-feedthrough graph, each FMU's inputs once their
sources are final and its direct-feedthrough outputs right after; an algebraic loop (a
cycle of direct feedthrough) is swept until its values change by less than
``[master].loop_tolerance`` (relative to the value, absolute below 1), at most
``loop_iterations`` sweeps. An FMU is read and fed only at the start of each of its own
steps; between them its outputs are held (sample and hold). Then the row (every output of
every FMU) goes to the recorder, and every FMU whose step starts at t_k steps over
[t_k, t_k + r_i h]. Before the first exchange the row holds every output as the FMUs give
it after initialisation, never a zero of the master's.

Under ``[master] scheme = "jacobi"`` (libcosim's fixed-step algorithm) every FMU steps on the
outputs of the last communication point instead: at t_k every output is read, then every
input is set from that row, then every FMU steps; no loop is detected or iterated. Before the
first step the values propagate along the connections as libcosim's initialisation does:
N - 1 rounds of "set every input, read every output" for N FMUs (a controller with direct
feedthrough thus starts on its first inputs, as in libcosim). Multi-rate as above: an FMU is read
and fed at the start of its own steps (libcosim transfers a value only at common multiples of the
two FMUs' steps; the values are the same whenever one step divides the other). A connection may carry a linear
transformation (``[[connections]] factor``, ``offset``): the input gets factor * source + offset.

Under OSP's ``ecco`` algorithm (an OSP structure's ``<Algorithm>ecco</Algorithm>``) the steps vary: every FMU
steps on the last point's outputs (Jacobi), all with one step that a controller on the power bonds' residual energy
sets after each step (:mod:`orchestrator.cosim.ecco`, libcosim's ``ecco_algorithm``); the run ends at the first
point at or just short of the stop time, the last step not clipped.

An FMU that asks to end the simulation (:class:`~orchestrator.common.errors.FmuTerminated`) ends
the run there: a last row at the time it reached, everything kept, not a failure.

What is kept of the rows, and how, is the observers' business
(:mod:`orchestrator.cosim.recording`); how long each call takes is a wrapper's
(:mod:`orchestrator.cosim.timing`): neither is woven into the algorithm. An FMU with a
contract is seen through its port maps (:mod:`orchestrator.system.ports`); an input fed from a
file through :mod:`orchestrator.system.inputs`. The master calls only the functions every FMI
co-simulation FMU has: no FMU state, no rollback.

This module holds :func:`run` and the step loop. The wiring (names, steps, the row, where each input
comes from) is :mod:`orchestrator.cosim.wiring`; instantiating, parameters and leaving initialisation,
:mod:`orchestrator.cosim.initialise`; the compiled reads, writes and loops of one communication point
(and the Jacobi scheme's), :mod:`orchestrator.cosim.exchange`.
"""
from __future__ import annotations

import contextlib
import time as _time

import numpy as np

from ..common.errors import CosimError, FmuFileError, FmuTerminated, InitialisationError
from ..common.process import InterruptHolder
from ..fmi.base import FmuError
from ..fmi.factory import open_fmu
from ..system.contracts import ContractError
from ..system.ports import resolve
from ..system.scenario import LOOP_ITERATIONS, LOOP_TOLERANCE, Scenario, ScenarioError
from .ecco import Ecco
from .exchange import LoopError, compile_ops, every_step, exchange_plan, fill_row, jacobi_ops
from .initialise import calculated_parameters, initialise
from .recording import MemoryObserver, Recorder, Results
from .wiring import fmu_steps, wire

__all__ = ["run", "fmu_steps", "ContractError", "CosimError", "InitialisationError", "LoopError"]
"""What callers take from here: the run, and the errors it raises (ContractError: from ports.resolve)."""


def run(scenario: Scenario, fmu_paths: dict, progress=None, observers=None, instrument=None, pacer=None,
        report=None, steer=None) -> Results:
    """Run the scenario. ``fmu_paths`` maps built-in FMU names to files.

    ``observers`` receive the rows (:mod:`orchestrator.cosim.recording`); by default they are
    kept in memory and returned in the :class:`Results`. ``instrument(fmu)``, if given,
    wraps each loaded FMU (e.g. :class:`orchestrator.cosim.timing.TimedFmu`). ``pacer(k)``, if given, is
    called at the top of each communication point (e.g. :class:`orchestrator.cosim.realtime.Pacer`).
    ``report(line)``, if given, is told of each algebraic loop found, before the first step.
    ``steer(k, t)``, if given, is called at the top of each communication point, after the pacer. It may block
    there (a pause), stop the run (a KeyboardInterrupt whose text says how; its ``stopped_as`` becomes the
    CosimError's ``signal_name``), or return changes ``[(instance, variable, value)]`` of tunable parameters: each
    is set before the point's exchange (:meth:`~orchestrator.fmi.base.FmuBase.set_tunable`) and told to
    ``steer.applied(t, "instance.variable", old, new)``, or, refused (no such instance or variable, not tunable),
    to ``steer.refused(t, "instance.variable", reason)``; then it is asked again at the same point, until it
    returns none.

    Raises ScenarioError before any FMU is instantiated for wiring problems,
    InitialisationError when an FMU refuses its parameters or fails to initialise
    (nothing was run), and CosimError, carrying the partial results, when an FMU fails
    or the run is interrupted. Every FMU is terminated and freed in all cases (except an
    instance that returned fmi2Fatal, which FMI 2.0 forbids to call again). An FMU that asks
    to end the simulation ends the run normally: ``Results.stopped_by`` says which and when.
    """
    fmus, holder = {}, InterruptHolder()
    try:
        results = _run(scenario, fmu_paths, fmus, holder, progress, observers, instrument, pacer, report, steer)
    except CosimError as exc:
        exc.teardown = {name: fmu.closed_as for name, fmu in fmus.items()}
        exc.interrupted = exc.interrupted or holder.received
        exc.signal_name = holder.signal_name if holder.received else getattr(exc, "stopped_as", None) \
            if exc.interrupted else None
        raise
    if holder.received:   # Ctrl-C while the finished run was wound up: every row is kept all the same
        raise holder.interrupt()
    return results


def _or(value, default):
    return default if value is None else value


def _stopped(holder) -> str:
    """How the run was stopped: "interrupted by the user" (Ctrl-C) or "stopped by SIGTERM"."""
    return "stopped by SIGTERM" if holder.signal_name == "SIGTERM" else "interrupted by the user"


def _kept(recorder) -> str:
    if recorder.last_time is None:
        return "no rows were recorded"
    return f"rows up to t = {recorder.last_time!r} s are kept"


def _apply(changes, fmus, t, steer) -> None:
    """Set the changes ``steer`` asked for at time t (s), between two steps (:func:`run` says how)."""
    for instance, variable, value in changes:
        name = f"{instance}.{variable}"
        try:
            fmu = fmus[instance]
            old = fmu.set_tunable(variable, value)
        except (KeyError, ValueError, TypeError) as exc:
            reason = f"no FMU instance '{instance}'" if isinstance(exc, KeyError) and instance not in fmus else \
                str(exc).strip("'\"")
            steer.refused(t, name, reason)
            continue
        steer.applied(t, name, old, value)


def _fixed_points(t0: float, h: float, n: int):
    """(k, t = t0 + k h in s, whether it is the last point) of a fixed-step run's n + 1 points."""
    return ((k, t0 + k * h, k == n) for k in range(n + 1))


def _run(scenario, fmu_paths, fmus, holder, progress, observers, instrument, pacer, report, steer) -> Results:
    h, t0 = scenario.step_size, scenario.start_time
    n = scenario.steps          # ecco: an estimate, which the observers lay out their rows for
    if scenario.ecco is not None and pacer is not None:
        raise ScenarioError(f"{scenario.source}: the ecco algorithm varies its steps; a run paced in real time "
                            f"needs fixed ones")
    memory = MemoryObserver() if observers is None else None
    recorder = Recorder([memory] if memory is not None else observers, guard=holder.deferred)
    with contextlib.ExitStack() as stack:
        stack.callback(holder.release)   # runs last, once every FMU is closed
        holder.watch()
        for spec in scenario.fmus:
            fmu = stack.enter_context(open_fmu(fmu_paths.get(spec.fmu, spec.fmu), spec.name, spec.interface))
            if spec.tolerance is not None:
                fmu.tolerance = spec.tolerance
            if instrument is not None:
                fmu = instrument(fmu)
            if spec.contract:
                fmu = resolve(fmu, spec.contract, spec.ports, f"{scenario.source}: [fmus.{spec.name}]")
            fmus[spec.name] = fmu
        ecco = None if scenario.ecco is None else Ecco(scenario.ecco, scenario.bonds, fmus, t0, scenario.stop_time)
        steps = fmu_steps(scenario, fmus)
        members, initial, names = wire(scenario, fmus, steps)
        jacobi = scenario.scheme == "jacobi" or scenario.ecco is not None     # ecco is Jacobi
        schedule = None if jacobi else exchange_plan(members)
        recorder.check(names, scenario.source)
        kinds = [m.fmu.kind(v) for m in members for v in m.output_names]
        row = [0.0] * len(names)
        calculated, stopped = {}, [None]
        clock = _time.perf_counter
        wall0, t = clock(), t0
        loops = [] if jacobi else [loop.describe() for loop in schedule.loops]
        if report is not None:
            for loop in loops:
                report(f"algebraic loop: {loop}; solved by iteration")
            unused = [key for key in ("loop_tolerance", "loop_iterations") if getattr(scenario, key) is not None]
            if jacobi and unused:
                report(f"scheme = 'jacobi': {' and '.join(unused)} ignored (no algebraic loop is iterated)")
            if ecco is not None and scenario.scheme != "jacobi":
                report(f"scheme = {scenario.scheme!r} not used: the ecco algorithm steps every FMU on the outputs of "
                       f"the last communication point (Jacobi), as libcosim does")

        def results(complete: bool, message: str = "") -> Results:
            time, data = memory.arrays() if memory is not None else (np.zeros(0), np.zeros((0, len(names))))
            last = recorder.last_time if recorder.last_time is not None else float("nan")
            return Results(names, time, data, complete, message, clock() - wall0, h, recorder.rows_seen, last,
                           dict(steps), calculated, stopped[0], loops, None if ecco is None else ecco.report())

        try:
            initialise(scenario, fmus, members, initial, steps)
            if jacobi:
                ops, prelude = jacobi_ops(members)
            else:
                ops = compile_ops(members, schedule, _or(scenario.loop_tolerance, LOOP_TOLERANCE),
                                  _or(scenario.loop_iterations, LOOP_ITERATIONS))
            fill_row(members, row, t0)
            if jacobi:
                prelude(row, t0)
        except (FmuError, FmuFileError) as exc:
            holder.hold()
            if holder.received:   # the interrupt landed inside an FMU's own code
                message = f"{_stopped(holder)} before the run started, inside {exc}".splitlines()[0]
                raise CosimError(message, results(False, message), interrupted=True) from None
            if isinstance(exc, FmuFileError):
                raise
            raise InitialisationError(f"the run did not start: {exc}") from None
        except FmuTerminated as exc:
            holder.hold()
            raise InitialisationError(f"the run did not start: {exc} (during initialisation)") from None
        except KeyboardInterrupt:
            holder.hold()
            raise
        calculated.update(calculated_parameters(fmus))
        recorder.start(names, n, steps, kinds)
        complete = False
        calls, add = every_step(ops), recorder.add
        steppers = [(m.fmu.do_step, m.step, m.ratio) for m in members]   # ratio 1: no k % ratio test
        points = _fixed_points(t0, h, n)
        if ecco is not None:
            steppers, points = ecco.steppers(members), ecco.points()
            progress = None if progress is None else ecco.progress(progress)
        try:
            try:
                for k, t, final in points:
                    if pacer is not None:
                        pacer(k)
                    if steer is not None:
                        changes = steer(k, t)
                        while changes:          # asked again at the same point: it may hold there (a pause)
                            _apply(changes, fmus, t, steer)
                            changes = steer(k, t)
                    for op in calls:
                        op(row, t, k)
                    add(k, t, row)
                    if not final:
                        for do_step, step, ratio in steppers:
                            if ratio == 1 or k % ratio == 0:
                                do_step(t, step)
                    if progress is not None:
                        progress(k, n)
            except FmuTerminated as stop:       # the FMU ended the simulation: a last row where it stopped
                stopped[0] = {"fmu": stop.instance, "time": stop.time}
                t = stop.time
                fill_row(members, row, stop.time)
                recorder.add(k + 1, stop.time, row)
            complete = True
            if ecco is not None and report is not None and stopped[0] is None:
                report(f"ecco: the run ended at t = {t!r} s, its first communication point past the stop time "
                       f"{scenario.stop_time!r} s or less than 1 % of a step short of it (the last step is not "
                       f"clipped, as in libcosim)")
        except FmuError as exc:
            holder.hold()
            recorder.finish(False)
            if holder.received:   # the interrupt landed inside the FMU's own code
                message = (f"run {_stopped(holder)} at t = {t:.6g} s, inside FMU '{exc.instance}' "
                           f"({exc.call}), which failed; {_kept(recorder)}")
                raise CosimError(message, results(False, message), interrupted=True) from None
            message = f"{exc}\n{_kept(recorder)}"
            raise CosimError(message, results(False, message)) from None
        except KeyboardInterrupt as stop:
            # hold and flush at once (finally does both again; both are idempotent): the rows are kept
            # before anything else is done. A stop that is no signal (the steering hook's) says what it was.
            holder.hold()
            recorder.finish(False)
            how = _stopped(holder) if holder.received or not str(stop) else str(stop)
            message = f"run {how} at t = {t:.6g} s; {_kept(recorder)}"
            failure = CosimError(message, results(False, message), interrupted=True)
            failure.stopped_as = getattr(stop, "stopped_as", None)
            raise failure from None
        finally:
            holder.hold()               # from here to the last FMU closed, Ctrl-C is noted, not raised
            recorder.finish(complete)   # once: flushes what is held, also on an unexpected error
        return results(True)
