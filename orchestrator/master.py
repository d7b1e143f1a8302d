"""The master algorithm: fixed-step, multi-rate co-simulation of FMUs connected by variable name.

Each FMU steps at its own communication step, a whole multiple r_i of the master step
h (``step_size`` under ``[fmus.<instance>]``; by default the step a fixed-step FMU
declares, else h). At each master communication point t_k = t0 + k h (from a step
counter) the master fills the row in the order :mod:`orchestrator.schedule` derives from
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

An FMU that asks to end the simulation (:class:`~orchestrator.errors.FmuTerminated`) ends
the run there: a last row at the time it reached, everything kept, not a failure.

What is kept of the rows, and how, is the observers' business
(:mod:`orchestrator.recording`); how long each call takes is a wrapper's
(:mod:`orchestrator.timing`): neither is woven into the algorithm. An FMU with a
contract is seen through its port maps (:mod:`orchestrator.ports`); an input fed from a
file through :mod:`orchestrator.inputs`. The master calls only the functions every FMI
co-simulation FMU has: no FMU state, no rollback.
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
from .errors import CosimError, FmuTerminated, InitialisationError
from .fmu import FmuError, FmuFileError, open_fmu
from .inputs import read_input_file
from .ports import resolve
from .process import InterruptHolder
from .recording import MemoryObserver, Recorder, Results
from .scenario import LOOP_ITERATIONS, LOOP_TOLERANCE, Scenario, ScenarioError
from .schedule import Loop, Member, plan
from .values import is_float, kind_family


def _expand(fmu, name: str) -> list:
    try:
        return fmu.elements(name)
    except KeyError:
        raise ScenarioError(f"FMU '{fmu.name}' ({fmu.path.name}) has no variable '{name}'") from None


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


@dataclass(frozen=True)
class _Transformed:
    """A fed input's source that goes through a linear transformation: factor * row[position] + offset."""

    position: int
    factor: float
    offset: float


@dataclass
class _Member:
    """One FMU in the loop: its outputs' place in the row and where its fed inputs come from."""

    fmu: object                  #: the loaded FMU (through its port maps)
    output_names: list           #: all its outputs, recorded
    offset: int                  #: position of its first output in the row
    step: float                  #: its communication step, s
    ratio: int                   #: its step in master steps
    sources: dict                #: fed input -> row position of its source, a _Transformed one, or (table, column)
                                 #: of an input file
    read_all: object = None      #: set once instantiated: (t s) -> every output, each Real checked finite

    @property
    def end(self) -> int:
        return self.offset + len(self.output_names)


class LoopError(FmuError):
    """An algebraic loop did not converge: names the loop, the time and the last residual."""

    def __init__(self, loop: Loop, names: list, time: float, iterations: int, residual: float, tolerance: float):
        RuntimeError.__init__(self, f"the algebraic loop {loop.describe()} (FMUs {', '.join(names)}) did not "
                                    f"converge at t = {time:.6g} s: after {iterations} iterations the largest "
                                    f"change is {residual:.3g} (loop_tolerance {tolerance:g})")
        self.instance, self.call, self.time, self.log = ", ".join(names), "algebraic loop", time, []


def _parameters(spec, step: float) -> dict:
    params = dict(spec.parameters)
    if spec.step_size_parameter:
        params[spec.step_size_parameter] = step
    return params


