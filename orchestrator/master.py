"""The master algorithm: fixed-step, multi-rate co-simulation of FMUs connected by variable name.

Each FMU steps at its own communication step, a whole multiple r_i of the master step
h (``step_size`` under ``[fmus.<instance>]``; by default the step a fixed-step FMU
declares, else h). At each master communication point t_k = t0 + k h (from a step
counter) the master first reads the outputs that depend on no input (ModelStructure
dependencies) of the FMUs whose step ends there, then goes through the FMUs in
scenario order (Gauss-Seidel): at the start of each of its own steps it sets an
FMU's inputs from the latest outputs of their sources and re-reads the outputs of
an FMU with direct feedthrough, so the controller answers at t_k for inputs at t_k.
Between its steps an FMU's outputs are held (sample and hold). Then it hands the
row (every output of every FMU) to the recorder and steps every FMU whose step
starts at t_k over [t_k, t_k + r_i h]. With every r_i = 1 this is the single-rate
algorithm, value for value.

What is kept of the rows, and how, is the observers' business
(:mod:`orchestrator.recording`); how long each call takes is a wrapper's
(:mod:`orchestrator.timing`): neither is woven into the algorithm. An FMU with a
contract is seen through its port maps (:mod:`orchestrator.ports`). The master calls
only the functions every FMI 2.0 co-simulation FMU has: no FMU state, no rollback.
"""
from __future__ import annotations

import contextlib
import math
import time as _time
from dataclasses import dataclass
from operator import itemgetter

import numpy as np

from components.stepping import same_step, whole_steps

from .contracts import ContractError  # noqa: F401  (raised by ports.resolve; importable from here)
from .errors import CosimError, InitialisationError
from .fmu import FmuError, FmuFileError, open_fmu
from .ports import resolve
from .process import InterruptHolder
from .recording import MemoryObserver, Recorder, Results
from .scenario import Scenario, ScenarioError


def _expand(fmu, name: str) -> list:
    if name in fmu.variables:
        return [name]
    elements, i = [], 1
    while f"{name}[{i}]" in fmu.variables:
        elements.append(f"{name}[{i}]")
        i += 1
    if not elements:
        raise ScenarioError(f"FMU '{fmu.name}' ({fmu.path.name}) has no variable '{name}'")
    return elements


def _pairs(fmus: dict, pairs) -> list:
    out = []
    for a, b in pairs:
        (ia, va), (ib, vb) = a.split(".", 1), b.split(".", 1)
        ea, eb = _expand(fmus[ia], va), _expand(fmus[ib], vb)
        if len(ea) != len(eb):
            raise ScenarioError(f"cannot connect {a} ({len(ea)} values) to {b} ({len(eb)} values)")
        out.extend((ia, x, ib, y) for x, y in zip(ea, eb))
    return out


def fmu_steps(scenario: Scenario, fmus: dict) -> dict:
    """Each instance's communication step (s), checked: a whole multiple of the master step that divides the
    run, and a fixed-step FMU's own step. Refuses a second instance of a once-per-process FMU."""
    h, span, steps, seen = scenario.step_size, scenario.stop_time - scenario.start_time, {}, {}
    for spec in scenario.fmus:
        fmu = fmus[spec.name]
        fixed = fmu.fixed_step()
        step = spec.step(h, fixed)
        where = f"FMU '{spec.name}' ({fmu.path.name})"
        if fixed is not None and not same_step(fixed, step):
            raise ScenarioError(f"{where} cannot handle a variable communication step and declares stepSize = "
                                f"{fixed} s, but [fmus.{spec.name}].step_size is {step!r} s")
        if not whole_steps(step, h):
            raise ScenarioError(f"{where}: its step {step!r} s is not a whole multiple of the master step "
                                f"[master].step_size = {h!r} s")
        if whole_steps(span, step) is None:
            raise ScenarioError(f"{where}: the run of {span!r} s (stop_time - start_time) is not a whole number of "
                                f"its steps of {step!r} s")
        steps[spec.name] = h if whole_steps(step, h) == 1 else step
        if fmu.capability("canBeInstantiatedOnlyOncePerProcess"):
            key = fmu.md.guid
            if key in seen:
                raise ScenarioError(f"FMU '{spec.name}' and '{seen[key]}' are the same FMU ({fmu.path.name}), "
                                    f"which can be instantiated only once per process")
            seen[key] = spec.name
    return steps


