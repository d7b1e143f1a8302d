"""One communication point as compiled calls: reading outputs into the row, setting inputs from it, loops.

The master (:mod:`orchestrator.cosim.master`) keeps the row, one value per output of every FMU
(:class:`~orchestrator.cosim.wiring.WiredFmu` says where). Here the order of a communication point
(:func:`orchestrator.cosim.schedule.plan`) becomes a list of ``(ratio, op(row, t, k))``, each op run at
the master steps k of its FMU (k % ratio == 0): a read puts outputs into their places in the row, each
Real checked to be finite; a write sets inputs from their sources (a row position, a linear
transformation factor * row[p] + offset, or a column of an input file at t, s); an algebraic loop is
swept until its outputs change by less than its tolerance (relative to the value, absolute below 1).
Under the Jacobi scheme every output is read and then every input set from that row, after a prelude
of N - 1 rounds of set and read for N FMUs (libcosim's initialisation).
"""
from __future__ import annotations

import math
from operator import itemgetter

from ..common.notes import note
from ..fmi.base import FmuError
from ..fmi.values import is_float
from .schedule import Loop, Member, plan
from .wiring import Summed, Transformed, WiredFmu


class LoopError(FmuError):
    """An algebraic loop did not converge: names the loop, the time and the last residual."""

    def __init__(self, loop: Loop, names: list, time: float, iterations: int, residual: float, tolerance: float):
        RuntimeError.__init__(self, f"the algebraic loop {loop.describe()} (FMUs {', '.join(names)}) did not "
                                    f"converge at t = {time:.6g} s: after {iterations} iterations the largest "
                                    f"change is {residual:.3g} (loop_tolerance {tolerance:g})")
        self.instance, self.call, self.time, self.log = ", ".join(names), "algebraic loop", time, []


def exchange_plan(members: list):
    """The order of a communication point (:func:`orchestrator.cosim.schedule.plan`) for these members."""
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
                sources[i, name] = [position[source]]
            elif isinstance(source, Transformed):
                sources[i, name] = [position[source.position]]
            elif isinstance(source, Summed):
                sources[i, name] = [position[p] for p in source.positions]
    return plan(infos, sources)


def checked_reader(m: WiredFmu, names, into=None):
    """(t) -> the outputs ``names`` of ``m`` at t (s), each Real checked to be finite (the sum of finite values
    minus itself is 0, of a NaN or an infinity, or an overflowing sum, it is not: then checked value by value).
    One that is not stops the run (FmuError), or, where ``m.non_finite`` is "record", is recorded as it is, with
    one note naming the first such output and its time.
    With ``into`` = (a, b), the op (row, t, k) -> None that reads them, so checked, into row[a:b] (one call
    fewer per read: the master reads every FMU every step)."""
    read, fmu = m.fmu.reader(names), m.fmu
    not_finite = _stop_at_non_finite if m.non_finite == "stop" else _recorder_of_non_finite(m)
    kinds = [fmu.kind(n) for n in names]
    if all(is_float(k) for k in kinds):
        if into is not None:
            a, b = into

            def read_floats_into(row, t, k):
                values = read()
                s = sum(values)
                if s - s:
                    not_finite(fmu, names, values, t)
                row[a:b] = values
            return read_floats_into

        def read_floats(t):
            values = read()
            s = sum(values)
            if s - s:
                not_finite(fmu, names, values, t)
            return values
        return read_floats
    floats = [i for i, k in enumerate(kinds) if is_float(k)]

    def read_typed(t):
        values = read()
        for i in floats:
            if not math.isfinite(values[i]):
                not_finite(fmu, names, values, t)
        return values
    if into is not None:
        a, b = into

        def read_typed_into(row, t, k):
            row[a:b] = read_typed(t)
        return read_typed_into
    return read_typed


def _first_non_finite(names, values):
    return next(((n, v) for n, v in zip(names, values) if isinstance(v, float) and not math.isfinite(v)),
                (None, None))


def _stop_at_non_finite(fmu, names, values, t: float) -> None:
    """Raise FmuError naming the first output that is NaN or infinite (if any)."""
    name, value = _first_non_finite(names, values)
    if name is not None:
        call = {"3": "fmi3GetFloat64", "1": "fmiGetReal"}.get(fmu.md.fmiVersion[0], "fmi2GetReal")
        raise FmuError(fmu.name, call, t, f"output {name} = {value!r} is not finite", fmu.log)


def _recorder_of_non_finite(m: WiredFmu):
    """A check of the outputs that lets NaN and infinite values through, noting the first one of ``m`` (once)."""
    def record(fmu, names, values, t: float) -> None:
        name, value = _first_non_finite(names, values)
        if name is not None and not m.noted_non_finite:
            m.noted_non_finite = True
            note(f"FMU '{fmu.name}': output {name} = {value!r} at t = {t:.6g} s is not finite; recorded as it is "
                 f"(non_finite = \"record\"), and every later value too")
    return record


def fill_row(members, row: list, t: float) -> None:
    """Every output of every FMU into the row, as the FMUs give them at t (s)."""
    for m in members:
        row[m.offset:m.end] = m.read_all(t)


def _read_op(m: WiredFmu, names):
    """(row, t, k) -> None: read ``names`` of ``m`` into their places in the row."""
    positions = [m.offset + m.output_names.index(n) for n in names]
    a, b = positions[0], positions[-1] + 1
    if positions == list(range(a, b)):
        return checked_reader(m, list(names), into=(a, b))
    read = checked_reader(m, list(names))     # (every output in order is contiguous: above)

    def read_scattered(row, t, k):
        for p, v in zip(positions, read(t)):
            row[p] = v
    return read_scattered


def _write_op(m: WiredFmu, names):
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
        if isinstance(s, Transformed):
            return s.factor * row[s.position] + s.offset
        if isinstance(s, Summed):
            return sum(row[p] for p in s.positions)
        return s[0].value(s[1], t)

    def write_transformed(row, t, k):
        fmu.time = t
        write([value(s, row, t) for s in sources])
    return write_transformed


def every_step(ops) -> list:
    """[op(row, t, k)] of [(ratio, op)], to call at every step: an op of an FMU that steps at the master
    step as it is, any other wrapped in the test of its steps (``k % ratio == 0``)."""
    def at_its_steps(ratio, op):
        def op_at_its_steps(row, t, k):
            if k % ratio == 0:
                op(row, t, k)
        return op_at_its_steps
    return [op if ratio == 1 else at_its_steps(ratio, op) for ratio, op in ops]


def compile_ops(members, schedule, tolerance: float, iterations: int):
    """[(ratio, op(row, t, k))]: the schedule as calls, each run at the steps of its FMU."""
    def simple(op):
        m = members[op.member]
        return m.ratio, (_read_op(m, op.names) if op.kind == "read" else _write_op(m, op.names))

    out = [simple(op) for op in schedule.first]
    for op in schedule.ops:
        out.append(_loop_op(members, op, [simple(o) for o in op.ops], tolerance, iterations)
                   if isinstance(op, Loop) else simple(op))
    return out


def jacobi_ops(members):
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
        if a == b or (a != a and b != b):     # NaN to NaN (non_finite = "record") is no change
            return 0.0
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