def _wire(scenario: Scenario, fmus: dict, steps: dict):
    """Check names, causalities and types and lay out the row; returns (members, initial links, names)."""
    order = [s.name for s in scenario.fmus]
    for spec in scenario.fmus:
        fmu = fmus[spec.name]
        for key in _parameters(spec, steps[spec.name]):
            try:
                fmu.element(key)
            except KeyError:
                raise ScenarioError(f"[fmus.{spec.name}.parameters].{key}: FMU '{spec.name}' "
                                    f"({fmu.path.name}) has no variable '{key}'") from None
    links, initial = _pairs(fmus, scenario.connections), _pairs(fmus, scenario.initial)
    outputs = {i: f.output_names() for i, f in fmus.items()}
    for ia, x, ib, y in links + initial:
        if x not in outputs[ia]:
            raise ScenarioError(f"'{ia}.{x}' is not an output of FMU '{ia}'")
        a, b = fmus[ia].kind(x), fmus[ib].kind(y)
        if kind_family(a) != kind_family(b):
            raise ScenarioError(f"cannot connect {ia}.{x} (a {a}) to {ib}.{y} (a {b}): connections join like types")
    _initial_order(order, initial)
    offsets, pos = {}, 0
    for i in order:
        offsets[i], pos = pos, pos + len(outputs[i])
    fed = {i: {y: offsets[ia] + outputs[ia].index(x) for ia, x, ib, y in links if ib == i} for i in order}
    for (ia, x, ib, y), (factor, offset) in _transformed_links(scenario, fmus).items():
        fed[ib][y] = _Transformed(fed[ib][y], factor, offset)
    for spec in scenario.inputs:
        fmu = fmus[spec.fmu]
        table = read_input_file(spec.file, fmu, f"{scenario.source}: [[inputs]] {spec.file}")
        for column, name in enumerate(table.names):
            if name in fed[spec.fmu]:
                source = next(f"{ia}.{x}" for ia, x, ib, y in links if ib == spec.fmu and y == name)
                raise ScenarioError(f"{scenario.source}: [[inputs]] {spec.file}: column {name!r} feeds "
                                    f"{spec.fmu}.{name}, which the connection from {source} already feeds")
            fed[spec.fmu][name] = (table, column)
    members = [_Member(fmus[i], outputs[i], offsets[i], steps[i], whole_steps(steps[i], scenario.step_size),
                       fed[i]) for i in order]
    return members, initial, [f"{i}.{v}" for i in order for v in outputs[i]]


def _transformed_links(scenario: Scenario, fmus: dict) -> dict:
    """{(ia, x, ib, y): (factor, offset)}: the scalar links of the connections that carry a transformation,
    which joins floating-point variables only."""
    out = {}
    for (a, b), transform in scenario.transforms.items():
        for ia, x, ib, y in _pairs(fmus, [(a, b)]):
            kinds = fmus[ia].kind(x), fmus[ib].kind(y)
            if not all(is_float(k) for k in kinds):
                raise ScenarioError(f"{scenario.source}: the connection {a} -> {b} has a linear transformation "
                                    f"(factor {transform[0]!r}, offset {transform[1]!r}), but {ia}.{x} -> {ib}.{y} "
                                    f"joins a {kinds[0]} to a {kinds[1]}: only Reals are transformed")
            out[ia, x, ib, y] = transform
    return out


def _initial_order(order: list, initial: list) -> list:
    """The order in which the FMUs leave initialisation: each source of an [[initial]] link before its
    receiver, the listing order breaking ties; a cycle of initial links is refused, naming it."""
    before = {i: {ia for ia, x, ib, y in initial if ib == i and ia != i} for i in order}
    for ia, x, ib, y in initial:
        if ia == ib:
            raise ScenarioError(f"initial connection {ia}.{x} -> {ib}.{y}: an FMU cannot initialise itself")
    done = []
    while len(done) < len(order):
        ready = [i for i in order if i not in done and before[i] <= set(done)]
        if not ready:
            left = [i for i in order if i not in done]
            raise ScenarioError(f"the [[initial]] links between {', '.join(left)} form a cycle: no FMU can leave "
                                f"initialisation first")
        done.append(ready[0])
    return done


def _schedule(members: list):
    """The order of a communication point (:func:`orchestrator.schedule.plan`) for these members."""
    infos, sources = [], {}
    position = {}
    for i, m in enumerate(members):
        for j, name in enumerate(m.output_names):
            position[m.offset + j] = (i, name)
    for i, m in enumerate(members):
        deps = m.fmu.dependencies()
        infos.append(Member(m.fmu.name, tuple(m.sources), tuple(m.output_names),
                            {o: deps.get(o) for o in m.output_names}, m.fmu.declares_dependencies()))
        for name, source in m.sources.items():
            if isinstance(source, int):
                sources[i, name] = position[source]
            elif isinstance(source, _Transformed):
                sources[i, name] = position[source.position]
    return plan(infos, sources)