@dataclass
class _Member:
    """One FMU in the loop: where its inputs come from and where its outputs go in the row."""

    fmu: object                  #: the loaded FMU (through its port maps)
    input_names: list            #: its connected inputs
    sources: list                #: row position of the source of each input
    output_names: list           #: all its outputs, recorded
    offset: int                  #: position of its first output in the row
    feedthrough: bool            #: an output depends directly on a connected input
    step: float                  #: its communication step, s
    ratio: int                   #: its step in master steps
    read: object = None          #: set once instantiated: () -> list of outputs
    write: object = None         #: set once instantiated: (values) -> None

    def __post_init__(self):
        self.end = self.offset + len(self.output_names)      #: one past its last output in the row
        self.gather = (itemgetter(*self.sources) if len(self.sources) > 1 else
                       (lambda row, p=self.sources[0]: (row[p],)) if self.sources else None)


def _parameters(spec, step: float) -> dict:
    params = dict(spec.parameters)
    if spec.step_size_parameter:
        params[spec.step_size_parameter] = step
    return params


def _wire(scenario: Scenario, fmus: dict, steps: dict):
    """Check names and causalities and lay out the row; returns (members, initial links, names)."""
    order = [s.name for s in scenario.fmus]
    for spec in scenario.fmus:
        for key in _parameters(spec, steps[spec.name]):
            if key not in fmus[spec.name].variables:
                raise ScenarioError(f"[fmus.{spec.name}.parameters].{key}: FMU '{spec.name}' "
                                    f"({fmus[spec.name].path.name}) has no variable '{key}'")
    links, initial = _pairs(fmus, scenario.connections), _pairs(fmus, scenario.initial)
    outputs = {i: f.output_names() for i, f in fmus.items()}
    for ia, x, ib, y in links + initial:
        if x not in outputs[ia]:
            raise ScenarioError(f"'{ia}.{x}' is not an output of FMU '{ia}'")
    for ia, x, ib, y in initial:
        if order.index(ia) >= order.index(ib):
            raise ScenarioError(f"initial connection {ia}.{x} -> {ib}.{y}: '{ia}' must come before '{ib}' in [fmus]")
    offsets, pos = {}, 0
    for i in order:
        offsets[i], pos = pos, pos + len(outputs[i])
    members = []
    for i in order:
        mine = [(y, offsets[ia] + outputs[ia].index(x)) for ia, x, ib, y in links if ib == i]
        feedthrough = bool(mine) and _feedthrough(fmus[i].md)
        members.append(_Member(fmus[i], [y for y, _ in mine], [p for _, p in mine], outputs[i], offsets[i],
                               feedthrough, steps[i], whole_steps(steps[i], scenario.step_size)))
    return members, initial, [f"{i}.{v}" for i in order for v in outputs[i]]


def _calculated_parameters(fmus: dict) -> dict:
    """Every calculated parameter of every FMU, read once initialisation is over: {"instance.name": value}."""
    return {f"{i}.{name}": fmu.get(name) for i, fmu in fmus.items()
            for name, v in fmu.variables.items() if v.causality == "calculatedParameter"}


def _feedthrough(md) -> bool:
    """An output depends directly on an input (ModelStructure; no dependencies listed means every one).
    Dependencies on states or parameters are not feedthrough: Model Exchange outputs list their states."""
    return any(u.dependencies is None or any(d.causality == "input" for d in u.dependencies) for u in md.outputs)