def _calculated_parameters(fmus: dict) -> dict:
    """Every calculated parameter of every FMU, read once initialisation is over: {"instance.name": value}."""
    return {f"{i}.{name}": fmu.get(name) for i, fmu in fmus.items()
            for name, v in fmu.variables.items() if v.causality == "calculatedParameter"}


def _initialise(scenario: Scenario, fmus: dict, members, initial, steps: dict) -> None:
    """Instantiate (structural parameters first, in configuration mode), set parameters, then leave
    initialisation in order, applying initial links."""
    for spec in scenario.fmus:
        fmu = fmus[spec.name]
        params = _parameters(spec, steps[spec.name])
        for key, value in params.items():
            if fmu.variable(key).causality == "structuralParameter":
                fmu.structural[key] = value
        fmu.instantiate(scenario.start_time, scenario.stop_time)
        for key, value in params.items():
            try:
                fmu.set(key, value)
            except TypeError as exc:
                raise ScenarioError(f"{scenario.source}: [fmus.{spec.name}.parameters].{key}: {exc}") from None
    by_name = {m.fmu.name: m for m in members}
    for name in _initial_order(list(by_name), initial):
        m = by_name[name]
        for ia, x, ib, y in initial:
            if ib == name:
                m.fmu.set(y, fmus[ia].get(x))
        m.fmu.exit_initialization()
        m.read_all = _checked_reader(m, m.output_names)


def _checked_reader(m: _Member, names, into=None):
    """(t) -> the outputs ``names`` of ``m`` at t (s), each Real checked to be finite (the sum of finite values
    minus itself is 0, of a NaN or an infinity, or an overflowing sum, it is not: then checked value by value).
    With ``into`` = (a, b), the op (row, t, k) -> None that reads them, so checked, into row[a:b] (one call
    fewer per read: the master reads every FMU every step)."""
    read, fmu = m.fmu.reader(names), m.fmu
    kinds = [fmu.kind(n) for n in names]
    if all(is_float(k) for k in kinds):
        if into is not None:
            a, b = into

            def read_floats_into(row, t, k):
                values = read()
                s = sum(values)
                if s - s:
                    _not_finite(fmu, names, values, t)
                row[a:b] = values
            return read_floats_into

        def read_floats(t):
            values = read()
            s = sum(values)
            if s - s:
                _not_finite(fmu, names, values, t)
            return values
        return read_floats
    floats = [i for i, k in enumerate(kinds) if is_float(k)]

    def read_typed(t):
        values = read()
        for i in floats:
            if not math.isfinite(values[i]):
                _not_finite(fmu, names, values, t)
        return values
    if into is not None:
        a, b = into

        def read_typed_into(row, t, k):
            row[a:b] = read_typed(t)
        return read_typed_into
    return read_typed


def _not_finite(fmu, names, values, t: float) -> None:
    """Raise FmuError naming the first output that is NaN or infinite (if any)."""
    for name, value in zip(names, values):
        if isinstance(value, float) and not math.isfinite(value):
            call = "fmi3GetFloat64" if fmu.md.fmiVersion.startswith("3") else "fmi2GetReal"
            raise FmuError(fmu.name, call, t, f"output {name} = {value!r} is not finite", fmu.log)


def _fill(members, row: list, t: float) -> None:
    """Every output of every FMU into the row, as the FMUs give them at t (s)."""
    for m in members:
        row[m.offset:m.end] = m.read_all(t)


def _read_op(m: _Member, names):
    """(row, t, k) -> None: read ``names`` of ``m`` into their places in the row."""
    positions = [m.offset + m.output_names.index(n) for n in names]
    a, b = positions[0], positions[-1] + 1
    if positions == list(range(a, b)):
        return _checked_reader(m, list(names), into=(a, b))
    read = m.read_all if list(names) == m.output_names else _checked_reader(m, list(names))

    def read_scattered(row, t, k):
        for p, v in zip(positions, read(t)):
            row[p] = v
    return read_scattered


def _write_op(m: _Member, names):
    """(row, t, k) -> None: set the inputs ``names`` of ``m`` from their sources (row positions, input files)."""
    fmu, write = m.fmu, m.fmu.writer(list(names))
    sources = [m.sources[n] for n in names]
    if all(isinstance(s, int) for s in sources):
        gather = itemgetter(*sources) if len(sources) > 1 else (lambda row, p=sources[0]: (row[p],))

        def write_connected(row, t, k):
            fmu.time = t
            write(gather(row))
        return write_connected

    def value(s, row, t):
        if isinstance(s, int):
            return row[s]
        if isinstance(s, _Transformed):
            return s.factor * row[s.position] + s.offset
        return s[0].value(s[1], t)

    def write_transformed(row, t, k):
        fmu.time = t
        write([value(s, row, t) for s in sources])
    return write_transformed


def _every_step(ops) -> list:
    """[op(row, t, k)] of [(ratio, op)], to call at every step: an op of an FMU that steps at the master
    step as it is, any other wrapped in the test of its steps (``k % ratio == 0``)."""
    def at_its_steps(ratio, op):
        def op_at_its_steps(row, t, k):
            if k % ratio == 0:
                op(row, t, k)
        return op_at_its_steps
    return [op if ratio == 1 else at_its_steps(ratio, op) for ratio, op in ops]


def _compile(members, schedule, tolerance: float, iterations: int):
    """[(ratio, op(row, t, k))]: the schedule as calls, each run at the steps of its FMU."""
    def simple(op):
        m = members[op.member]
        return m.ratio, (_read_op(m, op.names) if op.kind == "read" else _write_op(m, op.names))

    out = [simple(op) for op in schedule.first]
    for op in schedule.ops:
        out.append(_loop_op(members, op, [simple(o) for o in op.ops], tolerance, iterations)
                   if isinstance(op, Loop) else simple(op))
    return out


def _jacobi(members):
    """(ops, prelude) of the Jacobi scheme: [(ratio, op)] reading every output, then setting every input from
    that row; and prelude(row, t) -> None, the N - 1 rounds of set and read that precede the first step."""
    reads = [(m.ratio, _read_op(m, m.output_names)) for m in members if m.output_names]
    writes = [(m.ratio, _write_op(m, list(m.sources))) for m in members if m.sources]

    def prelude(row, t):
        for _ in range(len(members) - 1):
            for _, op in writes + reads:
                op(row, t, 0)
    return reads + writes, prelude


def _loop_op(members, loop: Loop, ops, tolerance: float, iterations: int):
    """(1, op): sweep the loop until its outputs change by at most ``tolerance`` relative (absolute below 1)."""
    positions = [members[o.member].offset + members[o.member].output_names.index(n)
                 for o in loop.ops if o.kind == "read" for n in o.names]
    names = [members[i].fmu.name for i in loop.members]

    def change(a, b) -> float:
        if isinstance(a, float) or isinstance(b, float):
            return abs(a - b) / max(abs(a), 1.0)
        return 0.0 if a == b else math.inf

    def solve(row, t, k):
        before = [row[p] for p in positions]
        residual = math.inf
        for _ in range(iterations):
            for ratio, fn in ops:
                if k % ratio == 0:
                    fn(row, t, k)
            now = [row[p] for p in positions]
            residual = max((change(a, b) for a, b in zip(now, before)), default=0.0)
            if residual <= tolerance:
                return
            before = now
        raise LoopError(loop, names, t, iterations, residual, tolerance)
    return 1, solve