def _initialise(scenario: Scenario, fmus: dict, members, initial, steps: dict) -> None:
    """Instantiate, set parameters, then leave initialisation in order, applying initial links."""
    for spec in scenario.fmus:
        fmus[spec.name].instantiate(scenario.start_time, scenario.stop_time)
        for key, value in _parameters(spec, steps[spec.name]).items():
            fmus[spec.name].set(key, value)
    for m in members:
        for ia, x, ib, y in initial:
            if ib == m.fmu.name:
                m.fmu.set(y, fmus[ia].get(x))
        m.fmu.exit_initialization()
        m.read = _output_reader(m.fmu, m.output_names)
        m.write = m.fmu.real_writer(m.input_names) if m.input_names else None


def _output_reader(fmu, names):
    """() -> the outputs ``names`` as floats: Reals through the FMU's fast reader, other numbers (Integer,
    Boolean) one by one through their own getter. FMI 2.0 counts value references per type, so
    fmi2GetReal on an Integer's reference would read some Real instead."""
    kinds = [fmu.variable(n).type for n in names]
    reals = [i for i, k in enumerate(kinds) if k in ("Real", "Float64")]
    if len(reals) == len(names):
        return fmu.real_reader(names)
    for name, kind in zip(names, kinds):
        if kind == "String":
            raise ScenarioError(f"FMU '{fmu.name}': output {name} is a String, which the master cannot record")
    others = [(i, n) for i, (n, k) in enumerate(zip(names, kinds)) if k not in ("Real", "Float64")]
    read_reals = fmu.real_reader([names[i] for i in reals]) if reals else list

    def read():
        row = [0.0] * len(names)
        for i, value in zip(reals, read_reals()):
            row[i] = value
        for i, name in others:
            row[i] = float(fmu.get(name))
        return row
    return read


def _not_finite(m, values, t: float) -> None:
    """Raise FmuError naming the first output of ``m`` that is NaN or infinite (if any)."""
    for name, value in zip(m.output_names, values):
        if not math.isfinite(value):
            raise FmuError(m.fmu.name, "fmi2GetReal", t, f"output {name} = {value!r} is not finite", m.fmu.log)


def _exchange(members, row: list, t: float, k: int) -> None:
    """Fill the row at the communication point t = t0 + k h (s), in Gauss-Seidel order.

    An FMU is read and fed only at the start of its own steps (k a multiple of its
    ratio); between them its outputs stay in the row (held). Every output read is
    checked: the sum of finite values minus itself is 0, of a NaN or an infinity (or
    an overflowing sum, then checked value by value) it is not.
    """
    for m in members:  # outputs that depend on no input are final right after the step ...
        if not m.feedthrough and k % m.ratio == 0:
            values = m.read()
            s = sum(values)
            if s - s:
                _not_finite(m, values, t)
            row[m.offset:m.end] = values
    for m in members:  # ... the others are read once their inputs are set at t
        if m.write is not None and k % m.ratio == 0:
            m.fmu.time = t
            m.write(m.gather(row))
            if m.feedthrough:
                values = m.read()
                s = sum(values)
                if s - s:
                    _not_finite(m, values, t)
                row[m.offset:m.end] = values