def run(scenario: Scenario, fmu_paths: dict, progress=None, observers=None, instrument=None, pacer=None,
        report=None) -> Results:
    """Run the scenario. ``fmu_paths`` maps built-in FMU names to files.

    ``observers`` receive the rows (:mod:`orchestrator.recording`); by default they are
    kept in memory and returned in the :class:`Results`. ``instrument(fmu)``, if given,
    wraps each loaded FMU (e.g. :class:`orchestrator.timing.TimedFmu`). ``pacer(k)``, if given, is
    called at the top of each communication point (e.g. :class:`orchestrator.realtime.Pacer`).
    ``report(line)``, if given, is told of each algebraic loop found, before the first step.

    Raises ScenarioError before any FMU is instantiated for wiring problems,
    InitialisationError when an FMU refuses its parameters or fails to initialise
    (nothing was run), and CosimError, carrying the partial results, when an FMU fails
    or the run is interrupted. Every FMU is terminated and freed in all cases (except an
    instance that returned fmi2Fatal, which FMI 2.0 forbids to call again). An FMU that asks
    to end the simulation ends the run normally: ``Results.stopped_by`` says which and when.
    """
    fmus, holder = {}, InterruptHolder()
    try:
        results = _run(scenario, fmu_paths, fmus, holder, progress, observers, instrument, pacer, report)
    except CosimError as exc:
        exc.teardown = {name: fmu.closed_as for name, fmu in fmus.items()}
        exc.interrupted = exc.interrupted or holder.received
        raise
    if holder.received:   # Ctrl-C while the finished run was wound up: every row is kept all the same
        raise KeyboardInterrupt
    return results


def _or(value, default):
    return default if value is None else value


def _kept(recorder) -> str:
    if recorder.last_time is None:
        return "no rows were recorded"
    return f"rows up to t = {recorder.last_time!r} s are kept"


def _run(scenario, fmu_paths, fmus, holder, progress, observers, instrument, pacer, report) -> Results:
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
        jacobi = scenario.scheme == "jacobi"
        schedule = None if jacobi else _schedule(members)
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

        def results(complete: bool, message: str = "") -> Results:
            time, data = memory.arrays() if memory is not None else (np.zeros(0), np.zeros((0, len(names))))
            last = recorder.last_time if recorder.last_time is not None else float("nan")
            return Results(names, time, data, complete, message, clock() - wall0, h, recorder.rows_seen, last,
                           dict(steps), calculated, stopped[0], loops)

        try:
            _initialise(scenario, fmus, members, initial, steps)
            if jacobi:
                ops, prelude = _jacobi(members)
            else:
                ops = _compile(members, schedule, _or(scenario.loop_tolerance, LOOP_TOLERANCE),
                               _or(scenario.loop_iterations, LOOP_ITERATIONS))
            _fill(members, row, t0)
            if jacobi:
                prelude(row, t0)
        except (FmuError, FmuFileError) as exc:
            holder.hold()
            if holder.received:   # the interrupt landed inside an FMU's own code
                message = f"interrupted by the user before the run started, inside {exc}".splitlines()[0]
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
        calculated.update(_calculated_parameters(fmus))
        recorder.start(names, n, steps, kinds)
        complete = False
        calls, add = _every_step(ops), recorder.add
        steppers = [(m.fmu.do_step, m.step, m.ratio) for m in members]   # ratio 1: no k % ratio test
        try:
            try:
                for k in range(n + 1):
                    t = t0 + k * h
                    if pacer is not None:
                        pacer(k)
                    for op in calls:
                        op(row, t, k)
                    add(k, t, row)
                    if k < n:
                        for do_step, step, ratio in steppers:
                            if ratio == 1 or k % ratio == 0:
                                do_step(t, step)
                    if progress is not None:
                        progress(k, n)
            except FmuTerminated as stop:       # the FMU ended the simulation: a last row where it stopped
                stopped[0] = {"fmu": stop.instance, "time": stop.time}
                t = stop.time
                _fill(members, row, stop.time)
                recorder.add(k + 1, stop.time, row)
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