def run(scenario: Scenario, fmu_paths: dict, progress=None, observers=None, instrument=None, pacer=None) -> Results:
    """Run the scenario. ``fmu_paths`` maps built-in FMU names to files.

    ``observers`` receive the rows (:mod:`orchestrator.recording`); by default they are
    kept in memory and returned in the :class:`Results`. ``instrument(fmu)``, if given,
    wraps each loaded FMU (e.g. :class:`orchestrator.timing.TimedFmu`). ``pacer(k)``, if given, is
    called at the top of each communication point (e.g. :class:`orchestrator.realtime.Pacer`).

    Raises ScenarioError before any FMU is instantiated for wiring problems,
    InitialisationError when an FMU refuses its parameters or fails to initialise
    (nothing was run), and CosimError, carrying the partial results, when an FMU fails
    or the run is interrupted. Every FMU is terminated and freed in all cases (except an
    instance that returned fmi2Fatal, which FMI 2.0 forbids to call again).
    """
    fmus, holder = {}, InterruptHolder()
    try:
        results = _run(scenario, fmu_paths, fmus, holder, progress, observers, instrument, pacer)
    except CosimError as exc:
        exc.teardown = {name: fmu.closed_as for name, fmu in fmus.items()}
        exc.interrupted = exc.interrupted or holder.received
        raise
    if holder.received:   # Ctrl-C while the finished run was wound up: every row is kept all the same
        raise KeyboardInterrupt
    return results


def _kept(recorder) -> str:
    if recorder.last_time is None:
        return "no rows were recorded"
    return f"rows up to t = {recorder.last_time!r} s are kept"


def _run(scenario, fmu_paths, fmus, holder, progress, observers, instrument, pacer) -> Results:
    h, t0, n = scenario.step_size, scenario.start_time, scenario.steps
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
        steps = fmu_steps(scenario, fmus)
        members, initial, names = _wire(scenario, fmus, steps)
        recorder.check(names, scenario.source)
        row = [0.0] * len(names)
        calculated = {}
        clock = _time.perf_counter
        wall0, t = clock(), t0

        def results(complete: bool, message: str = "") -> Results:
            time, data = memory.arrays() if memory is not None else (np.zeros(0), np.zeros((0, len(names))))
            last = recorder.last_time if recorder.last_time is not None else float("nan")
            return Results(names, time, data, complete, message, clock() - wall0, h, recorder.rows_seen, last,
                           dict(steps), calculated)

        try:
            _initialise(scenario, fmus, members, initial, steps)
        except (FmuError, FmuFileError) as exc:
            holder.hold()
            if holder.received:   # the interrupt landed inside an FMU's own code
                message = f"interrupted by the user before the run started, inside {exc}".splitlines()[0]
                raise CosimError(message, results(False, message), interrupted=True) from None
            if isinstance(exc, FmuFileError):
                raise
            raise InitialisationError(f"the run did not start: {exc}") from None
        except KeyboardInterrupt:
            holder.hold()
            raise
        calculated.update(_calculated_parameters(fmus))
        recorder.start(names, n, steps)
        complete = False
        try:
            for k in range(n + 1):
                t = t0 + k * h
                if pacer is not None:
                    pacer(k)
                _exchange(members, row, t, k)
                recorder.add(k, t, row)
                if k < n:
                    for m in members:
                        if k % m.ratio == 0:
                            m.fmu.do_step(t, m.step)
                if progress is not None:
                    progress(k, n)
            complete = True
        except FmuError as exc:
            holder.hold()
            recorder.finish(False)
            if holder.received:   # the interrupt landed inside the FMU's own code
                message = (f"run interrupted by the user at t = {t:.6g} s, inside FMU '{exc.instance}' "
                           f"({exc.call}), which answered fmi2Fatal; {_kept(recorder)}")
                raise CosimError(message, results(False, message), interrupted=True) from None
            message = f"{exc}\n{_kept(recorder)}"
            raise CosimError(message, results(False, message)) from None
        except KeyboardInterrupt:
            # hold and flush at once (finally does both again; both are idempotent): the rows are kept
            # before anything else is done
            holder.hold()
            recorder.finish(False)
            message = f"run interrupted by the user at t = {t:.6g} s; {_kept(recorder)}"
            raise CosimError(message, results(False, message), interrupted=True) from None
        finally:
            holder.hold()               # from here to the last FMU closed, Ctrl-C is noted, not raised
            recorder.finish(complete)   # once: flushes what is held, also on an unexpected error
        return results(True)
